# Stage 5 (only with a `work_precision` section in the config): the work-precision study of
# the integrators (issue 9) as independent jobs: scenes grown from one founder, one window
# per (scene, setting, division-noise replicate), and the report of the dt -> 0 fit and the
# criterion. On a cluster: snakemake --profile profiles/slurm --configfile config/paper.yaml.


rule wp_scene:
    input:
        code=WP_CODE,
    output:
        f"{WP_DIR}/scenes/seed{{seed}}.npz",
    log:
        f"{WP_DIR}/logs/scene_seed{{seed}}.log",
    benchmark:
        f"{WP_DIR}/benchmarks/scene_seed{{seed}}.tsv"
    params:
        py=PY,
        wp=WP_SCENE,
    threads: WP["scene_threads"] if WP else 1
    resources:
        mem_mb=wp_mem_mb,
        runtime=wp_scene_runtime,
    shell:
        "{params.py} -m microdomains workprecision scene --P {params.wp[P]}"
        " --a-d {params.wp[a_d]} --domain {params.wp[domain]} --E {params.wp[E]}"
        " --seed {wildcards.seed} --threads {threads}"
        " --out {output} --quiet > {log} 2>&1"


rule wp_window:
    input:
        scene=f"{WP_DIR}/scenes/seed{{seed}}.npz",
        code=WP_CODE,
    output:
        f"{WP_DIR}/windows/{{setting}}/seed{{seed}}_rng{{rng}}.json",
    log:
        f"{WP_DIR}/logs/{{setting}}_seed{{seed}}_rng{{rng}}.log",
    params:
        py=PY,
        label=lambda wc: wp_label(wc.setting),
        wp=WP_WINDOW,
    threads: WP["threads"] if WP else 1
    resources:
        mem_mb=wp_mem_mb,
        runtime=wp_window_runtime,
    shell:
        "{params.py} -m microdomains workprecision window --scene {input.scene}"
        " --setting '{params.label}' --rng {wildcards.rng} --discard {params.wp[discard]}"
        " --length {params.wp[window]} --every {params.wp[every]} --threads {threads}"
        " --out {output} --quiet > {log} 2>&1"


rule wp_report:
    input:
        windows=wp_window_files(),
        code=code("criterion.py", "workprecision.py", "cli/workprecision.py"),
    output:
        json=f"{WP_DIR}/report.json",
        md=f"{WP_DIR}/report.md",
    log:
        f"{WP_DIR}/logs/report.log",
    params:
        py=PY,
        wp=WP_WINDOW,
        se_cell=WP_SE_CELL,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "{params.py} -m microdomains workprecision report {input.windows}"
        " --length {params.wp[window]} {params.se_cell} --out-json {output.json}"
        " --out-md {output.md} > {log} 2>&1"


rule wp_figure:
    input:
        json=f"{WP_DIR}/report.json",
        code=FIGURE_CODE,
    output:
        pdf=report(
            f"{OUT}/figures/wp_criterion.pdf",
            caption="../report/wp_criterion.rst",
            category="Benchmarks",
            labels={"figure": "wp_criterion"},
        ),
        png=f"{OUT}/figures/wp_criterion.png",
    log:
        f"{OUT}/logs/figure_wp_criterion.log",
    params:
        py=PY,
        cfg=RESOLVED,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "{params.py} -m microdomains figures wp_criterion --config {params.cfg}"
        " --input {input.json} --out {output.pdf} > {log} 2>&1"
