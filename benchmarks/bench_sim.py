"""Benchmark of the simulator: microseconds per agent per force evaluation and per production
step, on one and two threads (issue 4).

Production setting: rkc1 at dt = 1e-3 (config), a_d = 4, and the stiffness of the production
overlap, E = 1.8e5 at D = 150 (measured: median central pair overlap 5.1 % of w) and
E = 1.3e4 at D = 40 (the same overlap: the central pressure scales as R^2, the overlap as
(p/E)^(2/3), so E ~ D^2; :func:`production_E`).

Scenes
------
- ``packed``: a full disk of diameter D (D = 40: N ~ 7e2; D = 150: N ~ 9e3) packed with
  8 x 8 nematic patches of random orientation (rows of agents of random length L_d/2..L_d,
  3 % side overlap), agents overlapping by more than 0.1 w removed, relaxed for
  RELAX_STEPS production steps. Low overlap (~1 % of w): fewer contacts per agent than in
  a grown colony.
- ``grown``: the production protocol, P = 1: D = 40 grown from one founder until the disk is
  full; D = 150 restored from GROWN_D150 when that file exists (made by the lead; never
  generated here: it costs minutes of both cores).

Measured per (scene, threads), 1 and 2 threads alternating block by block in the same run
(the 2 cores are shared with other jobs: the fastest of REPEATS blocks counts; the 1-minute
load average before each scene is recorded):
- ``rhs``: one force evaluation as the integrator's stages call it (``System.rhs`` at trial
  coordinates: forces, velocities, neighbour-list check), us per agent per evaluation. This
  is the unit of the issue's targets (<= 0.5 us/agent/core at P = 1, <= 1.5 at other P).
- ``step``: production steps (all rhs evaluations of the rkc1 stages, spectral bound
  refreshes, list checks and rebuilds, growth, divisions, removals), us per agent-step, rhs
  evaluations per step, and us per agent per rhs evaluation inside a step (step time / evals:
  the target unit with the integrator's own work included). Every step block starts from a
  copy of the same state (identical work for each thread count; the final states are
  compared bit for bit, ``steps_identical_across_threads``).
- speedups 1 -> 2 threads of both, candidate pairs per agent, rebuilds per 100 steps, median
  overlap / w, memory per agent (state, neighbour list, scratch, plus the peak of the
  temporaries of one step) and the wall time per cell-generation (us/agent-step x ln 2 / dt),
  the unit of the CellModeller reference (~17 ms per cell-generation at N ~ 6e3 on 2 cores).

Usage: python benchmarks/bench_sim.py [--quick] [--prep-threads 1]
(--quick: P = 1 packed scenes and the D = 150 grown file, fewer blocks; --prep-threads: threads
for growing and relaxing the scenes, which does not change them). Writes
benchmarks/results/sim.md + sim.json.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import time
import tracemalloc
from pathlib import Path

import numba
import numpy as np

from microdomains.contact import pair_force_kernel_uv_mode
from microdomains.provenance import code_version
from microdomains.sim import Params, integrators
from microdomains.sim.neighbours import boxes_overlap
from microdomains.sim.run import _Run
from microdomains.sim.state import State

RESULTS = Path(__file__).resolve().parent / "results"
#: the D = 150 production scene (P = 1, E = 1.8e5, seed 1), State.to_arrays of a full disk
GROWN_D150 = RESULTS / "wp_scenes" / "P1_D150_E180000_seed1.npz"
CELLMODELLER_MS_PER_CELL_GENERATION = 17.0  # issue 4: N ~ 6e3, 2 cores
#: production integrator (config/config.yaml, config/paper.yaml)
INTEGRATOR = "rkc1"
DT = 1.0e-3
#: calibrated stiffness at D = 150 (median central pair overlap 5.1 % of w)
E_D150 = 1.8e5
#: the stiffness at D = 40 for the same overlap (E ~ D^2, rounded as in the issue)
E_BY_DOMAIN = {150.0: E_D150, 40.0: 1.3e4}
SKIN_OVER_W = 0.4
#: timing blocks per measurement and thread count; the fastest counts (the second vCPU of
#: this machine is shared with other tenants: 2-thread timings of one block scatter by
#: +-20 %, see ``machine speedup``)
REPEATS = 9
#: production steps relaxing a packed disk before it is timed
RELAX_STEPS = 50
#: target of one rhs timing block (s): enough calls to average the per-call jitter out
BLOCK_SECONDS = 0.15
#: production steps per timing block: about this many agent-steps, in multiples of the rkc
#: refresh period of the spectral bound (RHO_REFRESH_STEPS = 10)
STEP_BLOCK_AGENT_STEPS = 2.0e4
STEP_BLOCK_UNIT = 10
TARGETS = {"us_per_agent_rhs_P1": 0.5, "us_per_agent_rhs_other_P": 1.5,
           "two_thread_speedup": 1.7, "bytes_per_agent": 1000}


def production_E(domain: float) -> float:
    """E at the production overlap: the table value, else E_D150 (D / 150)^2."""
    return E_BY_DOMAIN.get(float(domain), E_D150 * (domain / 150.0) ** 2)


def production_params(P: float, domain: float) -> Params:
    return Params(P=P, a_d=4.0, domain=domain, E=production_E(domain), seed=1,
                  integrator=INTEGRATOR, dt=DT)


def packed_disk(params: Params, seed: int = 0, patch: float = 8.0) -> State:
    """Nematic patches filling the disk (see module docstring), before relaxation."""
    rng = np.random.default_rng(seed)
    w, ld = params.width, params.division_length
    R = 0.5 * params.domain * 0.97
    xs, ys, ths, ls = [], [], [], []
    edges = np.arange(-R, R + patch, patch)
    for x0 in edges[:-1]:
        for y0 in edges[:-1]:
            phi = rng.uniform(0, np.pi)
            u = np.array([np.cos(phi), np.sin(phi)])
            n = np.array([-u[1], u[0]])
            c = np.array([x0 + patch / 2, y0 + patch / 2])
            half = patch * 0.75
            for off in np.arange(-half, half, 0.97 * w):
                s = -half + rng.uniform(0, ld)
                while s < half:
                    L = rng.uniform(0.5 * ld, ld)
                    p = c + off * n + (s + L / 2) * u
                    s += L - 0.02 * w
                    if (abs(p[0] - c[0]) <= patch / 2 and abs(p[1] - c[1]) <= patch / 2
                            and np.hypot(*p) < R):
                        xs.append(p[0])
                        ys.append(p[1])
                        ths.append(phi)
                        ls.append(L)
    m = len(xs)
    st = State(capacity=2 * m)
    st.add_agents(x=np.array(xs), y=np.array(ys), theta=np.array(ths), length=np.array(ls),
                  growth_rate=rng.uniform(1 - params.sigma_g, 1 + params.sigma_g, m),
                  birth_time=np.zeros(m), id=np.arange(m), parent_id=np.full(m, -1))
    st.next_id = m
    return st


def prepared_run(params: Params, seed: int = 0, relax_steps: int = RELAX_STEPS) -> _Run:
    st = packed_disk(params, seed)
    run = _Run.from_state(params, st, SKIN_OVER_W * params.width)
    rng = np.random.default_rng(seed)
    for _ in range(12):  # drop agents crossing at patch boundaries (a random half per round)
        _, _, _, ov = run.system.rhs()
        bad = (ov > 0.1 * params.width) & (rng.random(len(ov)) < 0.5)
        if not bad.any():
            break
        run.state.alive[bad] = 0
        run.system.refresh()
    run.advance(0.0, 1e9, max_steps=relax_steps)
    return run


def grown_run(params: Params) -> _Run:
    """The production protocol: one founder grown until the disk is full (t ~ ln N + 1)."""
    run = _Run(params, SKIN_OVER_W * params.width)
    run.found()
    run.system.refresh()
    n_full = math.pi * params.domain**2 / 4 / 1.5
    run.advance(0.0, math.log(n_full) + 1.0)
    return run


def restored_run(params: Params, path: Path) -> _Run:
    with np.load(path) as z:
        st = State.from_arrays({k: z[k] for k in z.files})
    return _Run.from_state(params, st, SKIN_OVER_W * params.width)


@numba.njit(parallel=True, cache=True)
def _probe_kernel(n, m):
    """Pure arithmetic (8 independent multiply-add chains per item, no memory traffic):
    what two threads of this machine can give at the moment, for reading the speedups."""
    out = np.zeros(n)
    for i in numba.prange(n):
        a0 = a1 = a2 = a3 = float(i)
        for _ in range(m):
            a0 = a0 * 0.999 + 1.0
            a1 = a1 * 0.998 + 1.0
            a2 = a2 * 0.997 + 1.0
            a3 = a3 * 0.996 + 1.0
        out[i] = a0 + a1 + a2 + a3
    return out


def machine_probe() -> float:
    """Seconds of one probe block (~20 ms on one thread)."""
    t0 = time.perf_counter()
    _probe_kernel(512, 20000)
    return time.perf_counter() - t0


def _load() -> float:
    return os.getloadavg()[0]


def _interleaved(fn, threads: list[int], repeats: int,
                 probe=None) -> dict[int, float] | tuple[dict[int, float], dict[int, float]]:
    """Fastest of ``repeats`` calls of ``fn()`` (returns seconds per unit) per thread
    count, the thread counts alternating call by call; with ``probe`` also the fastest
    ``probe()`` per thread count, each run right before ``fn`` on the same thread count."""
    best = dict.fromkeys(threads, np.inf)
    pbest = dict.fromkeys(threads, np.inf)
    for _ in range(repeats):
        for t in threads:
            numba.set_num_threads(t)
            if probe is not None:
                pbest[t] = min(pbest[t], probe())
            best[t] = min(best[t], fn())
    return best if probe is None else (best, pbest)


@numba.njit(cache=True)
def _box_pass_pairs(x, y, ux, uy, length, alive, order, start, nbr, w):
    """The listed pairs of alive agents (twins left out) and those whose bounding boxes
    touch: (number listed, first members, second members)."""
    listed = 0
    pa = np.empty(len(nbr), np.int64)
    pb = np.empty(len(nbr), np.int64)
    m = 0
    for p in range(len(order)):
        i = order[p]
        for k in range(start[p], start[p + 1]):
            j = nbr[k]
            if alive[i] and alive[j]:
                listed += 1
                if boxes_overlap(x[j] - x[i], y[j] - y[i], ux[i], uy[i], length[i], ux[j],
                                 uy[j], length[j], w):
                    pa[m] = i
                    pb[m] = j
                    m += 1
    return listed, pa[:m], pb[:m]


@numba.njit(cache=True)
def _box_tests(x, y, ux, uy, length, alive, order, start, nbr, w):
    """The broad phase alone over the listed pairs (returns the count of touching boxes)."""
    hits = 0
    for p in range(len(order)):
        i = order[p]
        for k in range(start[p], start[p + 1]):
            j = nbr[k]
            if alive[i] and alive[j] and boxes_overlap(
                    x[j] - x[i], y[j] - y[i], ux[i], uy[i], length[i], ux[j], uy[j],
                    length[j], w):
                hits += 1
    return hits


@numba.njit(cache=True)
def _kernel_calls(P, w, E, pa, pb, x, y, ux, uy, length):
    """The contact kernel alone on the given pairs (returns a checksum)."""
    acc = 0.0
    for q in range(len(pa)):
        i = pa[q]
        j = pb[q]
        r = pair_force_kernel_uv_mode(P, w, E, x[i], y[i], ux[i], uy[i], length[i], x[j],
                                      y[j], ux[j], uy[j], length[j], False)
        acc += r[0] + r[4]
    return acc


def evaluation_anatomy(run: _Run, repeats: int) -> dict[str, float]:
    """Where one one-thread force evaluation goes, against its two bare parts timed alone on
    the same pairs: the bounding-box tests over the listed pairs and the contact kernel on
    the pairs that pass them. 'rest' = the evaluation minus both: zeroing and axes per
    agent, twins, the scatter of forces, velocities, the loop and its calls, and what running
    the two parts interleaved in one loop costs over running each alone (a branch on every
    listed pair into a large body). A rest that grows between runs means the pair loop pays
    for something besides the geometry (session 8: a callee that took the sixteen agent
    arrays, too large to inline)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _anatomy(run, repeats)
    finally:
        numba.set_num_threads(before)


def _anatomy(run: _Run, repeats: int) -> dict[str, float]:
    sysm = run.system
    s = run.state
    sysm.prepare()
    sysm.rhs()
    ux, uy = sysm._work["ux"], sysm._work["uy"]
    nl = sysm.nlist
    p = run.params
    w = sysm.width
    listed, pa, pb = _box_pass_pairs(s.x, s.y, ux, uy, s.length, s.alive, nl.order, nl.start,
                                     nl.nbr, w)

    def fastest(fn):
        fn()
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        return best

    t_eval = fastest(sysm.rhs)
    t_box = fastest(lambda: _box_tests(s.x, s.y, ux, uy, s.length, s.alive, nl.order,
                                       nl.start, nl.nbr, w))
    t_kernel = fastest(lambda: _kernel_calls(p.P, w, p.E, pa, pb, s.x, s.y, ux, uy,
                                             s.length))
    return {"anatomy_listed_per_agent": listed / s.n_alive,
            "anatomy_kernel_calls_per_agent": len(pa) / s.n_alive,
            "anatomy_box_ns_per_listed_pair": 1e9 * t_box / max(listed, 1),
            "anatomy_kernel_ns_per_call": 1e9 * t_kernel / max(len(pa), 1),
            "anatomy_eval_us_per_agent": 1e6 * t_eval / s.n_alive,
            "anatomy_share_box": t_box / t_eval, "anatomy_share_kernel": t_kernel / t_eval,
            "anatomy_share_rest": 1.0 - (t_box + t_kernel) / t_eval}


def step_breakdown(run: _Run, steps: int) -> dict[str, float]:
    """Shares of one block of production steps' wall time (current thread count): force
    evaluations (``System.rhs``, including list rebuilds at trial coordinates), rkc1's
    spectral estimate (serial), the events between steps (growth, removal, division;
    serial) and the rest (integrator passes, list checks and rebuilds between steps,
    Python). The force evaluations are the parallel part, so on one thread
    1 / (1 - rhs + rhs / s) bounds the two-thread step speedup for an rhs speedup s."""
    acc = dict.fromkeys(("rhs", "spectral", "events"), 0.0)

    def timed(key, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                acc[key] += time.perf_counter() - t0
        return wrapper

    run.system.rhs = timed("rhs", run.system.rhs)
    run.events = timed("events", run.events)
    original = integrators.spectral_estimate
    integrators.spectral_estimate = timed("spectral", original)
    try:
        t0 = time.perf_counter()
        run.advance(run.state.t, 1e9, max_steps=steps)
        total = time.perf_counter() - t0
    finally:
        integrators.spectral_estimate = original
    out = {k: v / total for k, v in acc.items()}
    out["other"] = 1.0 - sum(out.values())
    return out


def measure(run: _Run, threads: list[int], repeats: int, block_steps: int) -> list[dict]:
    """Time the rhs and production steps of ``run`` on each thread count (see module
    docstring); one row per thread count."""
    s = run.state
    sysm = run.system
    load0 = _load()
    # warm up (compilation, caches) on every thread count
    for t in threads:
        numba.set_num_threads(t)
        run.advance(s.t, 1e9, max_steps=2)
    # ---- rhs at trial coordinates (the call of an rkc stage; the list stays valid) -------
    sysm.prepare()
    q = np.stack([s.x, s.y, s.theta])
    t0 = time.perf_counter()
    sysm.rhs(*q)
    n_calls = max(3, int(BLOCK_SECONDS / max(time.perf_counter() - t0, 1e-6)))

    def rhs_block():
        t1 = time.perf_counter()
        for _ in range(n_calls):
            sysm.rhs(*q)
        return (time.perf_counter() - t1) / n_calls / s.n_alive

    machine_probe()  # compile
    rhs, probe = _interleaved(rhs_block, threads, repeats, probe=machine_probe)
    _, _, _, ov = sysm.rhs()
    ov = ov[s.alive == 1]
    n_rhs = s.n_alive
    pairs = len(sysm.nlist.nbr) / max(1, s.n_alive)
    # ---- production steps ------------------------------------------------------------------
    # every block starts from a copy of the same run: identical work on every thread count
    # (the trajectory is bitwise independent of it, checked below). Blocks that continued
    # the run instead measured a colony that kept compressing (packed scenes grow denser
    # block by block), so the earlier 1-thread blocks won the fastest-of comparison.
    start = copy.deepcopy(run)
    counts = {t: {"steps": 0, "evals": 0.0, "builds": 0} for t in threads}
    ends: dict[int, np.ndarray] = {}

    def step_block():
        t = numba.get_num_threads()
        r = copy.deepcopy(start)
        n0, e0, b0 = r.state.n_alive, r.integrator.stats()["rhs_evals"], r.system.nlist.n_builds
        t1 = time.perf_counter()
        r.advance(r.state.t, 1e9, max_steps=block_steps)
        el = time.perf_counter() - t1
        c = counts[t]
        evals = r.integrator.stats()["rhs_evals"] - e0
        c["steps"] += block_steps
        c["evals"] += evals
        c["builds"] += r.system.nlist.n_builds - b0
        order = np.argsort(r.state.id)
        ends[t] = np.concatenate([r.state.x[order], r.state.y[order], r.state.theta[order]])
        return el / evals / (0.5 * (n0 + r.state.n_alive))

    step_rhs = _interleaved(step_block, threads, repeats)
    identical = all(np.array_equal(ends[threads[0]], ends[t]) for t in threads)
    shares = {}
    for t in threads:
        numba.set_num_threads(t)
        shares[t] = step_breakdown(copy.deepcopy(start), block_steps)
    anatomy = evaluation_anatomy(copy.deepcopy(start), repeats)
    # ---- memory: persistent arrays + the peak of the temporaries of one step ---------------
    tracemalloc.start()
    run.advance(s.t, 1e9, max_steps=1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    nl = sysm.nlist
    work = sum(a.nbytes for a in sysm._work.values() if isinstance(a, np.ndarray))
    mem = (s.nbytes() + nl.nbytes() + work + peak) / s.n_alive
    rows = []
    for t in threads:
        c = counts[t]
        evals = c["evals"] / c["steps"]
        step_t = step_rhs[t] * evals  # s per agent-step at the mean stages per step
        rows.append({
            "threads": t,
            "N": n_rhs,
            "us_per_agent_rhs": rhs[t] * 1e6,
            "us_per_agent_step": step_t * 1e6,
            "rhs_per_step": evals,
            "us_per_agent_rhs_in_step": step_rhs[t] * 1e6,
            "speedup_rhs": rhs[threads[0]] / rhs[t],
            "speedup_step": step_rhs[threads[0]] / step_rhs[t],
            "machine_speedup": probe[threads[0]] / probe[t],
            "probe_ms": probe[t] * 1e3,
            "pairs_per_agent": pairs,
            "rebuilds_per_100_steps": 100.0 * c["builds"] / c["steps"],
            "median_overlap_over_w": float(np.median(ov[ov > 0])) / run.params.width
            if np.any(ov > 0) else 0.0,
            "bytes_per_agent": mem,
            "ms_per_cell_generation": step_t * 1e3 * math.log(2.0) / run.params.dt,
            "load_1min": load0,
            "t": s.t,
            "steps_identical_across_threads": identical,
            **{f"share_{k}": v for k, v in shares[t].items()},
            **(anatomy if t == 1 else {}),
        })
    return rows


#: per-run fields kept in the history of sim.json (one entry per run, all scenes)
HISTORY_FIELDS = ("scene", "P", "domain", "N", "threads", "us_per_agent_rhs",
                  "us_per_agent_rhs_in_step", "speedup_rhs", "speedup_step", "machine_speedup",
                  "probe_ms", "share_rhs", "share_spectral", "share_events", "share_other")


def _history(path: Path) -> list[dict]:
    """Runs recorded so far: ``history`` of the existing sim.json, or its single run."""
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    if "history" in old:
        return old["history"]
    return [_history_entry(old["meta"], old["rows"])]


def _history_entry(meta: dict, rows: list[dict]) -> dict:
    return {"code_version": meta["code_version"], "loadavg_start": meta.get("loadavg_start"),
            "wall_s": meta.get("wall_s"),
            "rows": [{k: r.get(k) for k in HISTORY_FIELDS} for r in rows]}


def _history_lines(history: list[dict]) -> list[str]:
    """One line per scene, one column per run: the 1 -> 2 thread speedups of the rhs and of
    steps, and the one-thread us/agent-rhs (the machine's speed varies from run to run: each
    run's ratios are measured within that run)."""
    if not history:
        return []
    keys = []
    for h in history:
        for r in h["rows"]:
            k = (r["scene"], r["P"], r["domain"])
            if k not in keys:
                keys.append(k)
    head = " | ".join(f"run {i + 1} ({h['code_version']})" for i, h in enumerate(history))
    lines = ["", "Every run so far (per scene: 2-thread speedup of the rhs / of steps, 'machine' "
             "probe speedup, one-thread us/agent-rhs and, where recorded, the probe's one-thread "
             "time, which tells how fast the host was, and the share of a one-thread step "
             "outside the force evaluations (of it, the events); each run's ratios are "
             "measured in that "
             "run, the absolute times also vary between runs with the host):", "",
             f"| scene | P | D | {head} |", "|---|---|---|" + "---|" * len(history)]
    for k in keys:
        cells = []
        for h in history:
            by_t = {r["threads"]: r for r in h["rows"]
                    if (r["scene"], r["P"], r["domain"]) == k}
            if 1 not in by_t or len(by_t) < 2:
                cells.append("-")
                continue
            two = by_t[max(by_t)]
            probe = by_t[1].get("probe_ms")
            cells.append(f"{two['speedup_rhs']:.2f} / {two['speedup_step']:.2f} "
                         f"(machine {two['machine_speedup']:.2f}); "
                         f"{by_t[1]['us_per_agent_rhs']:.2f} us"
                         + (f" (probe {probe:.0f} ms)" if probe else "")
                         + (f"; serial {100 * (1 - by_t[1]['share_rhs']):.0f} % (events "
                            f"{100 * by_t[1]['share_events']:.0f} %)"
                            if by_t[1].get("share_rhs") is not None else ""))
        lines.append(f"| {k[0]} | {k[1]:g} | {k[2]:g} | " + " | ".join(cells) + " |")
    return lines


def _anatomy_lines(rows: list[dict]) -> list[str]:
    """The table of :func:`evaluation_anatomy` (one-thread rows that have it)."""
    have = [r for r in rows if "anatomy_share_rest" in r]
    if not have:
        return []
    lines = ["", "Anatomy of one one-thread force evaluation (evaluation_anatomy: the "
             "bounding-box tests over the listed pairs and the contact kernel on the pairs "
             "that pass them, each timed alone on the same pairs, twins left out; 'rest' = "
             "the evaluation minus both: per-agent zeroing and axes, twins, the scatter, "
             "velocities, the loop and its calls, and the cost of running both parts "
             "interleaved in one loop rather than each alone):", "",
             "| scene | P | D | N | listed pairs/agent | kernel calls/agent | ns/box test "
             "| ns/kernel call | us/agent-rhs | shares box/kernel/rest |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in have:
        lines.append(
            f"| {r['scene']} | {r['P']:g} | {r['domain']:g} | {r['N']} | "
            f"{r['anatomy_listed_per_agent']:.2f} | {r['anatomy_kernel_calls_per_agent']:.2f} "
            f"| {r['anatomy_box_ns_per_listed_pair']:.1f} | {r['anatomy_kernel_ns_per_call']:.1f}"
            f" | {r['anatomy_eval_us_per_agent']:.2f} | "
            f"{100 * r['anatomy_share_box']:.0f}/{100 * r['anatomy_share_kernel']:.0f}/"
            f"{100 * r['anatomy_share_rest']:.0f} % |")
    return lines


def write_results(meta: dict, rows: list[dict], append: bool = True) -> None:
    """sim.json (this run + the history of all runs) and sim.md (this run's table and the
    speedups of every run). ``append=False`` re-renders the stored run."""
    path = RESULTS / "sim.json"
    history = _history(path)
    if append:
        history.append(_history_entry(meta, rows))
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"meta": meta, "rows": rows, "history": history}, indent=1))
    la0 = " / ".join(f"{v:.2f}" for v in meta["loadavg_start"])
    la1 = " / ".join(f"{v:.2f}" for v in meta["loadavg_end"])
    lines = [
        "# Simulator benchmark (bench_sim.py)", "",
        f"code {meta['code_version']}; production setting: {INTEGRATOR} dt = {DT:g}, a_d = 4, "
        "E = 1.3e4 at D = 40 and 1.8e5 at D = 150 (median central overlap ~5 % of w in grown "
        "colonies); packed scenes are relaxed disks with less overlap. Targets (issue 4) are "
        "per agent per **rhs evaluation** (one force evaluation; an rkc1 step makes "
        "'rhs/step' of them): <= 0.5 us at P = 1, <= 1.5 us at other P, 2 threads >= 1.7x one, "
        "<= 1 kB/agent. 'rhs' = System.rhs as an rkc stage calls it; 'in step' = step time / "
        "rhs evaluations (integrator, spectral bound, events included; blocks compared per "
        "evaluation, us/agent-step = that x the mean rhs/step; every step block starts from "
        "the same state, so both thread counts do the same work, and their final states were "
        f"bit-identical in {sum(r['steps_identical_across_threads'] for r in rows)} of "
        f"{len(rows)} rows). 'machine' = the 1 -> 2 thread "
        "speedup of a pure-arithmetic probe kernel timed right before each rhs block (what "
        "the shared vCPUs gave at that moment; 2.0 on an idle host). CellModeller: 17 ms "
        "wall per cell-generation at N ~ 6e3 (2 cores). "
        f"Fastest of {meta['repeats']} blocks, 1 and 2 threads alternating; load average "
        "(1/5/15 min) "
        f"{la0} at the start, {la1} at the end (2 cores; a load above ~0.2 means other jobs "
        f"shared them: numbers are upper bounds). Wall time {meta['wall_s']:.0f} s. "
        "'step shares': where one more step block's wall time went (step_breakdown: force "
        "evaluations, the serial spectral estimate, the serial events, the rest); 'step "
        "speedup bound': Amdahl's bound on the step speedup from the one-thread rhs share and "
        "the measured rhs speedup (the serial parts as they are).", "",
        "| scene | P | D | E | N | threads | us/agent-rhs | speedup rhs | us/agent-step "
        "| rhs/step | us/agent-rhs in step | speedup step | machine | pairs/agent "
        "| rebuilds/100 steps | median overlap/w | bytes/agent | ms/cell-generation | load "
        "| step shares rhs/spectral/events/other | step speedup bound |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    one = {(r["scene"], r["P"], r["domain"]): r for r in rows if r["threads"] == 1}
    for r in rows:
        base = one.get((r["scene"], r["P"], r["domain"]))
        if "share_rhs" in r:
            sh = "/".join(f"{100 * r[f'share_{k}']:.0f}"
                          for k in ("rhs", "spectral", "events", "other")) + " %"
        else:
            sh = "-"
        if r["threads"] > 1 and base is not None and "share_rhs" in base:
            f = base["share_rhs"]
            bound = f"{1.0 / (1.0 - f + f / r['speedup_rhs']):.2f}"
        else:
            bound = "-"
        lines.append(
            f"| {r['scene']} | {r['P']:g} | {r['domain']:g} | {r['E']:.3g} | {r['N']} | "
            f"{r['threads']} | {r['us_per_agent_rhs']:.2f} | {r['speedup_rhs']:.2f} | "
            f"{r['us_per_agent_step']:.2f} | {r['rhs_per_step']:.1f} | "
            f"{r['us_per_agent_rhs_in_step']:.2f} | {r['speedup_step']:.2f} | "
            f"{r['machine_speedup']:.2f} | "
            f"{r['pairs_per_agent']:.1f} | {r['rebuilds_per_100_steps']:.1f} | "
            f"{r['median_overlap_over_w']:.3f} | {r['bytes_per_agent']:.0f} | "
            f"{r['ms_per_cell_generation']:.1f} | {r['load_1min']:.1f} | {sh} | {bound} |")
    lines += _anatomy_lines(rows)
    lines += _history_lines(history)
    (RESULTS / "sim.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="P = 1 packed scenes and the D = 150 grown file only, fewer blocks")
    ap.add_argument("--domains", type=float, nargs="+", default=[40.0, 150.0])
    ap.add_argument("--P", type=float, nargs="+", default=[1.0, 0.0, 0.5, 1.5, 2.0])
    ap.add_argument("--grown", type=float, nargs="*", default=[40.0, 150.0],
                    help="domains of grown-colony scenes (P = 1; production overlap)")
    ap.add_argument("--prep-threads", type=int, default=None,
                    help="threads for growing/relaxing scenes (default: all; the scenes "
                         "do not depend on it)")
    ap.add_argument("--table-only", action="store_true",
                    help="rewrite sim.md from sim.json (no measurement)")
    ap.add_argument("--merge", type=Path, default=None,
                    help="append the run stored in another sim.json to the history")
    args = ap.parse_args(argv)
    if args.table_only or args.merge:
        src = json.loads((args.merge or RESULTS / "sim.json").read_text())
        write_results(src["meta"], src["rows"], append=args.merge is not None)
        return 0
    wall0 = time.perf_counter()
    uptime0 = os.getloadavg()
    Ps = [1.0] if args.quick else args.P
    repeats = 3 if args.quick else REPEATS
    max_threads = min(2, numba.config.NUMBA_NUM_THREADS)
    threads = sorted({1, max_threads})
    prep_threads = min(args.prep_threads or max_threads, numba.config.NUMBA_NUM_THREADS)
    scenes = [("packed", P, D) for D in args.domains for P in Ps]
    for D in args.grown:
        if D == 150.0 and not GROWN_D150.exists():
            print(f"skipping grown D = 150: {GROWN_D150} not found", flush=True)
            continue
        if args.quick and D != 150.0:
            continue
        scenes.append(("grown", 1.0, D))
    rows = []
    for scene, P, D in scenes:
        params = production_params(P, D)
        numba.set_num_threads(prep_threads)
        t0 = time.perf_counter()
        if scene == "packed":
            run = prepared_run(params, relax_steps=RELAX_STEPS // (2 if args.quick else 1))
        elif D == 150.0:
            run = restored_run(params, GROWN_D150)
        else:
            run = grown_run(params)
        prep = time.perf_counter() - t0
        # whole refresh periods of the rkc spectral bound per block (a fair share of them)
        block_steps = STEP_BLOCK_UNIT * max(1, round(STEP_BLOCK_AGENT_STEPS / run.state.n_alive
                                                     / STEP_BLOCK_UNIT))
        for r in measure(run, threads, repeats, block_steps):
            r.update(scene=scene, P=P, domain=D, E=params.E, prep_s=prep)
            rows.append(r)
            print(json.dumps(r), flush=True)
    meta = {"code_version": code_version(), "machine": platform.processor() or platform.machine(),
            "numba_threads_available": numba.config.NUMBA_NUM_THREADS,
            "threading_layer": numba.threading_layer(),
            "integrator": INTEGRATOR, "dt": DT, "a_d": 4.0, "E_by_domain": E_BY_DOMAIN,
            "cellmodeller_ms_per_cell_generation": CELLMODELLER_MS_PER_CELL_GENERATION,
            "targets": TARGETS, "repeats": repeats,
            "loadavg_start": uptime0, "loadavg_end": os.getloadavg(),
            "wall_s": time.perf_counter() - wall0,
            "note": "shared machine when the load average exceeds 0: figures are upper bounds"}
    write_results(meta, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
