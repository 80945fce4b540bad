"""PyTorch MPCD engine: fluid (SRD, MPCD-AT, MPCD-AT+a, extended MPCD), boundaries, observables."""
import os

# Idle OpenMP threads spin only briefly (30000 turns) before they sleep, so that the threads of
# the split scatter sums get the cores (engine.core.parallel_scatter). libgomp reads this when torch
# loads it: effective only if torch is imported after engine; a policy set in the environment is
# kept. Measured on 2 cores (ms per step, median of the best of 7 x 20 steps over 3 alternating
# runs): L = 64 fluid AT 54.4 -> 46.3, extended 67.0 -> 54.7 (the default spin of 300000 turns
# leaves the split no faster than one pass); 3000 turns gave 43.9 and 62.1 but 77-99 ms against
# 76-86 ms for a 60 x 60 x 18 slit with 18 rods, whose many small parallel loops then pay for
# waking the threads; OMP_WAIT_POLICY=PASSIVE (no spin) was slower still.
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "30000"
from engine.core.errors import InputError, SimulationError
from engine.core.scene import Scene
from engine.core.simulation import Simulation
from engine.core.plan import compile_plan
from engine import theory

__all__ = ["Scene", "Simulation", "compile_plan", "theory", "InputError", "SimulationError"]
