"""Contact forces and overdamped mobility: the right-hand side of the equations of motion.

Contract (``shared/MODEL.md``, "Contact forces", "Motion")
-----------------------------------------------------------
For the pairs of a :class:`~microdomains.sim.neighbours.NeighbourList`,
:func:`velocities` computes per agent the total contact force ``F_i``, torque ``tau_i`` and
largest overlap ``delta_i`` from :func:`microdomains.contact.pair_force_kernel_uv` (point
force ``E sqrt(w) delta^(3/2)`` along the manifold normal; the orientations (cos, sin) are
computed once per agent and evaluation, ``ux, uy``) and the velocities

    v_i = 1/(zeta A_i) [u_i u_i^T + kappa^-1 (I - u_i u_i^T)] F_i,
    omega_i = tau_i / (zeta J_i),   A_i = L_i w,  J_i = A_i (L_i^2 + w^2) / 12,  zeta = 1.

Contact model (``Params.contact``): "manifold" (the default, MODEL.md) puts one point force
at every point of the two-point contact manifold; "single_point" (``single_point=True``) puts
the deepest point's force alone, the single closest-point contact of issue 9's control
(``benchmarks/contact_control.py``): its torque flips sign as two nearly parallel agents pass
through parallel.

Broad phase: a listed pair whose L x w bounding boxes are apart
(:func:`~microdomains.sim.neighbours.boxes_overlap`) cannot touch and is skipped: 53-73 % of
the listed pairs, a box test costing 1/4-1/8 of a contact-kernel call for rods (P = 1) and
1/10-1/34 for other P (``benchmarks/results/sim.md``, the evaluation anatomy of run 13).

Deterministic reduction: each pair is evaluated once and its force added to both agents
(Newton's third law exactly). Pairs are processed by stripes (cell columns, each at least the
interaction range wide) in two phases (even, then odd stripes); stripe s writes only to the
agents of columns s and s + 1 (and their twins), so stripes of one phase never touch the same
agent and run in parallel without atomics. Every agent receives its contributions in a fixed
order (its even-phase stripe, its odd-phase stripe, each in pair order, then its parent-twin
pair), whatever the number of threads and whichever thread runs a stripe: the result is
bitwise independent of the number of threads.

Parallel layout (two parallel regions per evaluation): in each phase the stripes are assigned
to one task per thread by estimated work (:func:`_schedule`, listed pairs + agents; the
central stripes of a disk carry several times the agents of the edge stripes, so equal
chunks of stripes leave a thread idle). Phase 0: for each even stripe s, its task zeroes the
sums of columns s, s + 1 and computes their axes, then runs the stripe's pairs; phase 1: for
each odd stripe s, its task runs the pairs, then finishes columns s, s + 1 (column 0 with
s = 1): parent-twin pairs, velocities.
"""

from __future__ import annotations

import numba
import numpy as np

from .._jit import njit, njit_parallel, prange
from ..contact import pair_force_kernel, pair_force_kernel_uv_mode
from .neighbours import boxes_overlap

#: cost of the per-agent work of a stripe task (zeroing, axes, velocity) in units of one
#: listed pair, for the load balance only (never changes results); measured at D = 40,
#: P = 1: ~12 ns per agent against 70-110 ns per listed pair
AGENT_COST_IN_PAIRS = 0.2


@njit
def _pair_terms(P, w, E, single, xa, ya, uxa, uya, la, xb, yb, uxb, uyb, lb):
    """Force on b ``(fbx, fby)``, torques on a and b, deepest overlap of pair (a, b); all
    zero when their bounding boxes are apart (the kernel would return zeros). Scalars in
    and out, on purpose: the pair loop's callee used to take the sixteen agent arrays and,
    too large to inline, paid for passing them at every listed pair (one-thread force
    evaluations 1.3-1.7x faster without it: ``benchmarks/results/sim.md``, runs 10 -> 11).
    ``single``: the single closest-point contact model (see ``Params.contact``)."""
    if not boxes_overlap(xb - xa, yb - ya, uxa, uya, la, uxb, uyb, lb, w):
        return 0.0, 0.0, 0.0, 0.0, 0.0
    return pair_force_kernel_uv_mode(P, w, E, xa, ya, uxa, uya, la, xb, yb, uxb, uyb, lb,
                                     single)


@njit
def _scatter(a, b, fbx, fby, ta, tb, dmax, fx, fy, tq, ov):
    """Add a touching pair's terms: force on b = +f, on a = -f; torques; max overlap."""
    fx[a] -= fbx
    fy[a] -= fby
    fx[b] += fbx
    fy[b] += fby
    tq[a] += ta
    tq[b] += tb
    if dmax > ov[a]:
        ov[a] = dmax
    if dmax > ov[b]:
        ov[b] = dmax


@njit
def _add_pair(P, w, E, single, a, b, x, y, length, ux, uy, fx, fy, tq, ov):
    """Evaluate pair (a, b) and scatter its terms (the parent-twin pairs; the listed pairs
    go through the same two functions inside :func:`_stripe`)."""
    fbx, fby, ta, tb, dmax = _pair_terms(P, w, E, single, x[a], y[a], ux[a], uy[a],
                                         length[a], x[b], y[b], ux[b], uy[b], length[b])
    if dmax > 0.0:
        _scatter(a, b, fbx, fby, ta, tb, dmax, fx, fy, tq, ov)


@njit
def _stripe(P, w, E, single, s, x, y, length, ux, uy, alive, order, start, nbr,
            stripe_start, twin, fx, fy, tq, ov):
    """All pairs whose first member sits in stripe ``s`` (serial, fixed order): for a
    listed pair (i, j) the pairs (i, j), (i, twin j), (twin i, j), (twin i, twin j) of
    alive agents, in that order (one when neither has a twin)."""
    for p in range(stripe_start[s], stripe_start[s + 1]):
        i = order[p]
        ti = twin[i]
        for k in range(start[p], start[p + 1]):
            j = nbr[k]
            tj = twin[j]
            combos = 1 if ti < 0 and tj < 0 else 4
            for c in range(combos):
                a = i if c < 2 else ti
                b = j if c % 2 == 0 else tj
                if a < 0 or b < 0 or not alive[a] or not alive[b]:
                    continue
                fbx, fby, ta, tb, dmax = _pair_terms(
                    P, w, E, single, x[a], y[a], ux[a], uy[a], length[a], x[b], y[b], ux[b],
                    uy[b], length[b])
                if dmax > 0.0:
                    _scatter(a, b, fbx, fby, ta, tb, dmax, fx, fy, tq, ov)


@njit
def _stripe_weights(stripe_start, start, phase):
    """Work estimate of each stripe ``phase, phase + 2, ...`` of one phase: its listed pairs
    plus AGENT_COST_IN_PAIRS per agent of the columns its task initialises (phase 0:
    columns s, s + 1) or finalises (phase 1: s, s + 1, and column 0 for s = 1)."""
    n_stripes = len(stripe_start) - 1
    n_phase = max(0, (n_stripes - phase + 1) // 2)
    weight = np.empty(n_phase)
    for m in range(n_phase):
        s = 2 * m + phase
        lo = 0 if s == 1 else s
        hi = min(s + 2, n_stripes)
        pairs = start[stripe_start[s + 1]] - start[stripe_start[s]]
        weight[m] = pairs + AGENT_COST_IN_PAIRS * (stripe_start[hi] - stripe_start[lo])
    return weight


@njit
def _schedule(stripe_start, start, phase, n_tasks):
    """Assign the stripes of one phase to ``n_tasks`` tasks (one per thread), balancing the
    estimated work (longest processing time first: heaviest stripe to the least loaded task,
    ties to the lower index). Returns ``task_start`` (n_tasks+1,) and ``stripes``
    (n_phase,): task t runs stripes[task_start[t]:task_start[t+1]], in increasing order.
    Any assignment gives the same sums (same-phase stripes share no agent)."""
    weight = _stripe_weights(stripe_start, start, phase)
    n_phase = len(weight)
    rank = np.argsort(-weight, kind="mergesort")
    load = np.zeros(n_tasks)
    task = np.empty(n_phase, np.int64)
    for r in range(n_phase):
        m = rank[r]
        best = 0
        for t in range(1, n_tasks):
            if load[t] < load[best]:
                best = t
        task[m] = best
        load[best] += weight[m]
    task_start = np.zeros(n_tasks + 1, np.int64)
    for m in range(n_phase):
        task_start[task[m] + 1] += 1
    for t in range(n_tasks):
        task_start[t + 1] += task_start[t]
    fill = task_start[:-1].copy()
    stripes = np.empty(n_phase, np.int64)
    for m in range(n_phase):
        stripes[fill[task[m]]] = 2 * m + phase
        fill[task[m]] += 1
    return task_start, stripes


@njit
def _init_agent(i, theta, fx, fy, tq, ov, ux, uy):
    fx[i] = 0.0
    fy[i] = 0.0
    tq[i] = 0.0
    ov[i] = 0.0
    ux[i] = np.cos(theta[i])
    uy[i] = np.sin(theta[i])


@njit
def _init_columns(lo, hi, theta, order, stripe_start, twin, fx, fy, tq, ov, ux, uy):
    """Zero the sums and compute the axes of the agents of columns lo..hi-1 and their
    twins."""
    for p in range(stripe_start[lo], stripe_start[hi]):
        i = order[p]
        _init_agent(i, theta, fx, fy, tq, ov, ux, uy)
        t = twin[i]
        if t >= 0:
            _init_agent(t, theta, fx, fy, tq, ov, ux, uy)


@njit
def _finish_agent(i, w, inv_kappa, length, alive, fx, fy, tq, ux, uy, vx, vy, om):
    """v = [u u^T + (I - u u^T)/kappa] F / A, omega = 12 tau / (A (L^2 + w^2))."""
    if alive[i]:
        area = length[i] * w
        fpar = ux[i] * fx[i] + uy[i] * fy[i]
        vx[i] = (fpar * ux[i] + inv_kappa * (fx[i] - fpar * ux[i])) / area
        vy[i] = (fpar * uy[i] + inv_kappa * (fy[i] - fpar * uy[i])) / area
        om[i] = tq[i] * 12.0 / (area * (length[i] * length[i] + w * w))
    else:
        vx[i] = 0.0
        vy[i] = 0.0
        om[i] = 0.0


@njit
def _finish_columns(lo, hi, P, w, E, single, inv_kappa, x, y, length, alive, order,
                    stripe_start, twin, fx, fy, tq, ov, ux, uy, vx, vy, om):
    """Columns lo..hi-1 are complete but for the parent-twin pairs: add those (last in every
    agent's sum), then the velocities of the agents and their twins."""
    for p in range(stripe_start[lo], stripe_start[hi]):
        i = order[p]
        t = twin[i]
        if t >= 0:
            if alive[i] and alive[t]:
                _add_pair(P, w, E, single, i, t, x, y, length, ux, uy, fx, fy, tq, ov)
            _finish_agent(t, w, inv_kappa, length, alive, fx, fy, tq, ux, uy, vx, vy, om)
        _finish_agent(i, w, inv_kappa, length, alive, fx, fy, tq, ux, uy, vx, vy, om)


@njit_parallel
def _velocities(P, w, E, single, kappa, x, y, theta, length, alive, order, start, nbr,
                stripe_start, twin, absent, fx, fy, tq, ov, vx, vy, om, ux, uy, n_tasks):
    """Two parallel regions of ``n_tasks`` tasks (one per thread): phase 0 (initialise
    columns s, s + 1, then the pairs of even stripe s), phase 1 (the pairs of odd stripe s,
    then finish columns s, s + 1, and column 0 after stripe 1). ``n_tasks`` comes from the
    caller: ``numba.get_num_threads()`` inside the kernel would make it uncacheable (numba:
    "uses dynamic globals"), one cold compile per process.

    The same kernel serves one thread: since the pair loop's callees take scalars
    (:func:`_pair_terms`), a plain ``njit`` copy of it is no faster there. (An earlier
    measurement, ~40 % slower serial stripe loops, was made while the callee took the
    agent arrays.)"""
    n_stripes = len(stripe_start) - 1
    ts0, st0 = _schedule(stripe_start, start, 0, n_tasks)
    ts1, st1 = _schedule(stripe_start, start, 1, n_tasks)
    inv_kappa = 1.0 / kappa
    for task in prange(n_tasks):
        for k in range(ts0[task], ts0[task + 1]):
            s = st0[k]
            _init_columns(s, min(s + 2, n_stripes), theta, order, stripe_start, twin, fx, fy,
                          tq, ov, ux, uy)
            _stripe(P, w, E, single, s, x, y, length, ux, uy, alive, order, start, nbr,
                    stripe_start, twin, fx, fy, tq, ov)
    for task in prange(n_tasks):
        for k in range(ts1[task], ts1[task + 1]):
            s = st1[k]
            _stripe(P, w, E, single, s, x, y, length, ux, uy, alive, order, start, nbr,
                    stripe_start, twin, fx, fy, tq, ov)
            _finish_columns(0 if s == 1 else s, min(s + 2, n_stripes), P, w, E, single,
                            inv_kappa, x, y, length, alive, order, stripe_start, twin,
                            fx, fy, tq, ov, ux, uy, vx, vy, om)
    if n_stripes == 1:  # no odd stripe: the single column is finished here
        _finish_columns(0, 1, P, w, E, single, inv_kappa, x, y, length, alive, order,
                        stripe_start, twin, fx, fy, tq, ov, ux, uy, vx, vy, om)
    for k in range(len(absent)):  # tombstones at build time: in no column
        i = absent[k]
        fx[i] = fy[i] = tq[i] = ov[i] = vx[i] = vy[i] = om[i] = 0.0


def velocities(P: float, w: float, E: float, kappa: float, x: np.ndarray, y: np.ndarray,
               theta: np.ndarray, length: np.ndarray, alive: np.ndarray, nlist,
               work: dict, single_point: bool = False
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Velocities ``(vx, vy, omega)`` and per-agent max overlap, each ``(n,)``.

    Parameters
    ----------
    P, w, E, kappa : pointiness, width, stiffness, friction anisotropy
    x, y, theta, length : (n,) float64 configuration; alive : (n,) int64 (0 = tombstone)
    nlist : a valid :class:`~microdomains.sim.neighbours.NeighbourList` for this configuration
        (``ValueError`` if it was built for another number of slots)
    single_point : the single closest-point contact (``Params.contact == "single_point"``,
        a control) instead of the two-point manifold
    work : dict of scratch arrays, reused between calls (resized as needed); keys
        ``fx, fy, tq, ov, vx, vy, om, ux, uy``. The returned arrays are views into it.

    Runs on numba's current number of threads (one task per thread); the result bits do not
    depend on it.
    """
    n = len(x)
    if not nlist.built or len(nlist.twin) != n:
        raise ValueError(f"the neighbour list is for {len(getattr(nlist, 'twin', ()))} slots, "
                         f"the configuration has {n}: rebuild it first")
    if work.get("n") != n:
        for k in ("fx", "fy", "tq", "ov", "vx", "vy", "om", "ux", "uy"):
            work[k] = np.empty(n)
        work["n"] = n
    _velocities(P, w, E, bool(single_point), kappa, x, y, theta, length, alive, nlist.order,
                nlist.start, nlist.nbr, nlist.stripe_start, nlist.twin, nlist.absent, work["fx"],
                work["fy"], work["tq"], work["ov"], work["vx"], work["vy"], work["om"],
                work["ux"], work["uy"], numba.get_num_threads())
    return work["vx"], work["vy"], work["om"], work["ov"]


def brute_force_velocities(P, w, E, kappa, x, y, theta, length, alive, single_point=False):
    """Reference: all pairs i < j of alive agents, plain Python loop over the contact kernel
    (``single_point``: the single closest-point control, as in :func:`velocities`).

    Returns ``(vx, vy, omega, overlap, fx, fy, torque)``, each (n,).
    """
    n = len(x)
    fx = np.zeros(n)
    fy = np.zeros(n)
    tq = np.zeros(n)
    ov = np.zeros(n)
    for a in range(n):
        if not alive[a]:
            continue
        for b in range(a + 1, n):
            if not alive[b]:
                continue
            if single_point:
                fbx, fby, ta, tb, d = pair_force_kernel_uv_mode(
                    P, w, E, x[a], y[a], np.cos(theta[a]), np.sin(theta[a]), length[a], x[b],
                    y[b], np.cos(theta[b]), np.sin(theta[b]), length[b], True)
            else:
                fbx, fby, ta, tb, d = pair_force_kernel(
                    P, w, E, x[a], y[a], theta[a], length[a], x[b], y[b], theta[b], length[b]
                )
            if d > 0.0:
                fx[a] -= fbx
                fy[a] -= fby
                fx[b] += fbx
                fy[b] += fby
                tq[a] += ta
                tq[b] += tb
                ov[a] = max(ov[a], d)
                ov[b] = max(ov[b], d)
    ux, uy = np.cos(theta), np.sin(theta)
    area = length * w
    fpar = ux * fx + uy * fy
    vx = (fpar * ux + (fx - fpar * ux) / kappa) / area
    vy = (fpar * uy + (fy - fpar * uy) / kappa) / area
    om = tq * 12.0 / (area * (length**2 + w * w))
    dead = alive == 0
    vx[dead] = vy[dead] = om[dead] = 0.0
    return vx, vy, om, ov, fx, fy, tq
