"""Benchmark: master-equation steady states, error against wall time (work–precision).

Power law (γ2 = 3, exponent error of p ∝ s^-γ2 fitted on [1e2, 1e4]) and exponential (a = 30,
decay-length error against the closed form) for Radau orders 1, 3, 5 and a range of grids.
Writes benchmarks/results/master.md (table), master.json and master_work_precision.png.
Target: exponent error <= 1e-3 at <= 0.1 s per steady state.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from microdomains import master as M

OUT = Path(__file__).resolve().parent / "results"


def _timed(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return res, best


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    M.steady_state(2.0, 1.0, 1e6)  # warm-up (imports, first factorisation)
    rows = []
    beta_pow = M.beta_powerlaw(-3.0)
    a, C = 30.0, 2.0
    beta_exp = lambda s: M.beta_exponential(s, a, C)  # noqa: E731
    for order, grids in ((1, (4, 8, 16, 32, 64)), (3, (2, 4, 8, 16, 32)), (5, (2, 4, 8, 16))):
        for m in grids:
            ds, t = _timed(lambda m=m, o=order: M.steady_state(beta_pow, 1.0, 1e8,
                                                                 cells_per_doubling=m, order=o))
            s, p = ds.s.values, ds.p.values
            sel = (s > 1e2) & (s < 1e4)
            err = abs(np.polyfit(np.log(s[sel]), np.log(p[sel]), 1)[0] + 3.0)
            rows.append({"case": "powerlaw gamma2=3", "order": order, "cells_per_doubling": m,
                         "n_nodes": int(s.size), "seconds": t, "error": float(err)})
            ds, t = _timed(lambda m=m, o=order: M.steady_state(
                beta_exp, 0.01, 40 * a, cells_per_doubling=m, order=o, lower="absorbing",
                upper="outflow"))
            s, p = ds.s.values, ds.p.values
            sel = (s > a / 2) & (s < 10 * a)
            a_fit = -1 / np.polyfit(s[sel], np.log(p[sel]), 1)[0]
            rows.append({"case": "exponential a=30", "order": order, "cells_per_doubling": m,
                         "n_nodes": int(s.size), "seconds": t, "error": float(abs(a_fit / a - 1)),
                         "leak_rate": ds.attrs["leak_rate"]})
    ok = [r for r in rows if r["case"].startswith("power") and r["error"] <= 1e-3
          and r["seconds"] <= 0.1]
    summary = {"target": "exponent error <= 1e-3 at <= 0.1 s", "met": bool(ok),
               "fastest_meeting_target": min(ok, key=lambda r: r["seconds"]) if ok else None}
    (OUT / "master.json").write_text(json.dumps({"rows": rows, "summary": summary}, indent=1))
    lines = ["# master-equation steady states: error against wall time", "",
             "Exponent error of p ∝ s^-3 (power law, closed ends, s in [1, 1e8], fit on "
             "[1e2, 1e4]) and relative decay-length error (exponential, a = 30, C = 2, "
             "s in [0.01, 1200], absorbing/outflow; the floor ~5e-3 is the O(leak) deviation "
             "explained in microdomains.master.beta_exponential). Best of 3 runs.", "",
             "| case | order | cells/doubling | nodes | seconds | error |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['order']} | {r['cells_per_doubling']} | "
                     f"{r['n_nodes']} | {r['seconds']:.4f} | {r['error']:.2e} |")
    lines += ["", f"Target ({summary['target']}): {'met' if ok else 'NOT met'}"
              + (f"; fastest: order {summary['fastest_meeting_target']['order']}, "
                 f"m = {summary['fastest_meeting_target']['cells_per_doubling']}, "
                 f"{summary['fastest_meeting_target']['seconds']:.4f} s, error "
                 f"{summary['fastest_meeting_target']['error']:.1e}" if ok else ""), ""]
    (OUT / "master.md").write_text("\n".join(lines))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, case in zip(axes, ("powerlaw gamma2=3", "exponential a=30"), strict=True):
        for order in (1, 3, 5):
            rr = [r for r in rows if r["case"] == case and r["order"] == order]
            ax.loglog([r["seconds"] for r in rr], [max(r["error"], 1e-16) for r in rr], "o-",
                      label=f"Radau order {order}")
        ax.set_xlabel("wall time per steady state (s)")
        ax.set_ylabel("exponent error" if case.startswith("power") else "rel. decay-length error")
        ax.set_title(case)
        if case.startswith("power"):
            ax.axhline(1e-3, color="0.5", lw=0.8, ls="--")
            ax.axvline(0.1, color="0.5", lw=0.8, ls="--")
        ax.legend(fontsize=8)
    fig.savefig(OUT / "master_work_precision.png", dpi=120)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
