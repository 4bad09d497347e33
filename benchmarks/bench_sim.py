"""Benchmark of the simulator: microseconds per agent-step on one and two threads.

Scenes: a full disk of diameter D (D = 40: N ~ 1e3; D = 150: N ~ 1e4) packed with 8 x 8 nematic
patches of random orientation (rows of agents of random length L_d/2..L_d, 3 % side
overlap), agents overlapping by more than 0.1 w removed, then relaxed for a few hundred
steps at the production stiffness and step. The timed steps include everything a production
step does (neighbour checks/rebuilds, forces, Euler update, growth, divisions, removals).

A second scene, ``grown``: the production protocol (one founder grown until the disk is
full, P = 1), with the realistic growth pressure and overlap.

Reported per (P, D, threads): N, us/agent-step, the force evaluation alone, candidate pairs
per agent, rebuilds per 100 steps, median overlap / w, memory per agent, and the wall time
per cell-generation (us/agent-step x ln 2 / dt), the unit of the CellModeller reference
(~17 ms per cell-generation at N ~ 6e3 on 2 cores).

Timing: the fastest of 4 blocks of steps (and of the force evaluations), since the 2 cores
are shared with other jobs.

Usage: python benchmarks/bench_sim.py [--quick] ; writes benchmarks/results/sim.md + sim.json
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numba
import numpy as np

from microdomains.provenance import code_version
from microdomains.sim import Params
from microdomains.sim.run import _Run
from microdomains.sim.state import State

RESULTS = Path(__file__).resolve().parent / "results"
CELLMODELLER_MS_PER_CELL_GENERATION = 17.0  # issue 4: N ~ 6e3, 2 cores
#: timing blocks per measurement; the fastest counts
REPEATS = 4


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


def prepared_run(params: Params, seed: int = 0, relax_steps: int = 300) -> _Run:
    st = packed_disk(params, seed)
    skin = 0.4 * params.width
    run = _Run.from_state(params, st, skin)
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
    run = _Run(params, 0.4 * params.width)
    run.found()
    run.system.refresh()
    n_full = math.pi * params.domain**2 / 4 / 1.5
    run.advance(0.0, math.log(n_full) + 1.0)
    return run


def measure(run: _Run, steps: int, repeats: int = REPEATS) -> dict:
    """Time ``steps`` production steps in ``repeats`` blocks; the fastest block counts (the
    machine is shared: slower blocks measure the other jobs)."""
    s = run.state
    builds0 = run.system.nlist.n_builds
    block = max(1, steps // repeats)
    best = np.inf
    for _ in range(repeats):
        n0 = s.n_alive
        t0 = time.perf_counter()
        t = run.advance(run.state.t, 1e9, max_steps=block)
        el = time.perf_counter() - t0
        best = min(best, el / block / (0.5 * (n0 + s.n_alive)))
    builds = run.system.nlist.n_builds - builds0
    n_mean = s.n_alive
    # force evaluation alone
    run.system.prepare()
    el_f = np.inf
    for _ in range(max(3, block // 5)):
        t1 = time.perf_counter()
        _, _, _, ov = run.system.rhs()
        el_f = min(el_f, time.perf_counter() - t1)
    ov = ov[s.alive == 1]
    nl = run.system.nlist
    work = sum(a.nbytes for a in run.system._work.values() if isinstance(a, np.ndarray))
    mem = (s.nbytes() + nl.nbytes() + work) / s.n_alive
    us = best * 1e6
    return {
        "N": int(round(n_mean)),
        "us_per_agent_step": us,
        "us_per_agent_force": el_f / s.n_alive * 1e6,
        "pairs_per_agent": len(nl.nbr) / max(1, s.n_alive),
        "rebuilds_per_100_steps": 100.0 * builds / (block * repeats),
        "median_overlap_over_w": float(np.median(ov[ov > 0])) / run.params.width,
        "bytes_per_agent": mem,
        "ms_per_cell_generation": us * 1e-3 * math.log(2.0) / run.params.dt,
        "t": t,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="P = 1 only, fewer steps")
    ap.add_argument("--domains", type=float, nargs="+", default=[40.0, 150.0])
    ap.add_argument("--P", type=float, nargs="+", default=[1.0, 0.0, 0.5, 1.5, 2.0])
    ap.add_argument("--steps", type=int, default=None, help="timed steps (default by N)")
    ap.add_argument("--grown", type=float, nargs="*", default=[40.0],
                    help="domains of grown-colony scenes (P = 1; realistic overlap)")
    args = ap.parse_args(argv)
    Ps = [1.0] if args.quick else args.P
    max_threads = min(2, numba.config.NUMBA_NUM_THREADS)
    rows = []
    for D in args.domains:
        for P in Ps:
            params = Params(P=P, a_d=4.0, domain=D, seed=1)
            numba.set_num_threads(max_threads)
            run = prepared_run(params, relax_steps=100 if args.quick else 300)
            steps = args.steps or (100 if D > 100 else 600)
            if args.quick:
                steps //= 2
            for threads in sorted({1, max_threads}):
                numba.set_num_threads(threads)
                run.advance(run.state.t, 1e9, max_steps=10)  # warm
                r = measure(run, steps)
                r.update(P=P, domain=D, threads=threads, steps=steps)
                rows.append(r)
                print(json.dumps(r), flush=True)
    for D in ([] if args.quick else args.grown):
        params = Params(P=1.0, a_d=4.0, domain=D, seed=1)
        numba.set_num_threads(max_threads)
        run = grown_run(params)
        for threads in sorted({1, max_threads}):
            numba.set_num_threads(threads)
            r = measure(run, 600)
            r.update(P=1.0, domain=D, threads=threads, steps=600, scene="grown")
            rows.append(r)
            print(json.dumps(r), flush=True)
    for r in rows:
        r.setdefault("scene", "packed")
        one = [q for q in rows if q["P"] == r["P"] and q["domain"] == r["domain"]
               and q["threads"] == 1 and q["scene"] == r["scene"]]
        r["speedup_vs_1_thread"] = one[0]["us_per_agent_step"] / r["us_per_agent_step"]
    RESULTS.mkdir(parents=True, exist_ok=True)
    meta = {"code_version": code_version(), "machine": platform.processor() or platform.machine(),
            "numba_threads_available": numba.config.NUMBA_NUM_THREADS,
            "integrator": "euler", "dt": 1e-4, "E": 1e4, "a_d": 4.0,
            "cellmodeller_ms_per_cell_generation": CELLMODELLER_MS_PER_CELL_GENERATION,
            "targets": {"us_per_agent_step_P1": 0.5, "us_per_agent_step_other_P": 1.5,
                        "two_thread_speedup": 1.7, "bytes_per_agent": 1000},
            "note": "shared machine (2 cores, other jobs running): figures are upper bounds"}
    (RESULTS / "sim.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [
        "# Simulator benchmark (bench_sim.py)", "",
        f"code {meta['code_version']}, Euler dt = 1e-4, E = 1e4, a_d = 4; packed full disks. "
        "CellModeller reference: 17 ms wall per cell-generation at N ~ 6e3 (2 cores). "
        "Targets: <= 0.5 us/agent-step/core at P = 1, <= 1.5 other P, 2 threads >= 1.7x, "
        "<= 1 kB/agent. Shared machine: numbers are upper bounds.", "",
        "| scene | P | D | N | threads | us/agent-step | force only | speedup | pairs/agent "
        "| rebuilds/100 steps | median overlap/w | bytes/agent | ms/cell-generation |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['P']:g} | {r['domain']:g} | {r['N']} | {r['threads']} | "
            f"{r['us_per_agent_step']:.2f} | {r['us_per_agent_force']:.2f} | "
            f"{r['speedup_vs_1_thread']:.2f} | {r['pairs_per_agent']:.1f} | "
            f"{r['rebuilds_per_100_steps']:.1f} | {r['median_overlap_over_w']:.3f} | "
            f"{r['bytes_per_agent']:.0f} | {r['ms_per_cell_generation']:.1f} |")
    (RESULTS / "sim.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
