"""Contact geometry and pair forces between two agents of the same pointiness P and width w.

Contract (team brief, "Contact kernels"; ``shared/MODEL.md``, "Contact forces")
-------------------------------------------------------------------------------
An agent is (x, y, theta, L); its shape is the core polygon of :mod:`microdomains.shapes`
rounded by r_c. For a pair (a, b):

- ``separation`` = signed distance between the two *shapes*: core distance - 2 r_c when the
  cores are apart (exact), (core penetration depth, negative) - 2 r_c when they intersect
  (the SAT depth; the blend of step 5 does not change it).
- a manifold: one unit normal n from a to b and k in {0, 1, 2} points with overlaps
  delta_k = 2 r_c - s_k > 0, s_k = core separation at that point along n. Face-to-face
  contacts carry two points. k = 0 when the shapes are apart or just touch.
- force on b: sum_k E sqrt(w) delta_k^{3/2} n (on a: minus it); torques from the lever arms
  (contact point - agent centre) x force.

Kernels (numba, callable from other njit code; inputs assumed valid)::

    contact_kernel(P, w, xa, ya, ta, La, xb, yb, tb, Lb, pts) -> (k, separation, nx, ny, ov0, ov1)
    pair_force_kernel(P, w, E, xa, ya, ta, La, xb, yb, tb, Lb)
        -> (fbx, fby, torque_a, torque_b, delta_max)
    separation_pairs(P, w, x, y, theta, length, i, j) -> (m,) separations

and the same two kernels taking each agent's precomputed orientation (cos theta, sin theta)
instead of theta (no trigonometry per pair; the simulator computes them once per agent)::

    contact_kernel_uv(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, pts)
    pair_force_kernel_uv(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb)

The theta kernels are thin wrappers of the uv kernels (identical results for
(ca, sa) = (cos ta, sin ta)). Python entry points :func:`manifold` and :func:`pair_force`
validate their input.

Algorithm (Box2D v3 style, everything in a's body frame to limit round-off)
---------------------------------------------------------------------------
1. Cores in the kernel layout of :func:`microdomains.shapes.core_layout` (analytic normals,
   zero-length edges kept so the segment's tips are separating axes too).
2. SAT: for each face of a, the least separation of b's vertices along its normal, and vice
   versa. s = the largest. The reference face is a's best face unless b's is better by more
   than ``TIE_BIAS`` (deterministic choice at ties such as exactly parallel faces). Both cores
   are centrally symmetric, so antiparallel faces i and i + n/2 share one support evaluation
   (the scalar path evaluates n/2 axes per polygon; same values bitwise).
3. s > 0 (cores apart): the exact core distance d is the smallest segment-segment distance
   between the reference face and the incident polygon's (non-degenerate) edges at its support
   vertex (the optimum of the concave support-gap function lies next to the best face normal).
   d >= 2 r_c: no contact. Closest features vertex-vertex: one point, normal along them.
4. Face contact (s > 0, closest features not vertex-vertex) or intersecting cores with a
   single candidate axis: the incident face (the most anti-parallel face of the other polygon)
   is clipped to the side planes of the reference face; each end with s_k < 2 r_c is a
   manifold point, placed midway between the surfaces. Clipped pieces shorter than
   ``LEN_EPS`` * w count as one point.
5. Intersecting cores (s < -``LEN_EPS`` w) with several candidate axes within the window
   omega = ``BLEND_WINDOW`` * w * |1 - P| of the best: a hard choice would flip the normal (and
   the torque) as the best axis changes, e.g. two sharp P = 2 apexes pressed together, where
   both 45-degree flanks tie. Instead every face c of either polygon with s_c > s - omega (and
   normal within 120 degrees of the best, ``BLEND_COS_MIN``) gets the weight
   u_c = (1 - (s - s_c) / omega)^2 (C1; = 1 at the best axis, = 0 at the window's edge),
   W_c = u_c / sum u (the face separations are those of step 2, not recomputed). Its
   manifold M_c (step 4 with face c as reference) is computed, and

   - normal n = normalise(sum_c W_c n_c);
   - separation: unchanged, the exact SAT depth s - 2 r_c (continuous: a max of continuous
     functions). Disjoint shapes are never blended (their cores are apart, step 3);
   - two points: the points of every M_c, ordered along the tangent of n, go to a "low" and a
     "high" slot (a single point half to each) with weights g = W_c delta^{3/2}; a slot's
     point is the g-weighted mean, its overlap (sum g)^{2/3} (coincident slots merge).

   With the force law delta^{3/2} the blended force is (sum_c W_c F_c) along n and the torques
   are the W-weighted lever-arm torques of the M_c, whatever the slot assignment: both are
   continuous through the tie, and a mirror-symmetric pair (apex on apex) gets the axial
   normal and no torque. The window shrinks to 0 at P = 1 (|1 - P| = 1 - 2 r_c / w): the
   rounding makes rounded shapes smooth while their cores are apart, the candidate axes of the
   thin polygons at P = 1 +- eps differ from the rod's, and the shape family stays continuous
   in P at P = 1 (cores of rods intersect only at overlaps >= w). Degenerate
   (|sum W_c n_c| < ``BLEND_MIN_NORM``, e.g. a cross with coincident centres): the hard choice
   of step 4.

Continuity: as a face rotates through parallel both clipped ends stay points and their
overlaps change by (angle * face length), so the force changes continuously; at a tie the
two reference choices give the same two points (and inside the blend window they are
blended). Known discontinuities: a face of length -> 0 (P -> 1 tips, hexagon flats at L -> w)
carries two coincident points until it is shorter than ``LEN_EPS`` * w, then one; a switch
of the incident face (relative angle 22.5 deg at P > 1, 45 deg at P < 1); with r_c > 0, the
passage of the cores from apart (distance normal) to intersecting (SAT normal) at overlap
2 r_c, unless the pair is symmetric.

P = 1 uses a scalar segment-segment fast path (:func:`_contact_rod`) that implements the same
algorithm for cores apart (intersecting segments, a deep overlap >= w, go to the general
path) and is tested against the general path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from microdomains._jit import njit
from microdomains.shapes import MAX_VERTICES, core_layout, validate_shape

__all__ = [
    "contact_kernel",
    "contact_kernel_uv",
    "pair_force_kernel",
    "pair_force_kernel_uv",
    "separation_pairs",
    "contact_general_kernel",
    "contact_reference_kernel",
    "Manifold",
    "manifold",
    "pair_force",
    "TIE_BIAS",
    "LEN_EPS",
    "DIST_EPS",
    "BLEND_WINDOW",
    "BLEND_COS_MIN",
    "BLEND_MIN_NORM",
]

#: reference-face tie-break, relative to w: b's face is the reference only if its separation
#: exceeds a's by more than TIE_BIAS * w (round-off at exactly parallel faces is ~1e-16 w)
TIE_BIAS = 1e-10
#: edges / clipped pieces shorter than LEN_EPS * w are treated as a point
LEN_EPS = 1e-12
#: below DIST_EPS * w a vertex-vertex direction is not normalised; the face normal is used
DIST_EPS = 1e-12
#: intersecting cores: SAT axes whose separation is within BLEND_WINDOW * w * |1 - P| of the
#: best are blended (step 5). Trade-off: a wider window moves the normal further from the SAT
#: axis but turns the torque reversal at a tie into a softer slope (a sharp apex pair of
#: newborns at a_d = 4 crosses the window within a relative rotation of ~ +-BLEND_WINDOW rad)
BLEND_WINDOW = 0.05
#: only axes within 120 degrees of the best axis are blended (cos > BLEND_COS_MIN)
BLEND_COS_MIN = -0.5
#: blended normals shorter than this (opposing axes, e.g. crossed agents with coincident
#: centres) are degenerate: the hard SAT choice is used
BLEND_MIN_NORM = 0.25

_INV_SQRT2 = 1.0 / math.sqrt(2.0)
#: numba IR inlining for the small helpers on the hot path: LLVM leaves them as calls (long
#: argument lists, tuple returns), which cost 10-25 % of a pair evaluation (benchmarks/
#: bench_contact.py); the large bodies (_contact_poly, _blend_poly, _blend_face) stay calls
_INLINE = "always"


# ---------------------------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------------------------
@njit
def _clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(inline=_INLINE)
def _segment_closest(p1x, p1y, q1x, q1y, p2x, p2y, q2x, q2y, eps2):
    """Closest points of segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision, 5.1.9).

    Returns (dist^2, s, t, c1x, c1y, c2x, c2y); c1 = p1 + s (q1 - p1), c2 = p2 + t (q2 - p2).
    Segments with squared length <= eps2 are points (s or t = 0). Parallel segments: s from
    the projection of p2's end that overlaps, so a shared overlap gives an interior point.
    """
    d1x = q1x - p1x
    d1y = q1y - p1y
    d2x = q2x - p2x
    d2y = q2y - p2y
    rx = p1x - p2x
    ry = p1y - p2y
    a = d1x * d1x + d1y * d1y
    e = d2x * d2x + d2y * d2y
    f = d2x * rx + d2y * ry
    if a <= eps2 and e <= eps2:
        s = 0.0
        t = 0.0
    elif a <= eps2:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry
        if e <= eps2:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = d1x * d2x + d1y * d2y
            denom = a * e - b * b
            if denom > 1e-14 * a * e:
                s = _clamp01((b * f - c * e) / denom)
            else:
                # parallel: take the middle of the overlap of the projections (if any)
                s0 = _clamp01(-c / a)
                s1 = _clamp01((b - c) / a)
                s = 0.5 * (s0 + s1)
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    c1x = p1x + s * d1x
    c1y = p1y + s * d1y
    c2x = p2x + t * d2x
    c2y = p2y + t * d2y
    dx = c2x - c1x
    dy = c2y - c1y
    return dx * dx + dy * dy, s, t, c1x, c1y, c2x, c2y


@njit
def _max_separation(vx, vy, nx, ny, oa, na, ob, nb):
    """SAT over the faces of polygon A (rows oa..oa+na) against polygon B (ob..ob+nb).

    Returns (best separation, face index of A, index of B's support vertex for that face).
    Strict comparisons: the first face wins a tie.
    """
    best = -np.inf
    bi = 0
    bj = 0
    for i in range(na):
        mx = nx[oa + i]
        my = ny[oa + i]
        ox = vx[oa + i]
        oy = vy[oa + i]
        smin = np.inf
        jmin = 0
        for j in range(nb):
            d = mx * (vx[ob + j] - ox) + my * (vy[ob + j] - oy)
            if d < smin:
                smin = d
                jmin = j
        if smin > best:
            best = smin
            bi = i
            bj = jmin
    return best, bi, bj


@njit
def _edge_len2(vx, vy, o, n, e):
    i = o + e
    j = o + (e + 1) % n
    dx = vx[j] - vx[i]
    dy = vy[j] - vy[i]
    return dx * dx + dy * dy


# ---------------------------------------------------------------------------------------------
# manifold from a chosen reference face (shared by the general and the rod path)
# ---------------------------------------------------------------------------------------------
@njit(inline=_INLINE)
def _clip(v1x, v1y, v2x, v2y, mx, my, w1x, w1y, w2x, w2y, reach, len_eps):
    """Clip the incident edge [w1, w2] to the side planes of the reference face [v1, v2].

    (mx, my) is the reference face's outward unit normal (tangent t = (-my, mx) along v1->v2),
    reach = r_ref + r_inc. Returns (k, p0x, p0y, d0, p1x, p1y, d1, ok): points midway between
    the surfaces and their overlaps d = reach - s, s = m . (c - v1); ok = False when the
    incident edge misses the reference face's slab entirely.
    """
    tx = -my
    ty = mx
    lref = tx * (v2x - v1x) + ty * (v2y - v1y)
    tau1 = tx * (w1x - v1x) + ty * (w1y - v1y)
    tau2 = tx * (w2x - v1x) + ty * (w2y - v1y)
    dtau = tau2 - tau1
    ulo = 0.0
    uhi = 1.0
    if dtau > len_eps:
        ulo = max(ulo, (0.0 - tau1) / dtau)
        uhi = min(uhi, (lref - tau1) / dtau)
    elif dtau < -len_eps:
        ulo = max(ulo, (lref - tau1) / dtau)
        uhi = min(uhi, (0.0 - tau1) / dtau)
    elif tau1 < -len_eps or tau1 > lref + len_eps:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    if ulo > uhi:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    ex = w2x - w1x
    ey = w2y - w1y
    c0x = w1x + ulo * ex
    c0y = w1y + ulo * ey
    c1x = w1x + uhi * ex
    c1y = w1y + uhi * ey
    s0 = mx * (c0x - v1x) + my * (c0y - v1y)
    s1 = mx * (c1x - v1x) + my * (c1y - v1y)
    d0 = reach - s0
    d1 = reach - s1
    p0x = c0x - 0.5 * s0 * mx
    p0y = c0y - 0.5 * s0 * my
    p1x = c1x - 0.5 * s1 * mx
    p1y = c1y - 0.5 * s1 * my
    if (uhi - ulo) * math.sqrt(ex * ex + ey * ey) <= len_eps:
        # one point: keep the deeper end
        if d1 > d0:
            p0x, p0y, d0 = p1x, p1y, d1
        if d0 > 0.0:
            return 1, p0x, p0y, d0, 0.0, 0.0, 0.0, True
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True
    if d0 > 0.0 and d1 > 0.0:
        return 2, p0x, p0y, d0, p1x, p1y, d1, True
    if d0 > 0.0:
        return 1, p0x, p0y, d0, 0.0, 0.0, 0.0, True
    if d1 > 0.0:
        return 1, p1x, p1y, d1, 0.0, 0.0, 0.0, True
    return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True


# ---------------------------------------------------------------------------------------------
# blending of nearly tied separating axes (intersecting cores; module docstring, step 5)
# ---------------------------------------------------------------------------------------------
@njit
def _blend_weight(s1, s, window):
    """u = (1 - (s1 - s) / window)^2 inside the window, 0 outside (C1 at both ends)."""
    u = (s1 - s) / window
    if u >= 1.0:
        return 0.0
    if u <= 0.0:
        return 1.0
    v = 1.0 - u
    return v * v


@njit
def _slot_add(acc, wt, k, p0x, p0y, d0, p1x, p1y, d1, tx, ty):
    """acc plus manifold (k points) with weight wt; acc = (g, g x, g y) (low, high slot).

    g = wt * delta^{3/2}; two points are ordered along the tangent (tx, ty); a single point
    goes half to each slot. acc is a 6-tuple (no scratch array: the blend allocates nothing).
    """
    if k == 0:
        return acc
    if k == 1:
        g = 0.5 * wt * d0 * math.sqrt(d0)
        return (acc[0] + g, acc[1] + g * p0x, acc[2] + g * p0y,
                acc[3] + g, acc[4] + g * p0x, acc[5] + g * p0y)
    if tx * p0x + ty * p0y > tx * p1x + ty * p1y:
        p0x, p0y, d0, p1x, p1y, d1 = p1x, p1y, d1, p0x, p0y, d0
    g0 = wt * d0 * math.sqrt(d0)
    g1 = wt * d1 * math.sqrt(d1)
    return (acc[0] + g0, acc[1] + g0 * p0x, acc[2] + g0 * p0y,
            acc[3] + g1, acc[4] + g1 * p1x, acc[5] + g1 * p1y)


_SLOTS0 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit
def _slot_finish(acc, separation, nx, ny, len_eps):
    """The blended manifold (k, separation, nx, ny, p0x, p0y, ov0, p1x, p1y, ov1)."""
    glo = acc[0]
    ghi = acc[3]
    if glo <= 0.0 and ghi <= 0.0:
        return 0, separation, nx, ny, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if glo <= 0.0:
        return 1, separation, nx, ny, acc[4] / ghi, acc[5] / ghi, math.pow(ghi, 2.0 / 3.0), \
            0.0, 0.0, 0.0
    if ghi <= 0.0:
        return 1, separation, nx, ny, acc[1] / glo, acc[2] / glo, math.pow(glo, 2.0 / 3.0), \
            0.0, 0.0, 0.0
    p0x = acc[1] / glo
    p0y = acc[2] / glo
    p1x = acc[4] / ghi
    p1y = acc[5] / ghi
    ex = p1x - p0x
    ey = p1y - p0y
    if ex * ex + ey * ey <= len_eps * len_eps:
        g = glo + ghi
        return 1, separation, nx, ny, (acc[1] + acc[4]) / g, (acc[2] + acc[5]) / g, \
            math.pow(g, 2.0 / 3.0), 0.0, 0.0, 0.0
    return 2, separation, nx, ny, p0x, p0y, math.pow(glo, 2.0 / 3.0), p1x, p1y, \
        math.pow(ghi, 2.0 / 3.0)


# ---------------------------------------------------------------------------------------------
# general path: two rounded convex polygons in a's body frame
# ---------------------------------------------------------------------------------------------
@njit
def _face_sep_arr(vx, vy, nx, ny, oa, i, ob, nb):
    """Least separation of polygon B's vertices (rows ob..ob+nb) along face i of A (row oa+i)."""
    mx = nx[oa + i]
    my = ny[oa + i]
    ox = vx[oa + i]
    oy = vy[oa + i]
    smin = np.inf
    for j in range(nb):
        d = mx * (vx[ob + j] - ox) + my * (vy[ob + j] - oy)
        if d < smin:
            smin = d
    return smin


@njit
def _face_manifold_arr(vx, vy, nx, ny, oref, nref, iref, oinc, ninc, reach, len_eps):
    """Step 4 (array version): clip the incident face to reference face ``iref``.

    Returns (k, p0x, p0y, d0, p1x, p1y, d1); overlaps along the reference face's normal.
    """
    r1 = oref + iref
    r2 = oref + (iref + 1) % nref
    v1x = vx[r1]
    v1y = vy[r1]
    mx = nx[r1]
    my = ny[r1]
    # incident face: the most anti-parallel face of the other polygon
    dmin = np.inf
    inc = 0
    for j in range(ninc):
        dd = mx * nx[oinc + j] + my * ny[oinc + j]
        if dd < dmin:
            dmin = dd
            inc = j
    i1 = oinc + inc
    i2 = oinc + (inc + 1) % ninc
    k, p0x, p0y, d0, p1x, p1y, d1, ok = _clip(
        v1x, v1y, vx[r2], vy[r2], mx, my, vx[i1], vy[i1], vx[i2], vy[i2], reach, len_eps
    )
    if ok:
        return k, p0x, p0y, d0, p1x, p1y, d1
    # incident face misses the slab (rare, deep overlaps): the support vertex alone
    smin = np.inf
    sup = 0
    for j in range(ninc):
        d = mx * (vx[oinc + j] - v1x) + my * (vy[oinc + j] - v1y)
        if d < smin:
            smin = d
            sup = j
    cx = vx[oinc + sup]
    cy = vy[oinc + sup]
    d0 = reach - smin
    if d0 > 0.0:
        return 1, cx - 0.5 * smin * mx, cy - 0.5 * smin * my, d0, 0.0, 0.0, 0.0
    return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit
def _contact_local(P, w, dx, dy, cs, sn, La, Lb, buf):
    """Contact of a (at the origin, theta = 0) and b (centre (dx, dy), angle phi), a's frame.

    (cs, sn) = (cos phi, sin phi). buf: float64 (4, 2 * MAX_VERTICES) scratch. Returns
    (k, separation, nx, ny, p0x, p0y, ov0, p1x, p1y, ov1), normal from a to b.
    """
    vx = buf[0]
    vy = buf[1]
    nx = buf[2]
    ny = buf[3]
    M = MAX_VERTICES
    na, ra = core_layout(P, La, w, vx, vy, nx, ny)
    nb, rb = core_layout(P, Lb, w, vx[M:], vy[M:], nx[M:], ny[M:])
    c = cs
    s = sn
    for j in range(M, M + nb):
        x = vx[j]
        y = vy[j]
        vx[j] = c * x - s * y + dx
        vy[j] = s * x + c * y + dy
        x = nx[j]
        y = ny[j]
        nx[j] = c * x - s * y
        ny[j] = s * x + c * y
    reach = ra + rb
    len_eps = LEN_EPS * w
    eps2 = len_eps * len_eps

    sa, ia, ja = _max_separation(vx, vy, nx, ny, 0, na, M, nb)
    sb, ib, jb = _max_separation(vx, vy, nx, ny, M, nb, 0, na)
    flip = sb > sa + TIE_BIAS * w
    if flip:
        oref, nref, iref, oinc, ninc, sup = M, nb, ib, 0, na, jb
    else:
        oref, nref, iref, oinc, ninc, sup = 0, na, ia, M, nb, ja
    sep_core = max(sa, sb)
    sgn = -1.0 if flip else 1.0

    r1 = oref + iref
    r2 = oref + (iref + 1) % nref
    v1x = vx[r1]
    v1y = vy[r1]
    v2x = vx[r2]
    v2y = vy[r2]
    mx = nx[r1]
    my = ny[r1]

    if sep_core > 0.0:
        # exact core distance: reference face vs the incident polygon's edges at its support
        # vertex (skipping zero-length edges)
        best2 = np.inf
        face2 = np.inf
        bvv = False
        bc1x = 0.0
        bc1y = 0.0
        bc2x = 0.0
        bc2y = 0.0
        e_next = sup
        for _ in range(ninc):
            if _edge_len2(vx, vy, oinc, ninc, e_next) > eps2:
                break
            e_next = (e_next + 1) % ninc
        e_prev = (sup - 1) % ninc
        for _ in range(ninc):
            if _edge_len2(vx, vy, oinc, ninc, e_prev) > eps2:
                break
            e_prev = (e_prev - 1) % ninc
        for e in (e_next, e_prev):
            i1 = oinc + e
            i2 = oinc + (e + 1) % ninc
            d2, ps, pt, c1x, c1y, c2x, c2y = _segment_closest(
                v1x, v1y, v2x, v2y, vx[i1], vy[i1], vx[i2], vy[i2], eps2
            )
            zero = _edge_len2(vx, vy, oinc, ninc, e) <= eps2
            vv = (ps <= 0.0 or ps >= 1.0) and (zero or pt <= 0.0 or pt >= 1.0)
            if not vv and d2 < face2:
                face2 = d2
            if d2 < best2:
                best2 = d2
                bvv = vv
                bc1x, bc1y, bc2x, bc2y = c1x, c1y, c2x, c2y
        d = math.sqrt(best2)
        separation = d - reach
        if d >= reach:
            if d > DIST_EPS * w:
                ux = sgn * (bc2x - bc1x) / d
                uy = sgn * (bc2y - bc1y) / d
            else:
                ux = sgn * mx
                uy = sgn * my
            return 0, separation, ux, uy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        # vertex-vertex unless a face reading of the closest pair ties (parallel edges)
        if bvv and face2 > best2 + 2.0 * d * len_eps + eps2 and d > DIST_EPS * w:
            ux = (bc2x - bc1x) / d
            uy = (bc2y - bc1y) / d
            px = 0.5 * (bc1x + bc2x) + 0.5 * (ra - rb) * ux
            py = 0.5 * (bc1y + bc2y) + 0.5 * (ra - rb) * uy
            return 1, separation, sgn * ux, sgn * uy, px, py, reach - d, 0.0, 0.0, 0.0
    else:
        separation = sep_core - reach
        # step 5: blend the candidate axes within the window
        window = BLEND_WINDOW * w * abs(1.0 - P)
        n1x = sgn * mx
        n1y = sgn * my
        su = 0.0
        sx = 0.0
        sy = 0.0
        cnt = 0
        if sep_core > -len_eps:
            window = 0.0  # touching to round-off: no blend (forces ~ LEN_EPS^1.5 anyway)
        for side in range(2 if window > 0.0 else 0):
            oA, nA, oB, nB, sg = (0, na, M, nb, 1.0) if side == 0 else (M, nb, 0, na, -1.0)
            for i in range(nA):
                cx = sg * nx[oA + i]
                cy = sg * ny[oA + i]
                if cx * n1x + cy * n1y > BLEND_COS_MIN:
                    u = _blend_weight(sep_core, _face_sep_arr(vx, vy, nx, ny, oA, i, oB, nB),
                                      window)
                    if u > 0.0:
                        su += u
                        sx += u * cx
                        sy += u * cy
                        cnt += 1
        h = math.sqrt(sx * sx + sy * sy)  # |sum| <= sum u: no overflow, no hypot needed
        if window > 0.0 and cnt >= 2 and h >= BLEND_MIN_NORM * su:
            bnx = sx / h
            bny = sy / h
            acc = _SLOTS0
            for side in range(2):
                oA, nA, oB, nB, sg = (0, na, M, nb, 1.0) if side == 0 else (M, nb, 0, na, -1.0)
                for i in range(nA):
                    cx = sg * nx[oA + i]
                    cy = sg * ny[oA + i]
                    if cx * n1x + cy * n1y > BLEND_COS_MIN:
                        sc = _face_sep_arr(vx, vy, nx, ny, oA, i, oB, nB)
                        u = _blend_weight(sep_core, sc, window)
                        if u > 0.0:
                            wt = u / su
                            k, p0x, p0y, d0, p1x, p1y, d1 = _face_manifold_arr(
                                vx, vy, nx, ny, oA, nA, i, oB, nB, reach, len_eps
                            )
                            acc = _slot_add(acc, wt, k, p0x, p0y, d0, p1x, p1y, d1, -bny,
                                            bnx)
            return _slot_finish(acc, separation, bnx, bny, len_eps)

    k, p0x, p0y, d0, p1x, p1y, d1 = _face_manifold_arr(
        vx, vy, nx, ny, oref, nref, iref, oinc, ninc, reach, len_eps
    )
    return k, separation, sgn * mx, sgn * my, p0x, p0y, d0, p1x, p1y, d1


# ---------------------------------------------------------------------------------------------
# production path: the same algorithm in scalar code (no arrays), vertices generated on demand
# ---------------------------------------------------------------------------------------------
@njit
def _params(P, L, w):
    """(hexagon?, a, b, c, r_c): rectangle half-sizes (a, b) or hexagon (a, h = b, c = a - h)."""
    if P <= 1.0:
        r = 0.5 * w * P
        return False, max(0.5 * L - r, 0.0), 0.5 * w * (1.0 - P), 0.0, r
    r = 0.5 * w * (2.0 - P)
    a = max(0.5 * L - r, 0.0)
    h = 0.5 * w * (P - 1.0)
    return True, a, h, max(a - h, 0.0), r


@njit
def _bvert(hexa, a, b, c, i):
    """Body-frame vertex i of the kernel layout (see :func:`shapes.core_layout`)."""
    if hexa:
        if i == 0:
            return a, 0.0
        if i == 1:
            return c, b
        if i == 2:
            return -c, b
        if i == 3:
            return -a, 0.0
        if i == 4:
            return -c, -b
        return c, -b
    if i == 0:
        return a, -b
    if i == 1:
        return a, b
    if i == 2:
        return -a, b
    return -a, -b


@njit
def _bnormal(hexa, i):
    """Body-frame outward unit normal of edge i (v_i -> v_{i+1})."""
    if hexa:
        s = _INV_SQRT2
        if i == 0:
            return s, s
        if i == 1:
            return 0.0, 1.0
        if i == 2:
            return -s, s
        if i == 3:
            return -s, -s
        if i == 4:
            return 0.0, -1.0
        return s, -s
    if i == 0:
        return 1.0, 0.0
    if i == 1:
        return 0.0, 1.0
    if i == 2:
        return -1.0, 0.0
    return 0.0, -1.0


@njit
def _bsupport(hexa, a, b, c, mx, my):
    """max over the core's vertices of m . v (body frame); the cores are centrally symmetric."""
    ax = abs(mx)
    ay = abs(my)
    if hexa:
        return max(a * ax, c * ax + b * ay)
    return a * ax + b * ay


@njit
def _vert(hexa, a, b, c, cs, sn, tx, ty, i):
    x, y = _bvert(hexa, a, b, c, i)
    return cs * x - sn * y + tx, sn * x + cs * y + ty


@njit
def _face_normal(hA, csA, snA, i):
    """Outward unit normal of face i of A in the common frame ((csA, snA) = A's orientation)."""
    bx, by = _bnormal(hA, i)
    return csA * bx - snA * by, snA * bx + csA * by


@njit
def _sat_axis(hA, aA, bA, cA, csA, snA, txA, tyA, i, hB, aB, bB, cB, csB, snB, txB, tyB):
    """Separations of B from face i of A and from its antiparallel twin, face i + n/2.

    Face i: n_i . (t_B - t_A) - offset_i - h_B(-n_i). Both cores are centrally symmetric
    (v_{i + n/2} = -v_i, n_{i + n/2} = -n_i), so the twin has the same offset and
    h_B(n_i) = h_B(-n_i): sep_twin = -n_i . (t_B - t_A) - offset_i - h_B(-n_i). One support
    evaluation per pair of faces; both values are bitwise those of the face-by-face formula
    (negation is exact).
    """
    bx, by = _bnormal(hA, i)
    qx, qy = _bvert(hA, aA, bA, cA, i)
    off = bx * qx + by * qy
    mx = csA * bx - snA * by
    my = snA * bx + csA * by
    hb = _bsupport(hB, aB, bB, cB, csB * mx + snB * my, -snB * mx + csB * my)
    p = mx * (txB - txA) + my * (tyB - tyA)
    return p - off - hb, -p - off - hb


@njit(inline=_INLINE)
def _sat_faces(hA, aA, bA, cA, csA, snA, txA, tyA, hB, aB, bB, cB, csB, snB, txB, tyB):
    """Separations of B from every face of A in layout order: a 6-tuple (rectangles: faces
    0..3, padded with -inf, which never wins a max)."""
    f0, f0t = _sat_axis(hA, aA, bA, cA, csA, snA, txA, tyA, 0, hB, aB, bB, cB, csB, snB, txB,
                        tyB)
    f1, f1t = _sat_axis(hA, aA, bA, cA, csA, snA, txA, tyA, 1, hB, aB, bB, cB, csB, snB, txB,
                        tyB)
    if hA:
        f2, f2t = _sat_axis(hA, aA, bA, cA, csA, snA, txA, tyA, 2, hB, aB, bB, cB, csB, snB,
                            txB, tyB)
        return (f0, f1, f2, f0t, f1t, f2t)
    return (f0, f1, f0t, f1t, -np.inf, -np.inf)


@njit
def _sat_best(seps):
    """max over the faces of :func:`_sat_faces`; first face wins ties.

    Returns (sep, i, second): ``second`` = the second largest face separation (for the
    blend's quick exclusion).
    """
    best = -np.inf
    second = -np.inf
    bi = 0
    for i in range(6):
        sep = seps[i]
        if sep > best:
            second = best
            best = sep
            bi = i
        elif sep > second:
            second = sep
    return best, bi, second


@njit
def _edge_zero(hexa, a, b, c, e, eps):
    """Is edge e of the layout shorter than eps (analytically: tips at b = 0, flats at c = 0)?"""
    if hexa:
        if e == 1 or e == 4:
            return 2.0 * c <= eps
        return False
    if e == 0 or e == 2:
        return 2.0 * b <= eps
    return 2.0 * a <= eps


@njit
def _incident_face(hexa, bx, by):
    """Face whose body-frame normal is the most anti-parallel to (bx, by); first face wins
    ties. Antiparallel twins (faces j, j + n/2) have opposite dot products (exactly)."""
    q0x, q0y = _bnormal(hexa, 0)
    q1x, q1y = _bnormal(hexa, 1)
    d0 = bx * q0x + by * q0y
    d1 = bx * q1x + by * q1y
    if hexa:
        q2x, q2y = _bnormal(hexa, 2)
        d2 = bx * q2x + by * q2y
        dots = (d0, d1, d2, -d0, -d1, -d2)
    else:
        dots = (d0, d1, -d0, -d1, np.inf, np.inf)
    dmin = np.inf
    inc = 0
    for j in range(6):
        if dots[j] < dmin:
            dmin = dots[j]
            inc = j
    return inc


@njit(inline=_INLINE)
def _face_manifold_poly(v1x, v1y, v2x, v2y, mx, my, hI, aI, bI, cI, csI, snI, txI, tyI, n,
                        reach, len_eps):
    """Step 4 (scalar version): clip the incident polygon's face to the reference face
    [v1, v2] with outward normal m. Returns (k, p0x, p0y, d0, p1x, p1y, d1)."""
    # incident face: most anti-parallel normal of the other polygon (in its body frame)
    inc = _incident_face(hI, csI * mx + snI * my, -snI * mx + csI * my)
    w1x, w1y = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, inc)
    w2x, w2y = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, (inc + 1) % n)
    k, p0x, p0y, d0, p1x, p1y, d1, ok = _clip(
        v1x, v1y, v2x, v2y, mx, my, w1x, w1y, w2x, w2y, reach, len_eps
    )
    if ok:
        return k, p0x, p0y, d0, p1x, p1y, d1
    smin = np.inf
    for j in range(n):
        ux, uy = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, j)
        d = mx * (ux - v1x) + my * (uy - v1y)
        if d < smin:
            smin = d
            w1x, w1y = ux, uy
    d0 = reach - smin
    if d0 > 0.0:
        return 1, w1x - 0.5 * smin * mx, w1y - 0.5 * smin * my, d0, 0.0, 0.0, 0.0
    return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(inline=_INLINE)
def _blend_axis(side, i, sep_core, window, fa, fb, ha, hb, cs, sn, n1x, n1y):
    """(u, cx, cy): blend weight of face i of a (side 0) or of b (side 1) and its normal
    oriented from a to b; u = 0 outside the window or more than 120 degrees from the best
    axis n1 (the normal is then not needed: faces far outside the window skip it)."""
    sc = fa[i] if side == 0 else fb[i]
    if sep_core - sc >= 2.0 * window:
        return 0.0, 0.0, 0.0  # u >= 2 whatever the rounding: skip the division
    if side == 0:
        cx, cy = _face_normal(ha, 1.0, 0.0, i)
    else:
        cx, cy = _face_normal(hb, cs, sn, i)
        cx = -cx
        cy = -cy
    u = _blend_weight(sep_core, sc, window)
    if u > 0.0 and cx * n1x + cy * n1y > BLEND_COS_MIN:
        return u, cx, cy
    return 0.0, cx, cy


@njit
def _blend_face(acc, side, i, wt, ha, aa, ba, ca, hb, ab, bb, cb, cs, sn, dx, dy, n, reach,
                len_eps, tx, ty):
    """acc plus the manifold with face i of a (side 0) or of b (side 1) as the reference,
    weighted by wt (:func:`_slot_add`, slots ordered along the tangent (tx, ty))."""
    j = i + 1 if i + 1 < n else 0
    if side == 0:
        v1x, v1y = _bvert(ha, aa, ba, ca, i)
        v2x, v2y = _bvert(ha, aa, ba, ca, j)
        mx, my = _face_normal(ha, 1.0, 0.0, i)
        hI, aI, bI, cI, csI, snI, txI, tyI = hb, ab, bb, cb, cs, sn, dx, dy
    else:
        v1x, v1y = _vert(hb, ab, bb, cb, cs, sn, dx, dy, i)
        v2x, v2y = _vert(hb, ab, bb, cb, cs, sn, dx, dy, j)
        mx, my = _face_normal(hb, cs, sn, i)
        hI, aI, bI, cI, csI, snI, txI, tyI = ha, aa, ba, ca, 1.0, 0.0, 0.0, 0.0
    k, p0x, p0y, d0, p1x, p1y, d1 = _face_manifold_poly(
        v1x, v1y, v2x, v2y, mx, my, hI, aI, bI, cI, csI, snI, txI, tyI, n, reach, len_eps
    )
    return _slot_add(acc, wt, k, p0x, p0y, d0, p1x, p1y, d1, tx, ty)


@njit
def _blend_poly(w, window, ha, aa, ba, ca, hb, ab, bb, cb, cs, sn, dx, dy, n, reach, sep_core,
                n1x, n1y, fa, fb):
    """Step 5 (scalar version): (done, manifold). done = False when fewer than two axes are
    in the window or the blend is degenerate; the caller then takes the hard choice.

    fa, fb: the face separations of SAT (:func:`_sat_faces`, b from a's faces and a from b's;
    rectangles padded with -inf, never in the window); window > 0 and
    sep_core <= -LEN_EPS * w (checked by the caller). The candidates are summed in the order
    (a's faces, then b's, each ascending); the first two are remembered, so the common case
    (two axes in the window) computes their two manifolds without a second pass.
    """
    su = 0.0
    sx = 0.0
    sy = 0.0
    cnt = 0
    side0 = 0
    i0 = 0
    u0 = 0.0
    side1 = 0
    i1 = 0
    u1 = 0.0
    for side in range(2):
        for i in range(6):
            u, cx, cy = _blend_axis(side, i, sep_core, window, fa, fb, ha, hb, cs, sn, n1x, n1y)
            if u > 0.0:
                su += u
                sx += u * cx
                sy += u * cy
                if cnt == 0:
                    side0, i0, u0 = side, i, u
                elif cnt == 1:
                    side1, i1, u1 = side, i, u
                cnt += 1
    h = math.sqrt(sx * sx + sy * sy)  # |sum| <= sum u: no overflow, no hypot needed
    if cnt < 2 or h < BLEND_MIN_NORM * su:
        return False, (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    bnx = sx / h
    bny = sy / h
    len_eps = LEN_EPS * w
    acc = _SLOTS0
    if cnt == 2:
        acc = _blend_face(acc, side0, i0, u0 / su, ha, aa, ba, ca, hb, ab, bb, cb, cs, sn, dx,
                          dy, n, reach, len_eps, -bny, bnx)
        acc = _blend_face(acc, side1, i1, u1 / su, ha, aa, ba, ca, hb, ab, bb, cb, cs, sn, dx,
                          dy, n, reach, len_eps, -bny, bnx)
    else:
        for side in range(2):
            for i in range(6):
                u, _, _ = _blend_axis(side, i, sep_core, window, fa, fb, ha, hb, cs, sn, n1x,
                                      n1y)
                if u > 0.0:
                    acc = _blend_face(acc, side, i, u / su, ha, aa, ba, ca, hb, ab, bb, cb, cs,
                                      sn, dx, dy, n, reach, len_eps, -bny, bnx)
    return True, _slot_finish(acc, sep_core - reach, bnx, bny, len_eps)


@njit
def _contact_poly(P, w, dx, dy, cs, sn, La, Lb):
    """Scalar version of :func:`_contact_local` (same algorithm, no scratch arrays)."""
    ha, aa, ba, ca, ra = _params(P, La, w)
    hb, ab, bb, cb, rb = _params(P, Lb, w)
    n = 6 if ha else 4
    reach = ra + rb
    len_eps = LEN_EPS * w
    eps2 = len_eps * len_eps
    fa = _sat_faces(ha, aa, ba, ca, 1.0, 0.0, 0.0, 0.0, hb, ab, bb, cb, cs, sn, dx, dy)
    fb = _sat_faces(hb, ab, bb, cb, cs, sn, dx, dy, ha, aa, ba, ca, 1.0, 0.0, 0.0, 0.0)
    sa, ia, sa2 = _sat_best(fa)
    sb, ib, sb2 = _sat_best(fb)
    flip = sb > sa + TIE_BIAS * w
    if flip:
        hR, aR, bR, cR, csR, snR, txR, tyR, iref = hb, ab, bb, cb, cs, sn, dx, dy, ib
        hI, aI, bI, cI, csI, snI, txI, tyI = ha, aa, ba, ca, 1.0, 0.0, 0.0, 0.0
        rR, rI = rb, ra
        sgn = -1.0
    else:
        hR, aR, bR, cR, csR, snR, txR, tyR, iref = ha, aa, ba, ca, 1.0, 0.0, 0.0, 0.0, ia
        hI, aI, bI, cI, csI, snI, txI, tyI = hb, ab, bb, cb, cs, sn, dx, dy
        rR, rI = ra, rb
        sgn = 1.0
    sep_core = max(sa, sb)
    v1x, v1y = _vert(hR, aR, bR, cR, csR, snR, txR, tyR, iref)
    v2x, v2y = _vert(hR, aR, bR, cR, csR, snR, txR, tyR, (iref + 1) % n)
    qx, qy = _bnormal(hR, iref)
    mx = csR * qx - snR * qy
    my = snR * qx + csR * qy

    if sep_core > 0.0:
        # support vertex of the incident polygon in -m (first minimum, as the array version)
        sup = 0
        smin = np.inf
        for j in range(n):
            ux, uy = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, j)
            d = mx * ux + my * uy
            if d < smin:
                smin = d
                sup = j
        e_next = sup
        for _ in range(n):
            if not _edge_zero(hI, aI, bI, cI, e_next, len_eps):
                break
            e_next = (e_next + 1) % n
        e_prev = (sup - 1) % n
        for _ in range(n):
            if not _edge_zero(hI, aI, bI, cI, e_prev, len_eps):
                break
            e_prev = (e_prev - 1) % n
        best2 = np.inf
        face2 = np.inf
        bvv = False
        bc1x = 0.0
        bc1y = 0.0
        bc2x = 0.0
        bc2y = 0.0
        for e in (e_next, e_prev):
            w1x, w1y = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, e)
            w2x, w2y = _vert(hI, aI, bI, cI, csI, snI, txI, tyI, (e + 1) % n)
            d2, ps, pt, c1x, c1y, c2x, c2y = _segment_closest(
                v1x, v1y, v2x, v2y, w1x, w1y, w2x, w2y, eps2
            )
            zero = _edge_zero(hI, aI, bI, cI, e, len_eps)
            vv = (ps <= 0.0 or ps >= 1.0) and (zero or pt <= 0.0 or pt >= 1.0)
            if not vv and d2 < face2:
                face2 = d2
            if d2 < best2:
                best2 = d2
                bvv = vv
                bc1x, bc1y, bc2x, bc2y = c1x, c1y, c2x, c2y
        d = math.sqrt(best2)
        separation = d - reach
        if d >= reach:
            if d > DIST_EPS * w:
                return 0, separation, sgn * (bc2x - bc1x) / d, sgn * (bc2y - bc1y) / d, \
                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            return 0, separation, sgn * mx, sgn * my, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        # vertex-vertex unless a face reading of the closest pair ties (parallel edges)
        if bvv and face2 > best2 + 2.0 * d * len_eps + eps2 and d > DIST_EPS * w:
            ux = (bc2x - bc1x) / d
            uy = (bc2y - bc1y) / d
            px = 0.5 * (bc1x + bc2x) + 0.5 * (rR - rI) * ux
            py = 0.5 * (bc1y + bc2y) + 0.5 * (rR - rI) * uy
            return 1, separation, sgn * ux, sgn * uy, px, py, reach - d, 0.0, 0.0, 0.0
    else:
        separation = sep_core - reach
        # runner-up over all faces of both polygons; no blend when it is outside the window
        s2 = max(min(sa, sb), sa2, sb2)
        window = BLEND_WINDOW * w * abs(1.0 - P)
        # window = 0 at P = 1; touching to round-off: no blend (forces ~ LEN_EPS^1.5 anyway)
        if sep_core - s2 < window and sep_core <= -len_eps:
            done, res = _blend_poly(w, window, ha, aa, ba, ca, hb, ab, bb, cb, cs, sn, dx, dy,
                                    n, reach, sep_core, sgn * mx, sgn * my, fa, fb)
            if done:
                return res

    k, p0x, p0y, d0, p1x, p1y, d1 = _face_manifold_poly(
        v1x, v1y, v2x, v2y, mx, my, hI, aI, bI, cI, csI, snI, txI, tyI, n, reach, len_eps
    )
    return k, separation, sgn * mx, sgn * my, p0x, p0y, d0, p1x, p1y, d1


@njit
def _to_world(xa, ya, ca, sa, res):
    """Manifold from a's body frame to the world frame ((ca, sa) = a's orientation)."""
    k, sep, ux, uy, p0x, p0y, d0, p1x, p1y, d1 = res
    c = ca
    s = sa
    return (
        k, sep, c * ux - s * uy, s * ux + c * uy,
        xa + c * p0x - s * p0y, ya + s * p0x + c * p0y, d0,
        xa + c * p1x - s * p1y, ya + s * p1x + c * p1y, d1,
    )


@njit
def _relative(xa, ya, ca, sa, xb, yb, cb, sb):
    """b in a's body frame: (dx, dy, cos phi, sin phi), phi = theta_b - theta_a."""
    ex = xb - xa
    ey = yb - ya
    return ca * ex + sa * ey, -sa * ex + ca * ey, ca * cb + sa * sb, ca * sb - sa * cb


@njit(inline=_INLINE)
def _contact_world(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, path):
    """Contact in the world frame. path: 0 = production (P = 1 fast path, else the scalar
    general path), 1 = scalar general path for every P, 2 = array reference."""
    dx, dy, cs, sn = _relative(xa, ya, ca, sa, xb, yb, cb, sb)
    if path == 0 and P == 1.0:
        res = _contact_rod(w, dx, dy, cs, sn, La, Lb)
    elif path <= 1:
        res = _contact_poly(P, w, dx, dy, cs, sn, La, Lb)
    else:
        buf = np.empty((4, 2 * MAX_VERTICES))
        res = _contact_local(P, w, dx, dy, cs, sn, La, Lb, buf)
    return _to_world(xa, ya, ca, sa, res)


# ---------------------------------------------------------------------------------------------
# P = 1 fast path: segment-segment, scalar code, same algorithm as the general path
# ---------------------------------------------------------------------------------------------
@njit
def _rod_end(h, cs, sn, tx, ty, i):
    """Vertex i of a segment's layout (v0 = v1 = +end, v2 = v3 = -end) in a's frame."""
    if i <= 1:
        return tx + h * cs, ty + h * sn
    return tx - h * cs, ty - h * sn


@njit(inline=_INLINE)
def _contact_rod(w, dx, dy, cs, sn, La, Lb):
    """Rods (P = 1) in a's frame: a = segment [-ha, ha] x {0}, b centre (dx, dy), angle phi,
    (cs, sn) = (cos phi, sin phi).

    The general algorithm on the P = 1 layout (4 faces: +tip, side, -tip, side) in closed
    form: same faces, order and tie-breaks as :func:`_contact_poly`, so the same result to
    round-off; the exact core distance is the segment-segment distance. Crossing segments
    (cores intersect: overlap >= w, rare) are handed to the general path (blend, step 5).
    """
    r = 0.5 * w
    reach = w
    ha = max(0.5 * La - r, 0.0)
    hb = max(0.5 * Lb - r, 0.0)
    len_eps = LEN_EPS * w
    # SAT, a's faces: normals (1,0), (0,1), (-1,0), (0,-1)
    tip = ha + hb * abs(cs)
    side = hb * abs(sn)
    sa = dx - tip
    ia = 0
    if dy - side > sa:
        sa = dy - side
        ia = 1
    if -dx - tip > sa:
        sa = -dx - tip
        ia = 2
    if -dy - side > sa:
        sa = -dy - side
        ia = 3
    # b's faces: normals u, u_perp, -u, -u_perp (u = (cs, sn), u_perp = (-sn, cs))
    du = cs * dx + sn * dy
    dp = -sn * dx + cs * dy
    tip = hb + ha * abs(cs)
    side = ha * abs(sn)
    sb = -du - tip
    ib = 0
    if -dp - side > sb:
        sb = -dp - side
        ib = 1
    if du - tip > sb:
        sb = du - tip
        ib = 2
    if dp - side > sb:
        sb = dp - side
        ib = 3
    sep_core = max(sa, sb)
    if sep_core <= 0.0:
        return _contact_poly(1.0, w, dx, dy, cs, sn, La, Lb)
    flip = sb > sa + TIE_BIAS * w
    if flip:
        # reference = b, incident = a (a's frame seen from b: keep a's-frame coordinates)
        hR, csR, snR, txR, tyR, iref = hb, cs, sn, dx, dy, ib
        hI, csI, snI, txI, tyI = ha, 1.0, 0.0, 0.0, 0.0
        sgn = -1.0
    else:
        hR, csR, snR, txR, tyR, iref = ha, 1.0, 0.0, 0.0, 0.0, ia
        hI, csI, snI, txI, tyI = hb, cs, sn, dx, dy
        sgn = 1.0
    v1x, v1y = _rod_end(hR, csR, snR, txR, tyR, iref)
    v2x, v2y = _rod_end(hR, csR, snR, txR, tyR, (iref + 1) % 4)
    if iref == 0:
        mx, my = csR, snR
    elif iref == 1:
        mx, my = -snR, csR
    elif iref == 2:
        mx, my = -csR, -snR
    else:
        mx, my = snR, -csR
    # incident segment ends
    e1x, e1y = _rod_end(hI, csI, snI, txI, tyI, 0)
    e2x, e2y = _rod_end(hI, csI, snI, txI, tyI, 2)

    # cores apart: exact segment-segment distance
    d2, ps, pt, c1x, c1y, c2x, c2y = _segment_closest(
        v1x, v1y, v2x, v2y, e1x, e1y, e2x, e2y, len_eps * len_eps
    )
    d = math.sqrt(d2)
    separation = d - reach
    if d >= reach:
        if d > DIST_EPS * w:
            return 0, separation, sgn * (c2x - c1x) / d, sgn * (c2y - c1y) / d, \
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        return 0, separation, sgn * mx, sgn * my, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    inc_vertex = 2.0 * hI <= len_eps or pt <= 0.0 or pt >= 1.0
    if (ps <= 0.0 or ps >= 1.0) and inc_vertex and d > DIST_EPS * w:
        ux = (c2x - c1x) / d
        uy = (c2y - c1y) / d
        return 1, separation, sgn * ux, sgn * uy, 0.5 * (c1x + c2x), 0.5 * (c1y + c2y), \
            reach - d, 0.0, 0.0, 0.0
    # incident face: the most anti-parallel of the incident rod's normals u, u_perp, -u, -u_perp
    bu = csI * mx + snI * my
    bp = -snI * mx + csI * my
    dmin = bu
    inc = 0
    if bp < dmin:
        dmin = bp
        inc = 1
    if -bu < dmin:
        dmin = -bu
        inc = 2
    if -bp < dmin:
        inc = 3
    w1x, w1y = _rod_end(hI, csI, snI, txI, tyI, inc)
    w2x, w2y = _rod_end(hI, csI, snI, txI, tyI, (inc + 1) % 4)
    k, p0x, p0y, d0, p1x, p1y, d1, ok = _clip(
        v1x, v1y, v2x, v2y, mx, my, w1x, w1y, w2x, w2y, reach, len_eps
    )
    if not ok:
        # the incident end nearest the reference face's plane
        s1 = mx * (e1x - v1x) + my * (e1y - v1y)
        s2 = mx * (e2x - v1x) + my * (e2y - v1y)
        if s2 < s1:
            s1, e1x, e1y = s2, e2x, e2y
        d0 = reach - s1
        if d0 > 0.0:
            return 1, separation, sgn * mx, sgn * my, e1x - 0.5 * s1 * mx, \
                e1y - 0.5 * s1 * my, d0, 0.0, 0.0, 0.0
        return 0, separation, sgn * mx, sgn * my, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return k, separation, sgn * mx, sgn * my, p0x, p0y, d0, p1x, p1y, d1


# ---------------------------------------------------------------------------------------------
# public kernels (contract)
# ---------------------------------------------------------------------------------------------
@njit
def _contact_out(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, pts, path):
    k, sep, ux, uy, p0x, p0y, d0, p1x, p1y, d1 = _contact_world(
        P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, path
    )
    pts[0, 0] = p0x
    pts[0, 1] = p0y
    pts[1, 0] = p1x
    pts[1, 1] = p1y
    return k, sep, ux, uy, d0, d1


@njit
def contact_kernel_uv(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, pts):
    """:func:`contact_kernel` with each agent's orientation given as (cos theta, sin theta).

    (ca, sa), (cb, sb) must be unit vectors (the caller computes them once per agent).
    """
    return _contact_out(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, pts, 0)


@njit
def contact_kernel(P, w, xa, ya, ta, La, xb, yb, tb, Lb, pts):
    """Contact manifold of agents a and b (world frame).

    Returns (k, separation, nx, ny, ov0, ov1); writes the points to ``pts`` float64 (2, 2)
    (row = point). k in {0, 1, 2}; (nx, ny) unit normal from a to b; unused ov = 0.
    """
    return _contact_out(P, w, xa, ya, math.cos(ta), math.sin(ta), La, xb, yb, math.cos(tb),
                        math.sin(tb), Lb, pts, 0)


@njit
def contact_general_kernel(P, w, xa, ya, ta, La, xb, yb, tb, Lb, pts):
    """:func:`contact_kernel` without the P = 1 fast path (reference for tests/benchmarks)."""
    return _contact_out(P, w, xa, ya, math.cos(ta), math.sin(ta), La, xb, yb, math.cos(tb),
                        math.sin(tb), Lb, pts, 1)


@njit
def contact_reference_kernel(P, w, xa, ya, ta, La, xb, yb, tb, Lb, pts):
    """:func:`contact_kernel` by the array reference (SAT over all vertex pairs)."""
    return _contact_out(P, w, xa, ya, math.cos(ta), math.sin(ta), La, xb, yb, math.cos(tb),
                        math.sin(tb), Lb, pts, 2)


@njit(inline=_INLINE)
def _force_from(E, w, xa, ya, xb, yb, res, single):
    k, sep, ux, uy, p0x, p0y, d0, p1x, p1y, d1 = res
    if k == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if single and k == 2:  # the deepest point alone (the first on a tie)
        if d1 > d0:
            p0x, p0y, d0 = p1x, p1y, d1
        k = 1
    pref = E * math.sqrt(w)
    f = pref * d0 * math.sqrt(d0)
    fx = f * ux
    fy = f * uy
    fbx = 0.0 + fx
    fby = 0.0 + fy
    tqb = 0.0 + ((p0x - xb) * fy - (p0y - yb) * fx)
    tqa = 0.0 - ((p0x - xa) * fy - (p0y - ya) * fx)
    dmax = d0 if d0 > 0.0 else 0.0
    if k == 2:
        f = pref * d1 * math.sqrt(d1)
        fx = f * ux
        fy = f * uy
        fbx += fx
        fby += fy
        tqb += (p1x - xb) * fy - (p1y - yb) * fx
        tqa -= (p1x - xa) * fy - (p1y - ya) * fx
        if d1 > dmax:
            dmax = d1
    return fbx, fby, tqa, tqb, dmax


@njit
def _pair_force_path(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, path, single):
    res = _contact_world(P, w, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, path)
    return _force_from(E, w, xa, ya, xb, yb, res, single)


@njit
def pair_force_kernel_uv(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb):
    """:func:`pair_force_kernel` with orientations (cos theta, sin theta) per agent.

    No trigonometry per pair: the simulator computes (ca, sa) once per agent and force
    evaluation. (ca, sa), (cb, sb) must be unit vectors.
    """
    return _pair_force_path(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, 0, False)


@njit
def pair_force_kernel_uv_mode(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, single):
    """:func:`pair_force_kernel_uv` with the contact model as an argument: ``single`` True
    puts the force of the deepest manifold point alone (its overlap, the manifold normal)
    instead of one force per point: the single closest-point control of issue 9."""
    return _pair_force_path(P, w, E, xa, ya, ca, sa, La, xb, yb, cb, sb, Lb, 0, single)


@njit
def pair_force_kernel(P, w, E, xa, ya, ta, La, xb, yb, tb, Lb):
    """Force on b, torques about each centre and the largest overlap of the pair.

    f_k = E sqrt(w) delta_k^{3/2} along the normal n (a -> b) at each manifold point;
    force on b = sum_k f_k n, on a its negative; torque_i = sum_k (p_k - r_i) x (+-f_k n).
    Returns (fbx, fby, torque_a, torque_b, delta_max); all zero when apart.
    """
    return _pair_force_path(P, w, E, xa, ya, math.cos(ta), math.sin(ta), La, xb, yb,
                            math.cos(tb), math.sin(tb), Lb, 0, False)


@njit
def separation_pairs(P, w, x, y, theta, length, i, j):
    """Signed shape separations of the pairs (i[k], j[k]): float64 (m,), negative = overlap."""
    m = i.shape[0]
    out = np.empty(m)
    for q in range(m):
        a = i[q]
        b = j[q]
        res = _contact_world(
            P, w, x[a], y[a], math.cos(theta[a]), math.sin(theta[a]), length[a], x[b], y[b],
            math.cos(theta[b]), math.sin(theta[b]), length[b], 0
        )
        out[q] = res[1]
    return out


# ---------------------------------------------------------------------------------------------
# Python entry points
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Manifold:
    """Contact manifold of a pair: normal from a to b, k points (world frame) and overlaps."""

    separation: float
    normal: np.ndarray  # (2,)
    points: np.ndarray  # (k, 2)
    overlaps: np.ndarray  # (k,)

    @property
    def k(self) -> int:
        return len(self.overlaps)


def _validate_state(name: str, s, P: float, width: float) -> tuple[float, float, float, float]:
    try:
        arr = np.asarray(s, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be (x, y, theta, length) numbers ({exc})") from None
    if arr.shape != (4,):
        raise ValueError(f"{name} must be (x, y, theta, length), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {arr.tolist()} contains NaN or inf; pass finite values")
    validate_shape(P, arr[3], width)
    return float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3])


def _validate(P, width, a, b):
    P, width = _validate_pw(P, width)
    return P, width, _validate_state("a", a, P, width), _validate_state("b", b, P, width)


def _validate_pw(P, width):
    try:
        P, width = float(P), float(width)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"P and width must be real numbers ({exc})") from None
    if not math.isfinite(P) or not 0.0 <= P <= 2.0:
        raise ValueError(f"pointiness P = {P} is outside [0, 2]; choose P in [0, 2]")
    if not math.isfinite(width) or width <= 0.0:
        raise ValueError(f"width = {width} must be a positive finite number")
    return P, width


def manifold(P: float, width: float, a, b) -> Manifold:
    """Contact manifold between agents ``a`` and ``b`` = (x, y, theta, length).

    Returns a :class:`Manifold` with ``separation`` (signed shape distance, negative =
    overlap depth), ``normal`` (2,) from a to b, ``points`` (k, 2) and ``overlaps`` (k,),
    k in {0, 1, 2}. Raises ValueError on P outside [0, 2], width <= 0, length < width or
    non-finite states.
    """
    P, width, sa, sb = _validate(P, width, a, b)
    pts = np.zeros((2, 2))
    k, sep, nx, ny, d0, d1 = contact_kernel(P, width, *sa, *sb, pts)
    return Manifold(float(sep), np.array([nx, ny]), pts[:k].copy(), np.array([d0, d1])[:k])


def pair_force(P: float, width: float, E: float, a, b) -> tuple[np.ndarray, float, float]:
    """Force on b (2,) and the torques on a and b from the contact of ``a`` and ``b``.

    Force law per manifold point f_k = E sqrt(w) delta_k^{3/2} along the normal (a -> b); the
    force on a is minus the force on b. Validation as in :func:`manifold`; E >= 0 finite.
    """
    P, width, sa, sb = _validate(P, width, a, b)
    try:
        E = float(E)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"E must be a real number ({exc})") from None
    if not math.isfinite(E) or E < 0.0:
        raise ValueError(f"stiffness E = {E} must be a finite non-negative number")
    fx, fy, ta, tb, _ = pair_force_kernel(P, width, E, *sa, *sb)
    return np.array([fx, fy]), float(ta), float(tb)
