# Default (quick) config: every figure at reduced size in a few minutes on 2 cores.
# The paper's grid is `--configfile config/paper.yaml`; the CI test config is config/test.yaml.
# Every key is described (with its default) in config/schema.yaml.
run: default
seed_base: 1
model:
  # Contact stiffness: calibration in benchmarks/calibrate_E.py (median central overlap ~5 % of w
  # at D = 150, P = 1, a_d = 4); the measured overlap is recorded beside the value.
  E: 1.0e+4
  sigma_g: 0.2
  sigma_theta: 0.01
  kappa: 1.0
integrator:
  name: euler
  dt: 1.0e-4
simulation:
  t_end: 10.0
  snapshot_every: 0.5
  checkpoint_minutes: 5.0
  threads: 1
analysis:
  tolerance: 0.05
  stationary_from: auto
  bins_per_decade: 10
  s_max: 1.0e+5
  radial_bins: 10
  bootstrap: {n: 200, block: auto}
  tolerance_sweep: [0.01, 0.02, 0.05, 0.1, 0.2]
figures:
  fig1:
    early: {cells: [[1, 5]], domain: [25]}
  fig2:
    snapshots: {cells: [[1, 2], [0.5, 2], [1.5, 5], [1, 5], [0.5, 5]], domain: [25]}
    tracking: {cells: [[1, 5]], domain: [25]}
    rods: {P: [1], a_d: [3, 4, 5], domain: [25]}
    pointiness: {P: [0, 0.5, 1, 1.5, 2], a_d: [3, 4, 5], domain: [25]}
  fig3:
    radial: {cells: [[1, 5]], domain: [25]}
    transient: {cells: [[1, 5]], domain: [25]}
    domains: {P: [1], a_d: [3, 5, 6], domain: [15, 25]}
  fig4:
    rods: {P: [1], a_d: [2, 3, 4, 5, 6, 7], domain: [25]}
  fig5:
    grid: {P: [0, 0.5, 1, 1.5, 2], a_d: [2, 3, 4, 5, 6, 7], domain: [25]}
  fig6: {}
  supp4:
    mosaic: {cells: [[1.5, 5], [2, 5]], domain: [25]}
  supp5:
    tolerance: {cells: [[1, 3], [1, 5], [0.5, 5]], domain: [25]}
  movies:
    snapshots: {cells: [[1, 2], [0.5, 2], [1.5, 5], [1, 5], [0.5, 5]], domain: [25]}
