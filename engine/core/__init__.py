"""Scene, plan, simulation driver, checkpoints and run directories, random numbers, the
fused-kernel registry and the CPU scatter machinery."""
