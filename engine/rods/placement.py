"""Initial placement of N squirmer rods in the midplane z = Lz/2 of a Hele-Shaw slit at a
target area fraction φ = N A_rod / (Lx Ly) (paper 4, thesis L9485-L9492; physics.md sec. 3).

* φ < 0.6: random non-overlapping placement (random sequential addition): random centres
  and random in-plane orientations, tested in batches against the rods already placed and
  against the earlier candidates of the same batch, all vectorised.
* φ >= 0.6: rectangular lattice, rods along x with a random head/tail (±x̂) orientation,
  as in the papers ("parallel or anti-parallel to one of the major axes of the unit cell").

Non-overlap means every sphere-centre distance between different rods is >= 2R (WCA
contact, ``engine.rods.steric``), with the minimum image in x and y. Unreachable targets raise
:class:`InputError` naming the field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape

__all__ = ["RodPlacement", "place_rods", "LATTICE_PHI", "rod_pair_min_distance"]

LATTICE_PHI = 0.6   # random placement below, lattice at and above (thesis L9487)


@dataclass
class RodPlacement:
    position: torch.Tensor   # (N, 3) rod centres, z = Lz/2
    axis: torch.Tensor       # (N, 3) unit axes in the xy plane
    n_rods: int
    phi: float               # achieved area fraction N A_rod / (Lx Ly)
    method: str              # "random" or "lattice"


def _wrap2(dx, Lx, Ly):
    return torch.stack((dx[..., 0] - Lx * torch.round(dx[..., 0] / Lx),
                        dx[..., 1] - Ly * torch.round(dx[..., 1] / Ly)), dim=-1)


def rod_pair_min_distance(pa, ea, pb, eb, offsets, Lx, Ly):
    """Minimum sphere-centre distance between rods a[k] and b[k] (2D, (P, 2) tensors each),
    minimum image in x, y; returns (P,)."""
    xa = pa.unsqueeze(1) + offsets.view(1, -1, 1) * ea.unsqueeze(1)      # (P, N, 2)
    xb = pb.unsqueeze(1) + offsets.view(1, -1, 1) * eb.unsqueeze(1)
    d = _wrap2(xa.unsqueeze(2) - xb.unsqueeze(1), Lx, Ly)                  # (P, N, N, 2)
    return d.norm(dim=-1).flatten(1).min(dim=1).values


def _overlapping(pa, ea, pb, eb, ia, ib, offsets, Lx, Ly, reach, contact):
    """For candidate pairs (ia, ib) with COM distance < reach, which overlap (< contact)."""
    dcom = _wrap2(pa[ia] - pb[ib], Lx, Ly).norm(dim=-1)
    m = dcom < reach
    ia, ib = ia[m], ib[m]
    if ia.numel() == 0:
        return ia
    dmin = rod_pair_min_distance(pa[ia], ea[ia], pb[ib], eb[ib], offsets, Lx, Ly)
    return ia[dmin < contact]


def _random_placement(n, shape, Lx, Ly, gen, dtype, device, max_candidates):
    R = shape.radius
    contact = 2.0 * R
    reach = shape.length          # COM distance beyond which no spheres can touch
    offs = shape.interaction_offsets(dtype=dtype, device=device)
    pos = torch.zeros(0, 2, dtype=dtype, device=device)
    ax = torch.zeros(0, 2, dtype=dtype, device=device)
    tried = 0
    L = torch.tensor([Lx, Ly], dtype=dtype, device=device)
    while pos.shape[0] < n and tried < max_candidates:
        B = int(min(4096, max(256, 8 * (n - pos.shape[0]))))
        cp = torch.rand(B, 2, generator=gen, dtype=dtype, device=device) * L
        th = torch.rand(B, generator=gen, dtype=dtype, device=device) * (2 * math.pi)
        ce = torch.stack((torch.cos(th), torch.sin(th)), dim=-1)
        tried += B
        bad = torch.zeros(B, dtype=torch.bool, device=device)
        if pos.shape[0]:
            ia = torch.arange(B, device=device).repeat_interleave(pos.shape[0])
            ib = torch.arange(pos.shape[0], device=device).repeat(B)
            bad[_overlapping(cp, ce, pos, ax, ia, ib, offs, Lx, Ly, reach, contact)] = True
        # survivors within the batch: reject i if it overlaps an earlier survivor j < i
        # (conservative, vectorised)
        ok = (~bad).nonzero().squeeze(1)
        if ok.numel() > 1:
            m = ok.numel()
            ia, ib = torch.tril_indices(m, m, offset=-1, device=device)
            clash = torch.zeros(m, dtype=torch.bool, device=device)
            clash[_overlapping(cp[ok], ce[ok], cp[ok], ce[ok], ia, ib, offs, Lx, Ly, reach, contact)] = True
            ok = ok[~clash]
        ok = ok[: n - pos.shape[0]]
        pos = torch.cat((pos, cp[ok]))
        ax = torch.cat((ax, ce[ok]))
    return pos, ax, tried


def _lattice_shape(n, nx_max, ny_max, ax_len, ay_len, Lx, Ly):
    best = None
    for ny in range(1, ny_max + 1):
        nx = -(-n // ny)
        if nx > nx_max:
            continue
        gap_x = Lx / nx - ax_len
        gap_y = Ly / ny - ay_len
        key = (nx * ny - n, abs(gap_x - gap_y))
        if best is None or key < best[0]:
            best = (key, nx, ny)
    return best[1], best[2]


def place_rods(shape: RodShape, box, phi=None, n_rods=None, generator=None,
               dtype=torch.float64, device=None, lattice_from: float = LATTICE_PHI,
               max_candidates=None) -> RodPlacement:
    """Place rods in the midplane z = Lz/2 of the slit ``box`` = (Lx, Ly, Lz).

    Give the target area fraction ``phi`` (N = round(φ Lx Ly / A_rod)) or ``n_rods``.
    Random placement for φ < ``lattice_from`` (0.6), lattice with random ±x̂ above.
    ``generator``: a seeded ``torch.Generator`` (on ``device``) for reproducibility.
    ``max_candidates``: random candidates tried before giving up (default 500 N + 10⁵).
    """
    if box is None or len(box) != 3:
        raise InputError("box.cells", "three box lengths [Lx, Ly, Lz]", box)
    Lx, Ly, Lz = (float(b) for b in box)
    R, lS = shape.radius, shape.length
    A = shape.midplane_area
    if Lz < 2.0 * R:
        raise InputError("box.cells[2]", f"at least 2R = {2 * R:g} (the slit must hold a rod of radius R = {R:g})", box[2])
    if min(Lx, Ly) <= lS or min(Lx, Ly) < 4.0 * R:
        raise InputError("box.cells", f"longer than the rod (l_S = {lS:g}) and at least 4R = {4 * R:g} in x and y", [Lx, Ly])
    if n_rods is None:
        if phi is None or not math.isfinite(float(phi)) or not 0.0 < float(phi) < 1.0:
            raise InputError("rods.phi", "a number in (0, 1) (area fraction N A_rod / (Lx Ly))", phi)
        phi = float(phi)
        n = int(round(phi * Lx * Ly / A))
        if n < 1:
            raise InputError("rods.phi", f"at least one rod, >= {A / (2 * Lx * Ly):.3g} in this box", phi)
    else:
        if isinstance(n_rods, bool) or not float(n_rods).is_integer() or int(n_rods) < 1:
            raise InputError("rods.n_rods", "a whole number >= 1", n_rods)
        n = int(n_rods)
        phi = n * A / (Lx * Ly)
    gen = generator
    if gen is None:
        gen = torch.Generator(device=device if device is not None else "cpu")
        gen.manual_seed(0)
    z0 = 0.5 * Lz

    if phi >= lattice_from:
        nx_max = int(math.floor(Lx / lS + 1e-12))
        ny_max = int(math.floor(Ly / (2.0 * R) + 1e-12))
        cap = nx_max * ny_max
        if n > cap:
            raise InputError("rods.phi", f"at most {cap * A / (Lx * Ly):.4f} (rectangular lattice packing "
                             f"limit of {cap} rods of α = {shape.aspect_ratio:g} in this box)", phi)
        nx, ny = _lattice_shape(n, nx_max, ny_max, lS, 2.0 * R, Lx, Ly)
        sites = torch.randperm(nx * ny, generator=gen, device=gen.device)[:n].to(device)
        ix, iy = sites // ny, sites % ny
        x = (ix.to(dtype) + 0.5) * (Lx / nx)
        y = (iy.to(dtype) + 0.5) * (Ly / ny)
        sign = torch.randint(0, 2, (n,), generator=gen, device=gen.device).to(device=device, dtype=dtype) * 2 - 1
        pos2 = torch.stack((x, y), dim=-1)
        ax2 = torch.stack((sign, torch.zeros_like(sign)), dim=-1)
        method = "lattice"
    else:
        if max_candidates is None:
            max_candidates = 500 * n + 100_000
        pos2, ax2, tried = _random_placement(n, shape, Lx, Ly, gen, dtype, device, max_candidates)
        if pos2.shape[0] < n:
            got = pos2.shape[0] * A / (Lx * Ly)
            raise InputError("rods.phi", f"reachable by random non-overlapping placement: {tried} random "
                             f"candidates placed {pos2.shape[0]} of {n} rods (φ = {got:.3f}) for "
                             f"α = {shape.aspect_ratio:g}; lower φ, or φ >= {lattice_from} for the lattice", phi)
        method = "random"
    zcol = torch.full((n, 1), z0, dtype=dtype, device=device)
    position = torch.cat((pos2.to(dtype), zcol), dim=1)
    axis = torch.cat((ax2.to(dtype), torch.zeros_like(zcol)), dim=1)
    return RodPlacement(position, axis, n, n * A / (Lx * Ly), method)
