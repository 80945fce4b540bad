"""SRD: rotate the velocities relative to the cell mean by a fixed angle about a random axis
(thesis eq. (3.2), L2712), with the optional cell thermostat (Gamma-distributed relative
energy, thesis L2751). The collision, its fused kernels and its plan operation."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from engine.core.operation import Operation
from engine import theory
from engine.core.errors import InputError, finite_number as _finite
from engine.fluid.rules import Rule, register
from engine.core.workspace import Workspace
from engine.fluid.grid import Binning
from engine.fluid.cells import (_inv_counts, cross)
from engine.core.kernel_registry import kernel
from engine import native


@kernel
def unit_rows(a0, a1, a2):
    """Normalise per-cell random vectors in place (SRD rotation axes)."""
    inv = torch.rsqrt((a0 * a0 + a1 * a1 + a2 * a2).clamp(min=1e-30))
    a0.mul_(inv)
    a1.mul_(inv)
    a2.mul_(inv)


@kernel
def srd_rotate(v0, v1, v2, cell, u, n, cos_a: float, sin_a: float):
    """SRD, eq. (3.2): v <- u + R(n, alpha)(v - u) by Rodrigues' formula; u (mean velocity) and
    n (rotation axis) are per-cell tables (3 row lists), gathered by cell."""
    u0, u1, u2 = (t.index_select(0, cell) for t in u)
    n0, n1, n2 = (t.index_select(0, cell) for t in n)
    w0, w1, w2 = v0 - u0, v1 - u1, v2 - u2
    d = (n0 * w0 + n1 * w1 + n2 * w2) * (1.0 - cos_a)
    v0.copy_(u0 + w0 * cos_a + (n1 * w2 - n2 * w1) * sin_a + n0 * d)
    v1.copy_(u1 + w1 * cos_a + (n2 * w0 - n0 * w2) * sin_a + n1 * d)
    v2.copy_(u2 + w2 * cos_a + (n0 * w1 - n1 * w0) * sin_a + n2 * d)


def collide_srd(v, b: Binning, gen, ws: Workspace, angle_deg: float, thermostat: bool = False,
                kT: float = 1.0, mass: float = 1.0):
    """Stochastic rotation dynamics, eq. (3.2), thesis L2712: v' = u + R(n, alpha)(v - u),
    random axis n per cell. With `thermostat`, the relative velocities of each cell are rescaled
    to a kinetic energy drawn from the Gamma distribution of 3(n-1) degrees of freedom (L2751)."""
    C, M = b.n_cells, v.shape[1]
    dt_, dev = v.dtype, v.device
    u = ws.zeros("srd_u", (3, C))
    on_cpu = native.rows_take(v[0], v[1], v[2], u)       # the two passes in C on CPUs (cell_sums.c)
    if on_cpu:
        native.srd_sums(u, b.cell, list(v.unbind(0)))
    else:
        ws.k.scatter_rows(list(u.unbind(0)), b.cell, list(v.unbind(0)))
    b.grid.fold(u)
    u.mul_(_inv_counts(b, dt_))
    axis = ws.get("srd_axis", (3, C))
    if ws.counter_rng is not None:
        ws.k.normal_rows(axis[0], axis[1], axis[2], ws.counter_rng.next_key(), 1.0)
    else:
        torch.randn(3, C, generator=gen, out=axis)
    ws.k.unit_rows(axis[0], axis[1], axis[2])    # row by row: a strided norm over dim 0 is far slower
    b.grid.mirror(axis)
    ca, sa = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if not thermostat and on_cpu and axis.is_contiguous():
        native.srd_rotate(list(v.unbind(0)), b.cell, u, axis, ca, sa)
        return None
    if not thermostat:
        ws.k.srd_rotate(v[0], v[1], v[2], b.cell, list(u.unbind(0)), list(axis.unbind(0)), ca, sa)
        return None
    uu = b.gather(u, out=ws.get("srd_uu", (3, M)))
    nn = b.gather(axis, out=ws.get("srd_nn", (3, M)))
    w = ws.get("srd_w", (3, M))
    torch.sub(v, uu, out=w)
    tmp = ws.get("srd_tmp", (3, M))
    ndw = ws.get("srd_ndw", (M,))
    torch.mul(nn, w, out=tmp)
    torch.sum(tmp, 0, out=ndw)
    cr = cross(nn, w, out=tmp)
    # Rodrigues: R w = w cos + (n x w) sin + n (n.w)(1 - cos), stored back into w
    w.mul_(ca).add_(cr, alpha=sa).addcmul_(nn, ndw.expand(3, M), value=1.0 - ca)
    # cell thermostat (thesis L2751): rescale to an energy drawn from Gamma(3(n-1)/2, kT)
    cnt = b.counts.to(dt_)
    torch.mul(w, w, out=tmp)
    torch.sum(tmp, 0, out=ndw)
    e_old = b.cell_sum(ndw.view(1, M))[0] * (0.5 * mass)
    dof_half = 1.5 * (cnt - 1.0)
    ok = dof_half > 0
    e_new = torch._standard_gamma(torch.where(ok, dof_half, torch.ones_like(dof_half)), generator=gen) * kT
    b.grid.mirror(e_new)
    scale = torch.where(ok & (e_old > 0), torch.sqrt(e_new / e_old.clamp(min=1e-30)), torch.ones_like(e_old))
    w.mul_(b.gather(scale.view(1, C), out=ndw.view(1, M)))
    torch.add(uu, w, out=v)
    return None


# ---------------------------------------------------------------- plan operations
class CollideSRD(Operation):
    """SRD collision: rotate each particle's velocity relative to its cell mean by the fixed angle
    about a random axis per cell (Malevanets & Kapral 1999; thesis L2730), with the optional
    cell thermostat (thesis L2751). Buffers: the cell means and axes (6, C); with the thermostat the
    gathered u and axis, the relative velocities and their products (13, N+G), the cell energies
    and draws (3, C)."""
    name = "collide_srd"

    def __init__(self, scene, sizes):
        super().__init__(scene, sizes)
        self.p = SRDParameters.of(scene.fluid)

    def how(self):
        if not native.runs_for(self.scene):
            return ""
        return ("the cell sums" + ("" if self.p.srd_thermostat else " and the rotation")
                + " in C on the CPU (engine/native/cell_sums.c), the axes as a torch kernel")

    def what(self):
        return "SRD rotation of relative velocities, eq. (3.2) thesis L2712" + (
            " + cell thermostat (thesis L2751)" if self.p.srd_thermostat else "")

    def scratch(self):
        C, M = self.s.C, self.s.M
        out = {"srd_u": ("cell mean velocities (3, C)", (3, C), None),
               "srd_axis": ("cell rotation axes (3, C)", (3, C), None)}
        if self.p.srd_thermostat:
            out.update({"srd_uu": ("gathered cell means (3, N+G)", (3, M), None),
                        "srd_nn": ("gathered axes (3, N+G)", (3, M), None),
                        "srd_w": ("relative velocities (3, N+G)", (3, M), None),
                        "srd_tmp": ("products n w and n x w (3, N+G)", (3, M), None),
                        "srd_ndw": ("n . w (N+G)", (M,), None)})
        return out

    def held(self):
        return {"cell energies and Gamma draws (3, C)": 3 * self.s.C * self.s.isz} if self.p.srd_thermostat else {}

    def __call__(self, sim):
        f = self.scene.fluid
        collide_srd(sim.v_all, sim.bins, sim.gen, sim.ws, self.p.srd_angle, self.p.srd_thermostat, kT=f.kT,
                    mass=f.mass)


@dataclass(frozen=True)
class SRDParameters:
    """SRD's keys of a scene's `fluid` section."""
    srd_angle: float = 130.0          # rotation angle in degrees (thesis L2712)
    srd_thermostat: bool = False      # cell-level Gamma-distribution rescaling (thesis L2751)

    @classmethod
    def of(cls, fluid):
        return RULE.params_of(fluid)

    def validate(self):
        if not _finite(self.srd_angle) or not (0 < self.srd_angle < 180):
            raise InputError("fluid.srd_angle", "an angle in degrees in (0, 180)", self.srd_angle)
        if not isinstance(self.srd_thermostat, bool):
            raise InputError("fluid.srd_thermostat", "true or false", self.srd_thermostat)


class SRDRule(Rule):
    """Stochastic rotation dynamics (Malevanets & Kapral 1999; thesis L2730): energy and momentum
    conserved per cell, not angular momentum; optional cell thermostat."""

    def viscosity(self, f):
        return theory.srd_viscosity(f["n0"], f["dt"], self.params_of(f).srd_angle, kT=f.get("kT", 1.0),
                                    m=f.get("mass", 1.0))

    def viscosity_references(self, f):
        return [{"value": self.viscosity(f)["total"], "error": 0.0, "kind": "exact theory",
                 "name": "SRD eq. (3.9), Poisson average (thesis L3027)"}]


RULE = register(SRDRule(
    name="srd", title="SRD", operation=CollideSRD,
    paper_parameters=dict(n0=10, dt=0.1, srd_angle=130.0), params=SRDParameters,
    validation={"shear": (16, 800.0), "poiseuille": (16, 600.0), "kolmogorov": (12, 32, 800.0)}))
