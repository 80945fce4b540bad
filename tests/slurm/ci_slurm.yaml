# config/ci.yaml's scene through a real Slurm (tests/slurm): one run long enough (6000 steps, ~3 min on this VM) to
# overrun a 1-minute time limit on its first attempt; the retry (2 minutes, --resume auto)
# continues from the checkpoint the SIGTERM left. Two segments, as on a cluster.
study: ci_slurm
grid:
  alpha: [2.5]
  phi: [0.4]
seeds: [1]
scene:
  box: {cells: [32, 32, 6]}
  boundaries: {walls: true}
  fluid: {rule: at, n0: 3, dt: 0.1}
  rods: {radius: 1.5, B1: 0.1, confinement: constraint, trajectory_every: 100}
  run: {steps: 6000, checkpoint_every: 500, compile: false}
segment_steps: 4000
analysis: {start: 1, blocks: 3}
resources:
  simulate: {mem_mb: 1000, runtime: 1}
  analyse: {mem_mb: 1000, runtime: 5}
