"""Stiffness study (issue 9): observables and cost against the contact stiffness E.

Protocol (everything measured by this script):
- scenes: the full D = 40 disks of work_precision.py (P = 1, a_d = 4, grown at E = 1e4 to
  t = 8.2; results/wp_scenes/), seeds --seeds;
- per E: switch the scene to E, relax --relax time units (growth on), then measure
  --window time units with snapshots every 0.25: median overlap / w of the overlapping pairs
  with both centres in r < D/6 (as calibrate_E.py), mean cluster size <s>, area-weighted
  mean <s>_A (tolerance 0.05 rad);
- "converged step": rkc1 with dt = 3e-4 (default; in the work-precision study at E = 1e4 its
  observables agree with the dt -> 0 reference: <s> -0.002 +- 0.08, and its 0.05-horizon
  trajectory error is 7.7e-4 w median; its stages follow the stiffness), or with
  ``--integrator euler`` Euler at dt(E) = 2.5e-5 (1e4 / E)^(2/3) (the finest Euler step of
  that study scaled with the stiffness k ~ E delta^(1/2) ~ E^(2/3));
- cost: wall time per time unit of that Euler run and of rkc1 with dt = 1e-3 on the same
  scene (--cost-window time units), and the D = 150 scene (--d150) at E = 1e4 and the
  extrapolated calibration E = 1.4e5 (0.005 time units each, from the scene as stored, i.e.
  not relaxed at 1.4e5; Euler near its stability limit vs rkc1/rkc2 at dt = 1e-3).

Usage: python benchmarks/stiffness.py [--E 5.1e4 1.28e4 4.5e3 1.6e3] [--seeds 1 2 3]
Writes results/stiffness.md + .json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from calibrate_E import central_overlaps  # noqa: E402
from work_precision import SKIN_OVER_W, copy_state, grow_scene, observe  # noqa: E402

from microdomains.provenance import code_version  # noqa: E402
from microdomains.sim import Params  # noqa: E402
from microdomains.sim.run import _Run  # noqa: E402
from microdomains.stats import area_weighted_mean_size  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def euler_dt(E: float) -> float:
    return 2.5e-5 * (1e4 / E) ** (2.0 / 3.0)


def measure(P, D, seed, scene, E, name, dt, relax, window, every=0.25):
    p = Params(P=P, a_d=4.0, domain=D, E=E, seed=seed + 3000, integrator=name, dt=dt)
    run = _Run.from_state(p, copy_state(scene), SKIN_OVER_W * p.width)
    t = run.advance(scene.t, scene.t + relax)
    w0 = time.perf_counter()
    t_end = t + window
    ovs, sizes = [], []
    while t < t_end - 1e-9:
        t = run.advance(t, min(t + every, t_end))
        s = run.state
        run.system.refresh()
        _, _, _, ov = run.system.rhs()
        pair, _ = central_overlaps(P, p.width, s.x, s.y, s.theta, s.length, ov.copy(), D)
        ovs.append(pair)
        sizes.append(observe(P, p.width, s))
    wall = (time.perf_counter() - w0) / window
    sz = np.concatenate(sizes)
    st = run.integrator.stats()
    return {"median_overlap_over_w": float(np.median(np.concatenate(ovs))) / p.width,
            "mean": float(sz.mean()), "amean": area_weighted_mean_size(sz),
            "wall_per_time": wall, "max_step_rotation": st["max_step_rotation"],
            "large_rotation_steps": st["large_rotation_steps"], "steps": st["steps"]}


def cost(P, D, seed, scene, E, name, dt, horizon):
    p = Params(P=P, a_d=4.0, domain=D, E=E, seed=seed + 4000, integrator=name, dt=dt)
    run = _Run.from_state(p, copy_state(scene), SKIN_OVER_W * p.width)
    w0 = time.perf_counter()
    run.advance(scene.t, scene.t + horizon)
    st = run.integrator.stats()
    return {"wall_per_time": (time.perf_counter() - w0) / horizon, "steps": st["steps"],
            "rhs_evals": st["rhs_evals"], "stages_max": st.get("stages_max", 1.0),
            "max_step_rotation": st["max_step_rotation"], "N": int(run.state.n_alive)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--E", type=float, nargs="+", default=[5.1e4, 1.28e4, 4.5e3, 1.6e3])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--relax", type=float, default=0.5)
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--cost-window", type=float, default=0.1)
    ap.add_argument("--integrator", default="rkc1", choices=["rkc1", "euler"])
    ap.add_argument("--dt", type=float, default=3e-4, help="step of rkc1 (euler: scaled)")
    ap.add_argument("--d150", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    jpath = RESULTS / "stiffness.json"
    if args.table_only:
        write_table(json.loads(jpath.read_text()))
        return 0
    if args.threads:
        numba.set_num_threads(args.threads)
    data = {"code_version": code_version(), "threads": numba.get_num_threads(),
            "args": vars(args), "runs": [], "cost": []}
    t0 = time.perf_counter()
    for E in args.E:
        for seed in args.seeds:
            scene, _ = grow_scene(1.0, 40.0, seed, 1e4, 1e-4, 8.2)
            dt = euler_dt(E) if args.integrator == "euler" else args.dt
            r = measure(1.0, 40.0, seed, scene, E, args.integrator, dt, args.relax,
                        args.window)
            r.update(E=E, seed=seed, dt=dt, D=40.0, integrator=args.integrator)
            data["runs"].append(r)
            c = cost(1.0, 40.0, seed, scene, E, "rkc1", 1e-3, args.cost_window)
            c.update(E=E, seed=seed, D=40.0, setting="rkc1 dt=1e-3")
            data["cost"].append(c)
            print(f"E={E:g} seed={seed}: ov={r['median_overlap_over_w']:.4f} "
                  f"<s>={r['mean']:.3f} <s>_A={r['amean']:.2f} euler {r['wall_per_time']:.1f}"
                  f" s/t, rkc1 {c['wall_per_time']:.1f} s/t (s<={c['stages_max']:.0f}) "
                  f"[{time.perf_counter() - t0:.0f} s]", file=sys.stderr, flush=True)
            jpath.write_text(json.dumps(data, indent=1))
    if args.d150:
        scene, _ = grow_scene(1.0, 150.0, 1, 1e3, 3e-4, 10.5, relax=0.1)
        # Euler at about its stability limit (block-Gershgorin bound of the scene: 2/rho =
        # 6e-6 at E = 1e4, 4.3e-7 at 1.4e5; the bound is ~2.7x pessimistic at D = 40)
        for E, dt_e in ((1e4, 1e-5), (1.4e5, 1e-6)):
            for name, dt in (("euler", dt_e), ("rkc1", 1e-3), ("rkc2", 1e-3)):
                c = cost(1.0, 150.0, 1, scene, E, name, dt, 0.005)
                c.update(E=E, seed=1, D=150.0, setting=f"{name} dt={dt:g}")
                data["cost"].append(c)
                print(f"D=150 E={E:g} {name} {dt:g}: {c['wall_per_time']:.0f} s/t, "
                      f"stages {c['stages_max']:.0f}, rot {c['max_step_rotation']:.3f}",
                      file=sys.stderr, flush=True)
                jpath.write_text(json.dumps(data, indent=1))
    data["total_wall_s"] = time.perf_counter() - t0
    jpath.write_text(json.dumps(data, indent=1))
    write_table(data)
    return 0


def write_table(data):
    lines = ["# Stiffness study (stiffness.py)", "",
             f"code {data['code_version']}, threads {data['threads']}. P = 1, a_d = 4, D = 40 "
             f"scenes (seeds {data['args']['seeds']}) switched to E, relaxed "
             f"{data['args']['relax']}, measured over {data['args']['window']} time units "
             f"(snapshots every 0.25) with {data['args'].get('integrator', 'euler')} "
             "(dt column; euler: 2.5e-5 (1e4/E)^(2/3)). Mean +- "
             "standard error over seeds. Cost of rkc1 dt = 1e-3 over "
             f"{data['args']['cost_window']} time units.", "",
             "| E | median central overlap / w | <s> | <s>_A | dt | s / time unit "
             "| rkc1 s / time unit | rkc1 stages max |", "|---|---|---|---|---|---|---|---|"]
    Es = sorted({r["E"] for r in data["runs"]}, reverse=True)
    for E in Es:
        rs = [r for r in data["runs"] if r["E"] == E]
        cs = [c for c in data["cost"] if c["E"] == E and c["D"] == 40.0]
        n = len(rs)

        def ms(k, rs=rs, n=n):
            v = np.array([r[k] for r in rs])
            se = v.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
            return f"{v.mean():.3f} ± {se:.3f}"

        lines.append(f"| {E:g} | {ms('median_overlap_over_w')} | {ms('mean')} | {ms('amean')} "
                     f"| {rs[0]['dt']:.2g} | {np.mean([r['wall_per_time'] for r in rs]):.1f} "
                     f"| {np.mean([c['wall_per_time'] for c in cs]):.1f} | "
                     f"{max(c['stages_max'] for c in cs):.0f} |")
    big = [c for c in data["cost"] if c["D"] == 150.0]
    if big:
        lines += ["", "D = 150 scene (grown at E = 1e3, relaxed 0.1 at E = 1e4), 0.005 time "
                  "units per setting:", "",
                  "| E | setting | N | s / time unit | steps | rhs evals | stages max "
                  "| max rot / step |", "|---|---|---|---|---|---|---|---|"]
        for c in big:
            lines.append(f"| {c['E']:g} | {c['setting']} | {c['N']} | {c['wall_per_time']:.0f}"
                         f" | {c['steps']:.0f} | {c['rhs_evals']:.0f} | {c['stages_max']:.0f} "
                         f"| {c['max_step_rotation']:.3f} |")
    if "total_wall_s" in data:
        lines += ["", f"Total wall time: {data['total_wall_s']:.0f} s."]
    (RESULTS / "stiffness.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    raise SystemExit(main())
