"""Time integrators of the overdamped equations of motion, swappable by name.

Contract (an integrator is a small state plus a step function, as in jax-md ``simulate``)
----------------------------------------------------------------------------------------
- A subclass of :class:`Integrator` registers itself in :data:`INTEGRATORS` under its
  ``name``; :func:`make_integrator` builds it from :class:`~microdomains.sim.Params`
  (``params.integrator`` and the fields it uses: ``dt``, ``max_displacement``, ...).
- ``step(system, t, t_stop) -> t_new`` advances ``system.state`` positions and angles from
  ``t`` to ``t_new <= t_stop`` (exactly ``t_stop`` when it gets there), calling
  ``system.rhs`` as often as it needs. The driver has called ``system.prepare()`` before, and
  applies growth, division and removal after (events between steps), so ``step`` never sees a
  change of the agent set.
- ``stats()`` returns counters for the output attributes (at least ``steps``, ``rhs_evals``,
  ``max_step_displacement``, ``max_step_rotation``); ``get_state()`` / ``set_state()``
  round-trip the integrator's own state (plain floats) through a checkpoint, so a resumed run
  continues bit-identically.

To add an integrator: subclass, set ``name``, implement ``step`` (update ``self._stats``),
and add the name to :data:`microdomains.sim.params.INTEGRATOR_NAMES` and the config schema.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from .._jit import njit
from ..contact import contact_kernel_uv
from .neighbours import boxes_overlap
from .params import Params

#: relative slack when counting the remaining steps of a segment (absorbs round-off in t)
STEP_COUNT_RTOL = 1e-9
#: a step that turns some agent by more than this (rad; the clustering tolerance) is counted
#: in ``large_rotation_steps``: a symptom of an unstable or inaccurate step
ROTATION_WARN = 0.05

#: an RKC step that turns some agent by more than this (rad) is rejected and halved: the
#: linear stability bound does not cover contacts that change within the step (measured on
#: a D = 150 scene at E = 1e4, dt = 1e-3: single steps turning agents by 6.8 rad (rkc1) and
#: 42 rad (rkc2) without the guard)
ROTATION_GUARD = 0.5
#: ... or moves an agent further than this many widths: a blow-up guard. The linear bound
#: does not cover contacts that change within the step: at the calibrated E = 1.8e5, P = 0,
#: D = 30, rkc1 dt = 1e-3 moved single agents by 2.5 w in one step without it (0.035 w at
#: E = 1e4). The neighbour list needs no budget from it (every stage's rhs checks the list).
#: 0.4 w, not the 0.2 w of before: at D = 150 newborn daughters move 0.12-0.25 w in their
#: first rkc1 step (dt = 1e-3), so 0.2 w rejected a third of the attempts (27 380 against
#: 18 290 force evaluations per time unit). The halved steps did resolve the newborns'
#: relaxation: with eps = 0.05 the 0.4 w guard alone raised their orientation error 1.5x
#: (<s> -0.014 +- 0.008); with RKC1_DAMPING = 1 it is below the old default's
#: (benchmarks/work_precision_d150.py, variants "guards 0.5/0.4 ...")
DISPLACEMENT_GUARD_OVER_W = 0.4
#: damping eps of RKC1. |R(z)| <= 1/T_s(1 + eps/s^2) ~ 1/cosh(sqrt(2 eps)) away from z = 0:
#: eps = 0.05 (Verwer et al. 1990; beta ~ 1.93 s^2) damps a stiff mode by only 0.95 per
#: step, so a newborn daughter's fast relaxation (the stiffest modes at D = 150) rings for
#: tens of steps; eps = 1 damps it by 0.46 per step for beta ~ 1.26 s^2 (1.24x the stages).
#: Measured at D = 150, dt = 1e-3 (work_precision_d150.py --phase newborn): newborn
#: orientation error against dt = 2.5e-5 after 0.02 time units 0.6-0.8x that of eps = 0.05
#: with the 0.2 w guard, at 0.79x its force evaluations (with the 0.4 w guard); eps = 0.5
#: was cheaper still but biased <s> by -0.026 +- 0.008
RKC1_DAMPING = 1.0
#: damping of RKC2 (Sommeijer, Shampine & Verwer 1997)
RKC2_DAMPING = 2.0 / 13.0

INTEGRATORS: dict[str, type[Integrator]] = {}


def _remaining(t: float, t_stop: float) -> float:
    """Time left in the segment [t, t_stop]; an empty segment is a caller error."""
    remaining = t_stop - t
    if not remaining > 0.0:
        raise ValueError(f"step from t={t!r} to t_stop={t_stop!r}: nothing to do")
    return remaining


def _equal_steps(remaining: float, dt: float) -> tuple[int, float]:
    """Cut a segment into ``n`` equal steps ``h <= dt`` (so snapshots fall on step ends)."""
    n = max(1, math.ceil(remaining / dt * (1.0 - STEP_COUNT_RTOL)))
    return n, remaining / n


@njit
def _euler_update(x, y, theta, vx, vy, om, h):
    """q += h * v in place; returns (max |dr|, max |dtheta|) of this step."""
    dmax = 0.0
    rmax = 0.0
    for i in range(len(x)):
        dx = h * vx[i]
        dy = h * vy[i]
        dt = h * om[i]
        x[i] += dx
        y[i] += dy
        theta[i] += dt
        d = dx * dx + dy * dy
        if d > dmax:
            dmax = d
        if abs(dt) > rmax:
            rmax = abs(dt)
    return np.sqrt(dmax), rmax


class Integrator:
    """Base class: bookkeeping of step statistics (see module docstring)."""

    name: ClassVar[str] = ""

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.name:
            INTEGRATORS[cls.name] = cls

    def __init__(self, params: Params) -> None:
        self.params = params
        self._stats = {"steps": 0.0, "rhs_evals": 0.0, "rejected_steps": 0.0,
                       "max_step_displacement": 0.0, "max_step_rotation": 0.0,
                       "dt_min": math.inf, "dt_max": 0.0, "large_rotation_steps": 0.0}

    def step(self, system, t: float, t_stop: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _record(self, h: float, disp: float, rot: float, evals: int) -> None:
        s = self._stats
        s["steps"] += 1
        s["rhs_evals"] += evals
        s["max_step_displacement"] = max(s["max_step_displacement"], disp)
        s["max_step_rotation"] = max(s["max_step_rotation"], rot)
        if rot > ROTATION_WARN:
            s["large_rotation_steps"] += 1
        s["dt_min"] = min(s["dt_min"], h)
        s["dt_max"] = max(s["dt_max"], h)

    def stats(self) -> dict[str, float]:
        return dict(self._stats)

    def get_state(self) -> dict[str, float]:
        return dict(self._stats)

    def set_state(self, state: dict[str, float]) -> None:
        self._stats.update({k: float(v) for k, v in state.items()})


class Euler(Integrator):
    """Explicit Euler, q_{n+1} = q_n + h f(q_n), with the fixed step ``params.dt``.

    Each segment [t, t_stop] (between snapshots) is cut into equal steps
    h = (t_stop - t) / ceil((t_stop - t) / dt) <= dt, so snapshots fall on step boundaries.
    Stable for h below about 2 / lambda_max of the contact stiffness (see issue 9).
    """

    name = "euler"

    def step(self, system, t: float, t_stop: float) -> float:
        n, h = _equal_steps(_remaining(t, t_stop), self.params.dt)
        vx, vy, om, _ = system.rhs()
        s = system.state
        disp, rot = _euler_update(s.x, s.y, s.theta, vx, vy, om, h)
        self._record(h, disp, rot, 1)
        return t_stop if n == 1 else t + h


class Heun(Integrator):
    """Heun's method (explicit trapezoidal rule, second order) with the fixed step
    ``params.dt``, cut into equal steps per segment as :class:`Euler`:

        k1 = f(q_n),  k2 = f(q_n + h k1),  q_{n+1} = q_n + (h/2)(k1 + k2).

    Two right-hand sides per step; the second at trial coordinates (the neighbour list is
    checked, and rebuilt if needed, for them). No error control (see issue 9).
    """

    name = "heun"

    def step(self, system, t: float, t_stop: float) -> float:
        n, h = _equal_steps(_remaining(t, t_stop), self.params.dt)
        s = system.state
        q0 = (s.x.copy(), s.y.copy(), s.theta.copy())
        k1 = [a.copy() for a in system.rhs()[:3]]
        trial = [q + h * k for q, k in zip(q0, k1, strict=True)]
        k2 = system.rhs(*trial)[:3]
        for arr, q, a, b in zip((s.x, s.y, s.theta), q0, k1, k2, strict=True):
            arr[:] = q + 0.5 * h * (a + b)
        disp = float(np.sqrt(np.max((s.x - q0[0]) ** 2 + (s.y - q0[1]) ** 2))) if s.n else 0.0
        rot = float(np.max(np.abs(s.theta - q0[2]))) if s.n else 0.0
        self._record(h, disp, rot, 2)
        return t_stop if n == 1 else t + h


# --------------------------------------------------------------------------------------------
# contact scan: energy and a spectral-radius bound of the linearised dynamics
# --------------------------------------------------------------------------------------------
@njit
def _expand_pairs(order, start, nbr, twin):
    """Candidate pairs of a neighbour list as slot arrays ``(i, j)`` (m,), twins expanded
    (same set as :meth:`NeighbourList.pairs`, in a fixed order)."""
    m = 0
    for p in range(len(order)):
        a = order[p]
        for k in range(start[p], start[p + 1]):
            b = nbr[k]
            m += (1 + (twin[a] >= 0)) * (1 + (twin[b] >= 0))
    for a in range(len(twin)):
        if twin[a] >= 0:
            m += 1
    ii = np.empty(m, np.int64)
    jj = np.empty(m, np.int64)
    q = 0
    for p in range(len(order)):
        a = order[p]
        for k in range(start[p], start[p + 1]):
            b = nbr[k]
            for u in range(2):
                aa = a if u == 0 else twin[a]
                if aa < 0:
                    continue
                for v in range(2):
                    bb = b if v == 0 else twin[b]
                    if bb < 0:
                        continue
                    ii[q] = aa
                    jj[q] = bb
                    q += 1
    for a in range(len(twin)):
        if twin[a] >= 0:
            ii[q] = a
            jj[q] = twin[a]
            q += 1
    return ii, jj


@njit
def _mobility_along(nx, ny, cx, ux, uy, area, inv_kappa, inv_j):
    """g^T M g of one agent for a contact gradient g = (n, c) (translation n, rotation c)."""
    npar = nx * ux + ny * uy
    return (npar * npar + inv_kappa * (1.0 - npar * npar)) / area + cx * cx * inv_j


@njit
def _axes(theta, ux, uy):
    """ux, uy = cos(theta), sin(theta) per agent (the scan's trigonometry once per agent, not
    four calls per pair; the same math.cos/sin, so the same bits)."""
    for i in range(len(theta)):
        ux[i] = math.cos(theta[i])
        uy[i] = math.sin(theta[i])


@njit
def _contact_scan(P, w, E, kappa, x, y, ux, uy, length, alive, pi, pj, row, cidx, cval):
    """Overlap energy, block-Gershgorin row sums and the contact list of the linearisation.

    For every manifold point c of the pairs (pi[k], pj[k]) with overlap delta_c > 0:
    U += (2/5) E sqrt(w) delta_c^{5/2} (the potential of f = E sqrt(w) delta^{3/2}), and
    with the contact stiffness k_c = (3/2) E sqrt(w) delta_c^{1/2} and mu_{c,i} = g_i^T M_i g_i
    (g_i the gradient of delta_c in agent i's coordinates, M_i its mobility):
    row[i] += k_c (mu_{c,i} + sqrt(mu_{c,i} mu_{c,j})). ``row`` (n,) is overwritten.
    Contact c is stored as cidx[c] = (a, b) and cval[c] = (k_c, n_x, n_y, lever_a, lever_b)
    with d delta_c = n.(dr_a - dr_b) + lever_a dtheta_a - lever_b dtheta_b (capacity: two
    rows per pair). Returns (U, number of contacts).
    """
    for i in range(len(row)):
        row[i] = 0.0
    pts = np.empty((2, 2))
    inv_kappa = 1.0 / kappa
    sw = math.sqrt(w)
    energy = 0.0
    nc = 0
    for q in range(len(pi)):
        a = pi[q]
        b = pj[q]
        if not (alive[a] and alive[b]):
            continue
        uax = ux[a]
        uay = uy[a]
        ubx = ux[b]
        uby = uy[b]
        if not boxes_overlap(x[b] - x[a], y[b] - y[a], uax, uay, length[a], ubx, uby,
                             length[b], w):
            continue
        k, _, nx, ny, ov0, ov1 = contact_kernel_uv(P, w, x[a], y[a], uax, uay, length[a],
                                                   x[b], y[b], ubx, uby, length[b], pts)
        area_a = length[a] * w
        area_b = length[b] * w
        inv_ja = 12.0 / (area_a * (length[a] * length[a] + w * w))
        inv_jb = 12.0 / (area_b * (length[b] * length[b] + w * w))
        for c in range(k):
            d = ov0 if c == 0 else ov1
            if not d > 0.0:
                continue
            energy += 0.4 * E * sw * d * d * math.sqrt(d)
            kc = 1.5 * E * sw * math.sqrt(d)
            ca = (pts[c, 0] - x[a]) * ny - (pts[c, 1] - y[a]) * nx
            cb = (pts[c, 0] - x[b]) * ny - (pts[c, 1] - y[b]) * nx
            mua = _mobility_along(nx, ny, ca, uax, uay, area_a, inv_kappa, inv_ja)
            mub = _mobility_along(nx, ny, cb, ubx, uby, area_b, inv_kappa, inv_jb)
            cross = math.sqrt(mua * mub)
            row[a] += kc * (mua + cross)
            row[b] += kc * (mub + cross)
            cidx[nc, 0] = a
            cidx[nc, 1] = b
            cval[nc, 0] = kc
            cval[nc, 1] = nx
            cval[nc, 2] = ny
            cval[nc, 3] = ca
            cval[nc, 4] = cb
            nc += 1
    return energy, nc


@njit
def _sqrt_mobility(kappa, w, theta, length, alive, out):
    """Per agent (sqrt(1/A), sqrt(1/(kappa A)), sqrt(1/J), cos, sin): the factors of M^{1/2}
    (zero for dead slots); ``out`` (n, 5) is overwritten."""
    for i in range(len(theta)):
        if alive[i]:
            area = length[i] * w
            out[i, 0] = math.sqrt(1.0 / area)
            out[i, 1] = math.sqrt(1.0 / (kappa * area))
            out[i, 2] = math.sqrt(12.0 / (area * (length[i] * length[i] + w * w)))
        else:
            out[i, 0] = out[i, 1] = out[i, 2] = 0.0
        out[i, 3] = math.cos(theta[i])
        out[i, 4] = math.sin(theta[i])


@njit
def _apply_sqrt_mobility(sm, v, out):
    """out = M^{1/2} v for v laid out as (n, 3) = (x, y, theta) per agent."""
    for i in range(sm.shape[0]):
        ux = sm[i, 3]
        uy = sm[i, 4]
        par = ux * v[i, 0] + uy * v[i, 1]
        px = par * ux
        py = par * uy
        out[i, 0] = sm[i, 0] * px + sm[i, 1] * (v[i, 0] - px)
        out[i, 1] = sm[i, 0] * py + sm[i, 1] * (v[i, 1] - py)
        out[i, 2] = sm[i, 2] * v[i, 2]


@njit
def _stiffness_matvec(sm, cidx, cval, nc, v, z, out):
    """out = M^{1/2} K M^{1/2} v, K = sum_c k_c g_c g_c^T (z: scratch of v's shape)."""
    _apply_sqrt_mobility(sm, v, z)
    y = np.zeros_like(v)
    for c in range(nc):
        a = cidx[c, 0]
        b = cidx[c, 1]
        nx = cval[c, 1]
        ny = cval[c, 2]
        g = (nx * (z[a, 0] - z[b, 0]) + ny * (z[a, 1] - z[b, 1])
             + cval[c, 3] * z[a, 2] - cval[c, 4] * z[b, 2])
        f = cval[c, 0] * g
        y[a, 0] += f * nx
        y[a, 1] += f * ny
        y[a, 2] += f * cval[c, 3]
        y[b, 0] -= f * nx
        y[b, 1] -= f * ny
        y[b, 2] -= f * cval[c, 4]
    _apply_sqrt_mobility(sm, y, out)


@njit
def _dot3(a, b):
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i, 0] * b[i, 0] + a[i, 1] * b[i, 1] + a[i, 2] * b[i, 2]
    return acc


@njit
def _lanczos(sm, cidx, cval, nc, v0, m, alpha, beta):
    """Lanczos (three-term recurrence, local reorthogonalisation) on S = M^{1/2} K M^{1/2}
    from v0 (unit norm, (n, 3)): fills alpha[:k], beta[:k] (beta[k-1] is the norm of the last
    residual) and returns k <= m (fewer at an invariant subspace, beta <= 1e-12 |alpha|).
    Without full reorthogonalisation converged Ritz values may reappear as copies, but the
    top Ritz value stays a Ritz value of S (Paige), which is all that is used."""
    n = v0.shape[0]
    v = v0.copy()
    v_prev = np.zeros((n, 3))
    z = np.empty((n, 3))
    u = np.empty((n, 3))
    b_prev = 0.0
    k = 0
    for j in range(m):
        _stiffness_matvec(sm, cidx, cval, nc, v, z, u)
        a = _dot3(v, u)
        for i in range(n):
            for d in range(3):
                u[i, d] -= a * v[i, d] + b_prev * v_prev[i, d]
        # one local reorthogonalisation against v (round-off of the recurrence)
        c = _dot3(v, u)
        for i in range(n):
            for d in range(3):
                u[i, d] -= c * v[i, d]
        alpha[j] = a + c
        nrm = math.sqrt(_dot3(u, u))
        beta[j] = nrm
        k = j + 1
        if nrm <= 1e-12 * max(abs(alpha[j]), 1e-300):
            break
        for i in range(n):
            for d in range(3):
                v_prev[i, d] = v[i, d]
                v[i, d] = u[i, d] / nrm
        b_prev = nrm
    return k


def _scan(system) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, int]:
    """(U, row sums, contact index, contact values, number of contacts) for the current
    state; the neighbour list must be valid (prepare())."""
    s = system.state
    p = system.params
    nl = system.nlist
    pi, pj = _expand_pairs(nl.order, nl.start, nl.nbr, nl.twin)
    row = np.empty(s.n)
    cidx = np.empty((2 * len(pi), 2), np.int64)
    cval = np.empty((2 * len(pi), 5))
    ux = np.empty(s.n)
    uy = np.empty(s.n)
    _axes(s.theta, ux, uy)
    u, nc = _contact_scan(p.P, system.width, p.E, p.kappa, s.x, s.y, ux, uy, s.length,
                          s.alive, pi, pj, row, cidx, cval)
    return float(u), row, cidx, cval, int(nc)


def contact_energy(system) -> float:
    """Total overlap potential U = sum over manifold points (2/5) E sqrt(w) delta^{5/2} of
    the current state (the function whose negative gradient the contact forces are; it does
    not increase along an exact relaxation without growth). Calls ``system.prepare()``."""
    system.prepare()
    return _scan(system)[0]


def spectral_bound(system) -> float:
    """Upper bound of the spectral radius of M K, the overdamped linearisation of the current
    state (M the SPD mobility, K = sum_c k_c g_c g_c^T the contact stiffness without the
    small geometric term f_c * Hess(delta_c)), by the block Gershgorin theorem on
    M^{1/2} K M^{1/2}: rho <= max_i sum_{c at i} k_c (mu_{c,i} + sqrt(mu_{c,i} mu_{c,j})).
    Non-iterative (no convergence to check). Calls ``system.prepare()``."""
    system.prepare()
    row = _scan(system)[1]
    return float(row.max()) if len(row) else 0.0


#: Lanczos steps of :func:`spectral_estimate`: top Ritz value + residual within 1 % of the
#: converged value after 10-20 steps on grown D = 40 (E = 1e4) and D = 150 (E = 1.8e5) scenes
#: (0.6 % high at 20 steps at D = 150, where Gershgorin is 2.16x the converged value)
LANCZOS_STEPS = 20
#: seed of the (deterministic) Lanczos start vector: same state, same estimate
LANCZOS_SEED = 20261214


def spectral_estimate(system, steps: int = LANCZOS_STEPS) -> tuple[float, float]:
    """``(estimate, gershgorin)``: the spectral radius of M K (see :func:`spectral_bound`) by
    ``steps`` Lanczos steps on the symmetric M^{1/2} K M^{1/2} (the top Ritz value plus its
    residual bound |beta_k y_k|, so it approaches lambda_max from below and the residual
    covers the remaining gap; never above the Gershgorin bound, which is returned too).
    Deterministic (fixed start vector, serial reductions). Calls ``system.prepare()``.
    The linearisation is that of the two-point manifold also for ``contact="single_point"``
    (the control): there it over-estimates lambda_max (one point is softer than two), which
    only costs stages."""
    from scipy.linalg import eigh_tridiagonal

    system.prepare()
    _, row, cidx, cval, nc = _scan(system)
    gersh = float(row.max()) if len(row) else 0.0
    st = system.state
    if nc == 0 or gersh <= 0.0:
        return 0.0, gersh
    sm = np.empty((st.n, 5))
    _sqrt_mobility(system.params.kappa, system.width, st.theta, st.length, st.alive, sm)
    v0 = np.random.default_rng(LANCZOS_SEED).standard_normal((st.n, 3))
    v0[~st.alive.astype(bool)] = 0.0
    # a serial reduction, not np.linalg.norm: BLAS rounds it by its own thread count (1 ulp
    # apart on 1 and 2 OpenBLAS threads, so the trajectory depended on the machine's cores),
    # and the call woke OpenBLAS's threads, whose spinning stalled about half of the next 20
    # two-thread force evaluations (benchmarks/results/wait_policy.md)
    v0 /= math.sqrt(_dot3(v0, v0))
    m = max(1, min(int(steps), 3 * st.n))
    alpha = np.zeros(m)
    beta = np.zeros(m)
    k = _lanczos(sm, cidx, cval, nc, v0, m, alpha, beta)
    if k == 1:
        theta_top, resid = alpha[0], beta[0]
    else:
        vals, vecs = eigh_tridiagonal(alpha[:k], beta[:k - 1])
        theta_top = vals[-1]
        resid = abs(beta[k - 1] * vecs[-1, -1])
    return float(min(theta_top + resid, gersh)), gersh


@njit
def _rkc_start(x, y, theta, fx, fy, fo, y0, f0):
    """Start of an RKC step in one pass: y0 = q and f0 = F(q) as (3, n) buffers (kept across
    rejections); returns the number of non-finite entries of F(q) (0 = all finite).

    These per-stage passes are serial on purpose: ~60 us at N = 13 000, while a parallel
    region measured 45-180 us on this machine's two vCPUs (waking the idle one costs more
    than the work)."""
    bad = 0
    for i in range(len(x)):
        f0[0, i] = fx[i]
        f0[1, i] = fy[i]
        f0[2, i] = fo[i]
        y0[0, i] = x[i]
        y0[1, i] = y[i]
        y0[2, i] = theta[i]
        bad += (not math.isfinite(fx[i])) + (not math.isfinite(fy[i])) + (
            not math.isfinite(fo[i]))
    return bad


@njit
def _rkc_stage(mu, nu, muth, g0, gth, order2, yp, ypp, fx, fy, fo, y0, f0, out):
    """Stage j >= 2 of RKC in one pass (elementwise):

        out = mu Y_{j-1} + nu Y_{j-2} + (mu~_j h) F(Y_{j-1})
        order 2 adds  (g0 Y_0 + (gamma~_j h) F(Y_0)),  g0 = 1 - mu - nu

    in this association order (the numpy expression it replaces, bit for bit). ``fx, fy, fo``
    are F(Y_{j-1}). Returns the number of non-finite entries of F(Y_{j-1})."""
    bad = 0
    for i in range(yp.shape[1]):
        f = (fx[i], fy[i], fo[i])
        for d in range(3):
            v = mu * yp[d, i] + nu * ypp[d, i] + muth * f[d]
            if order2:
                v += g0 * y0[d, i] + gth * f0[d, i]
            out[d, i] = v
        bad += (not math.isfinite(fx[i])) + (not math.isfinite(fy[i])) + (
            not math.isfinite(fo[i]))
    return bad


@njit
def _extent(y, y0):
    """(max_i |r_i - r0_i|, max_i |theta_i - theta0_i|) of (3, n) arrays."""
    dmax = 0.0
    rmax = 0.0
    for i in range(y.shape[1]):
        dx = y[0, i] - y0[0, i]
        dy = y[1, i] - y0[1, i]
        dmax = max(dmax, dx * dx + dy * dy)
        rmax = max(rmax, abs(y[2, i] - y0[2, i]))
    return math.sqrt(dmax), rmax


def _copy3(vals) -> np.ndarray:
    """(3, n) copy of the first three arrays of an rhs result (vx, vy, omega)."""
    return np.stack(vals[:3])


def _step_extent(dq: np.ndarray) -> tuple[float, float]:
    """(max |dr|, max |dtheta|) of a (3, n) increment."""
    if dq.shape[1] == 0:
        return 0.0, 0.0
    return (float(np.sqrt(np.max(dq[0] ** 2 + dq[1] ** 2))), float(np.max(np.abs(dq[2]))))


def _raise_non_finite(what: str) -> None:
    raise FloatingPointError(f"{what}: non-finite velocities; the integration blew up "
                             "(use a smaller integrator.dt or a stricter tolerance)")


def _check_finite(arr: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(arr)):
        _raise_non_finite(what)


class Adaptive(Integrator):
    """Heun-Euler pair with step control by displacement, rotation and local error.

    Per step, with k1 = f(q_n) and a trial size h::

        h <= min(dt_max, t_stop - t, h_next, d_max w / max|v1|, r_max / max|omega1|)
        k2 = f(q_n + h k1),   q_{n+1} = q_n + (h/2)(k1 + k2)               (Heun, 2nd order)
        err = (h/2) max( max|v2 - v1| / (rtol w),  max|omega2 - omega1| / rtol )

    (err estimates the local error of the Euler step against Heun's, in units of the
    tolerance ``rtol`` given in w for positions and rad for angles). The step is accepted iff
    err <= 1 and the accepted update moves no agent by more than ``d_max w`` nor turns it by
    more than ``r_max`` (``max_displacement``, ``max_rotation``); otherwise it is rejected
    (counted in ``rejected_steps``; k1 stays valid) and retried with
    h <- h max(SHRINK_MIN, SAFETY / sqrt(err)). After acceptance the next trial is
    h_next = h min(GROW_MAX, SAFETY / sqrt(err)). Deterministic; ``h_next`` is part of the
    checkpointed state. The initial trial step is ``dt``.
    """

    name = "adaptive"
    #: safety factor of the step-size controller (standard value, Hairer-Norsett-Wanner II.4)
    SAFETY = 0.9
    #: largest growth / smallest shrink factor of the step per step
    GROW_MAX = 2.0
    SHRINK_MIN = 0.2
    #: a step below this fraction of dt_max after rejections means the controller is stuck
    H_MIN_FRACTION = 1e-9

    def __init__(self, params: Params) -> None:
        super().__init__(params)
        self._stats["h_next"] = params.dt

    def step(self, system, t: float, t_stop: float) -> float:
        remaining = _remaining(t, t_stop)
        p = self.params
        w = system.width
        s = system.state
        q0 = np.stack([s.x, s.y, s.theta])
        k1 = _copy3(system.rhs())
        _check_finite(k1, "adaptive")
        evals = 1
        h = min(remaining, p.dt_max, self._stats["h_next"])
        if s.n:
            vmax = float(np.sqrt(np.max(k1[0] ** 2 + k1[1] ** 2)))
            omax = float(np.max(np.abs(k1[2])))
            if vmax > 0.0:
                h = min(h, p.max_displacement * w / vmax)
            if omax > 0.0:
                h = min(h, p.max_rotation / omax)
        while True:
            if h < self.H_MIN_FRACTION * p.dt_max:
                raise FloatingPointError(
                    f"adaptive: step size underflow (h={h:.3g} at t={t:.6g}); the "
                    "tolerances cannot be met (raise integrator.rtol)")
            k2 = _copy3(system.rhs(*(q0 + h * k1)))
            evals += 1
            _check_finite(k2, "adaptive")
            dk = k2 - k1
            if s.n:
                err = 0.5 * h * max(float(np.sqrt(np.max(dk[0] ** 2 + dk[1] ** 2))) / (p.rtol * w),
                                    float(np.max(np.abs(dk[2]))) / p.rtol)
            else:
                err = 0.0
            dq = 0.5 * h * (k1 + k2)
            disp, rot = _step_extent(dq)
            if (err <= 1.0 and disp <= p.max_displacement * w * (1 + STEP_COUNT_RTOL)
                    and rot <= p.max_rotation * (1 + STEP_COUNT_RTOL)):
                break
            self._stats["rejected_steps"] += 1
            shrink = self.SAFETY / math.sqrt(err) if err > 1.0 else 0.5
            h *= max(self.SHRINK_MIN, min(shrink, 0.5))
        s.x[:] = q0[0] + dq[0]
        s.y[:] = q0[1] + dq[1]
        s.theta[:] = q0[2] + dq[2]
        grow = self.GROW_MAX if err <= (self.SAFETY / self.GROW_MAX) ** 2 else (
            self.SAFETY / math.sqrt(err))
        self._stats["h_next"] = h * max(1.0, grow) if err < 1.0 else h
        self._record(h, disp, rot, evals)
        return t_stop if h >= remaining * (1.0 - STEP_COUNT_RTOL) else t + h


def rkc_coefficients(s: int, order: int, eps: float | None = None) -> dict:
    """Coefficients of the damped Runge-Kutta-Chebyshev method with ``s`` stages.

    order 1 (damping eps = RKC1_DAMPING; Verwer, Hundsdorfer & Sommeijer 1990)::

        w0 = 1 + eps/s^2, w1 = T_s(w0)/T_s'(w0), b_j = 1/T_j(w0)
        Y1 = y + (w1 b1) h F(y)
        Yj = mu_j Y_{j-1} + nu_j Y_{j-2} + mut_j h F(Y_{j-1}),
        mu_j = 2 w0 b_j/b_{j-1}, nu_j = -b_j/b_{j-2}, mut_j = 2 w1 b_j/b_{j-1}

    order 2 (eps = RKC2_DAMPING = 2/13; Sommeijer, Shampine & Verwer 1997, s >= 2)::

        w1 = T_s'(w0)/T_s''(w0), b_j = T_j''(w0)/T_j'(w0)^2 (j >= 2), b_0 = b_1 = b_2
        a_j = 1 - b_j T_j(w0);  Y1 = y + (b1 w1) h F(y)
        Yj = (1 - mu_j - nu_j) y + mu_j Y_{j-1} + nu_j Y_{j-2} + mut_j h F(Y_{j-1})
             + gt_j h F(y),  gt_j = -a_{j-1} mut_j

    Stability (both): |R(z)| <= 1 on [-beta, 0], beta = (1 + w0) / w1
    (order 1: ~1.93 s^2 at eps = 0.05, ~1.26 s^2 at eps = 1; order 2: ~0.65 s^2).
    ``eps`` overrides the damping (> 0).

    Returns dict with arrays ``mu, nu, mut, gt`` (s + 1,) (index j = stage) and ``beta``.
    """
    if order == 2 and s < 2:
        raise ValueError(f"rkc2 needs s >= 2 stages, got {s}")
    if s < 1:
        raise ValueError(f"rkc needs s >= 1 stages, got {s}")
    if eps is None:
        eps = RKC1_DAMPING if order == 1 else RKC2_DAMPING
    if not eps > 0.0:
        raise ValueError(f"rkc damping eps={eps!r} must be > 0")
    w0 = 1.0 + eps / (s * s)
    T = np.zeros(s + 1)
    dT = np.zeros(s + 1)
    ddT = np.zeros(s + 1)
    T[0], dT[0], ddT[0] = 1.0, 0.0, 0.0
    T[1], dT[1], ddT[1] = w0, 1.0, 0.0
    for j in range(2, s + 1):
        T[j] = 2.0 * w0 * T[j - 1] - T[j - 2]
        dT[j] = 2.0 * T[j - 1] + 2.0 * w0 * dT[j - 1] - dT[j - 2]
        ddT[j] = 4.0 * dT[j - 1] + 2.0 * w0 * ddT[j - 1] - ddT[j - 2]
    mu = np.zeros(s + 1)
    nu = np.zeros(s + 1)
    mut = np.zeros(s + 1)
    gt = np.zeros(s + 1)
    if order == 1:
        w1 = T[s] / dT[s]
        b = 1.0 / T
        mut[1] = w1 * b[1]
        for j in range(2, s + 1):
            mu[j] = 2.0 * w0 * b[j] / b[j - 1]
            nu[j] = -b[j] / b[j - 2]
            mut[j] = 2.0 * w1 * b[j] / b[j - 1]
    else:
        w1 = dT[s] / ddT[s]
        b = np.zeros(s + 1)
        b[2:] = ddT[2:] / dT[2:] ** 2
        b[0] = b[1] = b[2]
        a = 1.0 - b * T
        mut[1] = b[1] * w1
        for j in range(2, s + 1):
            mu[j] = 2.0 * w0 * b[j] / b[j - 1]
            nu[j] = -b[j] / b[j - 2]
            mut[j] = 2.0 * w1 * b[j] / b[j - 1]
            gt[j] = -a[j - 1] * mut[j]
    return {"mu": mu, "nu": nu, "mut": mut, "gt": gt, "beta": (1.0 + w0) / w1, "s": s}


class _RKC(Integrator):
    """Damped Runge-Kutta-Chebyshev with the fixed step ``dt`` (cut into equal steps per
    segment as :class:`Euler`) and the number of stages s from a spectral bound:

        s = smallest s >= s_min with beta(s) >= RHO_SAFETY * h * rho,

    rho = :func:`spectral_estimate` (Lanczos on the linearisation; RHO_METHOD = "gershgorin":
    the block Gershgorin bound :func:`spectral_bound`, ~2.4x larger, ~1.55x the stages),
    refreshed every RHO_REFRESH_STEPS steps, when the number of agent slots changed by more
    than RHO_REFRESH_GROWTH, or after a neighbour-list rebuild. If more than S_MAX stages
    would be needed, the step is shortened (counted in ``step_cuts``). A step that turns an
    agent by more than ROTATION_GUARD or moves one by more than DISPLACEMENT_GUARD_OVER_W * w
    is rejected and halved (``rejected_steps``,
    ``step_cuts``; a run fails loudly after MAX_REJECTIONS_PER_RUN of them). Stats: ``stages``
    (total), ``stages_max``, ``rho_refreshes``, ``rho`` (last bound). Stable where the
    linearisation's spectrum lies in [-beta, 0] (real, since M K is similar to the symmetric
    M^{1/2} K M^{1/2}); then the contact energy does not increase for a quadratic energy.
    """

    order: ClassVar[int] = 1
    #: how rho is found: "lanczos" (:func:`spectral_estimate`, default) or "gershgorin"
    #: (:func:`spectral_bound`, an upper bound, ~2.4x the largest eigenvalue on grown scenes)
    RHO_METHOD: ClassVar[str] = "lanczos"
    #: margin on rho (nonlinearity between refreshes, geometric stiffness, Lanczos error)
    RHO_SAFETY = 1.2
    #: refresh the bound at least every this many steps
    RHO_REFRESH_STEPS = 10
    #: ... or when the number of slots changed by more than this fraction
    RHO_REFRESH_GROWTH = 0.02
    #: largest number of stages (round-off of the Chebyshev recursion stays small below it)
    S_MAX = 64
    #: a run with more rotation-guard rejections than this fails (dt far too large)
    MAX_REJECTIONS_PER_RUN = 100000
    #: the step guards (module defaults; class attributes so a study can vary them per run)
    rotation_guard: ClassVar[float] = ROTATION_GUARD
    displacement_guard_over_w: ClassVar[float] = DISPLACEMENT_GUARD_OVER_W
    #: damping eps of the Chebyshev polynomial (RKC1_DAMPING / RKC2_DAMPING per subclass)
    damping: ClassVar[float] = RKC1_DAMPING

    def __init__(self, params: Params) -> None:
        super().__init__(params)
        self._stats.update({"stages": 0.0, "stages_max": 0.0, "rho_refreshes": 0.0,
                            "rho": -1.0, "rho_n": -1.0, "rho_age": 0.0, "rho_builds": -1.0,
                            "step_cuts": 0.0})
        self._coef: dict[tuple, dict] = {}
        self._buf: list[np.ndarray] | None = None
        #: tests/benchmarks only: use exactly this many stages (stability not checked)
        self.fixed_stages: int | None = None

    def _buffers(self, n: int) -> list[np.ndarray]:
        """Five (3, n) scratch arrays: Y0, F(Y0) and a ring of three stage values, reused
        while the number of slots stays the same (no allocation per step)."""
        if self._buf is None or self._buf[0].shape[1] != n:
            self._buf = [np.empty((3, n)) for _ in range(5)]
        return self._buf

    def _coefficients(self, s: int) -> dict:
        key = (s, self.damping)
        if key not in self._coef:
            self._coef[key] = rkc_coefficients(s, self.order, self.damping)
        return self._coef[key]

    def _rho(self, system) -> float:
        st = self._stats
        n = system.state.n
        # the Gershgorin bound is refreshed after every list rebuild (a new contact can raise
        # a row sum at once); the Lanczos estimate, a global quantity costing ~20 rhs-worth
        # of work less often: new contacts start with zero overlap and stiffness
        rebuilt = (self.RHO_METHOD != "lanczos"
                   and system.nlist.n_builds != st["rho_builds"])
        stale = (st["rho"] < 0.0 or st["rho_age"] >= self.RHO_REFRESH_STEPS
                 or abs(n - st["rho_n"]) > self.RHO_REFRESH_GROWTH * max(st["rho_n"], 1.0)
                 or rebuilt)
        if stale:
            if self.RHO_METHOD == "lanczos":
                rho = spectral_estimate(system)[0]
            else:
                rho = spectral_bound(system)
            if not math.isfinite(rho):
                raise FloatingPointError("rkc: non-finite spectral bound; the state blew up")
            st.update(rho=rho, rho_n=float(n), rho_age=0.0,
                      rho_builds=float(system.nlist.n_builds))
            st["rho_refreshes"] += 1
        st["rho_age"] += 1
        return st["rho"]

    def stages_for(self, z: float) -> int:
        """Smallest admissible s with beta(s) >= z (z = safety h rho); S_MAX + 1 if none."""
        s_min = self.order
        # first guess from beta(s) ~ beta(S_MAX) (s / S_MAX)^2, then exact searches
        c2 = self._coefficients(self.S_MAX)["beta"] / self.S_MAX**2
        s = max(s_min, min(self.S_MAX, math.ceil(math.sqrt(max(z, 0.0) / c2))))
        while s > s_min and self._coefficients(s - 1)["beta"] >= z:
            s -= 1
        while s <= self.S_MAX and self._coefficients(s)["beta"] < z:
            s += 1
        return s

    def step(self, system, t: float, t_stop: float) -> float:
        remaining = _remaining(t, t_stop)
        n_steps, h = _equal_steps(remaining, self.params.dt)
        cut = False
        if self.fixed_stages is not None:
            s = int(self.fixed_stages)
        else:
            rho = self._rho(system)
            s = self.stages_for(self.RHO_SAFETY * h * rho)
        if s > self.S_MAX:
            s = self.S_MAX
            h = self._coefficients(s)["beta"] / (self.RHO_SAFETY * rho)
            cut = True
            self._stats["step_cuts"] += 1
        st = system.state
        n = st.n
        y0, f0, *ring = self._buffers(n)
        fx, fy, fo, _ = system.rhs()
        bad = _rkc_start(st.x, st.y, st.theta, fx, fy, fo, y0, f0)
        if bad:
            _raise_non_finite(self.name)
        evals = 1
        order2 = self.order == 2
        while True:
            c = self._coefficients(s)
            # Y1 = Y0 + (mu~_1 h) F(Y0) (F(Y0) kept in f0 across rejections)
            y_prev2, y_prev = y0, ring[0]
            _rkc_stage(1.0, 0.0, c["mut"][1] * h, 0.0, 0.0, False, y0, y0, f0[0], f0[1],
                       f0[2], y0, f0, y_prev)
            for j in range(2, s + 1):
                fx, fy, fo, _ = system.rhs(y_prev[0], y_prev[1], y_prev[2])
                evals += 1
                y_new = ring[1] if y_prev is not ring[1] and y_prev2 is not ring[1] else (
                    ring[2] if y_prev is not ring[2] and y_prev2 is not ring[2] else ring[0])
                bad = _rkc_stage(c["mu"][j], c["nu"][j], c["mut"][j] * h,
                                 1.0 - c["mu"][j] - c["nu"][j], c["gt"][j] * h, order2,
                                 y_prev, y_prev2, fx, fy, fo, y0, f0, y_new)
                if bad:
                    _raise_non_finite(self.name)
                y_prev2, y_prev = y_prev, y_new
            disp, rot = (_extent(y_prev, y0) if n else (0.0, 0.0))
            if rot <= self.rotation_guard and disp <= (self.displacement_guard_over_w
                                                       * system.width):
                break
            # nonlinear failure (the linear bound does not see a contact that changes within
            # the step): reject, halve the step, keep the stages for the new step
            self._stats["rejected_steps"] += 1
            if self._stats["rejected_steps"] > self.MAX_REJECTIONS_PER_RUN:
                raise FloatingPointError(
                    f"{self.name}: more than {self.MAX_REJECTIONS_PER_RUN} steps turned an "
                    f"agent by > {self.rotation_guard} rad or moved one by > "
                    f"{self.displacement_guard_over_w} w; use a smaller integrator.dt")
            h *= 0.5
            cut = True
            self._stats["step_cuts"] += 1
            if self.fixed_stages is None:
                s = self.stages_for(self.RHO_SAFETY * h * self._stats["rho"])
        st.x[:] = y_prev[0]
        st.y[:] = y_prev[1]
        st.theta[:] = y_prev[2]
        self._stats["stages"] += s
        self._stats["stages_max"] = max(self._stats["stages_max"], s)
        self._record(h, disp, rot, evals)
        if cut:
            return t + h
        return t_stop if n_steps == 1 else t + h


class RKC1(_RKC):
    """First-order damped RKC (see :class:`_RKC`, :func:`rkc_coefficients`)."""

    name = "rkc1"
    order = 1


class RKC2(_RKC):
    """Second-order RKC with damping 2/13 (see :class:`_RKC`, :func:`rkc_coefficients`)."""

    name = "rkc2"
    order = 2
    damping = RKC2_DAMPING


def make_integrator(params: Params) -> Integrator:
    """The integrator named ``params.integrator``."""
    try:
        cls = INTEGRATORS[params.integrator]
    except KeyError:
        raise ValueError(
            f"integrator={params.integrator!r} is not implemented; available: "
            f"{sorted(INTEGRATORS)}"
        ) from None
    return cls(params)
