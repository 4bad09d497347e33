"""Supp. Fig. 4: close-up mosaics of pointy packings (rows displaced by half a width).

One row per cell of ``figures.supp4.mosaic``; :data:`N_TILES` close-ups of its last snapshot,
each centred on the centroid of one of the largest microdomains (clusters of the analysis
tolerance, :func:`microdomains.clusters.find_clusters`, canonical order), skipping clusters
whose window would leave the domain or overlap an earlier window. Agents are drawn as true
outlines coloured by nematic orientation, the members of the centred cluster outlined in black,
so that the staggered rows (neighbouring rows shifted by w/2, King & Kamien) are visible.
"""

from __future__ import annotations

import numpy as np

from . import colony, common, style
from .data import FigureData

#: close-ups per cell
N_TILES = 4
#: half-side of a close-up, in division lengths L_d = a_d w
HALF_SIDE_LD = 1.25


def tile_centres(frame, cl, half: float, domain: float, n: int = N_TILES) -> list[tuple]:
    """Centres (cx, cy, cluster) of up to ``n`` windows on the largest clusters."""
    out = []
    for c in range(cl.n_clusters):
        cx, cy = float(cl.cx[c]), float(cl.cy[c])
        if np.hypot(cx, cy) + half * np.sqrt(2.0) > 0.5 * domain:
            continue
        if any(max(abs(cx - x), abs(cy - y)) < 2.0 * half for x, y, _ in out):
            continue
        out.append((cx, cy, c))
        if len(out) == n:
            break
    if not out and cl.n_clusters:  # small domain: take the largest cluster anyway
        out.append((float(cl.cx[0]), float(cl.cy[0]), 0))
    return out


def make(data: FigureData):
    import matplotlib.pyplot as plt

    from ..clusters import find_clusters

    cells = data.cells("mosaic")
    tol = float(data.analysis.get("tolerance", 0.05))
    n_rows = max(len(cells), 1)
    fig, axes = plt.subplots(n_rows, N_TILES + 1, squeeze=False,
                             figsize=style.figsize("page", 0.24 * n_rows + 0.04),
                             gridspec_kw={"width_ratios": [1.0] * N_TILES + [0.5],
                                          "wspace": 0.06, "hspace": 0.18, "left": 0.05,
                                          "right": 0.98, "top": 0.92, "bottom": 0.03})
    for row, cell in enumerate(cells):
        traj = data.trajectory(cell, "mosaic")
        P, w, D, a_d = (float(traj.attrs[a]) for a in ("P", "width", "domain", "a_d"))
        f = traj.frame(-1)
        cl = find_clusters(f["x"], f["y"], f["theta"], f["length"], P=P, width=w,
                           tolerance=tol, ids=f["id"])
        half = HALF_SIDE_LD * a_d * w
        tiles = tile_centres(f, cl, half, D)
        for j in range(N_TILES):
            ax = axes[row, j]
            if j >= len(tiles):
                ax.set_visible(False)
                continue
            cx, cy, c = tiles[j]
            edge = np.where((cl.labels == c)[:, None], style.mpl_color("k"),
                            style.mpl_color("#777777"))
            lw = np.where(cl.labels == c, 0.6, 0.2)
            colony.draw_colony(ax, f, P=P, width=w, extent=(cx - half, cx + half, cy - half,
                                                            cy + half),
                               bar=1.0 if j == 0 else None, edgecolor=edge, linewidth=lw)
            ax.set_title(f"cluster {c + 1}: $s={cl.size[c]:.0f}\\,A_0$", fontsize=6, pad=2)
        axes[row, 0].text(-0.04, 0.5, common.cell_text(P, a_d), transform=axes[row, 0].transAxes,
                          rotation=90, ha="right", va="center", fontsize=7)
        wheel_ax = axes[row, N_TILES]
        wheel_ax.set_axis_off()
        if row == 0:
            style.colour_wheel(fig, style.square_in(fig, wheel_ax, 0.8))
    fig.suptitle(f"last snapshot, $t={traj.time[-1]:.1f}$; tolerance {tol:g} rad", fontsize=7)
    return fig
