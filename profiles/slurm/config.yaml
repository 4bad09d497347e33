# SLURM profile (snakemake >= 9, snakemake-executor-plugin-slurm 2.8):
#
#     snakemake --profile profiles/slurm [--configfile config/paper.yaml]
#
# Run it on the login node; every job (or job group) becomes one `sbatch` job with the
# threads / mem_mb / runtime its rule declares. profiles/default/ is still read as the
# workflow profile on top of this one (executor-neutral keys only, see there).
executor: slurm
jobs: 200                  # jobs queued or running at once
latency-wait: 60           # seconds to wait for outputs to appear on a shared file system
printshellcmds: true
keep-going: false
rerun-incomplete: true
show-failed-logs: true
rerun-triggers: [mtime, params, input, software-env, code]

default-resources:
  # ===== SITE-SPECIFIC: set these for your cluster (or pass --default-resources) =====
  # slurm_partition: "standard"   # unset: the cluster's default partition (sinfo's '*')
  # slurm_account: "my_project"   # unset: guessed from sacct, else submitted without -A
  # ====================================================================================
  mem_mb: 1000               # fallbacks for a rule that declares nothing;
  runtime: 30                # the workflow's rules declare their own (minutes)

# How the plugin learns job states. `squeue` needs no accounting database (slurmdbd);
# it needs finished jobs to stay visible for a while (slurm.conf MinJobAge, 600 s on the
# CI cluster). The plugin itself falls back to `sacct` when MinJobAge is shorter than
# 3 x slurm-init-seconds-before-status-checks and sacct exists.
slurm-status-command: squeue
# Seconds before the first status query and between queries right after a job finished;
# while nothing finishes the plugin adds 10 s per query (up to 180 s). One squeue call
# covers all jobs of the run, so a short interval costs the scheduler little. The plugin's
# default (40 s) makes short jobs wait ~40 s each for nothing.
slurm-init-seconds-before-status-checks: 10
slurm-status-attempts: 5

# Job grouping: a cell's short analysis jobs ride in the SLURM job of its simulation, so the
# paper grid submits one job per cell instead of one per cell and step (numbers:
# benchmarks/results/slurm_jobs.md). A group job runs its rules in order (simulate, then the
# analyses side by side); it asks for the widest step's CPUs and memory and the sum of the
# steps' runtimes.
groups:
  simulate: cell
  analyse: cell
  tolerance_sweep: cell
  # the work-precision windows (one thread, minutes each; 3200 in config/paper.yaml)
  wp_window: windows
# one cell per SLURM job. k > 1 packs k cells into one job, but Snakemake runs them side by
# side: the job then asks for k times the CPUs and memory (capped only by --cores/--resources).
# Windows: 8 side by side per job (8 CPUs; runtime: the sum of theirs, a safe upper bound).
group-components:
  cell: 1
  windows: 8
