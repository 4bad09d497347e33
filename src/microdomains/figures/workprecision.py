"""Work-precision figures of the integrators and of the master-equation solver.

Contract
--------
- Inputs are the committed benchmark results (measured by the scripts, never typed by hand):
  ``benchmarks/results/work_precision.json`` (``benchmarks/work_precision.py``) and
  ``benchmarks/results/master.json`` (``benchmarks/bench_master.py``), found in the
  repository by default (:data:`DEFAULT_INPUTS`) or at the path given (``--input``).
  A missing file raises :class:`~microdomains.figures.data.MissingData` naming the file and
  the script that writes it; a file without the expected keys raises ``ValueError``.
- ``wp_integrators`` (:func:`make_wp_integrators`): one panel per pointiness P of the
  observable error |err <s>| of the mean cluster size against the wall time per simulated time
  unit, one marker and colour per integrator (settings of one integrator joined by a thin
  line), error bars = standard error of the paired error over seeds, and beside each point
  (open marker) the statistical uncertainty ``stat`` of <s> itself (standard error over the
  independent scenes); last panel: the short-horizon trajectory error
  max |r - r_ref| / w against the wall time per time unit (D = 40 filled, D = 150 open,
  D = 150 with the RKC rotation guard half-filled).
  The error is recomputed from the stored windows exactly as the script's table
  (:func:`summarise_windows`): per scene the difference to the Richardson extrapolation
  2 <s>(dt/2) - <s>(dt) of the reference Euler pair :data:`REFERENCE_PAIR`, then mean and
  standard error over the seeds.
- ``wp_master`` (:func:`make_wp_master`): one panel per benchmark case (power-law exponent
  error, exponential decay-length error) of the error against the seconds per steady state,
  one line per Radau order (grids in refinement order), log-log; the target of the benchmark
  summary (``error <= e at <= t s``) drawn as grey dashed lines.
- ``wp_contact`` (:func:`make_wp_contact`, from ``contact_control.json``): the control of
  issue 9, the two-point contact manifold against the single closest point. Panel A: the
  step-size effect on <s> (setting minus the finest Euler step of the same contact model,
  paired by seed, +- standard error; :func:`summarise_contact`) against dt; panel B: steps
  per time unit that turn some agent by more than the 0.05 rad clustering tolerance; panel
  C: <s> itself per setting (mean over seeds +- standard error), so the contact model's own
  effect on the observable is visible beside its integration error.
- ``wp_criterion`` (:func:`make_wp_criterion`, from a workflow run's
  ``results/<run>/work_precision/report.json``, rule wp_report): issue 9's criterion per
  setting, |err| +- 2 se against the wall time per time unit, with the bound se_cell / 5.
- :func:`render` draws one of :data:`NAMES` or :data:`REPORT_NAMES` under the one figure
  style and writes PDF + PNG (:func:`microdomains.figures.style.save`).
- No simulator, integrator or benchmark code is imported: only the json files.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from . import style
from .data import MissingData

#: the repository's committed benchmark results (src/microdomains/figures -> repository root)
RESULTS_DIR = Path(__file__).resolve().parents[3] / "benchmarks" / "results"
#: figure name -> default input file
DEFAULT_INPUTS = {
    "wp_integrators": RESULTS_DIR / "work_precision.json",
    "wp_master": RESULTS_DIR / "master.json",
    "wp_contact": RESULTS_DIR / "contact_control.json",
    # made by the workflow, not committed: the paper run's report by default
    "wp_criterion": Path("results/paper/work_precision/report.json"),
}
#: figure name -> script (relative to the repository root) that writes its input
PRODUCERS = {
    "wp_integrators": "benchmarks/work_precision.py",
    "wp_master": "benchmarks/bench_master.py",
    "wp_contact": "benchmarks/contact_control.py",
    "wp_criterion": "rules/workprecision.smk",
}
#: how to make an input that no benchmark script writes
MAKE_HINTS = {
    "wp_criterion": "snakemake --configfile config/paper.yaml "
                    "results/paper/work_precision/report.md (rule wp_report)",
}
#: the figures of committed benchmark results; REPORT_NAMES: of results the workflow makes
NAMES = ("wp_integrators", "wp_master", "wp_contact")
REPORT_NAMES = ("wp_criterion",)

#: settings of the Richardson reference (Euler dt and dt/2), labelled as the script labels them
#: (benchmarks/work_precision.py REF_PAIR); reference = 2 * fine - coarse
REFERENCE_PAIR = ("euler dt=5e-05", "euler dt=2.5e-05")
#: integrators in legend order with their marker (the colour follows style.PALETTE)
INTEGRATOR_MARKERS = {"euler": "o", "heun": "s", "adaptive": "D", "rkc1": "^", "rkc2": "v"}
#: lower limit of the error axes: an error bar reaching below it means "consistent with 0"
ERROR_FLOOR = 1.0e-3
#: the open 'stat' marker is drawn this factor to the right of its error point (log x axis)
STAT_OFFSET = 1.12
#: master benchmark case kind -> (panel title, y label); Radau orders get sequential colours
MASTER_CASE_LABELS = {
    "powerlaw": (r"power law $\beta=\mathrm{const}$, $\gamma_2=3$",
                 r"exponent error $|\hat\gamma_2-\gamma_2|$"),
    "exponential": (r"exponential $\beta(s)$, $a=30$",
                    r"decay-length error $|\hat a/a-1|$"),
}
WALL_LABEL = r"wall time (s per $1/\bar g$)"
MASTER_SECONDS_LABEL = "wall time per steady state (s)"
_TARGET_RE = re.compile(r"<=\s*([0-9.eE+-]+)\s+at\s+<=\s*([0-9.eE+-]+)\s*s")


# ---- inputs ------------------------------------------------------------------------------
def load(name: str, path: str | Path | None = None) -> dict:
    """The benchmark result of figure ``name`` (json), from ``path`` or the repository's.

    Raises
    ------
    ValueError : unknown figure name
    MissingData : the file does not exist (message: the file and the script that writes it)
    """
    if name not in DEFAULT_INPUTS:
        raise ValueError(f"unknown work-precision figure {name!r}; choose one of "
                         f"{', '.join(NAMES + REPORT_NAMES)}")
    path = Path(path) if path is not None else DEFAULT_INPUTS[name]
    if not path.exists():
        script = PRODUCERS[name]
        if name in MAKE_HINTS:
            raise MissingData(f"{name} needs {path}: it does not exist (written by {script}). "
                              f"Make it with `{MAKE_HINTS[name]}`, or pass an existing "
                              "report.json with --input.")
        raise MissingData(
            f"{name} needs the benchmark result {path}: it does not exist (written by "
            f"{script}). Make it with `python {script}` in the repository root (it writes "
            f"{RESULTS_DIR.name}/{DEFAULT_INPUTS[name].name}), or pass an existing file "
            f"with --input."
        )
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid json ({exc}); rerun `python {PRODUCERS[name]}`"
                         ) from exc


def _require_keys(obj: dict, keys, where: str, name: str) -> None:
    missing = [k for k in keys if k not in obj]
    if missing:
        raise ValueError(f"{where} lacks {', '.join(map(repr, missing))}; it is not an output "
                         f"of {PRODUCERS[name]} (rerun it)")


def summarise_windows(data: dict) -> list[dict]:
    """Per (P, setting): wall time per time unit and the error of <s> against the reference.

    For each seed s with both reference windows, ref_s = 2 <s>_fine - <s>_coarse (Richardson,
    first order in dt, :data:`REFERENCE_PAIR`); d_s = <s>_setting - ref_s. Returns rows
    ``{P, setting, name, n_seeds, wall_per_time, mean, err, err_se, stat}`` with
    err = mean_s d_s, err_se = std(d, ddof=1) / sqrt(n), stat = std(<s>, ddof=1) / sqrt(n)
    (NaN for a single seed), in the order P ascending, then first appearance of the setting.

    Raises
    ------
    ValueError : windows lack a key, or a P lacks the reference settings
    """
    wins = data.get("windows")
    if not wins:
        raise ValueError("work_precision.json has no 'windows'; rerun "
                         f"{PRODUCERS['wp_integrators']}")
    for i, r in enumerate(wins[:1]):
        _require_keys(r, ("P", "seed", "setting", "name", "wall_per_time", "mean"),
                      f"work_precision.json windows[{i}]", "wp_integrators")
    rows = []
    for P in sorted({float(r["P"]) for r in wins}):
        by: dict[str, dict[int, dict]] = {}
        for r in wins:
            if float(r["P"]) == P:
                by.setdefault(r["setting"], {})[int(r["seed"])] = r
        if not all(k in by for k in REFERENCE_PAIR):
            raise ValueError(f"work_precision.json has no reference windows "
                             f"{' and '.join(REFERENCE_PAIR)} at P = {P:g}; rerun "
                             f"{PRODUCERS['wp_integrators']} with them")
        coarse, fine = by[REFERENCE_PAIR[0]], by[REFERENCE_PAIR[1]]
        ref = {s: 2.0 * fine[s]["mean"] - coarse[s]["mean"] for s in set(coarse) & set(fine)}
        for setting, rs in by.items():
            seeds = sorted(s for s in rs if s in ref)
            if not seeds:  # a setting run only for seeds without a reference: no error
                continue
            n = len(seeds)
            vals = np.array([rs[s]["mean"] for s in seeds], dtype=np.float64)
            d = vals - np.array([ref[s] for s in seeds])
            rows.append({
                "P": P, "setting": setting, "name": rs[seeds[0]]["name"], "n_seeds": n,
                "wall_per_time": float(np.mean([rs[s]["wall_per_time"] for s in seeds])),
                "mean": float(vals.mean()), "err": float(d.mean()),
                "err_se": float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
                "stat": float(vals.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
            })
    return rows


# ---- drawing -----------------------------------------------------------------------------
def _integrator_style(names) -> dict[str, tuple[str, str]]:
    """name -> (colour, marker): known integrators in :data:`INTEGRATOR_MARKERS` order."""
    known = [n for n in INTEGRATOR_MARKERS if n in names]
    other = sorted(n for n in names if n not in INTEGRATOR_MARKERS)
    extra = ["P", "X", "h", "*"]
    out = {}
    for k, n in enumerate(known + other):
        marker = INTEGRATOR_MARKERS.get(n, extra[k % len(extra)])
        out[n] = (style.PALETTE[k % len(style.PALETTE)], marker)
    return out


def _log_errorbar(ax, x, y, se, color, marker, floor):
    """|err| with its standard error on a log axis; the lower bar is clipped at ``floor``
    (an error consistent with zero reaches the bottom of the panel)."""
    lo = min(se, y - floor) if math.isfinite(se) else 0.0
    hi = se if math.isfinite(se) else 0.0
    ax.errorbar([x], [y], yerr=[[max(lo, 0.0)], [hi]], fmt=marker, color=color, ms=4,
                elinewidth=0.8, zorder=3)


def make_wp_integrators(path: str | Path | None = None, data: dict | None = None):
    """Figure ``wp_integrators`` from ``work_precision.json`` (``data`` = its parsed content,
    else loaded from ``path`` / the repository)."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if data is None:
        data = load("wp_integrators", path)
    rows = summarise_windows(data)
    traj = list(data.get("trajectory", []))
    guarded = list(data.get("d150_guarded", []))
    for i, r in enumerate(traj[:1] + guarded[:1]):
        _require_keys(r, ("name", "max", "wall_per_time"), f"work_precision.json trajectory "
                      f"entry {i}", "wp_integrators")
    Ps = sorted({r["P"] for r in rows})
    names = {r["name"] for r in rows} | {r["name"] for r in traj + guarded}
    sty = _integrator_style(names)
    n_panels = len(Ps) + 1
    fig, axes = plt.subplots(1, n_panels, figsize=style.figsize("page", 0.34),
                             gridspec_kw={"wspace": 0.42, "left": 0.075, "right": 0.99,
                                          "top": 0.80, "bottom": 0.2})
    axes = np.atleast_1d(axes)
    err_hi = max([abs(r["err"]) + (r["err_se"] if math.isfinite(r["err_se"]) else 0.0)
                  for r in rows] + [r["stat"] for r in rows if math.isfinite(r["stat"])])
    for ax, P in zip(axes[:-1], Ps, strict=True):
        sel = [r for r in rows if r["P"] == P]
        for name in sty:
            rr = sorted((r for r in sel if r["name"] == name), key=lambda r: r["wall_per_time"])
            if not rr:
                continue
            c, m = sty[name]
            x = [r["wall_per_time"] for r in rr]
            ax.plot(x, [max(abs(r["err"]), ERROR_FLOOR) for r in rr], color=c, lw=0.5,
                    alpha=0.6, zorder=2)
            for r in rr:
                _log_errorbar(ax, r["wall_per_time"], max(abs(r["err"]), ERROR_FLOOR),
                              r["err_se"], c, m, ERROR_FLOOR)
                if math.isfinite(r["stat"]):
                    ax.plot([STAT_OFFSET * r["wall_per_time"]], [r["stat"]], m, ms=4,
                            mfc="none", mec=c, mew=0.8, zorder=3)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(ERROR_FLOOR, 2.0 * err_hi)
        ax.set_title(rf"$\mathcal{{P}}={P:g}$, $D=40$")
        ax.set_xlabel(WALL_LABEL)
        style.log_minor_off(ax)
    axes[0].set_ylabel(r"error of $\langle s\rangle$ ($A_0$)")
    for ax in axes[1:-1]:
        ax.sharey(axes[0])
    # trajectory panel
    tax = axes[-1]
    horizon = data.get("args", {}).get("horizon")
    d_values = sorted({float(r.get("D", math.nan)) for r in traj})
    for r in traj:
        c, m = sty[r["name"]]
        small = r.get("D") == min(d_values)
        tax.plot([r["wall_per_time"]], [r["max"]], m, ms=4, color=c,
                 mfc=c if small else "none", mew=0.8, zorder=3)
    for r in guarded:
        c, m = sty[r["name"]]
        tax.plot([r["wall_per_time"]], [r["max"]], m, ms=4, color=c, fillstyle="bottom",
                 mfc=c, mfcalt="white", mew=0.8, zorder=3)
    if not traj and not guarded:
        tax.text(0.5, 0.5, "no trajectory errors in the json", transform=tax.transAxes,
                 ha="center", va="center", fontsize=7, color="#666666")
    tax.set_xscale("log")
    tax.set_yscale("log")
    tax.set_xlabel(WALL_LABEL)
    h = f"{horizon:g}" if isinstance(horizon, int | float) else "?"
    tax.set_ylabel(rf"max $|\mathbf{{r}}-\mathbf{{r}}_\mathrm{{ref}}|/w$ at $t={h}$")
    tax.set_title(r"trajectory, $\mathcal{P}=1$")
    style.log_minor_off(tax)
    for k, ax in enumerate(axes):
        style.panel_label(ax, "ABCDEFG"[k], x=-0.12, y=1.02)
    # legends: integrators (colour + marker), then what filled / open mean
    handles = [Line2D([], [], color=c, marker=m, ls="none", ms=4, label=n)
               for n, (c, m) in sty.items()]
    handles += [
        Line2D([], [], color="k", marker="o", ls="none", ms=4,
               label=r"$|$err$|$ $\pm$ s.e. (seeds)"),
        Line2D([], [], color="k", marker="o", ls="none", ms=4, mfc="none",
               label=r"stat. uncertainty of $\langle s\rangle$"),
    ]
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=6,
               bbox_to_anchor=(0.43, 1.0), columnspacing=1.0, handletextpad=0.2)
    dl = [f"$D={d:g}$" for d in d_values]
    traj_handles = [Line2D([], [], color="k", marker="o", ls="none", ms=4,
                           mfc="k" if k == 0 else "none", label=lab)
                    for k, lab in enumerate(dl)]
    if guarded:
        traj_handles.append(Line2D([], [], color="k", marker="o", ls="none", ms=4,
                                   fillstyle="bottom", mfcalt="white",
                                   label=f"{dl[-1] if dl else ''} rot. guard"))
    tax.legend(handles=traj_handles, loc="upper left", fontsize=6, handletextpad=0.2,
               borderaxespad=0.2)
    return fig


def _target(summary: dict) -> tuple[float, float] | None:
    """(error, seconds) of the benchmark's target text 'exponent error <= e at <= t s'."""
    m = _TARGET_RE.search(str(summary.get("target", "")))
    if not m:
        return None
    try:
        return float(m.group(1)), float(m.group(2))
    except ValueError:
        return None


def make_wp_master(path: str | Path | None = None, data: dict | None = None):
    """Figure ``wp_master`` from ``master.json`` (``data`` = its parsed content, else loaded
    from ``path`` / the repository)."""
    import matplotlib.pyplot as plt

    if data is None:
        data = load("wp_master", path)
    rows = data.get("rows")
    if not rows:
        raise ValueError(f"master.json has no 'rows'; rerun {PRODUCERS['wp_master']}")
    for i, r in enumerate(rows):
        _require_keys(r, ("case", "order", "cells_per_doubling", "seconds", "error"),
                      f"master.json rows[{i}]", "wp_master")
    cases = list(dict.fromkeys(r["case"] for r in rows))
    orders = sorted({int(r["order"]) for r in rows})
    colours = style.sequential(len(orders))
    target = _target(data.get("summary", {}))
    fig, axes = plt.subplots(1, len(cases), figsize=style.figsize("page", 0.3),
                             squeeze=False,
                             gridspec_kw={"wspace": 0.3, "left": 0.08, "right": 0.99,
                                          "top": 0.88, "bottom": 0.18})
    for k, (ax, case) in enumerate(zip(axes[0], cases, strict=True)):
        kind = case.split()[0]
        title, ylabel = MASTER_CASE_LABELS.get(kind, (case, "error"))
        for order, c in zip(orders, colours, strict=True):
            rr = sorted((r for r in rows if r["case"] == case and int(r["order"]) == order),
                        key=lambda r: r["cells_per_doubling"])
            x = np.array([r["seconds"] for r in rr], dtype=np.float64)
            y = np.array([r["error"] for r in rr], dtype=np.float64)
            y = np.where(y > 0, y, np.nan)  # an exact zero has no place on a log axis
            ax.loglog(x, y, "o-", color=c, ms=3, lw=1.0, label=f"order {order}")
        if target is not None and kind == "powerlaw":
            ax.axhline(target[0], color="#999999", lw=0.6, ls="--", zorder=1)
            ax.axvline(target[1], color="#999999", lw=0.6, ls="--", zorder=1)
        ax.set_title(title)
        ax.set_xlabel(MASTER_SECONDS_LABEL)
        ax.set_ylabel(ylabel)
        style.log_minor_off(ax)
        style.panel_label(ax, "ABCD"[k], x=-0.08, y=1.02)
    axes[0, -1].legend(loc="lower left", fontsize=6, title="Radau", title_fontsize=6)
    return fig


#: contact models of ``contact_control.json`` in legend order, with their colour index
CONTACT_MODELS = ("manifold", "single_point")
#: the fine reference step of the control (benchmarks/contact_control.py FINE)
CONTACT_FINE = "euler dt=2.5e-05"
#: lower limit of the large-rotation axis (a setting with none is drawn there)
ROTATION_FLOOR = 0.5


def summarise_contact(data: dict) -> list[dict]:
    """Per (contact model, setting) of ``contact_control.json``: rows ``{contact, setting,
    name, dt, n_seeds, wall_per_time, mean, mean_se, effect, effect_se, large_rot_per_time,
    max_rot}`` with effect = mean over seeds of <s>(setting) - <s>(CONTACT_FINE) of the same
    seed and contact model, effect_se its standard error (NaN below two seeds), mean_se the
    standard error of <s> over seeds; large_rot_per_time = mean over seeds of the steps that
    turned an agent by > 0.05 rad, per time unit of the window (discard + measure).

    Raises
    ------
    ValueError : no windows, a window lacks a key, or a contact model lacks the reference
    """
    wins = data.get("windows")
    if not wins:
        raise ValueError(f"contact_control.json has no 'windows'; rerun "
                         f"{PRODUCERS['wp_contact']}")
    keys = ("contact", "setting", "name", "dt", "seed", "mean", "wall_per_time",
            "large_rotation_steps", "max_step_rotation")
    for i, r in enumerate(wins):
        _require_keys(r, keys, f"contact_control.json windows[{i}]", "wp_contact")
    args = data.get("args", {})
    span = float(args.get("window", math.nan)) + float(args.get("discard", 0.0))
    by = {(r["contact"], r["setting"], r["seed"]): r for r in wins}
    rows = []
    for contact in [c for c in CONTACT_MODELS if any(r["contact"] == c for r in wins)]:
        seeds_ref = {s for (c, lab, s) in by if c == contact and lab == CONTACT_FINE}
        if not seeds_ref:
            raise ValueError(f"contact_control.json has no {CONTACT_FINE!r} windows for "
                             f"contact={contact!r}; rerun {PRODUCERS['wp_contact']}")
        labels = list(dict.fromkeys(r["setting"] for r in wins if r["contact"] == contact))
        for lab in labels:
            sel = [r for r in wins if r["contact"] == contact and r["setting"] == lab]
            vals = np.array([r["mean"] for r in sel])
            d = np.array([r["mean"] - by[(contact, CONTACT_FINE, r["seed"])]["mean"]
                          for r in sel if r["seed"] in seeds_ref])
            n = len(vals)
            rows.append({
                "contact": contact, "setting": lab, "name": sel[0]["name"],
                "dt": float(sel[0]["dt"]), "n_seeds": n,
                "wall_per_time": float(np.mean([r["wall_per_time"] for r in sel])),
                "mean": float(vals.mean()),
                "mean_se": float(vals.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
                "effect": float(d.mean()) if len(d) else math.nan,
                "effect_se": (float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1
                              else math.nan),
                "large_rot_per_time": float(np.mean([r["large_rotation_steps"] for r in sel])
                                            / span),
                "max_rot": float(max(r["max_step_rotation"] for r in sel))})
    return rows


def make_wp_contact(path: str | Path | None = None, data: dict | None = None):
    """Figure ``wp_contact`` from ``contact_control.json`` (``data`` = its parsed content,
    else loaded from ``path`` / the repository)."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if data is None:
        data = load("wp_contact", path)
    rows = summarise_contact(data)
    contacts = list(dict.fromkeys(r["contact"] for r in rows))
    colours = {c: style.PALETTE[k % len(style.PALETTE)] for k, c in enumerate(contacts)}
    names = list(dict.fromkeys(r["name"] for r in rows))
    markers = {n: INTEGRATOR_MARKERS.get(n, "o") for n in names}
    fig, axes = plt.subplots(1, 3, figsize=style.figsize("page", 0.32),
                             gridspec_kw={"wspace": 0.45, "left": 0.08, "right": 0.99,
                                          "top": 0.78, "bottom": 0.2})
    ax_e, ax_r, ax_m = axes
    ax_e.axhline(0.0, color="#999999", lw=0.6, zorder=1)
    for c in contacts:
        for n in names:
            rr = sorted((r for r in rows if r["contact"] == c and r["name"] == n),
                        key=lambda r: r["dt"])
            if not rr:
                continue
            x = [r["dt"] for r in rr]
            ls = "-" if n == "euler" else "none"
            ax_e.errorbar(x, [r["effect"] for r in rr],
                          yerr=[0.0 if not math.isfinite(r["effect_se"]) else r["effect_se"]
                                for r in rr],
                          color=colours[c], marker=markers[n], ms=4, lw=0.8, ls=ls,
                          capsize=1.5, zorder=3)
            ax_r.plot(x, [max(r["large_rot_per_time"], ROTATION_FLOOR) for r in rr],
                      color=colours[c], marker=markers[n], ms=4, lw=0.8, ls=ls, zorder=3)
            ax_m.errorbar(x, [r["mean"] for r in rr],
                          yerr=[0.0 if not math.isfinite(r["mean_se"]) else r["mean_se"]
                                for r in rr],
                          color=colours[c], marker=markers[n], ms=4, lw=0.8, ls=ls,
                          capsize=1.5, zorder=3)
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel(r"step $\Delta t$ ($1/\bar g$)")
        style.log_minor_off(ax)
    ax_e.set_ylabel(r"$\langle s\rangle - \langle s\rangle_{\Delta t = 2.5\cdot 10^{-5}}$")
    ax_e.set_title("step-size effect")
    ax_r.set_yscale("log")
    ax_r.set_ylim(bottom=0.5 * ROTATION_FLOOR)
    ax_r.set_ylabel(r"steps with $|\Delta\theta|>0.05$ per $1/\bar g$")
    ax_r.set_title("orientation chatter")
    ax_m.set_ylabel(r"$\langle s\rangle$ ($A_0$)")
    ax_m.set_title("observable")
    for k, ax in enumerate(axes):
        style.panel_label(ax, "ABC"[k], x=-0.14, y=1.02)
    handles = [Line2D([], [], color=colours[c], lw=1.0, label=c.replace("_", " "))
               for c in contacts]
    handles += [Line2D([], [], color="k", marker=markers[n], ls="none", ms=4, label=n)
                for n in names]
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=6,
               bbox_to_anchor=(0.5, 1.0), columnspacing=1.0, handletextpad=0.3)
    return fig


#: verdict of microdomains.criterion.verdict -> marker fill
VERDICT_FILL = {"met": "full", "not shown": "none", "not met": "x"}
CRITERION_OBS = (("mean", r"$\langle s\rangle$"), ("amean", r"$\langle s\rangle_A$"))


def make_wp_criterion(path: str | Path | None = None, data: dict | None = None):
    """Figure ``wp_criterion`` from a work-precision report (``report.json`` of rule
    wp_report, :func:`microdomains.criterion.assess`): one panel per observable
    (<s>, <s>_A) of |err| against the wall time per time unit of each setting's windows,
    error bars 2 se (the verdict's), the bound se_cell / 5 as a dashed line; filled = met,
    open = not shown, cross = not met; settings of the dt -> 0 fit joined by a line."""
    import matplotlib.pyplot as plt

    if data is None:
        data = load("wp_criterion", path)
    _require_keys(data, ("rows", "bound", "se_cell"), "the report", "wp_criterion")
    rows = data["rows"]
    if not rows:
        raise ValueError("the report has no settings (no windows?); rerun rule wp_report")
    for i, r in enumerate(rows):
        _require_keys(r, ("setting", "wall_per_time", "variant", "err_mean", "se_mean",
                          "verdict_mean"), f"report rows[{i}]", "wp_criterion")
    meta = data.get("meta", {})
    fig, axes = plt.subplots(1, len(CRITERION_OBS), figsize=style.figsize("page", 0.36),
                             squeeze=False,
                             gridspec_kw={"wspace": 0.3, "left": 0.08, "right": 0.99,
                                          "top": 0.80, "bottom": 0.17})
    colours = {r["setting"]: style.PALETTE[k % len(style.PALETTE)]
               for k, r in enumerate(rows)}
    for k, (ax, (obs, label)) in enumerate(zip(axes[0], CRITERION_OBS, strict=True)):
        bound = float(data["bound"][obs])
        ys = []
        fit = sorted((r for r in rows if not r["variant"]), key=lambda r: r["wall_per_time"])
        ax.plot([r["wall_per_time"] for r in fit],
                [max(abs(r[f"err_{obs}"]), 0.1 * bound) for r in fit],
                color="#999999", lw=0.6, zorder=1)
        for r in rows:
            err, se = abs(r[f"err_{obs}"]), r[f"se_{obs}"]
            y = max(err, 0.1 * bound)
            ys += [y + 2 * se]
            c = colours[r["setting"]]
            fill = VERDICT_FILL.get(r[f"verdict_{obs}"], "none")
            marker = "x" if fill == "x" else ("s" if r["variant"] else "o")
            lo = min(2 * se, y - 0.1 * bound)
            ax.errorbar([r["wall_per_time"]], [y], yerr=[[max(lo, 0.0)], [2 * se]],
                        fmt=marker, color=c, ms=4, mfc=c if fill == "full" else "none",
                        elinewidth=0.8, zorder=3, label=r["setting"] if k == 0 else None)
        ax.axhline(bound, color="k", lw=0.7, ls="--", zorder=2)
        ax.text(0.02, bound, r" se$_\mathrm{cell}$/5", transform=ax.get_yaxis_transform(),
                va="bottom", fontsize=6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(0.1 * bound, 1.5 * max(ys + [bound]))
        ax.set_xlabel(WALL_LABEL)
        ax.set_ylabel(f"|error| of {label}")
        ax.set_title(f"{label}: {data.get('se_cell_source', '')} se$_\\mathrm{{cell}}$ "
                     f"{data['se_cell'][obs]:.2g}")
        style.log_minor_off(ax)
        style.panel_label(ax, "AB"[k], x=-0.1, y=1.02)
    where = ", ".join(f"{name} = {meta[key]:g}" for key, name in
                      (("P", r"$\mathcal{P}$"), ("a_d", "$a_d$"), ("domain", "$D$")) if key in meta)
    fig.legend(loc="upper center", ncol=min(len(rows), 4), fontsize=6,
               bbox_to_anchor=(0.5, 1.0), columnspacing=1.0, handletextpad=0.3,
               title=f"{where}; {meta.get('windows', '?')} windows (2 s.e. bars; filled = "
                     "met, open = not shown, x = not met)", title_fontsize=6)
    return fig


MAKERS = {"wp_integrators": make_wp_integrators, "wp_master": make_wp_master,
          "wp_contact": make_wp_contact, "wp_criterion": make_wp_criterion}


def make(name: str, path: str | Path | None = None):
    """Draw work-precision figure ``name`` (one of :data:`NAMES`) from ``path`` (default: the
    repository's benchmark result)."""
    if name not in MAKERS:
        raise ValueError(f"unknown work-precision figure {name!r}; choose one of "
                         f"{', '.join(NAMES + REPORT_NAMES)}")
    return MAKERS[name](path)


def render(name: str, out: str | Path, *, input: str | Path | None = None) -> list[Path]:
    """Draw figure ``name`` from ``input`` (default: the repository's json) under the figure
    style and write ``out`` (PDF) + PNG beside it; returns the written paths.

    Raises
    ------
    ValueError : unknown name, or a json without the expected keys
    MissingData : the json does not exist (message: the file and the script that writes it)
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    if name not in MAKERS:
        raise ValueError(f"unknown work-precision figure {name!r}; choose one of "
                         f"{', '.join(NAMES + REPORT_NAMES)}")
    data = load(name, input)  # before drawing: a missing file writes nothing
    with style.theme():
        fig = MAKERS[name](data=data)
        try:
            return style.save(fig, out)
        finally:
            plt.close(fig)
