"""Benchmark: ns per pair evaluation of the contact kernels (single thread).

Pairs at P = 1 and P in {0, 0.5, 1.5, 2}, each in two classes: overlapping (separation in
[-0.1 w, 0)) and near-miss (separation in (0, 0.1 w]). Times, on the same pairs, the
production kernel ``contact_kernel`` (the P = 1 fast path at P = 1), the scalar general path
(``contact_general_kernel``), ``pair_force_kernel`` (theta in), and the simulator's kernel
``pair_force_kernel_uv`` ((cos, sin) per agent precomputed, as in sim/forces.py) with its
general-path twin; reports the ratio general / fast (P = 1) for both. The targets of issue #3
(<= 60 ns at P = 1, <= 200 ns general) apply to the simulator's call, pair_force_kernel_uv.
Each kernel has its own compiled loop; the best of the repeats is taken per kernel and block
of pairs (:func:`time_ns`), and the 1-minute load average at the start and end is recorded: on
a shared machine compare the columns of one run. Writes benchmarks/results/contact.md (table)
and contact.json.

Usage: python benchmarks/bench_contact.py [--pairs N] [--repeats R] [--quiet]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

from microdomains import contact
from microdomains._jit import JIT_OPTIONS, njit
from microdomains.provenance import atomic_path, code_version

OUT = Path(__file__).resolve().parent / "results"
W = 0.8
TARGET_NS = {"fast": 60.0, "general": 200.0}
#: pairs per timed block (best of repeats per block, summed; see :func:`time_ns`)
BLOCK = 5000


def _loop(kernel):
    """A compiled loop over the pairs for one kernel, called with constant arguments only
    (path, E), as the simulator calls it: one loop per kernel, so no kernel's timing
    depends on the code of the others (a runtime path switch would also defeat numba's
    specialisation of ``_pair_force_path`` on a literal path). Not cached: closures over
    different kernels would share one cache entry name."""

    @numba.njit(**{**JIT_OPTIONS, "cache": False})
    def run(P, w, X):
        pts = np.zeros((2, 2))
        acc = 0.0
        for q in range(X.shape[0]):
            acc += kernel(P, w, X[q], pts)
        return acc

    return run


@njit(inline="always")
def _k_contact(P, w, a, pts):
    return contact.contact_kernel(P, w, a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], pts)[1]


@njit(inline="always")
def _k_general(P, w, a, pts):
    return contact.contact_general_kernel(P, w, a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7],
                                          pts)[1]


@njit(inline="always")
def _k_force(P, w, a, pts):
    return contact.pair_force_kernel(P, w, 1.0, a[0], a[1], a[2], a[3], a[4], a[5], a[6],
                                     a[7])[0]


# columns 8..11: cos ta, sin ta, cos tb, sin tb (precomputed per agent, as in sim/forces.py)
@njit(inline="always")
def _k_force_uv(P, w, a, pts):
    return contact.pair_force_kernel_uv(P, w, 1.0, a[0], a[1], a[8], a[9], a[3], a[4], a[5],
                                        a[10], a[11], a[7])[0]


@njit(inline="always")
def _k_force_uv_general(P, w, a, pts):
    return contact._pair_force_path(P, w, 1.0, a[0], a[1], a[8], a[9], a[3], a[4], a[5], a[10],
                                    a[11], a[7], 1, False)[0]


#: the timed loops (column order of the table)
RUNS = {name: _loop(k) for name, k in [
    ("contact", _k_contact), ("general", _k_general), ("force", _k_force),
    ("uv", _k_force_uv), ("uv_general", _k_force_uv_general)]}


def make_pairs(P: float, kind: str, n: int, rng) -> np.ndarray:
    """n random pairs (xa, ya, ta, La, xb, yb, tb, Lb) of the given separation class."""
    chunks, have = [], 0
    while have < n:
        m = 20 * n
        X = np.empty((m, 8))
        X[:, 0:2] = rng.uniform(-5, 5, (m, 2))
        X[:, 2] = rng.uniform(-np.pi, np.pi, m)
        X[:, 3] = rng.uniform(W, 2 * W, m)
        X[:, 4:6] = X[:, 0:2] + rng.uniform(-2 * W, 2 * W, (m, 2))
        X[:, 6] = rng.uniform(-np.pi, np.pi, m)
        X[:, 7] = rng.uniform(W, 2 * W, m)
        x = np.concatenate([X[:, 0], X[:, 4]])
        y = np.concatenate([X[:, 1], X[:, 5]])
        th = np.concatenate([X[:, 2], X[:, 6]])
        ln = np.concatenate([X[:, 3], X[:, 7]])
        i = np.arange(m, dtype=np.int64)
        s = contact.separation_pairs(P, W, x, y, th, ln, i, i + m)
        keep = (s >= -0.1 * W) & (s < 0) if kind == "overlapping" else (s > 0) & (s <= 0.1 * W)
        chunks.append(X[keep])
        have += int(keep.sum())
    X = np.vstack(chunks)[:n]
    return np.column_stack([X, np.cos(X[:, 2]), np.sin(X[:, 2]), np.cos(X[:, 6]),
                            np.sin(X[:, 6])])


def time_ns(P, X, repeats, block=BLOCK):
    """ns per pair of every kernel in :data:`RUNS`: for each block of ``block`` pairs and each
    kernel the best of ``repeats`` consecutive timings, summed over the blocks. A block takes
    ~1 ms, so a time slice lost to another job on a shared machine spoils one timing of one
    block, not a whole repeat. The repeats of one kernel run back to back: alternating the
    kernels would time each one with branch predictors trained on the others (measured
    +20 % at P = 1), unlike the simulator, which calls one kernel for all pairs."""
    for run in RUNS.values():
        run(P, W, X[:4])  # compile
    total = dict.fromkeys(RUNS, 0.0)
    for start in range(0, len(X), block):
        Xb = X[start:start + block]
        for name, run in RUNS.items():
            best = np.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                run(P, W, Xb)
                best = min(best, time.perf_counter() - t0)
            total[name] += best
    return {name: t / len(X) * 1e9 for name, t in total.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pairs", type=int, default=50_000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    load_start = os.getloadavg()[0]
    rows = []
    for P in [1.0, 0.0, 0.5, 1.5, 2.0]:
        for kind in ["overlapping", "near-miss"]:
            X = make_pairs(P, kind, args.pairs, rng)
            ns = time_ns(P, X, args.repeats)
            fast, general, force = ns["contact"], ns["general"], ns["force"]
            uv, uv_general = ns["uv"], ns["uv_general"]
            row = {"P": P, "pairs": kind, "contact_kernel_ns": round(fast, 1),
                   "general_path_ns": round(general, 1), "pair_force_kernel_ns": round(force, 1),
                   "pair_force_kernel_uv_ns": round(uv, 1),
                   "pair_force_uv_general_path_ns": round(uv_general, 1),
                   "ratio_general_over_fast": round(general / fast, 2) if P == 1.0 else None,
                   "ratio_uv_general_over_fast": round(uv_general / uv, 2) if P == 1.0 else None}
            rows.append(row)
            if not args.quiet:
                print(row, file=sys.stderr)
    load = [round(load_start, 2), round(os.getloadavg()[0], 2)]
    meta = {"code_version": code_version(), "seed": args.seed, "pairs": args.pairs,
            "repeats": args.repeats, "width": W,
            "timer": f"best of consecutive repeats per kernel and block of {BLOCK} pairs, "
                     "summed over the blocks; single thread",
            "targets_ns": TARGET_NS, "targets_apply_to": "pair_force_kernel_uv",
            "load_average_1min_start_end": load, "cpus": os.cpu_count()}
    OUT.mkdir(parents=True, exist_ok=True)
    with atomic_path(OUT / "contact.json") as tmp:
        tmp.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [
        f"# Contact kernels: ns per pair (single thread, best of {args.repeats} per block of "
        f"{BLOCK} pairs)", "",
        f"code {meta['code_version']}, {args.pairs} pairs per row, w = {W}; load average "
        f"(1 min) {load[0]} at the start, {load[1]} at the end, {meta['cpus']} CPUs. Targets "
        f"(issue #3) apply to the simulator's call, the pair_force_kernel_uv column: "
        f"<= {TARGET_NS['fast']:.0f} ns at P = 1, <= {TARGET_NS['general']:.0f} ns general.", "",
        "theta in: contact_kernel, general path, pair_force_kernel (2 sin/cos pairs per pair). "
        "uv in (the simulator's call, no trigonometry): pair_force_kernel_uv and its general "
        "path.", "",
        "| P | pairs | contact_kernel | general path | general / fast | pair_force_kernel "
        "| pair_force_kernel_uv | uv general path | uv general / fast |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = "" if r["ratio_general_over_fast"] is None else f"{r['ratio_general_over_fast']}"
        ratio_uv = ("" if r["ratio_uv_general_over_fast"] is None
                    else f"{r['ratio_uv_general_over_fast']}")
        lines.append(f"| {r['P']} | {r['pairs']} | {r['contact_kernel_ns']} | "
                     f"{r['general_path_ns']} | {ratio} | {r['pair_force_kernel_ns']} | "
                     f"{r['pair_force_kernel_uv_ns']} | {r['pair_force_uv_general_path_ns']} | "
                     f"{ratio_uv} |")
    with atomic_path(OUT / "contact.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    if not args.quiet:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
