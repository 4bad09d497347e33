"""Paper Fig. 1: the model.

(A) normal repulsion between touching agents: outlines from :mod:`microdomains.shapes`, the
    contact manifold (normal, points) from :func:`microdomains.contact.manifold`, the forces
    f_k = E sqrt(w) delta_k^{3/2} drawn along the normal (a rod pair with one point, a flat
    tip-to-tip pair with two points);
(B) division: a mother at L_d = a_d w and its two daughters of length L_d/2 with the same
    width, centres at r +- (L_d/4) u and orientations theta + eta (eta exaggerated x10 so
    it is visible);
(C) the pointiness scale P = 0 ... 2 (outlines at fixed L and w);
(D) early snapshots of the colony of selection ``figures.fig1.early`` coloured by nematic
    orientation, with the colour wheel.
"""

from __future__ import annotations

import math

import numpy as np

from ..contact import manifold
from ..shapes import outline
from . import colony, style
from .data import FigureData

#: aspect ratio of the agents drawn in panels A-C
DEMO_ASPECT = 4.0
#: overlap of the pairs in panel A, relative to w (exaggerated x2 over the calibrated 5 %)
DEMO_OVERLAP = 0.1
#: pointiness values of panel C
SCALE_P = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: number of snapshots in panel D
N_EARLY = 4
#: panel D starts at the first frame with at least this many agents
EARLY_MIN_AGENTS = 4
#: exaggeration of the daughters' orientation noise in panel B
NOISE_EXAGGERATION = 10.0


def _shape(ax, P, w, x, y, th, L, **kw):
    o = colony.agent_polygons([x], [y], [th], [L], P=P, width=w, n_arc=16)[0]
    kw.setdefault("facecolor", "#DDDDDD")
    kw.setdefault("edgecolor", "k")
    kw.setdefault("linewidth", 0.6)
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(o, closed=True, **kw))


def _touching(P, w, a, direction, theta_b, L, overlap):
    """State of b along ``direction`` from a's centre such that the shapes overlap by
    ``overlap`` (bisection on the distance; separation is monotone along the ray here)."""
    ux, uy = direction / np.hypot(*direction)
    lo, hi = 0.0, 4.0 * L
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        b = (a[0] + mid * ux, a[1] + mid * uy, theta_b, L)
        if manifold(P, w, a, b).separation < -overlap:
            lo = mid
        else:
            hi = mid
    return (a[0] + hi * ux, a[1] + hi * uy, theta_b, L)


def panel_repulsion(ax, E: float = 1.0e4) -> None:
    """Two contact examples with manifold points and the normal forces on each agent."""
    w = math.sqrt(2.0 / DEMO_ASPECT)
    L = 0.75 * DEMO_ASPECT * w
    ov = DEMO_OVERLAP * w
    a1 = (0.0, 0.0, 0.0, L)
    a2 = (0.0, -2.6 * w, 0.0, L)
    cases = [
        # rods (P = 1) crossing at an angle: one manifold point
        (1.0, a1, _touching(1.0, w, a1, np.array([0.3, 1.0]), 0.45, L, ov)),
        # flat tips (P = 0) face to face, offset sideways: two manifold points
        (0.0, a2, _touching(0.0, w, a2, np.array([1.0, 0.3 * w / L]), 0.0, L, ov)),
    ]
    ms = [manifold(P, w, a, b) for P, a, b in cases]
    f_max = max(float((E * math.sqrt(w) * m.overlaps**1.5).max(initial=0.0)) for m in ms)
    for (P, a, b), m in zip(cases, ms, strict=True):
        _shape(ax, P, w, *a, facecolor=style.PALETTE[1], alpha=0.85)
        _shape(ax, P, w, *b, facecolor=style.PALETTE[5], alpha=0.85)
        f = E * math.sqrt(w) * m.overlaps**1.5
        for (px, py), fk in zip(m.points, f, strict=True):
            dx, dy = m.normal * (0.9 * w * fk / f_max)
            for sign in (1.0, -1.0):  # force on b along n, on a along -n
                ax.annotate("", xy=(px + sign * dx, py + sign * dy), xytext=(px, py),
                            arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 0.8,
                                        "shrinkA": 0, "shrinkB": 0, "mutation_scale": 6})
            ax.plot([px], [py], "o", color=style.PALETTE[3], ms=2.5, zorder=5)
        ax.text(-0.55 * L, a[1] - 0.65 * w, rf"$\mathcal{{P}}={P:g}$", fontsize=7, ha="left",
                va="top")
    ax.text(1.0 * L, 1.5 * w, r"$f_k = E\sqrt{w}\,\delta_k^{3/2}$", fontsize=7, ha="left")
    style.image_axes(ax)
    ax.set_xlim(-0.6 * L, 2.0 * L)
    ax.set_ylim(-3.6 * w, 2.6 * w)
    style.scale_bar(ax, 1.0)


def panel_division(ax, sigma_theta: float = 0.01) -> None:
    """Mother at L_d, daughters at L_d/2 (same width, inherited orientation + noise)."""
    w = math.sqrt(2.0 / DEMO_ASPECT)
    Ld = DEMO_ASPECT * w
    th = 0.0
    rng = np.random.default_rng(3)
    eta = rng.normal(0.0, max(sigma_theta, 1e-3) * NOISE_EXAGGERATION, 2)
    P = 1.0
    y0, y1 = 1.6 * w, -1.0 * w
    _shape(ax, P, w, 0.0, y0, th, Ld, facecolor=style.PALETTE[0], alpha=0.8)
    for k, sgn in enumerate((1.0, -1.0)):
        cx = sgn * Ld / 4.0 * math.cos(th)
        _shape(ax, P, w, cx, y1, th + eta[k], Ld / 2.0, facecolor=style.PALETTE[0], alpha=0.8)
    ax.annotate("", xy=(0.0, y1 + 0.62 * w), xytext=(0.0, y0 - 0.62 * w),
                arrowprops={"arrowstyle": "-|>", "lw": 0.8, "color": "k", "mutation_scale": 7})
    # dimensions
    ax.annotate("", xy=(-Ld / 2, y0 + 0.85 * w), xytext=(Ld / 2, y0 + 0.85 * w),
                arrowprops={"arrowstyle": "<->", "lw": 0.5, "shrinkA": 0, "shrinkB": 0,
                                 "color": "k"})
    ax.text(0.0, y0 + 0.95 * w, r"$L_\mathrm{d}=a_\mathrm{d}\,w$", ha="center", va="bottom",
            fontsize=7)
    ax.annotate("", xy=(Ld / 2 + 0.25 * w, y0 - w / 2), xytext=(Ld / 2 + 0.25 * w, y0 + w / 2),
                arrowprops={"arrowstyle": "<->", "lw": 0.5, "shrinkA": 0, "shrinkB": 0,
                                 "color": "k"})
    ax.text(Ld / 2 + 0.35 * w, y0, r"$w$", va="center", fontsize=7)
    ax.text(0.0, y1 - 0.75 * w, r"$2\times L_\mathrm{d}/2$, $\theta+\eta$", ha="center",
            va="top", fontsize=7)
    style.image_axes(ax)
    ax.set_xlim(-0.62 * Ld, 0.75 * Ld)
    ax.set_ylim(y1 - 1.6 * w, y0 + 1.6 * w)


def panel_pointiness(ax) -> None:
    """Outlines of P = 0 ... 2 along the pointiness axis (same L and w)."""
    w = 0.14  # in P units, so the agents sit on the P axis
    L = 2.6 * w
    for P in SCALE_P:
        o = outline(P, L, w, 24)
        # upright: body axis along y
        xy = np.column_stack([P - o[:, 1], o[:, 0]])
        ax.fill(xy[:, 0], xy[:, 1], facecolor=style.PALETTE[2], edgecolor="k", lw=0.6,
                alpha=0.85)
    ax.set_aspect("equal")
    ax.set_xlim(-0.15, 2.15)
    ax.set_ylim(-0.26, 0.26)
    ax.set_yticks([])
    ax.spines["left"].set_visible(False)
    ax.set_xticks([0.0, 0.5, 1.0, 1.5, 2.0])
    ax.set_xlabel(style.LABELS["P"])
    for P, name in ((0.0, "flat"), (1.0, "rod"), (2.0, "pointy")):
        ax.text(P, 0.24, name, ha="center", va="bottom", fontsize=6)


def early_frames(traj, n: int = N_EARLY, min_agents: int = EARLY_MIN_AGENTS) -> list[int]:
    """Frame indices of ``n`` snapshots spread evenly in log N(t) from the first frame with
    ``min_agents`` agents to the first frame at 90 % of the largest count (the fill)."""
    counts = np.diff(traj.offsets)
    if counts.max(initial=0) == 0:
        raise ValueError(f"trajectory {traj.path} has no agents in any frame")
    first = int(np.argmax(counts >= min(min_agents, counts.max())))
    fill = int(np.argmax(counts >= 0.9 * counts.max()))
    fill = max(fill, first)
    targets = np.geomspace(max(counts[first], 1), max(counts[fill], 1), n)
    idx = []
    for t in targets:
        cand = np.arange(first, fill + 1)
        k = int(cand[np.argmin(np.abs(np.log(np.maximum(counts[cand], 1)) - np.log(t)))])
        idx.append(k)
    # distinct, increasing (a short trajectory may have fewer than n frames)
    out = sorted(set(idx))
    return out


def panel_early(fig, axes, data: FigureData) -> None:
    cells = data.cells("early")
    cell = cells[0]
    traj = data.trajectory(cell, "early")
    P, w = float(traj.attrs["P"]), float(traj.attrs["width"])
    frames = early_frames(traj, len(axes))
    for ax in axes[len(frames):]:
        ax.set_visible(False)
    for ax, k in zip(axes, frames, strict=False):
        f = traj.frame(k)
        r = np.hypot(f["x"], f["y"]) + 0.5 * f["length"]
        ext = float(r.max()) * 1.05 if len(r) else 1.0
        colony.draw_colony(ax, f, P=P, width=w, extent=ext, bar=colony.nice_bar(2 * ext),
                           linewidth=0.2)
        ax.set_title(f"$t={traj.time[k]:.1f}$, $N={len(f['x'])}$", fontsize=7, pad=2)
    axes[0].text(0.0, 0.0, rf"$\mathcal{{P}}={P:g}$, $a_\mathrm{{d}}={float(traj.attrs['a_d']):g}$"
                 f", $D={float(traj.attrs['domain']):g}$", transform=axes[0].transAxes,
                 fontsize=6, va="bottom")


def make(data: FigureData):
    """Draw Fig. 1 and return the matplotlib figure."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=style.figsize("page", 0.52))
    gs = fig.add_gridspec(2, 1, height_ratios=[1.0, 1.05], hspace=0.32, left=0.03, right=0.97,
                          top=0.95, bottom=0.04)
    top = gs[0].subgridspec(1, 3, width_ratios=[1.1, 1.0, 1.3], wspace=0.15)
    axA = fig.add_subplot(top[0])
    axB = fig.add_subplot(top[1])
    axC = fig.add_subplot(top[2])
    panel_repulsion(axA, E=float(data.config.get("model", {}).get("E", 1.0e4)))
    panel_division(axB, float(data.config.get("model", {}).get("sigma_theta", 0.01)))
    panel_pointiness(axC)
    bot = gs[1].subgridspec(1, N_EARLY + 1, width_ratios=[1] * N_EARLY + [0.55], wspace=0.08)
    axD = [fig.add_subplot(bot[i]) for i in range(N_EARLY)]
    panel_early(fig, axD, data)
    cax = fig.add_subplot(bot[N_EARLY])
    cax.set_axis_off()
    style.colour_wheel(fig, style.square_in(fig, cax, 0.75))
    for ax, letter in ((axA, "A"), (axB, "B"), (axC, "C"), (axD[0], "D")):
        style.panel_label(ax, letter, x=0.0, y=1.02)
    return fig
