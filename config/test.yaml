# CI test config: the whole DAG in seconds per job (tiny domains, short times).
run: test
seed_base: 7
integrator:
  name: rkc1
  dt: 1.0e-3
simulation:
  t_end: 5.0
  snapshot_every: 0.5
  threads: 1
analysis:
  bootstrap: {n: 20, block: auto}
  tolerance_sweep: [0.02, 0.05, 0.1]
figures:
  fig1:
    early: {cells: [[1, 4]], domain: [10]}
  fig2:
    snapshots: {cells: [[1, 4], [0.5, 4]], domain: [10]}
    tracking: {cells: [[1, 4]], domain: [10]}
    rods: {P: [1], a_d: [4], domain: [10]}
    pointiness: {P: [0.5, 1], a_d: [4], domain: [10]}
  fig3:
    radial: {cells: [[1, 4]], domain: [10]}
    transient: {cells: [[1, 4]], domain: [10]}
    domains: {P: [1], a_d: [4], domain: [8, 10]}
  fig4:
    rods: {P: [1], a_d: [4], domain: [10]}
  fig5:
    grid: {P: [0.5, 1], a_d: [4], domain: [10]}
  fig6: {}
  supp4:
    mosaic: {cells: [[0.5, 4]], domain: [10]}
  supp5:
    tolerance: {cells: [[1, 4]], domain: [10]}
  movies:
    snapshots: {cells: [[1, 4]], domain: [10]}
work_precision:
  # the study's jobs at toy size: one D = 10 scene, windows of 0.3 time units
  domain: 10
  scenes: 1
  noise: 2
  settings: ["rkc1 dt=0.001 guards 0.5/0.4 damping 1", "rkc1 dt=0.001", "rkc1 dt=0.0003"]
  discard: 0.1
  window: 0.3
  every: 0.1
  scene_threads: 1
