# Paper 4 fig. 7: puller rods (chi = 1.0), alpha x phi state diagram; dz = 18 = 6R, harmonic midplane confinement, MD dt/3.
study: puller
grid:
  alpha: [1.75, 2.5, 3.25, 4.0, 4.75]
  phi: [0.1, 0.2, 0.4, 0.5, 0.6, 0.7, 0.77]
  chi: [1.0]
seeds: [1, 2]
scene:
  box: {cells: [300, 300, 18]}       # L = 300, dz = 18 (physics.md sec. 3)
  boundaries: {walls: true}
  fluid: {rule: extended, n0: 20, dt: 0.005, c: 0.01, probability: bounded, angular_momentum: true}
  rods: {n_spheres: 10, radius: 3.0, B1: 0.1, beta: 0.0, substeps: 3, confinement: harmonic,
         trajectory_every: 2500}     # snapshots every 2500 steps
  run: {steps: 10000000, device: cuda, dtype: float32, checkpoint_every: 100000, compile: true}   # fused kernels (3-6x faster)
threads_per_run: 1
analysis: {start: 400, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
resources:
  simulate: {threads: 1, mem_mb: 16000, runtime: 2880, gpu: 1, gpu_model: ""}
  analyse: {threads: 1, mem_mb: 8000, runtime: 120}
plots: {x: phi, y: alpha, run_figures: true}
