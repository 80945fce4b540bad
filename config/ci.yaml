# Tiny end-to-end config for CI (tests/workflow): 2 grid points x 2 seeds, 240 steps (eager at 13.7 steps/s, one thread, 2.0 GHz VM).
study: ci
grid:
  alpha: [2.5]
  phi: [0.2, 0.4]
seeds: [1, 2]
scene:
  box: {cells: [32, 32, 6]}
  boundaries: {walls: true}
  fluid: {rule: at, n0: 3, dt: 0.1}
  rods: {radius: 1.5, B1: 0.1, confinement: constraint, trajectory_every: 20}   # 12 snapshots, 11 analysed (>= 10: decidable)
  run: {steps: 240}
segment_steps: 150       # each run as two chained jobs (150 + 90 steps), as on a cluster
analysis: {start: 1, blocks: 3}
resources:
  simulate: {mem_mb: 1000, runtime: 10}
  analyse: {mem_mb: 1000, runtime: 5}
