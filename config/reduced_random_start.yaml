# alpha = 1.75, phi = 0.77 of config/reduced.yaml (neutral rods) from a random start instead of the
# lattice: random sequential placement at phi = 0.35 in an enlarged box, compressed to the box
# (engine.rods.placement). Is the jam of docs/reduced_study.md the lattice start or the physics?
# Run: snakemake --configfile config/reduced_random_start.yaml --workflow-profile workflow/profiles/default
study: reduced_random_start
grid:
  - {alpha: [1.75], phi: [0.77]}    # the disputed point of docs/reduced_study.md, from a random start
seeds: [1]
scene:
  box: {cells: [60, 60, 6]}            # L = 6.2 l_S at alpha = 3.25 (11.4 at 1.75); dz = 4R
  # the papers' zero-mean wall ghosts: the runs of docs/reduced_study.md were made with them,
  # before the no-slip mirror ghosts became the default (docs/validation.md, slip 0.17 a0)
  boundaries: {walls: {enabled: true, ghosts: thermal}}
  fluid: {rule: at, n0: 5, dt: 0.1, kT: 1.0}
  rods: {n_spheres: 10, radius: 1.5, B1: 0.11, beta: 0.0, confinement: constraint, trajectory_every: 250, placement: random}
  # 15000 steps of start-up (>= 14 swim times l_S/v at alpha = 3.25), then 60000 sampled
  # (>= 50 swim times at the rods' measured speed; docs/reduced_study.md)
  run: {equilibration: 15000, steps: 60000, checkpoint_every: 5000, compile: true, device: cpu, dtype: float32}
threads_per_run: 1
analysis: {start: 0, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
plots: {x: phi, y: alpha, run_figures: true}
resources:
  simulate: {threads: 1, mem_mb: 2000, runtime: 300, gpu: 0}
  analyse: {threads: 1, mem_mb: 2000, runtime: 30}
