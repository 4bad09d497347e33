# microdomains workflow: every figure of the paper from first principles.
#   snakemake --cores 2                                   # default (quick) config
#   snakemake --cores 2 --configfile config/paper.yaml    # the paper's grid
#   snakemake --profile profiles/slurm --configfile config/paper.yaml   # on a cluster
# Rules are split by stage; helpers and config validation live in rules/common.smk.

# the default config, found next to this Snakefile also when run with -d elsewhere;
# --configfile replaces it (Snakemake then ignores this directive)
configfile: f"{workflow.basedir}/config/config.yaml"


report: "report/workflow.rst"


include: "rules/common.smk"
# canonical numbers only (0.5, not 0.50): one value, one path
wildcard_constraints:
    P=wf.NUMBER_RE,
    a_d=wf.NUMBER_RE,
    domain=wf.NUMBER_RE,
    rep=r"[0-9]+",
    figure=r"[a-z0-9_]+",
    setting=r"[A-Za-z0-9._-]+",
    seed=r"[0-9]+",
    rng=r"[0-9]+",


include: "rules/simulate.smk"
include: "rules/analyse.smk"
include: "rules/master.smk"
include: "rules/figures.smk"
include: "rules/workprecision.smk"


rule all:
    default_target: True
    input:
        all_targets(),
