"""Work-precision study at the paper's size: D = 150 full disks at the calibrated stiffness.

Issue 9 asks for the cheapest integrator setting whose observable error is below a fifth of
the statistical uncertainty of a paper cell, at D = 150. Everything here is measured by this
script on scenes grown by the production protocol:

1. Scenes: P = 1, a_d = 4, D = 150, E = 1.8e5 (the calibrated default: median central overlap
   5.1 % of w), grown from one founder with rkc1 dt = 1e-3 to t = 10.87 (the disk is full at
   t ~ 10) by ``calibrate_E.py --save-scene`` (one scene per seed in results/wp_scenes/).
2. Windows: from each scene, ``--discard`` then ``--window`` time units with growth,
   division and removal on, snapshots every ``--every``, per setting. Observables per window:
   mean cluster size <s>, area-weighted mean <s>_A, area fraction in clusters s > 10
   (A10), and the pooled p(s) (log bins, 10 per decade).
3. Reference and error: every window of the Lanczos rkc1 settings is fitted by
   y = a_seed + b dt (first order in dt; seed offsets), so err(dt) = b dt +- se(b) dt and
   a_seed is the dt -> 0 reference (a two-point Richardson extrapolation amplified the window
   noise too much). The residual scatter is the noise of one window; a paper cell's
   uncertainty (3 replicates x 19 stationary time units) is estimated from it assuming
   independent windows (no full t = 30 cell has been run for a frame series).
4. Cost (``--phase cost``, run on a quiet machine): wall time per simulated time unit of each
   setting and of explicit Euler at its linear stability limit 2 / lambda_max (lambda_max by
   Lanczos on the scene), as ratios in one run: one run per setting from the first seed's
   scene (2 threads unless --threads), advanced in turn by blocks of ``--cost-span`` (Euler:
   ``--euler-span``) for ``--cost-rounds`` rounds (:func:`interleaved_cost`). Any converged
   Euler step is at most 2 / lambda_max, so the ratio is a lower bound of the speed-up. The
   windows' own wall times are kept too (they ran beside other jobs).
5. Short-horizon trajectory error after ``--horizon`` from the scene (ids of agents that did
   not divide), against rkc1 at dt = 2.5e-5.

6. Newborn daughters (``--phase newborn``): their relaxation sets the step at D = 150. The
   agents born within ``--newborn-horizon`` of the scene, matched by (parent id, daughter),
   against rkc1 at dt = 2.5e-5: orientation error (median, 90th percentile, shares above
   0.01 rad and above the clustering tolerance) and position error. Short, deterministic
   (no chaos within 0.02 time units) and cheap: a sharp look at the mechanism behind the
   windows' biases.
7. Window replicates (``--rng``): more windows per scene with other division noise; every
   variant is also paired window by window with rkc1 dt = 1e-3 (common random numbers).

Usage: python benchmarks/work_precision_d150.py [--seeds 1 2] [--rng 1000 ...]
       [--phase windows|cost|newborn|all] [--settings LABEL ...] [--append] [--table-only]
Writes benchmarks/results/work_precision_d150.md + .json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

from microdomains import criterion
from microdomains import workprecision as wp
from microdomains.clusters import DEFAULT_TOLERANCE
from microdomains.criterion import (  # noqa: F401  (re-exported for paper_cell)
    PAPER_REPLICATES,
    PAPER_STATIONARY,
    paper_cell_uncertainty,
)
from microdomains.provenance import atomic_path, code_version
from microdomains.sim import Params
from microdomains.sim.integrators import spectral_estimate
from microdomains.sim.state import State
from microdomains.stats import log_bin_edges
from microdomains.workprecision import (  # noqa: F401  (re-exported for paper_cell, skin)
    DEFAULT_SETTING,
    GUARDS_FIT,
    OBS,
    REFERENCE,
    RNG_OFFSET,
    SETTINGS,
    copy_state,
    is_variant,
    load_state,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from calibrate_E import scene_file  # noqa: E402
from work_precision import common_displacements  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
E_DEFAULT = 1.8e5
#: (dt = 1e-2 is not among the settings: the rotation guard rejected more steps than it
#: accepted, 21 of 17 in 0.04 time units, ~1500 s per time unit; measured once with this scene)
TRAJ_REF = ("rkc1 dt=2.5e-05", "rkc1", {"dt": 2.5e-5}, GUARDS_FIT)


def load_scene(P: float, D: float, E: float, seed: int) -> State:
    path = scene_file(P, D, E, seed)
    if not path.exists():
        raise FileNotFoundError(
            f"{path} is missing: grow it with `python benchmarks/calibrate_E.py --domain {D:g} "
            f"--E {E:g} --integrator rkc1 --dt 1e-3 --seed {seed} --save-scene`")
    return load_state(path)


def make_run(P, D, E, seed, scene, name, kw, overrides, rng=RNG_OFFSET):
    """:func:`microdomains.workprecision.make_run` at a_d = 4 (every scene here)."""
    return wp.make_run(P, 4.0, D, E, seed, scene, name, kw, overrides, rng)


def interleaved_cost(P, D, E, seed, scene, settings, rounds, span, euler_span):
    """Wall time and rhs evaluations per time unit of every setting and of explicit Euler at
    its linear stability limit 2 / lambda_max (lambda_max by 60 Lanczos steps on the scene),
    measured as ratios in one run: one run per setting from the scene, advanced block by
    block in turn (``span`` time units per block, ``euler_span`` for Euler), ``rounds``
    rounds, so every setting sees the same machine state within a round. Returns
    ``(cost rows, euler row, ratio rows)``; the ratios are Euler's wall time per time unit
    over the setting's, per round (blocks adjacent in time)."""
    _, probe = make_run(P, D, E, seed, scene, "rkc1", {"dt": 1e-3}, None)
    probe.system.prepare()
    lam, gersh = spectral_estimate(probe.system, steps=60)
    runs = {s[0]: make_run(P, D, E, seed, scene, s[1], s[2], s[3])[1] for s in settings}
    runs["euler"] = make_run(P, D, E, seed, scene, "euler", {"dt": 2.0 / lam}, None)[1]
    t = {k: run.advance(scene.t, scene.t + 0.002) for k, run in runs.items()}  # compile
    walls = {k: [] for k in runs}
    rhs = {k: [] for k in runs}
    for r in range(rounds):
        for k, run in runs.items():
            sp = euler_span if k == "euler" else span
            ev0 = run.integrator.stats()["rhs_evals"]
            w0 = time.perf_counter()
            t[k] = run.advance(t[k], t[k] + sp)
            walls[k].append((time.perf_counter() - w0) / sp)
            rhs[k].append((run.integrator.stats()["rhs_evals"] - ev0) / sp)
        print(f"  cost round {r + 1}/{rounds}: "
              + ", ".join(f"{k} {walls[k][-1]:.0f}" for k in runs) + " s/t",
              file=sys.stderr, flush=True)
    load = os.getloadavg()[0]
    cost_rows = [{"setting": k, "seed": seed, "span": span, "rounds": rounds,
                  "wall_per_time": float(min(walls[k])),
                  "wall_per_time_median": float(np.median(walls[k])),
                  "rhs_per_time": float(np.mean(rhs[k])), "N": int(runs[k].state.n_alive),
                  "load": load} for k in runs if k != "euler"]
    st = runs["euler"].integrator.stats()
    euler = {"seed": seed, "lambda_max": lam, "gershgorin": gersh, "dt": 2.0 / lam,
             "span": euler_span * rounds, "wall_per_time": float(min(walls["euler"])),
             "wall_per_time_median": float(np.median(walls["euler"])), "steps": st["steps"],
             "max_step_rotation": st["max_step_rotation"], "rounds": rounds}
    ratios = [{"setting": k, "per_round": [e / w for e, w in zip(walls["euler"], walls[k],
                                                                   strict=True)],
               "median": float(np.median([e / w for e, w in zip(walls["euler"], walls[k],
                                                                strict=True)])),
               "of_best": float(min(walls["euler"]) / min(walls[k]))}
              for k in runs if k != "euler"]
    return cost_rows, euler, ratios


def newborns(P, D, E, seed, scene, setting, horizon):
    """Agents born within ``horizon`` of the scene, keyed by (parent id, id parity): the key
    does not depend on the order of division events (ids do), and daughter 0 always gets the
    parity of next_id, which stays odd. Returns ({key: (theta, x, y)}, rhs per time unit)."""
    lab, name, kw, overrides = setting
    _, run = make_run(P, D, E, seed, scene, name, kw, overrides)
    run.advance(scene.t, scene.t + horizon)
    st = run.state
    born = (st.alive == 1) & (st.birth_time > scene.t)
    out = {(int(pp), int(i) % 2): (float(th), float(x), float(y))
           for pp, i, th, x, y in zip(st.parent_id[born], st.id[born], st.theta[born],
                                      st.x[born], st.y[born], strict=True)}
    return out, run.integrator.stats()["rhs_evals"] / horizon


def newborn_error(f: dict, ref: dict, w: float) -> dict:
    """Orientation and position error of the newborns present in both runs: median and 90th
    percentile of |theta - theta_ref| (wrapped), the fractions above 0.01 rad and above the
    clustering tolerance, and the median |r - r_ref| / w."""
    keys = [k for k in f if k in ref]
    if not keys:
        raise RuntimeError("no newborn in common with the reference: horizon too short")
    dth = np.array([abs((f[k][0] - ref[k][0] + math.pi) % (2 * math.pi) - math.pi)
                    for k in keys])
    dr = np.array([math.hypot(f[k][1] - ref[k][1], f[k][2] - ref[k][2]) / w for k in keys])
    return {"n": len(keys), "dtheta_median": float(np.median(dth)),
            "dtheta_p90": float(np.quantile(dth, 0.9)),
            "frac_above_0.01": float(np.mean(dth > 0.01)),
            "frac_above_tol": float(np.mean(dth > DEFAULT_TOLERANCE)),
            "dr_median": float(np.median(dr))}


def trajectory(P, D, E, seed, scene, setting, horizon):
    lab, name, kw, overrides = setting
    p, run = make_run(P, D, E, seed, scene, name, kw, overrides)
    w0 = time.perf_counter()
    run.advance(scene.t, scene.t + horizon)
    return run.state.frame(), (time.perf_counter() - w0) / horizon


def _key(rec: dict) -> tuple:
    """A window's identity: setting, scene seed and division-noise offset."""
    return rec["setting"], rec["seed"], rec.get("rng", RNG_OFFSET)


#: the variants are also compared with this setting window by window (same scene, same
#: division noise: common random numbers)
PAIRED_BASE = "rkc1 dt=0.001"


def paired(data: dict, label: str, base: str = PAIRED_BASE) -> dict | None:
    """Mean and standard error of (label - base) over windows with the same scene seed and
    division-noise offset; None without common windows."""
    by = {_key(r)[1:]: r for r in data["windows"] if r["setting"] == base}
    pairs = [(r, by[_key(r)[1:]]) for r in data["windows"]
             if r["setting"] == label and _key(r)[1:] in by]
    if not pairs:
        return None
    out = {"n": len(pairs)}
    for k in OBS:
        d = np.array([a[k] - b[k] for a, b in pairs])
        out[k] = (float(d.mean()), float(d.std(ddof=1) / math.sqrt(len(d)))
                  if len(d) > 1 else math.nan)
    return out


def dt_fit(data: dict) -> dict:
    """:func:`microdomains.workprecision.dt_fit` of the json's windows."""
    return criterion.dt_fit(data["windows"])


def summarise(data: dict) -> list[dict]:
    """Per setting: cost, and the error b dt +- se(b) dt from :func:`dt_fit`."""
    fit = dt_fit(data)
    by: dict[str, list] = {}
    for r in data["windows"]:
        by.setdefault(r["setting"], []).append(r)
    rows = []
    for lab in [s[0] for s in SETTINGS + REFERENCE]:
        recs = by.get(lab, [])
        if not recs:
            continue
        dt = float(lab.split("dt=")[1].split()[0])
        quiet = [c["wall_per_time"] for c in data.get("cost", []) if c["setting"] == lab]
        row = {"setting": lab, "windows": len(recs), "dt": dt,
               "wall_per_time": float(np.mean([r["wall_per_time"] for r in recs])),
               "wall_quiet": float(min(quiet)) if quiet else math.nan,
               "rhs_per_time": float(np.mean([r["rhs_per_time"] for r in recs])),
               "rejected": float(np.sum([r["rejected_steps"] for r in recs])),
               "max_rot": float(np.max([r["max_step_rotation"] for r in recs])),
               "stages_max": float(np.max([r["stages_max"] for r in recs]))}
        for k in OBS:
            row[k] = float(np.mean([r[k] for r in recs]))
            # this setting's own windows against the fitted dt -> 0 values of their seeds
            dev, se_dev = criterion.deviation(fit, recs, k)
            row[f"dev_{k}"] = dev
            if is_variant(lab):  # not in the fit: its deviation +- the windows' noise and
                row[f"err_{k}"] = dev  # the fitted reference's own
                row[f"se_{k}"] = se_dev
            else:
                row[f"err_{k}"] = fit[k]["slope"] * dt
                row[f"se_{k}"] = fit[k]["se_slope"] * dt
        rows.append(row)
    return rows


def write_outputs(data: dict) -> None:
    rows = summarise(data)
    fit = dt_fit(data)
    se_cell = paper_cell_uncertainty(fit, data["window"])
    L = ["# Work-precision at D = 150 (work_precision_d150.py)", "",
         f"code {data['code_version']}, cost phase on 2 threads (windows on 1-2 threads), "
         "P = 1, a_d = 4, E = "
         f"{data['E']:g}, scenes from calibrate_E.py (seeds {data['seeds']}), windows: discard "
         f"{data['discard']}, measure {data['window']} time units, snapshots every "
         f"{data['every']}. rkc1 uses the Lanczos spectral estimate unless marked gershgorin.", "",
         "Error model: all Lanczos rkc1 windows are fitted by y = a_seed + b dt (seed offsets, "
         "one slope; the dt -> 0 extrapolation using every window). err = b dt +- se(b) dt; "
         "'window - ref' = this setting's windows minus the fitted a_seed (mean over seeds), "
         "whose scatter is the window noise sigma_w (the gershgorin and guards variants are not "
         "in the fit: their err is their own 'window - ref' +- sqrt(sigma_w^2 / windows + "
         "the variance of the fitted reference), microdomains.criterion.deviation). "
         "Paper-cell uncertainty "
         "se_cell = sigma_w / "
         f"sqrt({PAPER_REPLICATES} replicates x {PAPER_STATIONARY:g} time units / window), "
         "assuming windows are independent (longer correlations make se_cell larger, so the "
         "criterion err < se_cell / 5 is checked conservatively).", "",
         "| observable | slope b | se(b) | sigma_w (one window) | se_cell (estimate) "
         "| se_cell / 5 | dof |", "|---|---|---|---|---|---|---|"]
    for k in OBS:
        f = fit[k]
        L.append(f"| {k} | {f['slope']:+.3g} | {f['se_slope']:.3g} | {f['sigma_window']:.3g} | "
                 f"{se_cell[k]:.3g} | {se_cell[k] / 5:.3g} | {f['dof']} |")
    L.append("")
    L += ["wall s / time unit: 'cost' = the cost phase (``--phase cost``: the fastest of "
          "--cost-rounds blocks of --cost-span time units from the seed-1 scene, interleaved "
          "with the other settings and Euler); 'windows' = mean over the observable windows, "
          "which ran beside other jobs.", "",
          "| setting | wall s / time unit (cost) | (windows) | rhs / time unit | stages max "
          "| <s> | err <s> | window - ref | <s>_A | err <s>_A | A10 | err A10 | rejected "
          "| max rot/step |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def e(r, k):
        if not math.isfinite(r[f"se_{k}"]):
            return f"{r[f'err_{k}']:+.3g} ± -"
        return f"{r[f'err_{k}']:+.3g} ± {r[f'se_{k}']:.2g}"

    for r in rows:
        L.append(f"| {r['setting']} | {r['wall_quiet']:.1f} | {r['wall_per_time']:.1f} | "
                 f"{r['rhs_per_time']:.0f} | "
                 f"{r['stages_max']:.0f} | {r['mean']:.3f} | {e(r, 'mean')} | "
                 f"{r['dev_mean']:+.3f} | {r['amean']:.2f} | "
                 f"{e(r, 'amean')} | {r['a10']:.4f} | {e(r, 'a10')} | {r['rejected']:.0f} | "
                 f"{r['max_rot']:.3f} |")
    if data.get("euler"):
        L += ["", "Explicit Euler at its linear stability limit 2 / lambda_max (lambda_max by "
              "60 Lanczos steps on the scene; Gershgorin bound beside it):", "",
              "| seed | lambda_max | Gershgorin | dt | span | wall s / time unit | max rot/step |",
              "|---|---|---|---|---|---|---|"]
        for r in data["euler"]:
            L.append(f"| {r['seed']} | {r['lambda_max']:.4g} | {r['gershgorin']:.4g} | "
                     f"{r['dt']:.3g} | {r['span']:g} | {r['wall_per_time']:.0f} | "
                     f"{r['max_step_rotation']:.3f} |")
        L += ["", "Speed-up over Euler at its stability limit, measured as ratios in one run "
              "(cost phase: blocks of every setting and of Euler in turn, "
              f"{data['euler'][0].get('rounds', 1)} rounds; code "
              f"{data.get('cost_code_version', data['code_version'])}, load "
              f"{data['cost'][0]['load'] if data.get('cost') else float('nan'):.1f} at the end). "
              "A lower bound of the speed-up over converged Euler, whose step can only be "
              "smaller:", "",
              "| setting | median of per-round ratios | min / min | per round |",
              "|---|---|---|---|"]
        for r in data.get("ratios", []):
            L.append(f"| {r['setting']} | {r['median']:.1f}x | {r['of_best']:.1f}x | "
                     + ", ".join(f"{v:.1f}" for v in r["per_round"]) + " |")
        hist = data.get("cost_history", [])
        if hist:
            runs = [*hist, _cost_run_summary(data)]
            L += ["", "Every cost run so far (median of per-round ratios, min / min in "
                  "brackets; same protocol, each run its own ratios; the spread between runs "
                  "is this machine's noise):", "",
                  "| setting | " + " | ".join(f"run {k + 1} ({r['code_version']}, load "
                                              f"{r['load']:.1f})" for k, r in enumerate(runs))
                  + " |", "|---|" + "---|" * len(runs)]
            labels = list(dict.fromkeys(x["setting"] for r in runs for x in r["ratios"]))
            for lab in labels:
                cells = []
                for r in runs:
                    x = next((x for x in r["ratios"] if x["setting"] == lab), None)
                    cells.append("-" if x is None else
                                 f"{x['median']:.1f}x ({x['of_best']:.1f}x)")
                L.append(f"| {lab} | " + " | ".join(cells) + " |")
    if data.get("trajectory"):
        L += ["", f"Short-horizon trajectory error after {data['horizon']} time units, "
              f"|r - r_ref| / w over agents that did not divide, reference {TRAJ_REF[0]}:", "",
              "| seed | setting | max | median | wall s / time unit |", "|---|---|---|---|---|"]
        for r in data["trajectory"]:
            L.append(f"| {r['seed']} | {r['setting']} | {r['max']:.2e} | {r['median']:.2e} | "
                     f"{r['wall_per_time']:.1f} |")
    if data.get("newborn"):
        nb = data["newborn"]
        L += ["", f"Newborn daughters (``--phase newborn``, code "
              f"{data.get('newborn_code_version', '-')}): agents born within "
              f"{nb[0]['horizon']} time units of the scene, matched by parent and daughter, "
              "against the reference named (rkc1 at a tiny step, or explicit Euler at "
              "0.5 / lambda_max, where no stiff mode rings); |dtheta| in rad, |dr| in w, rhs "
              "per time unit over the horizon:", "",
              "| seed | reference | setting | newborns | median abs dtheta | p90 "
              f"| share > 0.01 rad | share > {DEFAULT_TOLERANCE:g} rad | median abs dr "
              "| rhs / time unit |",
              "|---|---|---|---|---|---|---|---|---|---|"]
        order = [TRAJ_REF[0]] + [s[0] for s in SETTINGS]
        for r in sorted(nb, key=lambda r: (r["seed"], r.get("ref", TRAJ_REF[0]),
                                           order.index(r["setting"])
                                           if r["setting"] in order else 99)):
            L.append(f"| {r['seed']} | {r.get('ref', TRAJ_REF[0])} | {r['setting']} | "
                     f"{r['n']} | {r['dtheta_median']:.4f} | "
                     f"{r['dtheta_p90']:.4f} | {r['frac_above_0.01']:.3f} | "
                     f"{r['frac_above_tol']:.3f} | {r['dr_median']:.4f} | "
                     f"{r['rhs_per_time']:.0f} |")
    prs = [(lab, paired(data, lab)) for lab in [s[0] for s in SETTINGS + REFERENCE]
           if lab != PAIRED_BASE]
    prs = [(lab, q) for lab, q in prs if q is not None]
    if prs:
        L += ["", f"Paired with {PAIRED_BASE} (windows from the same scene with the same "
              "division noise, i.e. common random numbers; mean difference +- its standard "
              "error over pairs):", "",
              "| setting | pairs | d<s> | d<s>_A | dA10 |", "|---|---|---|---|---|"]
        for lab, q in prs:
            L.append(f"| {lab} | {q['n']} | " + " | ".join(
                f"{q[k][0]:+.3g} ± {q[k][1]:.2g}" for k in OBS) + " |")
    L += ["", f"Total wall time of the windows: {data.get('total_wall_s', 0):.0f} s."]
    out = RESULTS / "work_precision_d150.md"
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(L) + "\n")
    print("\n".join(L))


def _cost_run_summary(data: dict) -> dict:
    """The ratios of the cost run stored in ``data`` (kept when a new cost run replaces it)."""
    return {"code_version": data.get("cost_code_version", data["code_version"]),
            "load": data["cost"][0]["load"] if data.get("cost") else float("nan"),
            "ratios": data["ratios"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--E", type=float, default=E_DEFAULT)
    ap.add_argument("--discard", type=float, default=0.1)
    ap.add_argument("--window", type=float, default=0.6)
    ap.add_argument("--every", type=float, default=0.1)
    ap.add_argument("--horizon", type=float, default=0.02)
    ap.add_argument("--euler-span", type=float, default=0.002,
                    help="Euler's block per cost round (time units)")
    ap.add_argument("--cost-span", type=float, default=0.01,
                    help="each setting's block per cost round (time units)")
    ap.add_argument("--cost-rounds", type=int, default=6)
    ap.add_argument("--newborn-ref", choices=["rkc", "euler"], default="rkc",
                    help="newborn phase reference: rkc1 dt = 2.5e-5, or explicit Euler at "
                    "0.5 / lambda_max (R = 1 + z >= 0 on the spectrum: no stiff mode rings)")
    ap.add_argument("--newborn-horizon", type=float, default=0.02,
                    help="newborn phase: compare agents born within this time (units)")
    ap.add_argument("--phase", choices=["windows", "cost", "newborn", "all"], default="all",
                    help="windows: observables + trajectory errors per seed; cost: wall time "
                    "per setting and Euler's, from the first seed's scene (run it on a quiet "
                    "machine)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--settings", nargs="+", default=None, help="only these labels")
    ap.add_argument("--rng", type=int, nargs="+", default=[RNG_OFFSET],
                    help="division-noise seeds of the windows (scene seed + offset): more "
                    "offsets = more windows per scene")
    ap.add_argument("--append", action="store_true", help="keep the windows of the json")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    jpath = RESULTS / "work_precision_d150.json"
    if args.table_only:
        write_outputs(json.loads(jpath.read_text()))
        return 0
    if args.threads:
        numba.set_num_threads(args.threads)
    data = (json.loads(jpath.read_text()) if args.append and jpath.exists() else
            {"windows": [], "euler": [], "trajectory": [], "cost": []})
    data.update(code_version=code_version(), threads=numba.get_num_threads(), E=args.E,
                seeds=sorted(set(data.get("seeds", [])) | set(args.seeds)),
                discard=args.discard, window=args.window, every=args.every,
                horizon=args.horizon)
    edges = log_bin_edges(10, 1e5)
    t0 = time.perf_counter()
    chosen = [s for s in SETTINGS + REFERENCE
              if args.settings is None or s[0] in args.settings]
    if args.phase in ("cost", "all"):
        seed = args.seeds[0]
        scene = load_scene(1.0, 150.0, args.E, seed)
        cost_rows, euler, ratios = interleaved_cost(1.0, 150.0, args.E, seed, scene, chosen,
                                                    args.cost_rounds, args.cost_span,
                                                    args.euler_span)
        if data.get("ratios"):  # the machine is noisy: keep every earlier run's ratios
            data.setdefault("cost_history", []).append(_cost_run_summary(data))
        data["cost"], data["euler"], data["ratios"] = cost_rows, [euler], ratios
        data["cost_code_version"] = code_version()
        jpath.write_text(json.dumps(data, indent=1))
    for seed in (args.seeds if args.phase in ("newborn", "all") else []):
        scene = load_scene(1.0, 150.0, args.E, seed)
        ref_setting = TRAJ_REF
        if args.newborn_ref == "euler":
            _, probe = make_run(1.0, 150.0, args.E, seed, scene, "rkc1", {"dt": 1e-3}, None)
            probe.system.prepare()
            lam = spectral_estimate(probe.system, steps=60)[0]
            ref_setting = (f"euler dt={0.5 / lam:.3g}", "euler", {"dt": 0.5 / lam}, None)
        ref, _ = newborns(1.0, 150.0, args.E, seed, scene, ref_setting, args.newborn_horizon)
        w = Params(a_d=4.0).width
        data.setdefault("newborn", [])
        chosen_nb = [s for s in SETTINGS if args.settings is None or s[0] in args.settings]
        if args.newborn_ref == "euler":
            chosen_nb = [TRAJ_REF, *chosen_nb]
        for setting in chosen_nb:
            f, rhs = newborns(1.0, 150.0, args.E, seed, scene, setting, args.newborn_horizon)
            rec = {"seed": seed, "setting": setting[0], "horizon": args.newborn_horizon,
                   "ref": ref_setting[0], "rhs_per_time": rhs, **newborn_error(f, ref, w)}
            data["newborn"] = [r for r in data["newborn"]
                               if (r["seed"], r["setting"], r.get("ref", TRAJ_REF[0]))
                               != (seed, setting[0], ref_setting[0])]
            data["newborn"].append(rec)
            print(f"  newborns {setting[0]:38s} n={rec['n']} dtheta median "
                  f"{rec['dtheta_median']:.4f} > 0.01: {rec['frac_above_0.01']:.3f}",
                  file=sys.stderr, flush=True)
        data["newborn_code_version"] = code_version()
        jpath.write_text(json.dumps(data, indent=1))
    for seed in (args.seeds if args.phase in ("windows", "all") else []):
        scene = load_scene(1.0, 150.0, args.E, seed)
        print(f"scene seed {seed}: N = {scene.n_alive}, t = {scene.t:.2f}", file=sys.stderr)
        # before any work: new windows must come from the scene the json's windows came from
        # (the stored ones predate digests, and this machine's scene files were regrown since)
        criterion.check_one_scene_per_seed(data["windows"] + [
            {"seed": seed, "scene_digest": wp.scene_digest(scene)}])
        for setting, rng in ((s, o) for o in args.rng for s in chosen):
            rec = wp.window(1.0, 4.0, 150.0, args.E, seed, scene, setting[0], args.discard,
                            args.window, args.every, rng, edges)
            data["windows"] = [r for r in data["windows"] if _key(r) != _key(rec)]
            data["windows"].append(rec)
            print(f"  {rec['setting']:26s} {rec['wall_per_time']:7.1f} s/t "
                  f"<s>={rec['mean']:.3f} <s>_A={rec['amean']:.2f} A10={rec['a10']:.4f} "
                  f"rej={rec['rejected_steps']:.0f} [{time.perf_counter() - t0:.0f} s]",
                  file=sys.stderr, flush=True)
            jpath.write_text(json.dumps(data, indent=1))
        if args.settings is None:
            ref, _ = trajectory(1.0, 150.0, args.E, seed, scene, TRAJ_REF, args.horizon)
            w = Params(a_d=4.0).width
            data["trajectory"] = [r for r in data["trajectory"] if r["seed"] != seed]
            for setting in SETTINGS:
                f, wpt = trajectory(1.0, 150.0, args.E, seed, scene, setting, args.horizon)
                d = common_displacements(f, ref, scene.next_id, w)
                mx, med = float(d.max()), float(np.median(d))
                data["trajectory"].append({"seed": seed, "setting": setting[0], "max": mx,
                                           "median": med, "wall_per_time": wpt})
            jpath.write_text(json.dumps(data, indent=1))
    data["total_wall_s"] = data.get("total_wall_s", 0.0) * args.append + (
        time.perf_counter() - t0)
    data.setdefault("runs", []).append({"phase": args.phase, "seeds": args.seeds,
                                        "code_version": code_version(),
                                        "wall_s": time.perf_counter() - t0})
    jpath.write_text(json.dumps(data, indent=1))
    write_outputs(data)
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except (ValueError, FileNotFoundError) as exc:  # bad input: the message, not a traceback
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
