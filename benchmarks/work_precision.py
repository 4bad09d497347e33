"""Work-precision study of the integrators (issue 9) on restored full-disk scenes.

Measured (everything by this script; see ``--help`` for the sizes):
1. Scenes: full disks D = 40 (P in --P, a_d = 4, E = 1e4, seeds --seeds) grown from one
   founder with Euler dt = 1e-4 to t_fill = 8.2; one D = 150 scene (P = 1) grown with soft
   contacts (E = 1e3, Euler dt = 3e-4) to t = 10.5 and relaxed 0.1 at E = 1e4 (rkc2, 1e-3).
   Stored as state arrays in results/wp_scenes/ (reused when present).
2. Cost: wall time per simulated time unit of a stationary window (growth, division,
   removal on), per integrator setting, threads as given.
3. Trajectory error: after 0.05 time units from the scene, max and median over common ids of
   |r - r_ref| / w, against Heun with dt = 2.5e-6 (D = 40) / 5e-6 (D = 150).
4. Observable error: mean cluster size <s>, area-weighted mean <s>_A and p(s) (log bins,
   10/decade) pooled over snapshots every 0.25 in (discard, discard + window]; per scene the
   difference to the reference = Richardson extrapolation dt -> 0 of Euler at dt and dt/2
   (first order), then mean over scenes of the paired difference and its standard error; the
   statistical uncertainty of the observable itself (std over scenes / sqrt(n)) beside it.

Usage: python benchmarks/work_precision.py [--quick] [--threads 2]
Writes results/work_precision.md + .json + .png.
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

from microdomains.provenance import code_version
from microdomains.sim import Params
from microdomains.sim.integrators import contact_energy  # noqa: F401 (documented helper)
from microdomains.sim.run import _Run
from microdomains.sim.state import State
from microdomains.stats import area_weighted_mean_size, histogram_sizes, log_bin_edges

# shared with the D = 150 study (and imported from here by stiffness.py, contact_control.py)
from microdomains.workprecision import SKIN_OVER_W, copy_state
from microdomains.workprecision import cluster_sizes as observe

RESULTS = Path(__file__).resolve().parent / "results"
SCENES = RESULTS / "wp_scenes"

#: integrator settings of the study: (name, {params})
SETTINGS = [
    ("euler", {"dt": 1e-4}), ("euler", {"dt": 5e-5}), ("euler", {"dt": 2.5e-5}),
    ("heun", {"dt": 1e-4}),
    ("adaptive", {"rtol": 1e-2, "max_displacement": 0.05, "max_rotation": 0.05}),
    ("adaptive", {"rtol": 3e-2, "max_displacement": 0.05, "max_rotation": 0.05}),
    ("rkc1", {"dt": 1e-3}), ("rkc1", {"dt": 3e-4}),
    ("rkc2", {"dt": 1e-3}), ("rkc2", {"dt": 3e-4}),
]
REF_PAIR = (("euler", {"dt": 5e-5}), ("euler", {"dt": 2.5e-5}))


def label(name, kw):
    key = "dt" if name != "adaptive" else "rtol"
    return f"{name} {key}={kw[key]:g}"


def scene_path(P, D, seed):
    return SCENES / f"P{P:g}_D{D:g}_seed{seed}.npz"


def grow_scene(P, D, seed, E_grow, dt_grow, t_end, relax=0.0):
    path = scene_path(P, D, seed)
    if path.exists():
        with np.load(path) as z:
            return State.from_arrays({k: z[k] for k in z.files}), 0.0
    t0 = time.perf_counter()
    p = Params(P=P, a_d=4.0, domain=D, E=E_grow, seed=seed, dt=dt_grow)
    skin = SKIN_OVER_W * p.width
    run = _Run(p, skin)
    run.found()
    run.system.refresh()
    t = run.advance(0.0, t_end)
    if relax > 0:
        run = _Run.from_state(p.replace(E=1e4, integrator="rkc2", dt=1e-3), run.state, skin)
        t = run.advance(t, t + relax)
    run.state.compact()
    run.state.t = t
    np.savez(path, **run.state.to_arrays())
    return run.state, time.perf_counter() - t0


def window(P, D, seed, scene, name, kw, discard, length, every=0.25):
    p = Params(P=P, a_d=4.0, domain=D, E=1e4, seed=seed + 1000, integrator=name, **kw)
    run = _Run.from_state(p, copy_state(scene), SKIN_OVER_W * p.width)
    t = scene.t
    t = run.advance(t, t + discard)
    sizes = []
    w0 = time.perf_counter()
    t_end = t + length
    while t < t_end - 1e-9:
        t = run.advance(t, min(t + every, t_end))
        sizes.append(observe(P, p.width, run.state))
    wall = time.perf_counter() - w0
    return sizes, wall / length, run.integrator.stats()


def stats_of(sizes_frames, edges):
    s = np.concatenate(sizes_frames)
    counts, _, _ = histogram_sizes(s, edges)
    return {"mean": float(s.mean()), "amean": area_weighted_mean_size(s),
            "counts": counts.tolist(), "n": int(len(s))}


def common_displacements(f, ref, next_id, w):
    """|r - r_ref| / w of the agents present in both frames that existed in the scene
    (id < next_id): daughters' ids depend on the order of division events, which differs
    between step sizes."""
    old_f = f["id"] < next_id
    old_r = ref["id"] < next_id
    _, ia, ib = np.intersect1d(f["id"][old_f], ref["id"][old_r], return_indices=True)
    ia = np.flatnonzero(old_f)[ia]
    ib = np.flatnonzero(old_r)[ib]
    return np.hypot(f["x"][ia] - ref["x"][ib], f["y"][ia] - ref["y"][ib]) / w


def trajectory_error(P, D, seed, scene, name, kw, horizon, ref):
    p = Params(P=P, a_d=4.0, domain=D, E=1e4, seed=seed + 2000, integrator=name, **kw)
    run = _Run.from_state(p, copy_state(scene), SKIN_OVER_W * p.width)
    w0 = time.perf_counter()
    run.advance(scene.t, scene.t + horizon)
    wall = time.perf_counter() - w0
    f = run.state.frame()
    if ref is None:
        return f, wall, run.integrator.stats()
    d = common_displacements(f, ref, scene.next_id, p.width)
    return {"max": float(d.max()), "median": float(np.median(d)), "n_common": int(len(d)),
            "wall_per_time": wall / horizon, "steps": run.integrator.stats()["steps"],
            "rhs_evals": run.integrator.stats()["rhs_evals"], "N": int(len(f["id"]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--P", type=float, nargs="+", default=[0.5, 1.0, 1.5])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--discard", type=float, default=0.25)
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--horizon", type=float, default=0.05)
    ap.add_argument("--no-d150", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--append", action="store_true",
                    help="add windows to the existing json (no trajectory part)")
    ap.add_argument("--settings", nargs="+", default=None,
                    help="only these settings (labels as in the table, e.g. 'euler dt=0.0001')")
    ap.add_argument("--traj-only", action="store_true",
                    help="keep the windows of the json, redo the trajectory errors")
    args = ap.parse_args(argv)
    jpath = RESULTS / "work_precision.json"
    if args.table_only:
        write_outputs(json.loads(jpath.read_text()))
        return 0
    if args.threads:
        numba.set_num_threads(args.threads)
    SCENES.mkdir(parents=True, exist_ok=True)
    data = {"code_version": code_version(), "threads": numba.get_num_threads(),
            "args": vars(args), "scenes": {}, "windows": [], "trajectory": []}
    edges = log_bin_edges(10, 1e5)
    data["edges"] = edges.tolist()
    t_start = time.perf_counter()
    if args.append:  # more windows (other P / seeds / settings) into the existing json
        old = json.loads(jpath.read_text())
        old.setdefault("appended_runs", []).append({"args": vars(args),
                                                    "code_version": code_version()})
        data = old
    settings = [(n, kw) for n, kw in SETTINGS
                if args.settings is None or label(n, kw) in args.settings]
    if args.traj_only:
        old = json.loads(jpath.read_text())
        data.update(scenes=old["scenes"], windows=old["windows"], args=old["args"],
                    trajectory=[])
        data["args"]["traj_only_rerun"] = True
        t_start -= old.get("total_wall_s", 0.0)
    for P in ([] if args.traj_only else args.P):
        for seed in args.seeds:
            scene, wall = grow_scene(P, 40.0, seed, 1e4, 1e-4, 8.2)
            data["scenes"][f"P{P:g}_D40_seed{seed}"] = {"N": int(scene.n_alive),
                                                       "t": scene.t, "grow_wall_s": wall}
            print(f"scene P={P} seed={seed} N={scene.n_alive} ({wall:.0f} s)", file=sys.stderr)
            for name, kw in settings:
                sizes, wpt, st = window(P, 40.0, seed, scene, name, kw, args.discard,
                                        args.window)
                rec = {"P": P, "D": 40.0, "seed": seed, "setting": label(name, kw),
                       "name": name, **kw, "wall_per_time": wpt, "N": int(scene.n_alive),
                       "stats": {k: st[k] for k in ("steps", "rhs_evals", "rejected_steps",
                                                    "max_step_displacement",
                                                    "max_step_rotation",
                                                    "large_rotation_steps")},
                       **stats_of(sizes, edges)}
                data["windows"].append(rec)
                print(f"  {rec['setting']:22s} {wpt:7.2f} s/t  <s>={rec['mean']:.3f} "
                      f"<s>_A={rec['amean']:.2f} rej={st['rejected_steps']:.0f} "
                      f"[{time.perf_counter() - t_start:.0f} s]", file=sys.stderr, flush=True)
            jpath.write_text(json.dumps(data, indent=1))
    # short-horizon trajectory errors
    traj_cases = [] if args.append else [(1.0, 40.0, args.seeds[0], 2.5e-6)]
    if not (args.no_d150 or args.append):
        traj_cases.append((1.0, 150.0, 1, 5e-6))
    for P, D, seed, dt_ref in traj_cases:
        if D == 40.0:
            scene, _ = grow_scene(P, D, seed, 1e4, 1e-4, 8.2)
        else:
            scene, wall = grow_scene(P, D, seed, 1e3, 3e-4, 10.5, relax=0.1)
            data["scenes"].setdefault(f"P{P:g}_D150_seed{seed}", {
                "N": int(scene.n_alive), "t": scene.t, "grow_wall_s": wall})
        rpath = SCENES / f"ref_P{P:g}_D{D:g}_seed{seed}_h{args.horizon:g}_dt{dt_ref:g}.npz"
        if rpath.exists():
            with np.load(rpath) as z:
                ref = {k: z[k] for k in z.files}
            wall_ref = float(ref.pop("wall"))
        else:
            ref, wall_ref, _ = trajectory_error(P, D, seed, scene, "heun", {"dt": dt_ref},
                                                args.horizon, None)
            np.savez(rpath, wall=wall_ref, **{k: v for k, v in ref.items() if k != "_index"})
        print(f"traj ref P={P} D={D}: {wall_ref:.0f} s", file=sys.stderr, flush=True)
        for name, kw in SETTINGS:
            if D == 150.0 and name == "adaptive":
                continue  # ~2600 s per time unit at D = 150 (measured once, see the .md)
            r = trajectory_error(P, D, seed, scene, name, kw, args.horizon, ref)
            r.update(P=P, D=D, setting=label(name, kw), name=name, reference=f"heun dt={dt_ref:g}")
            data["trajectory"].append(r)
            print(f"  {r['setting']:22s} max {r['max']:.2e} med {r['median']:.2e} "
                  f"{r['wall_per_time']:.1f} s/t", file=sys.stderr, flush=True)
        jpath.write_text(json.dumps(data, indent=1))
    data["total_wall_s"] = data.get("total_wall_s", 0.0) * args.append + (
        time.perf_counter() - t_start)
    jpath.write_text(json.dumps(data, indent=1))
    write_outputs(data)
    return 0


def summarise(data):
    """Per (P, setting): mean wall/time, paired error vs the Richardson reference +- stderr,
    statistical uncertainty (stderr over scenes) of the observable."""
    wins = data["windows"]
    out = []
    for P in sorted({r["P"] for r in wins}):
        by = {}
        for r in wins:
            if r["P"] == P:
                by.setdefault(r["setting"], {})[r["seed"]] = r
        a, b = (by[label(*REF_PAIR[0])], by[label(*REF_PAIR[1])])
        seeds = sorted(set(a) & set(b))
        ref = {s: {k: 2 * b[s][k] - a[s][k] for k in ("mean", "amean")} for s in seeds}
        for setting, rs in by.items():
            ss = [s for s in seeds if s in rs]
            row = {"P": P, "setting": setting, "n_seeds": len(ss),
                   "wall_per_time": float(np.mean([rs[s]["wall_per_time"] for s in ss])),
                   "rhs_per_time": float(np.mean([rs[s]["stats"]["rhs_evals"] for s in ss]))
                   / (data["args"]["discard"] + data["args"]["window"]),
                   "rejected": float(np.sum([rs[s]["stats"]["rejected_steps"] for s in ss])),
                   "max_rot": float(np.max([rs[s]["stats"]["max_step_rotation"] for s in ss]))}
            for k in ("mean", "amean"):
                vals = np.array([rs[s][k] for s in ss])
                d = vals - np.array([ref[s][k] for s in ss])
                n = len(ss)
                row[k] = float(vals.mean())
                row[f"{k}_stat"] = float(vals.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
                row[f"{k}_err"] = float(d.mean())
                row[f"{k}_err_se"] = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
            # p(s): total-variation distance of the pooled histograms to the finest Euler
            cnt = np.sum([rs[s]["counts"] for s in ss], axis=0).astype(float)
            cref = np.sum([b[s]["counts"] for s in ss], axis=0).astype(float)
            row["ps_tv"] = float(0.5 * np.abs(cnt / cnt.sum() - cref / cref.sum()).sum())
            out.append(row)
    return out


def write_outputs(data):
    rows = summarise(data)
    lines = ["# Work-precision study of the integrators (work_precision.py)", "",
             f"code {data['code_version']}, threads {data['threads']}, E = 1e4, a_d = 4. "
             f"Windows: restore a full D = 40 disk at t = 8.2, discard "
             f"{data['args']['discard']}, measure {data['args']['window']} time units "
             f"(snapshots every 0.25, growth on), seeds {data['args']['seeds']}. Reference = "
             "Richardson extrapolation of Euler dt = 5e-5 and 2.5e-5 per scene. err = mean "
             "paired difference to it +- its standard error over seeds; stat = standard error "
             "of the observable over seeds (independent scenes). p(s) TV = total-variation "
             "distance of the pooled size histogram to that of Euler 2.5e-5. Shared machine: "
             "wall times are upper bounds.", "",
             *(["Appended windows (--append): " + "; ".join(
                 f"P {a['args']['P']} settings {a['args']['settings']} with code "
                 f"{a['code_version']}" for a in data["appended_runs"]), ""]
               if data.get("appended_runs") else []),
             "| P | setting | wall s / time unit | rhs / time unit | <s> | err <s> | stat <s> "
             "| <s>_A | err <s>_A | stat <s>_A | p(s) TV | rejected | max rot/step |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['P']:g} | {r['setting']} | {r['wall_per_time']:.2f} | "
            f"{r['rhs_per_time']:.0f} | {r['mean']:.3f} | {r['mean_err']:+.3f} ± "
            f"{r['mean_err_se']:.3f} | {r['mean_stat']:.3f} | {r['amean']:.2f} | "
            f"{r['amean_err']:+.2f} ± {r['amean_err_se']:.2f} | {r['amean_stat']:.2f} | "
            f"{r['ps_tv']:.3f} | {r['rejected']:.0f} | {r['max_rot']:.3f} |")
    if data["trajectory"]:
        lines += ["", f"Short-horizon trajectory error after {data['args']['horizon']} time "
                  "units from the scene (growth on), |r - r_ref| / w over common ids:", "",
                  "| P | D | N | setting | reference | max | median | wall s / time unit "
                  "| steps | rhs evals |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in data["trajectory"]:
            lines.append(f"| {r['P']:g} | {r['D']:g} | {r['N']} | {r['setting']} | "
                         f"{r['reference']} | {r['max']:.2e} | {r['median']:.2e} | "
                         f"{r['wall_per_time']:.1f} | {r['steps']:.0f} | {r['rhs_evals']:.0f} |")
    if data.get("d150_guarded"):
        lines += ["", "D = 150 again with the RKC rotation guard (ROTATION_GUARD = 0.5 rad: a step "
                  "turning an agent further is rejected and halved), same scene and reference:",
                  "", "| setting | max | median | wall s / time unit | steps | rhs evals |",
                  "|---|---|---|---|---|---|"]
        for r in data["d150_guarded"]:
            lines.append(f"| {r['setting']} | {r['max']:.2e} | {r['median']:.2e} | "
                         f"{r['wall_per_time']:.1f} | {r['steps']:.0f} | {r['rhs_evals']:.0f} |")
    lines += ["", "adaptive at D = 150 is not in the table: one run of rtol = 0.01 cost 2581 s "
              "per time unit (stiffness-limited, ~50 % rejected steps), measured in the first "
              "run of this script (whose D = 150 errors were discarded: ids were matched "
              "across division events)."]
    if "total_wall_s" in data:
        lines += ["", f"Total wall time of the study: {data['total_wall_s']:.0f} s."]
    (RESULTS / "work_precision.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    plot(rows, data)


def plot(rows, data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    names = sorted({r["setting"].split()[0] for r in rows})
    colors = dict(zip(names, plt.cm.tab10.colors, strict=False))
    for r in rows:
        c = colors[r["setting"].split()[0]]
        m = {0.5: "o", 1.0: "s", 1.5: "^"}.get(r["P"], "x")
        for ax, k in ((axes[0], "mean"), (axes[1], "amean")):
            e, se = abs(r[f"{k}_err"]), r[f"{k}_err_se"]
            ax.errorbar(r["wall_per_time"], e, yerr=[[min(se, 0.999 * e)], [se]], fmt=m,
                        color=c)
    for ax, k, t in ((axes[0], "mean", "|err <s>|"), (axes[1], "amean", "|err <s>_A|")):
        stat = np.nanmean([r[f"{k}_stat"] for r in rows])
        ax.axhline(stat, color="k", ls="--", lw=1, label="stat. uncertainty (window)")
        ax.axhline(stat / 5, color="k", ls=":", lw=1, label="1/5 of it")
        ax.set(xscale="log", yscale="log", xlabel="wall s per time unit (D = 40)",
               ylabel=t + "  (o P=0.5, s P=1, ^ P=1.5)")
        ax.set_ylim(1e-3, None)
    for name, c in colors.items():
        axes[0].plot([], [], "o", color=c, label=name)
    axes[0].legend(fontsize=7)
    for r in data["trajectory"]:
        c = colors[r["name"]]
        axes[2].plot(r["wall_per_time"], r["max"], "o" if r["D"] == 40 else "D", color=c)
    axes[2].set(xscale="log", yscale="log", xlabel="wall s per time unit",
                ylabel="max |r - r_ref| / w after 0.05 (o D=40, ◆ D=150)")
    fig.tight_layout()
    fig.savefig(RESULTS / "work_precision.png", dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
