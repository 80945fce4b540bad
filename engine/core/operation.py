"""The unit of the step plan (HOOMD-blue's composition of methods): an operation applies itself
to the simulation state, declares the buffers it needs (the memory estimate of `mpcd plan`) and
describes itself in one line with its equation.

Each operation lives in the module of its physics (streaming in engine.fluid.streaming, walls in
engine.boundaries.walls, rod coupling in engine.rods.coupling, ...). `engine.core.plan` orders
the operations a scene needs; `engine.core.simulation.Simulation` holds the state and runs them.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sizes:
    """Sizes the buffers of a scene scale with: fluid particles N, ghosts G, M = N + G, collision
    cells C (extended grid), cells of the unshifted box C_box, rods R, bytes per float isz; le:
    Lees-Edwards shear on."""
    N: int
    G: int
    M: int
    C: int
    C_box: int
    R: int
    isz: int
    le: bool


class Operation:
    """One operation of the step plan. Subclasses set `name` and implement `__call__(sim)`;
    `what()` is the one-line physics with its equation, `buffers()` the named buffers in
    bytes, `when()` how often it acts."""

    name = "operation"

    def __init__(self, scene, sizes: Sizes):
        self.scene, self.s = scene, sizes

    def what(self) -> str:
        return (type(self).__doc__ or self.name).strip().split("\n")[0]

    def buffers(self) -> dict:
        return {}

    def when(self) -> str:
        return "every step"

    def state_buffers(self) -> dict:
        """The particle state itself (positions and velocities of fluid and ghosts)."""
        s = self.s
        return {"positions x (3, N+G)": 3 * s.M * s.isz, "velocities v (3, N+G)": 3 * s.M * s.isz}

    def __call__(self, sim):
        raise NotImplementedError

    def __repr__(self):
        return f"<{type(self).__name__} {self.name}>"
