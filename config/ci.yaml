# Tiny end-to-end config for CI (tests/workflow): 2 grid points x 2 seeds, a few hundred steps.
study: ci
grid:
  alpha: [2.5]
  phi: [0.2, 0.4]
seeds: [1, 2]
scene:
  box: {cells: [32, 32, 6]}
  boundaries: {walls: true}
  fluid: {rule: at, n0: 3, dt: 0.1}
  rods: {radius: 1.5, B1: 0.1, confinement: constraint, trajectory_every: 40}
  run: {steps: 400}
segment_steps: 250       # each run as two chained jobs (250 + 150 steps), as on a cluster
analysis: {start: 1, blocks: 3}
resources:
  simulate: {mem_mb: 1000, runtime: 10}
  analyse: {mem_mb: 1000, runtime: 5}
