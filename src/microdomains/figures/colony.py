"""Colonies drawn as the agents' true outlines (one PolyCollection), fast for 1e4 agents.

Contract
--------
- :func:`agent_polygons` returns the outlines of N agents as one (N, m, 2) array in the world
  frame. It equals :func:`microdomains.shapes.outline` for every agent (tested) but is
  vectorised: the outline is computed once per (P, w) as a *template* at length L0 > w, and
  every agent's outline is the template with its straight body stretched, then rotated and
  translated::

      x' = x + sign(x) (L - L0) / 2            (body frame; the caps are rigid)
      (X, Y) = (x_c, y_c) + R(theta) (x', y')

  This is exact because every template point with x > 0 belongs to a right-hand corner arc
  (core vertices at x >= (L0 - w)/2 > 0) and vice versa, and a shape of length L differs
  from the template only by the straight body (shared/MODEL.md: width and tips stay fixed).
  It holds for every L >= w.
- :func:`colony_collection` / :func:`draw_colony` colour agents by nematic orientation
  (period pi, :func:`microdomains.figures.style.orientation_colors`) or by given colours.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..shapes import outline, validate_shape
from . import style

#: corner arc segments per quarter turn for colony pictures (4 is smooth at printed sizes)
N_ARC = 4
#: outline edge width (points) relative to the default; thin so small agents stay visible
EDGE_WIDTH = 0.15


def template(P: float, width: float, n_arc: int = N_ARC) -> tuple[np.ndarray, float]:
    """Outline (m, 2) of an agent of length ``L0 = 2 w`` (body frame) and ``L0``."""
    L0 = 2.0 * float(width)
    return outline(P, L0, width, n_arc), L0


def agent_polygons(x: np.ndarray, y: np.ndarray, theta: np.ndarray, length: np.ndarray, *,
                   P: float, width: float, n_arc: int = N_ARC) -> np.ndarray:
    """World-frame outlines of N agents.

    Parameters
    ----------
    x, y, theta, length : (N,) centres, axis angles (rad), tip-to-tip lengths (L >= w)
    P, width : pointiness and width shared by all agents
    n_arc : arc segments per quarter turn

    Returns
    -------
    (N, m, 2) float64, closed outlines (first point repeated), counter-clockwise.
    """
    x, y, theta, length = (np.asarray(a, dtype=np.float64).ravel() for a in (x, y, theta, length))
    n = len(x)
    if not (len(y) == len(theta) == len(length) == n):
        raise ValueError(
            f"x, y, theta, length must have one entry per agent, got lengths "
            f"{len(x)}, {len(y)}, {len(theta)}, {len(length)}"
        )
    validate_shape(P, 2.0 * width, width)
    tpl, L0 = template(P, width, n_arc)
    if n == 0:
        return np.zeros((0, len(tpl), 2))
    if np.any(length < width * (1.0 - 1e-9)):
        bad = int(np.argmin(length))
        raise ValueError(
            f"agent {bad} has length {length[bad]} < width {width}; not a valid agent "
            "(a_d >= 2 keeps L >= w)"
        )
    length = np.maximum(length, width)
    sx = np.sign(tpl[:, 0])  # template points never sit at x = 0 (L0 > w)
    bx = tpl[None, :, 0] + sx[None, :] * (0.5 * (length - L0))[:, None]  # (N, m)
    by = np.broadcast_to(tpl[None, :, 1], bx.shape)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    out = np.empty((n, len(tpl), 2))
    out[..., 0] = x[:, None] + c * bx - s * by
    out[..., 1] = y[:, None] + s * bx + c * by
    return out


def frame_polygons(frame: Mapping[str, np.ndarray], *, P: float, width: float,
                   n_arc: int = N_ARC) -> np.ndarray:
    """:func:`agent_polygons` of a trajectory frame (dict with x, y, theta, length)."""
    return agent_polygons(frame["x"], frame["y"], frame["theta"], frame["length"], P=P,
                          width=width, n_arc=n_arc)


def colony_collection(frame: Mapping[str, np.ndarray], *, P: float, width: float,
                      colors=None, edgecolor="k", linewidth: float = EDGE_WIDTH,
                      n_arc: int = N_ARC, **kwargs):
    """A PolyCollection of the agents of ``frame``.

    ``colors``: None (nematic orientation), a single colour, or (N,) / (N, 4) colours.
    """
    from matplotlib.collections import PolyCollection

    verts = frame_polygons(frame, P=P, width=width, n_arc=n_arc)
    if colors is None:
        colors = style.orientation_colors(frame["theta"])
    return PolyCollection(verts, facecolors=colors, edgecolors=edgecolor, linewidths=linewidth,
                          closed=True, **kwargs)


def draw_colony(ax, frame: Mapping[str, np.ndarray], *, P: float, width: float, colors=None,
                extent: float | tuple | None = None, bar: float | None = None,
                edgecolor="k", linewidth: float = EDGE_WIDTH, n_arc: int = N_ARC,
                rasterized: bool = True):
    """Draw a colony on ``ax`` as an image-like panel; returns the collection.

    Parameters
    ----------
    extent : half-width of a square view centred on the origin, or (x0, x1, y0, y1);
        default: the agents' bounding box
    bar : length of a scale bar in sqrt(A_0) (None: no bar)
    rasterized : rasterise the polygons inside the PDF (10^4 outlines stay light)
    """
    coll = colony_collection(frame, P=P, width=width, colors=colors, edgecolor=edgecolor,
                             linewidth=linewidth, n_arc=n_arc)
    coll.set_rasterized(rasterized)
    ax.add_collection(coll)
    if extent is None:
        verts = coll.get_paths()
        if len(verts):
            xy = np.concatenate([p.vertices for p in verts])
            lo, hi = xy.min(axis=0), xy.max(axis=0)
            pad = 0.05 * float(max(hi - lo)) + width
            extent = (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)
        else:
            extent = 1.0
    if np.isscalar(extent):
        e = float(extent)
        extent = (-e, e, -e, e)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    style.image_axes(ax)
    if bar is not None:
        style.scale_bar(ax, bar)
    return coll


def nice_bar(span: float) -> float:
    """A round scale-bar length of about a fifth of ``span`` (1, 2, 5 times a power of 10)."""
    if not span > 0:
        return 1.0
    target = span / 5.0
    p = 10.0 ** math.floor(math.log10(target))
    cands = [m * p for m in (1.0, 2.0, 5.0, 10.0)]
    return min(cands, key=lambda c: abs(math.log(c / target)))
