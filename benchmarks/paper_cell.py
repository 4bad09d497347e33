"""One whole paper cell at D = 150 (issue 9): its wall time and its statistical uncertainty.

The work-precision study at D = 150 (work_precision_d150.py) measures the integrator error on
short windows and *estimates* a paper cell's uncertainty from the window noise. This script
runs (or reuses) one real cell exactly as the workflow does -- ``python -m microdomains
simulate --config config/paper.yaml`` (P = 1, a_d = 4, D = 150, t = 0 .. 30 from one founder,
snapshots every 0.5) and ``python -m microdomains analyse`` (stationary frames from
t_fill + 1, moving-block bootstrap over frames) -- and reports:

- the wall time of the whole cell (recorded by the simulator in the trajectory, ``wall_time_s``),
  against the issue's target of 10 minutes on 2 cores;
- <s>, <s>_A and the tail weight with their bootstrap standard errors over the stationary
  frames (autocorrelation included through the block length), the uncertainty of one
  replicate; a paper cell pools PAPER_REPLICATES replicates, so se_cell = se / sqrt(3);
- the criterion of issue 9: the integrator error of the default (rkc1, dt = 1e-3, from
  work_precision_d150.json) against se_cell / 5, and the window-noise estimate of se_cell
  that the study had to use before a cell existed.

Usage: python benchmarks/paper_cell.py [--seed 1] [--threads 2] [--traj FILE]
(the trajectory lives in benchmarks/results/paper_cell/, not committed, and is reused when it
exists; a new one takes ~35-45 minutes of both cores).
Writes benchmarks/results/paper_cell.md + .json.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent))
from work_precision_d150 import (  # noqa: E402
    DEFAULT_SETTING,
    PAPER_REPLICATES,
    dt_fit,
    paper_cell_uncertainty,
    summarise,
)

from microdomains.provenance import atomic_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
CONFIG = ROOT / "config" / "paper.yaml"
CELL = {"P": 1.0, "a_d": 4.0, "domain": 150.0, "t_end": 30.0}
#: the issue's target for a whole D = 150 cell on 2 cores (minutes)
TARGET_MINUTES = 10.0


def cell_dir(seed: int) -> Path:
    return RESULTS / "paper_cell" / f"P1_ad4_D150_seed{seed}"


def run_cell(traj: Path, seed: int, threads: int) -> None:
    traj.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "microdomains", "simulate", "--config", str(CONFIG),
           "--P", "1", "--a-d", "4", "--domain", "150", "--seed", str(seed),
           "--t-end", str(CELL["t_end"]), "--threads", str(threads), "--out", str(traj),
           "--progress"]
    subprocess.run(cmd, check=True)


def check_cell(attrs: dict, seed: int) -> None:
    for key, value in CELL.items():
        if not math.isclose(float(attrs[key]), value):
            raise SystemExit(f"the trajectory has {key}={attrs[key]}, expected {value}: "
                             "remove it or pass --traj")
    if int(attrs["seed"]) != seed:
        raise SystemExit(f"the trajectory has seed {attrs['seed']}, expected {seed}")


_SUMMARY_KEYS = ("code_version", "threads", "wall_time_s", "rhs_calls", "integrator_steps",
                 "integrator_rejected_steps")


def _summary(result: dict) -> dict:
    """The part of a cell's result kept in the history of later runs."""
    return {k: result[k] for k in _SUMMARY_KEYS}


def _history(path: Path) -> list[dict]:
    """Earlier cells: the history stored in ``path`` plus the cell it records."""
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    return list(old.get("history", [])) + [_summary(old)]


def wp_default_dt() -> float:
    """The default setting's step (the label's dt)."""
    from microdomains.workprecision import setting_dt

    return setting_dt(DEFAULT_SETTING)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--traj", type=Path, default=None,
                    help="an existing trajectory of this cell (default: the script's own)")
    args = ap.parse_args(argv)
    traj = args.traj or cell_dir(args.seed) / "traj.nc"
    if not traj.exists():
        run_cell(traj, args.seed, args.threads)
    with xr.open_dataset(traj) as ds:
        tattrs = dict(ds.attrs)
    check_cell(tattrs, args.seed)
    stats = traj.with_name("stats.nc")
    subprocess.run([sys.executable, "-m", "microdomains", "analyse", "--config", str(CONFIG),
                    "--out", str(stats), "--quiet", str(traj)], check=True)
    with xr.open_dataset(stats) as st:
        sattrs = dict(st.attrs)
        obs = {k: (float(st[k]), float(st[f"{k}_se"]))
               for k in ("mean_size", "aw_mean_size", "tail_weight")}
        n_stationary = int(st["stationary"].sum())
    wp = json.loads((RESULTS / "work_precision_d150.json").read_text())
    fit = dt_fit(wp)
    est = paper_cell_uncertainty(fit, wp["window"])
    row = next(r for r in summarise(wp) if r["setting"] == DEFAULT_SETTING)
    wall = float(tattrs["wall_time_s"])
    se_rep = {k: v[1] for k, v in obs.items()}
    se_cell = {k: v / math.sqrt(PAPER_REPLICATES) for k, v in se_rep.items()}
    crit = {"mean": ("mean_size", row["err_mean"], row["se_mean"]),
            "amean": ("aw_mean_size", row["err_amean"], row["se_amean"])}
    out = {"cell": CELL | {"seed": args.seed}, "threads": int(tattrs["threads"]),
           "wall_time_s": wall, "target_minutes": TARGET_MINUTES,
           "code_version": tattrs["code_version"], "rhs_calls": int(tattrs["rhs_calls"]),
           "integrator_steps": float(tattrs["integrator_steps"]),
           "integrator_rejected_steps": float(tattrs["integrator_rejected_steps"]),
           "n_plateau": float(sattrs["n_plateau"]), "t_stationary": float(sattrs["t_stationary"]),
           "n_stationary_frames": n_stationary,
           "bootstrap_block": int(sattrs["bootstrap_block"]),
           "observables": {k: {"value": v, "se_replicate": s, "se_cell": se_cell[k]}
                           for k, (v, s) in obs.items()},
           "se_cell_estimate_from_windows": {"mean_size": est["mean"],
                                             "aw_mean_size": est["amean"]},
           "default_error": {k: {"err": e, "err_se": s, "se_cell_over_5": se_cell[o] / 5}
                             for k, (o, e, s) in crit.items()}}
    # the floor of any first-order stabilized explicit method at this step: a Chebyshev
    # polynomial of degree s is stable on [-beta, 0] with beta <= 2 s^2, so a step of dt
    # needs s >= sqrt(dt lambda_max / 2) force evaluations, i.e. sqrt(lambda_max / (2 dt))
    # per time unit; at the default's cost per evaluation the cell takes its wall time times
    # floor / (the default's evaluations per time unit), both at the full disk's lambda_max
    lam = float(wp["euler"][0]["lambda_max"])
    dt = float(wp_default_dt())
    floor_per_time = math.sqrt(lam / (2.0 * dt))
    floor_min = wall / 60.0 * floor_per_time / row["rhs_per_time"]
    out["explicit_floor"] = {
        "lambda_max": lam, "dt": dt, "rhs_per_time_floor": floor_per_time,
        "rhs_per_time_default": row["rhs_per_time"], "cell_minutes_floor": floor_min,
        # the floor falls like dt^(-1/2): the step at which it would reach the target
        "dt_for_target": dt * (floor_min / TARGET_MINUTES) ** 2}
    # a rerun on the same trajectory (re-analysed, not re-simulated) is not a new cell
    out["history"] = [h for h in _history(RESULTS / "paper_cell.json") if h != _summary(out)]
    with atomic_path(RESULTS / "paper_cell.json") as tmp:
        tmp.write_text(json.dumps(out, indent=1))
    L = ["# One whole paper cell at D = 150 (paper_cell.py)", "",
         f"code {out['code_version']}; P = 1, a_d = 4, D = 150, seed {args.seed}, t = 0..30 "
         f"from one founder with config/paper.yaml (rkc1 dt = 1e-3, E = 1.8e5), "
         f"{out['threads']} threads; stationary from t = {out['t_stationary']:.2f} "
         f"({n_stationary} frames, N ~ {out['n_plateau']:.0f}); moving-block bootstrap over "
         f"frames (block {out['bootstrap_block']} frames). A paper cell pools "
         f"{PAPER_REPLICATES} replicates: se_cell = se / sqrt({PAPER_REPLICATES}).", "",
         f"- wall time of the whole cell: {wall / 60:.1f} min on {out['threads']} threads "
         f"(target <= {TARGET_MINUTES:g} min: {wall / 60 / TARGET_MINUTES:.1f}x over); "
         f"{out['rhs_calls']} force evaluations, {out['integrator_steps']:.0f} steps, "
         f"{out['integrator_rejected_steps']:.0f} rejected", "",
         "| observable | value | se (one replicate) | se_cell | se_cell / 5 "
         "| se_cell estimated from the windows |", "|---|---|---|---|---|---|"]
    for k, (v, s) in obs.items():
        e = out["se_cell_estimate_from_windows"].get(k)
        L.append(f"| {k} | {v:.4g} | {s:.3g} | {se_cell[k]:.3g} | {se_cell[k] / 5:.3g} | "
                 f"{'-' if e is None else f'{e:.3g}'} |")
    L += ["", f"Criterion of issue 9 for the default ({DEFAULT_SETTING}, error from "
          "work_precision_d150.md):", ""]
    for o, e, s in crit.values():
        ok = abs(e) + 2 * s < se_cell[o] / 5
        L.append(f"- {o}: err = {e:+.3g} +- {s:.2g} against se_cell / 5 = {se_cell[o] / 5:.3g}: "
                 + ("met (|err| + 2 se below)" if ok else "not resolved (|err| + 2 se above)"))
    fl = out["explicit_floor"]
    L += ["", f"Floor of any first-order stabilized explicit method (beta(s) <= 2 s^2) at dt = "
          f"{fl['dt']:g} and the full disk's lambda_max = {fl['lambda_max']:.3g} "
          "(work_precision_d150.json): >= sqrt(lambda_max / (2 dt)) = "
          f"{fl['rhs_per_time_floor']:.0f} force evaluations per time unit, against the "
          f"default's {fl['rhs_per_time_default']:.0f} (its windows: damping, margin, "
          f"rejections). At the default's cost per evaluation the cell would take >= "
          f"{fl['cell_minutes_floor']:.1f} min (target {TARGET_MINUTES:g}); the floor reaches "
          f"the target only at dt >= {fl['dt_for_target']:.2g}, where dt = 2e-3 is already "
          "biased (work_precision_d150.md), or with a force evaluation "
          f"{fl['cell_minutes_floor'] / TARGET_MINUTES:.1f}x faster."]
    L += ["", "Every cell so far (the same cell and config; wall times depend on the host, which "
          "changed between sessions):", "",
          "| code | threads | wall min | force evaluations | steps | rejected |",
          "|---|---|---|---|---|---|"]
    for h in out["history"] + [_summary(out)]:
        L.append(f"| {h['code_version']} | {h['threads']} | {h['wall_time_s'] / 60:.1f} | "
                 f"{h['rhs_calls']} | {h['integrator_steps']:.0f} | "
                 f"{h['integrator_rejected_steps']:.0f} |")
    with atomic_path(RESULTS / "paper_cell.md") as tmp:
        tmp.write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
