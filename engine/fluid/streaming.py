"""Streaming step and boundaries: free flight (with body force), periodic wrap, Lees-Edwards
shear boundaries and no-slip bounce-back at slit walls (physics.md sec. 1 and 3)."""
from __future__ import annotations

import torch
from engine.core.operation import Operation
from engine.core.kernel_registry import kernel


def stream(x, v, dt: float):
    """Free flight, eq. (1) of paper I (thesis L6056): x += v dt."""
    x.add_(v, alpha=dt)


def wrap_periodic(x, L: float, dim: int):
    """Fold coordinate `dim` back into [0, L] (x = L can occur by rounding; the binning's
    extended layers take it)."""
    xd = x[dim]
    xd.sub_(torch.floor(xd * (1.0 / L)) * L)


def wrap_box(x, L: torch.Tensor, inv_L: torch.Tensor, tmp: torch.Tensor):
    """Fold all three coordinates into the periodic box in three passes; L, inv_L (3, 1)."""
    torch.mul(x, inv_L, out=tmp)
    tmp.floor_()
    x.addcmul_(tmp, L, value=-1.0)


def gather_columns(x, idx):
    """x[:, idx] as a (3, P) tensor, gathered row by row: index_select along dim 1 of a strided
    view of the particle buffer first copies the whole buffer (5 ms for 300 columns of 1.3e6,
    measured)."""
    return torch.stack([x[i].index_select(0, idx) for i in range(3)])


# ---------------------------------------------------------------- plan operations
class Stream(Operation):
    """Free flight x += v dt (eq. (1) paper I), without folding (walls: the bounce-back follows,
    then WrapPeriodic). No buffers."""
    name = "stream"

    def what(self):
        return "free flight x += v dt, eq. (1) paper I"

    def held(self):
        return self.state_buffers()

    def __call__(self, sim):
        stream(sim.x_fluid, sim.v_fluid, sim.scene.fluid.dt)


class StreamPeriodic(Operation):
    """Free flight x += v dt (eq. (1) paper I) folded into the periodic box in the same fused
    pass (kernel stream_wrap). No buffers."""
    name = "stream_periodic"

    def what(self):
        return "free flight x += v dt, eq. (1) paper I, folded into the periodic box"

    def held(self):
        return self.state_buffers()

    def __call__(self, sim):
        x, v = sim.x_fluid, sim.v_fluid
        Lx, Ly, Lz = (float(c) for c in sim.cells)
        sim.ws.k.stream_wrap(x[0], x[1], x[2], v[0], v[1], v[2], sim.scene.fluid.dt, Lx, Ly, Lz)


class WrapPeriodic(Operation):
    """Fold positions into the periodic box: x and y in a slit (kernel wrap_xy), all three
    otherwise. Buffer: without walls, a scratch copy of the positions (3, N)."""
    name = "wrap_periodic"

    def what(self):
        return "fold into the periodic box" + (" (x, y)" if self.scene.boundaries.walls.enabled else " (x, y, z)")

    def scratch(self):
        return {} if self.scene.boundaries.walls.enabled else {"wrap_tmp": ("wrap scratch (3, N)", (3, self.s.N), None)}

    def __call__(self, sim):
        x = sim.x_fluid
        if sim.walls:
            sim.ws.k.wrap_xy(x[0], x[1], float(sim.cells[0]), float(sim.cells[1]))
            return
        wrap_box(x, sim.box_lengths, sim.inv_box_lengths, sim.ws.get("wrap_tmp", x.shape))


@kernel
def stream_wrap(x0, x1, x2, v0, v1, v2, dt: float, L0: float, L1: float, L2: float):
    """Free flight and periodic wrap into [0, L]: x <- (x + v dt) mod L (eq. (1) paper I)."""
    for x, v, L in ((x0, v0, L0), (x1, v1, L1), (x2, v2, L2)):
        xn = x + v * dt
        x.copy_(xn - torch.floor(xn * (1.0 / L)) * L)


@kernel
def wrap_xy(x0, x1, L0: float, L1: float):
    """Fold x and y into [0, L] in one pass (slit: z is bounded by the walls)."""
    x0.copy_(x0 - torch.floor(x0 * (1.0 / L0)) * L0)
    x1.copy_(x1 - torch.floor(x1 * (1.0 / L1)) * L1)
