"""Where the figures find their inputs, and the message when one is missing.

Contract
--------
- :class:`FigureData` is built from a validated run config (``microdomains.workflow``). Its run
  directory is ``results/<run>`` relative to the current directory (or ``run_dir``).
- The cells of a figure selection come from the config: :meth:`FigureData.cells` keeps the
  order the config lists them in (so Fig. 2A's panels i-v are the config's order).
- Every accessor checks its file first; a missing file raises :class:`MissingData`
  (a ``FileNotFoundError``) whose message names the figure, the selection, the cell and the
  exact command that produces the file, e.g.
  ``snakemake --cores 2 results/test/cells/P1/ad4/D10/rep0/stats.nc``.
- A cell absent from ``grid.nc`` (``present == 0``) is reported the same way
  (:meth:`FigureData.grid_cells`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import workflow as wf

#: what makes each kind of file (the rule's target; the snakemake command wraps it)
_PRODUCER = {
    "traj.nc": "simulation",
    "stats.nc": "cluster analysis",
    "tolerance.nc": "tolerance sweep",
    "grid.nc": "aggregation",
    "fits.csv": "aggregation",
    "phase.csv": "aggregation",
    "master.nc": "master-equation solver",
}


class MissingData(FileNotFoundError):
    """An input of a figure does not exist (the message says which and how to make it)."""


def snakemake_command(target: str | Path, configfile: str | None = None) -> str:
    """The command that makes ``target`` with the workflow."""
    cf = f" --configfile {configfile}" if configfile else ""
    return f"snakemake --cores 2{cf} {target}"


@dataclass
class FigureData:
    """Inputs of the figures of one run.

    Parameters
    ----------
    config : validated run config (``microdomains.workflow.load_config``)
    figure : name of the figure being drawn (for messages)
    run_dir : results directory (default ``results/<run>``)
    configfile : config file given to snakemake, quoted in messages (optional)
    """

    config: dict
    figure: str = "figure"
    run_dir: Path | None = None
    configfile: str | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.run_dir is None:
            self.run_dir = Path("results") / self.config["run"]
        self.run_dir = Path(self.run_dir)

    # ---- config ------------------------------------------------------------------------
    def selection(self, name: str, figure: str | None = None) -> dict:
        fig = figure or self.figure
        sels = self.config.get("figures", {}).get(fig)
        if sels is None or name not in sels:
            have = sorted(sels or {})
            raise ValueError(
                f"{fig} needs the selection figures.{fig}.{name} in the config "
                f"(it has {have or 'none'}); add it (see config/config.yaml for an example)"
            )
        return sels[name]

    def cells(self, name: str, figure: str | None = None) -> list[wf.Cell]:
        """Cells of selection ``figures.<figure>.<name>``, in the order the config lists them."""
        out, seen = [], set()
        for c in wf.selection_cells(self.selection(name, figure)):
            if c not in seen:
                seen.add(c)
                out.append(c)
        return out

    def has_selection(self, name: str, figure: str | None = None) -> bool:
        return name in self.config.get("figures", {}).get(figure or self.figure, {})

    @property
    def analysis(self) -> dict:
        return self.config.get("analysis", {})

    # ---- paths -------------------------------------------------------------------------
    def cell_path(self, cell: wf.Cell, name: str) -> Path:
        return self.run_dir / "cells" / cell.key / name

    def require(self, path: Path, what: str) -> Path:
        """Return ``path`` if it exists, else raise :class:`MissingData` naming ``what``."""
        path = Path(path)
        if not path.exists():
            producer = _PRODUCER.get(path.name, "workflow")
            fig_pdf = self.run_dir / "figures" / f"{self.figure}.pdf"
            raise MissingData(
                f"{self.figure} needs {what}: {path} does not exist (made by the {producer}). "
                f"Make it with `{snakemake_command(path, self.configfile)}`, or everything "
                f"this figure needs with "
                f"`{snakemake_command(fig_pdf, self.configfile)}`."
            )
        return path

    def cell_file(self, cell: wf.Cell, name: str, selection: str) -> Path:
        what = (f"cell P={wf.fmt(cell.P)} a_d={wf.fmt(cell.a_d)} D={wf.fmt(cell.domain)} "
                f"rep{cell.rep} (selection figures.{self.figure}.{selection})")
        return self.require(self.cell_path(cell, name), what)

    # ---- loaders -----------------------------------------------------------------------
    def trajectory(self, cell: wf.Cell, selection: str):
        from ..trajectory import open_trajectory

        key = ("traj", cell)
        if key not in self._cache:
            self._cache[key] = open_trajectory(self.cell_file(cell, "traj.nc", selection))
        return self._cache[key]

    def stats(self, cell: wf.Cell, selection: str):
        from ..analysis import open_stats

        key = ("stats", cell)
        if key not in self._cache:
            self._cache[key] = open_stats(self.cell_file(cell, "stats.nc", selection))
        return self._cache[key]

    def sweep(self, cell: wf.Cell, selection: str):
        from ..analysis import SWEEP_FORMAT, open_stats

        return open_stats(self.cell_file(cell, "tolerance.nc", selection), fmt=SWEEP_FORMAT)

    def grid(self):
        from ..analysis import GRID_FORMAT, open_stats

        if "grid" not in self._cache:
            path = self.require(self.run_dir / "grid.nc", "the aggregated statistics grid.nc")
            self._cache["grid"] = open_stats(path, fmt=GRID_FORMAT)
        return self._cache["grid"]

    def table(self, name: str):
        import pandas as pd

        path = self.require(self.run_dir / "tables" / f"{name}.csv", f"the table {name}.csv")
        return pd.read_csv(path)

    def master(self):
        import xarray as xr

        path = self.require(self.run_dir / "master" / "master.nc",
                            "the master-equation steady states master.nc")
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()

    def grid_cells(self, name: str, figure: str | None = None):
        """The grid restricted to the cells of a selection, replicate-pooled.

        Returns the grid and the list of (P, a_d, domain) of the selection, raising
        :class:`MissingData` for the first selection cell without statistics in the grid.
        """
        grid = self.grid()
        cells = self.cells(name, figure)
        keys = []
        for c in cells:
            k = (c.P, c.a_d, c.domain)
            if k in keys:
                continue
            present = False
            try:
                present = int(grid["n_replicates"].sel(P=c.P, a_d=c.a_d, domain=c.domain)) > 0
            except KeyError:
                present = False
            if not present:
                stats = self.cell_path(c, "stats.nc")
                raise MissingData(
                    f"{self.figure} needs cell P={wf.fmt(c.P)} a_d={wf.fmt(c.a_d)} "
                    f"D={wf.fmt(c.domain)} (selection figures.{figure or self.figure}.{name}), "
                    f"which is not in {self.run_dir / 'grid.nc'}. Make its statistics with "
                    f"`{snakemake_command(stats, self.configfile)}` and re-aggregate with "
                    f"`{snakemake_command(self.run_dir / 'grid.nc', self.configfile)}`."
                )
            keys.append(k)
        return grid, keys
