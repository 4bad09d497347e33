"""Paper Fig. 2: snapshots, a tracked microdomain, p(s) of rods, mean size against P.

(A) last snapshot of each cell of ``figures.fig2.snapshots`` (paper: (P, a_d) = (1, 2),
    (0.5, 2), (1.5, 5), (1, 5), (0.5, 5) as i-v, in the config's order), whole domain,
    coloured by nematic orientation (colour wheel);
(B) a microdomain of ``figures.fig2.tracking`` followed over :data:`N_TRACK` snapshots
    (Δt = the snapshot interval, 0.5) with :func:`microdomains.tracking.track_domain`: the
    members of the chosen cluster at the start frame and their descendants, coloured by the
    cluster they belong to in each frame (largest piece first); other agents grey. The start
    frame is the one, among the second half of the run with N_TRACK frames left, where the
    largest cluster is largest (so the domain is seen at its peak and breaking up);
(C) p(s) (replicate-pooled, stationary) for the rods of ``figures.fig2.rods``;
(D) mean cluster size <s> against P for each a_d of ``figures.fig2.pointiness``, with the
    bootstrap standard errors as error bars.
"""

from __future__ import annotations

import numpy as np

from . import colony, common, style
from .data import FigureData

#: snapshots in panel B
N_TRACK = 6
#: pieces of the tracked domain drawn in distinct colours (the rest dark grey)
N_PIECES = 4
#: panel B follows a cluster whose centroid is within this fraction of the radius
INTERIOR = 0.5
ROMAN = ("i", "ii", "iii", "iv", "v", "vi", "vii", "viii")


def panel_snapshots(fig, axes, data: FigureData) -> None:
    cells = data.cells("snapshots")
    for ax in axes[len(cells):]:
        ax.set_visible(False)
    for k, (ax, cell) in enumerate(zip(axes, cells, strict=False)):
        traj = data.trajectory(cell, "snapshots")
        P, w, D = (float(traj.attrs[a]) for a in ("P", "width", "domain"))
        f = traj.frame(-1)
        colony.draw_colony(ax, f, P=P, width=w, extent=0.5 * (D + float(traj.attrs["a_d"]) * w),
                           bar=colony.nice_bar(D) if k == 0 else None, linewidth=0.1)
        ax.set_title(f"({ROMAN[k % len(ROMAN)]}) " + common.cell_text(P, float(traj.attrs["a_d"])),
                     fontsize=7, pad=2)


def choose_start(traj, tolerance: float, n_track: int = N_TRACK) -> tuple[int, int]:
    """Start frame and cluster label of panel B (see the module docstring): the largest
    cluster whose centroid lies within :data:`INTERIOR` R of the centre (so it is not carried
    out of the domain while it is followed)."""
    from ..clusters import find_clusters

    P, w = float(traj.attrs["P"]), float(traj.attrs["width"])
    last = traj.n_frames - n_track
    if last < 0:
        raise ValueError(
            f"{traj.path} has {traj.n_frames} snapshots; panel 2B needs at least {n_track}. "
            "Simulate longer (t_end of figures.fig2.tracking)"
        )
    first = min(traj.n_frames // 2, last)
    R = 0.5 * float(traj.attrs["domain"])
    best, best_c, best_s = last, 0, -1.0
    for k in range(first, last + 1):
        f = traj.frame(k)
        if len(f["x"]) == 0:
            continue
        cl = find_clusters(f["x"], f["y"], f["theta"], f["length"], P=P, width=w,
                           tolerance=tolerance, ids=f["id"])
        inner = np.flatnonzero(cl.radius < INTERIOR * R)
        if inner.size and cl.size[inner[0]] > best_s:  # canonical order: largest first
            best, best_c, best_s = k, int(inner[0]), float(cl.size[inner[0]])
    return best, best_c


def panel_tracking(axes, data: FigureData) -> None:
    from ..tracking import track_domain

    cell = data.cells("tracking")[0]
    traj = data.trajectory(cell, "tracking")
    tol = float(data.analysis.get("tolerance", 0.05))
    P, w = float(traj.attrs["P"]), float(traj.attrs["width"])
    n = min(len(axes), traj.n_frames)
    start, label = choose_start(traj, tol, n)
    tr = track_domain(traj, float(traj.time[start]), label, tolerance=tol, n_frames=n)
    # one window size for all frames: the largest extent of the tracked agents
    centres, half = [], 0.0
    for k, m in zip(tr.frames, tr.masks, strict=True):
        f = traj.frame(k)
        if not m.any():  # the domain left the disk: keep the last view
            centres.append(centres[-1] if centres else (0.0, 0.0))
            continue
        A = f["length"][m]
        cx = float(np.average(f["x"][m], weights=A))
        cy = float(np.average(f["y"][m], weights=A))
        centres.append((cx, cy))
        r = np.hypot(f["x"][m] - cx, f["y"][m] - cy) + 0.5 * f["length"][m]
        half = max(half, float(r.max()))
    half = 1.15 * max(half, 2.0 * w)
    for j, ax in enumerate(axes):
        if j >= len(tr.frames):
            ax.set_visible(False)
            continue
        k, m, lab = tr.frames[j], tr.masks[j], tr.labels[j]
        f = traj.frame(k)
        colours = np.tile(np.array(style.mpl_color(style.NEUTRAL)), (len(f["x"]), 1))
        if m.any():
            pieces = np.unique(lab[m])
            area = np.array([f["length"][m & (lab == c)].sum() for c in pieces])
            order = pieces[np.argsort(-area, kind="stable")]
            for rank, c in enumerate(order):
                col = style.PALETTE[rank] if rank < N_PIECES else "#444444"
                colours[m & (lab == c)] = style.mpl_color(col)
        cx, cy = centres[j]
        colony.draw_colony(ax, f, P=P, width=w, colors=colours,
                           extent=(cx - half, cx + half, cy - half, cy + half),
                           bar=colony.nice_bar(2 * half) if j == 0 else None, linewidth=0.15)
        n_pieces = len(np.unique(lab[m])) if m.any() else 0
        ax.set_title(f"$t={traj.time[k]:.1f}$ ({n_pieces} piece{'s' if n_pieces != 1 else ''})",
                     fontsize=7, pad=2)
    axes[0].text(0.0, -0.04, common.cell_text(P, float(traj.attrs["a_d"])),
                 transform=axes[0].transAxes, fontsize=6, va="top")


def panel_rods(ax, data: FigureData) -> None:
    grid, keys = data.grid_cells("rods")
    domain = max(common.values(keys, 2))
    a_ds = [a for a in common.values(keys, 1)]
    colours = style.sequential(len(a_ds))
    for c, a in zip(colours, a_ds, strict=True):
        for P in common.values([k for k in keys if k[1] == a and k[2] == domain], 0):
            s, p, se = common.pooled_curve(grid, P, a, domain)
            if not len(s):
                continue
            ax.errorbar(s, p, yerr=np.where(np.isfinite(se) & (se < p), se, 0.0), color=c,
                        marker="o", ms=2.5, lw=1.0, label=rf"$a_\mathrm{{d}}={a:g}$")
    common.log_axes(ax)
    ax.set_xlabel(style.LABELS["s"])
    ax.set_ylabel(style.LABELS["p"])
    ax.legend(title=rf"rods ($\mathcal{{P}}=1$), $D={domain:g}$")


def panel_mean_vs_P(ax, data: FigureData) -> None:
    grid, keys = data.grid_cells("pointiness")
    domain = max(common.values(keys, 2))
    a_ds = common.values(keys, 1)
    colours = style.sequential(len(a_ds))
    for c, a in zip(colours, a_ds, strict=True):
        Ps = common.values([k for k in keys if k[1] == a and k[2] == domain], 0)
        m = np.array([common.scalar(grid, "mean_size", P, a, domain) for P in Ps])
        ax.errorbar(Ps, m[:, 0], yerr=np.nan_to_num(m[:, 1]), color=c, marker="o", ms=3,
                    lw=1.0, label=rf"$a_\mathrm{{d}}={a:g}$")
    ax.set_yscale("log")
    style.plain_log_labels(ax.yaxis)
    ax.set_xlabel(style.LABELS["P"])
    ax.set_ylabel(style.LABELS["mean_s"])
    ax.set_xticks([0.0, 0.5, 1.0, 1.5, 2.0])
    ax.set_xlim(-0.1, 2.1)
    ax.legend(title=f"$D={domain:g}$")


def make(data: FigureData):
    import matplotlib.pyplot as plt

    n_snap = max(len(data.cells("snapshots")), 1)
    fig = plt.figure(figsize=style.figsize("page", 0.9))
    gs = fig.add_gridspec(3, 1, height_ratios=[1.0, 0.95, 1.25], hspace=0.3, left=0.07,
                          right=0.98, top=0.96, bottom=0.07)
    top = gs[0].subgridspec(1, n_snap + 1, width_ratios=[1.0] * n_snap + [0.45], wspace=0.05)
    axA = [fig.add_subplot(top[i]) for i in range(n_snap)]
    panel_snapshots(fig, axA, data)
    cax = fig.add_subplot(top[n_snap])
    cax.set_axis_off()
    style.colour_wheel(fig, style.square_in(fig, cax, 0.8))
    mid = gs[1].subgridspec(1, N_TRACK, wspace=0.05)
    axB = [fig.add_subplot(mid[i]) for i in range(N_TRACK)]
    panel_tracking(axB, data)
    bot = gs[2].subgridspec(1, 2, wspace=0.28)
    axC, axD = fig.add_subplot(bot[0]), fig.add_subplot(bot[1])
    panel_rods(axC, data)
    panel_mean_vs_P(axD, data)
    for ax, letter in ((axA[0], "A"), (axB[0], "B"), (axC, "C"), (axD, "D")):
        style.panel_label(ax, letter, x=-0.05 if letter in "AB" else -0.12, y=1.02)
    return fig
