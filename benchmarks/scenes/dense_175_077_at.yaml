box:
  cells:
  - 60
  - 60
  - 6
boundaries:
  walls:
    enabled: true
    ghosts: thermal
fluid:
  rule: at
  n0: 5
  dt: 0.1
  kT: 1.0
rods:
  n_spheres: 10
  radius: 1.5
  B1: 0.11
  beta: 0.0
  confinement: constraint
  trajectory_every: 250
  placement: random
  enabled: true
  aspect_ratio: 1.75
  phi: 0.77
  chi: 0.0
run:
  steps: 40
  equilibration: 0
  compile: false
  device: cpu
  dtype: float32
