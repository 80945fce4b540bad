"""MPCD-AT: v_i' = u_xi + dv_i - <dv>_xi with Gaussian thermal draws (thesis eq. (3.3), L2790).
The collision, its fused kernels and its plan operation."""
from __future__ import annotations

from engine.core.operation import Operation
from engine import theory
from engine.core.errors import InputError
from engine.fluid.rules import Rule, register
from engine.core.workspace import Workspace
from engine.fluid.grid import Binning
from engine.fluid.cells import (_inv_counts, thermal_draws)
from engine.core.kernel_registry import kernel
from engine import native


@kernel(split=((0,), (1, 2, 3, 4, 5, 6, 7)))
def at_sums(out, cell, v0, v1, v2, d0, d1, d2):
    """MPCD-AT: per-cell sums of w = v - dv into out (3 row list)."""
    for o, val in zip(out, (v0 - d0, v1 - d1, v2 - d2)):
        o.index_add_(0, cell, val)


@kernel
def at_finish(v0, v1, v2, d0, d1, d2, cell, mean):
    """MPCD-AT: v <- dv + <v - dv>_cell, mean a per-cell table (3 row list)."""
    v0.copy_(d0 + mean[0].index_select(0, cell))
    v1.copy_(d1 + mean[1].index_select(0, cell))
    v2.copy_(d2 + mean[2].index_select(0, cell))


def collide_at(v, b: Binning, gen, ws: Workspace, kT: float = 1.0, mass: float = 1.0, n_fluid: int | None = None):
    """MPCD-AT, eq. (3.3), thesis L2790: v' = u + dv - <dv>, dv ~ N(0, kT/m) per component.
    Written as v' = dv + <v - dv>_cell: one per-cell sum and one gather. `n_fluid`: the columns
    from it on are ghosts that carry their mean velocity only (Rule.ghost_noise_in_collision)."""
    C, M = b.n_cells, v.shape[1]
    dv = thermal_draws(ws, gen, M, kT, mass, n_fluid)
    mean = ws.zeros("at_mean", (3, C))
    rows = list(mean.unbind(0))
    vr, dr = (v[0], v[1], v[2]), (dv[0], dv[1], dv[2])
    on_cpu = native.rows_take(*vr, *dr)      # the two passes in C on CPUs (engine.native, cell_sums.c)
    if on_cpu:
        native.at_sums(mean, b.cell, vr, dr)
    else:
        ws.k.at_sums(rows, b.cell, *vr, *dr)
    b.grid.fold(mean)
    mean.mul_(_inv_counts(b, v.dtype))
    if on_cpu:
        native.at_finish(vr, dr, b.cell, mean)
    else:
        ws.k.at_finish(*vr, *dr, b.cell, rows)
    return None


class CollideAT(Operation):
    """MPCD-AT collision, v' = u + dv - <dv> with Maxwell-Boltzmann draws dv (thesis eq. (3.3),
    L2790), as one cell sum and one gather. Buffers: the draws (3, N+G), the cell means (3, C)."""
    name = "collide_at"

    def how(self):
        return ("the cell sums and the new velocities in C on the CPU (engine/native/cell_sums.c), "
                "the draws as a torch kernel"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "MPCD-AT, eq. (3.3) thesis L2790"

    def scratch(self):   # per-particle gathers and sums are fused (engine.core.kernels): per-cell tables only
        s = self.s
        return {"at_dv": ("thermal draws (3, N+G)", (3, s.M), None), "at_mean": ("cell means (3, C)", (3, s.C), None)}

    def __call__(self, sim):
        f = self.scene.fluid
        collide_at(sim.v_all, sim.bins, sim.gen, sim.ws, n_fluid=sim.n_fluid, kT=f.kT, mass=f.mass)


class ATRule(Rule):
    """MPCD-AT, the Andersen thermostat (Allahyarov & Gompper 2002; thesis eq. (3.3), L2790):
    momentum per cell, kT by construction, no angular momentum."""

    def viscosity(self, f):
        return theory.at_viscosity(f["n0"], f["dt"], kT=f.get("kT", 1.0), m=f.get("mass", 1.0))

    def viscosity_references(self, f):
        return [{"value": self.viscosity(f)["total"], "error": 0.0, "kind": "exact theory",
                 "name": "MPCD-AT eq. (3.10), Poisson average (thesis L3037)"}]


RULE = register(ATRule(
    name="at", title="MPCD-AT", operation=CollideAT, ghost_noise_in_collision=True,
    paper_parameters=dict(n0=10, dt=0.1),
    validation={"shear": (16, 800.0), "poiseuille": (16, 600.0), "kolmogorov": (12, 32, 800.0)}))
