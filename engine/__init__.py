"""PyTorch MPCD engine: fluid (SRD, MPCD-AT, MPCD-AT+a, extended MPCD), boundaries, observables."""
from .errors import InputError, SimulationError
from .scene import Scene
from .simulation import Simulation
from .plan import compile_plan

__all__ = ["Scene", "Simulation", "compile_plan", "InputError", "SimulationError"]
