# Stage 2: cluster statistics per cell, tolerance sweeps, aggregation into grid.nc + tables.


rule analyse:
    input:
        traj=f"{CELL_DIR}/traj.nc",
        code=ANALYSIS_CODE,
    output:
        stats=f"{CELL_DIR}/stats.nc",
    log:
        f"{CELL_DIR}/analyse.log",
    benchmark:
        f"{CELL_DIR}/analyse.benchmark.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
        analysis=json.dumps(CONFIG["analysis"], sort_keys=True),
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: cell_mem_mb(wc, attempt) + 500,
        runtime=lambda wc, attempt: 20 * attempt,
    shell:
        "{params.py} -m microdomains analyse {input.traj} --config {params.cfg}"
        " --replicate {wildcards.rep} --out {output.stats} > {log} 2>&1"


rule tolerance_sweep:
    input:
        traj=f"{CELL_DIR}/traj.nc",
        code=ANALYSIS_CODE,
    output:
        sweep=f"{CELL_DIR}/tolerance.nc",
    log:
        f"{CELL_DIR}/tolerance.log",
    benchmark:
        f"{CELL_DIR}/tolerance.benchmark.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
        analysis=json.dumps(CONFIG["analysis"], sort_keys=True),
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: cell_mem_mb(wc, attempt) + 500,
        runtime=lambda wc, attempt: 30 * attempt,
    shell:
        "{params.py} -m microdomains analyse {input.traj} --config {params.cfg}"
        " --replicate {wildcards.rep} --tolerance-sweep --out {output.sweep} > {log} 2>&1"


rule aggregate:
    input:
        stats=cell_files(CELLS, "stats.nc"),
        code=AGGREGATE_CODE,
    output:
        grid=f"{OUT}/grid.nc",
        fits=f"{OUT}/tables/fits.csv",
        fits_nc=f"{OUT}/tables/fits.nc",
        phase=f"{OUT}/tables/phase.csv",
        phase_nc=f"{OUT}/tables/phase.nc",
    log:
        f"{OUT}/logs/aggregate.log",
    benchmark:
        f"{OUT}/benchmarks/aggregate.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "{params.py} -m microdomains aggregate {input.stats} --out {output.grid}"
        " --fits {output.fits} --phase {output.phase} > {log} 2>&1"
