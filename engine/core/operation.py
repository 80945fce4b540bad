"""The unit of the step plan (HOOMD-blue's composition of methods): an operation applies itself
to the simulation state, declares the buffers it needs (the memory estimate of `mpcd plan`) and
describes itself in one line with its equation. When the simulation is built it attaches each
operation once (HOOMD-blue's `_attach`): the operation reserves its scratch buffers in the
workspace, and from then on `buffers()` reports them as really allocated.

Each operation lives in the module of its physics (streaming in engine.fluid.streaming, walls in
engine.boundaries.walls, rod coupling in engine.rods.coupling, ...). `engine.core.plan` orders
the operations a scene needs; `engine.core.simulation.Simulation` holds the state and runs them.
"""
from __future__ import annotations

import math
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
    `what()` is the one-line physics with its equation, `when()` how often it acts, `how()` which
    implementation runs where it is not the torch kernels. Memory:
    `scratch()` declares the workspace buffers the step fetches by name (reserved by `attach`),
    `held()` estimates the rest (the particle state, the operation's own tables, short-lived
    tensors of the call), and `buffers()` lists both in bytes."""

    name = "operation"

    def __init__(self, scene, sizes: Sizes):
        self.scene, self.s = scene, sizes
        self.workspace = None      # the workspace this operation is attached to (attach)

    def what(self) -> str:
        return (type(self).__doc__ or self.name).strip().split("\n")[0]

    def how(self) -> str:
        """Which implementation runs where it is not the torch kernels (e.g. a C pass of
        engine.native on CPUs); '' for the torch kernels."""
        return ""

    def scratch(self) -> dict:
        """{workspace name: (label, shape, dtype or None for the run's float)} at the scene's
        bounds (M = N + G_max particles, C cells)."""
        return {}

    def held(self) -> dict:
        """{label: bytes}, estimated, of the buffers that are not scratch."""
        return {}

    def attach(self, sim) -> None:
        """Reserve this operation's scratch buffers in the simulation's workspace, owned by it
        (called once, when the simulation is built)."""
        for key, (_label, shape, dtype) in self.scratch().items():
            sim.ws.reserve(key, shape, dtype, owner=self.name)
        self.workspace = sim.ws

    def buffers(self) -> dict:
        """{label: bytes}: the scratch buffers, as allocated once attached (an estimate from the
        sizes before), and the held ones."""
        out = {}
        for key, (label, shape, dtype) in self.scratch().items():
            if self.workspace is not None:
                out[label] = self.workspace.nbytes_of(key, dtype)
            else:
                out[label] = math.prod(int(d) for d in shape) * (self.s.isz if dtype is None else dtype.itemsize)
        out.update(self.held())
        return out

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
