"""OpenMP settings of a two-thread cell, and the force evaluations that stall inside steps.

Why: a D = 150 force evaluation on two threads ran ~1.8x faster than on one in isolation
(bench_sim.py, 'rhs'), whole production steps much less ('in step'). Timing every force
evaluation inside the steps shows what is lost: calls that take far longer than the median
(stalls). The OpenMP variables (``OMP_WAIT_POLICY=ACTIVE``: the worker spins instead of
sleeping; ``OMP_PROC_BIND=true``: threads pinned to cores) must be set before the threading
layer starts, so every configuration runs in its own process.

Measured, per scene (the grown D = 150 production scene GROWN_D150 and the packed P = 1,
D = 150 scene of bench_sim.py): for each configuration (CONFIGS) a fresh process restores
the scene, warms up WARMUP_STEPS production steps, then times BLOCKS blocks of STEPS steps,
each from a copy of the same state (identical work: the final states are compared bit for
bit across configurations). The
configurations alternate over ROUNDS rounds (this machine's speed drifts by ~10 % over
minutes). Per configuration: the fastest block, the median block, the speedup over one thread
(fastest / fastest, and the median over rounds of the per-round ratio of median blocks), and
the force evaluations that took more than SLOW_FACTOR x the median call (their number and
their excess time as a share of all force-evaluation time).

Outcome (results/wait_policy.md; runs 1-4 before, run 5 after the fix): the stalls (5-13 % of
the calls, 41-54 % of the 20 after each of rkc1's spectral refreshes) came from
``np.linalg.norm`` in ``spectral_estimate``: the BLAS call woke OpenBLAS's threads, whose
spinning competed with numba's worker. With a serial
reduction there (integrators.py) 1-2 % of the calls stall and two-thread steps run 1.73-1.78x
one thread (grown scene), 1.53-1.62x (packed). ACTIVE was never slower and faster in nine of
ten comparisons: ``microdomains simulate`` sets it for runs on >= 2 threads
(``microdomains._jit.configure_threads``). Binding gave nothing consistent. A first in-process
comparison had overstated ACTIVE: the spinning worker slowed the one-thread blocks beside it,
hence one process per configuration.

Usage: python benchmarks/wait_policy.py [--rounds 3] [--table-only]. Writes
benchmarks/results/wait_policy.md and .json; each run keeps the earlier runs' speedups
(``history``, table "Every run so far"). Needs both cores (run nothing beside it).
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_sim import (  # noqa: E402
    GROWN_D150,
    RESULTS,
    prepared_run,
    production_params,
    restored_run,
)

from microdomains.provenance import atomic_path, code_version  # noqa: E402

WARMUP_STEPS = 3
STEPS = 30
BLOCKS = 3
ROUNDS = 3
#: a force evaluation slower than this many times the median call counts as stalled
SLOW_FACTOR = 1.5
#: calls counted as "right after a spectral refresh" (rkc1's Lanczos estimate)
AFTER_REFRESH = 20
#: (label, threads, OpenMP environment: {} = the library defaults)
CONFIGS = [("1 thread", 1, {}), ("2 threads, default wait", 2, {}),
           ("2 threads, ACTIVE", 2, {"OMP_WAIT_POLICY": "ACTIVE"}),
           ("2 threads, bound to cores", 2, {"OMP_PROC_BIND": "true", "OMP_PLACES": "cores"})]
#: the variables a configuration may set (cleared from the inherited environment first)
OMP_VARIABLES = ("OMP_WAIT_POLICY", "OMP_PROC_BIND", "OMP_PLACES", "GOMP_SPINCOUNT")


def child(scene: Path, threads: int) -> dict:
    """One configuration in this process: time BLOCKS blocks of STEPS steps (see module)."""
    import numba

    import microdomains.sim.integrators as integ_mod
    import microdomains.sim.system as system_mod

    numba.set_num_threads(threads)
    run = restored_run(production_params(1.0, 150.0), scene)
    run.advance(run.state.t, 1e9, max_steps=WARMUP_STEPS)
    start = copy.deepcopy(run)
    calls: list[float] = []
    # (call index within its step, list rebuilt before it, calls since the last spectral
    # refresh of rkc1: the Lanczos estimate every RHO_REFRESH_STEPS steps)
    where: list[tuple[int, bool, int]] = []
    pos = {"k": 0, "builds": -1, "since_rho": 10**6}
    inner = system_mod.velocities
    inner_step = integ_mod.RKC1.step
    inner_rho = integ_mod.spectral_estimate

    def rho(*args, **kw):
        pos["since_rho"] = 0
        return inner_rho(*args, **kw)

    def timed(*args, **kw):
        nlist = args[9]
        t0 = time.perf_counter()
        out = inner(*args, **kw)
        calls.append(time.perf_counter() - t0)
        where.append((pos["k"], nlist.n_builds != pos["builds"], pos["since_rho"]))
        pos["k"] += 1
        pos["since_rho"] += 1
        pos["builds"] = nlist.n_builds
        return out

    def step(self, *args, **kw):
        pos["k"] = 0
        return inner_step(self, *args, **kw)

    system_mod.velocities = timed
    integ_mod.RKC1.step = step
    integ_mod.spectral_estimate = rho
    blocks, evals, block_calls, block_where = [], 0, [], []
    for _ in range(BLOCKS):
        r = copy.deepcopy(start)
        calls.clear()
        where.clear()
        e0 = r.integrator.stats()["rhs_evals"]
        t0 = time.perf_counter()
        r.advance(r.state.t, 1e9, max_steps=STEPS)
        blocks.append(time.perf_counter() - t0)
        evals = int(r.integrator.stats()["rhs_evals"] - e0)
        block_calls.append(np.array(calls))
        block_where.append(np.array(where))
    fastest = int(np.argmin(blocks))
    c = block_calls[fastest]  # the calls of the fastest block
    med = float(np.median(c))
    slow = c > SLOW_FACTOR * med
    k, rebuilt = block_where[fastest][:, 0], block_where[fastest][:, 1].astype(bool)
    since = block_where[fastest][:, 2]
    order = np.argsort(r.state.id)
    final = np.concatenate([r.state.x[order], r.state.y[order], r.state.theta[order]])
    return {"threads": threads, "omp": {k: os.environ[k] for k in OMP_VARIABLES if k in os.environ},
            "blocks_s": blocks, "rhs_evals": evals, "agents": int(r.state.n_alive),
            "median_call_ms": med * 1e3, "slow_calls": int(slow.sum()), "calls": int(len(c)),
            "slow_excess_share": float((c[slow] - med).sum() / c.sum()),
            # where the stalls fall: the first call of a step (after the events and the
            # reallocation of the scratch arrays), a call right after a list rebuild, the rest
            "stall_rate_first_call": float(slow[k == 0].mean()),
            "stall_rate_after_rebuild": float(slow[rebuilt & (k > 0)].mean())
            if np.any(rebuilt & (k > 0)) else float("nan"),
            "stall_rate_other_calls": float(slow[~rebuilt & (k > 0)].mean()),
            "stall_rate_after_refresh": float(slow[since < AFTER_REFRESH].mean())
            if np.any(since < AFTER_REFRESH) else float("nan"),
            "stall_rate_later": float(slow[since >= AFTER_REFRESH].mean())
            if np.any(since >= AFTER_REFRESH) else float("nan"),
            "final_state_sha1": hashlib.sha1(final.tobytes()).hexdigest()}


def measure(scene: Path, rounds: int) -> dict:
    runs: dict[str, list[dict]] = {label: [] for label, _, _ in CONFIGS}
    for rnd in range(rounds):
        for label, threads, omp in CONFIGS:
            env = {k: v for k, v in os.environ.items() if k not in OMP_VARIABLES} | omp
            out = subprocess.run([sys.executable, __file__, "--child", str(scene), str(threads)],
                                 env=env, check=True, capture_output=True, text=True).stdout
            runs[label].append(json.loads(out.strip().splitlines()[-1]))
            print(f"  round {rnd + 1}/{rounds} {label}: blocks "
                  f"{', '.join(f'{b:.2f}' for b in runs[label][-1]['blocks_s'])} s", flush=True)
    base = runs[CONFIGS[0][0]]
    rows = []
    for label, _, _ in CONFIGS:
        rs = runs[label]
        fastest = min(min(r["blocks_s"]) for r in rs)
        per_round = [np.median(b["blocks_s"]) / np.median(r["blocks_s"])
                     for b, r in zip(base, rs, strict=True)]
        rows.append({"config": label, "fastest_s": fastest,
                     "median_s": float(np.median([np.median(r["blocks_s"]) for r in rs])),
                     "speedup_fastest": min(min(b["blocks_s"]) for b in base) / fastest,
                     "speedup_per_round_median": float(np.median(per_round)),
                     "per_round": per_round,
                     "slow_calls": [r["slow_calls"] for r in rs], "calls": rs[0]["calls"],
                     "slow_excess_share": [r["slow_excess_share"] for r in rs],
                     **{f"stall_rate_{w}": float(np.nanmean([r[f"stall_rate_{w}"] for r in rs]))
                        for w in ("first_call", "after_rebuild", "other_calls",
                                  "after_refresh", "later")},
                     "median_call_ms": [r["median_call_ms"] for r in rs],
                     "rhs_evals": rs[0]["rhs_evals"], "agents": rs[0]["agents"]})
    hashes = {r["final_state_sha1"] for rs in runs.values() for r in rs}
    return {"rows": rows, "identical": len(hashes) == 1, "runs": runs}


def summary(data: dict) -> dict:
    """One run in a line per scene and configuration: the speedups over one thread."""
    def stalls(r):  # share of stalled calls (over rounds), and among those after a refresh
        share = float(np.mean(r["slow_calls"])) / r["calls"]
        return [share, r.get("stall_rate_after_refresh", float("nan"))]

    return {"code_version": data["meta"]["code_version"],
            "scenes": {scene: {r["config"]: [r["speedup_fastest"], r["speedup_per_round_median"],
                                             *stalls(r)]
                               for r in res["rows"]} for scene, res in data["scenes"].items()}}


def with_history(data: dict, previous: dict | None) -> dict:
    """``data`` with ``history``: the summaries of every earlier run (the previous json's
    history plus the previous run itself), oldest first: this machine's speed changes from
    run to run, so a setting is judged over all of them."""
    history = []
    if previous:
        history = list(previous.get("history", [])) + [summary(previous)]
    return {**data, "history": history}


def write(data: dict) -> None:
    m = data["meta"]
    L = ["# OpenMP wait policy of a two-thread cell (wait_policy.py)", "",
         f"code {m['code_version']}; production rkc1 steps (dt = 1e-3, E = 1.8e5), {STEPS} steps "
         f"per block from a copy of the same state after {WARMUP_STEPS} warm-up steps, "
         f"{BLOCKS} blocks per process, one process per configuration, {m['rounds']} rounds "
         "alternating the configurations; load average (1 min) "
         f"{m['load_start']:.2f} at the start, {m['load_end']:.2f} at the end; wall time "
         f"{m['wall_s']:.0f} s. 'stalled calls': force evaluations of the fastest block slower "
         f"than {SLOW_FACTOR} x its median call, per round; 'stall share': their time beyond "
         "the median, as a share of all force-evaluation time; the last column: the share of "
         "calls that stalled among the first calls of a step (after the events and the "
         "reallocation of the scratch arrays), the calls right after a neighbour-list "
         "rebuild, and all other calls; and among the calls right after rkc1's spectral "
         "(Lanczos) refresh against the later ones (means over rounds).", ""]
    for scene, res in data["scenes"].items():
        r0 = res["rows"][0]
        L += [f"## {scene}: N = {r0['agents']}, {r0['rhs_evals']} force evaluations per block; "
              "final states bit-identical across configurations: "
              f"{'yes' if res['identical'] else 'NO'}", "",
              "| configuration | fastest block s | median block s | speedup (fastest) | "
              "speedup (median of rounds) | per round | median call ms | stalled calls | "
              "stall share | stalled: first call of a step / after a rebuild / other | "
              f"stalled: the {AFTER_REFRESH} calls after a spectral refresh / later |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in res["rows"]:
            L.append(f"| {r['config']} | {r['fastest_s']:.3f} | {r['median_s']:.3f} | "
                     f"{r['speedup_fastest']:.2f} | {r['speedup_per_round_median']:.2f} | "
                     f"{', '.join(f'{v:.2f}' for v in r['per_round'])} | "
                     f"{', '.join(f'{v:.2f}' for v in r['median_call_ms'])} | "
                     f"{', '.join(str(v) for v in r['slow_calls'])} of {r['calls']} | "
                     f"{', '.join(f'{v:.0%}' for v in r['slow_excess_share'])} | "
                     f"{r['stall_rate_first_call']:.0%} / {r['stall_rate_after_rebuild']:.0%} / "
                     f"{r['stall_rate_other_calls']:.0%} | "
                     f"{r['stall_rate_after_refresh']:.0%} / {r['stall_rate_later']:.0%} |")
        L.append("")
    runs = data.get("history", []) + [summary(data)]
    if len(runs) > 1:
        L += ["Every run so far (speedup over one thread: median of rounds, fastest / fastest in "
              "brackets; each run its own ratios; then the share of stalled calls and, where "
              "measured, the share among the 20 calls after a spectral refresh):", "",
              "| scene | configuration | " + " | ".join(
                  f"run {k + 1} ({r['code_version']})" for k, r in enumerate(runs)) + " |",
              "|---|---|" + "---|" * len(runs)]
        for scene in runs[-1]["scenes"]:
            for config in runs[-1]["scenes"][scene]:
                cells = []
                for r in runs:
                    v = r["scenes"].get(scene, {}).get(config)
                    if not v:
                        cells.append("-")
                        continue
                    stall = (f"; stalled {v[2]:.0%}" + ("" if len(v) < 4 or v[3] != v[3] else
                                                         f", after a refresh {v[3]:.0%}")
                             if len(v) > 2 else "")
                    cells.append(f"{v[1]:.2f}x ({v[0]:.2f}x){stall}")
                L.append(f"| {scene} | {config} | " + " | ".join(cells) + " |")
        L.append("")
    with atomic_path(RESULTS / "wait_policy.json") as p:
        p.write_text(json.dumps(data, indent=1))
    with atomic_path(RESULTS / "wait_policy.md") as p:
        p.write_text("\n".join(L))
    print("\n".join(L))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=ROUNDS)
    ap.add_argument("--table-only", action="store_true", help="rewrite the md from the json")
    ap.add_argument("--child", nargs=2, metavar=("SCENE", "THREADS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(Path(args.child[0]), int(args.child[1]))))
        return 0
    if args.table_only:
        write(json.loads((RESULTS / "wait_policy.json").read_text()))
        return 0
    if not GROWN_D150.exists():
        print(f"{GROWN_D150} is missing: make it with calibrate_E.py --save-scene (see "
              "bench_sim.py) before running this benchmark", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    scenes = {}
    with tempfile.TemporaryDirectory() as d:
        packed = Path(d) / "packed_P1_D150.npz"
        print("preparing the packed P = 1, D = 150 scene", flush=True)
        np.savez(packed, **prepared_run(production_params(1.0, 150.0)).state.to_arrays())
        for name, path in (("grown D = 150 (production scene)", GROWN_D150),
                           ("packed P = 1, D = 150", packed)):
            print(name, flush=True)
            scenes[name] = measure(path, args.rounds)
    js = RESULTS / "wait_policy.json"
    previous = json.loads(js.read_text()) if js.exists() else None
    write(with_history({"meta": {"code_version": code_version(), "rounds": args.rounds,
                                 "load_start": load0, "load_end": os.getloadavg()[0],
                                 "wall_s": time.perf_counter() - t0}, "scenes": scenes},
                       previous))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
