"""Neighbour-list skin against cost, on the production step (rkc1) at D = 150.

A Verlet list is rebuilt when some agent has moved (or grown) by more than half the skin since
the last build. At D = 150 the rim moves outward at ~ D/4 = 37 length units per time unit, and
the Chebyshev stages of rkc1 overshoot, so a small skin rebuilds every step or two; a large skin
makes every force evaluation scan more candidate pairs. Measured here per skin / w: wall time
per time unit, rebuilds per time unit and candidate pairs per agent, from the D = 150 scene of
calibrate_E.py (seed 1), over ``--span`` time units after a warm-up, 2 threads.

Usage: python benchmarks/skin.py [--skins 0.4 0.8 1.2 1.6] [--span 0.05]
Writes benchmarks/results/skin.md + .json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numba

from microdomains.provenance import atomic_path, code_version
from microdomains.sim import Params
from microdomains.sim.run import _Run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from work_precision_d150 import E_DEFAULT, copy_state, load_scene  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def measure(scene, skin_over_w: float, span: float, dt: float) -> dict:
    p = Params(P=1.0, a_d=4.0, domain=150.0, E=E_DEFAULT, seed=1001, integrator="rkc1", dt=dt)
    run = _Run.from_state(p, copy_state(scene), skin_over_w * p.width)
    t = run.advance(scene.t, scene.t + 0.01)  # warm-up (compilation, first build)
    b0 = run.system.nlist.n_builds
    ev0 = run.integrator.stats()["rhs_evals"]
    w0 = time.perf_counter()
    run.advance(t, t + span)
    wall = time.perf_counter() - w0
    i, _ = run.system.nlist.pairs()
    return {"skin_over_w": skin_over_w, "dt": dt, "span": span, "wall_per_time": wall / span,
            "builds_per_time": (run.system.nlist.n_builds - b0) / span,
            "rhs_per_time": (run.integrator.stats()["rhs_evals"] - ev0) / span,
            "pairs_per_agent": len(i) / max(run.state.n_alive, 1), "N": int(run.state.n_alive),
            "load": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skins", type=float, nargs="+", default=[0.4, 0.8, 1.2, 1.6])
    ap.add_argument("--span", type=float, default=0.05)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    scene = load_scene(1.0, 150.0, E_DEFAULT, 1)
    rows = []
    for s in args.skins:
        rows.append(measure(scene, s, args.span, args.dt))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    data = {"code_version": code_version(), "threads": args.threads, "rows": rows}
    (RESULTS / "skin.json").write_text(json.dumps(data, indent=1))
    base = rows[0]["wall_per_time"]
    lines = ["# Neighbour-list skin (skin.py)", "",
             f"code {data['code_version']}, {args.threads} threads, D = 150 scene (P = 1, a_d = 4, "
             f"E = {E_DEFAULT:g}, N ~ {rows[0]['N']}), rkc1 dt = {args.dt:g}, {args.span:g} time "
             "units per row after a 0.01 warm-up; load = 1-min load average at the end.", "",
             "| skin / w | wall s / time unit | relative | rebuilds / time unit | rhs / time unit "
             "| candidate pairs / agent | load |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['skin_over_w']:g} | {r['wall_per_time']:.1f} | "
                     f"{r['wall_per_time'] / base:.2f} | {r['builds_per_time']:.0f} | "
                     f"{r['rhs_per_time']:.0f} | {r['pairs_per_agent']:.1f} | {r['load']:.1f} |")
    with atomic_path(RESULTS / "skin.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
