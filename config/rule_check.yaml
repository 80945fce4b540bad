# MPCD-AT against MPCD-AT+a at one neutral point of the reduced study (alpha 3.25, phi 0.4),
# otherwise the settings of config/reduced.yaml: the chi study's choice of the fluid rule
# (docs/chi_study.md). The AT run of seed 1 is config/reduced.yaml's own run of this point.
study: rule_check
grid:
  - {variant: [at, at-a], alpha: [3.25], phi: [0.4]}
seeds: [1, 2]
variants:
  at: {fluid: {rule: at}}
  at-a: {fluid: {rule: at_a, angular_momentum: true}}
scene:
  box: {cells: [60, 60, 6]}
  boundaries: {walls: {enabled: true, ghosts: thermal}}
  fluid: {rule: at, n0: 5, dt: 0.1, kT: 1.0}
  rods: {n_spheres: 10, radius: 1.5, B1: 0.11, beta: 0.0, confinement: constraint, trajectory_every: 250}
  run: {equilibration: 15000, steps: 60000, checkpoint_every: 5000, compile: true, device: cpu, dtype: float32}
threads_per_run: 1
analysis: {start: 0, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
plots: {x: phi, y: alpha, run_figures: true}
resources:
  simulate: {threads: 1, mem_mb: 2000, runtime: 300, gpu: 0}
  analyse: {threads: 1, mem_mb: 2000, runtime: 30}
