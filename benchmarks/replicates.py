"""Whole cells over seeds: is one cell's bootstrap error its real error? (issue 9)

At D = 150 the two whole cells run so far (previous and current rkc1 default, seed 1) differ
in <s> by 0.09, 3x their bootstrap errors (benchmarks/results/paper_cell.md). Either a default
is biased over times the 0.7-unit windows of work_precision_d150.py cannot see, or the
bootstrap over one cell's frames underestimates the error of a replicate (slow colony-scale
memory). D = 150 cells cost ~36 min each; this script asks the same two questions where whole
cells are cheap (D = 40, E = 1.3e4: ~5 % median overlap, N ~ 950, as bench_sim.py):

- per setting, the scatter of <s> between seeds against the mean bootstrap error of one cell
  (ratio ~ 1: the bootstrap is right; >> 1: it underestimates);
- the difference between the settings' means over seeds, with its standard error from the
  between-seed scatter.

Settings: the package default and the previous default (rkc1 damping 0.05, displacement
guard 0.2 w), set as integrator class attributes for the run. Cells as the workflow runs
them (simulate from one founder, snapshots every 0.5; analyse_trajectory).

Usage: python benchmarks/replicates.py [--seeds 1 2 3 4 5] [--domain 40] [--t-end 30]
Writes benchmarks/results/replicates.md + .json.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from microdomains.analysis import analyse_trajectory
from microdomains.provenance import atomic_path, code_version
from microdomains.sim import Params, simulate
from microdomains.sim.integrators import RKC1

RESULTS = Path(__file__).resolve().parent / "results"
#: label -> (Params overrides, rkc1 class attributes for the run); ({}, {}) = the default.
#: The reference: rkc1 at dt = 1e-4, where h lambda_max ~ 2 at D = 40 (no stiff mode rings).
SETTINGS = {"default": ({}, {}),
            "previous default": ({}, {"damping": 0.05, "displacement_guard_over_w": 0.2}),
            "reference dt=1e-4": ({"dt": 1e-4}, {})}
REFERENCE = "reference dt=1e-4"
OBS = ("mean_size", "aw_mean_size")


@contextlib.contextmanager
def rkc1_attributes(overrides: dict):
    """Set RKC1 class attributes for the duration of the block (restored afterwards)."""
    old = {k: getattr(RKC1, k) for k in overrides}
    for k, v in overrides.items():
        setattr(RKC1, k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            setattr(RKC1, k, v)


def run_cell(seed: int, domain: float, E: float, t_end: float, setting: tuple) -> dict:
    params, overrides = setting
    p = Params(P=1.0, a_d=4.0, domain=domain, E=E, seed=seed, **params)
    w0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        traj = Path(tmp) / "traj.nc"
        with rkc1_attributes(overrides):
            simulate(p, t_end, snapshot_every=0.5, out=traj)
        st = analyse_trajectory(traj).load()
    out = {"seed": seed, "wall_s": time.perf_counter() - w0,
           "n_stationary": int(st["stationary"].sum())}
    for k in OBS:
        out[k] = float(st[k])
        out[f"{k}_se"] = float(st[f"{k}_se"])
    return out


def summarise(rows: list[dict]) -> dict:
    out = {}
    for lab in SETTINGS:
        rs = [r for r in rows if r["setting"] == lab]
        if len(rs) < 2:
            continue
        out[lab] = {"n": len(rs)}
        for k in OBS:
            v = np.array([r[k] for r in rs])
            se = np.array([r[f"{k}_se"] for r in rs])
            out[lab][k] = {"mean": float(v.mean()), "between_seed_sd": float(v.std(ddof=1)),
                           "mean_bootstrap_se": float(se.mean()),
                           "ratio": float(v.std(ddof=1) / se.mean())}
    # differences over common seeds (paired: same founder and growth-rate draws)
    by = {(r["setting"], r["seed"]): r for r in rows}
    base = REFERENCE if REFERENCE in out else "previous default"
    out["differences"] = {}
    for lab in [x for x in SETTINGS if x in out and x != base]:
        seeds = [sd for (lb, sd) in by if lb == lab and (base, sd) in by]
        if len(seeds) < 2:
            continue
        out["differences"][f"{lab} - {base}"] = {"n": len(seeds), **{k: {
            "value": float(np.mean([by[lab, sd][k] - by[base, sd][k] for sd in seeds])),
            "se": float(np.std([by[lab, sd][k] - by[base, sd][k] for sd in seeds], ddof=1)
                        / math.sqrt(len(seeds)))} for k in OBS}}
    return out


def write(data: dict) -> None:
    s = data["summary"]
    L = ["# Whole cells over seeds (replicates.py)", "",
         f"code {data['code_version']}; P = 1, a_d = 4, D = {data['domain']:g}, "
         f"E = {data['E']:g}, t = 0..{data['t_end']:g} from one founder, seeds "
         f"{data['seeds']}; one cell per seed and setting; stationary frames and "
         "moving-block bootstrap as the workflow's analysis. 'ratio' = between-seed standard "
         "deviation / mean bootstrap standard error of one cell (1 if the bootstrap is right).",
         "", "| setting | cells | observable | mean | between-seed sd | mean bootstrap se "
         "| ratio |", "|---|---|---|---|---|---|---|"]
    for lab in SETTINGS:
        if lab not in s:
            continue
        for k in OBS:
            r = s[lab][k]
            L.append(f"| {lab} | {s[lab]['n']} | {k} | {r['mean']:.3f} | "
                     f"{r['between_seed_sd']:.3f} | {r['mean_bootstrap_se']:.3f} | "
                     f"{r['ratio']:.2f} |")
    for name, d in s.get("differences", {}).items():
        L += ["", f"{name}, over {d['n']} common seeds (se from the scatter of the paired "
              "differences): " + ", ".join(f"{k} {d[k]['value']:+.3f} ± {d[k]['se']:.3f}"
                                         for k in OBS)]
    L += ["", "| setting | seed | <s> | se | <s>_A | se | stationary frames | wall s |",
          "|---|---|---|---|---|---|---|---|"]
    for r in data["rows"]:
        L.append(f"| {r['setting']} | {r['seed']} | {r['mean_size']:.3f} | "
                 f"{r['mean_size_se']:.3f} | {r['aw_mean_size']:.2f} | "
                 f"{r['aw_mean_size_se']:.2f} | {r['n_stationary']} | {r['wall_s']:.0f} |")
    for name, text in (("replicates.md", "\n".join(L) + "\n"),
                       ("replicates.json", json.dumps(data, indent=1))):
        with atomic_path(RESULTS / name) as tmp:
            tmp.write_text(text)
    print("\n".join(L))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--domain", type=float, default=40.0)
    ap.add_argument("--E", type=float, default=1.3e4)
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument("--append", action="store_true", help="keep the cells of the json")
    args = ap.parse_args(argv)
    jpath = RESULTS / "replicates.json"
    data = {"code_version": code_version(), "domain": args.domain, "E": args.E,
            "t_end": args.t_end, "seeds": args.seeds, "rows": []}
    if args.append and jpath.exists():
        old = json.loads(jpath.read_text())
        for k in ("domain", "E", "t_end"):
            if old[k] != data[k]:
                raise SystemExit(f"--append: the json has {k}={old[k]}, not {data[k]}")
        data["rows"] = old["rows"]
        data["seeds"] = sorted(set(old["seeds"]) | set(args.seeds))
        data["code_versions"] = sorted(set(old.get("code_versions", [old["code_version"]]))
                                       | {data["code_version"]})
    for seed in args.seeds:
        for lab in args.settings:
            r = run_cell(seed, args.domain, args.E, args.t_end, SETTINGS[lab])
            data["rows"] = [x for x in data["rows"] if (x["setting"], x["seed"]) != (lab, seed)]
            data["rows"].append({"setting": lab, **r})
            print(f"  {lab:17s} seed {seed}: <s> = {r['mean_size']:.3f} +- "
                  f"{r['mean_size_se']:.3f} ({r['wall_s']:.0f} s)", file=sys.stderr, flush=True)
            data["summary"] = summarise(data["rows"])
            write(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
