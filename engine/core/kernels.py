"""Fused per-particle kernels of the step, written once as plain torch code.

Eager, each line is a separate pass over memory; with `run.compile: true` the same functions are
compiled by `torch.compile` (inductor: C++/OpenMP on CPU, Triton on CUDA) into single loops.
Kernels take one 1-D tensor per vector component ("rows" of the (3, N) layout) and per-cell
tables as lists of 1-D rows: inductor vectorises such loops well, and gathers
(`table[k].index_select(0, cell)`) and scatter sums (`out[k].index_add_(0, cell, value)`)
fuse into the same loop, so per-particle intermediates are never written to memory
(measured, L = 64, one core: AT+a sums 30 ms fused against 123 ms as rows + a (15, M)
index_add_; indexing a stacked (K, M) tensor inside a compiled function was several times
slower, hence the row lists). Random numbers come from the torch generator outside the
kernels, or from the counter-based `normal_rows` kernel (run.rng). Outputs are written into
preallocated tensors (arguments mutated in place): no large allocation per step.
"""
from __future__ import annotations

import functools
import types

import torch

from engine.core.random_numbers import normal_row, normal_rows, uniform_cells, uniform_pair, uniform_rows  # noqa: F401  (kernels: counter-based draws
from engine.rods.squirmer import rod_surface_slip_rows
from engine.rods.geometry import min_image_row
from engine.rods.coupling import rod_bounce_hits  # noqa: F401  (kernels of the rod coupling)
from engine.rods.coupling import _folded, _rigid_velocities, _rod_rows, membership_constants, rod_repair_rows
from engine.boundaries.walls import wall_bounce_hits, wall_ghost_state  # noqa: F401  (kernels of the walls)
from engine.fluid.cells import cell_rotation  # noqa: F401,E402  (kernels of the rule)
from engine.fluid.srd import unit_rows, srd_rotate  # noqa: F401,E402  (kernels of the rule)
from engine.fluid.at import at_sums, at_finish  # noqa: F401,E402  (kernels of the rule)
from engine.fluid.at_a import at_a_sums, at_a_finish  # noqa: F401,E402  (kernels of the rule)
from engine.fluid.extended import extended_planes, extended_sides, extended_side_sums, extended_cell, extended_gather, extended_sums, extended_kicks, extended_torque, extended_finish, extended_restore_sums, extended_restore_cell, extended_restore_finish  # noqa: F401,E402  (kernels of the rule)


def stream_wrap(x0, x1, x2, v0, v1, v2, dt: float, L0: float, L1: float, L2: float):
    """Free flight and periodic wrap into [0, L]: x <- (x + v dt) mod L (eq. (1) paper I)."""
    for x, v, L in ((x0, v0, L0), (x1, v1, L1), (x2, v2, L2)):
        xn = x + v * dt
        x.copy_(xn - torch.floor(xn * (1.0 / L)) * L)


def wrap_xy(x0, x1, L0: float, L1: float):
    """Fold x and y into [0, L] in one pass (slit: z is bounded by the walls)."""
    x0.copy_(x0 - torch.floor(x0 * (1.0 / L0)) * L0)
    x1.copy_(x1 - torch.floor(x1 * (1.0 / L1)) * L1)


def wall_flag(flag, z, Lz: float):
    """flag (uint8) = 1 where z left [0, Lz] (crossed a wall in the last free flight)."""
    flag.copy_(torch.where((z < 0.0) | (z > Lz), 1, 0).to(torch.uint8))


def bin_cells(x0, x1, x2, s0, s1, s2, r0, r1, r2, cell, m0: float, m1: float, m2: float,
              nx: int, nxy: int):
    """Shifted cell coordinates: c = floor(x + s) clamped to the index range [0, m] (guards float
    rounding at the edges), r = x + s - c (position inside the cell) and the linear
    extended-grid index cell = c0 + nx c1 + nxy c2 (int64)."""
    xs0, xs1, xs2 = x0 + s0, x1 + s1, x2 + s2
    c0 = torch.floor(xs0).clamp(0.0, m0)
    c1 = torch.floor(xs1).clamp(0.0, m1)
    c2 = torch.floor(xs2).clamp(0.0, m2)
    r0.copy_(xs0 - c0)
    r1.copy_(xs1 - c1)
    r2.copy_(xs2 - c2)
    cell.copy_(c0.to(torch.int64) + nx * c1.to(torch.int64) + nxy * c2.to(torch.int64))


def count_cells(counts, sr, cell, r0, r1, r2):
    """Particles per cell index (counts zeroed by the caller; a NaN position gives an
    out-of-range index, which index_add_ refuses) and, where the rule needs them (sr: 3 rows,
    else an empty list), the sums of r in the same serial loop. Kept apart from the parallel
    bin_cells loop: one loop for both was slower (benchmarks/micro_kernels.py)."""
    counts.index_add_(0, cell, torch.ones_like(r0))
    for o, val in zip(sr, (r0, r1, r2)):
        o.index_add_(0, cell, val)


def scatter_rows(out, cell, rows):
    """Per-cell sums: out[k] += rows[k] scattered by cell (lists of 1-D tensors). Row by row,
    1-D index_add_ is twice as fast as one (K, M) index_add_ along dim 1 (eager, measured)."""
    for o, val in zip(out, rows):
        o.index_add_(0, cell, val)


def gather_rows(out, cell, table):
    """out[k] = table[k][cell] (lists of 1-D tensors)."""
    for o, t in zip(out, table):
        o.copy_(t.index_select(0, cell))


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


def _min_image_rows(d0, d1, d2, L0: float, L1: float, L2: float, m0: float, m1: float, m2: float):
    """Minimum image of separation rows (m_i = 1.0 where direction i is periodic, else 0.0)."""
    return (d0 - m0 * L0 * torch.round(d0 * (1.0 / L0)), d1 - m1 * L1 * torch.round(d1 * (1.0 / L1)),
            d2 - m2 * L2 * torch.round(d2 * (1.0 / L2)))


def rod_clearance(p0, p1, p2, rod, pos, ax, L0: float, L1: float, L2: float, m0: float, m1: float,
                  m2: float, spacing: float, half_n: float, n_max: float, radius: float):
    """Distance of points from the surface of rods `rod` (per point): |x - c_k| - R with c_k the
    sphere centre nearest along the axis (negative inside the union of spheres). pos, ax: rows
    (3 lists) of the rods' centres and axes; m_i = 1.0 where direction i is periodic (minimum
    image), else 0.0; half_n = (N_sq - 1)/2, n_max = N_sq - 1 (spacing 0: one sphere)."""
    d0, d1, d2 = _min_image_rows(p0 - pos[0].index_select(0, rod), p1 - pos[1].index_select(0, rod),
                                 p2 - pos[2].index_select(0, rod), L0, L1, L2, m0, m1, m2)
    e0, e1, e2 = ax[0].index_select(0, rod), ax[1].index_select(0, rod), ax[2].index_select(0, rod)
    s = d0 * e0 + d1 * e1 + d2 * e2
    k = torch.round(s * (1.0 / max(spacing, 1e-30)) + half_n).clamp(0.0, n_max)
    sk = (k - half_n) * spacing
    r0, r1, r2 = d0 - sk * e0, d1 - sk * e1, d2 - sk * e2
    return torch.sqrt(r0 * r0 + r1 * r1 + r2 * r2) - radius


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


def rod_inside_more(clear, hit, more, x0, x1, x2, count, start, rods, pos, ax, C0: int, C1: int, C2: int,
                    L0: float, L1: float, L2: float, m0: float, m1: float, m2: float, spacing: float,
                    half_n: float, n_max: float, radius: float, K: int):
    """`rod_inside_csr` with candidates 1 .. K - 1, the pass over the points whose cell lists more."""
    rod_inside_csr(clear, hit, more, x0, x1, x2, count, start, rods, pos, ax, C0, C1, C2, L0, L1, L2, m0, m1, m2,
                   spacing, half_n, n_max, radius, 1, K)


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


def flow_field_bins(sums, counts, x0, x1, x2, v0, v1, v2, pos, e, L0: float, L1: float, L2: float,
                    m0: float, m1: float, m2: float, r_max: float, n_r: int, n_a: int, slit: bool):
    """Co-moving flow-field accumulator (engine.observables.FlowField): per fluid particle the
    minimum-image separation d from the rod centre pos (3,), the radial velocity u_r = v.d/|d|
    and the bin (r, angle) -- bulk: r = |d|, theta = angle(d, e) in [0, pi]; slit: in-plane
    rho = |d_xy|, phi = signed angle from e_xy in [0, 2 pi) (e_xy normalised by the caller).
    Sums u_r and counts into the flat (n_r n_a + 1) float64 tables; particles beyond r_max (or
    at r = 0) go to the last, discarded bin. m_i = 1.0 where direction i is periodic."""
    d0, d1, d2 = _min_image_rows(x0 - pos[0], x1 - pos[1], x2 - pos[2], L0, L1, L2, m0, m1, m2)
    if slit:
        r = torch.sqrt(d0 * d0 + d1 * d1)
        inv = 1.0 / r.clamp(min=1e-12)
        ur = (v0 * d0 + v1 * d1) * inv
        ang = torch.atan2(e[0] * d1 - e[1] * d0, e[0] * d0 + e[1] * d1)
        ang = torch.where(ang < 0.0, ang + 2.0 * 3.141592653589793, ang)
        a_scale = n_a / (2.0 * 3.141592653589793)
    else:
        r = torch.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / r.clamp(min=1e-12)
        ur = (v0 * d0 + v1 * d1 + v2 * d2) * inv
        ang = torch.arccos(((d0 * e[0] + d1 * e[1] + d2 * e[2]) * inv).clamp(-1.0, 1.0))
        a_scale = n_a / 3.141592653589793
    ir = torch.floor(r * (n_r / r_max)).clamp(0.0, n_r - 1.0)
    ia = torch.floor(ang * a_scale).clamp(0.0, n_a - 1.0)
    ok = (r < r_max) & (r > 0.0)
    k = torch.where(ok, ir * n_a + ia, float(n_r * n_a)).to(torch.int64)
    sums.index_add_(0, k, ur.to(sums.dtype))
    counts.index_add_(0, k, torch.ones_like(ur, dtype=counts.dtype))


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


def rod_ghost_impulse(out, x0, x1, x2, b0, b1, b2, a0, a1, a2, rod, pos, mass: float, L0: float, L1: float,
                      L2: float, m0: float, m1: float, m2: float):
    """Momentum and angular momentum the rod ghosts gained in the collision (eq. (3.16): handed to
    their rods): per-rod sums of m (v_after - v_before) and of arm x that, arm the minimum image of
    x - r_rod (m_i = 1.0 where direction i is periodic), into out (6 row list: P, L)."""
    d0, d1, d2 = _min_image_rows(x0 - pos[0].index_select(0, rod), x1 - pos[1].index_select(0, rod),
                                 x2 - pos[2].index_select(0, rod), L0, L1, L2, m0, m1, m2)
    p0, p1, p2 = mass * (a0 - b0), mass * (a1 - b1), mass * (a2 - b2)
    vals = (p0, p1, p2, d1 * p2 - d2 * p1, d2 * p0 - d0 * p2, d0 * p1 - d1 * p0)
    for o, val in zip(out, vals):
        o.index_add_(0, rod, val)


_NAMES = ("stream_wrap", "wrap_xy", "wall_flag", "bin_cells", "count_cells", "scatter_rows", "gather_rows",
          "normal_rows", "normal_row", "uniform_cells", "uniform_pair", "uniform_rows", "unit_rows", "srd_rotate", "at_sums", "at_finish",
          "at_a_sums", "at_a_finish", "extended_planes", "extended_sides", "extended_side_sums", "extended_cell",
          "extended_gather",
          "extended_sums", "extended_kicks", "extended_torque", "extended_finish", "extended_restore_sums", "extended_restore_cell",
          "extended_restore_finish", "rod_skin", "rod_cell_count",
          "rod_clearance", "rod_inside_first", "rod_inside_more", "cell_rotation", "flow_field_bins", "rod_cell_flags", "rod_ghost_candidates", "rod_ghost_state",
          "rod_ghost_impulse", "rod_bounce_hits", "rod_repair_pass", "wall_ghost_state", "wall_bounce_hits")


# Kernels that scatter (index_add_) into per-cell sums. Compiled for CPU, a parallel loop makes
# inductor use atomic float adds: 474 ms against 24 ms serial for AT+a's 15 sums at L = 64 on
# 2 threads (measured). They are compiled single-threaded (inductor cpp.threads = 1; no effect
# on CUDA, where Triton's atomics are fast); all other kernels use every thread. The SPLIT ones
# run one such serial part per CPU thread (engine.core.parallel_scatter).
SERIAL = ("count_cells", "scatter_rows", "at_sums", "at_a_sums", "extended_side_sums", "extended_sums",
          "extended_restore_sums",
          "rod_ghost_impulse", "rod_bounce_hits", "rod_repair_pass",
          "flow_field_bins")


@functools.lru_cache(maxsize=None)
def eager_kernels() -> types.SimpleNamespace:
    """The plain (uncompiled) kernel set, built once: the default wherever no set is passed."""
    return make_kernels(False)


# The counter-based draws (engine.core.random_numbers): Threefry's 20 rounds make each word a
# deep graph in which every value is used twice, and inductor, inlining unrealised values, visits
# it again for every use (~65 000 node visits for normal_rows: 88 s to compile on the 2.0 GHz
# AVX2 VM). Realising every value of more than 4 operations cuts that to 23.5 s with the same loop
# speed (39 ns per particle for 3 normals, one thread; the realised values stay temporaries of
# the one fused loop); measured. With 1.5 Threefry blocks per particle (random_numbers.normal_rows)
# it compiles in 11.5 s and draws in 35 ns per particle.
COUNTER_DRAWS = ("normal_rows", "normal_row", "uniform_cells", "uniform_pair", "uniform_rows")
_DRAW_OPTIONS = {"realize_opcount_threshold": 4}


def _options(name: str):
    """The inductor options of one compiled kernel (SERIAL, COUNTER_DRAWS)."""
    if name in SERIAL:
        return {"cpp.threads": 1}
    return dict(_DRAW_OPTIONS) if name in COUNTER_DRAWS else None


# The serial scatter kernels that run part by part on a multi-core CPU (engine.core.parallel_scatter):
# positions of their accumulated outputs and of their per-particle inputs.
SPLIT = {
    "count_cells": ((0, 1), (2, 3, 4, 5)),
    "scatter_rows": ((0,), (1, 2)),
    "at_sums": ((0,), (1, 2, 3, 4, 5, 6, 7)),
    "at_a_sums": ((0,), tuple(range(1, 11))),
    "extended_side_sums": ((0,), (1, 2, 3)),
}
# (extended_sums, over the particles of colliding cells only, is not split: 5.0-5.2 ms split
# against 2.3-2.6 ms in one pass at L = 64, 1.6e5 particles into 17 rows; measured)


class CompiledKernel:
    """`torch.compile(fn, dynamic=True)` whose float arguments are compiled in as constants.

    With dynamic shapes, dynamo turns every float argument into a symbolic float that each call
    wraps in a 0-d tensor: ~14 us per float and call on the 2.0 GHz VM, e.g. 205 against 94 us for
    a kernel with 8 float arguments (benchmarks/call_overhead.py; the bounce-back and ghost kernels
    take 10-16). The kernels' floats are run constants (box, dt, mass, radius), so the first call,
    which compiles, specialises them (dynamo's specialize_float); should one change later, the
    recompilation then makes it symbolic, without this patch, so values that vary never recompile
    more than once. Only the first call is patched (a patch costs ~80 us per call): a variant
    compiled later (a single-point input, a new float value) has symbolic floats. A float that
    differs between two callers of one kernel belongs in a tensor argument."""

    def __init__(self, fn, options=None):
        self.fn = torch.compile(fn, dynamic=True, options=options)
        self._first = True

    def __call__(self, *args, **kwargs):
        if self._first:
            with torch._dynamo.config.patch(specialize_float=True):
                out = self.fn(*args, **kwargs)
            self._first = False
            return out
        return self.fn(*args, **kwargs)


def make_kernels(compiled: bool = False) -> types.SimpleNamespace:
    """The kernel set: the plain functions, or the same functions through torch.compile
    (dynamic shapes, so the particle count may change between calls without recompiling).
    Compiled, the SPLIT kernels sum in one part per CPU thread (engine.core.parallel_scatter)."""
    from engine.core.parallel_scatter import SplitScatter
    fns = {name: globals()[name] for name in _NAMES}
    if compiled:
        plain = fns
        fns = {name: CompiledKernel(f, _options(name)) for name, f in plain.items()}
        for name, (outs, parts) in SPLIT.items():
            parallel = CompiledKernel(plain[name], {"cpp.threads": 1, "cpp_wrapper": True})
            fns[name] = SplitScatter(fns[name], parallel, outs, parts)
    return types.SimpleNamespace(compiled=compiled, **fns)
