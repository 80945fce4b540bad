"""Compile a scene into the ordered step plan: only what the scene needs is in it.

No walls -> no wall bounce-back, no ghosts; MPCD-AT -> no inertia tensors; no observer asked
for -> nothing is measured. `Plan.describe()` is what `mpcd plan` prints, with a memory
estimate that counts only the buffers of the operations in the plan.
"""
from __future__ import annotations

from dataclasses import dataclass

from engine.core.operation import Operation, Sizes  # noqa: F401  (Operation: the plan's unit)
from engine.fluid import rules
from engine.fluid.grid import Grid
from engine.observables import make_observers


@dataclass
class Plan:
    ops: list
    n_particles: int
    n_ghost_max: int
    n_cells: int
    dtype: str
    compilation: str = ""      # what torch.compile builds for this run (`compilation`)
    temporaries: int = 0       # bytes of the step's short-lived tensors (TEMPORARY_ARRAYS)
    grid: Grid = None          # the collision grid (the simulation uses this one)
    observers: list = None     # the observers the Measure operations record (the simulation's)
    compiled: bool = False     # run.compile resolved: the kernels through torch.compile
    md_compiled: bool = False  # the rods' MD through torch.compile (implied by `compiled`)

    @property
    def names(self):
        return [op.name for op in self.ops]

    def memory_bytes(self) -> int:
        """Every buffer of the plan's operations (the observers' samples kept in memory
        included) plus the step's temporaries."""
        return sum(sum(op.buffers().values()) for op in self.ops) + self.temporaries

    def buffer_names(self):
        return [b for op in self.ops for b in op.buffers()]

    def describe(self) -> str:
        ghosts = f", up to {self.n_ghost_max} ghosts" if self.n_ghost_max else ""
        lines = [f"step plan: {self.n_particles} fluid particles{ghosts}, "
                 f"{self.n_cells} collision cells, {self.dtype}"]
        attached = any(op.workspace is not None for op in self.ops)
        for i, op in enumerate(self.ops, 1):
            buffers = op.buffers()
            mem = sum(buffers.values())
            mtxt = f"  [{mem / 2**20:.1f} MiB]" if mem else ""
            lines.append(f"{i:2d}. {op.name:<28s} {op.what()} ({op.when()}){mtxt}")
            if op.how():
                lines.append(f"      - runs as: {op.how()}")
            real = {label for label, _shape, _dtype in op.scratch().values()} if op.workspace is not None else set()
            for b, nbytes in buffers.items():
                lines.append(f"      - {b}: {nbytes / 2**20:.1f} MiB" + (" (allocated)" if b in real else ""))
        if self.temporaries:
            lines.append(f"    step temporaries ({TEMPORARY_ARRAYS} arrays of (3, N+G)): {self.temporaries / 2**20:.1f} MiB")
        if self.compilation:
            lines.append(f"compilation: {self.compilation}")
        lines.append(f"memory estimate: {self.memory_bytes() / 2**20:.1f} MiB")
        if attached:
            ws = next(op.workspace for op in self.ops if op.workspace is not None)
            ledger = ws.ledger()
            lines.append(f"workspace allocated: {sum(b for *_, b in ledger) / 2**20:.1f} MiB in {len(ledger)} "
                         f"buffers reserved by the operations (the rest of the estimate is held by the state, "
                         f"the operations' own tables and the step's temporaries)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"operations": [{"name": o.name, "what": o.what(), "when": o.when(), "how": o.how(),
                                "buffers": o.buffers()}
                               for o in self.ops],
                "n_particles": self.n_particles, "n_ghost_max": self.n_ghost_max,
                "n_cells": self.n_cells, "dtype": self.dtype, "memory_bytes": self.memory_bytes(),
                "temporaries_bytes": self.temporaries,
                "compilation": self.compilation}


#: the step's short-lived tensors (gathers, relative velocities, random draws of the torch ops
#: between the buffers), as a number of (3, N+G) arrays of the run's dtype: the measured peak
#: memory of eager SRD, AT, AT+a, extended and a slit with rods, less the buffers, is 6-11 such
#: arrays (docs/reliability.md; tests/core/test_memory_estimate.py holds the estimate to the peak)
TEMPORARY_ARRAYS = 8


def n_rods(scene) -> int:
    """Rods in the box (Scene.n_rods)."""
    return scene.n_rods


def max_ghosts(scene) -> int:
    """Initial size of the ghost buffers (they grow if needed): the two cut wall layers hold
    n0 Lx Ly ghosts on average (fractions s and 1 - s), rods n0 V_rod each; 6 sigma margin."""
    mean = 0.0
    if scene.boundaries.walls.enabled:
        Lx, Ly, _ = scene.box.cells
        mean += scene.fluid.n0 * Lx * Ly
    if scene.rods.enabled:
        mean += scene.fluid.n0 * scene.rods.shape().volume * n_rods(scene)
    if mean == 0.0:
        return 0
    return int(mean + 6 * mean ** 0.5 + 16)


def compilation(scene) -> str:
    """What torch.compile builds for this run: run.compile, with auto resolved from the run length
    (scene.COMPILE_AUTO_STEPS for all kernels, COMPILE_MD_AUTO_STEPS for the rods' MD alone)."""
    from engine.core import scene as scene_module
    r = scene.run
    n = r.equilibration + r.steps
    why = (f"run.compile auto, {n} steps" if r.compile == "auto" else f"run.compile {str(r.compile).lower()}")
    # the MD of interacting rods (or of rods between walls) is the compiled FusedRodMD (Simulation)
    md = scene.rods.enabled and (n_rods(scene) > 1 or scene.boundaries.walls.enabled)
    if r.compiled():
        what = "all kernels and the rods' MD" if md else "all kernels"
        return f"{what} ({why}; minutes at the first step with an empty inductor cache: docs/performance.md)"
    if md and r.md_compiled():
        return (f"the rods' MD substeps alone ({why} >= {scene_module.COMPILE_MD_AUTO_STEPS}; ~15-30 s at the "
                f"first step), the rest eager")
    limit = scene_module.COMPILE_MD_AUTO_STEPS if md else scene_module.COMPILE_AUTO_STEPS
    return f"none, eager ({why}" + (f" < {limit})" if r.compile == "auto" else ")")


def compile_plan(scene) -> Plan:
    """The ordered operations the scene needs (each one from the module of its physics)."""
    from engine.boundaries.body_force import StreamAccelerated
    from engine.boundaries.lees_edwards import LeesEdwardsBoundary, LeesEdwardsUnbin
    from engine.boundaries.walls import BounceBackWalls, WallGhosts
    from engine.fluid.grid import BinCells, GridShift, SortByCell
    from engine.fluid.streaming import Stream, StreamPeriodic, WrapPeriodic
    from engine.observables import Measure, RecordPreCollision
    from engine.rods.coupling import BounceBackRods, RepairOverlaps, RodGhostMomentum, RodGhosts
    from engine.rods.md import RodMD
    f, bd, obs = scene.fluid, scene.boundaries, scene.observables
    N, G = scene.n_particles, max_ghosts(scene)
    le = bd.lees_edwards.shear_rate != 0.0
    grid = Grid(scene.box.cells, bd.walls.enabled)
    Lx, Ly, Lz = scene.box.cells
    sizes = Sizes(N=N, G=G, M=N + G, C=grid.n_cells, C_box=Lx * Ly * Lz, R=n_rods(scene),
                  isz=4 if scene.run.dtype == "float32" else 8, le=le)
    walls, rods = bd.walls.enabled, scene.rods.enabled
    force = bd.body_force.kind != "none" and any(g != 0.0 for g in bd.body_force.g)
    order = [StreamAccelerated if force else (StreamPeriodic if not walls and not le else Stream)]
    if walls:
        order.append(BounceBackWalls)
    if le:
        order.append(LeesEdwardsBoundary)
    elif walls or force:
        order.append(WrapPeriodic)
    if rods:
        order.append(BounceBackRods)
    order.append(GridShift)
    if walls:
        order.append(WallGhosts)
    if rods:
        order.append(RodGhosts)
    order.append(BinCells)
    observers = make_observers(scene) if (obs.any() or rods) else []
    if any(o.needs_pre_collision for o in observers):
        order.append(RecordPreCollision)
    order.append(rules.get(f.rule).operation)
    if rods:
        order += [RodGhostMomentum, RodMD, RepairOverlaps]
    if le:
        order.append(LeesEdwardsUnbin)
    ops = [cls(scene, sizes) for cls in order]
    ops += [Measure(scene, sizes, i, o, last=i == len(observers) - 1) for i, o in enumerate(observers)]
    if scene.sort_interval():
        ops.append(SortByCell(scene, sizes))
    compiled = scene.run.compiled()
    return Plan(ops=ops, n_particles=N, n_ghost_max=G, n_cells=sizes.C, dtype=scene.run.dtype,
                compilation=compilation(scene), temporaries=TEMPORARY_ARRAYS * 3 * sizes.M * sizes.isz,
                grid=grid, observers=observers, compiled=compiled,
                md_compiled=compiled or scene.run.md_compiled())
