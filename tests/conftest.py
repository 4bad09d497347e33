"""Shared fixtures. ``workflow_run`` runs the CI test config end to end once per session."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEST_CONFIG = ROOT / "config" / "test.yaml"


def snakemake(workdir: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run Snakemake on the project's Snakefile in ``workdir`` (targets before options)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir),
           *args]
    env = dict(os.environ)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="session")
def workflow_run(tmp_path_factory) -> Path:
    """Working directory in which ``snakemake --configfile config/test.yaml`` has completed.

    Every figure, movie and table of the test config exists below ``<dir>/results/test``.
    """
    workdir = tmp_path_factory.mktemp("workflow")
    proc = snakemake(workdir, "--cores", "2", "--configfile", str(TEST_CONFIG))
    if proc.returncode != 0:
        logs = sorted((workdir / "results").rglob("*.log"))
        tails = "\n".join(f"--- {p}\n{p.read_text()[-2000:]}" for p in logs)
        pytest.fail(f"test workflow failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}\n{tails}")
    return workdir
