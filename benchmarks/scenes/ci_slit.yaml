# The denser grid point of config/ci.yaml as a scene: 32 x 32 x 6 slit, MPCD-AT n0 = 3,
# rods R = 1.5, alpha = 2.5 at phi = 0.4 in the midplane (constraint); MD substeps from the
# engine's rule (14 at these settings).
box: {cells: [32, 32, 6]}
boundaries: {walls: true}
fluid: {rule: at, n0: 3, dt: 0.1}
rods: {enabled: true, phi: 0.4, radius: 1.5, aspect_ratio: 2.5, B1: 0.1, confinement: constraint}
run: {seed: 1, check_every: 0, steps: 240}
