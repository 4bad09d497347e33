"""Benchmark: clustering + statistics per snapshot at N ~ 1e4 (target <= 50 ms on one core),
the per-cell pooled statistics (bootstrap + Eq. 1 fit), and the size of a cell's stats file.

The snapshot is synthetic and dense: a disk of diameter D tiled with square patches, each an
aligned lattice of touching agents (overlap EPS) with a random director, jittered positions
and orientations (sigma 0.02 rad), lengths uniform in [L_d/2, L_d]. Writes
benchmarks/results/analysis.md (table) and analysis.json. Run:
``.venv/bin/python benchmarks/bench_analysis.py [--quick]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from microdomains.analysis import (  # noqa: E402
    AnalysisSettings,
    Stationary,
    frame_statistics,
    stats_dataset,
    write_stats,
)
from microdomains.clusters import find_clusters  # noqa: E402
from microdomains.provenance import code_version  # noqa: E402

EPS = 0.03
PATCH = 6.0
OUT = Path(__file__).resolve().parent / "results"


def dense_snapshot(n_target: int, a_d: float, seed: int = 0) -> tuple[dict, float]:
    """A dense patchy nematic snapshot with about ``n_target`` agents; returns (frame, D)."""
    rng = np.random.default_rng(seed)
    w = math.sqrt(2.0 / a_d)
    L_d = a_d * w
    area_per = 0.75 * L_d * w  # lattice cell of the mean agent
    D = 2.0 * math.sqrt(n_target * area_per / math.pi)
    R = D / 2
    xs, ys, ths = [], [], []
    n_p = int(math.ceil(D / PATCH))
    for a in range(n_p):
        for b in range(n_p):
            cx, cy = -R + (a + 0.5) * PATCH, -R + (b + 0.5) * PATCH
            phi = rng.uniform(0, math.pi)
            sx, sy = 0.75 * L_d - EPS, w - EPS
            u = np.arange(-PATCH, PATCH, sx)
            v = np.arange(-PATCH, PATCH, sy)
            gu, gv = np.meshgrid(u, v)
            gu = gu + (np.arange(gu.shape[0])[:, None] % 2) * sx / 2  # brick pattern
            c, s = math.cos(phi), math.sin(phi)
            px = cx + c * gu - s * gv
            py = cy + s * gu + c * gv
            keep = (np.abs(px - cx) < PATCH / 2) & (np.abs(py - cy) < PATCH / 2)
            xs.append(px[keep])
            ys.append(py[keep])
            ths.append(phi + rng.normal(0, 0.02, keep.sum()))
    x, y, th = np.concatenate(xs), np.concatenate(ys), np.concatenate(ths)
    x = x + rng.normal(0, 0.01, x.size)
    y = y + rng.normal(0, 0.01, y.size)
    inside = np.hypot(x, y) < R
    x, y, th = x[inside], y[inside], th[inside]
    ln = rng.uniform(L_d / 2, L_d, x.size)
    frame = {"x": x, "y": y, "theta": th, "length": ln, "id": np.arange(x.size)}
    return frame, D


def timeit(fn, repeat):
    """(median CPU time, median wall time) in s. CPU time (time.process_time, one thread) is
    the figure of merit: the machine is shared, so wall time includes waiting for a core."""
    fn()  # warm-up (JIT cache load, allocations)
    cpu, wall = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    return float(np.median(cpu)), float(np.median(wall))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    repeat = 3 if args.quick else 7
    settings = AnalysisSettings()
    edges = settings.edges
    rows = []
    for a_d in (2.0, 5.0):
        frame, D = dense_snapshot(10_000, a_d)
        w = math.sqrt(2.0 / a_d)
        for P in (0.0, 1.0, 2.0):
            def cluster_only(frame=frame, P=P, w=w):
                return find_clusters(frame["x"], frame["y"], frame["theta"], frame["length"],
                                     P=P, width=w, tolerance=0.05, ids=frame["id"])

            def full(frame=frame, P=P, w=w, D=D):
                return frame_statistics(frame, P=P, width=w, domain=D, tolerance=0.05,
                                        edges=edges, radial_bins=settings.radial_bins)

            cl = cluster_only()
            t_cl, _ = timeit(cluster_only, repeat)
            t_full, t_wall = timeit(full, repeat)
            rows.append({"case": "snapshot", "a_d": a_d, "P": P, "N": int(frame["x"].size),
                         "clusters": int(cl.n_clusters), "edges": int(cl.n_edges),
                         "largest_s": float(cl.size[0]), "cluster_ms": 1e3 * t_cl,
                         "cluster_stats_ms": 1e3 * t_full, "cluster_stats_wall_ms": 1e3 * t_wall})
            print(rows[-1], flush=True)
    # a cell: 41 frames (t_end = 20, every 0.5) of the a_d = 5, P = 1 snapshot statistics
    frame, D = dense_snapshot(10_000, 5.0)
    w = math.sqrt(2.0 / 5.0)
    fs = frame_statistics(frame, P=1.0, width=w, domain=D, tolerance=0.05, edges=edges,
                          radial_bins=settings.radial_bins)
    n_frames = 41
    times = 0.5 * np.arange(n_frames)
    mask = times >= 10.0
    stat = Stationary(10.0, 9.0, float(fs.n_agents), True, mask)
    per_frame = [fs] * n_frames
    cell = {"P": 1.0, "a_d": 5.0, "domain": D, "width": w, "replicate": 0, "seed": 0,
            "source_code_version": "bench"}

    def pooled():
        return stats_dataset(times, per_frame, stat, edges, settings, cell)

    t_pool, _ = timeit(pooled, 2 if args.quick else 3)
    ds = pooled()
    with tempfile.TemporaryDirectory() as d:
        p = write_stats(ds, Path(d) / "stats.nc")
        size = p.stat().st_size
    rows.append({"case": "cell", "frames": n_frames, "pooled_stats_ms": 1e3 * t_pool,
                 "bootstrap_n": settings.bootstrap_n, "stats_file_bytes": int(size),
                 "stats_in_memory_bytes": int(ds.nbytes)})
    print(rows[-1], flush=True)
    meta = {"code_version": code_version(), "python": platform.python_version(),
            "machine": platform.machine(), "processor": platform.processor(),
            "threads": 1, "repeat": repeat, "target_ms": 50.0}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "analysis.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = ["# Analysis benchmark", "",
             f"code {meta['code_version']}, one thread, median CPU time (process_time) of "
             f"{repeat} runs after a warm-up (wall time in the json)."
             " Target: clustering + statistics <= 50 ms per N ~ 1e4 snapshot.", "",
             "| a_d | P | N | clusters | aligned contacts | largest s | find_clusters (ms) |"
             " clusters + stats (ms) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["case"] == "snapshot":
            lines.append(f"| {r['a_d']:g} | {r['P']:g} | {r['N']} | {r['clusters']} | "
                         f"{r['edges']} | {r['largest_s']:.0f} | {r['cluster_ms']:.1f} | "
                         f"{r['cluster_stats_ms']:.1f} |")
    c = rows[-1]
    lines += ["", "| per cell | value |", "|---|---|",
              f"| frames | {c['frames']} |",
              f"| pooled stats (bootstrap n = {c['bootstrap_n']}, Eq. 1 fit), ms |"
              f" {c['pooled_stats_ms']:.0f} |",
              f"| stats file size (bytes, zlib 4) | {c['stats_file_bytes']} |",
              f"| stats Dataset in memory (bytes) | {c['stats_in_memory_bytes']} |", ""]
    (OUT / "analysis.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
