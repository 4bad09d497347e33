# The paper's grid: `snakemake --configfile config/paper.yaml --profile profiles/slurm`.
# P in {0, 0.25, ..., 2}, a_d in {2, ..., 7}, D = 150; domain sweep D in {50, ..., 300} (Fig. 3).
run: paper
seed_base: 1
model:
  # MODEL.md calibration: median central overlap ~5 % of w at D = 150. Measured
  # (benchmarks/calibrate_E.py --domain 150 --E 1.8e5 --integrator rkc1 --dt 1e-3, P = 1,
  # a_d = 4, full colony from one founder, stationary window t in [10.37, 10.87]): median
  # central pair overlap 0.0509 w (seed 1) and 0.0513 w (seed 2), ~15 600 contacts each
  # (benchmarks/results/calibrate_E.md). Predicted beforehand from D = 40 by overlap ~ (p/E)^(2/3)
  # with the centre pressure p ~ R^2.
  E: 1.8e+5
integrator:
  # rkc1 at dt = 1e-3 (damping eps = 1, step guards 0.5 rad / 0.4 w: integrators.py): at
  # D = 150 its windows agree with the dt -> 0 fit of all rkc1 windows (err <s> = -0.002 +-
  # 0.011; benchmarks/results/work_precision_d150.md), 67-97 s per time unit on 2 threads,
  # 7.1-9.1x below explicit Euler at its stability limit (five cost runs); twice the step
  # (2e-3) is biased there (<s> -0.024 +- 0.011). Whether its error is below a fifth of a
  # paper cell's uncertainty at D = 150 is the `work_precision` study below. A t = 30 cell took 35.6 min on 2 threads
  # at 936a971 and 29.1 min at ea84334 (benchmarks/results/paper_cell.md).
  name: rkc1
  dt: 1.0e-3
simulation:
  t_end: 30.0
  snapshot_every: 0.5
  checkpoint_minutes: 5.0
  # one thread per cell: the grid has hundreds of independent cells, and two cells at once on
  # two cores gave 2.01-2.03x the throughput of one, against 1.86-1.89x for one cell on two
  # threads (throughput.py at 428b433); 1.95-2.05x against 2.00-2.01x at 5656a31 on another
  # host (benchmarks/results/throughput.md). To rerun a single cell faster, set 2 here.
  threads: 1
figures:
  fig1:
    early: {cells: [[1, 5]], domain: [150]}
  fig2:
    snapshots: {cells: [[1, 2], [0.5, 2], [1.5, 5], [1, 5], [0.5, 5]], domain: [150]}
    tracking: {cells: [[1, 5]], domain: [150]}
    rods: {P: [1], a_d: [3, 4, 5], domain: [150], replicates: 3}
    pointiness: {P: [0, 0.25, 0.5, 0.75, 1, 1.25, 1.5, 1.75, 2], a_d: [3, 4, 5], domain: [150], replicates: 3}
  fig3:
    radial: {cells: [[1, 5]], domain: [150], replicates: 3}
    transient: {cells: [[1, 5]], domain: [150], replicates: 3}
    domains: {P: [1], a_d: [2, 3, 4, 5, 6, 7], domain: [50, 100, 150, 200, 300], replicates: 3}
  fig4:
    rods: {P: [1], a_d: [2, 3, 4, 5, 6, 7], domain: [150], replicates: 3}
  fig5:
    grid: {P: [0, 0.25, 0.5, 0.75, 1, 1.25, 1.5, 1.75, 2], a_d: [2, 3, 4, 5, 6, 7], domain: [150], replicates: 3}
  fig6: {}
  supp4:
    mosaic: {cells: [[1.5, 5], [2, 5]], domain: [150]}
  supp5:
    tolerance: {cells: [[1, 3], [1, 5], [0.5, 5]], domain: [150], replicates: 3}
  movies:
    snapshots: {cells: [[1, 2], [0.5, 2], [1.5, 5], [1, 5], [0.5, 5]], domain: [150]}
work_precision:
  # Issue 9's criterion at the paper's size, |err| < se_cell / 5, as 3200 independent jobs
  # for the cluster (rules/workprecision.smk; report: results/paper/work_precision/report.md).
  # The 8 windows per setting of benchmarks/work_precision_d150.py (this machine) give the
  # default err <s> = -0.002 +- 0.011 against the bound 0.0033 below. Synthetic studies with
  # that window noise (sigma_w = 0.023) and no bias: 400 windows per setting give the default
  # se 0.0016 (2 se ~ the bound: undecided), 800 give ~0.0011 (decided unless |bias| > 0.001).
  # The report prints the windows still needed at its own estimate. Cost: a window is ~2.5
  # min (default) to ~8 min (dt = 1e-4) on one thread; ~220 core-hours in all. To decide the
  # cheaper "rkc1 dt=0.001 guards 0.5/0.4 damping 1 safety 1.05" (10.1x below Euler in cost
  # run 5) as well, add it here (+800 windows).
  P: 1
  a_d: 4
  domain: 150
  scenes: 2
  noise: 400
  settings: ["rkc1 dt=0.001 guards 0.5/0.4 damping 1", "rkc1 dt=0.001", "rkc1 dt=0.0003",
             "rkc1 dt=0.0001"]
  discard: 0.1
  window: 0.6
  every: 0.1
  # a paper cell's se (benchmarks/results/paper_cell.md: bootstrap over one t = 30 cell /
  # sqrt(3 replicates)) times the factor by which the scatter between whole-cell replicates
  # exceeds the bootstrap (1.34 for <s>, 1.43 for <s>_A over 96 D = 40 cells:
  # benchmarks/results/replicates.md)
  se_cell: {mean: 0.0163, amean: 0.206}
  threads: 1
  scene_threads: 2
