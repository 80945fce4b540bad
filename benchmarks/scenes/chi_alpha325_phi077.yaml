# The chi study's largest scene (config/chi_reduced.yaml at alpha 3.25, phi 0.77, chi -1):
# 100 x 100 x 9 slit (dz = 6R), MPCD-AT+a n0 = 5, 284 rods of R = 1.5 (issue: rods' cost)
box: {cells: [100, 100, 9]}
boundaries: {walls: {enabled: true, ghosts: thermal}}
fluid: {rule: at_a, n0: 5.0, dt: 0.1, kT: 1.0, angular_momentum: true}
rods: {enabled: true, phi: 0.77, radius: 1.5, aspect_ratio: 3.25, n_spheres: 10, chi: -1.0, B1: 0.11,
       beta: 0.0, confinement: constraint, trajectory_every: 250}
run: {steps: 100, equilibration: 0, checkpoint_every: 0, compile: true, device: cpu, dtype: float32}
