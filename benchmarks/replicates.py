"""Whole cells over seeds: is one cell's bootstrap error its real error? (issue 9)

At D = 150 the two whole cells run so far (previous and current rkc1 default, seed 1) differ
in <s> by 0.09, 3x their bootstrap errors (benchmarks/results/paper_cell.md). Either a default
is biased over times the 0.7-unit windows of work_precision_d150.py cannot see, or the
bootstrap over one cell's frames underestimates the error of a replicate (slow colony-scale
memory). D = 150 cells cost ~36 min each; this script asks these questions where whole
cells are cheap (D = 40, E = 1.3e4: ~5 % median overlap, N ~ 950, as bench_sim.py):

- per setting, the scatter of <s> between seeds against the mean bootstrap error of one cell
  (ratio ~ 1: the bootstrap is right; >> 1: it underestimates);
- the difference between the settings' means over seeds, with its standard error from the
  between-seed scatter;
- the default's bias against dt -> 0. A first-order method's bias is b dt + O(dt^2); at
  dt = 1e-3 it is too small to resolve with a few whole cells, so the default's rkc1 is also
  run at dt = 2e-3, 4e-3 and 8e-3 and against a dt = 1e-4 reference, and b is fitted over all
  those cells (:func:`dt_fit`; the slope is resolved where the bias is large). The fitted
  bias at 1e-3 is what the criterion "error < a fifth of a paper cell's uncertainty" is
  checked against.

Settings: the package default, the previous default (rkc1 damping 0.05, displacement
guard 0.2 w; set as integrator class attributes for the run) and the default at other steps.
Cells as the workflow runs them (simulate from one founder, snapshots every 0.5;
analyse_trajectory).

Usage: python benchmarks/replicates.py [--seeds 1 2 3 4 5] [--domain 40] [--t-end 30]
       [--settings ...] [--append] [--workers 2]
--workers N runs N cells at once, one numba thread each (results are bit-identical for any
thread count, tests/test_sim_run.py; two one-thread cells are ~1.2x the throughput of one
two-thread cell here, benchmarks/results/throughput.md); wall_s is then a concurrent time.
Writes benchmarks/results/replicates.md + .json.
"""

from __future__ import annotations

import argparse
import concurrent.futures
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
from microdomains.stats import se_inflation

RESULTS = Path(__file__).resolve().parent / "results"
#: label -> (Params overrides, rkc1 class attributes for the run); ({}, {}) = the default.
#: The reference: rkc1 at dt = 1e-4, where h lambda_max ~ 2 at D = 40 (no stiff mode rings).
SETTINGS = {"default": ({}, {}),
            "previous default": ({}, {"damping": 0.05, "displacement_guard_over_w": 0.2}),
            "reference dt=1e-4": ({"dt": 1e-4}, {}),
            "dt=2e-3": ({"dt": 2e-3}, {}),
            "dt=4e-3": ({"dt": 4e-3}, {}),
            "dt=8e-3": ({"dt": 8e-3}, {}),
            # the default with a margin of 1.05 on the spectral estimate (RHO_SAFETY; 1.2 in
            # the default): ~6 % fewer force evaluations at D = 150 (work_precision_d150.md)
            "margin 1.05": ({}, {"RHO_SAFETY": 1.05})}
REFERENCE = "reference dt=1e-4"
OBS = ("mean_size", "aw_mean_size")
#: snapshot interval of the cells (time units), as the workflow
SNAPSHOT_EVERY = 0.5
#: replicates pooled per paper cell (config/paper.yaml)
PAPER_REPLICATES = 3
#: the default's integrator at several steps: a first-order method's bias is b dt + O(dt^2),
#: so b fitted where the bias is large enough to resolve with a few seeds bounds the bias
#: at the default's dt = 1e-3, which no affordable number of cells resolves directly
DT_FAMILY = {"reference dt=1e-4": 1e-4, "default": 1e-3, "dt=2e-3": 2e-3, "dt=4e-3": 4e-3,
             "dt=8e-3": 8e-3}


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
            simulate(p, t_end, snapshot_every=SNAPSHOT_EVERY, out=traj)
        st = analyse_trajectory(traj).load()
    out = {"seed": seed, "wall_s": time.perf_counter() - w0,
           "n_stationary": int(st["stationary"].sum())}
    for k in OBS:
        out[k] = float(st[k])
        out[f"{k}_se"] = float(st[f"{k}_se"])
    m = st["stationary"].values.astype(bool)
    # the stationary frame series, for block_study (bootstrap block lengths after the fact)
    out["frames"] = {"n_clusters": st["n_clusters"].values[m].tolist(),
                     "sum_s": st["sum_s"].values[m].tolist(),
                     "sum_s2": st["sum_s2"].values[m].tolist(),
                     "block_auto": int(st.attrs["bootstrap_block"])}
    return out


#: block lengths (frames of SNAPSHOT_EVERY) of block_study
STUDY_BLOCKS = (1, 2, 4, 6, 8, 11, 15)


def block_study(rows: list[dict], blocks=STUDY_BLOCKS, n_boot: int = 1000) -> dict:
    """How long must the bootstrap's blocks be for one cell's se to match the scatter
    between seeds? For every cell with a kept frame series and every block length, the
    moving-block bootstrap se of <s> = sum s / sum n and <s>_A = sum s^2 / sum s over the
    stationary frames (stats.block_bootstrap_indices, fixed seed); per block, the ratio
    pooled between-seed sd / sqrt(pooled mean se^2), pooled over the settings as
    :func:`pooled_scatter`. (A moving-block bootstrap with long blocks underestimates the
    variance by ~(1 - block / n) on its own; n ~ 44 frames here.)"""
    from microdomains.stats import block_bootstrap_indices

    rs = [r for r in rows if "frames" in r]
    labs = [lab for lab in SETTINGS if sum(r["setting"] == lab for r in rs) >= 2]
    if not labs:
        return {}
    out = {"settings": labs, "n_cells": sum(r["setting"] in labs for r in rs),
           "block_auto": sorted({r["frames"]["block_auto"] for r in rs}), "blocks": []}
    rng = np.random.default_rng(20261215)
    se = {}  # (row index, block) -> (se <s>, se <s>_A)
    for i, r in enumerate(rs):
        f = {k: np.asarray(v) for k, v in r["frames"].items() if k != "block_auto"}
        for b in blocks:
            idx = block_bootstrap_indices(len(f["n_clusters"]), b, n_boot, rng)
            s1 = f["sum_s"][idx].sum(1)
            se[i, b] = (float(np.std(s1 / f["n_clusters"][idx].sum(1), ddof=1)),
                        float(np.std(f["sum_s2"][idx].sum(1) / s1, ddof=1)))
    for b in blocks:
        row = {"block": b}
        for o, k in enumerate(OBS):
            groups = []
            for lab in labs:
                ii = [i for i, r in enumerate(rs) if r["setting"] == lab]
                groups.append(([rs[i][k] for i in ii], [se[i, b][o] for i in ii]))
            row[k] = _pool(groups)["ratio"]
        out["blocks"].append(row)
    return out


def _one_thread_worker() -> None:
    import numba
    numba.set_num_threads(1)


def _run_job(job: tuple) -> tuple:
    lab, seed, domain, E, t_end = job
    return lab, seed, run_cell(seed, domain, E, t_end, SETTINGS[lab])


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
    out["pooled"] = pooled_scatter(rows)
    out["dt_fit"] = dt_fit(rows)
    out["block_study"] = block_study(rows)
    return out


def pooled_scatter(rows: list[dict]) -> dict:
    """Between-seed scatter pooled over the settings (each about its own mean) against the
    bootstrap: ratio = sqrt(sum (y - mean_setting)^2 / sum (n - 1) <se^2>_setting), and a
    paper cell's uncertainty se_cell = pooled sd / sqrt(PAPER_REPLICATES)."""
    labs = [lab for lab in SETTINGS if sum(r["setting"] == lab for r in rows) >= 2]
    if not labs:
        return {}
    out = {"settings": labs}
    for k in OBS:
        groups = [([r[k] for r in rows if r["setting"] == lab],
                   [r[f"{k}_se"] for r in rows if r["setting"] == lab]) for lab in labs]
        p = _pool(groups)
        # the estimator the grid applies to its pooled errors (scale-free mean of the
        # settings' ratios), on the same cells: a check that the workflow sees this factor
        n = max(len(v) for v, _ in groups)
        vals = np.full((len(groups), n), np.nan)
        ses = np.full((len(groups), n), np.nan)
        for g, (v, se) in enumerate(groups):
            vals[g, :len(v)], ses[g, :len(se)] = v, se
        grid = se_inflation(vals, ses)
        out[k] = {**p, "se_cell": p["sd"] / math.sqrt(PAPER_REPLICATES),
                  "grid_factor": grid.factor, "grid_factor_se": grid.factor_se}
    return out


def _pool(groups: list[tuple[list, list]]) -> dict:
    """Pooled scatter of (values, bootstrap se) groups, each about its own mean: sd =
    sqrt(sum (y - mean_group)^2 / dof), ratio = sqrt(sum (y - mean)^2 / sum (n - 1) <se^2>)."""
    ss = boot = 0.0
    dof = 0
    for values, ses in groups:
        v, se = np.asarray(values, float), np.asarray(ses, float)
        ss += float(((v - v.mean()) ** 2).sum())
        boot += float((se**2).mean()) * (len(v) - 1)
        dof += len(v) - 1
    return {"dof": dof, "sd": math.sqrt(ss / dof), "ratio": math.sqrt(ss / boot)}


def dt_fit(rows: list[dict]) -> dict:
    """Least squares y = a + b dt over every cell of DT_FAMILY (one line per observable);
    se(b) from the residual scatter; bias at the default = b * 1e-3 against the fitted
    dt -> 0 value a. Needs cells at >= 3 steps."""
    rs = [r for r in rows if r["setting"] in DT_FAMILY]
    if len({r["setting"] for r in rs}) < 3:
        return {}
    dt = np.array([DT_FAMILY[r["setting"]] for r in rs])
    X = np.column_stack([np.ones_like(dt), dt])
    out = {"n_cells": len(rs), "steps": sorted(set(dt.tolist()))}
    for k in OBS:
        y = np.array([r[k] for r in rs])
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        res = y - X @ coef
        s2 = float(res @ res) / (len(y) - 2)
        cov = s2 * np.linalg.inv(X.T @ X)
        # linearity check: the dt^2 coefficient of a quadratic fit, in units of its se
        X2 = np.column_stack([X, dt**2])
        c2, *_ = np.linalg.lstsq(X2, y, rcond=None)
        r2 = y - X2 @ c2
        cov2 = float(r2 @ r2) / (len(y) - 3) * np.linalg.inv(X2.T @ X2)
        out[k] = {"a": float(coef[0]), "a_se": float(math.sqrt(cov[0, 0])),
                  "quadratic_t": float(c2[2] / math.sqrt(cov2[2, 2])),
                  "b": float(coef[1]), "b_se": float(math.sqrt(cov[1, 1])),
                  "bias_at_default": float(coef[1] * DT_FAMILY["default"]),
                  "bias_at_default_se": float(math.sqrt(cov[1, 1]) * DT_FAMILY["default"]),
                  "residual_sd": float(math.sqrt(s2))}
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
    pool = s.get("pooled", {})
    if pool:
        L += ["", f"Scatter between seeds pooled over {len(pool['settings'])} settings: "
              + "; ".join(
            f"{k}: sd {pool[k]['sd']:.3f} = {pool[k]['ratio']:.2f} x the bootstrap se "
            f"({pool[k]['dof']} degrees of freedom), so a paper cell of {PAPER_REPLICATES} "
            f"replicates has se_cell = {pool[k]['se_cell']:.3f} and se_cell / 5 = "
            f"{pool[k]['se_cell'] / 5:.4f}" for k in OBS)]
        if "grid_factor" in pool[OBS[0]]:
            L += ["", "The estimator the workflow's grid applies to its pooled errors "
                  "(microdomains.stats.se_inflation, a scale-free mean of the settings' "
                  "variance ratios) on these cells: " + "; ".join(
                      f"{k} {pool[k]['grid_factor']:.2f} ± {pool[k]['grid_factor_se']:.2f}"
                      for k in OBS)]
    bs = s.get("block_study", {})
    if bs:
        L += ["", f"Bootstrap block length against the scatter between seeds ({bs['n_cells']} "
              f"cells with a kept frame series, settings {', '.join(bs['settings'])}; the "
              f"analysis's automatic block was {bs['block_auto']} frames): ratio = pooled "
              "between-seed sd / pooled bootstrap se (1 = the bootstrap is right).", "",
              "| block (frames) | block (time units) | ratio <s> | ratio <s>_A |",
              "|---|---|---|---|"]
        for r in bs["blocks"]:
            L.append(f"| {r['block']} | {SNAPSHOT_EVERY * r['block']:g} | {r['mean_size']:.2f} | "
                     f"{r['aw_mean_size']:.2f} |")
    fit = s.get("dt_fit", {})
    if fit:
        L += ["", f"Fit y = a + b dt over the {fit['n_cells']} cells at dt = "
              f"{', '.join(f'{x:g}' for x in fit['steps'])} (default damping and guards; se from "
              "the residual scatter): " + "; ".join(
                  f"{k}: a = {fit[k]['a']:.3f} ± {fit[k]['a_se']:.3f}, b = {fit[k]['b']:+.1f} ± "
                  f"{fit[k]['b_se']:.1f}, so the bias at dt = 1e-3 is "
                  f"{fit[k]['bias_at_default']:+.4f} ± {fit[k]['bias_at_default_se']:.4f} "
                  f"(residual sd {fit[k]['residual_sd']:.3f}; a dt^2 term would be "
                  f"{fit[k]['quadratic_t']:+.1f} se)" for k in OBS)]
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
    ap.add_argument("--table-only", action="store_true", help="rewrite the md from the json")
    ap.add_argument("--workers", type=int, default=1,
                    help="cells at once, one numba thread each (default 1: one cell, all threads)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    jpath = RESULTS / "replicates.json"
    if args.table_only:
        data = json.loads(jpath.read_text())
        data["summary"] = summarise(data["rows"])
        write(data)
        return 0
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
    jobs = [(lab, seed, args.domain, args.E, args.t_end)
            for seed in args.seeds for lab in args.settings]

    def record(lab: str, seed: int, r: dict) -> None:
        r["threads"] = 1 if args.workers > 1 else None
        r["concurrent_cells"] = args.workers
        data["rows"] = [x for x in data["rows"] if (x["setting"], x["seed"]) != (lab, seed)]
        data["rows"].append({"setting": lab, **r})
        data["rows"].sort(key=lambda x: (x["seed"], list(SETTINGS).index(x["setting"])))
        print(f"  {lab:17s} seed {seed}: <s> = {r['mean_size']:.3f} +- "
              f"{r['mean_size_se']:.3f} ({r['wall_s']:.0f} s)", file=sys.stderr, flush=True)
        data["summary"] = summarise(data["rows"])
        write(data)

    if args.workers == 1:
        for job in jobs:
            record(*_run_job(job))
    else:
        with concurrent.futures.ProcessPoolExecutor(args.workers,
                                                    initializer=_one_thread_worker) as ex:
            for fut in concurrent.futures.as_completed([ex.submit(_run_job, j) for j in jobs]):
                record(*fut.result())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
