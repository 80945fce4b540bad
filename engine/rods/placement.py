"""Initial placement of N squirmer rods in the midplane z = Lz/2 of a Hele-Shaw slit at a
target area fraction φ = N A_rod / (Lx Ly) (paper 4, thesis L9485-L9492; physics.md sec. 3).

* φ < 0.6: random non-overlapping placement (random sequential addition): random centres
  and random in-plane orientations, tested in batches against the rods already placed and
  against the earlier candidates of the same batch, all vectorised.
* φ >= 0.6: rectangular lattice, rods along x with a random head/tail (±x̂) orientation,
  as in the papers ("parallel or anti-parallel to one of the major axes of the unit cell").
* ``method="random"`` at any φ: a disordered start. Where random sequential addition cannot
  reach φ (its jamming limit is ~0.5 for these rods), the rods are placed at random at
  φ_start = 0.35 in a box enlarged by √(φ/φ_start) and compressed affinely to the real box in
  small steps, each followed by a relaxation of the sphere overlaps (rigid-rod steepest descent
  on the harmonic overlap energy), as in Lubachevsky–Stillinger compressions of hard particles.
  Positions and in-plane orientations stay random; no lattice is imprinted.

Non-overlap means every sphere-centre distance between different rods is >= 2R (WCA
contact, ``engine.rods.steric``), with the minimum image in x and y. Unreachable targets raise
:class:`InputError` naming the field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape, min_image

__all__ = ["RodPlacement", "place_rods", "LATTICE_PHI", "PLACEMENTS", "rod_pair_min_distance"]

LATTICE_PHI = 0.6   # random placement below, lattice at and above (thesis L9487)
PLACEMENTS = ("auto", "lattice", "random")


@dataclass
class RodPlacement:
    position: torch.Tensor   # (N, 3) rod centres, z = Lz/2
    axis: torch.Tensor       # (N, 3) unit axes in the xy plane
    n_rods: int
    phi: float               # achieved area fraction N A_rod / (Lx Ly)
    method: str              # "random", "lattice" or "compressed" (random, then compressed)


def _wrap2(dx, Lx, Ly):
    """In-plane minimum image (x, y) of displacements dx (..., 2 or 3) (geometry.min_image)."""
    return min_image(dx[..., :2], (Lx, Ly))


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


def _relax_overlaps(pos, ax, offs, Lx, Ly, contact, reach, iterations, tol):
    """Rigid-rod steepest descent on U = ½ Σ (contact − d)² over overlapping sphere pairs of
    different rods (minimum image), each rod's step its force and torque over the stiffness of
    the overlaps it sits in; returns positions, axes and the largest overlap left (in units of
    contact)."""
    n = pos.shape[0]
    ia, ib = torch.triu_indices(n, n, offset=1, device=pos.device)
    worst = float("inf")
    for it in range(iterations):
        if it % 10 == 0:           # candidate rod pairs, refreshed as the rods move
            near = _wrap2(pos[ia] - pos[ib], Lx, Ly).norm(dim=-1) < reach + 0.5 * contact
            pa_i, pb_i = ia[near], ib[near]
        xa = pos[pa_i].unsqueeze(1) + offs.view(1, -1, 1) * ax[pa_i].unsqueeze(1)     # (P, m, 2)
        xb = pos[pb_i].unsqueeze(1) + offs.view(1, -1, 1) * ax[pb_i].unsqueeze(1)
        d = _wrap2(xa.unsqueeze(2) - xb.unsqueeze(1), Lx, Ly)                          # (P, m, m, 2)
        r = d.norm(dim=-1).clamp_min(1e-9)
        overlap = (contact - r).clamp_min(0.0)
        worst = float(overlap.max()) / contact if overlap.numel() else 0.0
        if worst < tol:
            break
        f = (overlap / r).unsqueeze(-1) * d                  # push a away from b, (P, m, m, 2)
        fa = f.sum(dim=2)                                     # on a's spheres (P, m, 2)
        fb = -f.sum(dim=1)                                    # on b's spheres
        force = torch.zeros_like(pos).index_add_(0, pa_i, fa.sum(1)).index_add_(0, pb_i, fb.sum(1))
        arm_a = offs.view(1, -1, 1) * ax[pa_i].unsqueeze(1)
        arm_b = offs.view(1, -1, 1) * ax[pb_i].unsqueeze(1)
        tq = torch.zeros(n, dtype=pos.dtype, device=pos.device)
        tq.index_add_(0, pa_i, (arm_a[..., 0] * fa[..., 1] - arm_a[..., 1] * fa[..., 0]).sum(1))
        tq.index_add_(0, pb_i, (arm_b[..., 0] * fb[..., 1] - arm_b[..., 1] * fb[..., 0]).sum(1))
        # each rod's step is its force over its number of overlapping sphere pairs (the stiffness
        # of the harmonic overlaps it sits in), so that many-sphere contacts do not overshoot
        touching = (overlap > 0).to(pos.dtype)
        k = torch.zeros(n, dtype=pos.dtype, device=pos.device)
        k.index_add_(0, pa_i, touching.sum((1, 2))).index_add_(0, pb_i, touching.sum((1, 2)))
        k_rot = torch.zeros(n, dtype=pos.dtype, device=pos.device)
        k_rot.index_add_(0, pa_i, (touching.sum(2) * offs.view(1, -1) ** 2).sum(1))
        k_rot.index_add_(0, pb_i, (touching.sum(1) * offs.view(1, -1) ** 2).sum(1))
        pos = pos + 0.5 * force / k.clamp_min(1.0).unsqueeze(1)
        dth = 0.5 * tq / k_rot.clamp_min(1.0)
        c, s_ = torch.cos(dth), torch.sin(dth)
        ax = torch.stack((c * ax[:, 0] - s_ * ax[:, 1], s_ * ax[:, 0] + c * ax[:, 1]), dim=-1)
        ax = ax / ax.norm(dim=-1, keepdim=True)
        pos = torch.remainder(pos, torch.tensor([Lx, Ly], dtype=pos.dtype, device=pos.device))
    return pos, ax, worst


COMPRESSION_PHI_START = 0.35    # random sequential addition reaches it for every α of the papers
COMPRESSION_STEP = 0.01         # relative change of the box edge per compression stage


def _compressed_placement(n, shape, Lx, Ly, phi, gen, dtype, device, max_candidates):
    """Random placement at φ_start in an enlarged box, then affine compression with overlap
    relaxation after every stage (module docstring). Returns positions, axes, and the number of
    random candidates tried (0 placed means the compression jammed)."""
    scale = math.sqrt(phi / COMPRESSION_PHI_START)
    pos, ax, tried = _random_placement(n, shape, Lx * scale, Ly * scale, gen, dtype, device, max_candidates)
    if pos.shape[0] < n:
        return pos, ax, tried
    offs = shape.interaction_offsets(dtype=dtype, device=device)
    contact = 2.0 * shape.radius * (1.0 + 1e-3)     # a hair above contact: the WCA start stays finite
    n_stages = int(math.ceil(math.log(scale) / math.log1p(COMPRESSION_STEP)))
    for k in range(1, n_stages + 1):
        s_old = scale ** (1.0 - (k - 1) / n_stages)
        s_new = scale ** (1.0 - k / n_stages)
        pos = pos * (s_new / s_old)
        pos, ax, worst = _relax_overlaps(pos, ax, offs, Lx * s_new, Ly * s_new, contact, shape.length,
                                         iterations=400 if k < n_stages else 20000, tol=1e-4)
        if worst > 0.01:          # overlaps that one stage cannot relax: the packing has jammed
            break
    if worst >= 1e-4:
        return pos[:0], ax[:0], tried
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
               max_candidates=None, method: str = "auto") -> RodPlacement:
    """Place rods in the midplane z = Lz/2 of the slit ``box`` = (Lx, Ly, Lz).

    Give the target area fraction ``phi`` (N = round(φ Lx Ly / A_rod)) or ``n_rods``.
    ``method``: ``auto`` (the papers': random placement for φ < ``lattice_from`` (0.6), lattice
    with random ±x̂ above), ``lattice``, or ``random`` (random at any φ, compressed where random
    sequential addition cannot reach φ; module docstring).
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
    if method not in PLACEMENTS:
        raise InputError("rods.placement", "one of " + ", ".join(PLACEMENTS), method)
    if max_candidates is None:
        max_candidates = 500 * n + 100_000

    if method == "lattice" or (method == "auto" and phi >= lattice_from):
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
    elif method == "random" and phi > COMPRESSION_PHI_START:
        # in double precision: overlaps are relaxed to 1e-4 of the contact distance
        pos2, ax2, tried = _compressed_placement(n, shape, Lx, Ly, phi, gen, torch.float64, device, max_candidates)
        if pos2.shape[0] < n:
            raise InputError("rods.phi", f"reachable by a random start: the compression from φ = "
                             f"{COMPRESSION_PHI_START} jammed before φ = {phi:.3f} for α = {shape.aspect_ratio:g}; "
                             f"lower φ, or rods.placement lattice", phi)
        method = "compressed"
    else:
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
