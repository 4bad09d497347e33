"""End to end: the test config through Snakemake, then partial reruns on its results."""

import os
from pathlib import Path

import xarray as xr
import yaml

from conftest import ROOT, TEST_CONFIG, snakemake
from test_workflow import _job_counts

CELL = "results/test/cells/P1/ad4/D10/rep0"


def _dry(workdir, *args):
    proc = snakemake(workdir, "-n", *args)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return _job_counts(proc.stdout) if "Job stats:" in proc.stdout else {}


def test_test_config_produces_every_output_with_provenance(workflow_run: Path):
    out = workflow_run / "results" / "test"
    for name in ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "supp4", "supp5",
                 "wp_integrators", "wp_master", "wp_contact"):
        for ext in ("pdf", "png"):
            f = out / "figures" / f"{name}.{ext}"
            assert f.stat().st_size > 1000, f
    assert list((out / "movies").glob("*.gif"))
    for table in ("fits.csv", "phase.csv", "fits.nc", "phase.nc"):
        assert (out / "tables" / table).stat().st_size > 0
    with xr.open_dataset(workflow_run / CELL / "traj.nc") as ds:
        for key in ("seed", "code_version", "P", "a_d", "domain", "E", "integrator"):
            assert key in ds.attrs, key
    # every job left its log and benchmark
    assert (workflow_run / CELL / "simulate.log").exists()
    assert (workflow_run / CELL / "simulate.benchmark.tsv").exists()


def test_nothing_to_do_after_a_complete_run(workflow_run: Path):
    assert _dry(workflow_run, "--configfile", str(TEST_CONFIG)) == {}


def test_forcing_one_cell_reruns_only_that_cell_and_its_dependants(workflow_run: Path):
    counts = _dry(workflow_run, "--forcerun", f"{CELL}/traj.nc", "--configfile",
                  str(TEST_CONFIG))
    assert counts["simulate"] == 1 and counts["analyse"] == 1
    assert counts["aggregate"] == 1
    assert "master" not in counts  # independent of the simulations
    # the cell target alone: just its own simulation
    counts = _dry(workflow_run, f"{CELL}/traj.nc", "--forcerun", f"{CELL}/traj.nc",
                  "--configfile", str(TEST_CONFIG))
    assert counts == {"simulate": 1, "total": 1}


def test_adding_a_pointiness_value_runs_only_the_new_cell(workflow_run: Path, tmp_path):
    cfg = yaml.safe_load(TEST_CONFIG.read_text())
    cfg["figures"]["fig5"]["grid"]["P"].append(1.5)
    extended = tmp_path / "extended.yaml"
    extended.write_text(yaml.safe_dump(cfg))
    counts = _dry(workflow_run, "--configfile", str(extended))
    assert counts["simulate"] == 1 and counts["analyse"] == 1 and counts["aggregate"] == 1
    assert "master" not in counts and "tolerance_sweep" not in counts
    assert counts.get("movie", 0) == 0


def test_editing_figure_code_reruns_no_simulation(workflow_run: Path):
    """A real edit (Snakemake compares checksums, so a bare touch is not a change)."""
    style = ROOT / "src" / "microdomains" / "figures" / "style.py"
    master = ROOT / "src" / "microdomains" / "master.py"
    for path, expect in ((style, "figure"), (master, "master")):
        text, st = path.read_text(), path.stat()
        try:
            path.write_text(text + "\n# edited by test_editing_figure_code_reruns_no_simulation\n")
            counts = _dry(workflow_run, "--configfile", str(TEST_CONFIG))
        finally:
            path.write_text(text)
            os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
        assert "simulate" not in counts and "analyse" not in counts, (path, counts)
        assert counts.get(expect, 0) >= 1, (path, counts)


def test_report_has_every_figure_movie_and_the_benchmark_tables(workflow_run: Path):
    report = workflow_run / "report.html"
    proc = snakemake(workflow_run, "--report", str(report), "--configfile", str(TEST_CONFIG))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    html = report.read_text(errors="replace")
    for name in ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "supp4", "supp5",
                 "wp_integrators", "wp_master", "wp_contact"):
        assert f"{name}.pdf" in html, name
    assert "P1_ad4_D10_rep0.gif" in html and "tables.html" in html
    tables = (workflow_run / "results/test/benchmarks/tables.html").read_text()
    assert "Contact kernels" in tables and "Work-precision" in tables
