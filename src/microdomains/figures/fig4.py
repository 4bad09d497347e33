"""Paper Fig. 4: rods with varied division aspect ratio (``figures.fig4.rods``).

(A) replicate-pooled stationary p(s) for each a_d (points), with the Eq. 1 fit of the pooled
    counts (lines, ``pdf_fit_pooled`` of grid.nc, drawn over the fit range only);
(B) p(s) s^2 / Z with Z = p(s_min) s_min^2 at the left-most non-empty bin, so every curve
    starts at 1 and the tails separate;
(C) the Eq. 1 parameters c1, gamma1, c2, gamma2 against a_d with their standard errors, from
    ``tables/fits.csv``. Degenerate fits (flag ``degenerate``: too few points, a negligible
    component, parameters at a bound or undetermined) are drawn as open markers.
"""

from __future__ import annotations

import numpy as np

from . import common, style
from .data import FigureData

PARAMS = (("c1", r"$c_1$ ($A_0^{-1}$)"), ("gamma1", r"$\gamma_1$ ($A_0$)"),
          ("c2", r"$c_2$ ($A_0^{\gamma_2-1}$)"), ("gamma2", r"$\gamma_2$"))


def make(data: FigureData):
    import matplotlib.pyplot as plt

    grid, keys = data.grid_cells("rods")
    domain = max(common.values(keys, 2))
    a_ds = common.values([k for k in keys if k[2] == domain], 1)
    P = [k for k in keys if k[2] == domain][0][0]
    colours = style.sequential(len(a_ds))
    fig = plt.figure(figsize=style.figsize("page", 0.38))
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 1.15], wspace=0.33, left=0.07, right=0.99,
                          top=0.92, bottom=0.15)
    axA, axB = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
    gC = gs[2].subgridspec(2, 2, hspace=0.12, wspace=0.55)
    axC = [fig.add_subplot(gC[i, j]) for i in range(2) for j in range(2)]
    s_all = grid["s_bin"].values
    for c, a in zip(colours, a_ds, strict=True):
        s, p, _ = common.pooled_curve(grid, P, a, domain)
        if not len(s):
            continue
        lab = rf"$a_\mathrm{{d}}={a:g}$"
        axA.loglog(s, p, "o", color=c, ms=2.5, label=lab)
        fit = grid["pdf_fit_pooled"].sel(P=P, a_d=a, domain=domain).values
        ok = np.isfinite(fit) & (fit > 0)
        if ok.any():
            axA.loglog(s_all[ok], fit[ok], "-", color=c, lw=0.9)
        Z = p[0] * s[0] ** 2
        axB.loglog(s, p * s**2 / Z, "-o", color=c, ms=2, lw=1.0, label=lab)
    axA.set_xlabel(style.LABELS["s"])
    axA.set_ylabel(style.LABELS["p"])
    axA.legend(title=rf"$\mathcal{{P}}={P:g}$, $D={domain:g}$; lines: Eq. 1", fontsize=6)
    style.plain_log_labels(axB.yaxis)
    axB.set_xlabel(style.LABELS["s"])
    axB.set_ylabel(style.LABELS["ps2Z"])
    tab = data.table("fits")
    tab = tab[(np.isclose(tab["P"], P)) & (np.isclose(tab["domain"], domain))].sort_values("a_d")
    for ax, (name, label) in zip(axC, PARAMS, strict=True):
        v, se = tab[name].to_numpy(float), tab[f"{name}_se"].to_numpy(float)
        a = tab["a_d"].to_numpy(float)
        degenerate = tab["degenerate"].astype(str).str.lower().eq("true").to_numpy()
        for mask, face in ((~degenerate, style.PALETTE[0]), (degenerate, "white")):
            if mask.any():
                ax.errorbar(a[mask], v[mask], yerr=np.nan_to_num(se[mask]), fmt="o", ms=3,
                            color=style.PALETTE[0], mfc=face, lw=0.8)
        if name in ("c1", "c2", "gamma1") and np.any(np.isfinite(v) & (v > 0)):
            ax.set_yscale("log")
        ax.set_ylabel(label, fontsize=7, labelpad=1)
        ax.set_xticks(a_ds)
        ax.tick_params(labelsize=6)
        if ax in axC[2:]:
            ax.set_xlabel(r"$a_\mathrm{d}$", fontsize=7, labelpad=1)
        else:
            ax.tick_params(labelbottom=False)
        if not np.isfinite(v).any():
            common.no_data(ax, "no fit")
    for ax, letter in ((axA, "A"), (axB, "B"), (axC[0], "C")):
        style.panel_label(ax, letter, x=-0.15 if letter != "C" else -0.45, y=1.0)
    return fig
