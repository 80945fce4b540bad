"""MPCD-AT+a: MPCD-AT plus the rigid rotation that restores the cell's angular momentum about its
centre of mass (thesis L2797). The collision, its fused kernels and its plan operation."""
from __future__ import annotations

from dataclasses import dataclass

from engine.core.operation import Operation
from engine import theory
from engine.core.errors import InputError
from engine.fluid.rules import Rule, register
from engine.core.workspace import Workspace
from engine.fluid.grid import Binning
from engine.fluid.cells import (_inv_counts, cell_angular_velocity, thermal_draws)
from engine.core.kernel_registry import kernel
from engine import native


@kernel(split=((0,), tuple(range(1, 11))))
def at_a_sums(out, cell, r0, r1, r2, v0, v1, v2, d0, d1, d2):
    """MPCD-AT+a: per-cell sums of [r (3), r_i r_j (xx, yy, zz, xy, xz, yz), w = v - dv (3),
    r x w (3)] into out (15 row list). Fused, the rows are never written to memory."""
    w0, w1, w2 = v0 - d0, v1 - d1, v2 - d2
    vals = (r0, r1, r2, r0 * r0, r1 * r1, r2 * r2, r0 * r1, r0 * r2, r1 * r2, w0, w1, w2,
            r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0)
    for o, val in zip(out, vals):
        o.index_add_(0, cell, val)


@kernel
def at_a_finish(v0, v1, v2, d0, d1, d2, r0, r1, r2, cell, g):
    """MPCD-AT+a: v <- dv + W + omega x (r - x_xi); g = per-cell table [W, omega, x_xi]
    (9 row list), gathered by cell."""
    W0, W1, W2, o0, o1, o2, x0, x1, x2 = (t.index_select(0, cell) for t in g)
    c0, c1, c2 = r0 - x0, r1 - x1, r2 - x2
    v0.copy_(d0 + W0 + (o1 * c2 - o2 * c1))
    v1.copy_(d1 + W1 + (o2 * c0 - o0 * c2))
    v2.copy_(d2 + W2 + (o0 * c1 - o1 * c0))


def collide_at_a(v, b: Binning, gen, ws: Workspace, kT: float = 1.0, mass: float = 1.0,
                 n_fluid: int | None = None):
    """MPCD-AT+a, thesis L2797: v' = u + dv - <dv> + omega x x_c with
    I_xi omega = L_xi - L_rand (angular momentum about the cell centre of mass is unchanged).
    `n_fluid` as in at.collide_at."""
    C, M = b.n_cells, v.shape[1]
    dv = thermal_draws(ws, gen, M, kT, mass, n_fluid)
    r = b.r
    s = ws.zeros("ata_sums", (15, C))
    rows = (r[0], r[1], r[2], v[0], v[1], v[2], dv[0], dv[1], dv[2])
    on_cpu = native.rows_take(*rows)      # the two passes in C on CPUs (engine.native, cell_sums.c)
    if on_cpu:
        native.at_a_sums(s, b.cell, rows[0:3], rows[3:6], rows[6:9])
    else:
        ws.k.at_a_sums(list(s.unbind(0)), b.cell, *rows)
    b.grid.fold(s)
    cnt = b.counts.to(v.dtype)
    # L about the centre of mass: sum (r - xc) x (v - dv) = sum r x w - xc x sum w
    omega, xc = cell_angular_velocity(ws, cnt, s[0:3], s[3:9], s[12:15], s[9:12])
    W = s[9:12].mul_(_inv_counts(b, v.dtype))
    g = list(W.unbind(0)) + omega + xc
    if on_cpu and all(t.is_contiguous() and t.dtype == v.dtype for t in g):
        native.at_a_finish(rows[3:6], rows[6:9], rows[0:3], b.cell, [t.contiguous() for t in g])
    else:
        ws.k.at_a_finish(v[0], v[1], v[2], dv[0], dv[1], dv[2], r[0], r[1], r[2], b.cell, g)
    return None


class CollideATa(Operation):
    """MPCD-AT+a collision: MPCD-AT plus the rigid rotation that restores each cell's angular momentum
    about its centre of mass (Noguchi & Gompper 2008; thesis L2797). Buffers: the draws, the
    cell sums of momentum, positions and inertia tensors (15, C), the cell mean, omega and
    centre (9, C)."""
    name = "collide_at_a"

    def how(self):
        return ("the cell sums and the new velocities in C on the CPU (engine/native/cell_sums.c), "
                "the draws and the cells' rotation as torch kernels"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "MPCD-AT+a with angular-momentum conservation, thesis L2797"

    def scratch(self):
        s = self.s
        return {"at_dv": ("thermal draws (3, N+G)", (3, s.M), None),
                "ata_sums": ("cell sums incl. inertia tensors (15, C)", (15, s.C), None)}

    def held(self):
        return {"cell omega and centre (6, C), made in the call": 6 * self.s.C * self.s.isz}

    def __call__(self, sim):
        f = self.scene.fluid
        collide_at_a(sim.v_all, sim.bins, sim.gen, sim.ws, n_fluid=sim.n_fluid, kT=f.kT, mass=f.mass)


@dataclass(frozen=True)
class ATaParameters:
    """MPCD-AT+a's key of a scene's `fluid` section: the angular-momentum restoration, which
    defines the rule (shared with the extended rule's correction)."""
    angular_momentum: bool = True


class ATaRule(Rule):
    """MPCD-AT+a: MPCD-AT with each cell's angular momentum restored (Noguchi & Gompper 2008;
    thesis L4303, the papers' traditional rule)."""

    def validate(self, fluid):
        p = self.params_of(fluid)
        rule = fluid.get("rule") if isinstance(fluid, dict) else getattr(fluid, "rule", None)
        if rule == self.name and p.angular_momentum is not True:
            raise InputError("fluid.angular_momentum", "true for rule at_a (MPCD-AT+a restores each cell's "
                             "angular momentum by definition; rule at is MPCD-AT without it)", p.angular_momentum)

    def viscosity(self, f):
        return theory.at_a_viscosity(f["n0"], f["dt"], kT=f.get("kT", 1.0), m=f.get("mass", 1.0))

    def viscosity_references(self, f):
        n, dt = float(f["n0"]), float(f["dt"])
        kT, m = f.get("kT", 1.0), f.get("mass", 1.0)
        M = theory.AT_A_MEASURED
        refs = []
        if abs(n - M["n0"]) < 1e-9 and abs(dt - M["dt"]) < 1e-12 and kT == 1.0 and m == 1.0:
            refs.append({"value": M["eta"], "error": M["error"], "kind": "measured reference", "name": M["source"]})
        refs.append({"value": self.viscosity(f)["total"], "error": 0.0, "kind": "approximation",
                     "name": "large-n form eq. (3.12) (Noguchi & Gompper 2008)"})
        return refs


RULE = register(ATaRule(
    name="at_a", title="MPCD-AT+a", operation=CollideATa, conserves_angular_momentum=True,
    ghost_noise_in_collision=True,
    paper_parameters=dict(n0=10, dt=0.02),
    params=ATaParameters,
    validation={"shear": (16, 200.0), "poiseuille": (16, 200.0), "kolmogorov": (12, 32, 300.0)}))
