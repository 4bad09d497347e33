"""Workflow logic (microdomains.workflow) and the Snakemake DAG (dry runs)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from microdomains import workflow as wf

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


# --- canonical paths ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "text"),
    [(0.5, "0.5"), (0.50, "0.5"), (5e-1, "0.5"), (1.0, "1"), (2, "2"), (0.1 + 0.2, "0.3"),
     (150.0, "150"), (0.25, "0.25"), (0, "0"), (1.75, "1.75")],
)
def test_fmt_gives_one_text_per_value(value, text):
    assert wf.fmt(value) == text
    assert re.fullmatch(wf.NUMBER_RE, text)


@pytest.mark.parametrize("text", ["0.50", "1.0", "01", "-1", "1e-3", ".5", "5."])
def test_number_wildcard_rejects_non_canonical_text(text):
    assert not re.fullmatch(wf.NUMBER_RE, text)


def test_fmt_rejects_nan_and_negative():
    with pytest.raises(ValueError, match="canonical"):
        wf.fmt(float("nan"))
    with pytest.raises(ValueError, match="canonical"):
        wf.fmt(-1)


def test_cell_seed_is_stable_and_distinct():
    a = wf.Cell(1.0, 4.0, 150.0, 0)
    b = wf.Cell(1.0, 4.0, 150.0, 1)
    assert wf.cell_seed(1, a) == wf.cell_seed(1, a)
    assert wf.cell_seed(1, a) != wf.cell_seed(1, b) != wf.cell_seed(2, b)
    # pinned: the seed of a cell must not change between versions (results would change)
    assert wf.cell_seed(1, a) == 0x7FFFFFFF & __import__("zlib").crc32(b"1:P1/ad4/D150/rep0")


# --- schema ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["config.yaml", "test.yaml", "paper.yaml"])
def test_shipped_configs_are_valid(name):
    cfg = wf.load_config(ROOT / "config" / name)
    assert cfg["model"]["E"] > 0 and cfg["analysis"]["tolerance"] == 0.05


def test_defaults_are_filled_for_every_section():
    cfg = wf.validate_config({})
    assert cfg["run"] == "default"
    assert cfg["model"] == {"E": 1.8e5, "sigma_g": 0.2, "sigma_theta": 0.01, "kappa": 1.0,
                            "contact": "manifold"}
    assert cfg["analysis"]["bootstrap"] == {"n": 200, "block": "auto"}
    sel = wf.validate_config({"figures": {"f": {"s": {"P": [1]}}}})["figures"]["f"]["s"]
    assert sel["a_d"] == [4] and sel["replicates"] == 1


BAD = [
    ({"figures": {"f": {"s": {"P": [2.5]}}}}, r"figures\.f\.s\.P\.0' = 2\.5: must be .*<= 2"),
    ({"figures": {"f": {"s": {"P": [-0.1]}}}}, r"P\.0' = -0\.1: must be .*>= 0"),
    ({"figures": {"f": {"s": {"a_d": [1.5]}}}}, r"a_d\.0' = 1\.5: must be .*>= 2"),
    ({"figures": {"f": {"s": {"domain": [0]}}}}, r"domain\.0' = 0: must be .*> 0"),
    ({"simulation": {"t_end": -1}}, r"simulation\.t_end' = -1: must be .*>= 0"),
    ({"simulation": {"t_edn": 3}}, r"unknown config key\(s\) \['t_edn'\] under 'simulation'"),
    ({"modle": {}}, r"unknown config key\(s\) \['modle'\] at the top level"),
    ({"model": {"E": "stiff"}}, r"model\.E' = 'stiff': must be a number"),
    ({"model": {"E": "1e4"}}, r"write e\.g\. 1\.0e\+4"),
    ({"analysis": {"tolerance": 2.0}}, r"analysis\.tolerance' = 2\.0: must be .*<= 1\.57"),
    ({"integrator": {"name": "rk99"}}, r"integrator\.name' = 'rk99': must be .*one of"),
]


@pytest.mark.parametrize(("cfg", "message"), BAD)
def test_bad_config_is_rejected_with_key_value_and_range(cfg, message):
    with pytest.raises(wf.ConfigError, match=message):
        wf.validate_config(cfg)


# --- cells ----------------------------------------------------------------------------------
def test_cells_are_the_union_of_figure_selections():
    cfg = wf.validate_config({
        "simulation": {"t_end": 10},
        "figures": {
            "a": {"x": {"P": [0.5, 1], "a_d": [4], "domain": [20]}},
            "b": {"y": {"cells": [[0.50, 4.0], [1.5, 5]], "domain": [20], "t_end": 12,
                        "replicates": 2}},
        },
    })
    cells = wf.cells(cfg)
    keys = sorted(c.key for c in cells)
    assert keys == sorted([
        "P0.5/ad4/D20/rep0", "P0.5/ad4/D20/rep1", "P1/ad4/D20/rep0",
        "P1.5/ad5/D20/rep0", "P1.5/ad5/D20/rep1",
    ])
    assert cells[wf.Cell(0.5, 4.0, 20.0, 0)].t_end == 12  # largest t_end asked of the cell
    assert cells[wf.Cell(1.0, 4.0, 20.0, 0)].t_end == 10


# --- the DAG (dry runs) ---------------------------------------------------------------------
def _dry_run(tmp_path, *args):
    proc = subprocess.run(
        [*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "-n", *args],
        capture_output=True, text=True, timeout=300,
    )
    return proc


def _job_counts(stdout):
    counts = {}
    block = stdout.split("Job stats:")[1]
    for line in block.splitlines()[3:]:
        parts = line.split()
        if len(parts) != 2 or not parts[1].isdigit():
            break
        counts[parts[0]] = int(parts[1])
    return counts


def test_paper_config_dry_run_job_counts(tmp_path):
    proc = _dry_run(tmp_path, "--configfile", str(ROOT / "config/paper.yaml"))
    assert proc.returncode == 0, proc.stderr
    counts = _job_counts(proc.stdout)
    # by hand: Fig. 5 grid 9 P x 6 a_d x 3 replicates at D = 150 (162) plus the domain sweep
    # P = 1, 6 a_d x 4 more domains x 3 replicates (72); every other selection is inside these.
    assert counts["simulate"] == 234
    assert counts["analyse"] == 234
    assert counts["tolerance_sweep"] == 9  # 3 cells x 3 replicates (Supp. Fig. 5)
    assert counts["figure"] == 8 and counts["movie"] == 5
    assert counts["aggregate"] == 1 and counts["master"] == 1
    # the work-precision study: 2 scenes x 400 noise replicates x 4 settings, one report
    assert counts["wp_scene"] == 2 and counts["wp_window"] == 3200 and counts["wp_report"] == 1


def test_default_config_dry_run_job_counts(tmp_path):
    proc = _dry_run(tmp_path, "--configfile", str(ROOT / "config/config.yaml"))
    assert proc.returncode == 0, proc.stderr
    counts = _job_counts(proc.stdout)
    # 5 P x 6 a_d at D = 25 (30) + Fig. 3C's three a_d at D = 15 (3)
    assert counts["simulate"] == 33 and counts["figure"] == 8 and counts["movie"] == 5
    assert "wp_window" not in counts  # no work_precision section: not run


def test_bad_config_stops_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"run": "bad", "figures": {"f": {"s": {"P": [3]}}}}))
    proc = _dry_run(tmp_path, "--configfile", str(bad))
    assert proc.returncode != 0
    assert "figures.f.s.P.0' = 3: must be" in proc.stdout + proc.stderr


def test_stray_cell_target_is_refused(tmp_path):
    # targets before --configfile, which takes several values
    proc = _dry_run(tmp_path, "results/test/cells/P0.7/ad4/D10/rep0/traj.nc",
                    "--configfile", str(ROOT / "config/test.yaml"))
    assert proc.returncode != 0
    assert "is not part of run 'test'" in proc.stdout + proc.stderr


def test_non_canonical_cell_target_matches_no_rule(tmp_path):
    proc = _dry_run(tmp_path, "results/test/cells/P1.0/ad4/D10/rep0/traj.nc",
                    "--configfile", str(ROOT / "config/test.yaml"))
    assert proc.returncode != 0
    assert "No rule to produce" in proc.stdout + proc.stderr


def test_readme_benchmark_tables_are_the_measured_files():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "collect.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_schema_integrators_are_the_implemented_ones():
    from microdomains.sim.params import INTEGRATOR_NAMES

    enum = wf.load_schema()["properties"]["integrator"]["properties"]["name"]["enum"]
    assert sorted(enum) == sorted(INTEGRATOR_NAMES)
