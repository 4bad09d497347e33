# Stage 3: the master equation of paper Sec. "A master equation for microdomains" (Fig. 6).
# Independent of the simulations.


rule master:
    input:
        code=MASTER_CODE,
    output:
        f"{OUT}/master/master.nc",
    log:
        f"{OUT}/logs/master.log",
    benchmark:
        f"{OUT}/benchmarks/master.tsv"
    params:
        py=PY,
        cfg=RESOLVED,
        master=json.dumps(CONFIG["master"], sort_keys=True),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "{params.py} -m microdomains master --config {params.cfg} --out {output} > {log} 2>&1"
