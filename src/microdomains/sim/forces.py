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

Broad phase: a listed pair whose L x w bounding boxes are apart
(:func:`~microdomains.sim.neighbours.boxes_overlap`) cannot touch and is skipped; about 60 %
of the listed pairs in a dense colony, at ~1/10 of the cost of a contact-kernel call.

Deterministic reduction: each pair is evaluated once and its force added to both agents
(Newton's third law exactly). Pairs are processed by stripes (cell columns) in two phases
(even, then odd stripes); stripes of one phase never touch the same agent, so they run in
parallel without atomics, and every agent receives its contributions in a fixed order
(phase, stripe position, pair position, then twin pairs serially). The result is bitwise
independent of the number of threads.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, njit_parallel, prange
from ..contact import pair_force_kernel, pair_force_kernel_uv
from .neighbours import boxes_overlap


@njit
def _add_pair(P, w, E, a, b, x, y, theta, length, ux, uy, fx, fy, tq, ov):
    """Evaluate pair (a, b) and scatter: force on b = +f, on a = -f; torques; max overlap.
    Pairs whose bounding boxes are apart are skipped (the kernel would return zeros)."""
    if not boxes_overlap(x[b] - x[a], y[b] - y[a], ux[a], uy[a], length[a], ux[b], uy[b],
                         length[b], w):
        return
    fbx, fby, ta, tb, dmax = pair_force_kernel_uv(
        P, w, E, x[a], y[a], ux[a], uy[a], length[a], x[b], y[b], ux[b], uy[b], length[b]
    )
    if dmax > 0.0:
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
def _stripe(P, w, E, s, x, y, theta, length, ux, uy, alive, order, start, nbr, stripe_start,
            twin, fx, fy, tq, ov):
    """All pairs whose first member sits in stripe ``s`` (serial, fixed order)."""
    for p in range(stripe_start[s], stripe_start[s + 1]):
        i = order[p]
        ti = twin[i]
        for k in range(start[p], start[p + 1]):
            j = nbr[k]
            tj = twin[j]
            if alive[i]:
                if alive[j]:
                    _add_pair(P, w, E, i, j, x, y, theta, length, ux, uy, fx, fy, tq, ov)
                if tj >= 0 and alive[tj]:
                    _add_pair(P, w, E, i, tj, x, y, theta, length, ux, uy, fx, fy, tq, ov)
            if ti >= 0 and alive[ti]:
                if alive[j]:
                    _add_pair(P, w, E, ti, j, x, y, theta, length, ux, uy, fx, fy, tq, ov)
                if tj >= 0 and alive[tj]:
                    _add_pair(P, w, E, ti, tj, x, y, theta, length, ux, uy, fx, fy, tq, ov)


@njit_parallel
def _velocities(P, w, E, kappa, x, y, theta, length, alive, order, start, nbr, stripe_start,
                twin, fx, fy, tq, ov, vx, vy, om, ux, uy):
    n = len(x)
    for i in prange(n):
        fx[i] = 0.0
        fy[i] = 0.0
        tq[i] = 0.0
        ov[i] = 0.0
        ux[i] = np.cos(theta[i])
        uy[i] = np.sin(theta[i])
    n_stripes = len(stripe_start) - 1
    for phase in range(2):
        n_phase = (n_stripes - phase + 1) // 2
        for m in prange(n_phase):
            _stripe(P, w, E, 2 * m + phase, x, y, theta, length, ux, uy, alive, order, start,
                    nbr, stripe_start, twin, fx, fy, tq, ov)
    # pairs parent-twin (daughters of divisions since the last build), serially, slot order
    for i in range(len(twin)):
        t = twin[i]
        if t >= 0 and alive[i] and alive[t]:
            _add_pair(P, w, E, i, t, x, y, theta, length, ux, uy, fx, fy, tq, ov)
    inv_kappa = 1.0 / kappa
    for i in prange(n):
        if alive[i]:
            area = length[i] * w
            fpar = ux[i] * fx[i] + uy[i] * fy[i]
            # v = [u u^T + (I - u u^T)/kappa] F / A
            vx[i] = (fpar * ux[i] + inv_kappa * (fx[i] - fpar * ux[i])) / area
            vy[i] = (fpar * uy[i] + inv_kappa * (fy[i] - fpar * uy[i])) / area
            om[i] = tq[i] * 12.0 / (area * (length[i] * length[i] + w * w))
        else:
            vx[i] = 0.0
            vy[i] = 0.0
            om[i] = 0.0


def velocities(P: float, w: float, E: float, kappa: float, x: np.ndarray, y: np.ndarray,
               theta: np.ndarray, length: np.ndarray, alive: np.ndarray, nlist,
               work: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Velocities ``(vx, vy, omega)`` and per-agent max overlap, each ``(n,)``.

    Parameters
    ----------
    P, w, E, kappa : pointiness, width, stiffness, friction anisotropy
    x, y, theta, length : (n,) float64 configuration; alive : (n,) int64 (0 = tombstone)
    nlist : a valid :class:`~microdomains.sim.neighbours.NeighbourList` for this configuration
    work : dict of scratch arrays, reused between calls (resized as needed); keys
        ``fx, fy, tq, ov, vx, vy, om, ux, uy``. The returned arrays are views into it.
    """
    n = len(x)
    if work.get("n") != n:
        for k in ("fx", "fy", "tq", "ov", "vx", "vy", "om", "ux", "uy"):
            work[k] = np.empty(n)
        work["n"] = n
    _velocities(P, w, E, kappa, x, y, theta, length, alive, nlist.order, nlist.start,
                nlist.nbr, nlist.stripe_start, nlist.twin, work["fx"], work["fy"], work["tq"],
                work["ov"], work["vx"], work["vy"], work["om"], work["ux"], work["uy"])
    return work["vx"], work["vy"], work["om"], work["ov"]


def brute_force_velocities(P, w, E, kappa, x, y, theta, length, alive):
    """Reference: all pairs i < j of alive agents, plain Python loop over the contact kernel.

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
