box:
  cells:
  - 100
  - 100
  - 9
boundaries:
  walls:
    enabled: true
    ghosts: thermal
fluid:
  rule: at_a
  n0: 5.0
  dt: 0.1
  angular_momentum: true
  kT: 1.0
rods:
  enabled: true
  phi: 0.2
  radius: 1.5
  aspect_ratio: 3.25
  n_spheres: 10
  chi: 0.0
  B1: 0.11
  confinement: constraint
  trajectory_every: 250
  beta: 0.0
run:
  steps: 79055
  equilibration: 19764
  checkpoint_every: 5000
  compile: true
  device: cpu
  dtype: float32
  seed: 1
