"""Would a linearly implicit step be cheaper than rkc1 at D = 150? A feasibility study (issue 9).

Every explicit method here pays for the contact stiffness with force evaluations: a
first-order stabilized polynomial of degree s is stable on at most [-2 s^2, 0], so rkc1
needs s >= sqrt(h lambda_max / 2) of them per step (paper_cell.md: >= 18 min per cell at
dt = 1e-3, target 10). An implicit step pays with a linear solve instead,

    linearly implicit Euler:  (I + h M K) dq = h v(q),   v = M F,
    symmetric form:           (I + h S) z = h M^{1/2} F,  dq = M^{1/2} z,  S = M^{1/2} K M^{1/2},

where K = sum_c k_c g_c g_c^T is the contact stiffness of the linearisation that the spectral
estimate already builds (``integrators._contact_scan``: one row per manifold point, the
small geometric term left out, which makes this a W-method: first order for any K). Its
Krylov iterations cost one matrix-vector product with S each, and that product runs over
the contact list only, not the contact kernel. This script measures, on the production
D = 150 scene (bench_sim.GROWN_D150, one thread):

1. the cost of an rhs evaluation, of the contact scan (the assembly of K) and of one product
   with S; S assembled as a scipy sparse matrix (independently of the matrix-free kernel)
   must give the same products, and its largest eigenvalue (scipy eigsh) is checked
   against the 20-step Lanczos estimate that rkc1 uses;
2. the conjugate-gradient iterations (scipy's ``cg``) to solve (I + h S) z = h M^{1/2} F to
   rtol 1e-2 .. 1e-4 at h = 1e-3 and 2e-3, without preconditioner, with the 3 x 3
   block-Jacobi preconditioner, and with smoothed-aggregation AMG (pyamg, when installed:
   not a dependency of the package), each with its wall time per iteration;
3. the projected cost of one implicit step in rhs evaluations (rhs + scan + iterations),
   against rkc1's measured evaluations per step on the same scene;
4. short-horizon trajectory errors (``--horizon`` from the scene, growth switched off so
   that no division makes the runs incomparable) of the linearly implicit step and of rkc1
   against rkc1 at dt = 2.5e-5: max and median |dr| / w and |dtheta| over the agents;
5. whether implicit Euler itself is within reach: simplified Newton iterations with the
   frozen linearisation from the scene at h = 1e-4 and 1e-3 (residual and corrections per
   iteration).

It does not build an integrator of the package: what the numbers say is whether building
one is worth it, and what its accuracy study must show (see the README, issue 9).

Usage: python benchmarks/linear_implicit.py [--horizon 0.02]
Writes benchmarks/results/linear_implicit.md + .json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import GROWN_D150, production_params, restored_run  # noqa: E402

from microdomains.provenance import atomic_path, code_version  # noqa: E402
from microdomains.sim import Params  # noqa: E402
from microdomains.sim import integrators as I  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
STEPS = (1e-3, 2e-3)
RTOLS = (1e-2, 1e-3, 1e-4)
#: reference of the trajectory errors (as work_precision_d150.TRAJ_REF)
REF_DT = 2.5e-5
#: (dt, CG rtol) of the linearly implicit runs
IMPLICIT_RUNS = ((1e-3, 1e-2), (1e-3, 1e-3), (2e-3, 1e-3))
#: steps of the Newton histories, and the iterations shown
NEWTON_STEPS = (1e-4, 1e-3)
NEWTON_ITERATIONS = 6


def _best(fn, reps: int = 5, inner: int = 3) -> float:
    fn()
    best = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        best = min(best, (time.perf_counter() - t0) / inner)
    return best


def _apply_factors(fac: np.ndarray, ux: np.ndarray, uy: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per row: factor fac[:, 0] on the part of v's translation along (ux, uy), fac[:, 1] on
    the part across, fac[:, 2] on its rotation (v, fac: (m, 3)). With the factors of
    ``integrators._sqrt_mobility`` this is M^{1/2} v, with their inverses M^{-1/2} v."""
    par = ux * v[:, 0] + uy * v[:, 1]
    px, py = par * ux, par * uy
    return np.stack([fac[:, 0] * px + fac[:, 1] * (v[:, 0] - px),
                     fac[:, 0] * py + fac[:, 1] * (v[:, 1] - py), fac[:, 2] * v[:, 2]], 1)


class Linearisation:
    """S = M^{1/2} K M^{1/2} of a system's current state, matrix-free and assembled."""

    def __init__(self, system) -> None:
        st, p = system.state, system.params
        system.prepare()
        _, _, self.cidx, self.cval, self.nc = I._scan(system)
        self.n = st.n
        self.sm = np.empty((st.n, 5))
        I._sqrt_mobility(p.kappa, system.width, st.theta, st.length, st.alive, self.sm)
        self._z = np.empty((st.n, 3))
        self._out = np.empty((st.n, 3))

    def matvec(self, v: np.ndarray) -> np.ndarray:
        """S v for v (n, 3); the result is a view into a scratch array."""
        I._stiffness_matvec(self.sm, self.cidx, self.cval, self.nc, v, self._z, self._out)
        return self._out

    def sqrt_mobility(self, v: np.ndarray) -> np.ndarray:
        """M^{1/2} v for v (n, 3)."""
        out = np.empty_like(v)
        I._apply_sqrt_mobility(self.sm, v, out)
        return out

    def inv_sqrt_mobility(self, v: np.ndarray) -> np.ndarray:
        """M^{-1/2} v for v (n, 3) (zero on dead slots)."""
        fac = self.sm[:, :3]
        inv = np.where(fac > 0.0, 1.0 / np.where(fac > 0.0, fac, 1.0), 0.0)
        return _apply_factors(inv, self.sm[:, 3], self.sm[:, 4], v)

    def sparse(self) -> sp.csr_matrix:
        """S assembled from the contact list: 36 entries k_c gamma gamma^T per contact,
        gamma = M^{1/2} g_c over the six coordinates of its two agents."""
        nc, sm = self.nc, self.sm
        a, b = self.cidx[:nc, 0], self.cidx[:nc, 1]
        k, nx, ny, ca, cb = (self.cval[:nc, j] for j in range(5))

        def msqrt(i, g):
            return _apply_factors(sm[i, :3], sm[i, 3], sm[i, 4], g)

        gam = np.concatenate([msqrt(a, np.stack([nx, ny, ca], 1)),
                              msqrt(b, -np.stack([nx, ny, cb], 1))], 1)
        idx = np.concatenate([3 * a[:, None] + np.arange(3), 3 * b[:, None] + np.arange(3)], 1)
        rows = np.repeat(idx, 6, axis=1).ravel()
        cols = np.tile(idx, (1, 6)).ravel()
        vals = (k[:, None, None] * gam[:, :, None] * gam[:, None, :]).ravel()
        return sp.coo_matrix((vals, (rows, cols)), shape=(3 * self.n, 3 * self.n)).tocsr()

    def operator(self, h: float) -> spla.LinearOperator:
        n = self.n
        return spla.LinearOperator(
            (3 * n, 3 * n), dtype=float,
            matvec=lambda x: x + h * self.matvec(x.reshape(n, 3)).ravel())


def jacobian_check(system, lin: Linearisation, eps: float = 1e-7) -> dict:
    """The linearisation -M K against the finite-difference Jacobian of the rhs,
    (v(q + eps u) - v(q)) / eps for a random u over all coordinates: per component (x, y,
    theta) the median |difference| / median |fd| and the max |difference| / max |fd|."""
    st = system.state
    q = np.stack([st.x, st.y, st.theta], 1)
    v0 = np.stack(system.rhs()[:3], 1).copy()
    u = np.random.default_rng(1).standard_normal(q.shape)
    u[st.alive == 0] = 0.0
    qe = q + eps * u
    fd = (np.stack(system.rhs(*(qe[:, d].copy() for d in range(3)))[:3], 1) - v0) / eps
    sm_id = lin.sm.copy()
    sm_id[:, :3] = 1.0  # K u first, then M = M^{1/2} M^{1/2}
    ku, z, t1, mku = (np.empty_like(u) for _ in range(4))
    I._stiffness_matvec(sm_id, lin.cidx, lin.cval, lin.nc, u, z, ku)
    I._apply_sqrt_mobility(lin.sm, ku, t1)
    I._apply_sqrt_mobility(lin.sm, t1, mku)
    err = np.abs(fd + mku)
    system.rhs()  # leave the scratch arrays at q
    return {"eps": eps,
            "median_rel": [float(np.median(err[:, d]) / np.median(np.abs(fd[:, d])))
                           for d in range(3)],
            "max_rel": [float(err[:, d].max() / np.abs(fd[:, d]).max()) for d in range(3)]}


def block_jacobi(S: sp.csr_matrix, h: float) -> spla.LinearOperator:
    """The inverse of the 3 x 3 diagonal blocks of I + h S, as a preconditioner."""
    n = S.shape[0] // 3
    blocks = np.zeros((n, 3, 3))
    base = 3 * np.arange(n)
    for d1 in range(3):
        for d2 in range(3):
            blocks[:, d1, d2] = np.asarray(S[base + d1, base + d2]).ravel() * h
    blocks += np.eye(3)
    inv = np.linalg.inv(blocks)
    return spla.LinearOperator(S.shape, dtype=float, matvec=lambda r: np.einsum(
        "nij,nj->ni", inv, r.reshape(n, 3)).ravel())


def solve(op, b, rtol, M=None, maxiter=5000):
    """scipy CG from zero; returns (z, iterations, wall s); raises if it did not converge."""
    it = [0]

    def count(_):
        it[0] += 1

    t0 = time.perf_counter()
    z, info = spla.cg(op, b, rtol=rtol, atol=0.0, M=M, maxiter=maxiter, callback=count)
    wall = time.perf_counter() - t0
    if info != 0:
        raise RuntimeError(f"CG did not converge to rtol {rtol} in {maxiter} iterations")
    return z, it[0], wall


def newton_iterates(system, h: float, rtol: float):
    """Simplified Newton iterations for implicit Euler q1 = q0 + h v(q1) from the system's
    state q0, with the linearisation K of q0 as the Jacobian: (I + h M0 K) dq = -G(q1),
    G = q1 - q0 - h v(q1), each solved by block-Jacobi CG to ``rtol``. Yields, after each
    iteration, ``(q1, dq, G, cg_iterations)`` ((n, 3) arrays; G is the residual the
    iteration corrected). The first iterate is the linearly implicit (W-method) step."""
    st = system.state
    q0 = np.stack([st.x, st.y, st.theta], 1)
    lin = Linearisation(system)
    op, prec = lin.operator(h), block_jacobi(lin.sparse(), h)
    q1 = q0.copy()
    while True:
        v = np.stack(system.rhs(*(q1[:, d].copy() for d in range(3)))[:3], 1)
        g = q1 - q0 - h * v
        z, its, _ = solve(op, -lin.inv_sqrt_mobility(g).ravel(), rtol, M=prec)
        dq = lin.sqrt_mobility(z.reshape(-1, 3))
        q1 = q1 + dq
        yield q1, dq, g, its


class LinearlyImplicitEuler(I.Integrator):
    """The first iterate of :func:`newton_iterates` as a fixed-step method (scratch
    integrator of this benchmark, not registered in the package): one rhs, one scan and one
    CG solve per step."""

    def __init__(self, params: Params, rtol: float) -> None:
        super().__init__(params)
        self.rtol = rtol
        self.iterations = 0

    def step(self, system, t, t_stop):
        n_steps, h = I._equal_steps(I._remaining(t, t_stop), self.params.dt)
        st = system.state
        q1, _, _, its = next(newton_iterates(system, h, self.rtol))
        dq = q1 - np.stack([st.x, st.y, st.theta], 1)
        st.x[:], st.y[:], st.theta[:] = q1[:, 0], q1[:, 1], q1[:, 2]
        self.iterations += its
        disp = float(np.sqrt(np.max(dq[:, 0] ** 2 + dq[:, 1] ** 2)))
        self._record(h, disp, float(np.max(np.abs(dq[:, 2]))), 1)
        return t_stop if n_steps == 1 else t + h


def newton_history(params: Params, h: float, rtol: float, iterations: int) -> list[dict]:
    """Residual and corrections of the first ``iterations`` Newton iterates from the scene
    (growth off): does implicit Euler with the frozen linearisation converge?"""
    run = restored_run(params, GROWN_D150)
    run.system.prepare()
    w = params.width
    out = []
    for k, (_, dq, g, its) in enumerate(newton_iterates(run.system, h, rtol)):
        dr = np.hypot(dq[:, 0], dq[:, 1]) / w
        dth = np.abs(dq[:, 2])
        out.append({"iteration": k, "residual_max": float(np.hypot(g[:, 0], g[:, 1]).max() / w),
                    "dr_max": float(dr.max()), "dr_median": float(np.median(dr)),
                    "dtheta_max": float(dth.max()), "dtheta_median": float(np.median(dth)),
                    "cg": its})
        if k + 1 == iterations:
            return out
    return out


def _run(params: Params, horizon: float, integrator=None):
    run = restored_run(params, GROWN_D150)
    run.state.growth_rate[:] = 0.0  # no growth, no division: deterministic comparison
    if integrator is not None:
        run.integrator = integrator
    t0 = run.state.t
    w0 = time.perf_counter()
    run.advance(t0, t0 + horizon)
    return run, (time.perf_counter() - w0) / horizon


def _errors(run, ref, width):
    """|dr| / w and |dtheta| of the agents alive in both runs, matched by id."""
    a, r = run.state.frame(), ref.state.frame()
    common, ia, ir = np.intersect1d(a["id"], r["id"], return_indices=True)
    dr = np.hypot(a["x"][ia] - r["x"][ir], a["y"][ia] - r["y"][ir]) / width
    dth = np.abs(np.mod(a["theta"][ia] - r["theta"][ir] + np.pi, 2 * np.pi) - np.pi)
    return {"agents": int(len(common)), "dr_max": float(dr.max()),
            "dr_median": float(np.median(dr)), "dtheta_max": float(dth.max()),
            "dtheta_median": float(np.median(dth))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=0.02)
    args = ap.parse_args(argv)
    if not GROWN_D150.exists():
        print(f"{GROWN_D150} not found: make it with benchmarks/work_precision_d150.py",
              file=sys.stderr)
        return 2
    numba.set_num_threads(1)
    t_all = time.perf_counter()
    params = production_params(1.0, 150.0)
    run = restored_run(params, GROWN_D150)
    system, st = run.system, run.state
    system.prepare()
    out = {"code_version": code_version(), "threads": 1, "N": st.n_alive, "E": params.E,
           "scene": GROWN_D150.name, "horizon": args.horizon}
    t_rhs = _best(lambda: system.rhs())
    w = system._work
    f = np.stack([w["fx"], w["fy"], w["tq"]], 1)
    t_scan = _best(lambda: I._scan(system))
    lin = Linearisation(system)
    v = np.random.default_rng(0).standard_normal((st.n, 3))
    t_mv = _best(lambda: lin.matvec(v), reps=7, inner=20)
    S = lin.sparse()
    mv_err = float(np.abs(S @ v.ravel() - lin.matvec(v).ravel()).max()
                   / np.abs(lin.matvec(v)).max())
    lam = float(spla.eigsh(S, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0])
    lanczos, gersh = I.spectral_estimate(system)
    jac = jacobian_check(system, lin)
    out.update(jacobian=jac, rhs_ms=t_rhs * 1e3, scan_ms=t_scan * 1e3, matvec_ms=t_mv * 1e3,
               contacts=int(lin.nc), matvec_rel_err=mv_err, lambda_max=lam,
               lanczos=float(lanczos), gershgorin=float(gersh))
    print(f"N {st.n_alive}: rhs {t_rhs * 1e3:.2f} ms, scan {t_scan * 1e3:.2f} ms, product "
          f"with S {t_mv * 1e3:.3f} ms; lambda_max {lam:.4g} (Lanczos {lanczos:.4g})",
          file=sys.stderr, flush=True)
    try:
        import pyamg
    except ImportError:
        pyamg = None
    out["pyamg"] = getattr(pyamg, "__version__", None)
    solves = []
    for h in STEPS:
        b = (h * lin.sqrt_mobility(f)).ravel()
        op = lin.operator(h)
        t0 = time.perf_counter()
        pbj = block_jacobi(S, h)
        t_bj = time.perf_counter() - t0
        precs = [("none", None, 0.0), ("block-Jacobi", pbj, t_bj)]
        if pyamg is not None:
            t0 = time.perf_counter()
            ml = pyamg.smoothed_aggregation_solver((sp.identity(S.shape[0]) + h * S).tocsr(),
                                                   max_coarse=200)
            precs.append(("AMG (pyamg SA, V-cycle)", ml.aspreconditioner(cycle="V"),
                          time.perf_counter() - t0))
        for name, M, setup in precs:
            for rtol in RTOLS:
                _, its, wall = solve(op, b, rtol, M=M)
                per_it = wall / max(its, 1)
                step_rhs = (t_rhs + t_scan + setup + wall) / t_rhs
                solves.append({"h": h, "preconditioner": name, "rtol": rtol,
                               "iterations": its, "ms_per_iteration": per_it * 1e3,
                               "setup_ms": setup * 1e3, "step_in_rhs": step_rhs,
                               "step_products_only": (t_rhs + t_scan + its * t_mv) / t_rhs,
                               "rkc1_floor_stages": math.sqrt(h * lam / 2.0)})
                print(f"  h {h:g} {name:24s} rtol {rtol:g}: {its} iterations, "
                      f"{per_it * 1e3:.2f} ms each; step = {step_rhs:.1f} rhs",
                      file=sys.stderr, flush=True)
    out["solves"] = solves
    # trajectories, growth off
    width = params.width
    ref, _ = _run(replace(params, dt=REF_DT), args.horizon)
    out["reference_motion"] = _errors(ref, restored_run(params, GROWN_D150), width)
    traj = []
    for dt in (1e-3, 3e-4):
        r, wpt = _run(replace(params, dt=dt), args.horizon)
        s = r.integrator.stats()
        traj.append({"method": "rkc1", "dt": dt, "rtol": None, "wall_per_time": wpt,
                     "rhs_per_step": s["rhs_evals"] / s["steps"], **_errors(r, ref, width)})
    for dt, rtol in IMPLICIT_RUNS:
        p = replace(params, dt=dt)
        integ = LinearlyImplicitEuler(p, rtol)
        r, wpt = _run(p, args.horizon, integ)
        s = integ.stats()
        traj.append({"method": "linearly implicit Euler", "dt": dt, "rtol": rtol,
                     "wall_per_time": wpt, "rhs_per_step": s["rhs_evals"] / s["steps"],
                     "cg_per_step": integ.iterations / s["steps"], **_errors(r, ref, width)})
    for r in traj:
        print(f"  {r['method']} dt {r['dt']:g} rtol {r['rtol']}: dr max {r['dr_max']:.3g} w, "
              f"median {r['dr_median']:.3g} w; dtheta max {r['dtheta_max']:.3g}",
              file=sys.stderr, flush=True)
    out["trajectory"] = traj
    out["newton"] = {f"{h:g}": newton_history(params, h, 1e-3, NEWTON_ITERATIONS)
                     for h in NEWTON_STEPS}
    for h, rows in out["newton"].items():
        print(f"  Newton at h {h}: residual max " + ", ".join(
            f"{r['residual_max']:.3g}" for r in rows), file=sys.stderr, flush=True)
    out["wall_s"] = time.perf_counter() - t_all
    with atomic_path(RESULTS / "linear_implicit.json") as tmp:
        tmp.write_text(json.dumps(out, indent=1))
    with atomic_path(RESULTS / "linear_implicit.md") as tmp:
        tmp.write_text(report(out))
    return 0


def report(d: dict) -> str:
    L = ["# A linearly implicit step at D = 150: feasibility (linear_implicit.py)", "",
         f"code {d['code_version']}, one thread, the production scene {d['scene']} "
         f"(N = {d['N']}, E = {d['E']:.3g}, {d['contacts']} manifold contacts). Costs: an rhs "
         f"evaluation {d['rhs_ms']:.2f} ms, the contact scan that assembles K "
         f"{d['scan_ms']:.2f} ms, one product with S = M^1/2 K M^1/2 {d['matvec_ms']:.3f} ms "
         f"({d['rhs_ms'] / d['matvec_ms']:.0f}x cheaper than an rhs). Checks: S assembled "
         f"as a scipy sparse matrix gives the matrix-free products to "
         f"{d['matvec_rel_err']:.1e}; its lambda_max by scipy eigsh is {d['lambda_max']:.4g}, "
         f"rkc1's 20-step Lanczos estimate {d['lanczos']:.4g} (Gershgorin "
         f"{d['gershgorin']:.4g}).", "",
         "CG iterations for (I + h S) z = h M^1/2 F from zero (scipy cg, relative residual "
         "rtol); 'step' = (rhs + scan + preconditioner setup + the solve's wall time) in "
         "rhs evaluations, the cost of one linearly implicit Euler step as run here (scipy's "
         "Python loop, the preconditioner in numpy); 'products only' = (rhs + scan + "
         "iterations x one product with S) in rhs evaluations, what a tuned solver would "
         "approach (each iteration needs one product); rkc1 needs at least "
         "sqrt(h lambda_max / 2) evaluations per step:", "",
         "| h | preconditioner | rtol | iterations | ms / iteration | setup ms | step (rhs) "
         "| products only (rhs) | rkc1 floor (rhs) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in d["solves"]:
        L.append(f"| {r['h']:g} | {r['preconditioner']} | {r['rtol']:g} | {r['iterations']} "
                 f"| {r['ms_per_iteration']:.2f} | {r['setup_ms']:.0f} | "
                 f"{r['step_in_rhs']:.1f} | {r['step_products_only']:.1f} | "
                 f"{r['rkc1_floor_stages']:.1f} |")
    if d.get("pyamg") is None:
        L += ["", "(pyamg not installed: no AMG rows.)"]
    j = d["jacobian"]
    L += ["", "The linearisation against the finite-difference Jacobian of the rhs "
          f"(eps = {j['eps']:g}, a random direction): median |difference| / median |fd| "
          + " / ".join(f"{x:.3f}" for x in j["median_rel"]) + " (x / y / theta), max / max "
          + " / ".join(f"{x:.3f}" for x in j["max_rel"]) + ". K leaves out f_c Hess(delta_c) "
          "and the motion of the manifold points: harmless for the spectral estimate, not "
          "for an implicit step, where what K misses is integrated explicitly with the "
          "whole step."]
    m = d["reference_motion"]
    L += ["", f"Trajectory errors after {d['horizon']} time units from the scene, growth "
          f"switched off, against rkc1 at dt = {REF_DT:g} (|dr| in w, |dtheta| in rad, "
          "over all agents; wall time per time unit as run, one thread; the implicit step "
          f"runs in Python and scipy, not tuned). For scale, the reference itself moved the "
          f"agents by median {m['dr_median']:.3g} w (max {m['dr_max']:.3g} w) and turned them "
          f"by median {m['dtheta_median']:.3g} rad (max {m['dtheta_max']:.3g}):", "",
          "| method | dt | CG rtol | rhs / step | CG / step | dr max | dr median "
          "| dtheta max | dtheta median | wall s / time unit |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["trajectory"]:
        rtol = "-" if r["rtol"] is None else f"{r['rtol']:g}"
        rhs = f"{r['rhs_per_step']:.1f}" + (" + scan" if "cg_per_step" in r else "")
        cg = f"{r['cg_per_step']:.1f}" if "cg_per_step" in r else "-"
        L.append(f"| {r['method']} | {r['dt']:g} | {rtol} | {rhs} | {cg} | "
                 f"{r['dr_max']:.3g} "
                 f"| {r['dr_median']:.3g} | {r['dtheta_max']:.3g} | {r['dtheta_median']:.3g} "
                 f"| {r['wall_per_time']:.0f} |")
    L += ["", "Implicit Euler by simplified Newton with the frozen linearisation of the scene "
          "(growth off, CG rtol 1e-3): per iteration the largest residual |G| (w) that it "
          "corrected, and the largest and median correction (w, rad). Iteration 0 is the "
          "linearly implicit step:", "",
          "| h | iteration | residual max | dr max | dr median | dtheta max | dtheta median "
          "| CG |", "|---|---|---|---|---|---|---|---|"]
    for h, rows in d["newton"].items():
        for r in rows:
            L.append(f"| {h} | {r['iteration']} | {r['residual_max']:.3g} | {r['dr_max']:.3g} "
                     f"| {r['dr_median']:.3g} | {r['dtheta_max']:.3g} | "
                     f"{r['dtheta_median']:.3g} | {r['cg']} |")
    L += ["", f"Wall time {d['wall_s']:.0f} s."]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
