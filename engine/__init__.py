"""PyTorch MPCD engine: fluid (SRD, MPCD-AT, MPCD-AT+a, extended MPCD), boundaries, observables."""
import os

# Idle OpenMP threads spin only briefly (3000 turns) before they sleep, so that the threads of
# the split scatter sums get the cores (engine.parallel_scatter). libgomp reads this when torch
# loads it: effective only if torch is imported after engine; a policy set in the environment is
# kept. Measured (2 cores, L = 64, ms per step, medians of 6 alternating runs): AT 52.8 -> 43.1,
# extended 67.5 -> 58.4 with the split sums; OMP_WAIT_POLICY=PASSIVE gave 44.4 and 64.5.
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "3000"
from .errors import InputError, SimulationError
from .scene import Scene
from .simulation import Simulation
from .plan import compile_plan

__all__ = ["Scene", "Simulation", "compile_plan", "InputError", "SimulationError"]
