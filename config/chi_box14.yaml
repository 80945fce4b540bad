# The chi study's dense alpha 1.75 pushers in a 14 l_S box (config/chi_reduced.yaml has 10.3 l_S).
# Their first run (10.3 l_S) put C_v's first zero at 3.1 l_S; turbulence by the thesis' criterion
# (C_v +, -, + beyond twice its first zero, L9886-L9978) then needs C_v out to > 6.3 l_S, and a box
# measures it only to L/2. Same scene and rule as chi_reduced (docs/chi_study.md), box 14 l_S.
# Run: snakemake --configfile config/chi_box14.yaml --workflow-profile workflow/profiles/default
study: chi_box14
grid:
  - {alpha: [1.75], phi: [0.6, 0.77], chi: [-1.0]}
seeds: [1]
targets:
  compressibility: 1          # an ideal-gas fluid (MPCD-AT's n0 and dt; the rule is set in `scene`)
  radius: 1.5
  box_rod_lengths: 14         # C_v measured out to 7 l_S (twice its first zero at 3.1 l_S)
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
