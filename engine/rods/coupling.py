"""Coupling of rigid squirmer rods to the MPCD fluid (thesis sec. 3.5, L3209-L3300).

- `RodOccupancy`: which rods may contain a point — a cell list of the rods' bounding boxes on
  the unit grid (CSR: per cell the rods whose box covers it), vectorised over rods and points.
- `inside_rods`: for points and candidate rods, the nearest sphere centre on the rod axis
  decides membership of the union of spheres (exact, one test per point and rod).
- `bounce_back_rods`: fluid particles that streamed into a rod are reflected at the exact
  entry point, eq. (3.15): v' = -v + 2[V + w x (x - r) + v_s(x)]; the momentum change goes to
  the rod (force and torque impulse), so fluid + rods conserve linear and angular momentum.
- `fill_rod_ghosts`: ghost particles at density n0 in the rod parts of the shifted collision
  cells, eq. (3.16): v = V + w x (x - r) + v_s(nearest surface point) + thermal noise; after
  the collision their momentum change is handed to the rods (`ghost_momentum_to_rods`).
- `repair_overlaps`: after the MD substeps, fluid particles that a moving rod now covers are
  put back on its surface and bounced off it (step 4 of the cycle, thesis L3460), with the
  momentum change handed to the rod.

Rods are (R, 3) tensors (row per rod), fluid particles (3, N) as in the rest of the engine.
Positions are periodic in x, y (and z without walls): all rod-relative vectors use the
minimum image.
"""
from __future__ import annotations

import math

import torch

from engine.core.errors import SimulationError
from engine import native
from engine.core.random_numbers import fill_normal_rows, poisson_cell_points
from engine.core.workspace import flat_rows
from engine.rods.geometry import RodShape, dot3, min_image, min_image_row, min_image_rows, nearest_sphere_index, norm3
from engine.rods.squirmer import rod_surface_slip_rows
from engine.fluid.streaming import gather_columns
from engine.core.operation import Operation
from engine.core.kernel_registry import kernel


def _min_image(d, box, periodic):
    """Minimum image of displacements d (..., 3) (geometry.min_image)."""
    return min_image(d, box, periodic)


def _columns(x, idx):
    """x[:, idx].T as (P, 3) (streaming.gather_columns, row by row)."""
    return gather_columns(x, idx).T


class RodOccupancy:
    """Cell list of rod bounding boxes on the unshifted unit grid of the box.

    `candidates(points)` returns, for points (P, 3), up to `max_per_cell` candidate rods each
    (index -1 = none) as a (P, K) tensor."""

    MARGIN = 0.5      # default margin: cells listed for a rod cover every point closer than it

    def __init__(self, positions, axes, shape: RodShape, box, periodic, margin: float = MARGIN, kernels=None):
        from engine.core.kernel_registry import EAGER
        self.k = kernels or EAGER          # engine.core.kernels: fused near/inside tests
        dev = positions.device
        self.box, self.periodic, self.margin = [float(b) for b in box], periodic, float(margin)
        self.dims = [int(round(b)) for b in box]
        Lx, Ly, Lz = self.dims
        if Lx * Ly * Lz >= 2 ** 31:          # the fused lookups index cells with int32
            raise ValueError(f"RodOccupancy: {Lx * Ly * Lz} cells (at most 2^31 - 1)")
        half = shape.half_span                              # end-sphere centres at +-half
        ext = shape.radius + margin
        # the cells [c, c + 1) that meet the open interval (min - ext, max + ext) of each rod's
        # box: the points closer than `margin` to the rod (in float64, so that an end at an
        # integer, e.g. a rod of R = 1.5 at z = 3 with margin 0.5, stays exact and symmetric; a
        # cell touching the interval only at its edge holds no such point and is not listed)
        p64, a64 = positions.double(), axes.double()
        ends = torch.stack((p64 - half * a64, p64 + half * a64))                  # (2, R, 3)
        lo = torch.floor(ends.min(0).values - ext).to(torch.int64)                 # (R, 3)
        hi = torch.ceil(ends.max(0).values + ext).to(torch.int64) - 1
        span = (hi - lo + 1)
        sx, sy, sz = (int(span[:, i].max()) if span.numel() else 1 for i in range(3))
        R = positions.shape[0]
        S = sx * sy * sz
        off = _box_offsets(sx, sy, sz, dev)                                          # (S, 3)
        # keep only cells whose centre lies within R + sqrt(3)/2 + margin of the rod's axis
        # segment (a capsule): every point inside the rod, and every point within `margin`
        # of it, lies in such a cell (kernels.rod_cell_flags)
        flag = torch.empty(R, S, dtype=torch.uint8, device=dev)
        if R:
            self.k.rod_cell_flags(flag, list(lo.T), list(span.T), list(positions.T), list(axes.T), list(off.T),
                                  float(half), shape.radius + 0.8661 + margin)
        rod_id, cells = _flagged_cells(flag, lo, off)
        valid = torch.ones(cells.shape[0], dtype=torch.bool, device=dev)
        for i, L in enumerate(self.dims):
            if periodic[i]:
                cells[:, i] = torch.remainder(cells[:, i], L)
            else:
                valid &= (cells[:, i] >= 0) & (cells[:, i] < L)
        cells, rod_id = cells[valid], rod_id[valid]
        lin = cells[:, 0] + Lx * (cells[:, 1] + Ly * cells[:, 2])
        order = torch.argsort(lin)
        lin, rod_id = lin[order], rod_id[order]
        n_cells = Lx * Ly * Lz
        self.count = torch.bincount(lin, minlength=n_cells)
        self.start = torch.cumsum(self.count, 0) - self.count
        self.rods = rod_id
        self.max_per_cell = int(self.count.max()) if self.count.numel() else 0
        # per cell, in one int32: the first listed rod, + R where the cell lists more, -1 for none
        # (kernels.rod_cell_count, rod_inside_first: one 32-bit gather instead of three of 64 bits,
        # the first membership pass 490 -> 340 us for the 3.7e4 points of the small slit, measured)
        self.n_rods = R
        first = rod_id.index_select(0, self.start.clamp(max=max(rod_id.numel() - 1, 0))) if rod_id.numel() else \
            torch.zeros(n_cells, dtype=torch.int64, device=dev)
        self.code = torch.where(self.count == 0, -1, torch.where(self.count > 1, first + R, first)).to(torch.int32)

    def cell_of(self, x):
        """Linear unshifted cell index of points x (3, P) inside the box [0, L] (x = L, which
        rounding can give, counts in the last cell)."""
        Lx, Ly, Lz = self.dims
        if Lx * Ly * Lz >= 2 ** 24 and x.dtype != torch.float64:
            x = x.double()              # the float index below must be exact
        c0 = torch.floor(x[0]).clamp_(0, Lx - 1)
        c1 = torch.floor(x[1]).clamp_(0, Ly - 1)
        c2 = torch.floor(x[2]).clamp_(0, Lz - 1)
        lin = c0.add_(c1, alpha=Lx).add_(c2, alpha=Lx * Ly)
        return lin.to(torch.int64)

    def near(self, x):
        """Indices of the points x (3, N) that lie in a cell covered by some rod box."""
        Lx, Ly, Lz = self.dims
        try:
            covered = self.k.rod_cell_count(x[0], x[1], x[2], self.code, Lx, Ly, Lz)
        except (IndexError, RuntimeError):      # a NaN position gives an invalid cell index
            raise SimulationError("a fluid position is NaN/Inf near the rods (likely cause: rods or "
                                  "fluid blew up -- too few MD substeps for rods.epsilon, or dt too large)")
        return torch.nonzero(covered).squeeze(1)

    def candidates(self, x):
        """(P, K) candidate rods of points x (3, P); -1 pads."""
        cell = self.cell_of(x)
        cnt = self.count.index_select(0, cell)
        st = self.start.index_select(0, cell)
        K = max(self.max_per_cell, 1)
        j = torch.arange(K, device=x.device)
        ok = j.unsqueeze(0) < cnt.unsqueeze(1)
        idx = (st.unsqueeze(1) + j.unsqueeze(0)).clamp(max=max(self.rods.numel() - 1, 0))
        cand = self.rods.index_select(0, idx.reshape(-1)).reshape(idx.shape) if self.rods.numel() else \
            torch.full(idx.shape, -1, dtype=torch.int64, device=x.device)
        return torch.where(ok, cand, torch.full_like(cand, -1))


def sphere_centre_of(points, rod, positions, axes, shape: RodShape, box, periodic):
    """For points (P, 3) and their rod index (P,): the nearest sphere centre (P, 3, minimum
    image relative to the point, i.e. point - centre is the short vector) and |point - centre|."""
    r = positions.index_select(0, rod)
    e = axes.index_select(0, rod)
    d = _min_image(points - r, box, periodic)                 # point relative to rod centre
    s = dot3(d, e)
    k = nearest_sphere_index(s, shape)
    sk = (k.to(points.dtype) - 0.5 * (shape.n_spheres - 1)) * (shape.spacing or 0.0)
    rel = d - sk.unsqueeze(-1) * e                              # point relative to sphere centre
    return rel, norm3(rel), d


def inside_rods(points, positions, axes, shape: RodShape, box, periodic, occupancy: RodOccupancy,
                clearance: bool = False):
    """For points (P, 3): index of the rod whose union of spheres contains the point (-1: none).
    With `clearance`, also the distance of each point from the nearest candidate rod's surface
    (min over candidates of |x - nearest sphere centre| - R; negative inside, inf without
    candidates): a rod that moves less than it cannot cover the point."""
    # rows of stride 1 (a copy only for (P, 3) points): rows of stride 3, which a single (1, 3)
    # point keeps even through .contiguous(), recompiled the kernel up to dynamo's recompile limit
    pts = points.T
    if pts.stride(-1) != 1:
        pts = pts.clone(memory_format=torch.contiguous_format)
    rod, clear = inside_rods_rows(pts[0], pts[1], pts[2], positions, axes, shape, box, periodic, occupancy)
    return (rod, clear) if clearance else rod


def membership_constants(box, periodic, shape: RodShape):
    """The float arguments of the membership kernels (kernels.rod_clearance, rod_inside_csr) after
    the cell counts: box L0..L2, periodic flags m0..m2 (1.0 = minimum image), sphere spacing,
    half_n = (N_sq - 1)/2, n_max = N_sq - 1 (spacing 0: one sphere) and R."""
    n = shape.n_spheres if shape.spacing else 1
    return (float(box[0]), float(box[1]), float(box[2]), *(1.0 if p else 0.0 for p in periodic),
            float(shape.spacing or 0.0), 0.5 * (n - 1), float(n - 1), float(shape.radius))


def inside_rods_rows(x0, x1, x2, positions, axes, shape: RodShape, box, periodic, occupancy: RodOccupancy):
    """`inside_rods` of the points with coordinate rows x0, x1, x2, in one fused pass over the
    points and their cells' candidate rods (kernels.rod_inside_first, rod_inside_more: kernels.rod_inside_csr).
    Returns (rod, clearance)."""
    P = x0.shape[0]
    rod = torch.full((P,), -1, dtype=torch.int64, device=x0.device)
    clear = torch.full((P,), float("inf"), dtype=x0.dtype, device=x0.device)
    if P == 0 or positions.shape[0] == 0 or occupancy.rods.numel() == 0:
        return rod, clear
    geo = (list(positions.T.to(x0.dtype)), list(axes.T.to(x0.dtype)), *occupancy.dims,
           *membership_constants(box, periodic, shape))
    tables = (occupancy.count, occupancy.start, occupancy.rods)
    more = torch.empty(P, dtype=torch.uint8, device=x0.device)
    K = max(occupancy.max_per_cell, 1)
    try:
        # candidate 0 for every point in one pass, then candidates 1 .. Kp - 1 in a second pass over
        # the points whose cell lists more (0.65 + 0.2 ms against 1.4 ms for 43k points of the small
        # slit in one pass over the largest count, measured). The candidate loop is unrolled when
        # compiled, so each candidate range is its own graph: Kp is K rounded up to a power of two
        # (the kernel skips candidates past a cell's count), which keeps the graphs to a few
        # instead of one per K and pass, past dynamo's recompile limit.
        occupancy.k.rod_inside_first(clear, rod, more, x0, x1, x2, occupancy.code, *geo, occupancy.n_rods)
        if K > 1:
            sub = torch.nonzero(more).squeeze(1)
            if sub.numel():
                Kp = 1 << (K - 1).bit_length()
                c_sub, r_sub = clear.index_select(0, sub), rod.index_select(0, sub)
                occupancy.k.rod_inside_more(c_sub, r_sub, more[:sub.numel()], x0.index_select(0, sub),
                                            x1.index_select(0, sub), x2.index_select(0, sub), *tables, *geo, Kp)
                clear.index_copy_(0, sub, c_sub)
                rod.index_copy_(0, sub, r_sub)
    except (IndexError, RuntimeError):      # a NaN position gives an invalid cell index
        raise SimulationError("a fluid position is NaN/Inf near the rods (likely cause: rods or "
                              "fluid blew up -- too few MD substeps for rods.epsilon, or dt too large)")
    return rod, clear


def _rod_rows(t, rod):
    """Rows (3 of H) of the per-rod vectors t (R, 3) at the rods `rod` (H,)."""
    return [t[:, k].index_select(0, rod) for k in range(3)]


def _entry_time(x_old, v, r, e, shape: RodShape, box, periodic, dt: float):
    """Time after x_old at which the straight path x_old + v t first enters the union of the
    rod's spheres (ray-sphere intersections with all N_sq spheres; the rod, centre r and axis e,
    is at rest during the streaming step). Vectors are 3 rows of the H points. Returns t in [0, dt]."""
    d0 = [min_image_row(x_old[k] - r[k], float(box[k]), periodic[k]) for k in range(3)]   # from rod centre
    a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).clamp(min=1e-30)
    tmin = None
    for off in shape.offsets_list:                    # ray-sphere intersection with each sphere
        rel = [d0[k] - off * e[k] for k in range(3)]
        b = rel[0] * v[0] + rel[1] * v[1] + rel[2] * v[2]
        c = rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2] - shape.radius ** 2
        disc = b * b - a * c
        t = (-b - torch.sqrt(disc.clamp(min=0))) / a                        # first root
        ok = (disc >= 0) & (t <= dt) & ((t >= 0) | (c <= 0))
        t = torch.where(ok, t.clamp(min=0), torch.full_like(t, float("inf")))
        tmin = t if tmin is None else torch.minimum(tmin, t)
    return torch.where(torch.isfinite(tmin), tmin, torch.zeros_like(tmin)).clamp(0, dt)


def _bounce_at(xs, vp, rod, mass, r, e, vel, omega, shape, box, periodic, dP, dL):
    """Bounce-back at surface points xs (3 rows) of rods `rod` (centres r, axes e: rows at the
    points; vel, omega (R, 3)), eq. (3.15): v' = -v + 2[V + w x (x - r) + v_s]; the momentum change
    m (v - v') and its torque about the rod centre are added to dP, dL. Returns the rows of v'."""
    d = [min_image_row(xs[k] - r[k], float(box[k]), periodic[k]) for k in range(3)]     # arm x - r
    V, w = _rod_rows(vel, rod), _rod_rows(omega, rod)
    slip = rod_surface_slip_rows(d, e, shape)
    rigid = (w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0])
    vn = [2.0 * (V[k] + rigid[k] + slip[k]) - vp[k] for k in range(3)]
    imp = [mass * (vp[k] - vn[k]) for k in range(3)]                      # momentum given to the rod
    dP.index_add_(0, rod, torch.stack(imp, 1))
    dL.index_add_(0, rod, torch.stack((d[1] * imp[2] - d[2] * imp[1], d[2] * imp[0] - d[0] * imp[2],
                                       d[0] * imp[1] - d[1] * imp[0]), 1))
    return vn


def _folded(x, box, periodic):
    """Position rows folded into the periodic box (clamped into a slit), as one (3, H) tensor."""
    return torch.stack([torch.remainder(x[k], box[k]) if periodic[k] else x[k].clamp(0.0, box[k])
                        for k in range(3)], 0)


def _rigid_velocities(momentum, angular_momentum, axis, M: float, I_perp: float, I_par: float):
    """V = P / M and w (rigid_body.angular_velocity) of the rods."""
    from engine.rods.rigid_body import angular_velocity
    return momentum / M, angular_velocity(angular_momentum, axis, I_perp, I_par)


@kernel(serial=True)
def rod_bounce_hits(x, v, idx, rod, pos, ax, P, L, M: float, I_perp: float, I_par: float, dP, dL, mass: float,
                    dt: float, box, periodic, shape: RodShape):
    """Bounce-back of the fluid particles idx (H,) found inside the rods `rod` (x, v: (3, N)),
    eq. (3.15), as one fixed-shape function (a few loops with run.compile, engine.core.kernels):
    the entry point on the particle's straight path of the last streaming step (_entry_time),
    the bounce there, the rest of dt streamed with the new velocity. The rods' momentum and
    angular-momentum changes are added to dP, dL (R, 3). Vectors of the particles are rows (3-wide
    columns compiled to masked vector loops, measured slower). Returns the new (x, v) (3, H),
    x folded into the box."""
    vel, omega = _rigid_velocities(P, L, ax, M, I_perp, I_par)
    r, e = _rod_rows(pos, rod), _rod_rows(ax, rod)
    vp = [v[k].index_select(0, idx) for k in range(3)]
    x_old = [x[k].index_select(0, idx) - vp[k] * dt for k in range(3)]
    t = _entry_time(x_old, vp, r, e, shape, box, periodic, dt)
    xc = [x_old[k] + vp[k] * t for k in range(3)]
    vn = _bounce_at(xc, vp, rod, mass, r, e, vel, omega, shape, box, periodic, dP, dL)
    return _folded([xc[k] + vn[k] * (dt - t) for k in range(3)], box, periodic), torch.stack(vn, 0)


def rod_repair_rows(xp, vp, rod, r, e, vel, omega, mass: float, eps: float, box, periodic, shape: RodShape, dP, dL):
    """The repair of points xp (3 rows; velocities vp) inside the rods `rod` (centres r, axes e:
    rows at the points) after the MD: moved radially out of their nearest sphere onto the surface
    (+eps) and bounced there, eq. (3.15) (`_bounce_at`, momentum to dP, dL).
    Returns the rows of the new x (not folded) and v."""
    d = [min_image_row(xp[k] - r[k], float(box[k]), periodic[k]) for k in range(3)]
    sk = (nearest_sphere_index(d[0] * e[0] + d[1] * e[1] + d[2] * e[2], shape).to(d[0].dtype)
          - 0.5 * (shape.n_spheres - 1)) * (shape.spacing or 0.0)
    rel = [d[k] - sk * e[k] for k in range(3)]                       # from the nearest sphere centre
    dist = torch.sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2])
    f = (shape.radius + eps) / dist.clamp(min=1e-12) - 1.0
    xn = [xp[k] + rel[k] * f for k in range(3)]
    return xn, _bounce_at(xn, vp, rod, mass, r, e, vel, omega, shape, box, periodic, dP, dL)


def _particles_in_rods(x, rods, shape, box, periodic, occupancy, near, clearance=False):
    """Indices of fluid particles (columns of x) inside some rod and their rods, testing the particles `near` (default: all in cells of the occupancy). With
    `clearance`, also (near, clearance of every near particle) as in `inside_rods`."""
    if near is None:
        near = occupancy.near(x)     # a pass over all particles in their cells' candidates was slower
    empty = near[:0]
    if near.numel() == 0:
        none = (near, torch.zeros(0, dtype=x.dtype, device=x.device))
        return (empty, empty, none) if clearance else (empty, empty)
    pts = _columns(x, near)
    res = inside_rods(pts, rods.position, rods.axis, shape, box, periodic, occupancy, clearance=clearance)
    rod, clear = res if clearance else (res, None)
    hit = torch.nonzero(rod >= 0).squeeze(1)
    if clearance:
        return near.index_select(0, hit), rod.index_select(0, hit), (near, clear)
    return near.index_select(0, hit), rod.index_select(0, hit)


def _rod_state_args(rods):
    return (rods.position, rods.axis, rods.momentum, rods.angular_momentum, float(rods.mass),
            float(rods.I_perp), float(rods.I_par))


def _store(x, v, idx, xn, vn):
    """Write moved particles (xn, vn (3, P), folded into the box) back into x, v (3, N)."""
    x.index_copy_(1, idx, xn)
    v.index_copy_(1, idx, vn)


def bounce_back_rods(x, v, mass, dt, rods, shape: RodShape, box, periodic, occupancy, near=None, out=None):
    """Reflect fluid particles (x, v: (3, N), in place) that entered rods during the last
    streaming step at the exact entry point, eq. (3.15), and stream them for the rest of dt.
    `near`: indices of the particles to test (default: those in cells of the occupancy).
    Returns (dP, dL, n, (near, clearance)): the rods' momentum and angular-momentum changes
    (R, 3), the number of bounced particles, and the tested particles with their distance from
    the nearest rod surface after the bounce (0 for the bounced ones), for `repair_overlaps`.
    `out`: buffers for the tested particles and clearances of the native pass (engine.native.rod_bounce)."""
    if occupancy.rods.numel() and native.takes(x, v):
        # the same pass in C on CPUs (engine.native.rod_bounce; rod_bounce.c)
        vel, omega = _rigid_velocities(rods.momentum, rods.angular_momentum, rods.axis, float(rods.mass),
                                       float(rods.I_perp), float(rods.I_par))
        tested, clear, n, dP, dL = native.rod_bounce(x, v, near, occupancy, rods.position, rods.axis, vel, omega,
                                                     membership_constants(box, periodic, shape), shape.offsets_list,
                                                     dt, mass, shape.B1, shape.beta, shape.chi, shape.length, out=out)
        return dP, dL, n, (tested, clear)
    dP = torch.zeros(rods.position.shape[0], 3, dtype=x.dtype, device=x.device)
    dL = torch.zeros_like(dP)
    idx, rod, (near, clear) = _particles_in_rods(x, rods, shape, box, periodic, occupancy, near,
                                                     clearance=True)
    if idx.numel() == 0:
        return dP, dL, 0, (near, clear)
    clear.masked_fill_(clear < 0, 0.0)       # the bounced particles sit next to the surface
    xn, vn = occupancy.k.rod_bounce_hits(x, v, idx, rod, *_rod_state_args(rods), dP, dL, float(mass),
                                         float(dt), tuple(float(b) for b in box), tuple(periodic), shape)
    _store(x, v, idx, xn, vn)
    return dP, dL, int(idx.numel()), (near, clear)


_OFFSETS = {}


def _box_offsets(sx, sy, sz, device):
    """The (S, 3) integer offsets (ox, oy, oz) of the cells of an sx x sy x sz box, S = sx sy sz,
    in C order (cached: the boxes of the rods' cells take few sizes)."""
    key = (sx, sy, sz, str(device))
    if key not in _OFFSETS:
        if len(_OFFSETS) > 64:
            _OFFSETS.clear()
        g = torch.meshgrid(torch.arange(sx, device=device), torch.arange(sy, device=device),
                           torch.arange(sz, device=device), indexing="ij")
        _OFFSETS[key] = torch.stack([c.reshape(-1) for c in g], 1)
    return _OFFSETS[key]


def _flagged_cells(flag, lo, off):
    """The cells that kernels.rod_cell_flags flagged (flag (R, S) over the rods' boxes of cells
    from lo (R, 3) at the offsets off (S, 3)): their rod (Q,) and integer cell (Q, 3)."""
    S = flag.shape[1]
    sel = torch.nonzero(flag.view(-1)).squeeze(1)
    rod = sel // S
    return rod, lo.index_select(0, rod) + off.index_select(0, sel - rod * S)


def fill_rod_ghosts(shift, n0, kT, mass, rods, shape: RodShape, box, periodic, gen, dtype, device, kernels=None,
                    counter_rng=None, thermal: bool = True):
    """Ghost particles in the rod parts of the shifted collision cells that the rod surface may
    cut, eq. (3.16): a Poisson process of n0 points per unit volume in each rod's capsule
    (RodShape.capsule; the rods' capsules have one volume, so random_numbers.poisson_cell_points
    draws them as equal "cells", one rod per point), kept where the union of spheres contains the
    point and the point's cell is not entirely inside the rod (kernels.rod_ghost_candidates). The
    rod parts of the cut cells are so filled at density n0, with 1.2 candidates per ghost (the
    small slit's rods; 2.9 when the points were drawn in the cut cells, measured). Cells entirely inside the
    rod hold no fluid: their ghosts would only collide among themselves and add spurious torque
    noise. Points of two overlapping rods are drawn for each, so a point counts for each rod that
    contains it. Velocities: rigid motion + slip at the nearest surface point + Maxwell-Boltzmann
    noise. Uniform and normal draws come from `counter_rng` when given (fused kernels), else from
    the torch generator. `thermal=False`: no noise (the mean velocities only, for a collision that
    draws the ghosts' thermal part, fluid.rules.Rule.ghost_noise_in_collision). Returns (x (3, G),
    v (3, G), rod index (G,))."""
    Rn = rods.position.shape[0]
    if Rn == 0:
        z = torch.zeros(3, 0, dtype=dtype, device=device)
        return z, z.clone(), torch.zeros(0, dtype=torch.int64, device=device)
    from engine.core.kernel_registry import EAGER
    kern = kernels or EAGER
    half = shape.half_span
    volume, f_cyl = shape.capsule
    # the union of spheres is at least sqrt(R^2 - (d/2)^2) thick everywhere along the inner axis:
    # a cell whose centre is within that minus half a cell diagonal of the axis segment is inside
    waist = math.sqrt(max(shape.radius ** 2 - 0.25 * (shape.spacing or 0.0) ** 2, 0.0))
    rod_of_pt, u = poisson_cell_points(Rn, n0 * volume, dtype, device, gen, kern, counter_rng)
    P = int(rod_of_pt.numel())
    n = shape.n_spheres if shape.spacing else 1
    pts = torch.empty(3, P, dtype=dtype, device=device)
    keep = torch.empty(P, dtype=torch.uint8, device=device)
    e = rods.axis
    pos_rows, ax_rows = list(rods.position.T.to(dtype)), list(e.T.to(dtype))
    kern.rod_ghost_candidates(pts[0], pts[1], pts[2], keep, rod_of_pt, u[0], u[1], u[2], shift.to(dtype).view(3),
                              pos_rows, ax_rows, float(f_cyl), float(half), float(shape.radius),
                              float(shape.spacing or 0.0), 0.5 * (n - 1), float(n - 1), waist - 0.8661)
    sel = torch.nonzero(keep).squeeze(1)
    G = int(sel.numel())
    # eq. (3.16): rigid motion at the ghost + slip of its radial projection on the surface
    # (rod_surface_slip takes x-hat from the nearest sphere centre) + thermal noise
    noise = flat_rows((3, G), dtype, device)        # rows to normal_rows as the workspace's
    if thermal:
        fill_normal_rows(noise, math.sqrt(kT / mass), gen, kern, counter_rng)
    else:
        noise.zero_()
    x_g = torch.empty(3, G, dtype=dtype, device=device)
    v_g = torch.empty(3, G, dtype=dtype, device=device)
    rod = torch.empty(G, dtype=torch.int64, device=device)
    pbox = tuple(float(box[i]) if periodic[i] else 0.0 for i in range(3))
    kern.rod_ghost_state(list(x_g), list(v_g), list(pts), sel, rod_of_pt, rod, pos_rows, ax_rows,
                         list(rods.velocity.T), list(rods.angular_velocity.T), list(noise), pbox, shape)
    return x_g, v_g, rod


def ghost_momentum_to_rods(x_g, v_before, v_after, rod, mass, rods, box, periodic, kernels=None):
    """Momentum and angular momentum the rod ghosts gained in the collision (eq. 3.16: they are
    handed to the rods), one fused pass (kernels.rod_ghost_impulse). Returns (dP, dL) (R, 3)."""
    from engine.core.kernel_registry import EAGER
    kern = kernels or EAGER
    Rn = rods.position.shape[0]
    out = torch.zeros(6, Rn, dtype=v_after.dtype, device=v_after.device)
    if native.rows_take(*x_g, *v_before, *v_after, out):      # in C on CPUs (engine.native, rod_md.c)
        native.rod_ghost_impulse(out, list(x_g), list(v_before), list(v_after), rod, rods.position, mass, box, periodic)
        return out[0:3].T.contiguous(), out[3:6].T.contiguous()
    flags = [1.0 if p else 0.0 for p in periodic]
    kern.rod_ghost_impulse(list(out.unbind(0)), x_g[0], x_g[1], x_g[2], v_before[0], v_before[1], v_before[2],
                           v_after[0], v_after[1], v_after[2], rod, list(rods.position.T.to(x_g.dtype)),
                           float(mass), float(box[0]), float(box[1]), float(box[2]), *flags)
    return out[0:3].T.contiguous(), out[3:6].T.contiguous()


def repair_overlaps(x, v, mass, rods, shape: RodShape, box, periodic, occupancy, eps=1e-4, near=None,
                    gen=None, passes=3):
    """Fluid particles inside rods after the MD substeps are moved radially out of their
    nearest sphere onto the surface (+eps) and bounced off it (eq. 3.15 at that point); the
    momentum change goes to the rod. `near` as in `bounce_back_rods`.

    Between two rods pressed together (a WCA overlap) the push out of one rod can land inside
    the other; up to `passes` passes repeat the repair, and a particle still inside after them
    is moved, with its velocity, to a random point outside all rods (momentum unchanged).
    Returns (dP, dL, n repaired, n relocated)."""
    dP = torch.zeros(rods.position.shape[0], 3, dtype=x.dtype, device=x.device)
    dL = torch.zeros_like(dP)
    if occupancy.rods.numel() == 0:
        return dP, dL, 0, 0
    if native.takes(x, v):      # the bounce-back pass's search in C (engine.native.rods_containing)
        idx, rod = native.rods_containing(x, near, occupancy, rods.position, rods.axis,
                                          membership_constants(box, periodic, shape))
    else:
        idx, rod = _particles_in_rods(x, rods, shape, box, periodic, occupancy, near)
    if idx.numel() == 0:
        return dP, dL, 0, 0
    # the passes over the particles found inside, one compiled pass per call
    # (kernels.rod_repair_pass): the push out of the nearest sphere can land in another rod
    # pressed against this one, or, from deep inside, in a neighbouring sphere of the same rod,
    # so each pass tests its particles again, and the next pass takes those still inside
    K = max(occupancy.max_per_cell, 1)
    args = (occupancy.count, occupancy.start, occupancy.rods, *_rod_state_args(rods), dP, dL, float(mass),
            float(eps), tuple(float(b) for b in box), tuple(periodic), shape, *occupancy.dims,
            1 << (K - 1).bit_length())
    total = 0
    for _ in range(int(passes)):
        xn, vn, left_rod = occupancy.k.rod_repair_pass(x, v, idx, rod, *args)
        _store(x, v, idx, xn, vn)
        total += int(idx.numel())
        still = torch.nonzero(left_rod >= 0).squeeze(1)
        idx, rod = idx.index_select(0, still), left_rod.index_select(0, still)
        if idx.numel() == 0:
            break
    left = idx
    relocated = int(left.numel())
    for _ in range(100):
        if left.numel() == 0:
            break
        lo = torch.tensor([0.0 if periodic[i] else 1e-6 for i in range(3)], dtype=x.dtype, device=x.device)
        span = torch.tensor(box, dtype=x.dtype, device=x.device) - 2 * lo
        new = lo + span * torch.rand(left.numel(), 3, generator=gen, dtype=x.dtype, device=x.device)
        x[:, left] = new.T
        ins = inside_rods(new, rods.position, rods.axis, shape, box, periodic, occupancy)
        left = left[ins >= 0]
    return dP, dL, total, relocated


def skin_pays(kT: float, mass: float, dt: float) -> bool:
    """Whether the fluid keeps clearance bounds from the rods (a Verlet skin; otherwise every
    particle in a covered cell is tested each step): where a particle's thermal path per step is
    small against the occupancy margin (the extended rule's and AT+a's time steps)."""
    return math.sqrt(3.0 * kT / mass) * dt < 0.1 * RodOccupancy.MARGIN


# ---------------------------------------------------------------- plan operations
class BounceBackRods(Operation):
    """Bounce-back with slip on the rods' union-of-spheres surface at the entry point (eq. (3.15),
    thesis L3225): each fluid particle that entered a rod this step leaves it with the rod's
    rigid velocity plus the squirmer slip, reversed relative to it; the momentum and angular
    momentum go to the rods (sim.rod_coupling.dP, dL). Buffers: the rod cell list (CSR over the
    box grid); with clearance bounds (RodCoupling.skin_on) the flags of the particles to test (N)."""
    name = "bounce_back_rods"

    def how(self):
        return ("one C pass on the CPU (engine/native/rod_bounce.c), the torch kernels on a GPU"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "bounce-back with slip on the rods' union-of-spheres surface at the entry point, eq. (3.15) thesis L3225; momentum to the rods"

    def _native(self) -> bool:
        return native.runs_for(self.scene)

    def scratch(self):
        f = self.scene.fluid
        out = {}
        if self._native():       # the native pass's output (engine.native.rod_bounce)
            out["rod_tested"] = ("tested particles (N) int64", (self.s.N,), torch.int64)
            out["rod_tested_clearance"] = ("their clearances (N)", (self.s.N,), None)
        if skin_pays(f.kT, f.mass, f.dt):
            out["rod_flag"] = ("particles whose clearance ran out (N) uint8", (self.s.N,), torch.uint8)
        return out

    def held(self):
        return {"rod cell list (CSR over the box grid)": 8 * (self.s.C_box + 2000 * self.s.R)}

    def __call__(self, sim):
        c = sim.rod_coupling
        # The occupancy (cell list of the rods, margin 0.5 a0) still covers every point within
        # 0.25 a0 of every rod (RodCoupling.refresh_occupancy).
        reach = c.refresh_occupancy()
        cap = c.occupancy.margin - reach      # farther than this from every rod not listed in its cell
        c.bounce_ref = (sim.rods.position.clone(), sim.rods.axis.clone())
        # Clearance bounds (a Verlet skin for the fluid): every particle keeps a lower bound of its
        # distance from the rod surfaces; a step lowers it by the particle's path and the rods'
        # motion (rod_skin). Only particles whose bound falls below the rods' predicted motion in
        # this step's MD are tested (exact clearance, bounce-back); the others can be neither
        # inside a rod now nor covered by one after the MD (checked in the repair). At dt = 0.1
        # nearly every bound would run out every step (RodCoupling.skin_on).
        N, dt = sim.n_fluid, self.scene.fluid.dt
        cl = c.clearance
        if not c.skin_on or cl is None or cl.shape[0] != N:
            near, c.skin = None, cap            # all particles in cells of the occupancy
        else:
            D = 2.0 * c.md_motion + 1e-3
            par = torch.tensor([dt, c.pending + c.accel_bound * dt * dt, D], dtype=sim.dtype, device=sim.device)
            flag = sim.ws.get("rod_flag", (N,), dtype=torch.uint8)
            v = sim.v_fluid
            sim.ws.k.rod_skin(cl, flag, v[0], v[1], v[2], par)
            low = torch.nonzero(flag).squeeze(1)
            covered = c.occupancy.near(gather_columns(sim.x_fluid, low))
            cl.index_fill_(0, low, cap)                 # outside the occupancy: at least cap away
            near, c.skin = low.index_select(0, covered), min(D, cap)
        out = None
        if self._native():
            out = (sim.ws.get("rod_tested", (N,), dtype=torch.int64), sim.ws.get("rod_tested_clearance", (N,)))
        dP, dL, n, c.near = bounce_back_rods(sim.x_fluid, sim.v_fluid, self.scene.fluid.mass, dt, sim.rods,
                                             c.shape, c.box, c.periodic, c.occupancy, near=near, out=out)
        tested, clear = c.near
        if not c.skin_on:
            c.clearance = None
        else:
            if near is None:
                c.clearance = torch.full((N,), cap, dtype=sim.dtype, device=sim.device)
            c.clearance.index_copy_(0, tested, torch.clamp(clear, max=cap))
        c.pending = 0.0
        c.dP += dP
        c.dL += dL
        c.stats["bounced"] += n
        c.stats["tested"] = c.stats.get("tested", 0) + int(tested.numel())


class RodGhosts(Operation):
    """Ghost particles at density n0 in the rod parts of cut collision cells, with the rod's rigid
    velocity + slip + thermal noise (eq. (3.16), thesis L3268), appended after the fluid for the
    collision. Buffer: the rod ghosts' index and pre-collision velocities (4, G)."""
    name = "rod_ghosts"

    def what(self):
        return "ghost particles at density n0 in the rod parts of cut cells, rigid velocity + slip + noise, eq. (3.16) thesis L3268"

    def held(self):
        return {"rod ghost index and pre-collision velocities (4, G)": 4 * self.s.G * self.s.isz}

    def __call__(self, sim):
        c, f = sim.rod_coupling, self.scene.fluid
        gx, gv, rod = fill_rod_ghosts(sim.shift, f.n0, f.kT, f.mass, sim.rods, c.shape, c.box, c.periodic,
                                      sim.gen, sim.dtype, sim.device, kernels=sim.ws.k,
                                      counter_rng=sim.ws.counter_rng, thermal=not sim.ghost_noise_in_collision)
        start = sim.append_ghosts(gx, gv)
        c.ghost = (start, gx, gv, rod)


class RodGhostMomentum(Operation):
    """Hand the rod ghosts' momentum and angular momentum change in the collision to their rods
    (thesis L3275; fluid + rod momentum conserved). No buffers beyond the ghosts'."""
    name = "rod_ghost_momentum"

    def how(self):
        return "the sums in C on the CPU (engine/native/rod_md.c), a torch kernel on a GPU" if native.runs_for(self.scene) else ""

    def what(self):
        return "momentum and angular momentum of the rod ghosts' collision handed to the rods (thesis L3275)"

    def __call__(self, sim):
        c = sim.rod_coupling
        start, gx, gv, rod = c.ghost
        if gx.shape[1]:
            v_after = sim.v_all[:, start:start + gx.shape[1]]
            dP, dL = ghost_momentum_to_rods(gx, gv, v_after, rod, self.scene.fluid.mass, sim.rods,
                                            c.box, c.periodic, kernels=sim.ws.k)
            c.dP += dP
            c.dL += dL
        c.ghost = None


class RepairOverlaps(Operation):
    """Put fluid particles that the rods' MD step covered back on the rods' surface, bounced as
    in BounceBackRods (thesis L3460); the momentum goes to the rods. No buffers of its own."""
    name = "repair_overlaps"

    def how(self):
        return ("the search in C on the CPU (engine/native/rod_bounce.c), the torch kernels on a GPU"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "fluid particles covered by the moved rods put back on their surface and bounced (thesis L3460)"

    def __call__(self, sim):
        c = sim.rod_coupling
        moved = c.motion(*c.bounce_ref)    # sphere-centre motion in the MD
        # motion since the occupancy was built: at most its value at the bounce-back plus the MD's
        if c.reach + moved < 0.4 and moved <= c.skin:
            # only particles tested at the bounce-back and closer to a rod surface than the rods
            # moved can now be covered (fluid positions have not changed since; the others are
            # farther than the skin)
            near_idx, clear = c.near
            near, occ = near_idx[clear < moved + 1e-6], c.occupancy
        else:               # search all particles again
            c.occupancy, c.clearance = None, None
            near, occ = None, c.build_occupancy()
        dP, dL, n, relocated = repair_overlaps(sim.x_fluid, sim.v_fluid, self.scene.fluid.mass, sim.rods,
                                               c.shape, c.box, c.periodic, occ, near=near, gen=sim.gen)
        c.stats["relocated"] = c.stats.get("relocated", 0) + relocated
        sim.rods.momentum = sim.rods.momentum + dP
        sim.rods.angular_momentum = sim.rods.angular_momentum + dL
        if sim.rod_integrator.constraint is not None:
            sim.rod_integrator.constraint.apply(sim.rods)
        c.stats["repaired"] += n
        if c.clearance is not None:
            c.clearance.index_fill_(0, near, 0.0)   # repaired (or relocated) particles: retest
            c.pending = moved
        c.md_motion = moved


@kernel
def rod_skin(cl, flag, v0, v1, v2, par):
    """Clearance bounds of the fluid particles from the rod surfaces (engine.core.simulation): after a
    streaming step every bound shrinks by the particle's own path |v| dt (+ a dt^2 / 2 under a
    body force) and by the rods' motion since it was set; flag (uint8) = 1 where the bound falls
    below the rods' predicted motion, i.e. where the particle may be or become inside a rod this
    step (uint8: a bool output made the compiled loop 9x slower, and torch.nonzero of a float flag
    is 3.5x slower than of uint8; measured, 1.3e6 particles).
    par = [dt, a dt^2 / 2 + rod motion since the last update, predicted rod motion] (a tensor, so
    that new values do not recompile the kernel)."""
    c = cl - torch.sqrt(v0 * v0 + v1 * v1 + v2 * v2) * par[0] - par[1]
    cl.copy_(c)
    flag.copy_(torch.where(c < par[2], 1, 0).to(torch.uint8))


@kernel
def rod_cell_count(x0, x1, x2, code, L0: int, L1: int, L2: int):
    """Per point, whether some rod's occupancy covers its unshifted unit cell (code >= 0: the
    int32 per-cell code of engine.rods.coupling.RodOccupancy; x = L, which rounding can give,
    counts in the last cell)."""
    # int32 cell indices (the box has < 2^31 cells, RodOccupancy): AVX2 converts floats to int32
    # in one instruction, to int64 not (0.72 against 1.05 ms per call for 9.2e4 points, measured)
    c0 = torch.floor(x0).clamp(0.0, L0 - 1.0).to(torch.int32)
    c1 = torch.floor(x1).clamp(0.0, L1 - 1.0).to(torch.int32)
    c2 = torch.floor(x2).clamp(0.0, L2 - 1.0).to(torch.int32)
    return torch.where(code.index_select(0, c0 + L0 * (c1 + L1 * c2)) >= 0, 1, 0).to(torch.uint8)


@kernel
def rod_clearance(p0, p1, p2, rod, pos, ax, L0: float, L1: float, L2: float, m0: float, m1: float,
                  m2: float, spacing: float, half_n: float, n_max: float, radius: float):
    """Distance of points from the surface of rods `rod` (per point): |x - c_k| - R with c_k the
    sphere centre nearest along the axis (negative inside the union of spheres). pos, ax: rows
    (3 lists) of the rods' centres and axes; m_i = 1.0 where direction i is periodic (minimum
    image), else 0.0; half_n = (N_sq - 1)/2, n_max = N_sq - 1 (spacing 0: one sphere)."""
    d0, d1, d2 = min_image_rows(p0 - pos[0].index_select(0, rod), p1 - pos[1].index_select(0, rod),
                                 p2 - pos[2].index_select(0, rod), L0, L1, L2, m0, m1, m2)
    e0, e1, e2 = ax[0].index_select(0, rod), ax[1].index_select(0, rod), ax[2].index_select(0, rod)
    s = d0 * e0 + d1 * e1 + d2 * e2
    k = torch.round(s * (1.0 / max(spacing, 1e-30)) + half_n).clamp(0.0, n_max)
    sk = (k - half_n) * spacing
    r0, r1, r2 = d0 - sk * e0, d1 - sk * e1, d2 - sk * e2
    return torch.sqrt(r0 * r0 + r1 * r1 + r2 * r2) - radius


@kernel
def rod_inside_csr(clear, hit, more, x0, x1, x2, count, start, rods, pos, ax, C0: int, C1: int, C2: int,
                   L0: float, L1: float, L2: float, m0: float, m1: float, m2: float, spacing: float,
                   half_n: float, n_max: float, radius: float, j0: int, K: int):
    """Membership test of points against candidates j0 .. K-1 of the rods listed for their unit
    cell, in one pass (engine.rods.coupling.RodOccupancy: per cell `count` rods from `start` in
    `rods`, C = cells per direction), merged into the values clear and hit hold on entry (inf and
    -1 before the first candidate): clear = min over the candidates of kernels.rod_clearance
    (negative inside), hit = the first listed rod that contains the point (-1: none); more
    (uint8) = 1 where the cell lists more than K rods. Called with candidate 0 for all points and
    again with the rest for the few points whose cell lists more (one candidate for ~90 % of the
    points of a dense slit: a pass over the largest count for all was 2x slower, measured)."""
    c0 = torch.floor(x0).clamp(0.0, C0 - 1.0).to(torch.int32)       # int32: as rod_cell_count
    c1 = torch.floor(x1).clamp(0.0, C1 - 1.0).to(torch.int32)
    c2 = torch.floor(x2).clamp(0.0, C2 - 1.0).to(torch.int32)
    lin = c0 + C0 * (c1 + C1 * c2)
    cnt = count.index_select(0, lin)
    st = start.index_select(0, lin)
    best = clear
    inside = hit
    last = rods.shape[0] - 1
    for j in range(j0, K):
        rod = rods.index_select(0, (st + j).clamp(0, last))
        c = rod_clearance(x0, x1, x2, rod, pos, ax, L0, L1, L2, m0, m1, m2, spacing, half_n, n_max, radius)
        c = torch.where(cnt > j, c, float("inf"))
        inside = torch.where((inside < 0) & (c < 0.0), rod, inside)
        best = torch.minimum(best, c)
    clear.copy_(best)
    hit.copy_(inside)
    more.copy_(torch.where(cnt > K, 1, 0).to(torch.uint8))


@kernel
def rod_inside_first(clear, hit, more, x0, x1, x2, code, pos, ax, C0: int, C1: int, C2: int,
                     L0: float, L1: float, L2: float, m0: float, m1: float, m2: float, spacing: float,
                     half_n: float, n_max: float, radius: float, R: int):
    """`rod_inside_csr` with candidate 0, the pass over all points, from the occupancy's int32
    per-cell code (engine.rods.coupling.RodOccupancy: the first listed rod, + R where the cell
    lists more, -1 for none): clear (inf without a rod), hit (-1: none), more = 1 where the cell
    lists more rods. The two passes are separate functions, so that each has its own compiled
    variants: dynamo looks a call's variant up among those of its function, and with both passes
    (and their single-point variants) in one list a lookup took ~100 us (measured)."""
    c0 = torch.floor(x0).clamp(0.0, C0 - 1.0).to(torch.int32)       # int32: as rod_cell_count
    c1 = torch.floor(x1).clamp(0.0, C1 - 1.0).to(torch.int32)
    c2 = torch.floor(x2).clamp(0.0, C2 - 1.0).to(torch.int32)
    cd = code.index_select(0, c0 + C0 * (c1 + C1 * c2))
    listed = cd >= 0
    rod = torch.where(cd >= R, cd - R, cd).clamp(min=0)
    c = rod_clearance(x0, x1, x2, rod, pos, ax, L0, L1, L2, m0, m1, m2, spacing, half_n, n_max, radius)
    c = torch.where(listed, c, float("inf"))
    clear.copy_(c)
    hit.copy_(torch.where(listed & (c < 0.0), rod.to(torch.int64), -1))
    more.copy_(torch.where(cd >= R, 1, 0).to(torch.uint8))


@kernel
def rod_inside_more(clear, hit, more, x0, x1, x2, count, start, rods, pos, ax, C0: int, C1: int, C2: int,
                    L0: float, L1: float, L2: float, m0: float, m1: float, m2: float, spacing: float,
                    half_n: float, n_max: float, radius: float, K: int):
    """`rod_inside_csr` with candidates 1 .. K - 1, the pass over the points whose cell lists more."""
    rod_inside_csr(clear, hit, more, x0, x1, x2, count, start, rods, pos, ax, C0, C1, C2, L0, L1, L2, m0, m1, m2,
                   spacing, half_n, n_max, radius, 1, K)


@kernel(serial=True)
def rod_repair_pass(x, v, idx, rod, count, start, rods, pos, ax, P, L, M: float, I_perp: float, I_par: float,
                    dP, dL, mass: float, eps: float, box, periodic, shape, C0: int, C1: int, C2: int, K: int):
    """One repair pass (engine.rods.coupling.repair_overlaps) over the fluid particles idx (H,)
    found inside the rods `rod`: each is moved out of its rod's nearest sphere and bounced
    (coupling.rod_repair_rows; the rods' momentum changes go to dP, dL), then tested again
    against the candidates 0 .. K - 1 of its cell (rod_inside_csr with the occupancy's count,
    start, rods), so that the caller can repeat the pass for a push into a neighbouring rod or
    sphere. Returns the new (x, v) (3, H), folded into the box, and the rod that still contains
    each point (-1: none). One pass per call: the three passes unrolled into one function took
    160 s to compile for the first variant (measured), for ~13 particles a step in the small slit,
    and the second pass is rarely needed."""
    vel, omega = _rigid_velocities(P, L, ax, M, I_perp, I_par)
    xp = [x[k].index_select(0, idx) for k in range(3)]
    vp = [v[k].index_select(0, idx) for k in range(3)]
    dt_ = xp[0].dtype
    pos_rows, ax_rows = [pos[:, k].to(dt_) for k in range(3)], [ax[:, k].to(dt_) for k in range(3)]
    xn, vn = rod_repair_rows(xp, vp, rod, _rod_rows(pos, rod), _rod_rows(ax, rod), vel, omega, mass, eps, box,
                             periodic, shape, dP, dL)
    xn = _folded(xn, box, periodic)
    clear = torch.full_like(xn[0], float("inf"))
    left = torch.full_like(rod, -1)
    more = torch.empty(rod.shape, dtype=torch.uint8, device=x.device)
    rod_inside_csr(clear, left, more, xn[0], xn[1], xn[2], count, start, rods, pos_rows, ax_rows, C0, C1, C2,
                   *membership_constants(box, periodic, shape), 0, K)
    return xn, torch.stack(vn, 0), left


@kernel
def rod_cell_flags(flag, lo, span, pos, ax, off, half: float, r_out: float):
    """Cells of the rods' cell list (engine.rods.coupling.RodOccupancy): flag (uint8, (R, S)) = 1
    where cell lo[rod] + off[slot] of the rod's box of unit cells lies inside the box (off < span)
    and its centre is within r_out of the rod's axis segment (centre +- half e). lo, span, pos, ax:
    rows (3 lists of R) per rod; off: rows (3 lists of S) of the offsets of the S = sx sy sz cells
    of the largest box (a broadcast over rods x slots: no integer division per slot)."""
    valid = None
    q = []
    for k in range(3):
        o = off[k].unsqueeze(0)
        ok = o < span[k].unsqueeze(1)
        valid = ok if valid is None else valid & ok
        q.append((lo[k].unsqueeze(1) + o).to(pos[k].dtype) + 0.5 - pos[k].unsqueeze(1))
    e0, e1, e2 = ax[0].unsqueeze(1), ax[1].unsqueeze(1), ax[2].unsqueeze(1)
    t = (q[0] * e0 + q[1] * e1 + q[2] * e2).clamp(-half, half)
    q0, q1, q2 = q[0] - t * e0, q[1] - t * e1, q[2] - t * e2
    dist = torch.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    flag.copy_(torch.where(valid & (dist < r_out), 1, 0).to(torch.uint8))


@kernel
def rod_ghost_candidates(p0, p1, p2, keep, rod, u0, u1, u2, s, pos, ax, f_cyl: float, half: float, radius: float,
                         spacing: float, half_n: float, n_max: float, r_core: float):
    """Candidate ghosts (eq. (3.16)) uniform in the capsule of their rod `rod` (the cylinder of
    radius R around the axis segment centre +- half e, and the two hemispheres on its ends; a
    fraction f_cyl of its volume is the cylinder), from the uniform numbers u in [0, 1): u0 picks
    the part and the axial place, u1 the radius, u2 the angle. Lab-frame positions (not folded)
    into p; keep (uint8) = 1 where the point lies in the union of spheres (nearest sphere centre
    along the axis within R, as kernels.rod_clearance) and its shifted cell (grid shift s (3,)) is
    not entirely inside the rod, i.e. the cell's centre is farther than r_core from the axis
    segment. pos, ax: rows (3 lists) of the rods' centres and axes."""
    e0, e1, e2 = ax[0].index_select(0, rod), ax[1].index_select(0, rod), ax[2].index_select(0, rod)
    c0, c1, c2 = pos[0].index_select(0, rod), pos[1].index_select(0, rod), pos[2].index_select(0, rod)
    # an orthonormal pair (b, e x b) normal to e: b from x-hat (y-hat where e is close to x-hat)
    use_x = torch.abs(e0) < 0.9
    a0, a1 = torch.where(use_x, 1.0, 0.0), torch.where(use_x, 0.0, 1.0)
    ae = a0 * e0 + a1 * e1
    b0, b1, b2 = a0 - ae * e0, a1 - ae * e1, -ae * e2
    inv = 1.0 / torch.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    b0, b1, b2 = b0 * inv, b1 * inv, b2 * inv
    n0, n1, n2 = e1 * b2 - e2 * b1, e2 * b0 - e0 * b2, e0 * b1 - e1 * b0
    cyl = u0 < f_cyl
    # cylinder: axial place uniform on the segment, radius R sqrt(u1); hemispheres: a ball point
    # (radius R w^(1/3), cos(theta) = 2 u1 - 1) moved to the end on its side
    w = ((u0 - f_cyl) / max(1.0 - f_cyl, 1e-30)).clamp(0.0, 1.0)
    rb = radius * torch.pow(w, 1.0 / 3.0)
    ct = 2.0 * u1 - 1.0
    ab = rb * ct
    t = torch.where(cyl, (u0 / max(f_cyl, 1e-30) - 0.5) * (2.0 * half), ab + torch.where(ab >= 0.0, half, -half))
    rho = torch.where(cyl, radius * torch.sqrt(u1), rb * torch.sqrt((1.0 - ct * ct).clamp(min=0.0)))
    phi = 6.283185307179586 * u2
    q1, q2 = rho * torch.cos(phi), rho * torch.sin(phi)
    x0 = c0 + t * e0 + q1 * b0 + q2 * n0
    x1 = c1 + t * e1 + q1 * b1 + q2 * n1
    x2 = c2 + t * e2 + q1 * b2 + q2 * n2
    p0.copy_(x0)
    p1.copy_(x1)
    p2.copy_(x2)
    k = torch.round(t * (1.0 / max(spacing, 1e-30)) + half_n).clamp(0.0, n_max)
    dt = t - (k - half_n) * spacing
    inside = dt * dt + rho * rho < radius * radius
    # the centre of the point's shifted cell, from the rod centre, and its distance from the axis segment
    g0 = torch.floor(x0 + s[0]) + (0.5 - s[0]) - c0
    g1 = torch.floor(x1 + s[1]) + (0.5 - s[1]) - c1
    g2 = torch.floor(x2 + s[2]) + (0.5 - s[2]) - c2
    tc = (g0 * e0 + g1 * e1 + g2 * e2).clamp(-half, half)
    h0, h1, h2 = g0 - tc * e0, g1 - tc * e1, g2 - tc * e2
    keep.copy_(torch.where(inside & (h0 * h0 + h1 * h1 + h2 * h2 > r_core * abs(r_core)), 1, 0).to(torch.uint8))


@kernel
def rod_ghost_state(x, v, pts, sel, rod, rod_out, pos, axes, vel, omega, noise, box, shape):
    """Kept ghosts (eq. (3.16)): the candidates `sel` (G,) of the points pts (rods `rod`), their
    rods into rod_out (G,), positions folded into the periodic box (box[i] = 0: not periodic),
    velocities = rigid motion of the rod at the ghost + the slip of its radial projection on the
    surface (engine.rods.squirmer.rod_surface_slip_rows) + thermal noise (G); written into x, v.
    Every vector is 3 rows: x, v, noise of the G ghosts, pts of the candidates, pos, axes, vel,
    omega of the rods (gathered by the ghosts' rods); (G, 3) columns compiled to 3-wide masked
    vector loops, 3x slower (measured)."""
    r = rod.index_select(0, sel)
    rod_out.copy_(r)
    d, e, w, u, p = [], [], [], [], []
    for i in range(3):
        p.append(pts[i].index_select(0, sel))
        d.append(min_image_row(p[i] - pos[i].index_select(0, r), box[i], bool(box[i])))
        e.append(axes[i].index_select(0, r))
        w.append(omega[i].index_select(0, r))
        u.append(vel[i].index_select(0, r))
    slip = rod_surface_slip_rows(d, e, shape)
    rigid = (w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0])   # w x d
    for i in range(3):
        v[i].copy_(u[i] + rigid[i] + slip[i] + noise[i])
        xi = p[i]
        x[i].copy_(xi - box[i] * torch.floor(xi * (1.0 / box[i])) if box[i] else xi)


@kernel(serial=True)
def rod_ghost_impulse(out, x0, x1, x2, b0, b1, b2, a0, a1, a2, rod, pos, mass: float, L0: float, L1: float,
                      L2: float, m0: float, m1: float, m2: float):
    """Momentum and angular momentum the rod ghosts gained in the collision (eq. (3.16): handed to
    their rods): per-rod sums of m (v_after - v_before) and of arm x that, arm the minimum image of
    x - r_rod (m_i = 1.0 where direction i is periodic), into out (6 row list: P, L)."""
    d0, d1, d2 = min_image_rows(x0 - pos[0].index_select(0, rod), x1 - pos[1].index_select(0, rod),
                                 x2 - pos[2].index_select(0, rod), L0, L1, L2, m0, m1, m2)
    p0, p1, p2 = mass * (a0 - b0), mass * (a1 - b1), mass * (a2 - b2)
    vals = (p0, p1, p2, d1 * p2 - d2 * p1, d2 * p0 - d0 * p2, d0 * p1 - d1 * p0)
    for o, val in zip(out, vals):
        o.index_add_(0, rod, val)
