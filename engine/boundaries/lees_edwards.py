"""Lees-Edwards shear boundaries (thesis L6907-L6919): gradient along y, flow along x. Particles
crossing y = Ly re-enter at y = 0 with x - offset and v_x - rate Ly (and the reverse); in the
binning, images of the top layer carry the velocity jump, which the collision step removes again
(`unbin_lees_edwards`)."""
from __future__ import annotations

import math

import torch

from engine.fluid.streaming import wrap_periodic
from engine.core.operation import Operation


def lees_edwards_wrap(x, v, cells, offset: float, shear_rate: float):
    """Lees-Edwards boundary in y (thesis L6907-L6919): crossing the top (y >= Ly) re-enters at the
    bottom with x - offset and v_x - shear_rate*Ly; crossing the bottom the opposite. Wraps x and
    z periodically too. Returns the x momentum per unit mass the boundary added (for stress checks)."""
    Lx, Ly, Lz = cells
    y = x[1]
    k = torch.floor(y / Ly)                     # +1 crossed top, -1 crossed bottom
    moved = torch.nonzero(k != 0).squeeze(1)
    dp = 0.0
    if moved.numel():
        kk = k.index_select(0, moved)
        x[1, moved] -= kk * Ly
        x[0, moved] -= kk * offset
        dvx = -kk * (shear_rate * Ly)
        v[0, moved] += dvx
        dp = float(dvx.sum())
    wrap_periodic(x, Lx, 0)
    wrap_periodic(x, Lz, 2)
    wrap_periodic(x, Ly, 1)
    return dp


def unbin_lees_edwards(v: torch.Tensor, b):
    """Remove the velocity jump of the Lees-Edwards image particles of binning `b` (fluid.grid.Binning)."""
    if b.le_index is not None and b.le_index.numel() and b.le_dvx != 0.0:
        v[0, b.le_index] += b.le_dvx


# ---------------------------------------------------------------- plan operations
class LeesEdwardsBoundary(Operation):
    """Lees-Edwards boundary in y: particles crossing y = 0, Ly are shifted by the boundary offset
    in x and their v_x changed by -+ rate Ly (thesis L6907). No buffers."""
    name = "lees_edwards_boundary"

    def what(self):
        return "Lees-Edwards images in y, x -= offset, v_x -= rate Ly (thesis L6907); periodic x, z"

    def __call__(self, sim):
        t = sim.time + sim.scene.fluid.dt
        Lx, Ly, _ = sim.cells
        sim.le_offset = math.fmod(sim.shear_rate * Ly * t, Lx)
        sim.le_momentum += lees_edwards_wrap(sim.x_fluid, sim.v_fluid, sim.cells, sim.le_offset, sim.shear_rate)


class LeesEdwardsUnbin(Operation):
    """Restore v_x of the Lees-Edwards image particles after the collision. No buffers."""
    name = "lees_edwards_unbin"

    def what(self):
        return "restore v_x of the Lees-Edwards image particles"

    def __call__(self, sim):
        unbin_lees_edwards(sim.v_all, sim.bins)
        if sim.pre_collision_v is not None:      # keep pre-collision velocities in the same frame
            unbin_lees_edwards(sim.pre_collision_v, sim.bins)
