"""Small helpers shared by the statistics figures (curves from grid.nc / stats files).

Every curve is a plain (s, p, se) triple of arrays with the empty bins removed (log axes have
no place for p = 0), so the plotting code never sees the netCDF layout.
"""

from __future__ import annotations

import numpy as np

from .. import workflow as wf


def edges_of(ds) -> np.ndarray:
    """Bin edges (K+1,) from the ``s_lower``/``s_upper`` coordinates of a stats/grid file."""
    return np.append(ds["s_lower"].values, ds["s_upper"].values[-1])


def pooled_curve(grid, P: float, a_d: float, domain: float):
    """Replicate-pooled p(s) of one cell of the grid: (s, p, se), non-empty bins only.

    ``se`` is the grid's ``pdf_pooled_se`` (the replicate-pooled bootstrap s.e. times the
    grid's measured inflation, :mod:`microdomains.analysis`); NaN where it has none.
    """
    g = grid.sel(P=P, a_d=a_d, domain=domain)
    s = grid["s_bin"].values
    p = g["pdf_pooled"].values
    se = g["pdf_pooled_se"].values if "pdf_pooled_se" in grid else np.full_like(p, np.nan)
    ok = np.isfinite(p) & (p > 0)
    return s[ok], p[ok], se[ok]


def scalar(grid, name: str, P: float, a_d: float, domain: float) -> tuple[float, float]:
    """A replicate-pooled scalar and its s.e. (``name``_pooled, ``name``_pooled_se: the
    bootstrap times the grid's measured inflation)."""
    g = grid.sel(P=P, a_d=a_d, domain=domain)
    v = float(g[f"{name}_pooled"])
    se_name = f"{name}_pooled_se"
    se = float(g[se_name]) if se_name in grid else float("nan")
    return v, se


def values(cells: list[tuple[float, float, float]], index: int) -> list[float]:
    """Sorted distinct values of one parameter (0 = P, 1 = a_d, 2 = domain) of cells."""
    return sorted({c[index] for c in cells})


def cell_text(P: float, a_d: float, domain: float | None = None) -> str:
    t = rf"$\mathcal{{P}}={wf.fmt(P)}$, $a_\mathrm{{d}}={wf.fmt(a_d)}$"
    if domain is not None:
        t += rf", $D={wf.fmt(domain)}$"
    return t


def log_axes(ax) -> None:
    ax.set_xscale("log")
    ax.set_yscale("log")


def no_data(ax, text: str) -> None:
    """Mark a panel whose selection has no usable data (kept visible, never silently empty)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=7,
            color="#666666")
