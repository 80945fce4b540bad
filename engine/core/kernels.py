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

from engine.core.random_numbers import normal_row, normal_rows, uniform_pair, uniform_rows  # noqa: F401  (kernels: counter-based draws
from engine.rods.squirmer import rod_surface_slip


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


def unit_rows(a0, a1, a2):
    """Normalise per-cell random vectors in place (SRD rotation axes)."""
    inv = torch.rsqrt((a0 * a0 + a1 * a1 + a2 * a2).clamp(min=1e-30))
    a0.mul_(inv)
    a1.mul_(inv)
    a2.mul_(inv)


def srd_rotate(v0, v1, v2, cell, u, n, cos_a: float, sin_a: float):
    """SRD, eq. (3.2): v <- u + R(n, alpha)(v - u) by Rodrigues' formula; u (mean velocity) and
    n (rotation axis) are per-cell tables (3 row lists), gathered by cell."""
    u0, u1, u2 = (t.index_select(0, cell) for t in u)
    n0, n1, n2 = (t.index_select(0, cell) for t in n)
    w0, w1, w2 = v0 - u0, v1 - u1, v2 - u2
    d = (n0 * w0 + n1 * w1 + n2 * w2) * (1.0 - cos_a)
    v0.copy_(u0 + w0 * cos_a + (n1 * w2 - n2 * w1) * sin_a + n0 * d)
    v1.copy_(u1 + w1 * cos_a + (n2 * w0 - n0 * w2) * sin_a + n1 * d)
    v2.copy_(u2 + w2 * cos_a + (n0 * w1 - n1 * w0) * sin_a + n2 * d)


def at_sums(out, cell, v0, v1, v2, d0, d1, d2):
    """MPCD-AT: per-cell sums of w = v - dv into out (3 row list)."""
    for o, val in zip(out, (v0 - d0, v1 - d1, v2 - d2)):
        o.index_add_(0, cell, val)


def at_finish(v0, v1, v2, d0, d1, d2, cell, mean):
    """MPCD-AT: v <- dv + <v - dv>_cell, mean a per-cell table (3 row list)."""
    v0.copy_(d0 + mean[0].index_select(0, cell))
    v1.copy_(d1 + mean[1].index_select(0, cell))
    v2.copy_(d2 + mean[2].index_select(0, cell))


def at_a_sums(out, cell, r0, r1, r2, v0, v1, v2, d0, d1, d2):
    """MPCD-AT+a: per-cell sums of [r (3), r_i r_j (xx, yy, zz, xy, xz, yz), w = v - dv (3),
    r x w (3)] into out (15 row list). Fused, the rows are never written to memory."""
    w0, w1, w2 = v0 - d0, v1 - d1, v2 - d2
    vals = (r0, r1, r2, r0 * r0, r1 * r1, r2 * r2, r0 * r1, r0 * r2, r1 * r2, w0, w1, w2,
            r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0)
    for o, val in zip(out, vals):
        o.index_add_(0, cell, val)


def at_a_finish(v0, v1, v2, d0, d1, d2, r0, r1, r2, cell, g):
    """MPCD-AT+a: v <- dv + W + omega x (r - x_xi); g = per-cell table [W, omega, x_xi]
    (9 row list), gathered by cell."""
    W0, W1, W2, o0, o1, o2, x0, x1, x2 = (t.index_select(0, cell) for t in g)
    c0, c1, c2 = r0 - x0, r1 - x1, r2 - x2
    v0.copy_(d0 + W0 + (o1 * c2 - o2 * c1))
    v1.copy_(d1 + W1 + (o2 * c0 - o0 * c2))
    v2.copy_(d2 + W2 + (o0 * c1 - o1 * c0))


def extended_planes(e0, e1, e2, xcn, u, d0, d1, d2, s0, s1, s2, n):
    """Per cell the collision plane of the extended rule: the normal e = d[kf] out of the 13
    directions d, kf = floor(13 u) for the cell's uniform draw u, and xcn = e . x_xi, the plane's
    offset through the centre of mass x_xi = (sum r) / n (s: sums of r, n: particles per cell)."""
    k = (u * 13.0).floor().clamp(max=12.0).to(torch.int64)
    a0, a1, a2 = d0.index_select(0, k), d1.index_select(0, k), d2.index_select(0, k)
    e0.copy_(a0)
    e1.copy_(a1)
    e2.copy_(a2)
    xcn.copy_((a0 * s0 + a1 * s1 + a2 * s2) / n.clamp(min=1.0))


def extended_sides(inA, wn, cell, r0, r1, r2, v0, v1, v2, n, xcn):
    """Per particle the normal velocity w_n = n . v and the half relative to the plane through
    the cell's centre of mass: inA = 1.0 where n . r > n . x_xi (half A), else 0.0 (a float flag:
    a bool output made the compiled loop scalar). n (plane normal, 3 row list) and xcn = n . x_xi
    are per-cell tables gathered by cell (three float rows: a lookup of the direction number in
    the 13 normals inside the loop was 2.5x slower, measured)."""
    n0, n1, n2 = (t.index_select(0, cell) for t in n)
    p = n0 * r0 + n1 * r1 + n2 * r2
    inA.copy_(torch.where(p > xcn.index_select(0, cell), 1.0, 0.0).to(p.dtype))
    wn.copy_(n0 * v0 + n1 * v1 + n2 * v2)


def extended_side_sums(out, cell, inA, wn):
    """Per-cell sums of [inA, inA w_n, w_n] (particles and normal momentum of half A, and of the
    cell). Kept apart from extended_sides: a compiled loop with gathers and scatter sums ran
    1.5x slower than the two loops (measured)."""
    out[0].index_add_(0, cell, inA)
    out[1].index_add_(0, cell, inA * wn)
    out[2].index_add_(0, cell, wn)


def extended_cell(n, nA, WA, W, u, phys, c: float, bounded: bool):
    """Per-cell part of the extended rule (paper I eqs. (3), (5)-(7)): mean normal velocity
    un = n.u (W = sum w_n), relative mean normal velocities vA, vB of the halves, collision
    probability p(du = vB - vA) (eq. (5): bounded 1 - exp(-c du nA nB), or linear), chi = u < p
    for the uniform draw u, and the normal velocity a particle of half h takes before its own
    draw: un + (nB/nA) vB in A, un + (nA/nB) vA in B (eq. (7)). chi as uint8, and chi of the
    physical cells only (phys: uint8 mask), which get the slots of the colliding cells (a uint8
    output keeps the loop vectorised; a bool output made compiled loops scalar)."""
    nn = n.clamp(min=1.0)
    nB = n - nA
    un = W / nn
    vA = torch.where(nA > 0, WA / nA.clamp(min=1.0) - un, torch.zeros_like(un))
    vB = torch.where(nB > 0, (W - WA) / nB.clamp(min=1.0) - un, torch.zeros_like(un))
    rate = c * (vB - vA).clamp(min=0.0) * nA * nB
    p = -torch.expm1(-rate) if bounded else rate.clamp(max=1.0)
    chi = torch.where(u < p, 1, 0).to(torch.uint8)
    return chi, chi * phys, un + nB / nA.clamp(min=1.0) * vB, un + nA / nB.clamp(min=1.0) * vA


def extended_gather(cs, ins, wns, rs0, rs1, rs2, idx, cell, slot, inA, wn, r0, r1, r2):
    """The particles of colliding cells (indices idx): their cell's slot in the list of colliding
    cells, half flag, w_n and r."""
    cs.copy_(slot.index_select(0, cell.index_select(0, idx)))
    ins.copy_(inA.index_select(0, idx))
    wns.copy_(wn.index_select(0, idx))
    rs0.copy_(r0.index_select(0, idx))
    rs1.copy_(r1.index_select(0, idx))
    rs2.copy_(r2.index_select(0, idx))


def extended_sums(out, cs, ins, wns, mb, rs0, rs1, rs2, angular: bool):
    """Per-cell sums over the particles of colliding cells: [dv_MB over half A, dv_MB] (eq. (8))
    and, for the angular-momentum correction, [r (3), r_i r_j (xx, yy, zz, xy, xz, yz), r over
    half A (3), r (dv_MB - w_n) (3)] (17 rows in all)."""
    vals = (ins * mb, mb)
    if angular:
        q = mb - wns
        vals = vals + (rs0, rs1, rs2, rs0 * rs0, rs1 * rs1, rs2 * rs2, rs0 * rs1, rs0 * rs2, rs1 * rs2,
                       ins * rs0, ins * rs1, ins * rs2, rs0 * q, rs1 * q, rs2 * q)
    for o, val in zip(out, vals):
        o.index_add_(0, cs, val)


def extended_kicks(gA, gB, n, nA, MA, M):
    """New normal velocity of half h without the particle's own draw (eqs. (7)-(8)):
    h = g_h - <dv_MB>_h."""
    nB = n - nA
    return gA - MA / nA.clamp(min=1.0), gB - (M - MA) / nB.clamp(min=1.0)


def extended_torque(hA, hB, nA, n, sr0, sr1, sr2, sa0, sa1, sa2, rq0, rq1, rq2, W, M, e0, e1, e2):
    """Angular momentum of the normal kicks of a colliding cell about the cell corner (second line
    of eq. (2), paper I): dw_i = h_half + dv_MB,i - w_n,i, so S = sum r dw = hA sum_A r + hB sum_B r
    + sum r (dv_MB - w_n) and D = sum dw (zero up to round-off); l = S x e, w = D e (e the plane
    normal) for kernels.cell_rotation, which takes L about the centre of mass as l - x_xi x w."""
    s0 = hA * sa0 + hB * (sr0 - sa0) + rq0
    s1 = hA * sa1 + hB * (sr1 - sa1) + rq1
    s2 = hA * sa2 + hB * (sr2 - sa2) + rq2
    D = hA * nA + hB * (n - nA) + (M - W)
    return (s1 * e2 - s2 * e1, s2 * e0 - s0 * e2, s0 * e1 - s1 * e0, D * e0, D * e1, D * e2)


def extended_finish(v0, v1, v2, idx, cs, ins, wns, mb, rs0, rs1, rs2, g, angular: bool):
    """Extended rule, the particles idx of colliding cells: v += e dw - omega x (r - x_xi) with
    dw = h_half + dv_MB - w_n (eqs. (7)-(8) and the angular-momentum correction of eq. (2));
    g = per-cell table [e (3), hA, hB] + [omega (3), x_xi (3)] with the correction."""
    e0, e1, e2, hA, hB = (t.index_select(0, cs) for t in g[:5])
    dw = torch.where(ins > 0.5, hA, hB) + mb - wns
    d0, d1, d2 = e0 * dw, e1 * dw, e2 * dw
    if angular:
        o0, o1, o2, x0, x1, x2 = (t.index_select(0, cs) for t in g[5:11])
        c0, c1, c2 = rs0 - x0, rs1 - x1, rs2 - x2
        d0 = d0 - (o1 * c2 - o2 * c1)
        d1 = d1 - (o2 * c0 - o0 * c2)
        d2 = d2 - (o0 * c1 - o1 * c0)
    # idx holds each particle once: a gather and a plain store, which inductor runs on every
    # thread (index_add_ would be a serial scatter)
    v0.index_put_((idx,), v0.index_select(0, idx) + d0)
    v1.index_put_((idx,), v1.index_select(0, idx) + d1)
    v2.index_put_((idx,), v2.index_select(0, idx) + d2)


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


def rod_cell_count(x0, x1, x2, count, L0: int, L1: int, L2: int):
    """Per point, whether some rod's occupancy covers its unshifted unit cell
    (engine.rods.coupling.RodOccupancy; x = L, which rounding can give, counts in the last cell)."""
    c0 = torch.floor(x0).clamp(0.0, L0 - 1.0).to(torch.int64)
    c1 = torch.floor(x1).clamp(0.0, L1 - 1.0).to(torch.int64)
    c2 = torch.floor(x2).clamp(0.0, L2 - 1.0).to(torch.int64)
    return torch.where(count.index_select(0, c0 + L0 * (c1 + L1 * c2)) > 0, 1, 0).to(torch.uint8)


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


def rod_inside_csr(clear, hit, x0, x1, x2, count, start, rods, pos, ax, C0: int, C1: int, C2: int, L0: float,
                   L1: float, L2: float, m0: float, m1: float, m2: float, spacing: float, half_n: float,
                   n_max: float, radius: float, K: int):
    """Membership test of points against the rods listed for their unit cell, in one pass
    (engine.rods.coupling.RodOccupancy: per cell `count` rods from `start` in `rods`, C = cells per
    direction): clear = min over the cell's rods of kernels.rod_clearance (inf where the cell
    lists no rod; negative inside), hit = the first listed rod that contains the point (-1: none).
    K = the largest number of rods listed for one cell."""
    c0 = torch.floor(x0).clamp(0.0, C0 - 1.0).to(torch.int64)
    c1 = torch.floor(x1).clamp(0.0, C1 - 1.0).to(torch.int64)
    c2 = torch.floor(x2).clamp(0.0, C2 - 1.0).to(torch.int64)
    lin = c0 + C0 * (c1 + C1 * c2)
    cnt = count.index_select(0, lin)
    st = start.index_select(0, lin)
    best = torch.full_like(x0, float("inf"))
    inside = torch.full_like(lin, -1)
    last = rods.shape[0] - 1
    for j in range(K):
        rod = rods.index_select(0, (st + j).clamp(0, last))
        c = rod_clearance(x0, x1, x2, rod, pos, ax, L0, L1, L2, m0, m1, m2, spacing, half_n, n_max, radius)
        c = torch.where(cnt > j, c, float("inf"))
        inside = torch.where((inside < 0) & (c < 0.0), rod, inside)
        best = torch.minimum(best, c)
    clear.copy_(best)
    hit.copy_(inside)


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


def ghost_cut_cells(flag, lo, span, pos, ax, s, sy: int, sz: int, S: int, half: float, r_in: float,
                    r_out: float):
    """Candidate ghost cells of the rods (eq. (3.16)): slot i of flag (R S slots) is cell
    (ox, oy, oz) of rod i // S's box of shifted cells, S = sx sy sz (o = unravel(i mod S), the
    cell lo[rod] + o); flag (uint8) = 1 where the cell lies inside the rod's box (o < span) and
    its centre (lab frame, minus the grid shift s) is between r_in and r_out from the rod's axis
    segment (centre +- half e): cells the surface may cut. lo, span, pos, ax: rows (3 lists) per
    rod."""
    i = torch.arange(flag.shape[0], dtype=torch.int64, device=flag.device)
    rod = i // S
    j = i - rod * S
    ox = j // (sy * sz)
    oy = (j // sz) % sy
    oz = j % sz
    valid = (ox < span[0].index_select(0, rod)) & (oy < span[1].index_select(0, rod)) & \
        (oz < span[2].index_select(0, rod))
    d0 = (lo[0].index_select(0, rod) + ox).to(s.dtype) + 0.5 - s[0] - pos[0].index_select(0, rod)
    d1 = (lo[1].index_select(0, rod) + oy).to(s.dtype) + 0.5 - s[1] - pos[1].index_select(0, rod)
    d2 = (lo[2].index_select(0, rod) + oz).to(s.dtype) + 0.5 - s[2] - pos[2].index_select(0, rod)
    e0, e1, e2 = ax[0].index_select(0, rod), ax[1].index_select(0, rod), ax[2].index_select(0, rod)
    t = (d0 * e0 + d1 * e1 + d2 * e2).clamp(-half, half)
    q0, q1, q2 = d0 - t * e0, d1 - t * e1, d2 - t * e2
    dist = torch.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    flag.copy_(torch.where(valid & (dist < r_out) & (dist > r_in), 1, 0).to(torch.uint8))


def rod_ghost_points(p0, p1, p2, clear, cell_of_pt, corner, u0, u1, u2, s, rod, pos, ax, L0: float, L1: float,
                     L2: float, m0: float, m1: float, m2: float, spacing: float, half_n: float, n_max: float,
                     radius: float):
    """Candidate ghost points (eq. (3.16)): uniform points u in their shifted cells (corner rows
    gathered by cell_of_pt, minus the grid shift s (3,)) in the lab frame, and their clearance from
    their cell's rod (kernels.rod_clearance; negative inside, where the ghost is kept). pos, ax:
    rod centre and axis rows indexed by `rod` (the caller passes per-cell rows and cell_of_pt)."""
    x0 = corner[0].index_select(0, cell_of_pt) + u0 - s[0]
    x1 = corner[1].index_select(0, cell_of_pt) + u1 - s[1]
    x2 = corner[2].index_select(0, cell_of_pt) + u2 - s[2]
    p0.copy_(x0)
    p1.copy_(x1)
    p2.copy_(x2)
    clear.copy_(rod_clearance(x0, x1, x2, rod, pos, ax, L0, L1, L2, m0, m1, m2, spacing, half_n, n_max, radius))


def rod_ghost_state(x, v, pts, rod, pos, axes, vel, omega, noise, box, shape):
    """Kept ghosts (eq. (3.16)): positions pts (G, 3) folded into the periodic box (box[i] = 0:
    not periodic), velocities = rigid motion of the rod at the ghost + the slip of its radial
    projection on the surface (engine.rods.squirmer.rod_surface_slip) + thermal noise; written into
    x, v (3, G)."""
    r = pos.index_select(0, rod)
    d = pts - r
    for i in range(3):
        if box[i]:
            d[:, i] = d[:, i] - box[i] * torch.round(d[:, i] / box[i])
    e = axes.index_select(0, rod)
    w = omega.index_select(0, rod)
    rigid = vel.index_select(0, rod) + torch.linalg.cross(w, d, dim=-1)
    u = rigid + rod_surface_slip(d, torch.zeros_like(d), e, shape) + noise
    for i in range(3):
        xi = pts[:, i]
        x[i].copy_(xi - box[i] * torch.floor(xi / box[i]) if box[i] else xi)
        v[i].copy_(u[:, i])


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


def cell_rotation(n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5, l0, l1, l2, w0, w1, w2, tiny: float):
    """Per-cell angular velocity omega = I^-1 L (thesis L2797; eq. (2) of paper I).

    n: particles per cell; sr = sum r, q = sums (xx, yy, zz, xy, xz, yz) about the cell corner;
    l = sum r x w and w = sum w, so that L about the centre of mass is l - x_xi x w (pass zeros
    for w when l is already about the centre). I = sum(|r|^2 - r r) - n(|x_xi|^2 - x_xi x_xi).
    Closed-form adjugate inverse; `good` is False where det(I) <= tiny trace(I)^3 (n < 3 or
    collinear particles): the caller treats those cells with a pseudo-inverse.
    Returns omega (3), good, x_xi (3)."""
    nn = n.clamp(min=1.0)
    x0, x1, x2 = sr0 / nn, sr1 / nn, sr2 / nn
    cxx = q0 - nn * x0 * x0
    cyy = q1 - nn * x1 * x1
    czz = q2 - nn * x2 * x2
    a, b, c = cyy + czz, cxx + czz, cxx + cyy
    d, e, f = nn * x0 * x1 - q3, nn * x0 * x2 - q4, nn * x1 * x2 - q5
    L0 = l0 - (x1 * w2 - x2 * w1)
    L1 = l1 - (x2 * w0 - x0 * w2)
    L2 = l2 - (x0 * w1 - x1 * w0)
    A00, A01, A02 = b * c - f * f, e * f - d * c, d * f - b * e
    A11, A12, A22 = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A00 + d * A01 + e * A02
    tr = a + b + c
    good = det > tiny * tr * tr * tr
    inv_det = torch.where(good, 1.0 / torch.where(good, det, torch.ones_like(det)), torch.zeros_like(det))
    o0 = (A00 * L0 + A01 * L1 + A02 * L2) * inv_det
    o1 = (A01 * L0 + A11 * L1 + A12 * L2) * inv_det
    o2 = (A02 * L0 + A12 * L1 + A22 * L2) * inv_det
    return o0, o1, o2, good, x0, x1, x2


_NAMES = ("stream_wrap", "wrap_xy", "wall_flag", "bin_cells", "count_cells", "scatter_rows", "gather_rows",
          "normal_rows", "normal_row", "uniform_pair", "uniform_rows", "unit_rows", "srd_rotate", "at_sums", "at_finish",
          "at_a_sums", "at_a_finish", "extended_planes", "extended_sides", "extended_side_sums", "extended_cell",
          "extended_gather",
          "extended_sums", "extended_kicks", "extended_torque", "extended_finish", "rod_skin", "rod_cell_count",
          "rod_clearance", "rod_inside_csr", "cell_rotation", "flow_field_bins", "ghost_cut_cells", "rod_ghost_points", "rod_ghost_state",
          "rod_ghost_impulse")


# Kernels that scatter (index_add_) into per-cell sums. Compiled for CPU, a parallel loop makes
# inductor use atomic float adds: 474 ms against 24 ms serial for AT+a's 15 sums at L = 64 on
# 2 threads (measured). They are compiled single-threaded (inductor cpp.threads = 1; no effect
# on CUDA, where Triton's atomics are fast); all other kernels use every thread. The SPLIT ones
# run one such serial part per CPU thread (engine.core.parallel_scatter).
SERIAL = ("count_cells", "scatter_rows", "at_sums", "at_a_sums", "extended_side_sums", "extended_sums",
          "rod_ghost_impulse",
          "flow_field_bins")


@functools.lru_cache(maxsize=None)
def eager_kernels() -> types.SimpleNamespace:
    """The plain (uncompiled) kernel set, built once: the default wherever no set is passed."""
    return make_kernels(False)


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


def make_kernels(compiled: bool = False) -> types.SimpleNamespace:
    """The kernel set: the plain functions, or the same functions through torch.compile
    (dynamic shapes, so the particle count may change between calls without recompiling).
    Compiled, the SPLIT kernels sum in one part per CPU thread (engine.core.parallel_scatter)."""
    from engine.core.parallel_scatter import SplitScatter
    fns = {name: globals()[name] for name in _NAMES}
    if compiled:
        plain = fns
        fns = {name: torch.compile(f, dynamic=True, options={"cpp.threads": 1} if name in SERIAL else None)
               for name, f in plain.items()}
        for name, (outs, parts) in SPLIT.items():
            parallel = torch.compile(plain[name], dynamic=True, options={"cpp.threads": 1, "cpp_wrapper": True})
            fns[name] = SplitScatter(fns[name], parallel, outs, parts)
    return types.SimpleNamespace(compiled=compiled, **fns)
