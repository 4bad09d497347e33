"""Contact geometry and pair forces (shared/MODEL.md, Contact forces; brief, Contact kernels).

The exact reference for separations is shapely's distance between the *cores* minus 2 r_c
(exact for Minkowski sums); the buffered shapes are checked too, to their discretisation.
"""

import math

import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon

from microdomains import contact, shapes
from microdomains._jit import njit

P_VALUES = [0.0, 0.1, 0.5, 0.9, 1.0, 1.1, 1.5, 1.9, 2.0]
W = 0.8
E = 1.0e4


def cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def core_geom(P, length, w, x, y, t):
    v, r = shapes.core(P, length, w)
    g = Point(v[0]) if len(v) == 1 else LineString(v) if len(v) == 2 else Polygon(v)
    g = affinity.rotate(g, t, origin=(0, 0), use_radians=True)
    return affinity.translate(g, x, y), r


def random_pairs(rng, n, w, spread=3.0, lmax=5.0):
    """(n, 8) states (xa, ya, ta, La, xb, yb, tb, Lb) of pairs near each other."""
    X = np.empty((n, 8))
    X[:, 0:2] = rng.uniform(-2, 2, (n, 2))
    X[:, 2] = rng.uniform(-np.pi, np.pi, n)
    X[:, 3] = rng.uniform(w, lmax * w, n)
    X[:, 4:6] = X[:, 0:2] + rng.uniform(-spread * w, spread * w, (n, 2))
    X[:, 6] = rng.uniform(-np.pi, np.pi, n)
    X[:, 7] = rng.uniform(w, lmax * w, n)
    return X


@njit
def _batch(P, w, X, path):
    """One of the three paths on many pairs: (n, 11) = k, sep, n, ov0, ov1, pts, delta_max."""
    out = np.zeros((X.shape[0], 11))
    pts = np.zeros((2, 2))
    for q in range(X.shape[0]):
        a = X[q]
        if path == 0:
            r = contact.contact_kernel(P, w, a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], pts)
        elif path == 1:
            r = contact.contact_general_kernel(P, w, a[0], a[1], a[2], a[3], a[4], a[5], a[6],
                                               a[7], pts)
        else:
            r = contact.contact_reference_kernel(P, w, a[0], a[1], a[2], a[3], a[4], a[5],
                                                 a[6], a[7], pts)
        k, sep, nx, ny, ov0, ov1 = r
        out[q, 0] = k
        out[q, 1] = sep
        out[q, 2] = nx
        out[q, 3] = ny
        out[q, 4] = ov0
        out[q, 5] = ov1
        out[q, 6] = pts[0, 0]
        out[q, 7] = pts[0, 1]
        out[q, 8] = pts[1, 0]
        out[q, 9] = pts[1, 1]
        f = contact.pair_force_kernel(P, w, 1.0, a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7])
        out[q, 10] = f[4]
    return out


def assert_same_manifolds(A, B, tol):
    assert np.array_equal(A[:, 0], B[:, 0]), "number of points differs"
    np.testing.assert_allclose(A[:, 1], B[:, 1], atol=tol, rtol=0)
    touching = A[:, 0] > 0
    np.testing.assert_allclose(A[touching, 2:6], B[touching, 2:6], atol=tol, rtol=0)
    two = A[:, 0] == 2
    one = A[:, 0] >= 1
    np.testing.assert_allclose(A[one, 6:8], B[one, 6:8], atol=tol, rtol=0)
    np.testing.assert_allclose(A[two, 8:10], B[two, 8:10], atol=tol, rtol=0)


# --------------------------------------------------------------------------------------------
# against shapely and against the brute-force array reference
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P", P_VALUES)
def test_separation_matches_shapely(P):
    rng = np.random.default_rng(int(P * 100) + 7)
    X = random_pairs(rng, 1500, W)
    m = X.shape[0]
    x = np.concatenate([X[:, 0], X[:, 4]])
    y = np.concatenate([X[:, 1], X[:, 5]])
    th = np.concatenate([X[:, 2], X[:, 6]])
    ln = np.concatenate([X[:, 3], X[:, 7]])
    i = np.arange(m, dtype=np.int64)
    sep = contact.separation_pairs(P, W, x, y, th, ln, i, i + m)
    n_apart = n_cross = 0
    for q in range(m):
        ga, r = core_geom(P, *X[q, 3:4], W, *X[q, 0:3])
        gb, _ = core_geom(P, *X[q, 7:8], W, *X[q, 4:7])
        d = ga.distance(gb)
        if d > 0.0:
            n_apart += 1
            assert sep[q] == pytest.approx(d - 2 * r, rel=1e-9, abs=1e-12 * W), X[q]
        else:
            n_cross += 1
            assert sep[q] < 0.0, X[q]
    assert n_apart > 500
    if P in (0.0, 2.0):
        assert n_cross > 100  # r_c = 0: intersecting cores are common


@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
def test_separation_of_buffered_shapes_matches_shapely(P):
    rng = np.random.default_rng(11)
    X = random_pairs(rng, 200, W)
    pts = np.zeros((2, 2))
    for q in range(len(X)):
        ga, r = core_geom(P, X[q, 3], W, *X[q, 0:3])
        gb, _ = core_geom(P, X[q, 7], W, *X[q, 4:7])
        sa, sb = (ga.buffer(r, quad_segs=256), gb.buffer(r, quad_segs=256)) if r else (ga, gb)
        k, sep, *_ = contact.contact_kernel(P, W, *X[q], pts)
        if sa.distance(sb) > 0:
            # the polygonal buffer lies inside the arc by <= r (1 - cos(pi / 1024))
            assert sep == pytest.approx(sa.distance(sb), abs=1e-5 * W)
            assert k == 0
        elif sa.intersection(sb).area > 1e-6:
            assert sep < 0 and k >= 1


@pytest.mark.parametrize("P", P_VALUES)
def test_scalar_path_matches_array_reference(P):
    rng = np.random.default_rng(int(P * 10) + 1)
    X = random_pairs(rng, 4000, W, spread=2.0)
    assert_same_manifolds(_batch(P, W, X, 1), _batch(P, W, X, 2), 1e-9 * W)


def special_rod_pairs():
    """Parallel, collinear, crossing, end-to-end, disks: where fast paths usually go wrong."""
    rows = []
    for La, Lb in [(3 * W, 2 * W), (W, 2 * W), (W, W), (4 * W, 4 * W)]:
        for xb, yb in [(0, 0.9 * W), (0.5 * W, 0.5 * W), (3 * W, 0), (2.4 * W, 0.1 * W),
                       (0, 0), (1e-12 * W, 0), (0.3, -0.7 * W)]:
            for tb in [0.0, 1e-12, -1e-9, 1e-3, np.pi / 2, np.pi, 0.7]:
                rows.append([0.1, -0.2, 0.3, La, 0.1 + xb, -0.2 + yb, 0.3 + tb, Lb])
    return np.array(rows)


def test_rod_fast_path_matches_general_path():
    rng = np.random.default_rng(5)
    X = np.vstack([random_pairs(rng, 6000, W, spread=2.0), special_rod_pairs()])
    fast, general = _batch(1.0, W, X, 0), _batch(1.0, W, X, 1)
    assert_same_manifolds(fast, general, 1e-9 * W)
    assert np.sum(fast[:, 0] == 2) > 50 and np.sum(fast[:, 0] == 1) > 500


@pytest.mark.parametrize("eps", [1e-9, -1e-9])
def test_separation_continuous_at_P1(eps):
    rng = np.random.default_rng(2)
    X = random_pairs(rng, 2000, W, spread=2.0)
    rod, near = _batch(1.0, W, X, 0), _batch(1.0 + eps, W, X, 0)
    np.testing.assert_allclose(near[:, 1], rod[:, 1], atol=1e-8 * W)
    np.testing.assert_allclose(near[:, 10], rod[:, 10], atol=1e-8 * W)  # largest overlap


# --------------------------------------------------------------------------------------------
# hard cases
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P", [0.0, 2.0])
def test_sharp_cores_intersecting_have_sat_depth(P):
    # side by side, cores overlapping by 0.1 w: depth 0.1 w along the side normal, 2 points
    m = contact.manifold(P, W, (0, 0, 0, 3 * W), (0.2 * W, 0.9 * W, 0, 2 * W))
    assert m.separation == pytest.approx(-0.1 * W)
    np.testing.assert_allclose(m.normal, [0, 1], atol=1e-15)
    assert len(m.overlaps) == 2
    np.testing.assert_allclose(m.overlaps, 0.1 * W)
    # a cross: both cores deep inside each other, depth = (L + w) / 2 along either axis
    m = contact.manifold(P, W, (0, 0, 0, 3 * W), (0, 0, np.pi / 2, 3 * W))
    assert m.separation == pytest.approx(-2 * W)
    assert len(m.overlaps) >= 1 and np.all(m.overlaps > 0)


def force_torque(P, a, b):
    f, ta, tb = contact.pair_force(P, W, E, a, b)
    return f, ta, tb


@pytest.mark.parametrize(
    ("P", "kind"),
    [(P, "sides") for P in (0.0, 0.5, 1.0, 1.5, 2.0)] + [(P, "tips") for P in (0.0, 0.5, 0.9)],
)
def test_parallel_faces_two_points_and_continuous_under_rotation(P, kind):
    L = 3 * W
    depth = 0.05 * W
    if kind == "sides":
        a, b = (0.0, 0.0, 0.0, L), (0.3 * W, W - depth, 0.0, L)
        lever = L
    else:
        a, b = (0.0, 0.0, 0.0, L), (L - depth, 0.1 * W * (1 - P), 0.0, L)
        lever = W
    m0 = contact.manifold(P, W, a, b)
    assert len(m0.overlaps) == 2
    np.testing.assert_allclose(m0.overlaps, depth, rtol=1e-9)
    f0, ta0, tb0 = force_torque(P, a, b)
    fmag = np.hypot(*f0)
    assert fmag == pytest.approx(2 * E * math.sqrt(W) * depth**1.5, rel=1e-9)
    for eps in [1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-4, -1e-3, 1e-3]:
        bb = (b[0], b[1], eps, L)
        m = contact.manifold(P, W, a, bb)
        assert len(m.overlaps) == 2, eps  # no flip-flop to a single deepest corner
        f, ta, tb = force_torque(P, a, bb)
        # a rotation by eps changes every overlap by at most |eps| * lever (+ O(eps^2))
        d_ov = abs(eps) * lever + eps**2 * L
        bound_f = 3 * 1.5 * fmag * d_ov / depth + 1e-9 * fmag
        assert np.hypot(*(f - f0)) <= bound_f, eps
        bound_t = bound_f * L + fmag * (d_ov + abs(eps) * L)
        assert abs(tb - tb0) <= bound_t and abs(ta - ta0) <= bound_t, eps


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_tip_to_tip_daughters_just_after_division_touch(P):
    a_d = 4.0
    w = math.sqrt(2 / a_d)
    Ld = a_d * w
    theta = 0.37
    u = np.array([math.cos(theta), math.sin(theta)])
    ra, rb = np.array([0.3, -1.1]) + Ld / 4 * u, np.array([0.3, -1.1]) - Ld / 4 * u
    a, b = (*ra, theta, Ld / 2), (*rb, theta, Ld / 2)
    m = contact.manifold(P, w, a, b)
    assert abs(m.separation) < 1e-12 * w
    assert len(m.overlaps) == 0
    f, ta, tb = contact.pair_force(P, w, E, a, b)
    assert np.all(f == 0) and ta == 0 and tb == 0
    # the kicked daughters (eta ~ sigma_theta) overlap slightly at the division plane
    rb2 = rb + 0.01 * w * u  # pushed together by 0.01 w and kicked by 0.01 rad
    m = contact.manifold(P, w, a, (*rb2, theta + 0.01, Ld / 2))
    assert m.separation < 0 and 1 <= len(m.overlaps) <= 2


def test_apex_on_apex_P2_has_axial_normal_and_no_torque():
    L, depth = 3 * W, 0.1 * W
    a, b = (0, 0, 0, L), (L - depth, 0, 0, L)
    m = contact.manifold(2.0, W, a, b)
    # the overlap is a square of diagonal `depth`; the least separating shift is its side
    assert m.separation == pytest.approx(-depth / math.sqrt(2))
    # both 45-degree flanks tie: the blend (contact.py, step 5) gives the axial normal
    np.testing.assert_allclose(m.normal, [1.0, 0.0], atol=1e-12)
    assert len(m.overlaps) >= 1 and np.all(m.overlaps > 0)
    assert max(m.overlaps) == pytest.approx(depth / math.sqrt(2))
    f, ta, tb = contact.pair_force(2.0, W, E, a, b)
    assert f[0] > 0 and abs(f[1]) < 1e-12 * f[0]
    assert abs(ta) < 1e-12 * f[0] * L and abs(tb) < 1e-12 * f[0] * L


def _max_jump(fun, lo, hi, n):
    """Largest change of fun (a vector) between neighbours of an n-point grid on [lo, hi]."""
    vals = np.array([fun(t) for t in np.linspace(lo, hi, n)])
    return np.max(np.abs(np.diff(vals, axis=0)), axis=0), vals


def _tie_scene(P, kind, t):
    """(a, b) with a tie of two separating axes at t = 0 and intersecting cores."""
    L = 3 * W
    if kind == "apex_rotate":  # apex on apex, b rotated by t about its centre
        depth = (2.0 - P) * W + 0.1 * W  # 2 r_c + 0.1 w: the cores intersect
        return (0.1, -0.2, 0.4, L), (0.1 + (L - depth) * math.cos(0.4),
                                     -0.2 + (L - depth) * math.sin(0.4), 0.4 + t, L)
    if kind == "apex_slide":  # apex on apex, b shifted across the axis by t w
        depth = 0.1 * W
        return (0.0, 0.0, 0.0, L), (L - depth, t * W, 0.0, L)
    if kind == "tip_rotate":  # P = 0: flat tips pressed together, b rotated by t
        return (0.0, 0.0, 0.0, L), (L - 0.05 * W, 0.2 * W, t, L)
    # "corner": P = 0, corner into corner; the x and y depths tie at t = 0
    d = 0.06 * W
    return (0.0, 0.0, 0.0, L), (L - d + t * W, W - d, 0.0, L)


@pytest.mark.parametrize(
    ("P", "kind"),
    [(2.0, "apex_rotate"), (2.0, "apex_slide"), (1.9, "apex_rotate"), (1.5, "apex_rotate"),
     (0.0, "tip_rotate"), (0.0, "corner")],
)
def test_force_and_torque_continuous_through_tie_of_separating_axes(P, kind):
    def ft(t):
        a, b = _tie_scene(P, kind, t)
        f, ta, tb = contact.pair_force(P, W, E, a, b)
        return np.array([f[0], f[1], ta, tb])

    a0, b0 = _tie_scene(P, kind, 0.0)
    pts = np.zeros((2, 2))
    k, sep, *_ = contact.contact_kernel(P, W, *a0, *b0, pts)
    _, r = shapes.core(P, 3 * W, W)
    assert k >= 1 and sep + 2 * r < 0  # the cores intersect at the tie
    span = 0.08
    coarse, vals = _max_jump(ft, -span, span, 161)
    fine, _ = _max_jump(ft, -span, span, 8 * 160 + 1)
    scale = np.max(np.abs(vals[:, :2])) * np.array([1, 1, 3 * W, 3 * W])
    # a jump does not shrink with the grid step; a continuous function's steps do (8x finer)
    assert np.all(fine <= 0.3 * coarse + 1e-9 * scale), (fine, coarse)
    assert np.all(fine <= 0.02 * scale), (fine, scale)


@pytest.mark.parametrize("P", [2.0, 1.9, 1.5])
def test_symmetric_apex_pair_has_no_torque_at_any_common_angle(P):
    L = 2.4
    for theta in [0.0, -1.1, 0.7, np.pi / 2]:
        u = np.array([math.cos(theta), math.sin(theta)])
        depth = (2.0 - P) * W + 0.05 * W  # 2 r_c + 0.05 w: the cores intersect
        a, b = (0.3, 0.1, theta, L), (*(np.array([0.3, 0.1]) + (L - depth) * u), theta, L)
        f, ta, tb = contact.pair_force(P, W, E, a, b)
        fm = np.hypot(*f)
        assert fm > 0
        assert abs(cross(f, u)) < 1e-9 * fm  # axial force
        assert abs(ta) < 1e-9 * fm * L and abs(tb) < 1e-9 * fm * L


@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
@pytest.mark.parametrize("tb", [0.0, np.pi / 2, np.pi, 0.3])
def test_coincident_centres(P, tb):
    L = 2.5 * W
    m = contact.manifold(P, W, (0.4, 0.2, 0.0, L), (0.4, 0.2, tb, L))
    assert np.isfinite(m.separation) and m.separation < 0
    assert np.hypot(*m.normal) == pytest.approx(1.0)
    assert 1 <= len(m.overlaps) <= 2 and np.all(m.overlaps > 0)
    if tb == 0.0:
        _, r = shapes.core(P, L, W)
        if P <= 1:
            depth_core = W * (1 - P)
        else:
            a, h = L / 2 - r, W / 2 * (P - 1)
            depth_core = min(2 * h, math.sqrt(2) * a)
        assert m.separation == pytest.approx(-depth_core - 2 * r)
    f, ta, tbq = contact.pair_force(P, W, E, (0.4, 0.2, 0.0, L), (0.4, 0.2, tb, L))
    assert np.all(np.isfinite(f)) and np.isfinite(ta) and np.isfinite(tbq)


def test_newborn_of_aspect_one_is_a_disk_at_P1():
    rng = np.random.default_rng(9)
    for _ in range(200):
        d = rng.uniform(-1.5 * W, 1.5 * W, 2)
        a, b = (0.1, 0.2, rng.uniform(-3, 3), W), (0.1 + d[0], 0.2 + d[1], rng.uniform(-3, 3), W)
        m = contact.manifold(1.0, W, a, b)
        dist = math.hypot(*d)
        assert m.separation == pytest.approx(dist - W, abs=1e-12)
        if dist < W:
            assert len(m.overlaps) == 1
            np.testing.assert_allclose(m.normal, d / dist, atol=1e-12)
            np.testing.assert_allclose(m.points[0], np.array([0.1, 0.2]) + d / 2, atol=1e-12)
    m = contact.manifold(1.0, W, (0, 0, 0, W), (0, 0, 1.0, W))  # coincident disks
    assert m.separation == pytest.approx(-W) and len(m.overlaps) == 1


@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
@pytest.mark.parametrize("scale", [1e-12, 1e-6, 1.0, 1e6])
def test_tiny_and_huge_relative_offsets(P, scale):
    L = 2 * W
    gap = scale * W
    m = contact.manifold(P, W, (0, 0, 0, L), (0, W + gap, 0, L))  # side by side, gap apart
    assert m.separation == pytest.approx(gap, rel=1e-9, abs=1e-15)
    assert len(m.overlaps) == 0
    m = contact.manifold(P, W, (0, 0, 0, L), (0, W - gap, 0, L))
    if gap < W:
        assert m.separation == pytest.approx(-gap, rel=1e-6, abs=1e-15)
        assert len(m.overlaps) == 2
    far = (1e6 * W, -3e5 * W)
    m = contact.manifold(P, W, (*far, 0.2, L), (far[0] + 1e-12 * W, far[1], 0.2, L))
    assert m.separation < 0 and np.isfinite(m.normal).all()


# --------------------------------------------------------------------------------------------
# physics
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
def test_forces_opposite_along_normal_torque_balance_and_rigid_invariance(P):
    rng = np.random.default_rng(int(10 * P) + 3)
    X = random_pairs(rng, 400, W, spread=1.5)
    n_contact = 0
    for row in X:
        a, b = tuple(row[:4]), tuple(row[4:])
        m = contact.manifold(P, W, a, b)
        f, ta, tb = contact.pair_force(P, W, E, a, b)
        fk = E * math.sqrt(W) * m.overlaps**1.5
        if len(fk) == 0:
            assert np.all(f == 0) and ta == 0 and tb == 0
            continue
        n_contact += 1
        scale = np.sum(fk) * (1 + np.hypot(*row[:2]) + np.hypot(*row[4:6]))
        np.testing.assert_allclose(f, np.sum(fk) * m.normal, atol=1e-12 * scale)
        # equal and opposite: the total torque about the origin vanishes
        ra, rb = np.array(row[:2]), np.array(row[4:6])
        total = ta + tb + cross(rb, f) + cross(ra, -f)
        assert abs(total) <= 1e-12 * scale * 10
        # torques from the lever arms
        tb_ref = sum(cross(p - rb, fq * m.normal) for p, fq in zip(m.points, fk, strict=True))
        assert tb == pytest.approx(tb_ref, abs=1e-12 * scale)
        # common rotation + translation of both agents
        phi, shift = rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5, 2)
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        a2 = (*(R @ ra + shift), row[2] + phi, row[3])
        b2 = (*(R @ rb + shift), row[6] + phi, row[7])
        f2, ta2, tb2 = contact.pair_force(P, W, E, a2, b2)
        np.testing.assert_allclose(f2, R @ f, atol=1e-9 * scale)
        assert ta2 == pytest.approx(ta, abs=1e-9 * scale)
        assert tb2 == pytest.approx(tb, abs=1e-9 * scale)
        m2 = contact.manifold(P, W, a2, b2)
        assert m2.separation == pytest.approx(m.separation, abs=1e-12 * scale)
    assert n_contact > 50


def test_kernels_agree_with_python_functions():
    a, b = (0.1, 0.2, 0.3, 2.0), (0.5, 0.9, -0.4, 1.5)
    f, ta, tb = contact.pair_force(0.7, W, E, a, b)
    fbx, fby, ka, kb, dmax = contact.pair_force_kernel(0.7, W, E, *a, *b)
    assert (fbx, fby, ka, kb) == (f[0], f[1], ta, tb)
    assert dmax == pytest.approx(max(contact.manifold(0.7, W, a, b).overlaps))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
GOOD = (0.0, 0.0, 0.0, 2.0)


@pytest.mark.parametrize(
    ("P", "width", "a", "match"),
    [(-0.01, W, GOOD, "outside"), (2.01, W, GOOD, "outside"), (math.nan, W, GOOD, "outside"),
     (1.0, 0.0, GOOD, "width"), (1.0, -1.0, GOOD, "width"),
     (1.0, W, (0, 0, 0, 0.5 * W), "length"), (1.0, W, (0, 0, 0, -1.0), "length"),
     (1.0, W, (math.nan, 0, 0, 2.0), "NaN"), (1.0, W, (0, 0, math.inf, 2.0), "NaN"),
     (1.0, W, (0, 0, 2.0), "shape")],
)
def test_bad_input_raises_value_error(P, width, a, match):
    with pytest.raises(ValueError, match=match):
        contact.manifold(P, width, a, GOOD)
    with pytest.raises(ValueError, match=match):
        contact.pair_force(P, width, E, GOOD, a)


def test_bad_stiffness_raises():
    with pytest.raises(ValueError, match="stiffness"):
        contact.pair_force(1.0, W, -1.0, GOOD, GOOD)


# --------------------------------------------------------------------------------------------
# uv kernels and the blend against the array reference
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P", [0.0, 1.0, 1.5, 2.0])
def test_uv_kernels_equal_theta_kernels(P):
    rng = np.random.default_rng(int(P * 10) + 21)
    X = random_pairs(rng, 300, W, spread=1.5)
    pts, pts_uv = np.zeros((2, 2)), np.zeros((2, 2))
    for row in X:
        xa, ya, ta, La, xb, yb, tb, Lb = row
        uv = (xa, ya, math.cos(ta), math.sin(ta), La, xb, yb, math.cos(tb), math.sin(tb), Lb)
        assert contact.pair_force_kernel_uv(P, W, E, *uv) == contact.pair_force_kernel(
            P, W, E, *row)
        assert contact.contact_kernel_uv(P, W, *uv, pts_uv) == contact.contact_kernel(
            P, W, *row, pts)
        assert np.array_equal(pts, pts_uv)


@pytest.mark.parametrize("P", [0.0, 0.5, 1.5, 1.9, 2.0])
def test_blended_manifolds_match_array_reference_near_ties(P):
    # apex on apex / corner on corner with small random offsets: many blended manifolds
    rng = np.random.default_rng(int(P * 10) + 31)
    n = 1500
    L = rng.uniform(1.5 * W, 3 * W, n)
    r = shapes.core(P, 2 * W, W)[1]
    depth = 2 * r + rng.uniform(0.01, 0.2, n) * W
    ta = rng.uniform(-np.pi, np.pi, n)
    tb = ta + rng.normal(0, 0.05, n)
    lat = rng.normal(0, 0.05, n) * W + (0.0 if P > 1 else 1.0) * (W - 0.05 * W)
    X = np.column_stack([np.zeros(n), np.zeros(n), ta, L,
                         (L - depth) * np.cos(ta) - lat * np.sin(ta),
                         (L - depth) * np.sin(ta) + lat * np.cos(ta), tb, L])
    general, ref = _batch(P, W, X, 1), _batch(P, W, X, 2)
    assert_same_manifolds(general, ref, 1e-9 * W)
    # the blend is active in a good share of these pairs: the normal is off every face normal
    n_faces = 4 if P <= 1 else 8
    ang = np.arctan2(general[:, 3], general[:, 2])
    off = np.full(n, np.inf)
    for t0 in (ta, tb):
        rel = (ang - t0) * n_faces / (2 * np.pi)
        off = np.minimum(off, np.abs(rel - np.round(rel)))
    assert np.sum(off > 1e-6) >= 10


def test_single_point_torque_jumps_through_parallel_while_manifold_torque_is_continuous():
    """The mechanism of issue 9: two side-by-side rods overlapping along their length. With
    the two-point manifold the torque on a vanishes continuously as the relative angle
    passes zero; the single deepest point moves from one end to the other, so the torque
    flips sign with a jump of order f L / 2."""
    from microdomains.contact import pair_force_kernel_uv_mode

    w, L, E = 0.7, 2.8, 1.0e4
    gap = 0.95 * w  # 5 % side overlap

    def torque_a(eps, single):
        return pair_force_kernel_uv_mode(1.0, w, E, 0.0, 0.0, 1.0, 0.0, L, 0.0, gap,
                                         np.cos(eps), np.sin(eps), L, single)[2]

    for single, jump_expected in ((False, False), (True, True)):
        lo, hi = torque_a(-1e-6, single), torque_a(1e-6, single)
        f = pair_force_kernel_uv_mode(1.0, w, E, 0.0, 0.0, 1.0, 0.0, L, 0.0, gap, 1.0, 0.0,
                                      L, single)[1]
        jump = abs(hi - lo)
        if jump_expected:
            assert np.sign(hi) == -np.sign(lo)
            assert jump > 0.2 * abs(f) * L
        else:
            assert jump < 1e-3 * abs(f) * L
