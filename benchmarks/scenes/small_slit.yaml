# The reduced-study slit of the small-systems benchmark: 60 x 60 x 6 slit, MPCD-AT n0 = 5,
# 53 rods (R = 1.5, alpha = 3.25) at phi = 0.4 in the midplane (constraint), 10 MD substeps.
box: {cells: [60, 60, 6]}
boundaries: {walls: true}
fluid: {rule: at, n0: 5, dt: 0.1}
rods: {enabled: true, phi: 0.4, radius: 1.5, aspect_ratio: 3.25, B1: 0.15, substeps: 10, confinement: constraint}
run: {seed: 1, check_every: 0}
