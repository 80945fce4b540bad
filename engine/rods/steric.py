"""Steric repulsion of squirmer rods: WCA between spheres of different rods and rods
against the slit walls, with forces, torques and potential energy (vectorised torch).

WCA, eq. (3.17), thesis L3290 (physics.md sec. 3):
    V(r) = 4ε[(σ/r)¹² − (σ/r)⁶] + ε  for r < 2^{1/6} σ, 0 otherwise,
σ = 2R / 2^{1/6}, so the cut-off r_c = 2^{1/6} σ = 2R is contact of two spheres
(thesis L3305). Forces and torques on the rods, eq. (3.18), thesis L3310-L3330:
F = −Σ_ij ∇V(r_ij), τ = −Σ_ij r_{i,c} × ∇V(r_ij), r_{i,c} = s_i ê the sphere position
relative to the rod centre (the centre of mass).

Slit walls at z = 0 and z = Lz: each sphere feels the same WCA form in its distance h to
the wall, with the cut-off at h = R (σ_w = R / 2^{1/6}), i.e. contact of the sphere with the
wall. The papers keep rods in the midplane and do not spell out a wall potential; this is
the natural choice with the same stiffness ε.

Periodic in x and y (and in z without walls), minimum image; box lengths must be at least
2 r_c = 4R in periodic directions so that at most one image of a sphere is in range.

Neighbour search: a cell list over the sphere centres (cells of edge >= r_c), built by
sorting the cell ids (``torch.argsort``) and ``bincount``; for each of the 27 (or fewer)
neighbour-cell offsets every sphere gathers the candidates of that cell in one padded
tensor op. Cost and memory are linear in the number of spheres for bounded density; no
Python loop over rods or spheres. :func:`rod_wca_bruteforce` is the O(S²) reference.

Numerics: the pair and wall terms are evaluated in float64 whatever the state dtype (the
number of sphere pairs is tiny next to the fluid), so (σ/r)¹² with ε = 10⁴-10⁶ kBT cannot
overflow for any overlap with r > 1e-20 σ; results are cast back to the input dtype. r is
*not* clamped: the minimum pair distance and the minimum wall distance are returned so that
a caller can detect overlaps (r < 2R) and unphysical states.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape, dot3, min_image

__all__ = ["StericResult", "RodWCA", "rod_wca", "rod_wca_bruteforce", "wca_energy_force",
           "sphere_centres"]

_ACC = torch.float64  # accumulation dtype of the pair terms (see module docstring)


@dataclass
class StericResult:
    """Forces (R, 3), torques (R, 3) on the rods, total potential energy (0-d), the minimum
    centre distance of spheres of different rods within the cut-off (inf if none), the
    minimum sphere-centre distance to a wall (inf without walls; negative = through the
    wall) and the number of interacting sphere pairs."""
    force: torch.Tensor
    torque: torch.Tensor
    energy: torch.Tensor
    min_pair_distance: torch.Tensor
    min_wall_distance: torch.Tensor
    n_pairs: int


def wca_energy_force(r2: torch.Tensor, epsilon: float, sigma: float):
    """WCA energy V and f = −V'(r)/r for squared distances r2 (inside the cut-off).

    eq. (3.17), thesis L3290: V = 4ε[s¹² − s⁶] + ε with s = σ/r;
    −V'(r)/r = 24ε(2 s¹² − s⁶)/r², so the force on i from j is f (x_i − x_j).
    """
    s2 = (sigma * sigma) / r2
    s6 = s2 * s2 * s2
    s12 = s6 * s6
    v = 4.0 * epsilon * (s12 - s6) + epsilon
    f = 24.0 * epsilon * (2.0 * s12 - s6) / r2
    return v, f


def sphere_centres(positions: torch.Tensor, axes: torch.Tensor, offsets: torch.Tensor):
    """Sphere centres x = r + s_k ê of all rods, shape (R, N, 3)."""
    return positions.unsqueeze(1) + offsets.view(1, -1, 1) * axes.unsqueeze(1)


def _periodic_flags(box, walls):
    return (True, True, not walls)


def _check_box(box, shape: RodShape, walls):
    if box is None or len(box) != 3:
        raise InputError("box.cells", "three box lengths [Lx, Ly, Lz]", box)
    rc = 2.0 * shape.radius
    for i, (L, per) in enumerate(zip(box, _periodic_flags(box, walls))):
        if per and float(L) < 2.0 * rc:
            raise InputError(f"box.cells[{i}]", f"at least 4R = {2 * rc:g} in a periodic direction "
                             "(minimum image of the rod spheres)", L)
    if walls and float(box[2]) < rc:
        raise InputError("box.cells[2]", f"at least 2R = {rc:g} between the slit walls", box[2])


def _min_image(dx, box, periodic):
    return min_image(dx, box, periodic)


def _cell_list_pairs(x: torch.Tensor, rod_id: torch.Tensor, box, periodic, rc: float):
    """Candidate pairs (i, j), i < j, of spheres of different rods whose cells are
    neighbours; contains every pair closer than ``rc``."""
    S = x.shape[0]
    dev = x.device
    ncell, coords, offs = [], [], []
    for d in range(3):
        L = float(box[d])
        n = max(1, int(math.floor(L / rc)))
        size = L / n
        if periodic[d]:
            xd = x[:, d] - L * torch.floor(x[:, d] / L)
            o = [-1, 0, 1] if n >= 3 else ([0, 1] if n == 2 else [0])
        else:
            xd = x[:, d]
            o = [-1, 0, 1] if n >= 2 else [0]
        c = torch.floor(xd / size).long().clamp_(0, n - 1)
        ncell.append(n)
        coords.append(c)
        offs.append(o)
    nx, ny, nz = ncell
    cid = (coords[0] * ny + coords[1]) * nz + coords[2]
    order = torch.argsort(cid)
    counts = torch.bincount(cid, minlength=nx * ny * nz)
    start = torch.cumsum(counts, 0) - counts
    maxocc = int(counts.max().item()) if S > 0 else 0
    slots = torch.arange(maxocc, device=dev)
    sphere = torch.arange(S, device=dev)
    offsets = list(itertools.product(*offs))
    # all neighbour cells of a sphere at once, in groups of offsets that keep the (S, O, maxocc)
    # tables below ~4M entries (one pass of ~20 operations instead of one per offset: a list
    # build for the 530 spheres of the small slit 5.5 -> 2.8 ms, measured)
    group = max(1, (1 << 22) // max(1, S * maxocc))
    ii, jj = [], []
    for g in range(0, len(offsets), group):
        off = torch.tensor(offsets[g:g + group], dtype=torch.int64, device=dev)        # (O, 3)
        valid = torch.ones(S, off.shape[0], dtype=torch.bool, device=dev)
        nc = []
        for d in range(3):
            c = coords[d].unsqueeze(1) + off[:, d]                                      # (S, O)
            if periodic[d]:
                c = torch.remainder(c, ncell[d])
            else:
                valid &= (c >= 0) & (c < ncell[d])
                c = c.clamp(0, ncell[d] - 1)
            nc.append(c)
        ncid = (nc[0] * ny + nc[1]) * nz + nc[2]
        ct = torch.where(valid, counts[ncid], torch.zeros_like(ncid))
        m = slots < ct.unsqueeze(-1)                                                    # (S, O, maxocc)
        j = order[(start[ncid].unsqueeze(-1) + slots)[m]]
        i = sphere.view(S, 1, 1).expand(m.shape)[m]
        keep = (i < j) & (rod_id[i] != rod_id[j])
        ii.append(i[keep])
        jj.append(j[keep])
    return torch.cat(ii), torch.cat(jj)


_PAIRS = {}


def _all_pairs(x, rod_id, nrod):
    """All pairs i < j of spheres of different rods (cached per number of rods and spheres: the
    MD substeps call this with the same rods many times)."""
    S = x.shape[0]
    key = (S, int(nrod), str(x.device))
    if key not in _PAIRS:
        if len(_PAIRS) > 16:
            _PAIRS.clear()
        i, j = torch.triu_indices(S, S, offset=1, device=x.device)
        keep = rod_id[i] != rod_id[j]
        _PAIRS[key] = (i[keep], j[keep])
    return _PAIRS[key]


def _spheres(positions, axes, shape):
    """The interacting spheres of the rods in the accumulation dtype: centres x (S, 3), levers
    r_{i,c} = s_i ê (S, 3) and the rod of each sphere (S,)."""
    nrod, dev = positions.shape[0], positions.device
    off = shape.interaction_offsets(dtype=_ACC, device=dev)
    nsph = off.shape[0]
    lever = (off.view(1, -1, 1) * axes.to(_ACC).unsqueeze(1)).reshape(-1, 3)      # r_{i,c} = s_i ê
    x = (positions.to(_ACC).unsqueeze(1)).expand(nrod, nsph, 3).reshape(-1, 3) + lever
    return x, lever, torch.arange(nrod, device=dev).repeat_interleave(nsph)


def _wca(positions, axes, shape, epsilon, box, walls, neighbour, spheres=None):
    """neighbour: "cells", "brute", or candidate pairs (i, j) that contain every pair closer
    than 2R (a Verlet list, RodWCA); spheres: _spheres(positions, axes, shape) if at hand."""
    _check_box(box, shape, walls)
    out_dtype, dev = positions.dtype, positions.device
    nrod = positions.shape[0]
    R = shape.radius
    rc = 2.0 * R
    sigma = rc / 2.0 ** (1.0 / 6.0)      # σ = 2R/2^{1/6}, thesis L3305
    eps = float(epsilon)
    periodic = _periodic_flags(box, walls)
    x, lever, rod_id = spheres if spheres is not None else _spheres(positions, axes, shape)

    if isinstance(neighbour, tuple):
        i, j = neighbour
    elif neighbour == "cells":
        i, j = _cell_list_pairs(x, rod_id, box, periodic, rc)
    elif neighbour == "brute":
        i, j = _all_pairs(x, rod_id, nrod)
    else:
        raise ValueError("neighbour must be 'cells', 'brute' or a pair list (i, j)")
    # index_select, dot3 and one nonzero: x[i] and (dx * dx).sum(-1) were about 3x and 5x slower
    # for 15300 pairs on one thread (benchmarks/micro_kernels.py), four boolean masks four nonzeros
    dx = _min_image(x.index_select(0, i) - x.index_select(0, j), box, periodic)
    r2 = dot3(dx, dx)
    near = torch.nonzero(r2 < rc * rc).squeeze(1)
    i, j = i.index_select(0, near), j.index_select(0, near)
    dx, r2 = dx.index_select(0, near), r2.index_select(0, near)
    v, f = wca_energy_force(r2, eps, sigma)
    fij = f.unsqueeze(-1) * dx                                            # force on i from j
    fs = torch.zeros_like(x)
    fs.index_add_(0, i, fij)
    fs.index_add_(0, j, -fij)
    energy = v.sum()
    inf = torch.tensor(float("inf"), dtype=_ACC, device=dev)
    min_pair = r2.min().sqrt() if r2.numel() else inf

    min_wall = inf
    if walls:
        Lz = float(box[2])
        sw = R / 2.0 ** (1.0 / 6.0)     # wall contact (cut-off) at h = R
        h0 = x[:, 2]
        h1 = Lz - x[:, 2]
        for h, sign in ((h0, 1.0), (h1, -1.0)):
            m = h < R
            vw, fw = wca_energy_force(h[m] * h[m], eps, sw)
            energy = energy + vw.sum()
            fz = torch.zeros_like(h)
            fz[m] = sign * fw * h[m]
            fs[:, 2] += fz
        if x.shape[0]:
            min_wall = torch.minimum(h0.min(), h1.min())

    force = torch.zeros(nrod, 3, dtype=_ACC, device=dev)
    force.index_add_(0, rod_id, fs)
    torque = torch.zeros(nrod, 3, dtype=_ACC, device=dev)
    torque.index_add_(0, rod_id, torch.linalg.cross(lever, fs, dim=-1))   # eq. (3.18)
    return StericResult(force.to(out_dtype), torque.to(out_dtype), energy.to(out_dtype),
                        min_pair.to(out_dtype), min_wall.to(out_dtype), int(r2.numel()))


def rod_wca(positions, axes, shape: RodShape, epsilon, box, walls=False) -> StericResult:
    """WCA forces/torques/energy of rods (centres ``positions`` (R, 3), unit axes ``axes``
    (R, 3)) in a box of lengths ``box`` = (Lx, Ly, Lz); ``walls``: slit walls at z = 0 and
    z = Lz (then z is not periodic). Cell-list neighbour search, linear in R."""
    return _wca(positions, axes, shape, epsilon, box, walls, "cells")


def rod_wca_bruteforce(positions, axes, shape: RodShape, epsilon, box, walls=False) -> StericResult:
    """Same as :func:`rod_wca` over all sphere pairs (O(S²)); the reference for tests."""
    return _wca(positions, axes, shape, epsilon, box, walls, "brute")


# Below this many spheres the all-pairs search is cheaper than building the cell list
# (measured: 180 spheres, all pairs 0.3 ms against 3.3 ms for the cell list, CPU); both give
# the same forces (tests/rods/test_steric.py).
BRUTE_FORCE_SPHERES = 384


class RodWCA:
    """WCA steric interaction as a force callback for the rigid-body integrator:
    ``RodWCA(shape, epsilon, box, walls)(positions, axes) -> StericResult``. All pairs for small
    systems (BRUTE_FORCE_SPHERES); above, a Verlet list: the cell-list candidates within
    2R + skin (skin = SKIN R) are kept and reused, and rebuilt once some sphere has moved more
    than skin / 2 since the last build, so that every pair closer than 2R is among them (the
    forces equal the cell-list and all-pairs ones; tests/rods/test_steric.py). The rods move a
    small fraction of R per MD substep, so the list lasts many steps; rebuilding it at every
    force evaluation was most of the MD time at 112 rods (828 small index ops per step)."""

    SKIN = 0.5

    def __init__(self, shape: RodShape, epsilon, box, walls=False):
        if not math.isfinite(float(epsilon)) or float(epsilon) < 0:
            raise InputError("md.epsilon", "a finite number >= 0 (WCA strength in kBT)", epsilon)
        _check_box(box, shape, walls)
        self.shape, self.epsilon, self.box, self.walls = shape, float(epsilon), tuple(float(b) for b in box), bool(walls)
        self.last = None
        self.skin = self.SKIN * shape.radius
        self._pairs = self._x_ref = None
        self.builds = 0          # Verlet-list builds so far

    def __call__(self, positions, axes) -> StericResult:
        n_spheres = positions.shape[0] * (1 if self.shape.spacing == 0.0 else self.shape.n_spheres)
        if n_spheres <= BRUTE_FORCE_SPHERES:
            self.last = _wca(positions, axes, self.shape, self.epsilon, self.box, self.walls, "brute")
            return self.last
        sph = _spheres(positions, axes, self.shape)
        x = sph[0]
        periodic = _periodic_flags(self.box, self.walls)
        stale = self._x_ref is None or self._x_ref.shape != x.shape
        if not stale:
            d = _min_image(x - self._x_ref, self.box, periodic)
            stale = bool(dot3(d, d).max() > (0.5 * self.skin) ** 2)
        if stale:
            i, j = _cell_list_pairs(x, sph[2], self.box, periodic, 2.0 * self.shape.radius + self.skin)
            # in a canonical order, so that the force sums do not depend on when the list was
            # built (a resumed run stays bit-identical to an uninterrupted one)
            order = torch.argsort(i * x.shape[0] + j)
            self._pairs = (i.index_select(0, order), j.index_select(0, order))
            self._x_ref = x.clone()
            self.builds += 1
        self.last = _wca(positions, axes, self.shape, self.epsilon, self.box, self.walls, self._pairs, spheres=sph)
        return self.last
