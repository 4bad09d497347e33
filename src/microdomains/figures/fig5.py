"""Paper Fig. 5: size distributions for varied pointiness (``figures.fig5.grid``).

(A) p(s) s^2 (replicate-pooled, stationary) in one panel per pointiness of
    :data:`PANEL_P` present in the selection (all of the selection's P if none is), coloured
    by a_d;
(B) phase diagram of the tail weight s(p = 10^-4) over P x a_d (``tables/phase.csv``), log
    colour scale: dark = the density falls to 10^-4 at small sizes (exponential decay),
    light = heavy tails. Cells where p(s) never falls to 10^-4 within the observed sizes
    (flag ``not_reached``) are hatched; cells without data are left white.
"""

from __future__ import annotations

import numpy as np

from . import common, style
from .data import FigureData

#: pointiness values of panel A (paper: 0.5, 1, 1.5)
PANEL_P = (0.5, 1.0, 1.5)


def make(data: FigureData):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    grid, keys = data.grid_cells("grid")
    domain = max(common.values(keys, 2))
    keys = [k for k in keys if k[2] == domain]
    Ps = common.values(keys, 0)
    a_ds = common.values(keys, 1)
    panel_P = [p for p in Ps if any(np.isclose(p, q) for q in PANEL_P)] or Ps
    colours = dict(zip(a_ds, style.sequential(len(a_ds)), strict=True))
    fig = plt.figure(figsize=style.figsize("page", 0.36))
    gs = fig.add_gridspec(1, 2, width_ratios=[2.2, 1.0], wspace=0.22, left=0.07, right=0.93,
                          top=0.9, bottom=0.16)
    gA = gs[0].subgridspec(1, len(panel_P), wspace=0.12)
    axA = [fig.add_subplot(gA[i]) for i in range(len(panel_P))]
    for i, (ax, P) in enumerate(zip(axA, panel_P, strict=True)):
        for a in a_ds:
            s, p, _ = common.pooled_curve(grid, P, a, domain)
            if len(s):
                ax.loglog(s, p * s**2, "-o", ms=1.8, lw=0.9, color=colours[a],
                          label=rf"${a:g}$")
        ax.set_title(rf"$\mathcal{{P}}={P:g}$", fontsize=7)
        ax.set_xlabel(style.LABELS["s"])
        if i == 0:
            ax.set_ylabel(style.LABELS["ps2"])
        else:
            ax.sharey(axA[0])
            ax.sharex(axA[0])
            ax.tick_params(labelleft=False)
    axA[-1].legend(title=r"$a_\mathrm{d}$", fontsize=6, loc="lower right")
    # phase diagram
    axB = fig.add_subplot(gs[1])
    tab = data.table("phase")
    tab = tab[np.isclose(tab["domain"], domain)]
    z = np.full((len(a_ds), len(Ps)), np.nan)
    flags = np.full(z.shape, "", dtype=object)
    for _, row in tab.iterrows():
        i = int(np.argmin(np.abs(np.array(a_ds) - row["a_d"])))
        j = int(np.argmin(np.abs(np.array(Ps) - row["P"])))
        if np.isclose(a_ds[i], row["a_d"]) and np.isclose(Ps[j], row["P"]):
            z[i, j] = row["tail_weight"]
            flags[i, j] = str(row["tail_weight_flag"])
    edges = lambda v: np.concatenate([[v[0] - 0.5 * _step(v)],  # noqa: E731
                                      0.5 * (np.asarray(v[1:]) + np.asarray(v[:-1])),
                                      [v[-1] + 0.5 * _step(v)]])
    xe, ye = edges(Ps), edges(a_ds)
    zm = np.ma.masked_invalid(np.where(z > 0, z, np.nan))
    cmap = style.mpl_cmap(style.DENSITY_CMAP, bad="white")
    if zm.count():
        m = axB.pcolormesh(xe, ye, zm, cmap=cmap, shading="flat",
                           norm=LogNorm(vmin=float(zm.min()), vmax=max(float(zm.max()),
                                                                         float(zm.min()) * 1.01)))
        cb = fig.colorbar(m, ax=axB, pad=0.03, fraction=0.08)
        cb.set_label(style.LABELS["tail"])
    else:
        common.no_data(axB, "no tail weight reached")
    for i in range(len(a_ds)):
        for j in range(len(Ps)):
            if flags[i, j] and flags[i, j] != "ok" and not np.isfinite(z[i, j]):
                axB.add_patch(plt.Rectangle((xe[j], ye[i]), xe[j + 1] - xe[j], ye[i + 1] - ye[i],
                                            fill=False, hatch="////", ec="#888888", lw=0))
    axB.set_xlim(xe[0], xe[-1])
    axB.set_ylim(ye[0], ye[-1])
    axB.set_xticks(Ps)
    axB.set_yticks(a_ds)
    axB.set_xlabel(style.LABELS["P"])
    axB.set_ylabel(style.LABELS["a_d"])
    axB.set_title(f"$D={domain:g}$; hatched: $p$ stays above $10^{{-4}}$", fontsize=6)
    style.panel_label(axA[0], "A", x=-0.2, y=1.02)
    style.panel_label(axB, "B", x=-0.25, y=1.02)
    return fig


def _step(v) -> float:
    v = np.asarray(v, dtype=float)
    return float(np.min(np.diff(v))) if len(v) > 1 else 1.0
