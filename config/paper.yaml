# The paper's grid: `snakemake --configfile config/paper.yaml --profile profiles/slurm`.
# P in {0, 0.25, ..., 2}, a_d in {2, ..., 7}, D = 150; domain sweep D in {50, ..., 300} (Fig. 3).
run: paper
seed_base: 1
model:
  # MODEL.md calibration: median central overlap ~5 % of w at D = 150. Extrapolated from the
  # measured D = 40 runs (overlap ~ E^(-2/3) R^(4/3), benchmarks/results/calibrate_E.md); a
  # relaxed D = 150 run at this E is still to be measured (issue "speed against error").
  E: 1.4e+5
integrator:
  # provisional: rkc1 is the cheapest method measured at D = 40; at D = 150 no integrator has
  # been demonstrated yet (benchmarks/results/work_precision.md). Expect hours per cell.
  name: rkc1
  dt: 1.0e-3
simulation:
  t_end: 30.0
  snapshot_every: 0.5
  checkpoint_minutes: 5.0
  threads: 2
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
