"""Microdomains of one snapshot: contact graph with a nematic tolerance, canonical clusters.

Definition (``shared/MODEL.md``, *Microdomains*; paper, Sec. Clustering): agents are vertices;
an edge joins agents a, b that are in contact, ``delta > 0`` (signed separation of the shapes
< 0, from :func:`microdomains.contact.separation_pairs`), and whose nematic orientations differ
by less than the tolerance::

    dtheta = |theta_a - theta_b| mod pi,   dtheta <- min(dtheta, pi - dtheta)  in [0, pi/2]
    edge  <=>  separation(a, b) < 0  and  dtheta < tolerance          (both strict)

Clusters are the connected components (``scipy.sparse.csgraph``); singletons are clusters.

Contract
--------
- :func:`find_clusters` returns :class:`Clusters` with canonical labels: cluster 0 is the
  largest by size ``s = sum L w`` (newborn areas), ties broken by the smallest member key
  (the agent ``ids`` when given, else the agent index). Output is deterministic.
- Per cluster: size ``s``, cell count, area-weighted centroid ``sum(A x)/sum(A)`` with
  ``A = L w`` and its distance from the origin (the domain centre).
- Candidate pairs come from a k-d tree with radius ``2 rho_max`` (``rho = sqrt(L^2 + w^2)/2``
  bounds the shape: its bounding box' half-diagonal); the cheap orientation and bounding-circle
  tests run before the exact contact test, so only aligned near pairs reach the geometry.
- An empty snapshot gives zero clusters (empty arrays), not an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: default nematic tolerance (rad), paper: 0.05 rad ~ 3 degrees
DEFAULT_TOLERANCE = 0.05


@dataclass(frozen=True)
class Clusters:
    """Clusters of one snapshot (canonical order, K clusters of N agents).

    Attributes
    ----------
    labels : (N,) int64, cluster of each agent (0 = largest)
    size : (K,) float64, ``s = sum L w`` (non-increasing)
    n_cells : (K,) int64
    cx, cy : (K,) float64, area-weighted centroid
    radius : (K,) float64, ``hypot(cx, cy)``
    n_edges : number of graph edges (aligned contacts)
    """

    labels: np.ndarray
    size: np.ndarray
    n_cells: np.ndarray
    cx: np.ndarray = field(repr=False)
    cy: np.ndarray = field(repr=False)
    radius: np.ndarray = field(repr=False)
    n_edges: int = 0

    def __iter__(self):  # tuple-like: labels first
        yield from (self.labels, self.size, self.n_cells)

    @property
    def n_clusters(self) -> int:
        return len(self.size)


def orientation_difference(ta: np.ndarray, tb: np.ndarray) -> np.ndarray:
    """Nematic angle difference ``|ta - tb| mod pi`` folded into ``[0, pi/2]``.

    >>> round(float(orientation_difference(np.array([0.0]), np.array([np.pi - 0.01]))[0]), 9)
    0.01
    """
    d = np.mod(np.abs(np.asarray(ta, dtype=np.float64) - np.asarray(tb, dtype=np.float64)),
               math.pi)
    return np.minimum(d, math.pi - d)


def _validate(x, y, theta, length, P, width, tolerance):
    arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in (x, y, theta, length)]
    n = arrs[0].shape
    if any(a.ndim != 1 or a.shape != n for a in arrs):
        raise ValueError(
            "x, y, theta, length must be 1-d arrays of one length, got shapes "
            f"{[a.shape for a in arrs]}"
        )
    if not all(np.all(np.isfinite(a)) for a in arrs):
        raise ValueError("x, y, theta, length contain NaN or inf; check the snapshot")
    if np.any(arrs[3] <= 0):
        raise ValueError("agent lengths must be > 0")
    if not (math.isfinite(width) and width > 0):
        raise ValueError(f"width must be a positive number, got {width!r}")
    if not 0.0 <= P <= 2.0:
        raise ValueError(f"pointiness P must be in [0, 2], got {P!r}")
    if not 0.0 < tolerance <= math.pi / 2:
        raise ValueError(f"tolerance must be in (0, pi/2] rad, got {tolerance!r}")
    return arrs


def candidate_pairs(x: np.ndarray, y: np.ndarray, length: np.ndarray, width: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``i < j`` whose bounding circles (radius ``sqrt(L^2 + w^2)/2``) intersect.

    Returns (i, j), each (m,) int64, sorted lexicographically.
    """
    from scipy.spatial import cKDTree

    n = len(x)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rho = 0.5 * np.sqrt(length * length + width * width)
    tree = cKDTree(np.column_stack([x, y]))
    pairs = tree.query_pairs(r=2.0 * float(rho.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    d2 = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
    keep = d2 <= (rho[i] + rho[j]) ** 2
    i, j = np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep])
    order = np.lexsort((j, i))
    return i[order], j[order]


def aligned_contacts(x, y, theta, length, *, P: float, width: float, max_angle: float,
                     separation: Callable | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts (separation < 0) whose orientation difference is < ``max_angle``.

    Returns
    -------
    i, j : (m,) int64 agent indices (i < j)
    dtheta : (m,) float64 folded orientation differences (:func:`orientation_difference`);
        thresholding them at any tolerance <= max_angle gives that tolerance's edges.
        ``max_angle = pi/2`` returns every contact (orthogonal ones included).
    """
    x, y, theta, length = _validate(x, y, theta, length, P, width, max_angle)
    i, j = candidate_pairs(x, y, length, width)
    dth = orientation_difference(theta[i], theta[j])
    keep = dth < max_angle if max_angle < math.pi / 2 else np.ones(len(i), dtype=bool)
    i, j, dth = i[keep], j[keep], dth[keep]
    if len(i):
        if separation is None:
            from .contact import separation_pairs as separation
        sep = np.asarray(separation(float(P), float(width), x, y, theta, length, i, j))
        touch = sep < 0.0
        i, j, dth = i[touch], j[touch], dth[touch]
    return i, j, dth


def clusters_from_edges(n: int, i: np.ndarray, j: np.ndarray, area: np.ndarray,
                        x: np.ndarray, y: np.ndarray, ids: np.ndarray | None = None
                        ) -> Clusters:
    """Connected components of the graph with edges (i, j), canonically labelled.

    Parameters
    ----------
    n : number of agents; i, j : (m,) edges
    area : (n,) ``L w`` per agent; x, y : (n,) centres
    ids : (n,) tie-break keys (default: the agent index)
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        e_i = np.zeros(0, np.int64)
        e_f = np.zeros(0, np.float64)
        return Clusters(e_i, e_f, e_i.copy(), e_f.copy(), e_f.copy(), e_f.copy(), 0)
    graph = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n)).tocsr()
    k, raw = connected_components(graph, directed=False)
    raw = raw.astype(np.int64)
    area = np.asarray(area, dtype=np.float64)
    size = np.bincount(raw, weights=area, minlength=k)
    key = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64)
    min_key = np.full(k, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(min_key, raw, key)
    order = np.lexsort((min_key, -size))  # largest first, then smallest member key
    rank = np.empty(k, dtype=np.int64)
    rank[order] = np.arange(k)
    labels = rank[raw]
    size = size[order]
    n_cells = np.bincount(labels, minlength=k).astype(np.int64)
    cx = np.bincount(labels, weights=area * x, minlength=k) / size
    cy = np.bincount(labels, weights=area * y, minlength=k) / size
    return Clusters(labels, size, n_cells, cx, cy, np.hypot(cx, cy), int(len(i)))


def find_clusters(x: np.ndarray, y: np.ndarray, theta: np.ndarray, length: np.ndarray, *,
                  P: float, width: float, tolerance: float = DEFAULT_TOLERANCE,
                  ids: np.ndarray | None = None, separation: Callable | None = None
                  ) -> Clusters:
    """Microdomains of one snapshot (see the module docstring for the definition).

    Parameters
    ----------
    x, y, theta, length : (N,) agent centres, axis angles (rad, nematic) and lengths
    P : pointiness in [0, 2]; width : agent width w
    tolerance : orientation tolerance (rad), edge iff difference < tolerance
    ids : (N,) agent ids for the canonical tie-break (default: the index)
    separation : contact function with the signature of
        :func:`microdomains.contact.separation_pairs` (default: that one)

    Returns
    -------
    Clusters
        ``labels`` (N,) canonical, ``size``/``n_cells``/centroids per cluster.
    """
    x, y, theta, length = _validate(x, y, theta, length, P, width, tolerance)
    i, j, dth = aligned_contacts(x, y, theta, length, P=P, width=width, max_angle=tolerance,
                                 separation=separation)
    edge = dth < tolerance  # strict also at tolerance = pi/2
    return clusters_from_edges(len(x), i[edge], j[edge], length * width, x, y, ids)
