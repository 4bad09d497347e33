"""Supp. Fig. 5: tolerance dependence of the cluster statistics (``figures.supp5.tolerance``).

From each cell's ``tolerance.nc`` (the same stationary snapshots clustered at every tolerance
of ``analysis.tolerance_sweep``):

(A...) p(s) for each tolerance, one panel per cell, coloured by tolerance (the analysis
       tolerance, 0.05 rad, drawn in black);
(last two) mean cluster size and tail weight s(p = 10^-4) against the tolerance, one line per
       cell, bootstrap standard errors as error bars; the dotted line marks the analysis
       tolerance.
"""

from __future__ import annotations

import numpy as np

from . import common, style
from .data import FigureData


def make(data: FigureData):
    import matplotlib.pyplot as plt

    cells = data.cells("tolerance")
    tol0 = float(data.analysis.get("tolerance", 0.05))
    sweeps = [data.sweep(c, "tolerance") for c in cells]
    n = len(cells)
    fig, axes = plt.subplots(1, n + 2, figsize=style.figsize("page", 0.3),
                             gridspec_kw={"wspace": 0.38, "left": 0.06, "right": 0.99,
                                          "top": 0.88, "bottom": 0.18})
    cell_colours = style.PALETTE
    for k, (ax, sw) in enumerate(zip(axes[:n], sweeps, strict=True)):
        tols = sw["tolerance"].values
        colours = style.sequential(len(tols))
        s = sw["s_bin"].values
        for c, t in zip(colours, tols, strict=True):
            p = sw["pdf"].sel({"tolerance": t}).values  # dict: sel(tolerance=) is a keyword
            ok = np.isfinite(p) & (p > 0)
            black = np.isclose(t, tol0)
            ax.loglog(s[ok], p[ok], "-", color="k" if black else c, lw=1.2 if black else 0.9,
                      label=f"{t:g}")
        ax.set_title(common.cell_text(float(sw.attrs["P"]), float(sw.attrs["a_d"]),
                                      float(sw.attrs["domain"])), fontsize=6,
                     color=cell_colours[k % len(cell_colours)])
        ax.set_xlabel(style.LABELS["s"])
        if k == 0:
            ax.set_ylabel(style.LABELS["p"])
            ax.legend(title="tolerance (rad)", fontsize=5, title_fontsize=6)
    for ax, name, label in ((axes[n], "mean_size", style.LABELS["mean_s"]),
                            (axes[n + 1], "tail_weight", style.LABELS["tail"])):
        any_pos = False
        for k, sw in enumerate(sweeps):
            t = sw["tolerance"].values
            v = sw[name].values
            any_pos |= bool(np.any(np.isfinite(v) & (v > 0)))
            se = sw[f"{name}_se"].values if f"{name}_se" in sw else np.zeros_like(v)
            ax.errorbar(t, v, yerr=np.nan_to_num(se), marker="o", ms=3, lw=1.0,
                        color=cell_colours[k % len(cell_colours)])
        ax.axvline(tol0, color="#777777", ls=":", lw=0.8)
        ax.set_xscale("log")
        if any_pos:
            ax.set_yscale("log")
        else:
            common.no_data(ax, "not reached" if name == "tail_weight" else "no data")
        ax.set_xlabel(style.LABELS["tolerance"])
        ax.set_ylabel(label)
    for ax, letter in zip(axes, "ABCDEFGH", strict=False):
        style.panel_label(ax, letter, x=-0.2, y=1.02)
    return fig
