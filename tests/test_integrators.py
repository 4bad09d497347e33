"""Integrators (microdomains.sim.integrators): energy stability on hard scenes, convergence
order, the adaptive method's limits, the RKC coefficients and the spectral bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from microdomains.contact import contact_kernel
from microdomains.sim import Params
from microdomains.sim.forces import brute_force_velocities
from microdomains.sim.integrators import (
    _axes,
    _contact_scan,
    _expand_pairs,
    _scan,
    contact_energy,
    make_integrator,
    rkc_coefficients,
    spectral_bound,
    spectral_estimate,
)
from microdomains.sim.state import State
from microdomains.sim.system import System

E = 1.0e4
#: the stated stable setting of every integrator at E = 1e4 on these scenes. Euler and Heun
#: are stable for dt < 2 / lambda_max; the block-Gershgorin bounds of the scenes are 2.4e4
#: (compression), 4.6e4 (P = 2 pair) and 1.7e5 (jammed P = 0 lattice, 4 % overlaps on both
#: axes), so dt = 1e-5 (at dt = 5e-5 Euler raises the lattice's energy at step 4).
#: The adaptive and RKC methods choose their stability themselves.
STABLE = {
    "euler": {"dt": 1e-5},
    "heun": {"dt": 1e-5},
    "adaptive": {"dt": 1e-4, "rtol": 1e-3, "max_displacement": 0.01, "max_rotation": 0.01},
    "rkc1": {"dt": 1e-3},
    "rkc2": {"dt": 1e-3},
}
#: relative slack of "energy never increases" (round-off of the energy sum)
ENERGY_RTOL = 1e-12


def _system(P, agents, **kw):
    """System of agents given as rows (x, y, theta, L); no growth is applied."""
    a = np.asarray(agents, dtype=np.float64)
    p = Params(P=P, a_d=4.0, domain=1000.0, E=E, **kw)
    st = State()
    n = len(a)
    st.add_agents(x=a[:, 0].copy(), y=a[:, 1].copy(), theta=a[:, 2].copy(),
                  length=a[:, 3].copy(), growth_rate=np.ones(n), birth_time=np.zeros(n),
                  id=np.arange(n), parent_id=np.full(n, -1))
    sysm = System(p, st, skin=0.4 * p.width)
    sysm.refresh()
    return p, st, sysm


W = Params(a_d=4.0).width
L0 = 4.0 * W / 2  # newborn length


def _compression():
    """Two packs pushed 0.1 w into each other: 3 x 4 rods along x, and to their right a 4 x 2
    pack of rods along y whose first column overlaps the first pack's tips."""
    L = 1.2 * L0
    rows = [(i * L, j * 0.99 * W, 0.0, L) for i in range(3) for j in range(4)]
    x0 = 2.5 * L + 0.5 * W - 0.1 * W
    rows += [(x0 + k * 0.99 * W, 0.5 * L - 0.3 * W + m * L, 0.5 * math.pi, L)
             for k in range(4) for m in range(2)]
    return rows


def _divided_pair_p2():
    """Daughters of a P = 2 division (L_d/2 each, noise 0.01 rad) pressed tip to tip: their
    outer neighbours push them together by 0.1 w per contact."""
    Ld = 4.0 * W
    Lh = Ld / 2
    d = 0.1 * W
    rows = [(-Lh / 2 + d / 2, 0.0, 0.01, Lh), (Lh / 2 - d / 2, 0.0, -0.008, Lh),
            (-1.5 * Lh + 1.5 * d, 0.003, 0.0, Lh), (1.5 * Lh - 1.5 * d, -0.002, 0.0, Lh)]
    return rows


def _jammed_lattice_p0():
    """5 x 5 lattice of parallel rectangles (P = 0), 4 % overlap on both axes, perturbed."""
    rng = np.random.default_rng(3)
    L = 1.3 * L0
    rows = []
    for i in range(5):
        for j in range(5):
            rows.append((i * 0.96 * L + 1e-3 * W * rng.normal(), j * 0.96 * W
                         + 1e-3 * W * rng.normal(), 1e-3 * rng.normal(), L))
    return rows


SCENES = {"compression": (1.0, _compression), "divided_pair_P2": (2.0, _divided_pair_p2),
          "jammed_lattice_P0": (0.0, _jammed_lattice_p0)}


def _relax(name, P, rows, t_end, record_energy=False, **settings):
    p, st, sysm = _system(P, rows, integrator=name, **{**STABLE[name], **settings})
    integ = make_integrator(p)
    t = 0.0
    energies = [contact_energy(sysm)]
    while t < t_end:
        sysm.prepare()
        t = integ.step(sysm, t, t_end)
        if record_energy:
            energies.append(contact_energy(sysm))
    order = np.argsort(st.id)
    q = np.concatenate([st.x[order], st.y[order], st.theta[order]])
    return q, np.array(energies), integ


#: the P = 0 lattice's forces are not the gradient of U near the end of the relaxation since
#: contact.py commit 4e33d75 (blended near-tied SAT axes of intersecting sharp cores): even
#: Heun at dt = 2.5e-6 raises U there (by x4 at U ~ 1e-6 U0; Euler at 1e-5: rises of 0.5-2 %
#: from U ~ 0.9 % U0 on), so the strict criterion is an expected failure of the contact
#: model, not of the integrators (not strict: rkc1's 20 coarse steps happen to miss the
#: rises); the integrators are checked on the lattice while U > LATTICE_U_FLOOR * U0
#: instead (test below)
_CONTACT_NOT_CONSERVATIVE = pytest.mark.xfail(strict=False, reason=(
    "contact.py (4e33d75): P = 0 corner contacts with blended SAT axes are not conservative"))
LATTICE_U_FLOOR = 2e-2


@pytest.mark.parametrize("scene", [
    "compression", "divided_pair_P2",
    pytest.param("jammed_lattice_P0", marks=_CONTACT_NOT_CONSERVATIVE)])
@pytest.mark.parametrize("name", sorted(STABLE))
def test_energy_never_increases_in_a_relaxation_without_growth(scene, name):
    P, make = SCENES[scene]
    _, u, integ = _relax(name, P, make(), 0.02, record_energy=True)
    assert u[0] > 0.0
    rises = np.diff(u) > ENERGY_RTOL * u[:-1]
    assert not rises.any(), (name, scene, np.flatnonzero(rises)[:5], u[:5])
    assert u[-1] < 0.5 * u[0]  # it did relax
    assert integ.stats()["steps"] > 0


@pytest.mark.parametrize("name", sorted(STABLE))
def test_jammed_lattice_energy_falls_monotonically_until_the_contact_floor(name):
    P, make = SCENES["jammed_lattice_P0"]
    _, u, _ = _relax(name, P, make(), 0.02, record_energy=True)
    live = u[:-1] > LATTICE_U_FLOOR * u[0]
    rises = (np.diff(u) > ENERGY_RTOL * u[:-1]) & live
    assert not rises.any(), (name, np.flatnonzero(rises)[:5])
    assert u[-1] < LATTICE_U_FLOOR * u[0]  # it relaxed past the floor


def test_contact_energy_matches_brute_force_pair_sum_and_its_gradient_is_the_force():
    P, make = SCENES["jammed_lattice_P0"]
    p, st, sysm = _system(P, make())
    u = contact_energy(sysm)
    pts = np.empty((2, 2))
    brute = 0.0
    for a in range(st.n):
        for b in range(a + 1, st.n):
            k, _, _, _, o0, o1 = contact_kernel(p.P, p.width, st.x[a], st.y[a], st.theta[a],
                                                st.length[a], st.x[b], st.y[b], st.theta[b],
                                                st.length[b], pts)
            brute += sum(0.4 * p.E * math.sqrt(p.width) * d**2.5 for d in (o0, o1)[:k])
    assert u == pytest.approx(brute, rel=1e-12)
    # the force is -grad U: checked on rods (P = 1). On the jammed P = 0 lattice the y force of
    # agent 12 differs by 2 % from -dU/dy (corner-corner contacts of the diagonal neighbours:
    # the manifold is not exactly conservative there; contact.py, not the integrators)
    p, st, sysm = _system(1.0, _compression())
    u = contact_energy(sysm)
    _, _, _, _, fx, fy, tq = brute_force_velocities(p.P, p.width, p.E, p.kappa, st.x, st.y,
                                                    st.theta, st.length, st.alive)
    # central difference of U in one agent's coordinates = - force / torque
    k = int(np.argmax(np.abs(fx) + np.abs(fy)))  # the most loaded rod
    for arr, f in ((st.x, fx), (st.y, fy), (st.theta, tq)):
        e = 1e-7
        arr[k] += e
        up = contact_energy(sysm)
        arr[k] -= 2 * e
        um = contact_energy(sysm)
        arr[k] += e
        assert abs(-(up - um) / (2 * e) - f[k]) < 1e-5 * max(abs(f[k]), 1e-3 * u)
    assert abs(fx[k]) + abs(fy[k]) > 0


def _python_scan(p, st, pi, pj):
    """Energy, Gershgorin rows and contact list of the pairs as a plain Python loop (the
    reference of the kernel; same floating-point operations, so the same bits)."""
    w, E = p.width, p.E
    sw = math.sqrt(w)
    row = np.zeros(st.n)
    energy, cidx, cval = 0.0, [], []
    pts = np.empty((2, 2))

    def mobility(i, nx, ny, lever):
        ux, uy = math.cos(st.theta[i]), math.sin(st.theta[i])
        area = st.length[i] * w
        inv_j = 12.0 / (area * (st.length[i] * st.length[i] + w * w))
        npar = nx * ux + ny * uy
        return (npar * npar + (1.0 / p.kappa) * (1.0 - npar * npar)) / area + lever**2 * inv_j

    for a, b in zip(pi.tolist(), pj.tolist(), strict=True):
        if not (st.alive[a] and st.alive[b]):
            continue
        k, _, nx, ny, ov0, ov1 = contact_kernel(p.P, w, st.x[a], st.y[a], st.theta[a],
                                                st.length[a], st.x[b], st.y[b], st.theta[b],
                                                st.length[b], pts)
        for c in range(k):
            d = (ov0, ov1)[c]
            if not d > 0.0:
                continue
            energy += 0.4 * E * sw * d * d * math.sqrt(d)
            kc = 1.5 * E * sw * math.sqrt(d)
            la = (pts[c, 0] - st.x[a]) * ny - (pts[c, 1] - st.y[a]) * nx
            lb = (pts[c, 0] - st.x[b]) * ny - (pts[c, 1] - st.y[b]) * nx
            mua, mub = mobility(a, nx, ny, la), mobility(b, nx, ny, lb)
            cross = math.sqrt(mua * mub)
            row[a] += kc * (mua + cross)
            row[b] += kc * (mub + cross)
            cidx.append((a, b))
            cval.append((kc, nx, ny, la, lb))
    return energy, row, np.array(cidx, np.int64).reshape(-1, 2), np.array(cval).reshape(-1, 5)


@pytest.mark.parametrize("P", [0.0, 1.0, 2.0])
def test_contact_scan_equals_python_reference_with_tombstones_and_twins(P):
    # a dense disk of ~800 agents with tombstones and twins
    rng = np.random.default_rng(int(10 * P) + 3)
    n = 800
    r = 14.0 * np.sqrt(rng.random(n))
    phi = rng.uniform(0, 2 * np.pi, n)
    agents = np.column_stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-4, 4, n),
                              rng.uniform(L0, 2 * L0, n)])
    p, st, sysm = _system(P, agents)
    st.alive[rng.random(n) < 0.05] = 0
    sysm.refresh()
    nl = sysm.nlist
    parents = np.flatnonzero(st.alive)[::37]
    children = st.append(len(parents))
    for k in ("x", "y", "theta", "length"):
        getattr(st, k)[children] = getattr(st, k)[parents] + (0.01 if k != "length" else 0.0)
    st.alive[children] = 1
    nl.add_twins(parents, children)
    pi, pj = _expand_pairs(nl.order, nl.start, nl.nbr, nl.twin)
    u0, row0, cidx0, cval0 = _python_scan(p, st, pi, pj)
    nc0 = len(cidx0)
    assert nc0 > n  # a dense scene: most agents touch
    row = np.full(st.n, np.nan)
    cidx = np.full((2 * len(pi), 2), -7, np.int64)
    cval = np.full((2 * len(pi), 5), np.nan)
    ux, uy = np.empty(st.n), np.empty(st.n)
    _axes(st.theta, ux, uy)
    u, nc = _contact_scan(p.P, p.width, p.E, p.kappa, st.x, st.y, ux, uy, st.length,
                          st.alive, pi, pj, row, cidx, cval)
    assert (u, nc) == (u0, nc0)
    assert np.array_equal(row, row0)
    assert np.array_equal(cidx[:nc], cidx0) and np.array_equal(cval[:nc], cval0)
    # and the wrapper the integrator calls
    u, row, cidx, cval, nc = _scan(sysm)
    assert (u, nc) == (u0, nc0) and np.array_equal(row, row0)


def test_spectral_bound_bounds_the_largest_eigenvalue_of_the_linearisation():
    P, make = SCENES["compression"]
    p, st, sysm = _system(P, make())
    rho = spectral_bound(sysm)
    lam_max = _jacobian_lambda_max(p, st)
    assert lam_max > 0.0
    assert lam_max <= rho  # a bound
    assert rho < 4.0 * lam_max  # and not a useless one


def _dense_from_contact_list(p, st, sysm):
    """M^{1/2} K M^{1/2} assembled densely from the scan's contact list (K = sum_c k_c g g^T,
    g = (n, lever_a) on a and -(n, lever_b) on b), M^{1/2} by eigendecomposition per agent."""
    _, _, cidx, cval, nc = _scan(sysm)
    n = st.n
    K = np.zeros((3 * n, 3 * n))
    for c in range(nc):
        a, b = cidx[c]
        kc, nx, ny, la, lb = cval[c]
        g = np.zeros(3 * n)
        g[3 * a:3 * a + 3] = (nx, ny, la)
        g[3 * b:3 * b + 3] = (-nx, -ny, -lb)
        K += kc * np.outer(g, g)
    msq = np.zeros((3 * n, 3 * n))
    for i in range(n):
        area = st.length[i] * p.width
        u = np.array([math.cos(st.theta[i]), math.sin(st.theta[i])])
        m2 = (np.outer(u, u) + (np.eye(2) - np.outer(u, u)) / p.kappa) / area
        w2, v2 = np.linalg.eigh(m2)
        msq[3 * i:3 * i + 2, 3 * i:3 * i + 2] = v2 @ np.diag(np.sqrt(w2)) @ v2.T
        msq[3 * i + 2, 3 * i + 2] = math.sqrt(12.0 / (area * (st.length[i] ** 2 + p.width**2)))
    return msq @ K @ msq


def _jacobian_lambda_max(p, st):
    """Largest -Re(eigenvalue) of the rhs Jacobian by central differences (brute force)."""
    n = st.n
    q0 = np.concatenate([st.x, st.y, st.theta]).copy()

    def f(q):
        v = brute_force_velocities(p.P, p.width, p.E, p.kappa, q[:n], q[n:2 * n], q[2 * n:],
                                   st.length, st.alive)
        return np.concatenate(v[:3])

    eps = 1e-7
    jac = np.empty((3 * n, 3 * n))
    for k in range(3 * n):
        dq = np.zeros(3 * n)
        dq[k] = eps
        jac[:, k] = (f(q0 + dq) - f(q0 - dq)) / (2 * eps)
    return float(np.max(-np.linalg.eigvals(jac).real))


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_spectral_estimate_is_the_top_eigenvalue_of_the_linearised_stiffness(scene):
    P, make = SCENES[scene]
    p, st, sysm = _system(P, make())
    lam_max = float(np.linalg.eigvalsh(_dense_from_contact_list(p, st, sysm))[-1])
    # Lanczos with as many steps as dimensions: the dense answer up to round-off
    est, gersh = spectral_estimate(sysm, steps=3 * st.n)
    assert est == pytest.approx(lam_max, rel=1e-8)
    assert gersh == pytest.approx(spectral_bound(sysm), rel=1e-12)
    assert lam_max <= gersh * (1 + 1e-9)
    # the production number of steps: at most 2 % low (RHO_SAFETY = 1.2 covers it)
    est30, _ = spectral_estimate(sysm)
    assert 0.98 * lam_max <= est30 <= gersh * (1 + 1e-12)
    assert spectral_estimate(sysm)[0] == est30  # deterministic
    # against the physics: the Jacobian of the brute-force rhs. The linearisation drops the
    # geometric term and, for blended SAT axes (the P = 2 pair), the change of the blend
    # weights, so it is conservative there (measured: 1.37x at the P = 2 pair, 1.00x else)
    lam_jac = _jacobian_lambda_max(p, st)
    assert 0.97 * lam_jac <= est <= 1.5 * lam_jac


def test_spectral_estimate_uses_no_blas_reduction(monkeypatch):
    # a BLAS norm is rounded by BLAS's own thread count (1 ulp apart on 1 and 2 OpenBLAS
    # threads: the trajectory depended on the machine's cores) and woke OpenBLAS's spinning
    # threads, which stalled the next two-thread force evaluations (wait_policy.md)
    P, make = SCENES["compression"]
    p, st, sysm = _system(P, make())
    want = spectral_estimate(sysm)

    def no_blas(*args, **kw):
        raise AssertionError("spectral_estimate called np.linalg.norm")

    monkeypatch.setattr(np.linalg, "norm", no_blas)
    assert spectral_estimate(sysm) == want


def test_spectral_estimate_of_a_contact_free_state_is_zero():
    p, st, sysm = _system(1.0, [(0.0, 0.0, 0.0, L0), (10.0, 0.0, 0.0, L0)])
    assert spectral_estimate(sysm) == (0.0, 0.0)


@pytest.mark.parametrize("order, eps", [(1, None), (1, 0.05), (2, None)])
def test_rkc_stability_polynomial_is_consistent_and_bounded_on_its_interval(order, eps):
    for s in (2, 3, 5, 9):
        c = rkc_coefficients(s, order, eps)
        z = np.linspace(-c["beta"], 0.0, 2001)
        y0 = np.ones_like(z)
        yp2, yp = y0, y0 + c["mut"][1] * z * y0
        for j in range(2, s + 1):
            yn = c["mu"][j] * yp + c["nu"][j] * yp2 + c["mut"][j] * z * yp
            if order == 2:
                yn += (1 - c["mu"][j] - c["nu"][j]) * y0 + c["gt"][j] * z * y0
            yp2, yp = yp, yn
        assert np.max(np.abs(yp)) <= 1.0 + 1e-9, (s, order)
        # Taylor: R(z) = 1 + z + z^2/2 + ... to the method's order
        hz = 1e-3
        y = [1.0, 1.0 - c["mut"][1] * hz]
        for j in range(2, s + 1):
            yn = c["mu"][j] * y[-1] + c["nu"][j] * y[-2] - c["mut"][j] * hz * y[-1]
            if order == 2:
                yn += (1 - c["mu"][j] - c["nu"][j]) - c["gt"][j] * hz
            y.append(yn)
        err = abs(y[-1] - math.exp(-hz))
        assert err < 2.0 * hz ** (order + 1), (s, order, err)
    assert rkc_coefficients(10, 1, 0.05)["beta"] > 1.9 * 100
    assert rkc_coefficients(10, 1)["beta"] > 1.25 * 100  # the default eps = 1
    assert rkc_coefficients(10, 2)["beta"] > 0.6 * 100


@pytest.mark.parametrize("s", [2, 3, 5, 9, 20])
def test_rkc1_default_damping_halves_stiff_modes_every_step(s):
    """Away from z = 0 (where w0 + w1 z lies in [-1, 1]) |R(z)| <= 1 / T_s(w0): below 0.5 at
    the default eps = RKC1_DAMPING = 1 (a newborn's fast relaxation decays), while
    eps = 0.05 lets stiff modes keep 95 % of their amplitude per step."""
    from microdomains.sim.integrators import RKC1_DAMPING

    def stiff_max(eps):
        c = rkc_coefficients(s, 1, eps)
        e = RKC1_DAMPING if eps is None else eps
        w0 = 1.0 + e / s**2
        w1 = (1.0 + w0) / c["beta"]
        z = np.linspace(-c["beta"], -(w0 - 1.0) / w1, 4001)
        y2, y1 = np.ones_like(z), 1.0 + c["mut"][1] * z
        for j in range(2, s + 1):
            y2, y1 = y1, c["mu"][j] * y1 + c["nu"][j] * y2 + c["mut"][j] * z * y1
        return float(np.max(np.abs(y1))), 1.0 / math.cosh(s * math.acosh(w0))

    worst, bound = stiff_max(None)
    assert worst <= bound + 1e-9
    assert worst < 0.5
    worst_old, _ = stiff_max(0.05)
    assert worst_old > 0.9
    with pytest.raises(ValueError, match="damping"):
        rkc_coefficients(s, 1, 0.0)


def _pair_rows():
    return [(0.0, 0.0, 0.2, 2.4), (0.3, 0.85 * W, -0.15, 2.0)]


@pytest.mark.parametrize(("name", "expected", "stages"),
                         [("euler", 1, None), ("heun", 2, None), ("rkc1", 1, 4),
                          ("rkc2", 2, 4)])
def test_fixed_step_methods_converge_at_their_order_on_a_relaxing_pair(name, expected,
                                                                       stages):
    ref, _, _ = _relax("heun", 1.0, _pair_rows(), 2e-4, dt=2.5e-8)
    errs = []
    for h in (8e-6, 4e-6):
        p, st, sysm = _system(1.0, _pair_rows(), integrator=name, dt=h)
        integ = make_integrator(p)
        if stages is not None:
            integ.fixed_stages = stages
        t = 0.0
        while t < 2e-4:
            sysm.prepare()
            t = integ.step(sysm, t, 2e-4)
        o = np.argsort(st.id)
        errs.append(np.max(np.abs(np.concatenate([st.x[o], st.y[o], st.theta[o]]) - ref)))
    order = math.log2(errs[0] / errs[1])
    assert abs(order - expected) < 0.3, (name, errs, order)
    if stages is not None:
        assert integ.stats()["stages"] == stages * integ.stats()["steps"]


def test_adaptive_error_falls_with_rtol_and_limits_are_respected():
    ref, _, _ = _relax("heun", 1.0, _pair_rows(), 2e-3, dt=1e-7)
    errs = []
    for rtol in (1e-4, 1e-5):
        q, _, integ = _relax("adaptive", 1.0, _pair_rows(), 2e-3, rtol=rtol,
                             max_displacement=0.05, max_rotation=0.05)
        errs.append(float(np.max(np.abs(q - ref))))
    assert errs[1] < errs[0] / 3.0, errs
    assert errs[1] < 10 * 1e-5
    # limits: tight caps on a compression scene
    P, make = SCENES["compression"]
    md, mr, dt_max = 0.002, 0.003, 2e-4
    _, _, integ = _relax("adaptive", P, make(), 0.01, rtol=1e-2, max_displacement=md,
                         max_rotation=mr, dt_max=dt_max, dt=1e-2)
    st = integ.stats()
    assert st["max_step_displacement"] <= md * W * (1 + 1e-9)
    assert st["max_step_rotation"] <= mr * (1 + 1e-9)
    assert st["dt_max"] <= dt_max * (1 + 1e-12)
    assert st["rhs_evals"] == 2 * st["steps"] + st["rejected_steps"]


def test_adaptive_rejects_a_too_large_step_and_counts_it():
    P, make = SCENES["compression"]
    _, _, integ = _relax("adaptive", P, make(), 1e-3, rtol=1e-4, max_displacement=1.0,
                         max_rotation=1.0, dt=1e-3)
    st = integ.stats()
    assert st["rejected_steps"] >= 1
    assert st["rhs_evals"] == 2 * st["steps"] + st["rejected_steps"]


def test_integrators_are_deterministic():
    P, make = SCENES["compression"]
    for name in ("adaptive", "rkc1", "rkc2"):
        a = _relax(name, P, make(), 0.005)[0]
        b = _relax(name, P, make(), 0.005)[0]
        assert np.array_equal(a, b), name


def test_state_round_trip_continues_identically():
    P, make = SCENES["compression"]
    for name in ("adaptive", "rkc2"):
        p, st, sysm = _system(P, make(), integrator=name, **STABLE[name])
        integ = make_integrator(p)
        t = 0.0
        for _ in range(3):
            sysm.prepare()
            t = integ.step(sysm, t, 0.01)
        other = make_integrator(p)
        other.set_state(integ.get_state())
        assert other.stats() == integ.stats()


def test_adaptive_step_underflow_fails_loudly():
    P, make = SCENES["compression"]
    p, st, sysm = _system(P, make(), integrator="adaptive", rtol=1e-30)
    integ = make_integrator(p)
    sysm.prepare()
    with pytest.raises(FloatingPointError, match="step size underflow"):
        integ.step(sysm, 0.0, 1e-3)


def test_rkc_uses_more_stages_for_a_larger_step_and_fails_loudly_on_nan():
    P, make = SCENES["compression"]
    stages = {}
    for dt in (2e-4, 2e-3):
        _, _, integ = _relax("rkc1", P, make(), 4e-3, dt=dt)
        stages[dt] = integ.stats()["stages_max"]
    assert stages[2e-3] > stages[2e-4]
    p, st, sysm = _system(P, make(), integrator="rkc2", dt=1e-3)
    integ = make_integrator(p)
    st.x[3] = np.nan
    with pytest.raises(FloatingPointError):
        sysm.prepare()
        integ.step(sysm, 0.0, 1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("P", [0.0, 2.0])
def test_rkc1_default_fills_sharp_cornered_d30_disks_stably(P):
    """Hard cases (r_c = 0) at the default (calibrated E = 1.8e5, rkc1, dt = 1e-3): the colony
    reaches the rim, no NaN (a blow-up raises), bounded overlap, every step inside the skin
    budget, and the step guards reject only a small fraction of the steps."""
    from microdomains.sim import simulate
    from microdomains.sim.integrators import DISPLACEMENT_GUARD_OVER_W, ROTATION_GUARD

    p = Params(P=P, a_d=4.0, domain=30.0, seed=5)
    assert (p.integrator, p.dt, p.E) == ("rkc1", 1e-3, 1.8e5)
    ds = simulate(p, 7.5, snapshot_every=0.5)
    a = ds.attrs
    assert a["n_removals"] > 0
    # measured (seed 5): P = 2 506 agents at t = 7.5; P = 0 grows as one straight column of
    # flat-tipped rectangles that leaves through the rim (15 agents, about D / L_d): stiff
    # flat tips do not buckle. Max overlap ~0.01 w; 66-68 of ~7500 steps cut by the guards
    # (without the displacement guard single steps moved agents by 2.5 w)
    assert int(ds["count"].values[-1]) > (150 if P == 2.0 else 30.0 / p.division_length)
    assert a["max_overlap"] < 0.15 * p.width
    assert a["integrator_max_step_displacement"] <= DISPLACEMENT_GUARD_OVER_W * p.width
    assert a["integrator_max_step_rotation"] <= ROTATION_GUARD
    assert a["integrator_step_cuts"] < 0.02 * a["integrator_steps"]


def test_rkc_rejects_and_halves_a_step_that_turns_an_agent_too_far():
    from microdomains.sim.integrators import ROTATION_GUARD

    P, make = SCENES["divided_pair_P2"]
    p, st, sysm = _system(P, make(), integrator="rkc1", dt=0.05)
    integ = make_integrator(p)
    integ.fixed_stages = 1  # an explicit Euler step far beyond its stability limit
    t = 0.0
    while t < 0.05:
        sysm.prepare()
        t = integ.step(sysm, t, 0.05)
    s = integ.stats()
    assert s["rejected_steps"] >= 1 and s["step_cuts"] >= 1
    assert s["max_step_rotation"] <= ROTATION_GUARD
    assert s["dt_min"] < 0.05


@pytest.mark.parametrize("order2", [False, True])
def test_rkc_stage_pass_equals_the_numpy_recursion_bitwise(order2):
    """The fused stage pass computes mu Y1 + nu Y2 + (mu~ h) F [+ (g0 Y0 + (g~ h) F0)] in the
    numpy association order, bit for bit, and counts non-finite velocities."""
    from microdomains.sim.integrators import _extent, _rkc_stage, _rkc_start

    rng = np.random.default_rng(7)
    n = 257
    yp, ypp, y0, f0 = (rng.standard_normal((3, n)) for _ in range(4))
    f = rng.standard_normal((3, n))
    mu, nu, muth, g0, gth = 1.9, -0.93, 3.1e-4, 0.03, -1.7e-5
    out = np.empty((3, n))
    bad = _rkc_stage(mu, nu, muth, g0, gth, order2, yp, ypp, f[0], f[1], f[2], y0, f0, out)
    ref = mu * yp + nu * ypp + muth * f
    if order2:
        ref += g0 * y0 + gth * f0
    assert bad == 0 and np.array_equal(out, ref)
    f[1, 5] = np.nan
    f[2, 9] = np.inf
    assert _rkc_stage(mu, nu, muth, g0, gth, order2, yp, ypp, f[0], f[1], f[2], y0, f0,
                      out) == 2
    # start pass: copies of the state and of F(Y0), non-finite entries counted
    q = rng.standard_normal((3, n))
    y0c, f0c = np.empty((3, n)), np.empty((3, n))
    assert _rkc_start(q[0], q[1], q[2], f[0], f[1], f[2], y0c, f0c) == 2
    assert np.array_equal(y0c, q) and np.array_equal(f0c, f, equal_nan=True)
    # Y1 = Y0 + (mu~_1 h) F(Y0) is the stage pass with mu = 1, nu = 0, bit for bit
    fin = np.isfinite(f).all(axis=0)
    y1 = np.empty((3, n))
    _rkc_stage(1.0, 0.0, muth, 0.0, 0.0, False, q, q, f[0], f[1], f[2], q, f, y1)
    assert np.array_equal(y1[:, fin], (q + muth * f)[:, fin])
    disp, rot = _extent(yp, ypp)
    assert disp == np.sqrt(np.max((yp[0] - ypp[0]) ** 2 + (yp[1] - ypp[1]) ** 2))
    assert rot == np.max(np.abs(yp[2] - ypp[2]))
