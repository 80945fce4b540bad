"""PyTorch MPCD engine: fluid (SRD, MPCD-AT, MPCD-AT+a, extended MPCD), boundaries, observables."""
import os

# Idle OpenMP threads spin only briefly (30000 turns) before they sleep, so that the threads of
# the split scatter sums get the cores (engine.core.parallel_scatter). libgomp reads this when torch
# loads it: effective only if torch is imported after engine; a policy set in the environment is
# kept. Longer spins keep a waiting thread on the core the split needs; much shorter ones make the
# many small parallel loops of a step with rods pay for waking the threads (measured:
# benchmarks/results/omp_spin_count.md).
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "30000"
from engine.core.errors import InputError, SimulationError
from engine.core.scene import Scene
from engine.core.simulation import Simulation
from engine.core.plan import compile_plan
from engine import theory

__all__ = ["Scene", "Simulation", "compile_plan", "theory", "InputError", "SimulationError"]
