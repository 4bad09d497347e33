# Default (quick) config: every figure at reduced size in a few minutes on 2 cores.
# The paper's grid is `--configfile config/paper.yaml`; the CI test config is config/test.yaml.
# Every key is described (with its default) in config/schema.yaml.
run: default
seed_base: 1
model:
  # Contact stiffness. Measured (benchmarks/calibrate_E.py, P = 1, a_d = 4, median central pair
  # overlap): E = 1e4 gives 5.9 % of w at D = 40, 13.5 % at D = 80, 35 % at D = 150 (the centre
  # pressure grows like R^2); those D >= 80 runs were Euler-unstable. MODEL.md's 5 % at D = 150 is
  # E = 1.8e5 (measured with rkc1: 5.1 % of w; the schema default, used by config/paper.yaml).
  # Reduced-size runs keep the same overlap fraction at their own scale
  # instead: E = 1e4 is 5 % at D ~ 40 (3 % at D = 25). Softer E is not an option:
  # benchmarks/results/stiffness.md (20 % overlap lowers <s> by ~8 sigma).
  E: 1.0e+4
  sigma_g: 0.2
  sigma_theta: 0.01
  kappa: 1.0
integrator:
  # rkc1 at dt = 1e-3: cheapest measured setting (benchmarks/results/work_precision.md); Euler at
  # dt = 1e-4 is wrong at P = 0.5 (<s> -44 %) and turns P = 0 agents by up to 0.38 rad per step.
  name: rkc1
  dt: 1.0e-3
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
master:
  # Fig. 6: steady states of the master equation for prescribed breakup rates beta(s).
  # The exponential rate is the corrected Eq. beta_exp (the printed series has s^2/2^n where
  # the stationarity condition needs s^2/2^(2n-1); see microdomains.master); it is positive
  # only for C >= 1.1789e-3 a^2, hence C = 2 at a = 30.
  grid: {s_min: 1.0, s_max: 1.0e+6, cells_per_doubling: 16, order: 3}
  tail_tol: 1.0e-3
  cases:
    exp_a3:   {beta: {kind: exponential, a: 3.0, C: 1.0}, lower: absorbing}
    exp_a10:  {beta: {kind: exponential, a: 10.0, C: 1.0}, lower: absorbing}
    exp_a30:  {beta: {kind: exponential, a: 30.0, C: 2.0}, lower: absorbing}
    pow_g2.5: {beta: {kind: powerlaw, gamma2: 2.5}}
    pow_g3:   {beta: {kind: powerlaw, gamma2: 3.0}}
    pow_g4:   {beta: {kind: powerlaw, gamma2: 4.0}}
    mixed:
      beta:
        kind: mixed
        blend: 0.5
        regimes:
          - {kind: exponential, a: 5.0, C: 1.0}
          - {kind: powerlaw, gamma2: 3.0, from: 30.0}
          - {kind: powerlaw, gamma2: 1.5, from: 1.0e+3}
          - {kind: cutoff, from: 3.0e+4, scale: 1.0e+4}
