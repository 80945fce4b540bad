"""Streaming step and boundaries: free flight (with body force), periodic wrap, Lees-Edwards
shear boundaries and no-slip bounce-back at slit walls (physics.md sec. 1 and 3)."""
from __future__ import annotations

import torch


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


