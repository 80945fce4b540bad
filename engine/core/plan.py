"""Compile a scene into the ordered step plan: only what the scene needs is in it.

No walls -> no wall bounce-back, no ghosts; MPCD-AT -> no inertia tensors; no observer asked
for -> nothing is measured. `Plan.describe()` is what `mpcd plan` prints, with a memory
estimate that counts only the buffers of the operations in the plan.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from engine.fluid.grid import Grid
from engine.observables import make_observers


@dataclass
class Operation:
    name: str
    what: str                       # physics, with equation / thesis line
    buffers: dict = field(default_factory=dict)   # name -> bytes
    when: str = "every step"


@dataclass
class Plan:
    ops: list
    n_particles: int
    n_ghost_max: int
    n_cells: int
    dtype: str

    @property
    def names(self):
        return [op.name for op in self.ops]

    def memory_bytes(self) -> int:
        return sum(sum(op.buffers.values()) for op in self.ops)

    def buffer_names(self):
        return [b for op in self.ops for b in op.buffers]

    def describe(self) -> str:
        ghosts = f", up to {self.n_ghost_max} ghosts" if self.n_ghost_max else ""
        lines = [f"step plan: {self.n_particles} fluid particles{ghosts}, "
                 f"{self.n_cells} collision cells, {self.dtype}"]
        for i, op in enumerate(self.ops, 1):
            mem = sum(op.buffers.values())
            mtxt = f"  [{mem / 2**20:.1f} MiB]" if mem else ""
            lines.append(f"{i:2d}. {op.name:<28s} {op.what} ({op.when}){mtxt}")
            for b, nbytes in op.buffers.items():
                lines.append(f"      - {b}: {nbytes / 2**20:.1f} MiB")
        lines.append(f"memory estimate: {self.memory_bytes() / 2**20:.1f} MiB")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"operations": [{"name": o.name, "what": o.what, "when": o.when, "buffers": o.buffers}
                               for o in self.ops],
                "n_particles": self.n_particles, "n_ghost_max": self.n_ghost_max,
                "n_cells": self.n_cells, "dtype": self.dtype, "memory_bytes": self.memory_bytes()}


RULE_WHAT = {
    "srd": "SRD rotation of relative velocities, eq. (3.2) thesis L2712",
    "at": "MPCD-AT, eq. (3.3) thesis L2790",
    "at_a": "MPCD-AT+a with angular-momentum conservation, thesis L2797",
    "extended": "extended MPCD, non-ideal EOS, eqs. (2)-(9) paper I, thesis L6090",
}


def n_rods(scene) -> int:
    r = scene.rods
    if not r.enabled:
        return 0
    if r.count:
        return r.count
    Lx, Ly, _ = scene.box.cells
    return int(round(r.phi * Lx * Ly / r.shape().midplane_area))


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


def compile_plan(scene) -> Plan:
    f, bd, obs = scene.fluid, scene.boundaries, scene.observables
    isz = 4 if scene.run.dtype == "float32" else 8
    N = scene.n_particles
    G = max_ghosts(scene)
    M = N + G
    C = Grid(scene.box.cells, bd.walls.enabled).n_cells
    ops = []
    state = {"positions x (3, N+G)": 3 * M * isz, "velocities v (3, N+G)": 3 * M * isz}
    le = bd.lees_edwards.shear_rate != 0.0
    force = bd.body_force.kind != "none" and any(g != 0.0 for g in bd.body_force.g)
    if force:
        ops.append(Operation("stream_accelerated", f"free flight under body force ({bd.body_force.kind}), "
                             "x += v dt + g dt^2/2, v += g dt", state))
    elif not bd.walls.enabled and not le:
        ops.append(Operation("stream_periodic", "free flight x += v dt, eq. (1) paper I, "
                             "folded into the periodic box", state))
    else:
        ops.append(Operation("stream", "free flight x += v dt, eq. (1) paper I", state))
    rods = scene.rods.enabled
    R = n_rods(scene)
    if bd.walls.enabled:
        ops.append(Operation("bounce_back_walls", "no-slip bounce-back at z = 0, Lz at the crossing point "
                             "(thesis L3225)"))
    if le:
        ops.append(Operation("lees_edwards_boundary", "Lees-Edwards images in y, x -= offset, "
                             "v_x -= rate Ly (thesis L6907); periodic x, z"))
    elif bd.walls.enabled or force:
        ops.append(Operation("wrap_periodic", "fold into the periodic box" +
                             (" (x, y)" if bd.walls.enabled else " (x, y, z)")))
    if rods:
        ops.append(Operation("bounce_back_rods", "bounce-back with slip on the rods' union-of-spheres "
                             "surface at the entry point, eq. (3.15) thesis L3225; momentum to the rods",
                             {"rod cell list (CSR over the box grid)": 8 * (Grid(scene.box.cells, False).n_cells + 2000 * R)}))
    ops.append(Operation("grid_shift", "random grid shift in [0, a0)^3 (Galilean invariance, thesis L2680)"))
    if bd.walls.enabled:
        ops.append(Operation("wall_ghosts", "ghost particles in the wall parts of cut cells, eq. (3.16) "
                             "thesis L3260", {"ghost random numbers (6, G)": 6 * G * isz}))
    if rods:
        ops.append(Operation("rod_ghosts", "ghost particles at density n0 in the rod parts of cut cells, "
                             "rigid velocity + slip + noise, eq. (3.16) thesis L3268",
                             {"rod ghost index and pre-collision velocities (4, G)": 4 * G * isz}))
    ops.append(Operation("bin_cells", "cell index and position inside the cell" +
                         (", Lees-Edwards images" if le else ""),
                         {"cell index (N+G) int64": 8 * M, "position in cell (3, N+G)": 3 * M * isz,
                          "cell counts (C)": C * isz,
                          **({"sums of r (3, C)": 3 * C * isz} if f.rule == "extended" and not le else {})}))
    observers = make_observers(scene) if (obs.any() or scene.rods.enabled) else []
    if any(o.needs_pre_collision for o in observers):
        ops.append(Operation("record_pre_collision", "velocities before the collision for the "
                             "collisional momentum flux", {"pre-collision velocities (3, N+G)": 3 * M * isz},
                             when=f"every {obs.every} steps"))
    rule_buf = {   # per-particle gathers and sums are fused (engine.core.kernels): per-cell tables only
        "srd": {"cell mean velocity + axis (6, C)": 6 * C * isz},
        "at": {"thermal draws (3, N+G)": 3 * M * isz, "cell means (3, C)": 3 * C * isz},
        "at_a": {"thermal draws (3, N+G)": 3 * M * isz,
                 "cell sums incl. inertia tensors (15, C)": 15 * C * isz,
                 "cell mean, omega, centre (9, C)": 9 * C * isz},
        # (+ the colliding cells' particles, ~<chi> (N+G) of them: index, slot, draws, r (7 rows))
        "extended": {"half flags, normal velocities (2, N+G)": 2 * M * isz, "colliding flags (N+G) uint8": M,
                     "cell draws, normals, half sums (9, C)": 9 * C * isz, "cell slots (C) int64": 8 * C},
    }[f.rule]
    if f.rule == "srd" and f.srd_thermostat:
        rule_buf["gathered u, axis, relative velocities (9, N+G)"] = 9 * M * isz
        rule_buf["cell energies and Gamma draws (3, C)"] = 3 * C * isz
        what = RULE_WHAT["srd"] + " + cell thermostat (thesis L2751)"
    elif f.rule == "extended":
        what = RULE_WHAT["extended"] + f", {f.probability} probability" + \
            (", angular-momentum correction" if f.angular_momentum else "")
        if f.angular_momentum:   # moments, torques, omega and centre for the correction
            # 17 sums incl. inertia tensors and 11 per-cell rows over the colliding cells only
            # (<chi> = 0.05 measured at the papers' c = 0.01; sized for up to C/10)
            rule_buf["colliding-cell sums incl. inertia tensors (28, C/10)"] = 28 * C * isz // 10
    else:
        what = RULE_WHAT[f.rule]
    ops.append(Operation(f"collide_{f.rule}", what, rule_buf))
    if rods:
        ops.append(Operation("rod_ghost_momentum", "momentum and angular momentum of the rod ghosts' "
                             "collision handed to the rods (thesis L3275)"))
        conf = {"none": "", "constraint": ", midplane constraint (paper II L8100)",
                "harmonic": ", harmonic midplane potential (paper 4 L9425)"}[scene.rods.confinement]
        ops.append(Operation("rod_md", f"{scene.rods.md_substeps(scene.fluid)} MD substeps: WCA eps = {scene.rods.epsilon:g} kBT"
                             f"{' + walls' if bd.walls.enabled else ''}, symplectic rigid-body integrator "
                             f"eqs. (3.20)-(3.23){conf}", {"rod state (12, R) float64": 12 * 8 * R}))
        ops.append(Operation("repair_overlaps", "fluid particles covered by the moved rods put back on "
                             "their surface and bounced (thesis L3460)"))
    if le:
        ops.append(Operation("lees_edwards_unbin", "restore v_x of the Lees-Edwards image particles"))
    for o in observers:
        ops.append(Operation(f"measure_{o.name}", (o.__doc__ or "").strip().split("\n")[0],
                             o.buffer_bytes(M, C, isz), when=f"every {obs.every} steps after "
                             f"{scene.run.equilibration} equilibration steps"))
    if scene.sort_interval():
        ops.append(Operation("sort_by_cell", "reorder particles by cell for memory locality",
                             {"sorted keys and permutation (2, N) int64": 16 * N, "sort scratch (3, N)": 3 * N * isz},
                             when=f"first step, then every {scene.sort_interval()} steps"))
    return Plan(ops=ops, n_particles=N, n_ghost_max=G, n_cells=C, dtype=scene.run.dtype)
