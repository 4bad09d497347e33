"""The notebooks in notebooks/ run top to bottom (nbclient) against the test config's results,
and are stored without outputs."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
#: seconds per cell (the package notebook compiles the simulator when the numba cache is cold)
CELL_TIMEOUT = 300


def test_there_are_notebooks():
    names = {p.name for p in NOTEBOOKS}
    assert {"01_grid.ipynb", "02_package.ipynb"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path):
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, path.name


def _execute(path: Path, results: Path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("MICRODOMAINS_RESULTS", str(results))
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    return nb


@pytest.mark.workflow
def test_grid_notebook_runs_on_test_results(workflow_run, monkeypatch):
    nb = _execute(ROOT / "notebooks" / "01_grid.ipynb", workflow_run / "results" / "test",
                  monkeypatch)
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) >= 2  # the distribution and the phase diagram


@pytest.mark.slow
def test_package_notebook_runs(tmp_path, monkeypatch):
    nb = _execute(ROOT / "notebooks" / "02_package.ipynb", tmp_path, monkeypatch)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs)
    assert "fitted slope" in text and "clusters" in text
