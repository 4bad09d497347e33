$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Run configuration of the microdomains workflow. Every key has a description and a default;
  unknown keys are errors (typos are caught). Validated once in rules/common.smk by
  microdomains.workflow.validate_config, which names the key, the value and the allowed range.
type: object
additionalProperties: false
definitions:
  pointiness: {type: number, minimum: 0, maximum: 2, description: "pointiness P in [0, 2]"}
  aspect: {type: number, minimum: 2, description: "division aspect ratio a_d >= 2"}
  domain: {type: number, exclusiveMinimum: 0, description: "disk diameter D > 0"}
  selection:
    type: object
    additionalProperties: false
    description: >
      A set of simulated cells a figure needs: the product P x a_d x domain, or explicit
      [P, a_d] pairs in `cells` (times `domain`), each with `replicates` seeds.
    properties:
      P: {type: array, items: {$ref: "#/definitions/pointiness"}, minItems: 1, default: [1], description: "pointiness values"}
      a_d: {type: array, items: {$ref: "#/definitions/aspect"}, minItems: 1, default: [4], description: "division aspect ratios"}
      domain: {type: array, items: {$ref: "#/definitions/domain"}, minItems: 1, default: [150], description: "domain diameters"}
      cells:
        type: array
        description: "explicit (P, a_d) pairs; replaces the P x a_d product when given"
        items:
          type: array
          minItems: 2
          maxItems: 2
          prefixItems: [{$ref: "#/definitions/pointiness"}, {$ref: "#/definitions/aspect"}]
      replicates: {type: integer, minimum: 1, default: 1, description: "independent seeds per cell"}
      t_end: {type: number, minimum: 0, description: "simulated time this selection needs (default: simulation.t_end)"}
properties:
  run:
    type: string
    pattern: "^[A-Za-z0-9_-]+$"
    default: default
    description: "name of the run: outputs go to results/<run>/"
  seed_base:
    type: integer
    minimum: 0
    default: 1
    description: "base seed; each cell's seed is derived from it and the cell (recorded in every file)"
  model:
    type: object
    additionalProperties: false
    default: {}
    description: "physics of shared/MODEL.md"
    properties:
      E: {type: number, exclusiveMinimum: 0, default: 1.8e+5, description: "contact stiffness (force = E sqrt(w) delta^1.5); default calibrated to a median central overlap of 5 % of w at D = 150 (measured 5.1 %, benchmarks/results/calibrate_E.md)"}
      sigma_g: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.2, description: "growth rates uniform in [1 - sigma_g, 1 + sigma_g]"}
      sigma_theta: {type: number, minimum: 0, default: 0.01, description: "daughter orientation noise (rad)"}
      kappa: {type: number, exclusiveMinimum: 0, default: 1.0, description: "friction anisotropy zeta_perp / zeta_par"}
      contact: {type: string, enum: [manifold, single_point], default: manifold, description: "manifold = force at every point of the two-point contact manifold (MODEL.md); single_point = the deepest point only (a control, issue 9)"}
  integrator:
    type: object
    additionalProperties: false
    default: {}
    description: "time integrator (see microdomains.sim.integrators) and its step or tolerances"
    properties:
      name: {type: string, enum: [euler, heun, adaptive, rkc1, rkc2], default: rkc1, description: "integrator name (microdomains.sim.integrators); default chosen by benchmarks/work_precision_d150.py"}
      dt: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "fixed step (euler, heun, rkc1, rkc2; Euler is stable only below 2 / lambda_max, ~5e-6 at the default E and D = 150); initial trial step (adaptive); growth times"}
      max_displacement: {type: number, exclusiveMinimum: 0, default: 0.01, description: "adaptive: hard cap of the displacement per accepted step (units of w)"}
      max_rotation: {type: number, exclusiveMinimum: 0, default: 0.01, description: "adaptive: hard cap of the rotation per accepted step (rad)"}
      rtol: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "adaptive: local error tolerance per step (units of w for positions, rad for angles)"}
      dt_max: {type: number, exclusiveMinimum: 0, default: 1.0e-2, description: "largest step an adaptive method may take"}
  simulation:
    type: object
    additionalProperties: false
    default: {}
    description: "run control"
    properties:
      t_end: {type: number, minimum: 0, default: 20.0, description: "simulated time per cell unless a selection asks for more"}
      snapshot_every: {type: number, exclusiveMinimum: 0, default: 0.5, description: "snapshot interval"}
      checkpoint_minutes: {type: number, exclusiveMinimum: 0, default: 5.0, description: "wall-clock minutes between checkpoints"}
      threads: {type: integer, minimum: 1, default: 2, description: "threads per simulation job"}
  analysis:
    type: object
    additionalProperties: false
    default: {}
    description: "cluster analysis (microdomains.analysis)"
    properties:
      tolerance: {type: number, exclusiveMinimum: 0, maximum: 1.5707963267948966, default: 0.05, description: "orientation tolerance (rad) for a cluster edge"}
      stationary_from:
        default: auto
        description: "start of the stationary window: 'auto' (from N(t)) or a time >= 0"
        oneOf: [{type: string, enum: [auto]}, {type: number, minimum: 0}]
      bins_per_decade: {type: integer, minimum: 1, default: 10, description: "log bins of cluster size per decade"}
      s_max: {type: number, exclusiveMinimum: 1, default: 1.0e+5, description: "largest binned cluster size (newborn areas)"}
      radial_bins: {type: integer, minimum: 1, default: 10, description: "bins of relative radius r/R"}
      bootstrap:
        type: object
        additionalProperties: false
        default: {}
        description: "block bootstrap over frames"
        properties:
          n: {type: integer, minimum: 1, default: 200, description: "bootstrap resamples"}
          block: {default: auto, description: "block length in frames or 'auto'", oneOf: [{type: string, enum: [auto]}, {type: integer, minimum: 1}]}
      tolerance_sweep:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 1.5707963267948966}
        default: [0.01, 0.02, 0.05, 0.1, 0.2]
        description: "tolerances of Supp. Fig. 5"
  master:
    type: object
    additionalProperties: false
    description: "master-equation steady states of Fig. 6 (microdomains.master.solve_cases)"
    default: {}
    properties:
      grid:
        type: object
        additionalProperties: false
        description: "log grid in x = ln s shared by all cases"
        default: {}
        properties:
          s_min: {type: number, exclusiveMinimum: 0, default: 1.0, description: "smallest size (one newborn cell); nothing grows in from below"}
          s_max: {type: number, exclusiveMinimum: 0, default: 1.0e+6, description: "largest size (>= 4 s_min; rounded up to a whole cell)"}
          cells_per_doubling: {type: integer, minimum: 1, default: 16, description: "cells per doubling m (the 2s source is an exact shift by m cells)"}
          order: {type: integer, enum: [1, 3, 5], default: 3, description: "Radau IIA order (1, 2 or 3 stages)"}
      tail_tol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
        description: "largest admissible rate B(s_max)/mass at which mass reaches s_max; above it the case fails as not normalisable"
      cases:
        type: object
        description: "case name -> {beta, lower, upper}; when absent, the seven Fig. 6 cases of microdomains.master.DEFAULT_CONFIG"
        additionalProperties:
          type: object
          additionalProperties: false
          required: [beta]
          properties:
            lower: {type: string, enum: [closed, absorbing], default: closed, description: "closed: no breakup below 2 s_min; absorbing: fragments below s_min are lost (leak)"}
            upper: {type: string, enum: [break, outflow], default: break, description: "break: clusters reaching s_max split into halves; outflow: they leave (leak)"}
            beta:
              type: object
              additionalProperties: false
              description: "breakup rate beta(s)"
              required: [kind]
              properties:
                kind: {type: string, enum: [exponential, powerlaw, constant, mixed], description: "closed form (corrected Eq. beta_exp), Eq. beta_powerlaw, a constant, or the mixed Fig. 6C rate"}
                a: {type: number, exclusiveMinimum: 0, description: "exponential: decay length of p ~ exp(-s/a); no default"}
                C: {type: number, description: "exponential: free constant (default 1), must be >= 1.1789e-3 a^2"}
                gamma2: {type: number, description: "powerlaw: expected p ~ s^-gamma2; no default"}
                rate: {type: number, exclusiveMinimum: 0, description: "constant: the rate; no default"}
                blend: {type: number, exclusiveMinimum: 0, description: "mixed: width of each transition in doublings (default 0.5)"}
                regimes:
                  type: array
                  minItems: 1
                  description: "mixed: regimes in increasing size; every one but the first has 'from'"
                  items:
                    type: object
                    additionalProperties: false
                    required: [kind]
                    properties:
                      kind: {type: string, enum: [exponential, powerlaw, constant, cutoff], description: "regime type; cutoff must come last"}
                      from: {type: number, exclusiveMinimum: 0, description: "size where this regime takes over (not allowed on the first); no default"}
                      a: {type: number, exclusiveMinimum: 0, description: "exponential regime: decay length"}
                      C: {type: number, description: "exponential regime: free constant (default 1)"}
                      gamma2: {type: number, description: "powerlaw regime: expected exponent"}
                      rate: {type: number, exclusiveMinimum: 0, description: "constant regime: rate"}
                      scale: {type: number, exclusiveMinimum: 0, description: "cutoff: ln beta grows by (s - from)/scale"}
  figures:
    type: object
    default: {}
    description: "figure name -> {selection name -> selection}: the cells each figure needs"
    additionalProperties:
      type: object
      additionalProperties: {$ref: "#/definitions/selection"}
  work_precision:
    type: object
    additionalProperties: false
    description: >
      The work-precision study of the integrators at fixed scenes (issue 9;
      microdomains.workprecision): `scenes` full disks grown from one founder, then one window
      job per (scene, setting, noise replicate), and a report of the dt -> 0 fit and the
      criterion |err| < se_cell / 5 (results/<run>/work_precision/report.md). Absent: not run.
    properties:
      P: {type: number, minimum: 0, maximum: 2, default: 1, description: "pointiness of the scenes"}
      a_d: {type: number, minimum: 2, default: 4, description: "division aspect ratio of the scenes"}
      domain: {type: number, exclusiveMinimum: 0, default: 150, description: "disk diameter of the scenes"}
      E: {type: number, exclusiveMinimum: 0, description: "contact stiffness of the scenes and windows (default: model.E)"}
      scenes: {type: integer, minimum: 1, default: 2, description: "scenes, with seeds 1 .. scenes"}
      noise: {type: integer, minimum: 1, default: 4, description: "windows per scene and setting, each with its own division noise (offsets 1000, 1001, ...)"}
      settings:
        type: array
        minItems: 2
        items: {type: string}
        default: ["rkc1 dt=0.001 guards 0.5/0.4 damping 1", "rkc1 dt=0.001", "rkc1 dt=0.0003", "rkc1 dt=0.0001"]
        description: "labels of microdomains.workprecision.SETTINGS / REFERENCE; two or more steps without 'guards'/'gershgorin' make the dt -> 0 fit"
      discard: {type: number, minimum: 0, default: 0.1, description: "time units run before a window measures"}
      window: {type: number, exclusiveMinimum: 0, default: 0.6, description: "time units a window measures"}
      every: {type: number, exclusiveMinimum: 0, default: 0.1, description: "snapshot interval within a window"}
      se_cell:
        type: object
        additionalProperties: false
        description: "a paper cell's standard error per observable for the bound se_cell / 5 (default: the window-noise estimate, the stricter one)"
        properties:
          mean: {type: number, exclusiveMinimum: 0, description: "<s>"}
          amean: {type: number, exclusiveMinimum: 0, description: "<s>_A"}
          a10: {type: number, exclusiveMinimum: 0, description: "A10"}
      threads: {type: integer, minimum: 1, default: 1, description: "threads per window job"}
      scene_threads: {type: integer, minimum: 1, default: 2, description: "threads per scene job"}
