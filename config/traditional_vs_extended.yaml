# Paper II sec. IV: traditional MPCD-AT+a (n0 = 10, dt = 0.02) against the extended rule (n0 = 20,
# dt = 0.005) at (alpha 4, phi 0.6) and (alpha 2.5, phi 0.4); the grid is a union of two blocks.
# The density field (observables.fields) gives the fluid-density variation (60-140 % vs +-6 %).
study: traditional_vs_extended
grid:
  - {variant: [at-a, extended], alpha: [4.0], phi: [0.6], chi: [0.0]}
  - {variant: [at-a, extended], alpha: [2.5], phi: [0.4], chi: [0.0]}
seeds: [1, 2]
variants:
  at-a: {fluid: {rule: at_a, n0: 10, dt: 0.02, angular_momentum: true}}
  extended: {fluid: {rule: extended, n0: 20, dt: 0.005, c: 0.01, probability: bounded, angular_momentum: true}}
scene:
  box: {cells: [300, 300, 18]}       # L = 300, dz = 18 (physics.md sec. 3)
  boundaries: {walls: true}
  fluid: {kT: 1.0}                  # rule, n0, dt per variant
  rods: {n_spheres: 10, radius: 3.0, B1: 0.1, beta: 0.0, substeps: 10, confinement: constraint,
         trajectory_every: 2500}     # snapshots every 2500 steps
  observables: {every: 2500, fields: true}
  run: {steps: 10000000, device: cuda, dtype: float32, checkpoint_every: 100000, compile: true}   # fused kernels (3-6x faster)
threads_per_run: 1
analysis: {start: 400, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
resources:
  simulate: {threads: 1, mem_mb: 16000, runtime: 2880, gpu: 1, gpu_model: ""}
  analyse: {threads: 1, mem_mb: 8000, runtime: 120}
plots: {x: phi, y: alpha, run_figures: true}
