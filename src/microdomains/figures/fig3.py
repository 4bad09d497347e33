"""Paper Fig. 3: general properties of the size distributions (rods).

(A) p(s) against relative radius r/R of the cluster centroid (``figures.fig3.radial``, from
    ``counts_by_radius`` of grid.nc, replicates summed): joint density
    n(r, s) / (N Δs Δ(r/R)), log colour scale, white = no cluster observed;
(B) p(s) of every snapshot of a developing colony (``figures.fig3.transient``, from
    ``counts_by_time`` of the cell's stats.nc): instantaneous densities
    n_t(s) / (N_t Δs) against time, same colour convention; dashed line: t_fill, the start
    of the stationary window chosen by the analysis;
(C) mean cluster size against a_d, one line per domain size (``figures.fig3.domains``),
    bootstrap s.e. as error bars;
(D) p(s) s^2 for each domain size at the largest a_d of ``figures.fig3.domains`` (paper: 6),
    inset p(s) on log-log axes.
"""

from __future__ import annotations

import numpy as np

from . import common, style
from .data import FigureData


def _mesh(ax, x_edges, y_edges, z, label: str, fig):
    from matplotlib.colors import LogNorm

    zm = np.ma.masked_where(~(np.isfinite(z) & (z > 0)), z)
    if zm.count() == 0:
        common.no_data(ax, "no clusters")
        return None
    norm = LogNorm(vmin=float(zm.min()), vmax=float(zm.max()))
    cmap = style.mpl_cmap(style.DENSITY_CMAP, bad="white")
    m = ax.pcolormesh(x_edges, y_edges, zm, cmap=cmap, norm=norm, shading="flat",
                      rasterized=True)
    cb = fig.colorbar(m, ax=ax, pad=0.02, fraction=0.06)
    cb.set_label(label)
    return m


def panel_radial(ax, fig, data: FigureData) -> None:
    grid, keys = data.grid_cells("radial")
    P, a_d, D = keys[0]
    g = grid.sel(P=P, a_d=a_d, domain=D)
    counts = g["counts_by_radius"].fillna(0).sum("replicate").values  # (r_bin, s_bin)
    s_edges = common.edges_of(grid)
    r_edges = np.append(grid["r_rel_lower"].values, grid["r_rel_upper"].values[-1])
    total = counts.sum()
    dens = counts / max(total, 1) / np.diff(s_edges)[None, :] / np.diff(r_edges)[:, None]
    used = np.flatnonzero(counts.sum(0) > 0)
    hi = s_edges[used[-1] + 2] if used.size else s_edges[-1]
    _mesh(ax, s_edges, r_edges, dens, r"$p(s, r/R)$ ($A_0^{-1}$)", fig)
    ax.set_xscale("log")
    ax.set_xlim(s_edges[0], min(hi, s_edges[-1]))
    ax.set_ylim(r_edges[0], r_edges[-1])
    ax.set_xlabel(style.LABELS["s"])
    ax.set_ylabel(style.LABELS["r_rel"])
    ax.set_title(common.cell_text(P, a_d, D), fontsize=7)


def panel_transient(ax, fig, data: FigureData) -> None:
    cell = data.cells("transient")[0]
    st = data.stats(cell, "transient")
    t = st["time"].values
    counts = st["counts_by_time"].values.astype(float)  # (frame, s_bin)
    n = st["n_clusters"].values.astype(float)
    s_edges = common.edges_of(st)
    with np.errstate(invalid="ignore", divide="ignore"):
        dens = counts / n[:, None] / np.diff(s_edges)[None, :]
    dt = np.diff(t).mean() if len(t) > 1 else 1.0
    t_edges = np.concatenate([[t[0] - dt / 2], 0.5 * (t[1:] + t[:-1]), [t[-1] + dt / 2]])
    _mesh(ax, t_edges, s_edges, dens.T, style.LABELS["p"], fig)
    used = np.flatnonzero(counts.sum(0) > 0)
    hi = s_edges[used[-1] + 2] if used.size else s_edges[-1]
    ax.set_yscale("log")
    ax.set_ylim(s_edges[0], min(hi, s_edges[-1]))
    t_fill = float(st.attrs.get("t_stationary", np.nan))
    if np.isfinite(t_fill):
        ax.axvline(t_fill, color="k", ls="--", lw=0.8)
        ax.text(t_fill, 0.97, r" $t_\mathrm{stat}$", transform=ax.get_xaxis_transform(),
                va="top", ha="left", fontsize=6)
    ax.set_xlabel(style.LABELS["t"])
    ax.set_ylabel(style.LABELS["s"])
    ax.set_title(common.cell_text(float(st.attrs["P"]), float(st.attrs["a_d"]),
                                  float(st.attrs["domain"])), fontsize=7)


def panel_mean_domain(ax, data: FigureData) -> None:
    grid, keys = data.grid_cells("domains")
    domains = common.values(keys, 2)
    colours = style.sequential(len(domains))
    for c, D in zip(colours, domains, strict=True):
        sub = [k for k in keys if k[2] == D]
        a_ds = common.values(sub, 1)
        P = sub[0][0]
        m = np.array([common.scalar(grid, "mean_size", P, a, D) for a in a_ds])
        ax.errorbar(a_ds, m[:, 0], yerr=np.nan_to_num(m[:, 1]), color=c, marker="o", ms=3,
                    lw=1.0, label=f"$D={D:g}$")
    ax.set_yscale("log")
    style.plain_log_labels(ax.yaxis)
    ax.set_xlabel(style.LABELS["a_d"])
    ax.set_ylabel(style.LABELS["mean_s"])
    ax.legend()


def panel_domain_tails(ax, data: FigureData) -> None:
    grid, keys = data.grid_cells("domains")
    a_d = max(common.values(keys, 1))
    sub = [k for k in keys if k[1] == a_d]
    domains = common.values(sub, 2)
    colours = style.sequential(len(domains))
    inset = ax.inset_axes((0.62, 0.58, 0.36, 0.4))
    for c, D in zip(colours, domains, strict=True):
        P = [k for k in sub if k[2] == D][0][0]
        s, p, _ = common.pooled_curve(grid, P, a_d, D)
        ax.plot(s, p * s**2, color=c, marker="o", ms=2, lw=1.0, label=f"$D={D:g}$")
        inset.loglog(s, p, color=c, lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    style.plain_log_labels(ax.yaxis)
    ax.set_xlabel(style.LABELS["s"])
    ax.set_ylabel(style.LABELS["ps2"])
    inset.set_xlabel(r"$s$ ($A_0$)", fontsize=6, labelpad=1)
    inset.set_ylabel(r"$p(s)$ ($A_0^{-1}$)", fontsize=6, labelpad=1)
    inset.tick_params(labelsize=5)
    ax.legend(loc="lower left", title=rf"$a_\mathrm{{d}}={a_d:g}$")


def make(data: FigureData):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=style.figsize("page", 0.62),
                             gridspec_kw={"hspace": 0.42, "wspace": 0.42, "left": 0.08,
                                          "right": 0.91, "top": 0.94, "bottom": 0.09})
    panel_radial(axes[0, 0], fig, data)
    panel_transient(axes[0, 1], fig, data)
    panel_mean_domain(axes[1, 0], data)
    panel_domain_tails(axes[1, 1], data)
    for ax, letter in zip(axes.flat, "ABCD", strict=True):
        style.panel_label(ax, letter, x=-0.12, y=1.02)
    return fig
