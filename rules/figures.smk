# Stage 4: figures (PDF + PNG) and movies. Figure rules never depend on simulation code, so
# restyling a figure never reruns a simulation; they read the netCDF results only.


rule figure:
    input:
        unpack(figure_inputs),
    output:
        pdf=report(
            f"{OUT}/figures/{{figure}}.pdf",
            caption="../report/figure.rst",
            category="Figures",
            labels={"figure": "{figure}"},
        ),
        png=f"{OUT}/figures/{{figure}}.png",
    wildcard_constraints:
        figure=r"(?!wp_)[a-z0-9_]+",  # wp_* are the benchmark figures (rule benchmark_figure)
    log:
        f"{OUT}/logs/figure_{{figure}}.log",
    benchmark:
        f"{OUT}/benchmarks/figure_{{figure}}.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    shell:
        "{params.py} -m microdomains figures {wildcards.figure} --config {params.cfg}"
        " --out {output.pdf} > {log} 2>&1"


rule movie:
    input:
        traj=f"{CELL_DIR}/traj.nc",
        code=FIGURE_CODE,
    output:
        report(
            f"{OUT}/movies/P{{P}}_ad{{a_d}}_D{{domain}}_rep{{rep}}.gif",
            caption="../report/movie.rst",
            category="Movies",
            labels={"cell": "P{P} a_d {a_d} D{domain} rep{rep}"},
        ),
    log:
        f"{OUT}/logs/movie_P{{P}}_ad{{a_d}}_D{{domain}}_rep{{rep}}.log",
    benchmark:
        f"{OUT}/benchmarks/movie_P{{P}}_ad{{a_d}}_D{{domain}}_rep{{rep}}.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "{params.py} -m microdomains figures movie --config {params.cfg} --traj {input.traj}"
        " --out {output} > {log} 2>&1"


rule benchmark_tables:
    input:
        BENCHMARK_TABLES,
    output:
        report(
            f"{OUT}/benchmarks/tables.html",
            caption="../report/benchmarks.rst",
            category="Benchmarks",
        ),
    log:
        f"{OUT}/logs/benchmark_tables.log",
    benchmark:
        f"{OUT}/benchmarks/benchmark_tables.tsv"
    params:
        py=PY,
        script=f"{workflow.basedir}/benchmarks/collect.py",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{params.py} {params.script} --html {output} > {log} 2>&1"


# Work-precision figures of the integrators and of the master-equation solver: drawn from the
# committed benchmark results (benchmarks/*.py measure them; the workflow never reruns them).
rule benchmark_figure:
    input:
        json=lambda wildcards: BENCHMARK_FIGURES[wildcards.figure],
        code=FIGURE_CODE,
    output:
        pdf=report(
            f"{OUT}/figures/{{figure}}.pdf",
            caption="../report/figure.rst",
            category="Benchmarks",
            labels={"figure": "{figure}"},
        ),
        png=f"{OUT}/figures/{{figure}}.png",
    wildcard_constraints:
        figure="|".join(BENCHMARK_FIGURES),
    log:
        f"{OUT}/logs/figure_{{figure}}.log",
    benchmark:
        f"{OUT}/benchmarks/figure_{{figure}}.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "{params.py} -m microdomains figures {wildcards.figure} --config {params.cfg}"
        " --input {input.json} --out {output.pdf} > {log} 2>&1"
