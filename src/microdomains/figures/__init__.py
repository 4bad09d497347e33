"""Every figure of the paper, drawn from the workflow's netCDF results in one style.

Contract
--------
- One module per figure (``fig1`` ... ``fig6``, ``supp4``, ``supp5``) with ``make(data) ->
  matplotlib Figure``; ``data`` is a :class:`~microdomains.figures.data.FigureData` that finds
  the inputs from the validated run config and names any missing file and the command that
  makes it.
- :func:`render` draws one figure under :data:`~microdomains.figures.style.THEME` and writes
  ``NAME.pdf`` and ``NAME.png`` beside it (atomically).
- :mod:`~microdomains.figures.movie` writes the movies (GIF or mp4) from stored snapshots.
- Figures import no simulator or integrator code: only netCDF files, plus
  :mod:`microdomains.shapes` / :mod:`microdomains.contact` for outlines (Fig. 1) and the
  analysis modules for tracking and bins.
"""

from __future__ import annotations

import importlib
from pathlib import Path

#: figure name -> module drawing it
FIGURES: dict[str, str] = {
    "fig1": "microdomains.figures.fig1",
    "fig2": "microdomains.figures.fig2",
    "fig3": "microdomains.figures.fig3",
    "fig4": "microdomains.figures.fig4",
    "fig5": "microdomains.figures.fig5",
    "fig6": "microdomains.figures.fig6",
    "supp4": "microdomains.figures.supp4",
    "supp5": "microdomains.figures.supp5",
}


def render(name: str, config: dict, out: str | Path, *, run_dir: str | Path | None = None,
           configfile: str | None = None) -> list[Path]:
    """Draw figure ``name`` of the run ``config`` and write ``out`` (PDF) + PNG beside it.

    Raises
    ------
    ValueError : unknown figure name
    microdomains.figures.data.MissingData : an input file is missing (message: which, and
        the snakemake command that makes it)
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from . import style
    from .data import FigureData

    if name not in FIGURES:
        raise ValueError(f"unknown figure {name!r}; choose one of {', '.join(FIGURES)}")
    mod = importlib.import_module(FIGURES[name])
    data = FigureData(config, figure=name, run_dir=run_dir, configfile=configfile)
    with style.theme():
        fig = mod.make(data)
        try:
            return style.save(fig, out)
        finally:
            plt.close(fig)
