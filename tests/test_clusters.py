"""Microdomain identification (microdomains.clusters) against a brute-force networkx build."""

import math

import networkx as nx
import numpy as np
import pytest

from microdomains.clusters import aligned_contacts, find_clusters, orientation_difference
from microdomains.contact import separation_pairs

A_D = 4.0
W = math.sqrt(2.0 / A_D)
L_D = A_D * W
EPS = 0.02  # overlap used to make hand-made agents touch


def brute_force_labels(x, y, theta, length, P, width, tolerance, ids=None):
    """All pairs, the contact kernel, an independent nematic angle formula, networkx."""
    n = len(x)
    i, j = np.triu_indices(n, 1)
    i, j = i.astype(np.int64), j.astype(np.int64)
    sep = separation_pairs(P, width, x, y, theta, length, i, j)
    # nematic difference from the director's dot product: arccos(|cos(dtheta)|) in [0, pi/2]
    dth = np.arccos(np.clip(np.abs(np.cos(theta[i] - theta[j])), 0.0, 1.0))
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from(zip(i[(sep < 0) & (dth < tolerance)], j[(sep < 0) & (dth < tolerance)],
                         strict=True))
    key = np.arange(n) if ids is None else np.asarray(ids)
    comps = [sorted(c) for c in nx.connected_components(g)]
    comps.sort(key=lambda c: (-sum(length[m] * width for m in c), min(key[m] for m in c)))
    labels = np.empty(n, np.int64)
    for lab, c in enumerate(comps):
        labels[c] = lab
    return labels


def random_scene(rng, n, P, box, spread):
    """Agents in a box with orientations near 0 (and some flipped by pi: same director)."""
    x = rng.uniform(0, box, n)
    y = rng.uniform(0, box, n)
    theta = rng.normal(0.0, spread, n) + math.pi * rng.integers(0, 2, n)
    length = rng.uniform(L_D / 2, L_D, n)
    return x, y, theta, length


@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
def test_clusters_equal_networkx_brute_force(P):
    rng = np.random.default_rng(int(P * 10) + 3)
    for spread, tol in ((0.04, 0.05), (0.3, 0.2), (1.0, 0.05)):
        x, y, theta, length = random_scene(rng, 160, P, 14.0, spread)
        ids = rng.permutation(1000)[:160]
        got = find_clusters(x, y, theta, length, P=P, width=W, tolerance=tol, ids=ids)
        want = brute_force_labels(x, y, theta, length, P, W, tol, ids)
        np.testing.assert_array_equal(got.labels, want)
        assert 1 < got.n_clusters < 160  # the scene has both merged and separate agents


def test_canonical_order_largest_first_and_invariant_under_permutation():
    rng = np.random.default_rng(5)
    x, y, theta, length = random_scene(rng, 200, 1.0, 15.0, 0.03)
    ids = np.arange(100, 300)
    a = find_clusters(x, y, theta, length, P=1.0, width=W, ids=ids)
    assert np.all(np.diff(a.size) <= 0)
    np.testing.assert_allclose(np.bincount(a.labels, weights=length * W), a.size)
    np.testing.assert_array_equal(np.bincount(a.labels), a.n_cells)
    perm = rng.permutation(200)
    b = find_clusters(x[perm], y[perm], theta[perm], length[perm], P=1.0, width=W,
                      ids=ids[perm])
    np.testing.assert_array_equal(b.labels, a.labels[perm])


def test_equal_sizes_tie_broken_by_smallest_member_id():
    # two identical isolated agents: the one with the smaller id is cluster 0
    x, y = np.array([0.0, 10.0]), np.zeros(2)
    theta, length = np.zeros(2), np.full(2, L_D * 0.75)
    assert find_clusters(x, y, theta, length, P=1.0, width=W, ids=[7, 3]).labels.tolist() == [1, 0]
    assert find_clusters(x, y, theta, length, P=1.0, width=W, ids=[3, 7]).labels.tolist() == [0, 1]
    assert find_clusters(x, y, theta, length, P=1.0, width=W).labels.tolist() == [0, 1]


def _side_by_side(dtheta, base=0.3):
    """Two parallel-ish agents side by side, overlapping by EPS."""
    x = np.array([0.0, 0.0])
    y = np.array([0.0, W - EPS])
    # rotate the pair's frame by `base` so the test is not axis-aligned
    c, s = math.cos(base), math.sin(base)
    return c * x - s * y, s * x + c * y, np.array([base, base + dtheta]), np.full(2, 0.8 * L_D)


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_tolerance_threshold_is_strict_at_0049_and_0051(P):
    for dtheta, n_want in ((0.049, 1), (0.051, 2), (0.049 + math.pi, 1), (0.051 - math.pi, 2),
                           (math.pi, 1), (-math.pi + 0.01, 1)):
        x, y, th, ln = _side_by_side(dtheta)
        assert separation_pairs(P, W, x, y, th, ln, np.array([0]), np.array([1]))[0] < 0
        got = find_clusters(x, y, th, ln, P=P, width=W, tolerance=0.05)
        assert got.n_clusters == n_want, dtheta


def test_orientation_difference_wraps_modulo_pi():
    t = np.array([0.0, 0.0, 0.0, 1.0, 3.0])
    u = np.array([math.pi, math.pi - 0.049, 2 * math.pi + 0.051, 1.0 + math.pi / 2, -3.0])
    np.testing.assert_allclose(orientation_difference(t, u),
                               [0.0, 0.049, 0.051, math.pi / 2, 2 * math.pi - 6.0], atol=1e-12)


def _lattice(nx_, ny_, L, theta0=0.0):
    """Aligned lattice: tip to tip along the axis, side by side across, overlaps EPS."""
    gx, gy = np.meshgrid(np.arange(nx_) * (L - EPS), np.arange(ny_) * (W - EPS))
    c, s = math.cos(theta0), math.sin(theta0)
    x, y = gx.ravel(), gy.ravel()
    return c * x - s * y, s * x + c * y, np.full(x.size, theta0), np.full(x.size, L)


@pytest.mark.parametrize("P", [0.0, 0.5, 1.0, 1.5, 2.0])
def test_aligned_lattice_is_one_cluster(P):
    x, y, th, ln = _lattice(6, 5, 0.8 * L_D, theta0=0.7)
    got = find_clusters(x, y, th, ln, P=P, width=W)
    assert got.n_clusters == 1
    assert got.n_cells[0] == 30
    assert got.size[0] == pytest.approx(30 * 0.8 * L_D * W)


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_checkerboard_of_orthogonal_agents_gives_singletons(P):
    L = 0.8 * L_D
    s = 0.5 * (L + W) - EPS  # orthogonal neighbours overlap, diagonal (parallel) ones do not
    gx, gy = np.meshgrid(np.arange(6) * s, np.arange(6) * s)
    x, y = gx.ravel(), gy.ravel()
    theta = np.where((np.arange(6)[None, :] + np.arange(6)[:, None]).ravel() % 2 == 0,
                     0.0, math.pi / 2)
    length = np.full(36, L)
    # the scene is connected by contacts, just not by aligned ones
    i, j, _ = aligned_contacts(x, y, theta, length, P=P, width=W, max_angle=math.pi / 2)
    assert len(i) >= 2 * 6 * 5 - 5
    got = find_clusters(x, y, theta, length, P=P, width=W)
    assert got.n_clusters == 36
    assert got.n_edges == 0


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_two_aligned_stacks_touching_at_right_angle_are_two_clusters(P):
    L = 0.8 * L_D
    k = np.arange(5)
    # stack A: horizontal agents side by side (along y); stack B: vertical agents side by
    # side (along x), touching A's right tips
    xa, ya = np.zeros(5), k * (W - EPS)
    xb = L / 2 + W / 2 - EPS + k * (W - EPS)
    yb = np.full(5, ya.mean())
    x, y = np.concatenate([xa, xb]), np.concatenate([ya, yb])
    theta = np.concatenate([np.zeros(5), np.full(5, math.pi / 2)])
    length = np.full(10, L)
    i, j, _ = aligned_contacts(x, y, theta, length, P=P, width=W, max_angle=math.pi / 2)
    assert np.any((i < 5) & (j >= 5))  # the stacks touch
    got = find_clusters(x, y, theta, length, P=P, width=W)
    assert got.n_clusters == 2
    assert sorted(got.labels[:5].tolist() + got.labels[5:].tolist()) == [0] * 5 + [1] * 5
    assert len(set(got.labels[:5])) == 1 and len(set(got.labels[5:])) == 1


def test_centroid_is_area_weighted_and_radius_from_origin():
    # two aligned touching agents of different lengths at known positions, one far singleton
    La, Lb = 0.6 * L_D, 0.9 * L_D
    x = np.array([3.0, 3.0, -20.0])
    y = np.array([4.0, 4.0 + W - EPS, 0.0])
    got = find_clusters(x, y, np.zeros(3), np.array([La, Lb, 0.7 * L_D]), P=1.0, width=W)
    assert got.n_clusters == 2
    k = got.labels[0]
    cy = (La * 4.0 + Lb * (4.0 + W - EPS)) / (La + Lb)
    assert got.cx[k] == pytest.approx(3.0)
    assert got.cy[k] == pytest.approx(cy)
    assert got.radius[k] == pytest.approx(math.hypot(3.0, cy))
    assert got.radius[got.labels[2]] == pytest.approx(20.0)


def test_empty_and_single_agent_snapshots():
    e = np.zeros(0)
    got = find_clusters(e, e, e, e, P=1.0, width=W)
    assert got.n_clusters == 0 and got.labels.shape == (0,)
    one = find_clusters(np.ones(1), np.ones(1), np.zeros(1), np.ones(1), P=1.0, width=W)
    assert one.labels.tolist() == [0] and one.size.tolist() == [W]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"P": 2.5}, "pointiness"),
    ({"width": 0.0}, "width"),
    ({"tolerance": 0.0}, "tolerance"),
    ({"tolerance": 2.0}, "tolerance"),
])
def test_invalid_parameters_are_rejected(kwargs, match):
    base = {"P": 1.0, "width": W, "tolerance": 0.05, **kwargs}
    with pytest.raises(ValueError, match=match):
        find_clusters(np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2), **base)


def test_invalid_arrays_are_rejected():
    with pytest.raises(ValueError, match="one length"):
        find_clusters(np.zeros(2), np.zeros(3), np.zeros(2), np.ones(2), P=1.0, width=W)
    with pytest.raises(ValueError, match="NaN"):
        find_clusters(np.array([0.0, np.nan]), np.zeros(2), np.zeros(2), np.ones(2), P=1.0,
                      width=W)
