"""Control of issue 9: what the continuous two-point contact manifold changes against a single
closest-point contact (``Params.contact = "single_point"``: the deepest manifold point alone).

Claim under test (issue 9, measured there with a minimal single-point reference kernel):
explicit Euler near its stability limit biases the microdomain observables (mean cluster size
-6 %) because the single-point torque of two nearly parallel rods flips sign as their relative
angle passes zero, and Euler chatters across that kink with an amplitude ~ dt * Omega, the size
of the 0.05 rad clustering tolerance. The two-point manifold has no such kink
(``tests/test_contact.py::test_single_point_torque_jumps_through_parallel...``).

Measured (everything by this script): the restored full D = 40 disks of work_precision.py
(P = 1, a_d = 4, E = 1e4, seeds --seeds, t = 8.2; grown there with the manifold contact), then
per contact model and integrator setting one window: discard --discard, measure --window time
units, snapshots every 0.25, growth on. Per window: <s>, <s>_A, A10 (area fraction in clusters
s > 10), the largest rotation of one step and the number of steps turning an agent by more than
0.05 rad. Per contact model: the step-size effect d(obs) = obs(setting) - obs(euler dt_fine),
paired by seed, mean +- standard error over seeds; between models: single - manifold at the
finest Euler step, paired by seed.

Usage: python benchmarks/contact_control.py [--contact manifold single_point] [--threads 1]
       python benchmarks/contact_control.py --table-only
(--contact: run only these models and merge into the json; two processes with one model each
use the two cores.) Writes results/contact_control.md + .json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from work_precision import grow_scene, observe  # noqa: E402

from microdomains.figures.workprecision import CONTACT_FINE, summarise_contact  # noqa: E402
from microdomains.provenance import code_version  # noqa: E402
from microdomains.sim import Params  # noqa: E402
from microdomains.sim.run import _Run  # noqa: E402
from microdomains.sim.state import State  # noqa: E402
from microdomains.stats import area_weighted_mean_size  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SKIN_OVER_W = 0.4
E = 1.0e4
D = 40.0
P = 1.0
#: the integrator settings per contact model; the last Euler step is the fine reference
SETTINGS = [("euler", 1.0e-4), ("euler", 5.0e-5), ("euler", 2.5e-5), ("rkc1", 1.0e-3)]
FINE = ("euler", 2.5e-5)
CONTACTS = ("manifold", "single_point")
#: snapshot interval inside a window (time units)
EVERY = 0.25
#: clusters larger than this (in newborn areas) count in the tail weight A10
TAIL = 10.0


def _label(name: str, dt: float) -> str:
    return f"{name} dt={dt:g}"


def run_window(scene: State, seed: int, contact: str, name: str, dt: float, discard: float,
               length: float) -> dict:
    p = Params(P=P, a_d=4.0, domain=D, E=E, seed=seed + 1000, integrator=name, dt=dt,
               contact=contact)
    run = _Run.from_state(p, State.from_arrays(scene.to_arrays()), SKIN_OVER_W * p.width)
    t = run.advance(scene.t, scene.t + discard)
    w0 = time.perf_counter()
    sizes = []
    t_end = t + length
    while t < t_end - 1e-9:
        t = run.advance(t, min(t + EVERY, t_end))
        sizes.append(observe(P, p.width, run.state))
    wall = time.perf_counter() - w0
    s = np.concatenate(sizes)
    st = run.integrator.stats()
    return {"seed": seed, "contact": contact, "setting": _label(name, dt), "name": name,
            "dt": dt, "mean": float(s.mean()), "amean": float(area_weighted_mean_size(s)),
            "a10": float(s[s > TAIL].sum() / s.sum()), "n_clusters": int(len(s)),
            "wall_per_time": wall / length, "steps": st["steps"],
            "rhs_evals": st["rhs_evals"], "rejected_steps": st["rejected_steps"],
            "max_step_rotation": st["max_step_rotation"],
            "large_rotation_steps": st["large_rotation_steps"], "N": int(scene.n_alive)}


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".part")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _effect(rows: list[dict], key: str, a: tuple, b: tuple) -> tuple[float, float, int]:
    """mean +- standard error over seeds of window(a)[key] - window(b)[key], a and b =
    (contact, setting), paired by seed."""
    by = {(r["contact"], r["setting"], r["seed"]): r[key] for r in rows}
    seeds = sorted({r["seed"] for r in rows})
    d = np.array([by[(*a, s)] - by[(*b, s)] for s in seeds
                  if (*a, s) in by and (*b, s) in by])
    if len(d) == 0:
        return float("nan"), float("nan"), 0
    se = float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")
    return float(d.mean()), se, len(d)


def write_outputs(data: dict) -> None:
    rows = data["windows"]
    fine = _label(*FINE)
    assert fine == CONTACT_FINE, (fine, CONTACT_FINE)
    summary = summarise_contact(data)  # the figure's numbers; the table adds <s>_A and A10
    lines = [
        "# Contact-model control: two-point manifold vs single closest point "
        "(contact_control.py)", "",
        f"codes {', '.join(sorted(set(data['code_versions'])))}; P = {P:g}, D = {D:g}, "
        f"a_d = 4, E = {E:g}; scenes = the full disks of work_precision.py (seeds "
        f"{sorted({r['seed'] for r in rows})}, t = 8.2, grown with the manifold contact); "
        f"per window: discard {data['args']['discard']:g}, measure "
        f"{data['args']['window']:g} time units, snapshots every {EVERY:g}, growth on. "
        "'dt effect' = setting minus Euler dt = 2.5e-5 of the same contact model, paired by "
        "seed (mean +- standard error over seeds); 'large-rotation steps' = steps that turn "
        "some agent by more than 0.05 rad (the clustering tolerance). "
        f"Threads {data['threads']}; wall times from a shared machine.", "",
        "| contact | setting | wall s / time unit | <s> | dt effect <s> | <s>_A "
        "| dt effect <s>_A | A10 | dt effect A10 | max rot/step | large-rotation steps "
        "/ time unit | rejected |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        contact, lab = s["contact"], s["setting"]
        sel = [r for r in rows if r["contact"] == contact and r["setting"] == lab]
        cells = []
        for key, fmt in (("mean", ".3f"), ("amean", ".2f"), ("a10", ".4f")):
            m = np.mean([r[key] for r in sel])
            d, se, _ = _effect(rows, key, (contact, lab), (contact, fine))
            eff = "(ref)" if lab == fine else f"{d:+{fmt}} ± {se:{fmt[:-1]}f}"
            cells.append(f"{m:{fmt}} | {eff}")
        lines.append(
            f"| {contact} | {lab} | {s['wall_per_time']:.2f} | {' | '.join(cells)} | "
            f"{s['max_rot']:.3f} | {s['large_rot_per_time']:.0f} | "
            f"{sum(r['rejected_steps'] for r in sel):.0f} |")
    lines += ["", "Contact model effect at the fine Euler step (single_point - manifold, "
              "paired by seed):", ""]
    for key in ("mean", "amean", "a10"):
        d, se, n = _effect(rows, key, ("single_point", fine), ("manifold", fine))
        lines.append(f"- {key}: {d:+.4g} ± {se:.2g} ({n} seeds)")
    lines += ["", f"Total wall time of the windows: {data['total_wall_s']:.0f} s."]
    _write_atomic(RESULTS / "contact_control.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--contact", nargs="+", default=list(CONTACTS), choices=CONTACTS)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--discard", type=float, default=0.25)
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    jpath = RESULTS / "contact_control.json"
    if args.table_only:
        write_outputs(json.loads(jpath.read_text()))
        return 0
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    t0 = time.perf_counter()
    rows = []
    for seed in args.seeds:
        scene, _ = grow_scene(P, D, seed, E, 1e-4, 8.2)
        observe(P, Params(a_d=4.0).width, scene)  # compile the clustering outside the timing
        for contact in args.contact:
            for name, dt in SETTINGS:
                r = run_window(scene, seed, contact, name, dt, args.discard, args.window)
                rows.append(r)
                print(f"seed {seed} {contact:12s} {r['setting']:16s} <s>={r['mean']:.3f} "
                      f"A10={r['a10']:.4f} {r['wall_per_time']:.1f} s/t "
                      f"[{time.perf_counter() - t0:.0f} s]", file=sys.stderr, flush=True)
    # merge with the other model's windows (a second process) through the json
    data = json.loads(jpath.read_text()) if jpath.exists() else {}
    same = data.get("args", {}) | {"contact": None} == vars(args) | {"contact": None}
    keep = [r for r in data.get("windows", []) if same and r["contact"] not in args.contact]
    versions = data.get("code_versions", []) if keep else []
    data = {"args": vars(args) | {"contact": list(CONTACTS)}, "threads": args.threads,
            "code_versions": sorted(set(versions) | {code_version()}),
            "windows": keep + rows,
            "total_wall_s": (data.get("total_wall_s", 0.0) if keep else 0.0)
            + time.perf_counter() - t0}
    _write_atomic(jpath, json.dumps(data, indent=1))
    write_outputs(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
