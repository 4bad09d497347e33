"""Issue 9's criterion over observable windows (:mod:`microdomains.workprecision`): the
dt -> 0 fit, each setting's error with its standard error, and the verdict.

Contract
--------
- :func:`dt_fit` fits y = a_seed + b dt to the windows of the settings in the fit (labels
  without a :data:`~microdomains.workprecision.VARIANT_TAGS` word): a_seed is the dt -> 0
  reference of scene ``seed``; windows of one seed must come from one scene
  (:func:`check_one_scene_per_seed`).
- :func:`assess` gives per setting its error against that reference with a standard error
  that includes the reference's own (the fit covariance, :func:`deviation`), the bound
  se_cell / 5, and a verdict (:func:`verdict`): ``met`` (|err| + 2 se below the bound),
  ``not met`` (|err| - 2 se above it) or ``not shown``, with the number of windows per setting
  that would decide it at the present noise (:func:`windows_needed`).
- Pure numpy on JSON-able records; no simulator import.
"""

from __future__ import annotations

import math

import numpy as np

from .workprecision import OBS, REFERENCE, SETTINGS, is_variant, setting_dt

#: a paper cell: replicates x stationary time units (its uncertainty from the window noise)
PAPER_REPLICATES = 3
PAPER_STATIONARY = 19.0
#: a verdict needs |err| +- this many standard errors on one side of the bound
VERDICT_SIGMAS = 2.0


def check_one_scene_per_seed(windows: list[dict]) -> None:
    """The fit keys scenes by seed: windows of one seed must share one scene, by
    :func:`scene_digest` (records from before digests count as one unknown scene: they may
    be pooled with each other, not with records that carry a digest)."""
    by: dict[int, set] = {}
    for r in windows:
        by.setdefault(r["seed"], set()).add(r.get("scene_digest", "unknown"))
    mixed = {s: sorted(d) for s, d in by.items() if len(d) > 1}
    if mixed:
        raise ValueError(f"windows of scene seed(s) {sorted(mixed)} come from different scenes "
                         f"(digests {mixed}; 'unknown' = a record from before digests): a "
                         "regrown scene needs new windows of every setting; remove the old "
                         "windows or keep them apart")


def dt_fit(windows: list[dict]) -> dict:
    """Per observable, the least-squares fit y(seed, dt) = a_seed + b dt over the windows of
    the settings in the fit (seed offsets, one common slope): the dt -> 0 extrapolation that
    uses every window. Returns per observable b, se(b), the residual std sigma_w (the noise
    of one window), the reference a_seed, its covariance and the degrees of freedom;
    ``ValueError`` when the fit is underdetermined (fewer than two steps, no residual)."""
    check_one_scene_per_seed(windows)
    recs = [r for r in windows if not is_variant(r["setting"])]
    seeds = sorted({r["seed"] for r in recs})
    dts = np.array([setting_dt(r["setting"]) for r in recs])
    dof = len(recs) - len(seeds) - 1
    if len(set(dts.tolist())) < 2 or dof < 1:
        raise ValueError(f"the dt -> 0 fit needs windows of at least two steps and one degree "
                         f"of freedom; have {len(recs)} windows of steps "
                         f"{sorted(set(dts.tolist()))} over {len(seeds)} scene seeds "
                         "(add settings without 'guards'/'gershgorin', e.g. the REFERENCE ones)")
    X = np.zeros((len(recs), len(seeds) + 1))
    for i, r in enumerate(recs):
        X[i, seeds.index(r["seed"])] = 1.0
    X[:, -1] = dts
    out = {"seeds": seeds, "n_windows": len(recs)}
    pinv = np.linalg.pinv(X.T @ X)
    for k in OBS:
        y = np.array([r[k] for r in recs])
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        resid = y - X @ coef
        sigma = float(np.sqrt(resid @ resid / dof))
        cov = sigma**2 * pinv
        out[k] = {"slope": float(coef[-1]), "se_slope": float(math.sqrt(cov[-1, -1])),
                  "sigma_window": sigma, "ref": {s: float(coef[i]) for i, s in enumerate(seeds)},
                  "ref_cov": cov[:-1, :-1].tolist(), "dof": dof}
    return out


def paper_cell_uncertainty(fit: dict, length: float) -> dict:
    """Standard error of a paper cell's mean observable from the window noise, assuming
    windows of ``length`` are independent: PAPER_REPLICATES x PAPER_STATIONARY / length such
    windows. Correlations longer than a window make the true uncertainty larger, so this
    bound is the stricter one."""
    n = PAPER_REPLICATES * PAPER_STATIONARY / length
    return {k: fit[k]["sigma_window"] / math.sqrt(n) for k in OBS}


def deviation(fit: dict, recs: list[dict], k: str) -> tuple[float, float]:
    """Mean of (y - a_seed) over ``recs`` and its standard error: the windows' noise
    sigma_w / sqrt(n) and the reference's own, c^T Cov(a) c with c_s the share of the
    windows from scene s (the reference is fitted, not known)."""
    f = fit[k]
    seeds = fit["seeds"]
    use = [r for r in recs if r["seed"] in f["ref"]]
    if not use:
        raise ValueError(f"no window of scene seeds {seeds} for this setting")
    dev = float(np.mean([r[k] - f["ref"][r["seed"]] for r in use]))
    c = np.array([sum(r["seed"] == s for r in use) for s in seeds], float) / len(use)
    var = f["sigma_window"] ** 2 / len(use) + float(c @ np.asarray(f["ref_cov"]) @ c)
    return dev, math.sqrt(var)


def verdict(err: float, se: float, bound: float, sigmas: float = VERDICT_SIGMAS) -> str:
    """``met`` if |err| + sigmas se < bound, ``not met`` if |err| - sigmas se > bound, else
    ``not shown``."""
    if abs(err) + sigmas * se < bound:
        return "met"
    if abs(err) - sigmas * se > bound:
        return "not met"
    return "not shown"


def windows_needed(err: float, se: float, n: int, bound: float,
                   sigmas: float = VERDICT_SIGMAS) -> float:
    """Windows per setting that would make the verdict at the present |err| and noise
    (se ~ 1/sqrt(n)); inf when |err| is at the bound."""
    gap = abs(bound - abs(err))
    if gap == 0.0:
        return math.inf
    return float(math.ceil(n * (sigmas * se / gap) ** 2))


def assess(windows: list[dict], length: float, se_cell: dict | None = None) -> dict:
    """The criterion for every setting with windows: ``{"fit", "se_cell", "bound", "rows"}``.

    Each row: setting, number of windows, cost (mean wall s and rhs per time unit of its
    windows), and per observable the error (fit settings: b dt +- se(b) dt; variants: their
    :func:`deviation` from the reference), the verdict against se_cell / 5 and the windows
    needed. ``se_cell``: a paper cell's standard error per observable (e.g. from the
    replicates of a whole cell); default the window-noise estimate
    (:func:`paper_cell_uncertainty`)."""
    fit = dt_fit(windows)
    est = paper_cell_uncertainty(fit, length)
    cell = {k: float((se_cell or {}).get(k, est[k])) for k in OBS}
    bound = {k: cell[k] / 5.0 for k in OBS}
    by: dict[str, list] = {}
    for r in windows:
        by.setdefault(r["setting"], []).append(r)
    rows = []
    for lab in [s[0] for s in SETTINGS + REFERENCE]:
        recs = by.get(lab)
        if not recs:
            continue
        dt = setting_dt(lab)
        row = {"setting": lab, "windows": len(recs), "dt": dt, "variant": is_variant(lab),
               "wall_per_time": float(np.mean([r["wall_per_time"] for r in recs])),
               "rhs_per_time": float(np.mean([r["rhs_per_time"] for r in recs])),
               "rejected": float(np.sum([r["rejected_steps"] for r in recs]))}
        for k in OBS:
            row[k] = float(np.mean([r[k] for r in recs]))
            if is_variant(lab):
                err, se = deviation(fit, recs, k)
            else:
                err, se = fit[k]["slope"] * dt, fit[k]["se_slope"] * dt
            row[f"err_{k}"], row[f"se_{k}"] = err, se
            row[f"verdict_{k}"] = verdict(err, se, bound[k])
            row[f"needed_{k}"] = windows_needed(err, se, len(recs), bound[k])
        rows.append(row)
    return {"fit": fit, "se_cell": cell, "se_cell_estimate": est,
            "se_cell_source": "given" if se_cell else "window noise", "bound": bound,
            "rows": rows}


def report_markdown(result: dict, meta: dict) -> str:
    """The criterion table of :func:`assess` as markdown (``meta``: scene and window
    parameters, code version, shown in the header)."""
    b = result["bound"]
    lines = ["# Work-precision windows (microdomains.workprecision)", "",
             "Scenes and windows: " + ", ".join(f"{k} = {v}" for k, v in meta.items()) + ".",
             "",
             f"Criterion: |err| < se_cell / 5 ({result['se_cell_source']}: se_cell "
             + ", ".join(f"{k} {result['se_cell'][k]:.3g}" for k in OBS)
             + f"), decided at {VERDICT_SIGMAS:g} standard errors; err of a setting in the "
             "fit = b dt +- se(b) dt, of a variant = its windows minus the fitted dt -> 0 "
             "reference, +- the windows' noise and the reference's own.", "",
             "| setting | windows | wall s / time unit | rhs / time unit | "
             + " | ".join(f"err {k} | verdict {k} (bound {b[k]:.2g}) | windows needed"
                          for k in OBS) + " |",
             "|---|---|---|---|" + "---|---|---|" * len(OBS)]
    for r in result["rows"]:
        cells = [r["setting"], str(r["windows"]), f"{r['wall_per_time']:.1f}",
                 f"{r['rhs_per_time']:.0f}"]
        for k in OBS:
            need = r[f"needed_{k}"]
            cells += [f"{r[f'err_{k}']:+.3g} ± {r[f'se_{k}']:.2g}", r[f"verdict_{k}"],
                      "-" if r[f"verdict_{k}"] != "not shown" else
                      ("inf" if math.isinf(need) else f"{need:.0f}")]
        lines.append("| " + " | ".join(cells) + " |")
    fit = result["fit"]
    lines += ["", f"Fit: {fit['n_windows']} windows of the fit settings over scene seeds "
              f"{fit['seeds']}; " + ", ".join(
                  f"{k}: b = {fit[k]['slope']:+.3g} ± {fit[k]['se_slope']:.2g}, sigma_w = "
                  f"{fit[k]['sigma_window']:.3g}" for k in OBS) + "."]
    return "\n".join(lines) + "\n"
