# Reduced-scale pusher/puller study: paper IV's states (Soft Matter 18, 6179; thesis
# L9646-L10420) in the papers' dimensionless groups where a 2-core CPU allows. Design, the groups
# against the papers' and the results: docs/chi_study.md. Each point's box and run length follow
# from its rod length (mpcd choose, `targets`): L = 10.3 l_S, dz = 6R, 60 swim times sampled.
# Run: snakemake --configfile config/chi_reduced.yaml --workflow-profile workflow/profiles/default
# (resumable: an interrupted run continues from its last checkpoint, losing at most 5000 steps).
study: chi_reduced
grid:     # most diagnostic first; a block's `seeds` replaces the study's
  # pushers dense at alpha 1.75 (turbulence, paper IV sec. 3.3), in the smallest box that resolves it
  - {alpha: [1.75], phi: [0.6, 0.77], chi: [-1.0], seeds: [1, 2]}
  # its dilute reference (the classifier measures a big cluster's mobility against the free rods
  # of the same alpha, chi and rule, docs/states.md)
  - {alpha: [1.75], phi: [0.2], chi: [-1.0]}
  # the turbulent state of paper IV fig. 4 (alpha 3.25, phi 0.6, chi -1)
  - {alpha: [3.25], phi: [0.6], chi: [-1.0], seeds: [1, 2]}
  # the neutral study's disagreement (dynamic cluster against single swarm) in a 10 l_S box
  - {alpha: [3.25], phi: [0.6], chi: [0.0]}
  # the chi-phi plane at alpha 3.25 (paper IV fig. 9a), where a state changes with chi
  - {alpha: [3.25], phi: [0.2], chi: [-1.0, 0.0, 0.25, 1.0]}   # also the references of chi -1, 0, +1
  - {alpha: [3.25], phi: [0.4], chi: [-1.0, -0.5, -0.25]}
  - {alpha: [3.25], phi: [0.77], chi: [-1.0, 1.0]}
  # pullers at alpha 2.5 (paper IV fig. 7): swarming when dilute, dynamic cluster when dense
  - {alpha: [2.5], phi: [0.2, 0.77], chi: [1.0]}
seeds: [1]
targets:
  compressibility: 1          # an ideal-gas fluid (MPCD-AT's n0 and dt; the rule is set in `scene`)
  radius: 1.5
  box_rod_lengths: 10.3       # E(k)'s maximum near 0.2 k_c is a wavelength of 5 l_S
  slit_radii: 6               # the papers' dz = 6R: the force dipole dominates the near field
  swim_times: 60
  equilibration_swim_times: 15
scene:
  boundaries: {walls: {enabled: true, ghosts: thermal}}   # the papers' zero-mean wall ghosts, as the neutral study
  fluid: {rule: at_a, angular_momentum: true, kT: 1.0}   # MPCD-AT+a: the rule check (docs/chi_study.md)
  rods: {n_spheres: 10, B1: 0.11, beta: 0.0, confinement: constraint, trajectory_every: 250}
  run: {checkpoint_every: 5000, compile: true, device: cpu, dtype: float32}
threads_per_run: 1
analysis: {start: 0, blocks: 5, bin_width: 1.0, cluster_cutoff_diameters: 1.02}
plots: {x: phi, y: chi, run_figures: true}
resources:
  simulate: {threads: 1, mem_mb: 3000, runtime: 600, gpu: 0}
  analyse: {threads: 1, mem_mb: 3000, runtime: 60}
