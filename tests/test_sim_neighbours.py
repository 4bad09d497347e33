"""Neighbour list (cell list + Verlet skin) and the force reduction, against all-pairs."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from microdomains.contact import pair_force_kernel
from microdomains.sim.forces import brute_force_velocities, velocities
from microdomains.sim.neighbours import NeighbourList, bounding_radius

A_D = 4.0
W = np.sqrt(2.0 / A_D)
L_D = A_D * W
E = 1.0e4


def dense_scene(seed: int, n: int = 400, packing: float = 1.2):
    """Random agents (lengths L_d/2..L_d, random angles) at ``packing`` x close-packed
    density in a square: many overlaps, all orientations."""
    rng = np.random.default_rng(seed)
    length = rng.uniform(0.5 * L_D, L_D, n)
    side = np.sqrt(np.sum(length * W) / packing)
    x = rng.uniform(0, side, n)
    y = rng.uniform(0, side, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    return x, y, theta, length, np.ones(n, np.int64)


def circle_pairs(x, y, length, alive, skin):
    """Brute force: all pairs i < j with |r_i - r_j| < R_i + R_j + skin."""
    r = bounding_radius(length, W)
    out = set()
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            if alive[i] and alive[j] and np.hypot(x[i] - x[j], y[i] - y[j]) < r[i] + r[j] + skin:
                out.add((i, j))
    return out


def contact_pairs(P, x, y, theta, length, alive):
    """Brute force: all pairs i < j with overlap > 0 (contact kernel)."""
    out = set()
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            if alive[i] and alive[j]:
                d = pair_force_kernel(P, W, E, x[i], y[i], theta[i], length[i], x[j], y[j],
                                      theta[j], length[j])[4]
                if d > 0:
                    out.add((i, j))
    return out


def listed(nl):
    i, j = nl.pairs()
    return {(min(a, b), max(a, b)) for a, b in zip(i.tolist(), j.tolist(), strict=True)}


@pytest.mark.parametrize("seed", [0, 1])
def test_list_equals_all_pairs_circle_criterion(seed):
    x, y, theta, length, alive = dense_scene(seed)
    alive[::7] = 0  # tombstones are left out
    skin = 0.3 * W
    nl = NeighbourList(W, skin)
    nl.build(x, y, length, alive)
    got = listed(nl)
    assert len(got) == len(nl.nbr)  # no duplicates
    assert got == circle_pairs(x, y, length, alive, skin)


def test_list_stays_complete_within_skin_and_criterion_fires_beyond():
    x, y, theta, length, alive = dense_scene(2)
    skin = 0.4 * W
    nl = NeighbourList(W, skin)
    nl.build(x, y, length, alive)
    rng = np.random.default_rng(5)
    # move and grow every agent within the budget skin/2 (worst case: all of it used)
    ang = rng.uniform(0, 2 * np.pi, len(x))
    grow = 1.03
    dr = 0.5 * skin - (bounding_radius(length * grow, W) - bounding_radius(length, W))
    assert np.all(dr > 0)
    x2, y2 = x + dr * np.cos(ang) * 0.999, y + dr * np.sin(ang) * 0.999
    th2 = theta + rng.uniform(-1, 1, len(x))
    l2 = length * grow
    assert nl.is_valid(x2, y2, l2, alive)
    assert contact_pairs(1.0, x2, y2, th2, l2, alive) <= listed(nl)
    assert contact_pairs(0.0, x2, y2, th2, l2, alive) <= listed(nl)
    x3 = x2.copy()
    x3[3] += 0.5 * skin
    assert not nl.is_valid(x3, y2, l2, alive)


def _split(x, y, theta, length, idx):
    """Divide agents idx in the simulator's way (daughter 1 in place, daughter 2 appended)."""
    q = 0.25 * length[idx]
    ux, uy = np.cos(theta[idx]), np.sin(theta[idx])
    xn = np.concatenate([x, x[idx] + q * ux])
    yn = np.concatenate([y, y[idx] + q * uy])
    thn = np.concatenate([theta, theta[idx] + 0.01])
    ln = np.concatenate([length, 0.5 * length[idx]])
    xn[idx] -= q * ux
    yn[idx] -= q * uy
    thn[idx] -= 0.01
    ln[idx] *= 0.5
    return xn, yn, thn, ln, np.arange(len(x), len(x) + len(idx))


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_twins_keep_list_complete_and_forces_equal_brute_force(P):
    x, y, theta, length, alive = dense_scene(3, n=300)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    idx = np.arange(0, 300, 10)
    assert nl.can_divide(idx)
    x, y, theta, length, children = _split(x, y, theta, length, idx)
    alive = np.ones(len(x), np.int64)
    nl.add_twins(idx, children)
    assert not nl.can_divide(idx[:1]) and not nl.can_divide(children[:1])
    alive[[5, int(children[0]), int(idx[1])]] = 0  # removals after the division
    assert nl.is_valid(x, y, length, alive)
    assert contact_pairs(P, x, y, theta, length, alive) <= listed(nl)
    got = velocities(P, W, E, 1.5, x, y, theta, length, alive, nl, {})
    ref = brute_force_velocities(P, W, E, 1.5, x, y, theta, length, alive)
    scale = np.max(np.abs(ref[0])) + np.max(np.abs(ref[1]))
    assert scale > 0
    for g, r in zip(got, ref[:4], strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-11 * scale)


def test_can_divide_matches_isin_reference_on_random_twin_maps():
    rng = np.random.default_rng(8)
    x, y, theta, length, alive = dense_scene(2, n=120)
    for trial in range(40):
        nl = NeighbourList(W, 0.4 * W)
        nl.build(x, y, length, alive)
        n = len(x)
        parents = rng.choice(n, size=rng.integers(0, 6), replace=False)
        children = rng.choice(n, size=len(parents), replace=False)
        nl.twin[:] = -1
        nl.twin[parents] = children
        slots = rng.choice(n + 3, size=rng.integers(0, 8), replace=False)
        ref = not (np.any(slots >= n) or np.any(nl.twin[slots[slots < n]] >= 0)
                   or np.any(np.isin(slots, nl.twin)))
        assert nl.can_divide(slots) == ref, trial


def test_forces_bitwise_independent_of_thread_count():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    x, y, theta, length, alive = dense_scene(4, n=1500)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    assert len(nl.stripe_start) - 1 >= 8  # several stripes per phase
    before = numba.get_num_threads()
    try:
        out = []
        for t in (1, 2):
            numba.set_num_threads(t)
            out.append([a.copy() for a in velocities(0.5, W, E, 1.0, x, y, theta, length,
                                                     alive, nl, {})])
    finally:
        numba.set_num_threads(before)
    for a, b in zip(*out, strict=True):
        assert np.array_equal(a, b)


def test_relabel_after_permutation_matches_fresh_build():
    x, y, theta, length, alive = dense_scene(6, n=200)
    nl = NeighbourList(W, 0.3 * W)
    order = nl.build(x, y, length, alive)
    x, y, length = x[order], y[order], length[order]
    nl.relabel(order)
    assert np.array_equal(nl.order, np.arange(len(order)))
    fresh = NeighbourList(W, 0.3 * W)
    fresh.build(x, y, length, alive[order])
    assert np.array_equal(fresh.order, np.arange(len(order)))  # sorted input stays sorted
    assert np.array_equal(fresh.nbr, nl.nbr) and np.array_equal(fresh.start, nl.start)


def test_nonfinite_positions_raise():
    x, y, theta, length, alive = dense_scene(0, n=10)
    x[2] = np.nan
    with pytest.raises(FloatingPointError, match="blew up"):
        NeighbourList(W, 0.1).build(x, y, length, alive)


def test_box_culling_matches_shapely_and_never_drops_a_contact():
    from shapely.geometry import Polygon

    from microdomains.sim.neighbours import boxes_overlap

    def box(x, y, th, L):
        u, n = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        c = np.array([x, y])
        return Polygon([c + sx * L / 2 * u + sy * W / 2 * n
                        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])

    rng = np.random.default_rng(8)
    n_true = 0
    for _ in range(3000):
        la, lb = rng.uniform(0.5 * L_D, L_D, 2)
        ta, tb = rng.uniform(-np.pi, np.pi, 2)
        dx, dy = rng.uniform(-1.2 * L_D, 1.2 * L_D, 2)
        got = boxes_overlap(dx, dy, np.cos(ta), np.sin(ta), la, np.cos(tb), np.sin(tb), lb, W)
        ref = box(0, 0, ta, la).intersects(box(dx, dy, tb, lb))
        assert got == ref, (dx, dy, ta, tb, la, lb)
        n_true += got
        if not got:
            for P in (0.0, 1.0, 2.0):
                assert pair_force_kernel(P, W, E, 0.0, 0.0, ta, la, dx, dy, tb, lb)[4] == 0.0
    assert 300 < n_true < 2700  # both outcomes well represented


def test_rhs_at_trial_coordinates_rebuilds_in_place_and_matches_brute_force():
    from microdomains.sim import Params
    from microdomains.sim.state import State
    from microdomains.sim.system import System

    x, y, theta, length, alive = dense_scene(9, n=250)
    st = State()
    st.add_agents(x=x, y=y, theta=theta, length=length, growth_rate=np.ones(len(x)),
                  birth_time=np.zeros(len(x)), id=np.arange(len(x)),
                  parent_id=np.full(len(x), -1))
    sysm = System(Params(P=0.5, a_d=A_D, E=E), st, skin=0.2 * W)
    sysm.refresh()
    builds = sysm.nlist.n_builds
    rng = np.random.default_rng(1)
    tx, ty = st.x + rng.normal(0, 0.5, st.n), st.y + rng.normal(0, 0.5, st.n)  # >> skin
    tth = st.theta + 0.3
    got = [a.copy() for a in sysm.rhs(tx, ty, tth)]
    assert sysm.nlist.n_builds == builds + 1
    ref = brute_force_velocities(0.5, W, E, 1.0, tx, ty, tth, st.length, st.alive)
    scale = np.max(np.abs(ref[0]))
    for g, r in zip(got, ref[:4], strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-11 * scale)


def disk_scene(seed: int, radius: float = 14.0, packing: float = 1.1):
    """Random agents filling a disk (the load profile of a colony: central cell columns
    carry several times the agents of the edge columns)."""
    rng = np.random.default_rng(seed)
    n = int(packing * np.pi * radius**2 / (0.75 * L_D * W))
    r = radius * np.sqrt(rng.uniform(0, 1, n))
    phi = rng.uniform(0, 2 * np.pi, n)
    length = rng.uniform(0.5 * L_D, L_D, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    return r * np.cos(phi), r * np.sin(phi), theta, length, np.ones(n, np.int64)


def test_stripe_schedule_covers_each_stripe_once_and_balances_a_disk():
    from microdomains.sim.forces import _schedule, _stripe_weights

    x, y, theta, length, alive = disk_scene(0)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    n_stripes = len(nl.stripe_start) - 1
    assert n_stripes >= 9
    for phase in (0, 1):
        weight = _stripe_weights(nl.stripe_start, nl.start, phase)
        for n_tasks in (1, 2, 3, 7, 40):
            task_start, stripes = _schedule(nl.stripe_start, nl.start, phase, n_tasks)
            assert task_start[0] == 0 and task_start[-1] == len(stripes)
            assert sorted(stripes.tolist()) == list(range(phase, n_stripes, 2))
            loads = [weight[(stripes[task_start[t]:task_start[t + 1]] - phase) // 2].sum()
                     for t in range(n_tasks)]
            for t in range(n_tasks):  # increasing stripe order within a task
                assert np.all(np.diff(stripes[task_start[t]:task_start[t + 1]]) > 0)
            # the LPT bound: no task exceeds the mean load by more than one stripe
            assert max(loads) <= weight.sum() / n_tasks + weight.max() + 1e-9
        # on 2 threads it beats equal chunks of consecutive stripes (what prange does)
        task_start, stripes = _schedule(nl.stripe_start, nl.start, phase, 2)
        lpt = max(weight[(stripes[task_start[t]:task_start[t + 1]] - phase) // 2].sum()
                  for t in range(2))
        static = max(c.sum() for c in np.array_split(weight, 2))
        assert lpt <= static


def _kernel_out(nl, P, x, y, theta, length, alive, n_tasks):
    from microdomains.sim.forces import _velocities

    n = len(x)
    work = [np.full(n, np.nan) for _ in range(9)]
    _velocities(P, W, E, False, 1.5, x, y, theta, length, alive, nl.order, nl.start, nl.nbr,
                nl.stripe_start, nl.twin, nl.absent, *work, n_tasks)
    return [a.copy() for a in work[:7]]


@pytest.mark.parametrize("P", [0.0, 1.0])
def test_forces_bitwise_equal_for_any_task_count(P):
    """The reduction order does not depend on how the stripes are shared out: 1..5 tasks
    (the kernel runs one per thread) on 1 or 2 threads give the same bits, with twins and
    tombstones (dead at build time and since) present; and they match the brute force."""
    x, y, theta, length, alive = disk_scene(1)
    alive[::11] = 0  # tombstones at build time: in no cell
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    assert len(nl.absent) > 0
    idx = np.flatnonzero(alive)[::9]
    x, y, theta, length, children = _split(x, y, theta, length, idx)
    alive = np.concatenate([alive, np.ones(len(children), np.int64)])
    nl.add_twins(idx, children)
    alive[[int(idx[2]), int(children[3]), int(np.flatnonzero(alive)[5])]] = 0
    ref = _kernel_out(nl, P, x, y, theta, length, alive, 1)
    before = numba.get_num_threads()
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            for n_tasks in (1, 2, 3, 5):
                got = _kernel_out(nl, P, x, y, theta, length, alive, n_tasks)
                for a, b in zip(got, ref, strict=True):
                    assert np.array_equal(a, b)
    finally:
        numba.set_num_threads(before)
    bf = brute_force_velocities(P, W, E, 1.5, x, y, theta, length, alive)
    scale = np.max(np.abs(bf[0])) + np.max(np.abs(bf[1]))
    for g, r in zip([ref[4], ref[5], ref[6], ref[3]], bf[:4], strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-11 * scale)


def test_forces_refuse_a_list_for_another_number_of_slots():
    x, y, theta, length, alive = dense_scene(7, n=50)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    with pytest.raises(ValueError, match="rebuild"):
        velocities(1.0, W, E, 1.0, x[:-1], y[:-1], theta[:-1], length[:-1], alive[:-1], nl, {})


@pytest.mark.parametrize("n_alive", [0, 1, 5])
def test_forces_of_one_cell_column_or_no_agent(n_alive):
    """Degenerate layouts: a single cell column (no odd stripe; e.g. the founder) and no
    alive agent (no column)."""
    x = 0.2 * W * np.arange(6)
    y = 0.8 * W * np.arange(6)
    theta = np.full(6, 0.1)
    length = np.full(6, 0.6 * L_D)
    alive = (np.arange(6) < n_alive).astype(np.int64)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    assert len(nl.stripe_start) - 1 == (1 if n_alive else 0)
    got = velocities(1.0, W, E, 1.0, x, y, theta, length, alive, nl, {})
    ref = brute_force_velocities(1.0, W, E, 1.0, x, y, theta, length, alive)
    if n_alive == 5:
        assert np.max(ref[3]) > 0  # in contact
    for g, r in zip(got, ref[:4], strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("P", [0.0, 1.0])
def test_single_point_forces_equal_brute_force_and_differ_from_manifold(P):
    x, y, theta, length, alive = dense_scene(5, n=300)
    nl = NeighbourList(W, 0.4 * W)
    nl.build(x, y, length, alive)
    got = velocities(P, W, E, 1.5, x, y, theta, length, alive, nl, {}, single_point=True)
    ref = brute_force_velocities(P, W, E, 1.5, x, y, theta, length, alive, single_point=True)
    scale = np.max(np.abs(ref[0])) + np.max(np.abs(ref[1]))
    for g, r in zip(got, ref[:4], strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-11 * scale)
    both = velocities(P, W, E, 1.5, x, y, theta, length, alive, nl, {})
    # same largest overlaps (the deepest point is kept), different forces where two points act
    np.testing.assert_array_equal(got[3], both[3])
    assert np.max(np.abs(got[0] - both[0])) > 1e-3 * scale
