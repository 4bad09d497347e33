"""Calibration of the contact stiffness E (shared/MODEL.md, "Contact forces").

Target: the median overlap in the central third (r < D/6) of a full colony of diameter
D = 150 (P = 1, a_d = 4) is about 5 % of the width w.

Measured per E, over the stationary snapshots (after the disk is full):
- ``pair``: median overlap delta of all overlapping pairs with both centres in r < D/6
  (from :func:`microdomains.contact.separation_pairs` on the neighbour-list pairs);
- ``agent``: median of the per-agent max overlap (the trajectory's ``overlap``) in r < D/6.

Protocols:
- ``exact`` (default): the production simulation from one founder to ``t_end`` with the
  integrator given (``--integrator``, ``--dt``; default Euler dt = 1e-4, which is unstable at
  D >= 80, see the step columns; ``--integrator rkc1 --dt 1e-3`` is the production setting);
  the stationary window is t >= t_end - window. ``--save-scene`` stores the final state
  (benchmarks/results/wp_scenes/, reused by work_precision_d150.py).
- ``fast`` (``--fast``): grow the colony with softer contacts (E = 1e3, dt = 3e-4) to
  t_end, then switch to the target E (dt = 1e-4) and relax ``--relax`` time units with growth
  on before measuring (mechanical relaxation is fast compared with growth; used when the
  exact run is too expensive; say so when quoting it).

Usage: python benchmarks/calibrate_E.py [--domain 150] [--E 1e4 ...] [--fast]
Writes benchmarks/results/calibrate_E.md + .json (results are appended per run key).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numba
import numpy as np

from microdomains.contact import separation_pairs
from microdomains.provenance import atomic_path, code_version
from microdomains.sim import Params
from microdomains.sim.neighbours import NeighbourList
from microdomains.sim.run import _Run

RESULTS = Path(__file__).resolve().parent / "results"


def central_overlaps(P, w, x, y, theta, length, overlap, domain):
    """(pair overlaps, agent overlaps) of agents with r < D/6."""
    inner = np.hypot(x, y) < domain / 6.0
    alive = inner.astype(np.int64)
    nl = NeighbourList(w, 0.0)
    nl.build(x, y, length, alive)
    i, j = nl.pairs()
    sep = separation_pairs(P, w, x, y, theta, length, i.astype(np.int64), j.astype(np.int64))
    pair = -sep[sep < 0]
    return pair, overlap[inner]


def measure_run(run: _Run, t0: float, t1: float, every: float) -> dict:
    pairs, agents, ns = [], [], []
    t = t0
    p = run.params
    while t < t1 - 1e-9:
        t = run.advance(t, min(t + every, t1))
        run.system.refresh()
        _, _, _, ov = run.system.rhs()
        s = run.state
        a, b = central_overlaps(p.P, p.width, s.x, s.y, s.theta, s.length, ov.copy(), p.domain)
        pairs.append(a)
        agents.append(b)
        ns.append(s.n_alive)
    pair = np.concatenate(pairs)
    agent = np.concatenate(agents)
    return {"median_pair_overlap_over_w": float(np.median(pair)) / p.width,
            "median_agent_overlap_over_w": float(np.median(agent)) / p.width,
            "n_pairs": int(len(pair)), "n_agent_samples": int(len(agent)),
            "N_mean": float(np.mean(ns)), "frames": len(ns)}


def scene_file(P: float, domain: float, E: float, seed: int) -> Path:
    """Where --save-scene stores the final state of a run (State.to_arrays, npz)."""
    return RESULTS / "wp_scenes" / f"P{P:g}_D{domain:g}_E{E:g}_seed{seed}.npz"


def calibrate(E: float, domain: float, t_end: float, window: float, fast: bool,
              relax: float, seed: int, dt: float = 1e-4, integrator: str = "euler",
              P: float = 1.0, save_scene: bool = False) -> dict:
    skin = 0.4 * math.sqrt(2.0 / 4.0)
    target = Params(P=P, a_d=4.0, domain=domain, E=E, seed=seed, dt=dt,
                    integrator=integrator)
    t_start = time.perf_counter()
    if fast:
        grow = target.replace(E=1e3, dt=3e-4)
        run = _Run(grow, skin)
        run.found()
        run.system.refresh()
        t = run.advance(0.0, t_end)
        state = run.state
        run = _Run.from_state(target, state, skin)
        t = run.advance(t, t + relax)
        res = measure_run(run, t, t + window, window / 4)
    else:
        run = _Run(target, skin)
        run.found()
        run.system.refresh()
        t = run.advance(0.0, t_end - window)
        res = measure_run(run, t, t_end, window / 4)
    st = run.integrator.stats()
    res.update({f"step_{k}": st[k] for k in ("max_step_displacement", "max_step_rotation",
                                             "large_rotation_steps", "steps")})
    if save_scene:
        path = scene_file(P, domain, E, seed)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = run.state
        state.compact()
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **state.to_arrays())
        res["scene"] = str(path.relative_to(RESULTS))
    res.update(integrator=integrator, P=P)
    res.update(E=E, dt=dt, domain=domain, t_end=t_end, protocol="fast" if fast else "exact",
               relax=relax if fast else 0.0, seed=seed,
               wall_s=time.perf_counter() - t_start, threads=numba.get_num_threads())
    return res


def write_table(data: dict) -> None:
    lines = ["# Calibration of E (calibrate_E.py)", "",
             "Median overlap / w in the central third (r < D/6) of a full colony, P = 1, "
             "a_d = 4, integrating at the target E (integrator column). Target: ~0.05 at D = 150. "
             "Step columns: the "
             "largest displacement (units of w) and rotation (rad) of any agent in one step, "
             "and the fraction of steps turning some agent by > 0.05 rad (Euler chatter / "
             "instability; '-' = not recorded). Wall times are of the code and thread count "
             "of their row: rows of different code versions are not a speed comparison.", "",
             "| protocol | seed | D | E | integrator | dt | t_end | N | pair median "
             "| agent median | pairs | max step / w | max step rad | steps > 0.05 rad | wall s "
             "| threads | code |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    w = math.sqrt(0.5)
    for r in data["runs"].values():
        if "step_steps" in r:
            st = (f"{r['step_max_step_displacement'] / w:.3f} | "
                  f"{r['step_max_step_rotation']:.3f} | "
                  f"{r['step_large_rotation_steps'] / r['step_steps']:.2%}")
        else:
            st = "- | - | -"
        lines.append(f"| {r['protocol']} | {r.get('seed', 1)} | {r['domain']:g} | {r['E']:g} | "
                     f"{r.get('integrator', 'euler')} | {r.get('dt', 1e-4):g} | {r['t_end']:.2f} | "
                     f"{r['N_mean']:.0f} | {r['median_pair_overlap_over_w']:.4f} | "
                     f"{r['median_agent_overlap_over_w']:.4f} | {r['n_pairs']} | {st} | "
                     f"{r['wall_s']:.0f} | {r.get('threads', '-')} | "
                     f"{r.get('code_version', '-')} |")
    (RESULTS / "calibrate_E.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=float, default=150.0)
    ap.add_argument("--E", type=float, nargs="+", default=[1e4])
    ap.add_argument("--t-end", type=float, default=None,
                    help="default: ln(N_full) + 1.5, N_full = (pi D^2/4) / 1.5")
    ap.add_argument("--window", type=float, default=0.5, help="stationary window measured")
    ap.add_argument("--fast", action="store_true")
    ap.add_argument("--relax", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dt", type=float, default=1e-4, help="step at the target E")
    ap.add_argument("--integrator", default="euler", help="integrator at the target E")
    ap.add_argument("--P", type=float, default=1.0, help="pointiness (calibration: 1)")
    ap.add_argument("--save-scene", action="store_true",
                    help="store the final state in results/wp_scenes/")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--table-only", action="store_true", help="rewrite the table from the json")
    args = ap.parse_args(argv)
    if args.table_only:
        write_table(json.loads((RESULTS / "calibrate_E.json").read_text()))
        return 0
    if args.threads:
        numba.set_num_threads(args.threads)
    n_full = math.pi * args.domain**2 / 4 / 1.5
    t_end = args.t_end or math.log(n_full) + 1.5
    RESULTS.mkdir(parents=True, exist_ok=True)
    jpath = RESULTS / "calibrate_E.json"
    data = json.loads(jpath.read_text()) if jpath.exists() else {"runs": {}}
    for E in args.E:
        r = calibrate(E, args.domain, t_end, args.window, args.fast, args.relax, args.seed,
                      args.dt, args.integrator, args.P, args.save_scene)
        r["code_version"] = code_version()
        key = f"{r['protocol']}-D{args.domain:g}-E{E:g}-dt{args.dt:g}-seed{args.seed}"
        if args.integrator != "euler" or args.P != 1.0:
            key += f"-{args.integrator}-P{args.P:g}"
        data["runs"][key] = r
        print(json.dumps(r), flush=True)
    jpath.write_text(json.dumps(data, indent=1))
    write_table(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
