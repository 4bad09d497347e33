"""The workflow on a real single-node SLURM cluster (issue 8).

A session fixture starts ``tests/slurm/local_cluster.sh`` (root on Debian: it installs
``slurm-wlm`` and ``munge`` with apt-get when missing) and always stops it again, also when a
test fails. Where that is impossible (not root, no apt-get, apt fails) every test here is
skipped with the script's reason; set ``MICRODOMAINS_SKIP_SLURM=1`` to skip on purpose.

Everything runs through ``--profile profiles/slurm`` unchanged (the site-specific keys,
partition and account, stay unset: the cluster's default partition, no account):

- a throwaway three-rule workflow (written to a temporary directory) whose numbers are known:
  resources reach ``sbatch`` for a plain job and for a job group, a failing job is reported
  with its logs and leaves no output, a rerun after the fix runs only what is missing;
- the project's test config, whose simulation and statistics outputs must hold the same data
  as the local run with the same seeds (``workflow_run`` in conftest.py), and whose SLURM jobs
  must each ask for what their rules declare.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import xarray as xr
import yaml

from conftest import ROOT, TEST_CONFIG

pytestmark = [pytest.mark.slurm, pytest.mark.workflow, pytest.mark.slow]

CLUSTER_SCRIPT = ROOT / "tests" / "slurm" / "local_cluster.sh"
SLURM_PROFILE = ROOT / "profiles" / "slurm"
#: work-precision windows per SLURM job in the test-config run (the profile's 8 would ask
#: for more CPUs than the one-node test cluster of a 2-core machine has)
TEST_WINDOWS_PER_JOB = 2
DEFAULT_PROFILE = ROOT / "profiles" / "default"
EXIT_UNSUPPORTED = 77  # local_cluster.sh: "no cluster possible here" -> skip
START_TIMEOUT_S = 900  # includes apt-get on a fresh machine
RUN_TIMEOUT_S = 420  # one snakemake run on the cluster (the whole part should take < 5 min)


# --- the cluster ------------------------------------------------------------------------------


@dataclass
class Cluster:
    """A running local cluster: its directory and the environment that reaches it."""

    path: Path
    env: dict[str, str]

    def run(self, *cmd: str) -> str:
        return subprocess.run(cmd, env=self.env, check=True, capture_output=True, text=True,
                              timeout=30).stdout


def _cluster_env(env_sh: Path) -> dict[str, str]:
    """os.environ plus SLURM_CONF and the wrapper PATH from DIR/env.sh."""
    env = dict(os.environ)
    for line in env_sh.read_text().splitlines():
        m = re.fullmatch(r"export (\w+)=(.*)", line.strip())
        if not m:
            continue
        name, value = m.groups()
        value = subprocess.run(["bash", "-c", f"printf %s {value}"], env=env, check=True,
                               capture_output=True, text=True).stdout
        env[name] = value
    return env


@pytest.fixture(scope="session")
def slurm_cluster(tmp_path_factory) -> Cluster:
    """A single-node SLURM cluster for the session; stopped at the end, whatever happened."""
    if os.environ.get("MICRODOMAINS_SKIP_SLURM"):
        pytest.skip("local SLURM cluster: skipped because MICRODOMAINS_SKIP_SLURM is set")
    if shutil.which("bash") is None:
        pytest.skip("local SLURM cluster: needs bash")
    path = tmp_path_factory.mktemp("slurm")
    try:
        proc = subprocess.run(["bash", str(CLUSTER_SCRIPT), "start", str(path)],
                              capture_output=True, text=True, timeout=START_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        subprocess.run(["bash", str(CLUSTER_SCRIPT), "stop", str(path)], timeout=120)
        pytest.fail(f"local SLURM cluster did not start within {START_TIMEOUT_S} s")
    if proc.returncode == EXIT_UNSUPPORTED:
        reason = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "no reason"
        pytest.skip(f"local SLURM cluster unavailable here: {reason}")
    if proc.returncode != 0:
        subprocess.run(["bash", str(CLUSTER_SCRIPT), "stop", str(path)], timeout=120)
        pytest.fail(f"local SLURM cluster failed to start (exit {proc.returncode}):\n"
                    f"{proc.stderr}\nlogs in {path / 'log'}")
    try:
        yield Cluster(path, _cluster_env(path / "env.sh"))
    finally:
        stop = subprocess.run(["bash", str(CLUSTER_SCRIPT), "stop", str(path)],
                              capture_output=True, text=True, timeout=120)
        assert stop.returncode == 0, f"stopping the local cluster failed:\n{stop.stderr}"


# --- running snakemake on it and reading what it did ------------------------------------------


def _snakemake(cluster: Cluster, workdir: Path, snakefile: Path, *args: str,
               timeout: float = RUN_TIMEOUT_S) -> subprocess.CompletedProcess:
    """``snakemake --profile profiles/slurm`` in ``workdir`` (cwd: the plugin's -D and logs)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(snakefile), "-d", str(workdir),
           "--profile", str(SLURM_PROFILE), "--workflow-profile", str(DEFAULT_PROFILE), *args]
    return subprocess.run(cmd, cwd=workdir, env=cluster.env, capture_output=True, text=True,
                          timeout=timeout)


def _log(proc: subprocess.CompletedProcess) -> str:
    """Snakemake's log (it writes to stderr)."""
    return proc.stdout + proc.stderr


def _run_id(proc: subprocess.CompletedProcess) -> str:
    m = re.search(r"SLURM run ID: (\S+)", _log(proc))
    assert m, "no 'SLURM run ID' in the output: was the SLURM executor used?"
    return m.group(1)


def _job_stats(text: str) -> dict[str, int]:
    """The first 'Job stats' table of a Snakemake log: rule -> count."""
    m = re.search(r"Job stats:\n.*?\n-+\s+-+\n(.*?)\n\s*\n", text, re.S)
    if not m:
        return {}
    return {name: int(n) for name, n in re.findall(r"^(\S+)\s+(\d+)$", m.group(1), re.M)}


def _minutes(limit: str) -> float:
    """A SLURM time limit ([D-]HH:MM:SS, MM:SS) in minutes."""
    days, _, hms = limit.rpartition("-")
    parts = [int(p) for p in hms.split(":")]
    while len(parts) < 3:
        parts.insert(0, 0)
    h, m, s = parts
    return (int(days or 0) * 24 + h) * 60 + m + s / 60


def _megabytes(mem: str) -> float:
    scale = {"K": 1 / 1024, "M": 1, "G": 1024, "T": 1024**2}
    return float(mem[:-1]) * scale[mem[-1]] if mem[-1] in scale else float(mem)


@dataclass
class SlurmJob:
    """What the scheduler holds for one submitted job, and which Snakemake jobs it ran."""

    id: str
    state: str
    cpus: int
    mem_mb: float
    minutes: float
    members: list[str] = field(default_factory=list)  # "rule:wildcards" from --target-jobs


def _slurm_jobs(cluster: Cluster, run_id: str) -> list[SlurmJob]:
    """Every job of one Snakemake run as SLURM records it (MinJobAge keeps finished jobs)."""
    out = cluster.run("squeue", "--states=all", "--noheader", "--name", run_id,
                      "--format=%i|%T|%C|%m|%l")
    jobs = []
    for line in out.split():
        jobid, state, cpus, mem, limit = line.split("|")
        script = cluster.run("scontrol", "write", "batch_script", jobid, "-")
        m = re.search(r"--target-jobs ((?:'[^']*' ?)+)", script)
        assert m, f"SLURM job {jobid}: no --target-jobs in its batch script:\n{script}"
        members = re.findall(r"'([^']*)'", m.group(1))
        jobs.append(SlurmJob(jobid, state, int(cpus), _megabytes(mem), _minutes(limit),
                             members))
    return jobs


def _declared(stdout: str) -> dict[str, dict[str, float]]:
    """Per Snakemake job ("rule:wildcards"), the threads/mem_mb/runtime it printed."""
    declared = {}
    for block in re.split(r"\n(?=\s*(?:local)?rule \w+:\n)", stdout):
        m = re.match(r"\s*(?:local)?rule (\w+):\n", block)
        if not m:
            continue
        body = block[: block.find("Shell command")] if "Shell command" in block else block
        wc = re.search(r"^\s*wildcards: (.*)$", body, re.M)
        threads = re.search(r"^\s*threads: (\d+)$", body, re.M)
        res = re.search(r"^\s*resources: (.*)$", body, re.M)
        if not res:
            continue
        values = dict(re.findall(r"(\w+)=([^,]+)", res.group(1)))
        if "Shell command" not in block or "Shell command: None" in block:
            continue  # e.g. `rule all`: nothing to submit
        key = f"{m.group(1)}:{wc.group(1).replace(' ', '') if wc else ''}"
        declared[key] = {"threads": int(threads.group(1)) if threads else 1,
                         "mem_mb": float(values["mem_mb"]),
                         "runtime": float(values["runtime"])}
    return declared


def _check_job_resources(job: SlurmJob, declared: dict[str, dict[str, float]]) -> None:
    """One job asks for what its rules declare: exactly for one rule; for a group at least
    the widest member's CPUs/memory and between the longest and the summed runtime."""
    rules = [declared[m] for m in job.members]
    if len(rules) == 1:
        (r,) = rules
        assert (job.cpus, job.mem_mb, job.minutes) == (r["threads"], r["mem_mb"],
                                                      r["runtime"]), (job, r)
    else:
        assert job.cpus >= max(r["threads"] for r in rules), (job, rules)
        assert job.mem_mb >= max(r["mem_mb"] for r in rules), (job, rules)
        assert max(r["runtime"] for r in rules) <= job.minutes, (job, rules)
        assert job.minutes <= sum(r["runtime"] for r in rules), (job, rules)


# --- a throwaway workflow with known numbers ---------------------------------------------------

MINI_SNAKEFILE = textwrap.dedent(
    r'''
    # Throwaway workflow for tests/test_slurm.py. profiles/slurm groups simulate + analyse of
    # a cell into one job ("cell"); aggregate runs alone. `--config fail=<cell>` breaks one cell.
    CELLS = ["a", "b", "c"]
    FAIL = str(config.get("fail", ""))

    rule all:
        input: "summary.json"

    rule simulate:
        output: "sim/{cell}.txt"
        log: "logs/simulate/{cell}.log"
        params: bad=lambda wc: int(wc.cell == FAIL)
        threads: 1
        resources: mem_mb=200, runtime=2
        shell:
            # a failing job that has already written part of its output
            "echo partial > {output}; "
            "if [ {params.bad} = 1 ]; then echo {wildcards.cell} | sed 's/^/bad cell /' > {log}; "
            "exit 3; fi; "
            "echo {wildcards.cell} >> {output}; echo ok > {log}"

    rule analyse:
        input: "sim/{cell}.txt"
        output: "stats/{cell}.json"
        log: "logs/analyse/{cell}.log"
        threads: 2
        resources: mem_mb=300, runtime=3
        shell:
            "printf '{{\"threads\": %s, \"cpus_per_task\": \"%s\", \"job\": \"%s\"}}' "
            "{threads} \"${{SLURM_CPUS_PER_TASK:-}}\" \"${{SLURM_JOB_ID:-}}\" > {output} 2> {log}"

    rule aggregate:
        input: expand("stats/{cell}.json", cell=CELLS)
        output: "summary.json"
        log: "logs/aggregate.log"
        threads: 2
        resources: mem_mb=350, runtime=4
        shell:
            "printf '{{\"threads\": %s, \"cpus_per_task\": \"%s\", \"job\": \"%s\"}}' "
            "{threads} \"${{SLURM_CPUS_PER_TASK:-}}\" \"${{SLURM_JOB_ID:-}}\" > {output} 2> {log}"
    '''
)
MINI_FILES = ["sim/a.txt", "sim/b.txt", "sim/c.txt", "stats/a.json", "stats/b.json",
              "stats/c.json", "summary.json"]


@dataclass
class MiniRuns:
    workdir: Path
    failed: subprocess.CompletedProcess  # with --config fail=b
    after_failure: dict[str, float]  # output -> mtime_ns, after the failed run
    failed_rule_log: str  # logs/simulate/b.log after the failed run
    todo: dict[str, int]  # dry run after the failure: rule -> jobs
    fixed: subprocess.CompletedProcess  # the rerun without the bad cell
    jobs: list[SlurmJob]  # SLURM jobs of both runs


@pytest.fixture(scope="module")
def mini(slurm_cluster: Cluster, tmp_path_factory) -> MiniRuns:
    """The throwaway workflow: a run that fails on cell b, a dry run, the rerun after the fix."""
    workdir = tmp_path_factory.mktemp("mini")
    snakefile = workdir / "Snakefile"
    snakefile.write_text(MINI_SNAKEFILE)
    failed = _snakemake(slurm_cluster, workdir, snakefile, "--config", "fail=b")
    after = {f: (workdir / f).stat().st_mtime_ns for f in MINI_FILES if (workdir / f).exists()}
    bad_log = workdir / "logs/simulate/b.log"
    failed_rule_log = bad_log.read_text() if bad_log.exists() else ""
    dry = _snakemake(slurm_cluster, workdir, snakefile, "-n")
    assert dry.returncode == 0, _log(dry)
    fixed = _snakemake(slurm_cluster, workdir, snakefile)
    jobs = _slurm_jobs(slurm_cluster, _run_id(failed)) + _slurm_jobs(slurm_cluster,
                                                                     _run_id(fixed))
    return MiniRuns(workdir, failed, after, failed_rule_log, _job_stats(_log(dry)), fixed, jobs)


def test_failed_cluster_job_is_reported_with_its_logs(mini: MiniRuns):
    out = _log(mini.failed)
    assert mini.failed.returncode != 0, out
    assert "Error in group cell" in out or "Error in rule simulate" in out, out
    # the rule's log is named and kept, with the job's own message
    assert "log: logs/simulate/b.log" in out, out
    assert mini.failed_rule_log == "bad cell b\n"
    # the SLURM log is named and kept, and says how the job ended
    slurm_logs = {Path(p) for p in re.findall(r"(/\S+/slurm_logs/\S+?\.log)", out)}
    assert slurm_logs, f"no SLURM log path reported:\n{out}"
    assert any(p.exists() and "returned non-zero exit status 3" in p.read_text()
               for p in slurm_logs), slurm_logs
    assert any(j.state == "FAILED" for j in mini.jobs), mini.jobs


def test_failed_cluster_job_leaves_no_output_that_looks_complete(mini: MiniRuns):
    assert "sim/b.txt" not in mini.after_failure  # written partially, then removed
    assert "stats/b.json" not in mini.after_failure


def test_run_stops_at_the_failed_job(mini: MiniRuns):
    # nothing downstream of the failure was started, and the dry run still has the cell to do
    assert "summary.json" not in mini.after_failure
    assert mini.todo["simulate"] == 1 and mini.todo["aggregate"] == 1, mini.todo


def test_rerun_after_the_fix_runs_only_what_is_missing(mini: MiniRuns):
    assert mini.fixed.returncode == 0, _log(mini.fixed)
    ran = _job_stats(_log(mini.fixed))
    missing = [f for f in MINI_FILES if f not in mini.after_failure]
    expected = {"simulate": sum(f.startswith("sim/") for f in missing),
                "analyse": sum(f.startswith("stats/") for f in missing), "aggregate": 1}
    assert {k: v for k, v in ran.items() if k in expected} == expected, ran
    assert expected["simulate"] == 1  # only the bad cell's simulation
    # outputs that survived the failed run were not rewritten
    for f, mtime in mini.after_failure.items():
        assert (mini.workdir / f).stat().st_mtime_ns == mtime, f
    assert (mini.workdir / "sim/b.txt").read_text() == "partial\nb\n"


def test_declared_threads_memory_and_runtime_reach_the_scheduler(mini: MiniRuns):
    by_members = {tuple(sorted(m.split(":")[0] for m in j.members)): j for j in mini.jobs
                  if j.state == "COMPLETED"}
    # ungrouped rule: exactly its threads, mem_mb, runtime
    agg = by_members[("aggregate",)]
    assert (agg.cpus, agg.mem_mb, agg.minutes) == (2, 350, 4)
    # the group "cell" runs simulate (1 thread, 200 MB, 2 min) then analyse (2, 300 MB, 3 min):
    # the wider step's CPUs and memory, the summed runtime
    cell = by_members[("analyse", "simulate")]
    assert (cell.cpus, cell.mem_mb, cell.minutes) == (2, 300, 5)
    # and inside the job the rule sees what it asked for
    for path in [*(mini.workdir / "stats").glob("*.json"), mini.workdir / "summary.json"]:
        seen = json.loads(path.read_text())
        assert seen["threads"] == 2 and seen["cpus_per_task"] == "2", (path, seen)


# --- the project's test config -----------------------------------------------------------------

# outputs whose data must equal the local run's (figures and movies are renders of these)
DATA_GLOBS = ["results/test/cells/**/*.nc", "results/test/grid.nc", "results/test/tables/*.nc",
              "results/test/master/*.nc"]


@dataclass
class WorkflowOnSlurm:
    workdir: Path
    proc: subprocess.CompletedProcess
    jobs: list[SlurmJob]


@pytest.fixture(scope="module")
def test_config_on_slurm(slurm_cluster: Cluster, workflow_run: Path,
                         tmp_path_factory) -> WorkflowOnSlurm:
    """``snakemake --profile profiles/slurm --configfile config/test.yaml`` on the cluster.

    Requests the local run (``workflow_run``) first, so both share a warm numba cache."""
    workdir = tmp_path_factory.mktemp("workflow_slurm")
    # the test node has nproc CPUs: pack only as many one-thread windows per job as fit
    proc = _snakemake(slurm_cluster, workdir, ROOT / "Snakefile", "--configfile",
                      str(TEST_CONFIG), "--group-components", "cell=1",
                      f"windows={TEST_WINDOWS_PER_JOB}")
    (workdir / "snakemake.out").write_text(_log(proc))  # for a look after the tests
    if proc.returncode != 0:
        logs = sorted((workdir / "results").rglob("*.log")) + sorted(
            (workdir / ".snakemake" / "slurm_logs").rglob("*.log"))
        tails = "\n".join(f"--- {p}\n{p.read_text()[-2000:]}" for p in logs)
        pytest.fail(f"test config failed on SLURM:\n{_log(proc)[-8000:]}\n{tails}")
    return WorkflowOnSlurm(workdir, proc, _slurm_jobs(slurm_cluster, _run_id(proc)))


def _data_files(workdir: Path) -> list[str]:
    return sorted(str(p.relative_to(workdir)) for g in DATA_GLOBS for p in workdir.glob(g))


def test_test_config_on_slurm_reproduces_the_local_run(test_config_on_slurm: WorkflowOnSlurm,
                                                       workflow_run: Path):
    slurm_dir = test_config_on_slurm.workdir
    files = _data_files(workflow_run)
    assert any(f.endswith("traj.nc") for f in files) and any(f.endswith("stats.nc")
                                                             for f in files), files
    assert _data_files(slurm_dir) == files
    for name in files:
        with xr.open_dataset(workflow_run / name) as local, \
                xr.open_dataset(slurm_dir / name) as cluster:
            if "seed" in local.attrs:
                assert cluster.attrs["seed"] == local.attrs["seed"], name
            # same data; attributes (wall time, host, ...) may differ
            xr.testing.assert_equal(cluster.load(), local.load())
    # the work-precision windows: the same records (wall times and thread counts aside)
    windows = sorted(str(p.relative_to(workflow_run))
                     for p in workflow_run.glob("results/test/work_precision/windows/*/*.json"))
    assert windows and windows == sorted(
        str(p.relative_to(slurm_dir))
        for p in slurm_dir.glob("results/test/work_precision/windows/*/*.json"))
    for name in windows:
        local, cluster = (json.loads((d / name).read_text()) for d in (workflow_run, slurm_dir))
        for rec in (local, cluster):
            rec.pop("wall_per_time")
            rec.pop("threads")
        assert cluster == local, name
    # and every figure/movie/table was produced
    for sub in ("figures", "movies", "tables"):
        local = sorted(p.name for p in (workflow_run / "results/test" / sub).iterdir())
        assert sorted(p.name for p in (slurm_dir / "results/test" / sub).iterdir()) == local


def test_test_config_jobs_request_what_their_rules_declare(
        test_config_on_slurm: WorkflowOnSlurm):
    declared = _declared(_log(test_config_on_slurm.proc))
    jobs = test_config_on_slurm.jobs
    assert jobs and all(j.state == "COMPLETED" for j in jobs), jobs
    ran = {m for j in jobs for m in j.members}
    assert ran == set(declared), set(declared) ^ ran  # every job went through SLURM
    for job in jobs:
        _check_job_resources(job, declared)
    # the grouping is in effect: a cell's analyses ride in its simulation's job, and the
    # work-precision windows go up to group-components at a time
    grouped = [j for j in jobs if len(j.members) > 1]
    cells = [j for j in grouped if any(m.startswith("simulate:") for m in j.members)]
    windows = [j for j in grouped if j not in cells]
    assert cells and all(all(m.startswith("wp_window:") for m in j.members) for j in windows)
    n_cells = sum(m.startswith("simulate:") for m in ran)
    assert len(jobs) == len(ran) - (sum(len(j.members) for j in grouped) - len(grouped))
    assert len(cells) == n_cells
    n_windows = sum(m.startswith("wp_window:") for m in ran)
    assert n_windows and len(windows) == -(-n_windows // TEST_WINDOWS_PER_JOB)


# --- the cluster script itself ---------------------------------------------------------------


def test_cluster_script_refuses_without_root_with_a_reason(tmp_path):
    """Not root: exit 77 ("skip") with the reason, nothing started."""
    cmd = ["bash", str(CLUSTER_SCRIPT), "start", str(tmp_path / "cluster")]
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("dropping root for this check needs setpriv (util-linux)")
        cmd = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", *cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == EXIT_UNSUPPORTED, proc.stderr
    assert "needs root" in proc.stderr
    assert not (tmp_path / "cluster").exists()


def test_failed_start_stops_every_daemon_it_started(slurm_cluster: Cluster, tmp_path):
    """A second cluster that never becomes ready (no time to wait) is torn down by the script
    itself, daemon by daemon, on its own ports; the session's cluster is untouched."""
    env = {**os.environ, "LOCAL_CLUSTER_TIMEOUT": "0"}
    proc = subprocess.run(["bash", str(CLUSTER_SCRIPT), "start", str(tmp_path / "second")],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode not in (0, EXIT_UNSUPPORTED), proc.stderr
    stopped = dict(re.findall(r"stopped (\w+) \(pid (\d+)\)", proc.stderr))
    assert set(stopped) == {"munged", "slurmctld", "slurmd"}, proc.stderr
    for pid in stopped.values():
        assert not Path(f"/proc/{pid}").exists(), pid
    assert not list((tmp_path / "second" / "run").glob("*.pid"))
    assert slurm_cluster.run("sinfo", "--noheader", "--format=%t").split() == ["idle"]


# --- the profiles themselves (no cluster needed) -----------------------------------------------


def test_default_profile_sets_no_cores_that_would_cap_cluster_jobs():
    """profiles/default is read on top of --profile profiles/slurm; a `cores` there caps every
    rule's threads (and the CPUs sbatch asks for) at the login node's core count."""
    default = yaml.safe_load((DEFAULT_PROFILE / "config.yaml").read_text())
    assert "cores" not in default and "jobs" not in default, default


def _jobcount_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "slurm_jobcount", ROOT / "benchmarks" / "slurm_jobcount.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_paper_config_dry_run_submits_one_job_per_cell_with_its_analyses(tmp_path):
    """Dry run of the paper grid through profiles/slurm (no cluster): each cell's analyses
    ride in its simulation's job; every other rule job is one sbatch job."""
    jobcount = _jobcount_module()
    paper = ROOT / "config" / "paper.yaml"
    log = jobcount.dry_run(paper, SLURM_PROFILE, tmp_path)
    submissions, rule_jobs = jobcount.count_submissions(log)
    stats = _job_stats(log)
    assert submissions["group cell"] == stats["simulate"] == rule_jobs["simulate"]
    assert "analyse" not in submissions and "tolerance_sweep" not in submissions
    assert rule_jobs["analyse"] == stats["analyse"]
    assert sum(rule_jobs.values()) == stats["total"] - stats["all"]
    singles = {k: v for k, v in submissions.items() if not k.startswith("group ")}
    assert singles == {k: stats[k] for k in singles}
    # the work-precision windows go 8 to a job
    per_job = yaml.safe_load((SLURM_PROFILE / "config.yaml").read_text())[
        "group-components"]["windows"]
    assert "wp_window" not in submissions
    assert submissions["group windows"] == -(-stats["wp_window"] // per_job)
    assert sum(submissions.values()) == stats["total"] - stats["all"] - stats["analyse"] - \
        stats.get("tolerance_sweep", 0) - stats["wp_window"] + submissions["group windows"]


def test_slurm_profile_leaves_partition_and_account_to_the_site():
    profile = yaml.safe_load((SLURM_PROFILE / "config.yaml").read_text())
    assert profile["executor"] == "slurm"
    assert profile["slurm-status-command"] == "squeue"
    resources = profile["default-resources"]
    assert "slurm_partition" not in resources and "slurm_account" not in resources
    text = (SLURM_PROFILE / "config.yaml").read_text()
    assert "# slurm_partition:" in text and "# slurm_account:" in text
