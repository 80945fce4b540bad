# Default study (make demo): a small but real neutral-rod alpha x phi grid that runs end to end
# on 2 CPU cores in under 30 minutes. What it can and cannot resolve: config/README.md.
study: demo
grid:
  alpha: [2.5, 4.0]
  phi: [0.1, 0.3, 0.6]      # random placement below 0.6, lattice at 0.6
  chi: [0.0]
seeds: [1, 2]
scene:
  box: {cells: [40, 40, 6]}          # L = 40, slit height dz = 6 = 4R
  boundaries: {walls: true}
  fluid: {rule: at, n0: 5, dt: 0.1, kT: 1.0}
  rods: {n_spheres: 10, radius: 1.5, B1: 0.1, beta: 0.0, confinement: constraint,
         trajectory_every: 50}
  run: {steps: 1200, device: cpu, dtype: float32}
threads_per_run: 1
analysis: {start: 4, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
plots: {x: phi, y: alpha, run_figures: true}
resources:
  simulate: {threads: 1, mem_mb: 1000, runtime: 20, gpu: 0}
  analyse: {threads: 1, mem_mb: 1000, runtime: 10}
