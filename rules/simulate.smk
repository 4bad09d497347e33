# Stage 1: one simulation job per configured cell -> trajectory netCDF.
# A rerun of an interrupted job resumes from its checkpoint (<traj>.ckpt).


rule simulate:
    input:
        code=SIM_CODE,
    output:
        traj=f"{CELL_DIR}/traj.nc",
    log:
        f"{CELL_DIR}/simulate.log",
    benchmark:
        f"{CELL_DIR}/simulate.benchmark.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
        cell=sim_params,
        physics=SIM_PHYSICS,
    threads: CONFIG["simulation"]["threads"]
    resources:
        mem_mb=cell_mem_mb,
        runtime=sim_runtime,
    shell:
        "{params.py} -m microdomains simulate --config {params.cfg} --P {wildcards.P}"
        " --a-d {wildcards.a_d} --domain {wildcards.domain} --seed {params.cell[seed]}"
        " --t-end {params.cell[t_end]} --threads {threads} --out {output.traj} --quiet"
        " > {log} 2>&1"
