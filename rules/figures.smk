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
