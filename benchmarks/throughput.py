"""Throughput of the paper grid on two cores: one cell on two threads, or two cells on one
thread each (issue 4: the 2-thread speedup of one cell is below 1.7x; the grid has hundreds
of independent cells, so cells in parallel may be the better use of the cores).

Measured: production rkc1 steps (dt = 1e-3) from the grown D = 150 scene of bench_sim.py
(P = 1, E = 1.8e5, N ~ 13 000), in --rounds rounds of three layouts in turn:
- ``1x1``: one process, one thread;
- ``1x2``: one process, two threads;
- ``2x1``: two processes at once, one thread each (the layout of ``snakemake --cores 2`` with
  ``simulation.threads: 1``).
Each process advances its own copy of the scene by --steps steps after a warm-up; the figure of
merit is agent-rhs evaluations per second summed over the processes (the rkc1 stage count
follows the state, so work is counted in rhs evaluations, not steps). Reported: the best round
and the median round per layout, and the ratios to ``1x1``.

Usage: python benchmarks/throughput.py [--rounds 3] [--steps 15]
Writes benchmarks/results/throughput.md + .json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
HERE = Path(__file__).resolve().parent
LAYOUTS = {"1x1": (1, 1), "1x2": (1, 2), "2x1": (2, 1)}

WORKER = r"""
import json, sys, time
sys.path.insert(0, {here!r})
import numba
from bench_sim import GROWN_D150, production_params, restored_run
numba.set_num_threads({threads})
run = restored_run(production_params(1.0, 150.0), GROWN_D150)
s = run.state
run.advance(s.t, 1e9, max_steps=3)  # compile, caches
sys.stdout.write("ready\n"); sys.stdout.flush()
sys.stdin.readline()  # start together
e0, n0 = run.integrator.stats()["rhs_evals"], s.n_alive
t0 = time.perf_counter()
run.advance(s.t, 1e9, max_steps={steps})
wall = time.perf_counter() - t0
evals = run.integrator.stats()["rhs_evals"] - e0
print(json.dumps({{"wall": wall, "evals": evals, "agents": 0.5 * (n0 + s.n_alive)}}))
"""


def layout_round(procs: int, threads: int, steps: int) -> dict:
    """Start ``procs`` workers, release them together, return agent-rhs per second."""
    code = WORKER.format(here=str(HERE), threads=threads, steps=steps)
    env = dict(os.environ, NUMBA_NUM_THREADS=str(max(threads, 1)))
    ps = [subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True, env=env) for _ in range(procs)]
    for p in ps:
        line = p.stdout.readline()
        if line.strip() != "ready":
            raise RuntimeError(f"worker failed to start: {line!r}")
    for p in ps:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = []
    for p in ps:
        stdout, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"worker exited with {p.returncode}")
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    rate = sum(o["evals"] * o["agents"] / o["wall"] for o in out)
    return {"agent_rhs_per_s": rate, "walls": [o["wall"] for o in out],
            "evals": [o["evals"] for o in out]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=15)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from bench_sim import GROWN_D150

    from microdomains.provenance import code_version

    if not GROWN_D150.exists():
        raise SystemExit(f"{GROWN_D150} is missing: grow it with `python benchmarks/"
                         "calibrate_E.py --domain 150 --E 1.8e5 --integrator rkc1 --dt 1e-3 "
                         "--seed 1 --save-scene`")
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    rates = {k: [] for k in LAYOUTS}
    for r in range(args.rounds):
        for name, (procs, threads) in LAYOUTS.items():
            res = layout_round(procs, threads, args.steps)
            rates[name].append(res["agent_rhs_per_s"])
            print(f"round {r + 1}/{args.rounds} {name}: {res['agent_rhs_per_s']:.3g} "
                  f"agent-rhs/s (walls {', '.join(f'{w:.1f}' for w in res['walls'])} s)",
                  file=sys.stderr, flush=True)
    rows = []
    for name in LAYOUTS:
        best, med = max(rates[name]), float(np.median(rates[name]))
        rows.append({"layout": name, "best": best, "median": med,
                     "best_over_1x1": best / max(rates["1x1"]),
                     "median_over_1x1": med / float(np.median(rates["1x1"])),
                     "rounds": rates[name]})
    meta = {"code_version": code_version(), "steps": args.steps, "rounds": args.rounds,
            "scene": GROWN_D150.name, "loadavg_start": load0, "loadavg_end": os.getloadavg(),
            "wall_s": time.perf_counter() - t0}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "throughput.json").write_text(json.dumps({"meta": meta, "rows": rows},
                                                        indent=1))
    lines = ["# Throughput on two cores: one cell on 2 threads or two cells at once "
             "(throughput.py)", "",
             f"code {meta['code_version']}; grown D = 150 scene (P = 1, E = 1.8e5, N ~ 13 000), "
             f"rkc1 dt = 1e-3, {args.steps} production steps per process after a warm-up, "
             f"{args.rounds} rounds of the three layouts in turn; throughput = agent-rhs "
             "evaluations per second summed over the processes. Wall time "
             f"{meta['wall_s']:.0f} s.", "",
             "| layout (processes x threads) | best (agent-rhs/s) | median | best / 1x1 "
             "| median / 1x1 |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['layout']} | {r['best']:.3g} | {r['median']:.3g} | "
                     f"{r['best_over_1x1']:.2f} | {r['median_over_1x1']:.2f} |")
    (RESULTS / "throughput.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
