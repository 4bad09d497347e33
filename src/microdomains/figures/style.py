"""The one visual style of every figure: theme, palettes, orientation colours, sizes, saving.

Contract
--------
- :data:`THEME` is the single matplotlib rc dictionary (seaborn's ``ticks`` style and ``paper``
  context, then our overrides) that every figure is drawn under; use :func:`theme` as a
  context manager. Fonts are embedded (TrueType, ``pdf.fonttype = 42``).
- Sizes are those of a two-column (revtex ``reprint``) paper: :data:`COLUMN_WIDTH` (one
  column, 246 pt) and :data:`PAGE_WIDTH` (both columns, 510 pt), in inches.
- Colour-blind-safe palettes only: :data:`PALETTE` (Okabe & Ito 2008) for categories,
  :func:`sequential` (viridis samples) for ordered values such as a_d,
  :data:`DENSITY_CMAP` (cividis) for densities on a log scale (white = no data).
- Nematic orientation (theta ~ theta + pi) is coloured with a *cyclic* map of period pi:
  :func:`orientation_colors`; :func:`colour_wheel` draws the legend (a wheel whose colour
  repeats after half a turn).
- Every axis carries its quantity and unit: :data:`LABELS` holds the texts
  (units: lengths in sqrt(A_0), areas in A_0 = area of a newborn's bounding box, times in
  growth times 1/g).
- :func:`save` writes the PDF and the PNG beside it, each atomically, with the code version
  in the file metadata.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from pathlib import Path

import matplotlib as mpl
import numpy as np

#: one column of a revtex reprint (246 pt) in inches
COLUMN_WIDTH = 246.0 / 72.27
#: both columns (510 pt) in inches
PAGE_WIDTH = 510.0 / 72.27
#: raster resolution of the PNG copies (dots per inch)
PNG_DPI = 200

#: Okabe & Ito colour-blind-safe palette (black first is avoided for lines)
PALETTE = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442",
           "#000000"]
#: blue used for the analytically expected power laws (paper Fig. 6)
EXPECTED_BLUE = "#0072B2"
#: neutral colour of agents that are not highlighted
NEUTRAL = "#BBBBBB"
#: cyclic map for nematic orientation: perceptually uniform, light at theta = 0 mod pi
ORIENTATION_CMAP = "twilight"
#: map for densities (log scale); colour-blind safe, monotone in lightness
DENSITY_CMAP = "cividis"
#: sequential map for ordered parameters (a_d, domain size, tolerance)
SEQUENTIAL_CMAP = "viridis"

#: axis texts with units. A_0 = newborn bounding-box area (unit of cluster sizes),
#: sqrt(A_0) = unit of length, 1/g = mean growth time (unit of time)
LABELS = {
    "s": r"cluster size $s$ ($A_0$)",
    "p": r"$p(s)$ ($A_0^{-1}$)",
    "ps2": r"$p(s)\,s^2$ ($A_0$)",
    "ps2Z": r"$p(s)\,s^2/Z$",
    "mean_s": r"mean cluster size $\langle s\rangle$ ($A_0$)",
    "P": r"pointiness $\mathcal{P}$",
    "a_d": r"division aspect ratio $a_\mathrm{d}$",
    "t": r"time $t$ ($1/\bar g$)",
    "r_rel": r"relative radius $r/R$",
    "x": r"$x$ ($\sqrt{A_0}$)",
    "y": r"$y$ ($\sqrt{A_0}$)",
    "D": r"domain diameter $D$ ($\sqrt{A_0}$)",
    "tail": r"tail weight $s(p=10^{-4})$ ($A_0$)",
    "beta": r"breakup rate $\beta(s)$ ($\bar g$)",
    "As2": r"$A(s)\,s^2$ ($A_0^{2}$)",
    "tolerance": r"tolerance (rad)",
    "theta": r"orientation $\theta$ (rad)",
}

_OVERRIDES = {
    "font.size": 8.0,
    "axes.labelsize": 8.0,
    "axes.titlesize": 8.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "legend.fontsize": 7.0,
    "legend.title_fontsize": 7.0,
    "legend.frameon": False,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.2,
    "lines.markersize": 3.5,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.minor.size": 1.8,
    "ytick.minor.size": 1.8,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.prop_cycle": mpl.cycler(color=PALETTE),
    "image.cmap": SEQUENTIAL_CMAP,
    "figure.dpi": 100,
    "savefig.dpi": PNG_DPI,
    "savefig.bbox": "standard",
    "figure.constrained_layout.use": False,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "mathtext.fontset": "dejavusans",
    "errorbar.capsize": 1.5,
    "legend.handlelength": 1.5,
}


def _build_theme() -> dict:
    import seaborn as sns

    rc = {}
    rc.update(sns.axes_style("ticks"))
    rc.update(sns.plotting_context("paper"))
    rc.update(_OVERRIDES)
    return rc


#: the rc dictionary of every figure (see :func:`theme`)
THEME: dict = _build_theme()


@contextlib.contextmanager
def theme() -> Iterator[None]:
    """Draw under :data:`THEME` (restores the previous rc afterwards)."""
    with mpl.rc_context(THEME):
        yield


def figsize(width: str | float = "page", aspect: float = 0.5) -> tuple[float, float]:
    """(width, height) in inches: ``width`` is ``"column"``, ``"page"`` or inches; height =
    aspect * width."""
    if width == "column":
        w = COLUMN_WIDTH
    elif width == "page":
        w = PAGE_WIDTH
    else:
        w = float(width)
        if not w > 0:
            raise ValueError(f"figure width {width!r} must be 'column', 'page' or > 0 inches")
    return (w, aspect * w)


def sequential(n: int, lo: float = 0.1, hi: float = 0.85) -> list:
    """``n`` colour-blind-safe colours in order (viridis samples from ``lo`` to ``hi``)."""
    if n < 1:
        return []
    cmap = mpl.colormaps[SEQUENTIAL_CMAP]
    return [cmap(v) for v in np.linspace(lo, hi, n)] if n > 1 else [cmap(0.5 * (lo + hi))]


def mpl_color(c) -> tuple[float, float, float, float]:
    """RGBA tuple of any matplotlib colour."""
    return mpl.colors.to_rgba(c)


def mpl_cmap(name: str, bad: str | None = None):
    """A copy of colour map ``name`` (``bad`` = colour of masked / missing values)."""
    cmap = mpl.colormaps[name]
    return cmap.with_extremes(bad=bad) if bad is not None else cmap


def orientation_values(theta: np.ndarray) -> np.ndarray:
    """Nematic orientation ``theta mod pi`` scaled to [0, 1) (input of the cyclic map)."""
    return np.mod(np.asarray(theta, dtype=np.float64), math.pi) / math.pi


def orientation_colors(theta: np.ndarray) -> np.ndarray:
    """RGBA colours (n, 4) of nematic orientations: period pi, so theta and theta + pi agree.

    >>> c = orientation_colors(np.array([0.3, 0.3 + np.pi]))
    >>> bool(np.allclose(c[0], c[1]))
    True
    """
    cmap = mpl.colormaps[ORIENTATION_CMAP]
    return cmap(orientation_values(theta))


def colour_wheel(fig, rect, *, label: bool = True, n: int = 256):
    """Colour-wheel legend of :func:`orientation_colors` as an inset polar axes.

    Parameters
    ----------
    fig : matplotlib Figure
    rect : (left, bottom, width, height) in figure coordinates
    label : write the orientations 0, pi/4, pi/2, 3pi/4 around the wheel

    The wheel shows the colour of an agent whose axis points in the direction of the wheel's
    angle; it repeats after half a turn (nematic symmetry).
    """
    ax = fig.add_axes(rect, projection="polar")
    phi = np.linspace(0.0, 2.0 * math.pi, n + 1)
    rad = np.array([0.55, 1.0])
    vals = orientation_values(0.5 * (phi[:-1] + phi[1:]))[None, :]
    ax.pcolormesh(phi, rad, vals, cmap=ORIENTATION_CMAP, vmin=0.0, vmax=1.0, shading="flat",
                  rasterized=True)
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.grid(False)
    ax.spines["polar"].set_visible(False)
    if label:
        ax.set_xticks(np.arange(4) * math.pi / 4)
        ax.set_xticklabels(["0", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$"], fontsize=6)
        ax.tick_params(pad=-1)
    else:
        ax.set_xticks([])
    ax.set_facecolor("none")
    return ax


def square_in(fig, ax, fraction: float = 1.0) -> tuple[float, float, float, float]:
    """Figure rectangle of a square (in inches) centred in ``ax``'s box, ``fraction`` of its
    smaller side (for :func:`colour_wheel`)."""
    W, H = fig.get_size_inches()
    pos = ax.get_position()
    side = fraction * min(pos.width * W, pos.height * H)
    w, h = side / W, side / H
    return (pos.x0 + 0.5 * (pos.width - w), pos.y0 + 0.5 * (pos.height - h), w, h)


def panel_label(ax, text: str, *, x: float = -0.02, y: float = 1.0, fig=None) -> None:
    """Bold panel letter at the top left of ``ax`` (axes coordinates)."""
    ax.text(x, y, text, transform=ax.transAxes, fontsize=9, fontweight="bold", va="bottom",
            ha="right")


def scale_bar(ax, length: float, *, label: str | None = None, loc: str = "lower right",
              color: str = "k") -> None:
    """Scale bar of ``length`` data units (lengths in sqrt(A_0)) for image-like panels."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar as Bar

    text = label if label is not None else f"{length:g} $\\sqrt{{A_0}}$"
    bar = Bar(ax.transData, length, text, loc, pad=0.2, borderpad=0.3, sep=2, frameon=False,
              color=color, size_vertical=0, fontproperties={"size": 6})
    ax.add_artist(bar)


def image_axes(ax) -> None:
    """Axes for a colony picture: equal aspect, no ticks or spines (a scale bar gives units)."""
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for sp in ax.spines.values():
        sp.set_visible(False)


def plain_log_labels(axis) -> None:
    """Label a log axis with plain numbers (3, 10, 30) instead of 3x10^0."""
    axis.set_major_locator(mpl.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(mpl.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(mpl.ticker.LogLocator(subs="auto"))
    axis.set_minor_formatter(mpl.ticker.NullFormatter())


def log_minor_off(ax) -> None:
    """Remove crowded minor tick labels of log axes (ticks themselves stay)."""
    ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
    ax.yaxis.set_minor_formatter(mpl.ticker.NullFormatter())


def save(fig, out: str | Path, *, png: bool = True) -> list[Path]:
    """Write ``fig`` to ``out`` (PDF) and the PNG beside it, atomically; returns the paths.

    The code version goes into the metadata of both files. ``out`` must end in ``.pdf``.
    """
    from ..provenance import atomic_path, code_version

    out = Path(out)
    if out.suffix != ".pdf":
        raise ValueError(f"figure output {str(out)!r} must end in .pdf (the PNG is written beside)")
    version = code_version()
    written = []
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="pdf", metadata={"Creator": f"microdomains {version}"})
    written.append(out)
    if png:
        png_out = out.with_suffix(".png")
        with atomic_path(png_out) as tmp:
            fig.savefig(tmp, format="png", dpi=PNG_DPI,
                        metadata={"Software": f"microdomains {version}"})
        written.append(png_out)
    return written
