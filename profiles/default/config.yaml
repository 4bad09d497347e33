# Laptop / workstation profile.
#
# Snakemake reads profiles/default/ automatically as the *workflow profile* of every run
# (unless `--workflow-profile none`), also on top of `--profile profiles/slurm`, where it
# overrides per key. So only executor-neutral settings belong here; executor, jobs and
# cluster resources live in profiles/slurm/config.yaml.
# No `cores:` here on purpose: a workflow profile's cores also apply to SLURM runs, where they
# cap every rule's threads (and so the CPUs sbatch asks for) at the login node's core count.
# Give cores on the command line: `snakemake --cores 2` (README).
printshellcmds: true
keep-going: false          # stop at the first failed job (the default, stated on purpose)
rerun-incomplete: true     # a job interrupted mid-write is rerun, never trusted
show-failed-logs: true     # print the log of a failed job
# every trigger Snakemake knows (its default), spelled out: outputs are rerun when inputs are
# newer (mtime), rule params/input/code or the software environment changed
rerun-triggers: [mtime, params, input, software-env, code]
