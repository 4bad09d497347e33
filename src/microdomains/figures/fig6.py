"""Paper Fig. 6: steady states of the master equation for prescribed breakup rates.

Input: ``results/<run>/master/master.nc`` (``python -m microdomains master``; dims case x s,
variables p, beta, kind, expected_gamma / regime_s_lo / regime_s_hi per case and regime).

Columns (A) exponential, (B) power-law and (C) mixed beta(s) (cases grouped by ``kind``).
Top row: the number density scaled by the squared size, p(s) s^2 (p = A/s); bottom row: the
rate beta(s) of each case. The power laws expected from paper Eq. beta_powerlaw
(p ∝ s^gamma, so p s^2 ∝ s^(gamma + 2)) are drawn in blue over their regimes, anchored to the
solution at the regime's geometric centre and shifted up by :data:`GUIDE_OFFSET` so both stay
visible. Panel C labels the regimes (i) exponential, (ii) steep power law, (iii) shallow power
law, (iv) cut-off, at the boundaries given by the case's ``regimes[*].from``.
"""

from __future__ import annotations

import json
import math

import numpy as np

from . import style
from .data import FigureData

#: panels in order: (kind, title)
KINDS = (("exponential", r"exponential $\beta(s)$"), ("powerlaw", r"power-law $\beta(s)$"),
         ("mixed", r"mixed $\beta(s)$"))
#: the plotted size range ends where p s^2 falls below this fraction of its maximum
PLOT_FLOOR = 1.0e-8
#: the expected power-law guides are drawn this factor above the solution
GUIDE_OFFSET = 2.5
#: beta axis limits (the exponential closed form grows like e^(s/a) and is capped at 1e15)
BETA_LIMITS = (1.0e-1, 1.0e2)
ROMAN = ("i", "ii", "iii", "iv", "v", "vi")
#: solution colours (no blue: blue is reserved for the expected power laws)
CASE_COLOURS = [c for c in style.PALETTE if c != style.EXPECTED_BLUE]


def _case_label(ds, i) -> str:
    kind = str(ds["kind"].values[i])
    if kind == "exponential":
        return rf"$a={float(ds['decay_length'].values[i]):g}$"
    if kind == "powerlaw":
        g = ds["expected_gamma"].values[i]
        g = g[np.isfinite(g)]
        return rf"$\gamma_2={-float(g[0]):g}$" if g.size else str(ds["case"].values[i])
    return str(ds["case"].values[i])


def _regime_bounds(ds, case: str, s_lo: float, s_hi: float) -> list[float]:
    try:
        spec = json.loads(ds.attrs.get("parameters", "{}"))["cases"][case]["beta"]
        starts = [float(r["from"]) for r in spec.get("regimes", []) if "from" in r]
    except (KeyError, TypeError, ValueError):
        return []
    return [s_lo, *[b for b in starts if s_lo < b < s_hi], s_hi]


def make(data: FigureData):
    import matplotlib.pyplot as plt

    ds = data.master()
    for v in ("p", "beta", "kind", "expected_gamma", "regime_s_lo", "regime_s_hi"):
        if v not in ds.variables:
            raise ValueError(f"{data.run_dir / 'master' / 'master.nc'} lacks variable {v!r}; "
                             "rerun `python -m microdomains master`")
    s = ds["s"].values
    kinds = [str(k) for k in ds["kind"].values]
    fig, axes = plt.subplots(2, 3, figsize=style.figsize("page", 0.5), sharex="col",
                             gridspec_kw={"height_ratios": [1.4, 1.0], "hspace": 0.08,
                                          "wspace": 0.32, "left": 0.07, "right": 0.99,
                                          "top": 0.93, "bottom": 0.12})
    for col, (kind, title) in enumerate(KINDS):
        top, bot = axes[0, col], axes[1, col]
        idx = [i for i, k in enumerate(kinds) if k == kind]
        top.set_title(title)
        if not idx:
            top.text(0.5, 0.5, f"no '{kind}' case in master.nc", transform=top.transAxes,
                     ha="center", va="center")
        s_hi_all = s[0]
        for n, i in enumerate(idx):
            c = CASE_COLOURS[n % len(CASE_COLOURS)]
            ps2 = ds["p"].values[i] * s**2
            ok = np.isfinite(ps2) & (ps2 > 0)
            if not ok.any():
                continue
            keep = ok & (ps2 >= PLOT_FLOOR * ps2[ok].max())
            last = int(np.flatnonzero(keep)[-1])
            sl = slice(0, last + 1)
            s_hi_all = max(s_hi_all, s[last])
            top.loglog(s[sl], np.where(keep[sl], ps2[sl], np.nan), color=c,
                       label=_case_label(ds, i))
            b = ds["beta"].values[i]
            bot.loglog(s[sl], np.where(b[sl] > 0, b[sl], np.nan), color=c)
            for r in range(ds.sizes.get("regime", 0)):
                g = float(ds["expected_gamma"].values[i, r])
                lo = float(ds["regime_s_lo"].values[i, r])
                hi = min(float(ds["regime_s_hi"].values[i, r]), float(s[last]))
                if not (math.isfinite(g) and hi > lo):
                    continue
                mid = math.sqrt(lo * hi)
                anchor = float(np.interp(math.log(mid), np.log(s[ok]), np.log(ps2[ok])))
                xs = np.geomspace(lo, hi, 20)
                ys = GUIDE_OFFSET * math.exp(anchor) * (xs / mid) ** (g + 2.0)
                top.loglog(xs, ys, color=style.EXPECTED_BLUE, lw=1.0, ls="--",
                           label="expected, Eq. (beta_powerlaw)" if (n == 0 and r == 0) else None)
            if kind == "mixed":
                bounds = _regime_bounds(ds, str(ds["case"].values[i]), float(s[0]),
                                        float(s[last]))
                for k in range(len(bounds) - 1):
                    x = math.sqrt(bounds[k] * bounds[k + 1])
                    top.text(x, 0.97, f"({ROMAN[k % len(ROMAN)]})", transform=
                             top.get_xaxis_transform(), ha="center", va="top", fontsize=7)
                    if k > 0:
                        for ax in (top, bot):
                            ax.axvline(bounds[k], color="#999999", lw=0.5, ls=":")
        top.set_xlim(s[0], s_hi_all)
        bot.set_ylim(*BETA_LIMITS)
        top.set_ylabel(style.LABELS["ps2"])
        bot.set_ylabel(style.LABELS["beta"])
        bot.set_xlabel(style.LABELS["s"])
        if idx:
            top.legend(loc="lower left", fontsize=6)
        style.panel_label(top, "ABC"[col], x=-0.18, y=1.0)
    return fig
