"""Random grid shift and cell binning (thesis L2680: shift every step for Galilean invariance).

The shift s is drawn uniformly in [0, a0)^3, equivalent to [-a0/2, a0/2) modulo a cell. A
particle at x lies in cell floor(x + s); `r = x + s - floor(x + s)` is its position inside the
cell, in [0, 1)^3. Using r (not x) for centres of mass and inertia tensors makes cells that
wrap across the periodic boundary consistent without any unwrapping.

With slit walls (normal z, at z = 0 and z = Lz) the z direction is not periodic: there are
Lz + 1 cell layers, the first and the last cut by the walls; the wall parts of cut cells are
filled with ghost particles (`fill_wall_ghosts`).
With Lees-Edwards shear, particles whose shifted y wraps into the first layer are binned as
the image below the box: x - offset and v_x - shear_rate*Ly (thesis L6915).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Binning:
    cell: torch.Tensor      # (M,) int64 linear cell index of every collision particle
    r: torch.Tensor         # (3, M) position inside the cell, [0, 1)^3
    n_cells: int
    counts: torch.Tensor    # (n_cells,) particles per cell (fluid + ghosts)
    le_index: torch.Tensor | None = None   # particles binned as Lees-Edwards images
    le_dvx: float = 0.0


def cell_layers(cells, walls: bool):
    """Number of cell layers along x, y, z for the collision grid."""
    Lx, Ly, Lz = cells
    return (Lx, Ly, Lz + 1 if walls else Lz)


def bin_particles(x: torch.Tensor, shift: torch.Tensor, cells, walls: bool,
                  le_offset: float = 0.0, le_dvx: float = 0.0, v: torch.Tensor | None = None) -> Binning:
    """Bin collision particles at positions x (3, M) (fluid in [0, L), ghosts in the walls) into
    the shifted grid. With Lees-Edwards (le_dvx != 0) the image particles' v_x is shifted in place
    by -le_dvx; `unbin_lees_edwards` undoes it after the collision."""
    Lx, Ly, Lz = cells
    nx, ny, nz = cell_layers(cells, walls)
    xs = x + shift.view(3, 1)
    c = torch.floor(xs)
    r = xs - c
    ci = c.to(torch.int64)
    le_index = None
    if le_dvx != 0.0 or le_offset != 0.0:
        wrap = ci[1] >= Ly
        le_index = torch.nonzero(wrap).squeeze(1)
        if le_index.numel():
            xi = xs[0, le_index] - le_offset
            xi = xi - Lx * torch.floor(xi / Lx)
            cx = torch.floor(xi)
            r[0, le_index] = xi - cx
            ci[0, le_index] = cx.to(torch.int64)
            if v is not None and le_dvx != 0.0:
                v[0, le_index] -= le_dvx
    # periodic wrap of the cell index (x + s < L + 1, so one subtraction suffices)
    cx = ci[0]
    cx -= Lx * (cx >= Lx)
    cy = ci[1]
    cy -= Ly * (cy >= Ly)
    cz = ci[2]
    if not walls:
        cz -= Lz * (cz >= Lz)
    else:
        cz.clamp_(0, Lz)  # layers 0..Lz; guards float rounding of ghosts at a layer's edge
    cell = cx + nx * (cy + ny * cz)
    n_cells = nx * ny * nz
    counts = torch.bincount(cell, minlength=n_cells)
    return Binning(cell=cell, r=r, n_cells=n_cells, counts=counts, le_index=le_index, le_dvx=le_dvx)


def unbin_lees_edwards(v: torch.Tensor, b: Binning):
    if b.le_index is not None and b.le_index.numel() and b.le_dvx != 0.0:
        v[0, b.le_index] += b.le_dvx


def wall_ghost_layers(cells, shift_z: float):
    """The two cut cell layers of a slit and the wall fraction of each: [(layer, z_lo, z_hi)],
    z_lo..z_hi being the part of the layer inside a wall (thesis eq. 3.16, L3260)."""
    Lz = cells[2]
    out = []
    if 0.0 < shift_z < 1.0:
        # layer 0 spans z in [-s, 1 - s): wall part [-s, 0); layer Lz spans [Lz - s, Lz + 1 - s)
        out.append((0, -shift_z, 0.0))
        out.append((Lz, float(Lz), Lz + 1.0 - shift_z))
    return out


def fill_wall_ghosts(cells, shift, n0: float, kT: float, mass: float,
                     gen: torch.Generator, dtype, device):
    """Ghost particles in the wall parts of cut cells: Poisson(n0 * wall volume) per cell,
    uniform positions in the wall part, Maxwell-Boltzmann velocities of a wall at rest
    (thesis eq. 3.16, L3260). Returns (x, v) of shape (3, Ng)."""
    Lx, Ly, _ = cells
    sx, sy, sz = (float(s) for s in shift)
    xs, vs = [], []
    for _, z_lo, z_hi in wall_ghost_layers(cells, sz):
        frac = z_hi - z_lo
        lam = torch.full((Lx * Ly,), n0 * frac, dtype=torch.float32, device=device)
        k = torch.poisson(lam, generator=gen).to(torch.int64)
        ng = int(k.sum())
        if ng == 0:
            continue
        col = torch.repeat_interleave(torch.arange(Lx * Ly, device=device), k)
        u = torch.rand(3, ng, generator=gen, dtype=dtype, device=device)
        # cell (i, j) of the layer covers x in [i - s_x, i + 1 - s_x), y likewise
        gx = (col % Lx).to(dtype) + u[0] - sx
        gy = (col // Lx).to(dtype) + u[1] - sy
        gz = z_lo + frac * u[2]
        xs.append(torch.stack([gx, gy, gz]))
        vs.append(torch.randn(3, ng, generator=gen, dtype=dtype, device=device) * (kT / mass) ** 0.5)
    if not xs:
        z = torch.zeros(3, 0, dtype=dtype, device=device)
        return z, z.clone()
    return torch.cat(xs, 1), torch.cat(vs, 1)
