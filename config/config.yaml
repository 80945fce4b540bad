# Default study (make demo): two points of the reduced-scale study (config/reduced.yaml, same
# 60 x 60 x 6 slit and rods), run shorter, that come out in two different states on 2 CPU cores
# in under 30 minutes: dilute rods (disordered) and dense rods (jammed cluster). Measured states,
# times and what the demo cannot resolve: config/README.md.
study: demo
grid:
  alpha: [3.25]
  phi: [0.1, 0.77]          # random placement at 0.1, lattice start at 0.77
  chi: [0.0]
seeds: [1]
scene:
  box: {cells: [60, 60, 6]}            # L = 6.2 l_S at alpha = 3.25, dz = 4R
  boundaries: {walls: true}            # no-slip walls (mirror ghosts)
  fluid: {rule: at, n0: 5, dt: 0.1, kT: 1.0}
  rods: {n_spheres: 10, radius: 1.5, B1: 0.11, beta: 0.0, confinement: constraint, trajectory_every: 250}
  # 5000 steps of start-up (3.8 swim times l_S/v0), then 20000 sampled (15 swim times, 80 snapshots)
  run: {equilibration: 5000, steps: 20000, checkpoint_every: 5000, compile: true, device: cpu, dtype: float32}
threads_per_run: 1
analysis: {start: 0, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
plots: {x: phi, y: alpha, run_figures: true}
resources:
  simulate: {threads: 1, mem_mb: 2000, runtime: 40, gpu: 0}
  analyse: {threads: 1, mem_mb: 2000, runtime: 10}
