"""Physics of the simulator against analytic results (MODEL.md: growth, division, motion)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from microdomains.contact import contact_kernel, pair_force_kernel
from microdomains.sim import Params, simulate
from microdomains.sim.integrators import make_integrator
from microdomains.sim.run import _Run
from microdomains.sim.state import State
from microdomains.sim.system import System

PS = [0.0, 0.5, 1.0, 1.5, 2.0]


def test_growth_single_agent_follows_exponential_law_and_divides_at_ln2_over_g():
    p = Params(P=1.0, a_d=4.0, domain=50.0, seed=11, integrator="euler", dt=1e-3)
    ds = simulate(p, t_end=0.9, snapshot_every=0.05)
    counts = ds["count"].values
    rng = np.random.Generator(np.random.PCG64(p.seed))  # the founder's draws (run.py)
    rng.uniform(0.0, 2.0 * np.pi)
    g = rng.uniform(1.0 - p.sigma_g, 1.0 + p.sigma_g)
    assert g == pytest.approx(float(ds["growth_rate"].values[0]), rel=1e-7)  # float32 on disk
    t_div = math.log(2.0) / g  # L0 = L_d / 2 grows to L_d
    before = ds["time"].values < t_div - 1e-3
    assert counts[before].max() == 1 and counts[-1] == 2
    L = ds["length"].values[: int(counts[before].sum())]
    np.testing.assert_allclose(L, p.newborn_length * np.exp(g * ds["time"].values[before]),
                               rtol=1e-12)
    birth = ds["birth_time"].values[-2:]  # float32 on disk
    assert np.all(np.abs(birth - t_div) <= p.dt + 1e-6)


def _population_growth_rate(sigma_g: float) -> float:
    """Malthusian rate: 2 E[exp(-lam ln2 / g)] = 1, g ~ U[1 - s, 1 + s] (binary fission at
    doubling, generation time ln2/g)."""
    gs = np.linspace(1 - sigma_g, 1 + sigma_g, 4001)
    return brentq(lambda lam: 2 * np.trapezoid(np.exp(-lam * np.log(2) / gs), gs)
                  / (2 * sigma_g) - 1, 0.5, 1.5)


def test_number_of_agents_grows_as_exp_t_averaged_over_seeds():
    # soft contacts and a large step: the counting law does not depend on the mechanics
    runs = [simulate(Params(P=1.0, domain=1e3, seed=s, E=1.0, integrator="euler", dt=1e-2),
                     t_end=5.0, snapshot_every=0.5) for s in range(12)]
    t = runs[0]["time"].values
    mean_n = np.mean([r["count"].values for r in runs], axis=0)
    sel = t >= 2.0
    slope = np.polyfit(t[sel], np.log(mean_n[sel]), 1)[0]
    lam = _population_growth_rate(0.2)
    assert abs(lam - 1.0) < 0.02  # the model's time unit: N ~ e^t
    # tolerance: 12 seeds, generations synchronised early on -> ~10 % scatter of the slope
    assert abs(slope - lam) < 0.1, (slope, lam)


def _one_agent_run(P: float, sigma_theta: float, L_factor: float = 1.0) -> _Run:
    p = Params(P=P, a_d=4.0, domain=50.0, seed=3, sigma_theta=sigma_theta)
    run = _Run(p, skin=0.3 * p.width)
    run.found()
    s = run.state
    s.length[0] = p.division_length * L_factor
    s.x[0], s.y[0], s.theta[0] = 0.7, -0.3, 0.4
    run.system.refresh()
    return run


@pytest.mark.parametrize("P", PS)
def test_division_conserves_area_and_daughters_touch_tip_to_tip(P):
    run = _one_agent_run(P, sigma_theta=0.0, L_factor=1.001)
    s = run.state
    L0 = float(s.length[0])
    area0 = L0 * run.params.width
    run.divide(t=2.5)
    assert s.n == 2 and s.n_alive == 2
    assert math.isclose(float(np.sum(s.length)) * run.params.width, area0, rel_tol=1e-15)
    np.testing.assert_allclose(s.length, L0 / 2, rtol=1e-15)
    np.testing.assert_allclose([s.x.mean(), s.y.mean()], [0.7, -0.3], rtol=1e-14)
    assert np.all(s.birth_time == 2.5) and np.all(s.parent_id == 0)
    assert sorted(s.id.tolist()) == [1, 2]
    pts = np.zeros((2, 2))
    k, sep, *_ = contact_kernel(P, run.params.width, s.x[0], s.y[0], s.theta[0], s.length[0],
                                s.x[1], s.y[1], s.theta[1], s.length[1], pts)
    assert k == 0 and abs(sep) < 1e-12  # touching, zero overlap
    _, _, _, ov = run.system.rhs()
    assert np.all(ov == 0.0)


def test_division_noise_rotates_daughters_and_draws_new_growth_rates():
    run = _one_agent_run(1.0, sigma_theta=0.01)
    s = run.state
    g0 = float(s.growth_rate[0])
    run.divide(t=1.0)
    dth = s.theta - 0.4
    assert np.all(np.abs(dth) > 0) and np.all(np.abs(dth) < 0.06)  # 6 sigma
    assert np.all(s.growth_rate != g0)
    assert np.all(np.abs(s.growth_rate - 1.0) <= 0.2)


def _numpy_divide(run, t):
    """The division as numpy expressions (the implementation before the kernel): the
    brute-force reference of ``_Run.divide``."""
    s, p = run.state, run.params
    idx = np.flatnonzero((s.alive == 1) & (s.length >= p.division_length))
    idx = idx[np.argsort(s.id[idx], kind="stable")]
    m = len(idx)
    g = run.rng.uniform(1.0 - p.sigma_g, 1.0 + p.sigma_g, size=(m, 2))
    eta = run.rng.normal(0.0, p.sigma_theta, size=(m, 2))
    L, th, cx, cy = (s.length[idx].copy(), s.theta[idx].copy(), s.x[idx].copy(),
                     s.y[idx].copy())
    parent = s.id[idx].copy()
    qx, qy = 0.25 * L * np.cos(th), 0.25 * L * np.sin(th)
    ids = s.next_id + 2 * np.arange(m, dtype=np.int64)
    s.next_id += 2 * m
    s.add_agents(x=cx + qx, y=cy + qy, theta=th + eta[:, 1], length=0.5 * L,
                 growth_rate=g[:, 1], birth_time=np.full(m, t), id=ids + 1, parent_id=parent)
    s.x[idx], s.y[idx], s.theta[idx], s.length[idx] = cx - qx, cy - qy, th + eta[:, 0], 0.5 * L
    s.growth_rate[idx], s.birth_time[idx], s.id[idx], s.parent_id[idx] = g[:, 0], t, ids, parent


def test_division_kernel_matches_numpy_reference_with_many_parents_and_tombstones():
    p = Params(P=1.0, a_d=4.0, domain=80.0, seed=11, sigma_theta=0.05)
    rng = np.random.default_rng(4)
    n = 200
    st = State()
    st.add_agents(x=rng.uniform(-30, 30, n), y=rng.uniform(-30, 30, n),
                  theta=rng.uniform(-7, 7, n),
                  length=p.division_length * rng.uniform(0.7, 1.1, n),
                  growth_rate=rng.uniform(0.8, 1.2, n), birth_time=rng.uniform(0, 1, n),
                  id=rng.permutation(n) * 3, parent_id=np.full(n, -1))
    st.next_id = 3 * n
    st.alive[rng.random(n) < 0.1] = 0  # tombstones never divide
    runs = [_Run.from_state(p, _copy_state(st), 0.3 * p.width) for _ in range(2)]
    runs[0].divide(t=1.25)
    _numpy_divide(runs[1], 1.25)
    a, b = runs[0].state, runs[1].state
    assert a.n == b.n > n and a.next_id == b.next_id
    for k in ("id", "parent_id", "alive", "birth_time", "growth_rate", "length", "theta"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    # positions: numpy's and the kernel's cos/sin may differ in the last bit
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-13)
    assert runs[0].rng.bit_generator.state == runs[1].rng.bit_generator.state


def _copy_state(st):
    return State.from_arrays(st.to_arrays())


def test_state_views_follow_resizes_copies_and_pickles():
    import copy
    import pickle

    st = State(capacity=2)
    st.add_agents(x=np.arange(3.0), y=np.zeros(3), theta=np.zeros(3), length=np.ones(3),
                  growth_rate=np.ones(3), birth_time=np.zeros(3), id=np.arange(3),
                  parent_id=np.full(3, -1))
    assert st.capacity >= 3 and st.x.shape == (3,) and np.shares_memory(st.x, st._buf["x"])
    st.append(40)  # reallocates the buffers
    assert st.x.shape == (43,) and np.shares_memory(st.x, st._buf["x"])
    st.permute(np.array([2, 0]))
    assert st.x.tolist() == [2.0, 0.0] and st.alive.tolist() == [1, 1]
    for other in (copy.deepcopy(st), pickle.loads(pickle.dumps(st))):
        assert np.shares_memory(other.x, other._buf["x"])
        assert not np.shares_memory(other.x, st.x)
        other.x[0] = -1.0
        other.append(1)
        assert other.x.tolist() == [-1.0, 0.0, 0.0] and st.x.tolist() == [2.0, 0.0]


def _two_agents(P, kappa, a, b):
    p = Params(P=P, a_d=4.0, domain=100.0, kappa=kappa, E=1.0e4, integrator="euler", dt=1e-6)
    st = State()
    st.add_agents(x=np.array([a[0], b[0]]), y=np.array([a[1], b[1]]),
                  theta=np.array([a[2], b[2]]), length=np.array([a[3], b[3]]),
                  growth_rate=np.ones(2), birth_time=np.zeros(2), id=np.arange(2),
                  parent_id=np.full(2, -1))
    sysm = System(p, st, skin=0.2)
    sysm.refresh()
    return p, st, sysm


@pytest.mark.parametrize("kappa", [1.0, 2.5])
def test_two_rods_in_t_contact_first_euler_step_matches_mobility_tensor(kappa):
    # rod b stands on rod a's side (T shape): one contact point, normal +y, overlap delta0;
    # force on b is along b's axis (parallel mobility), on a across a's axis (kappa^-1)
    p0 = Params(a_d=4.0)
    w = p0.width
    La, Lb, s_off, delta0 = 2.6, 1.8, 0.35, 0.02
    yb = w / 2 + Lb / 2 - delta0
    p, st, sysm = _two_agents(1.0, kappa, (0.0, 0.0, 0.0, La), (s_off, yb, np.pi / 2, Lb))
    if st.x[0] != 0.0:  # the cell sort may swap the two slots
        order = np.argsort(st.id)
        st.permute(order)
        sysm.refresh()
    f = p.E * math.sqrt(w) * delta0**1.5
    Aa, Ab = La * w, Lb * w
    Ja = Aa * (La**2 + w**2) / 12  # J of a; b feels no torque (force along its axis)
    expect = {  # displacement per unit time (first step, Euler: exact velocity)
        "x": [0.0, 0.0],
        "y": [-f / (kappa * Aa), f / Ab],
        "theta": [-s_off * f / Ja, 0.0],
    }
    q0 = {k: getattr(st, k).copy() for k in expect}
    integ = make_integrator(p)
    h = integ.step(sysm, 0.0, 1e-6)
    assert h == 1e-6
    for k, v in expect.items():
        np.testing.assert_allclose((getattr(st, k) - q0[k]) / h, v, rtol=1e-9, atol=1e-9 * f)
    fb = pair_force_kernel(1.0, w, p.E, 0.0, 0.0, 0.0, La, s_off, yb, np.pi / 2, Lb)
    np.testing.assert_allclose(fb[:2], [0.0, f], rtol=1e-12, atol=1e-12 * f)


_SCENES = ["side_by_side", "tip_to_tip"]


@pytest.mark.parametrize("P", PS)
@pytest.mark.parametrize("scene", _SCENES)
def test_symmetric_contacts_do_not_rotate(P, scene):
    w = Params(a_d=4.0).width
    L = 2.4
    a, b = {
        "side_by_side": ((0.0, 0.0, 0.3, L), (-0.97 * w * math.sin(0.3),
                                               0.97 * w * math.cos(0.3), 0.3, L)),
        "tip_to_tip": ((0.0, 0.0, -1.1, L), (0.98 * L * math.cos(-1.1),
                                              0.98 * L * math.sin(-1.1), -1.1, L)),
    }[scene]
    p, st, sysm = _two_agents(P, 1.0, a, b)
    vx, vy, om, ov = sysm.rhs()
    assert ov.max() > 0
    speed = float(np.max(np.hypot(vx, vy)))
    assert speed > 0
    # equal and opposite
    np.testing.assert_allclose([vx[0], vy[0]], [-vx[1], -vy[1]], rtol=1e-12, atol=1e-12 * speed)
    # round-off only: |omega| * L << |v|
    assert np.max(np.abs(om)) * L < 1e-9 * speed, (om, speed)


def _relax_pair(name: str, h: float, t_end: float = 2e-4):
    """Two overlapping rods at an angle relax without growth; returns (x, y, theta) at t_end."""
    p = Params(P=1.0, a_d=4.0, domain=100.0, kappa=2.0, E=1.0e4, dt=h, integrator=name)
    w = p.width
    _, st, sysm = _two_agents(1.0, 2.0, (0.0, 0.0, 0.2, 2.4), (0.3, 0.85 * w, -0.15, 2.0))
    sysm.params = p
    integ = make_integrator(p)
    t = 0.0
    while t < t_end:
        sysm.prepare()
        t = integ.step(sysm, t, t_end)
    order = np.argsort(st.id)
    return np.concatenate([st.x[order], st.y[order], st.theta[order]]), integ.stats()


def test_integrators_converge_at_their_order_on_a_relaxing_pair():
    ref, _ = _relax_pair("heun", 1e-7)
    errs = {}
    for name in ("euler", "heun"):
        e = [np.max(np.abs(_relax_pair(name, h)[0] - ref)) for h in (4e-6, 2e-6)]
        errs[name] = e
        order = math.log2(e[0] / e[1])
        expected = {"euler": 1.0, "heun": 2.0}[name]
        assert abs(order - expected) < 0.3, (name, e, order)
    assert errs["heun"][1] < errs["euler"][1]
    _, stats = _relax_pair("heun", 2e-6)
    assert stats["rhs_evals"] == 2 * stats["steps"] == 200
