"""Benchmark: SLURM jobs submitted for a config, with and without the profile's job grouping.

Counts from a Snakemake dry run (`snakemake -n --profile profiles/slurm`), no cluster needed:
every job printed at top level is one `sbatch` job, every "Group job" block is one `sbatch` job
however many rules it holds, and a rule without an action (`all`) is not submitted. "Without
grouping" is the same profile minus its `groups:`/`group-components:` keys (the rules' own
`group:` directives stay; with one component per group they are one job per rule job).

Writes benchmarks/results/slurm_jobs.md (table) and slurm_jobs.json. Run:
``.venv/bin/python benchmarks/slurm_jobcount.py [--config config/paper.yaml ...] [--quiet]``.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import yaml

from microdomains.provenance import atomic_path, code_version

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "results"
PROFILE = ROOT / "profiles" / "slurm"
GROUPING_KEYS = ("groups", "group-components")

_TOP_RULE = re.compile(r"^rule (\w+):$")  # a job outside any group (group members are indented)
_GROUP = re.compile(r"Group job (\S+) \(jobs in lexicogr\. order\):$")
_MEMBER = re.compile(r"^\s+rule (\w+):$")


def count_submissions(log: str) -> tuple[Counter, Counter]:
    """Parse a dry-run log: (sbatch jobs per rule or ``group <name>``, rule jobs per rule).

    A top-level ``rule X:`` block whose action is ``Shell command: None`` (``all``) is not
    counted: Snakemake finishes such jobs itself.
    """
    submissions: Counter = Counter()
    rule_jobs: Counter = Counter()
    lines = log.splitlines()
    current: str | None = None  # top-level rule waiting for its "Shell command" line
    for line in lines:
        if m := _GROUP.search(line):
            current = None
            submissions[f"group {m.group(1)}"] += 1
        elif m := _TOP_RULE.match(line):
            current = m.group(1)
        elif m := _MEMBER.match(line):
            current = None
            rule_jobs[m.group(1)] += 1
        elif line.startswith("Shell command:") and current is not None:
            if line.strip() != "Shell command: None":  # no action: handled locally
                submissions[current] += 1
                rule_jobs[current] += 1
            current = None
    return submissions, rule_jobs


def dry_run(config: Path, profile: Path, workdir: Path) -> str:
    cmd = [sys.executable, "-m", "snakemake", "-n", "-s", str(ROOT / "Snakefile"),
           "-d", str(workdir), "--profile", str(profile), "--configfile", str(config)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"dry run failed: {' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return proc.stdout + proc.stderr


def ungrouped_profile(tmp: Path) -> Path:
    """A copy of profiles/slurm without its grouping keys."""
    settings = yaml.safe_load((PROFILE / "config.yaml").read_text())
    for key in GROUPING_KEYS:
        settings.pop(key, None)
    path = tmp / "slurm-ungrouped"
    path.mkdir()
    (path / "config.yaml").write_text(yaml.safe_dump(settings, sort_keys=False))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", action="append", type=Path,
                        help="config file(s) (default: config/test.yaml and config/paper.yaml)")
    parser.add_argument("--quiet", action="store_true", help="no table on stdout")
    args = parser.parse_args(argv)
    configs = args.config or [ROOT / "config" / "test.yaml", ROOT / "config" / "paper.yaml"]
    for config in configs:
        if not config.is_file():
            raise SystemExit(f"config {config} not found: pass an existing --config file")
    grouping = {k: v for k, v in yaml.safe_load((PROFILE / "config.yaml").read_text()).items()
                if k in GROUPING_KEYS}

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plain = ungrouped_profile(tmp)
        for config in configs:
            t0 = time.perf_counter()
            row = {"config": str(config.relative_to(ROOT) if config.is_relative_to(ROOT)
                                 else config)}
            for label, profile in (("grouped", PROFILE), ("ungrouped", plain)):
                workdir = tmp / f"{config.stem}-{label}"
                submissions, rule_jobs = count_submissions(dry_run(config, profile, workdir))
                row[label] = {"sbatch_jobs": sum(submissions.values()),
                              "rule_jobs": sum(rule_jobs.values()),
                              "by_rule_or_group": dict(sorted(submissions.items()))}
            row["dry_run_seconds"] = round(time.perf_counter() - t0, 1)
            assert row["grouped"]["rule_jobs"] == row["ungrouped"]["rule_jobs"], row
            rows.append(row)
            if not args.quiet:
                print(row, file=sys.stderr)

    meta = {"code_version": code_version(), "profile": "profiles/slurm",
            "grouping": grouping, "method": "snakemake -n, parsed (see module docstring)"}
    OUT.mkdir(parents=True, exist_ok=True)
    with atomic_path(OUT / "slurm_jobs.json") as tmp_file:
        tmp_file.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [
        "# SLURM jobs submitted per config, with and without job grouping (dry run)", "",
        f"code {meta['code_version']}; profile `profiles/slurm`, grouping "
        f"`{json.dumps(grouping)}`. One sbatch job per ungrouped rule job and per group job.",
        "",
        "| config | rule jobs | sbatch jobs, no grouping | sbatch jobs, grouped | reduction |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        n0, n1 = r["ungrouped"]["sbatch_jobs"], r["grouped"]["sbatch_jobs"]
        lines.append(f"| `{r['config']}` | {r['grouped']['rule_jobs']} | {n0} | {n1} | "
                     f"{n0 / n1:.2f}x |")
    lines += ["", "Per rule (or group) with grouping:", "",
              "| config | " + " | ".join(["submitted as", "sbatch jobs"]) + " |", "|---|---|---|"]
    for r in rows:
        for name, n in r["grouped"]["by_rule_or_group"].items():
            lines.append(f"| `{r['config']}` | {name} | {n} |")
    with atomic_path(OUT / "slurm_jobs.md") as tmp_file:
        tmp_file.write_text("\n".join(lines) + "\n")
    if not args.quiet:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
