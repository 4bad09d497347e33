"""Agent shapes: a convex core polygon rounded by a disk, for every pointiness P in [0, 2].

Contract (``shared/MODEL.md``, "Shapes")
-----------------------------------------
An agent of tip-to-tip length ``L`` and width ``w`` is the Minkowski sum S = K (+) B(r_c) of a
convex core polygon K and a disk of radius r_c, in the body frame (x along the agent's axis):

============  ==================  =========================================================
pointiness    r_c                 core K (body frame, counter-clockwise)
============  ==================  =========================================================
0 <= P < 1    (w/2) P             rectangle (a, -b), (a, b), (-a, b), (-a, -b);
                                  a = L/2 - r_c, b = (w/2)(1 - P)
P = 1         w/2                 segment (a, 0), (-a, 0), a = (L - w)/2 (a point if L = w)
1 < P <= 2    (w/2)(2 - P)        hexagon (a, 0), (a-h, h), (h-a, h), (-a, 0), (h-a, -h),
                                  (a-h, -h); a = L/2 - r_c, h = (w/2)(P - 1)
============  ==================  =========================================================

The bounding box is always L x w; the family is continuous in P (at P = 1 +- eps the
rectangle/hexagon is a thin polygon within eps*w of the rod). Exact area
|K| + r_c perimeter(K) + pi r_c^2.

Public functions :func:`core`, :func:`outline`, :func:`area` validate their input. The numba
kernel :func:`core_layout` writes the core in a fixed *kernel layout* (4 vertices for P <= 1,
6 for P > 1, zero-length edges kept so that every edge has its analytic outward normal); the
contact kernels build on it.
"""

from __future__ import annotations

import math

import numpy as np

from microdomains._jit import njit

__all__ = ["core", "outline", "area", "core_layout", "validate_shape", "MAX_VERTICES"]

#: largest number of core vertices in the kernel layout (hexagon)
MAX_VERTICES = 6

_INV_SQRT2 = 1.0 / math.sqrt(2.0)


@njit
def core_layout(P, length, width, vx, vy, nx, ny):
    """Write the core polygon in the kernel layout (body frame) and return ``(n, r_c)``.

    Parameters
    ----------
    P, length, width : float
        Pointiness in [0, 2], tip-to-tip length L >= w, width w > 0 (validated by the caller).
    vx, vy, nx, ny : float64 (>= 6,) arrays, written
        ``(vx[i], vy[i])`` vertex i (counter-clockwise); ``(nx[i], ny[i])`` the unit outward
        normal of edge i = (v_i -> v_{i+1 mod n}). Zero-length edges (segment tips at P = 1,
        the hexagon's flat top when L = w) keep their analytic normal.

    Returns
    -------
    n : int
        4 for P <= 1 (rectangle; at P = 1 with b = 0, i.e. a segment with two zero-length
        tip edges), 6 for P > 1 (hexagon).
    r_c : float
        Rounding radius.
    """
    if P <= 1.0:
        r = 0.5 * width * P
        a = max(0.5 * length - r, 0.0)
        b = 0.5 * width * (1.0 - P)
        vx[0] = a
        vy[0] = -b
        vx[1] = a
        vy[1] = b
        vx[2] = -a
        vy[2] = b
        vx[3] = -a
        vy[3] = -b
        nx[0] = 1.0
        ny[0] = 0.0
        nx[1] = 0.0
        ny[1] = 1.0
        nx[2] = -1.0
        ny[2] = 0.0
        nx[3] = 0.0
        ny[3] = -1.0
        return 4, r
    r = 0.5 * width * (2.0 - P)
    a = max(0.5 * length - r, 0.0)
    h = 0.5 * width * (P - 1.0)
    c = max(a - h, 0.0)  # half-length of the flat sides; 0 when L = w
    vx[0] = a
    vy[0] = 0.0
    vx[1] = c
    vy[1] = h
    vx[2] = -c
    vy[2] = h
    vx[3] = -a
    vy[3] = 0.0
    vx[4] = -c
    vy[4] = -h
    vx[5] = c
    vy[5] = -h
    s = _INV_SQRT2
    nx[0] = s
    ny[0] = s
    nx[1] = 0.0
    ny[1] = 1.0
    nx[2] = -s
    ny[2] = s
    nx[3] = -s
    ny[3] = -s
    nx[4] = 0.0
    ny[4] = -1.0
    nx[5] = s
    ny[5] = -s
    return 6, r


def validate_shape(P: float, length: float, width: float) -> tuple[float, float, float]:
    """Check (P, L, w) and return them as floats; raise ValueError naming the problem and fix."""
    try:
        P, length, width = float(P), float(length), float(width)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"P, length and width must be real numbers ({exc})") from None
    for name, v in (("P", P), ("length", length), ("width", width)):
        if not math.isfinite(v):
            raise ValueError(f"{name} = {v} is not finite; pass a finite number")
    if not 0.0 <= P <= 2.0:
        raise ValueError(f"pointiness P = {P} is outside [0, 2]; choose P in [0, 2]")
    if width <= 0.0:
        raise ValueError(f"width = {width} must be positive")
    if length <= 0.0:
        raise ValueError(f"length = {length} must be positive")
    if length < width:
        raise ValueError(
            f"length = {length} < width = {width}: an agent is never shorter than it is wide "
            "(a_d >= 2); pass length >= width"
        )
    return P, length, width


def _layout(P: float, length: float, width: float):
    v = np.empty((4, MAX_VERTICES))
    n, r = core_layout(P, length, width, v[0], v[1], v[2], v[3])
    return v[0, :n].copy(), v[1, :n].copy(), v[2, :n].copy(), v[3, :n].copy(), r


def core(P: float, length: float, width: float) -> tuple[np.ndarray, float]:
    """Core polygon K (distinct vertices, counter-clockwise, body frame) and radius r_c.

    Parameters
    ----------
    P : float
        Pointiness in [0, 2].
    length, width : float
        Tip-to-tip length L and width w, L >= w > 0.

    Returns
    -------
    vertices : ndarray (k, 2)
        k = 4 (rectangle, P < 1), 2 (segment, P = 1), 1 (a point: P = 1 and L = w, a disk),
        6 (hexagon, P > 1) or 4 (rhombus: P > 1 and L = w).
    radius : float
        r_c = (w/2) P for P <= 1, (w/2)(2 - P) for P >= 1.

    Examples
    --------
    >>> v, r = core(1.0, 3.0, 1.0)
    >>> v.tolist(), r
    ([[1.0, 0.0], [-1.0, 0.0]], 0.5)
    """
    P, length, width = validate_shape(P, length, width)
    vx, vy, _, _, r = _layout(P, length, width)
    pts = np.column_stack([vx, vy])
    keep = [0]
    for i in range(1, len(pts)):
        if np.any(pts[i] != pts[keep[-1]]):
            keep.append(i)
    if len(keep) > 1 and np.all(pts[keep[-1]] == pts[keep[0]]):
        keep.pop()
    return pts[keep], float(r)


def area(P: float, length: float, width: float) -> float:
    """Exact area |S| = |K| + r_c perimeter(K) + pi r_c^2 of the rounded shape.

    Rectangle core: |K| = 4ab, perimeter 4(a + b). Hexagon core: |K| = 4ah - 2h^2, perimeter
    4(a - h) + 4 sqrt(2) h. (The friction and the cluster sizes use the bounding box L*w.)
    """
    P, length, width = validate_shape(P, length, width)
    vx, vy, _, _, r = _layout(P, length, width)
    x2, y2 = np.roll(vx, -1), np.roll(vy, -1)
    k_area = 0.5 * float(np.sum(vx * y2 - x2 * vy))
    perim = float(np.sum(np.hypot(x2 - vx, y2 - vy)))
    return k_area + r * perim + math.pi * r * r


def outline(P: float, length: float, width: float, n_arc: int = 16) -> np.ndarray:
    """Closed outline of the shape (body frame, counter-clockwise), for plotting.

    Each rounded corner is an arc of radius r_c around a core vertex, from the normal of the
    edge before to the normal of the edge after, with ``n_arc`` segments per quarter turn.
    Returns ndarray (m, 2), first point repeated at the end. At r_c = 0 the core polygon.
    """
    P, length, width = validate_shape(P, length, width)
    if int(n_arc) < 1:
        raise ValueError(f"n_arc = {n_arc} must be a positive integer")
    vx, vy, nx, ny, r = _layout(P, length, width)
    n = len(vx)
    out = []
    for i in range(n):
        if r == 0.0:
            out.append((vx[i], vy[i]))
            continue
        a0 = math.atan2(ny[i - 1], nx[i - 1])
        a1 = math.atan2(ny[i], nx[i])
        turn = (a1 - a0) % (2.0 * math.pi)
        m = max(1, math.ceil(int(n_arc) * turn / (0.5 * math.pi)))
        for j in range(m + 1):
            t = a0 + turn * j / m
            out.append((vx[i] + r * math.cos(t), vy[i] + r * math.sin(t)))
    pts = np.asarray(out, dtype=float)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 0.0, axis=1)
    pts = pts[keep]
    return np.vstack([pts, pts[:1]])
