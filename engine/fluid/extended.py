"""Extended MPCD with a non-ideal equation of state (paper I, eqs. (2)-(9); thesis L6042-L6200):
per cell a plane through the centre of mass along one of 13 lattice directions splits it into
halves that exchange their mean normal momenta with the probability of eq. (5) or (6); thermal
noise along the normal; the angular-momentum correction of eq. (2). The collision, its fused
kernels and its plan operation."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import torch

from engine.core.operation import Operation
from engine import theory
from engine.core.errors import InputError, finite_number as _finite
from engine.fluid.rules import Rule, register
from engine.core.workspace import Workspace
from engine.fluid.grid import Binning
from engine.fluid.cells import cell_angular_velocity, inertia_about_com, inertia_rows, solve_inertia, solve_rows
from engine.core.kernel_registry import kernel
from engine import native


@kernel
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


@kernel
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


@kernel(split=((0,), (1, 2, 3)))
def extended_side_sums(out, cell, inA, wn):
    """Per-cell sums of [inA, inA w_n, w_n] (particles and normal momentum of half A, and of the
    cell). Kept apart from extended_sides: a compiled loop with gathers and scatter sums ran
    1.5x slower than the two loops (measured)."""
    out[0].index_add_(0, cell, inA)
    out[1].index_add_(0, cell, inA * wn)
    out[2].index_add_(0, cell, wn)


@kernel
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


@kernel
def extended_gather(cs, ins, wns, rs0, rs1, rs2, idx, cell, slot, inA, wn, r0, r1, r2):
    """The particles of colliding cells (indices idx): their cell's slot in the list of colliding
    cells, half flag, w_n and r."""
    cs.copy_(slot.index_select(0, cell.index_select(0, idx)))
    ins.copy_(inA.index_select(0, idx))
    wns.copy_(wn.index_select(0, idx))
    rs0.copy_(r0.index_select(0, idx))
    rs1.copy_(r1.index_select(0, idx))
    rs2.copy_(r2.index_select(0, idx))


@kernel(serial=True)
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


@kernel
def extended_kicks(gA, gB, n, nA, MA, M):
    """New normal velocity of half h without the particle's own draw (eqs. (7)-(8)):
    h = g_h - <dv_MB>_h."""
    nB = n - nA
    return gA - MA / nA.clamp(min=1.0), gB - (M - MA) / nB.clamp(min=1.0)


@kernel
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


@kernel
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


# 13 collision-plane normals of the extended rule: 3 faces, 6 edges, 4 corners (paper I fig. 1b, L6115)
def _extended_directions():
    d = [(1, 0, 0), (0, 1, 0), (0, 0, 1),
         (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1),
         (1, 1, 1), (1, 1, -1), (1, -1, 1), (1, -1, -1)]
    t = torch.tensor(d, dtype=torch.float64)
    return (t / t.norm(dim=1, keepdim=True)).T.contiguous()   # (3, 13)


EXTENDED_DIRECTIONS = _extended_directions()


@functools.lru_cache(maxsize=8)
def _directions_rows(dtype, device):
    """EXTENDED_DIRECTIONS as 3 rows on the run's device and dtype, made once (not per step)."""
    return tuple(EXTENDED_DIRECTIONS.to(dtype=dtype, device=device).unbind(0))


def _rotational_energy(I, omega):
    """omega . I omega per cell (I as six components xx, yy, zz, xy, xz, yz; omega (3, K))."""
    a, b, c, d, e, f = I
    w0, w1, w2 = omega
    return (a * w0 * w0 + b * w1 * w1 + c * w2 * w2 + 2.0 * (d * w0 * w1 + e * w0 * w2 + f * w1 * w2))


def _restore_scale(nK, sr, q, sums, omega_kick, tiny):
    """restore_kinetic_energy's per-cell scale, in torch operations: lambda, u, omega (the rigid
    rotation of the old velocities about the centre of mass) and x_xi, with the pseudo-inverse for
    a singular inertia tensor (solve_inertia). The reference of extended_restore_cell, and its
    fallback for the cells that kernel marks singular."""
    I, xc = inertia_about_com(nK, sr, q)
    P = sums[3:6]
    L = sums[0:3] - torch.stack([xc[1] * P[2] - xc[2] * P[1], xc[2] * P[0] - xc[0] * P[2],
                                 xc[0] * P[1] - xc[1] * P[0]])        # about the centre of mass
    om = solve_inertia(I, L)
    nn = nK.clamp(min=1.0)
    u = P / nn
    e_new = sums[6] - nn * (u * u).sum(0)                  # E' = sum |v' - u|^2
    rot_old = _rotational_energy(I, om)
    rot_kick = _rotational_energy(I, om + omega_kick)
    num, den = e_new + rot_kick - 2.0 * rot_old, e_new - rot_old
    floor = tiny * (e_new.abs() + 1.0)
    lam = torch.where((den > floor) & (num > 0), (num / den.clamp(min=floor)).sqrt(), torch.ones_like(den))
    return lam, u, om, xc


@kernel
def extended_restore_cell(out, n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5, s0, s1, s2, s3, s4, s5, s6,
                          k0, k1, k2, tiny: float):
    """restore_kinetic_energy's per-cell scale in one pass (the formulas of _restore_scale, with
    the row forms cells.inertia_rows and cells.solve_rows): out = rows [lambda, u (3), omega (3),
    x_xi (3), good], good = 1.0 where the inertia tensor is regular (the caller redoes the other
    cells with n > 1 by _restore_scale). n, sr, q: counts, sums of r and r_i r_j about the corner;
    s: the 7 sums of extended_restore_sums; k: omega of the correction."""
    (x0, x1, x2), I = inertia_rows(n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5)
    o0, o1, o2, good = solve_rows(I, s0 - (x1 * s5 - x2 * s4), s1 - (x2 * s3 - x0 * s5),
                                  s2 - (x0 * s4 - x1 * s3), tiny)      # L about the centre of mass
    nn = n.clamp(min=1.0)
    u0, u1, u2 = s3 / nn, s4 / nn, s5 / nn
    e_new = s6 - nn * (u0 * u0 + u1 * u1 + u2 * u2)
    rot_old = _rotational_energy(I, (o0, o1, o2))
    rot_kick = _rotational_energy(I, (o0 + k0, o1 + k1, o2 + k2))
    num, den = e_new + rot_kick - 2.0 * rot_old, e_new - rot_old
    floor = tiny * (e_new.abs() + 1.0)
    lam = torch.where((den > floor) & (num > 0.0), (num / den.clamp(min=floor)).sqrt(), 1.0)
    for o, val in zip(out, (lam, u0, u1, u2, o0, o1, o2, x0, x1, x2, torch.where(good, 1.0, 0.0))):
        o.copy_(val)


def restore_kinetic_energy(v, idx, cs, K, rs, nK, sr, q, vold, omega_kick, ws):
    """Keep kT exact under the angular-momentum correction of eq. (2) (paper I).

    The correction replaces the rigid-rotation part P dv of the normal kicks dv by nothing, so a
    colliding cell ends with v' = (1 - P) v_new + P v instead of v_new = v + dv, and its kinetic
    energy (about the cell's mean velocity u) changes by |P v|^2 - |P v_new|^2. That change
    averages to zero when positions and velocities are uncorrelated (molecular chaos, checked),
    but at the papers' small dt particles keep their positions over many collisions and it is
    negative on average: the fluid settles 0.7 % (n0 = 20) to 2.8 % (n0 = 8) below kT. Here
    the non-rotational part of v' - u is scaled by lambda so that the cell has exactly the
    kinetic energy of the uncorrected collision, whose thermostat is exact:
    lambda^2 = (E' + |P v_new|^2 - 2 |P v|^2) / (E' - |P v|^2), E' = sum |v' - u|^2.
    Momentum (u) and angular momentum (the rotational part P v' = P v) are untouched.
    v (3, M) after the corrected collision; idx, cs: the colliding particles and their cells'
    slots; rs, nK, sr, q: their positions and the per-cell counts, sums of r and r_i r_j;
    vold: the particles' velocities before the collision (3 rows); omega_kick: omega of the
    correction; ws: the workspace (the two per-particle passes are the fused kernels
    extended_restore_sums and extended_restore_finish, the per-cell scale extended_restore_cell;
    the cells with a singular inertia tensor redo the scale with the pseudo-inverse,
    _restore_scale)."""
    # per cell: angular momentum of the old velocities about the corner, their sum, sum |v'|^2
    sums = torch.zeros(7, K, dtype=v.dtype, device=v.device)
    if native.rows_take(v[0], v[1], v[2], rs[0], rs[1], rs[2], vold[0], vold[1], vold[2], sums):
        native.extended_restore_sums(sums, cs, idx, v, rs, vold)      # in C on CPUs (cell_sums.c)
    else:
        ws.k.extended_restore_sums(list(sums.unbind(0)), cs, idx, v[0], v[1], v[2], rs[0], rs[1], rs[2],
                                   vold[0], vold[1], vold[2])
    tiny = torch.finfo(v.dtype).eps * 1e3
    g = torch.empty(11, K, dtype=v.dtype, device=v.device)
    ws.k.extended_restore_cell(list(g.unbind(0)), nK, sr[0], sr[1], sr[2], q[0], q[1], q[2], q[3], q[4], q[5],
                               *sums.unbind(0), omega_kick[0], omega_kick[1], omega_kick[2], tiny)
    # cells with a singular inertia tensor (n = 2, collinear particles): the pseudo-inverse
    bad = torch.nonzero((g[10] == 0) & (nK > 1)).squeeze(1)
    if bad.numel():
        sub = lambda t: t.index_select(-1, bad)  # noqa: E731
        lam, u, om, xc = _restore_scale(sub(nK), sub(torch.stack(list(sr))), sub(torch.stack(list(q))),
                                        sub(sums), sub(torch.stack(list(omega_kick))), tiny)
        g[:10].index_copy_(1, bad, torch.cat((lam.unsqueeze(0), u, om, xc)))
    ws.k.extended_restore_finish(v[0], v[1], v[2], idx, cs, rs[0], rs[1], rs[2], list(g[:10].unbind(0)))


@kernel(serial=True)
def extended_restore_sums(out, cs, idx, v0, v1, v2, rs0, rs1, rs2, b0, b1, b2):
    """restore_kinetic_energy, per colliding cell (slots cs of the particles idx): the sums of
    r x v_old (3 rows), v_old (3) and |v'|^2 (1) into out (7 rows; v' = v at idx, v_old = b)."""
    n0, n1, n2 = v0.index_select(0, idx), v1.index_select(0, idx), v2.index_select(0, idx)
    vals = (rs1 * b2 - rs2 * b1, rs2 * b0 - rs0 * b2, rs0 * b1 - rs1 * b0, b0, b1, b2, n0 * n0 + n1 * n1 + n2 * n2)
    for o, val in zip(out, vals):
        o.index_add_(0, cs, val)


@kernel
def extended_restore_finish(v0, v1, v2, idx, cs, rs0, rs1, rs2, g):
    """restore_kinetic_energy, per colliding particle: v'' = v' + (lambda - 1)(v' - u - omega x
    (r - x_xi)), g = per-cell rows [lambda, u (3), omega (3), x_xi (3)] (idx holds each particle
    once: a gather and a plain store)."""
    lam, u0, u1, u2, o0, o1, o2, x0, x1, x2 = (t.index_select(0, cs) for t in g)
    n0, n1, n2 = v0.index_select(0, idx), v1.index_select(0, idx), v2.index_select(0, idx)
    c0, c1, c2 = rs0 - x0, rs1 - x1, rs2 - x2
    s = lam - 1.0
    v0.index_put_((idx,), n0 + s * (n0 - u0 - (o1 * c2 - o2 * c1)))
    v1.index_put_((idx,), n1 + s * (n1 - u1 - (o2 * c0 - o0 * c2)))
    v2.index_put_((idx,), n2 + s * (n2 - u2 - (o0 * c1 - o1 * c0)))


def collide_extended(v, b: Binning, gen, ws: Workspace, c: float = 0.01, probability: str = "bounded",
                     angular_momentum: bool = True, kT: float = 1.0, mass: float = 1.0, restore_kT: bool = True):
    """Extended MPCD with a non-ideal equation of state, eq. (2)-(9) of paper I (thesis L6090-L6185).

    Per cell: a random normal n out of 13, plane through the centre of mass, halves A (n points
    into A) and B. Mean normal velocities relative to n.u: vA, vB; du = vB - vA (eq. 3). With
    probability p(du) the cell collides: A takes over B's normal momentum and vice versa (eq. 7),
    plus Maxwell-Boltzmann noise with its mean per half removed (eqs. 8-9), then the
    angular-momentum correction (second line of eq. 2). Tangential components are untouched.
    Returns chi (n_cells,) bool, the cells that collided."""
    C, M = b.n_cells, v.shape[1]
    dtype, dev = v.dtype, v.device
    d = _directions_rows(dtype, dev)                                 # the 13 normals, 3 rows
    # per cell two uniforms: the plane normal (direction number floor(13 u0)) and the draw of chi
    u = ws.get("ext_u", (2, C))
    if ws.counter_rng is not None:
        ws.k.uniform_pair(u[0], u[1], ws.counter_rng.next_key())
    else:
        torch.rand(2, C, generator=gen, dtype=dtype, device=dev, out=u)
    b.grid.mirror(u)
    cnt = b.counts.to(dtype)
    r = b.r
    # the plane through the centre of mass: sum r (from the counting loop of the binning where it
    # was asked for), then the normal e and xcn = e . x_xi in one per-cell pass
    s1 = b.sr
    if s1 is None:
        s1 = ws.zeros("ext_s1", (3, C))
        ws.k.scatter_rows(list(s1.unbind(0)), b.cell, [r[0], r[1], r[2]])
        b.grid.fold(s1)
    e4 = ws.get("ext_e", (4, C))
    ws.k.extended_planes(e4[0], e4[1], e4[2], e4[3], u[0], d[0], d[1], d[2], s1[0], s1[1], s1[2], cnt)
    e, xcn = list(e4[:3].unbind(0)), e4[3]
    # per particle: w_n = n . v and the half, A where n . (x - x_xi) > 0; then the sums of the
    # particles and the normal momentum of half A, and of w_n
    inA = ws.get("ext_inA", (M,))
    wn = ws.get("ext_wn", (M,))
    s2 = ws.zeros("ext_s2", (3, C))
    on_cpu = native.rows_take(r[0], r[1], r[2], v[0], v[1], v[2], inA, wn, *e, xcn)
    if on_cpu:        # one pass in C on CPUs (engine.native, cell_sums.c)
        native.extended_sides(s2, b.cell, r, v, inA, wn, e, xcn)
    else:
        ws.k.extended_sides(inA, wn, b.cell, r[0], r[1], r[2], v[0], v[1], v[2], e, xcn)
        ws.k.extended_side_sums(list(s2.unbind(0)), b.cell, inA, wn)
    b.grid.fold(s2)
    nA, WA, W = s2.unbind(0)
    chi, chi_phys, gA, gB = ws.k.extended_cell(cnt, nA, WA, W, u[1], b.grid.physical_mask(dev).view(torch.uint8),
                                               float(c), probability == "bounded")
    collides = chi.view(torch.bool)
    # the colliding cells get slots 0..K-1 (a periodic image shares its cell's slot), so that
    # the per-cell work below runs over K ~ <chi> C cells and needs no fold
    def slots():
        cells = torch.nonzero(chi_phys).squeeze(1)
        slot = ws.get("ext_slot", (C,), dtype=torch.int64)
        slot.index_copy_(0, cells, torch.arange(cells.numel(), device=dev))
        b.grid.mirror(slot)
        return cells, slot
    # only the particles of colliding cells change (a small fraction of all at the papers' c)
    if on_cpu:        # counted and gathered in C (engine.native.extended_colliding, cell_sums.c)
        cells, slot = slots()
        idx, cs, ins, wns, rs = native.extended_colliding(b.cell, chi, slot, inA, wn, r)
        m = idx.numel()
        if m == 0:
            return collides
    else:
        # (a uint8 gather and nonzero: 1.5 + 3 ms for 2.6e6 particles, against 6 + 5.5 ms for a
        # compiled float-to-flag loop and a float nonzero; measured)
        flag = ws.get("ext_flag", (M,), dtype=torch.uint8)
        torch.index_select(chi, 0, b.cell, out=flag)
        idx = torch.nonzero(flag).squeeze(1)
        m = idx.numel()
        if m == 0:
            return collides
        cells, slot = slots()
        cs = torch.empty(m, dtype=torch.int64, device=dev)
        ins, wns = (torch.empty(m, dtype=dtype, device=dev) for _ in range(2))
        rs = torch.empty(3, m, dtype=dtype, device=dev)
        ws.k.extended_gather(cs, ins, wns, rs[0], rs[1], rs[2], idx, b.cell, slot, inA, wn, r[0], r[1], r[2])
    K = cells.numel()
    mb = torch.empty(m, dtype=dtype, device=dev)
    # eq. (8): Maxwell-Boltzmann normal draws for the colliding particles
    if ws.counter_rng is not None:
        ws.k.normal_row(mb, ws.counter_rng.next_key(), math.sqrt(kT / mass))
    else:
        torch.randn(m, generator=gen, out=mb)
        if kT != mass:
            mb.mul_(math.sqrt(kT / mass))
    s3 = torch.zeros(17 if angular_momentum else 2, K, dtype=dtype, device=dev)
    if on_cpu and angular_momentum:
        native.extended_sums(s3, cs, ins, wns, mb, rs)
    else:
        ws.k.extended_sums(list(s3.unbind(0)), cs, ins, wns, mb, rs[0], rs[1], rs[2], angular_momentum)
    nK, nAK = cnt.index_select(0, cells), nA.index_select(0, cells)
    hA, hB = ws.k.extended_kicks(gA.index_select(0, cells), gB.index_select(0, cells), nK, nAK, s3[0], s3[1])
    eK = [t.index_select(0, cells) for t in e]
    table = eK + [hA, hB]
    if angular_momentum:
        # second line of eq. (2): remove the angular momentum of the normal kicks, (I^-1 dL) x x_c
        tq = ws.k.extended_torque(hA, hB, nAK, nK, s3[2], s3[3], s3[4], s3[11], s3[12], s3[13],
                                  s3[14], s3[15], s3[16], W.index_select(0, cells), s3[1], eK[0], eK[1], eK[2])
        omega, xc = cell_angular_velocity(ws, nK, s3[2:5], s3[5:11], tq[0:3], tq[3:6])
        table += omega + xc
    restore = angular_momentum and restore_kT
    if restore:
        vold = torch.empty(3, m, dtype=dtype, device=dev)
        ws.k.gather_rows(list(vold.unbind(0)), idx, [v[0], v[1], v[2]])
    ws.k.extended_finish(v[0], v[1], v[2], idx, cs, ins, wns, mb, rs[0], rs[1], rs[2], table, angular_momentum)
    if restore:
        restore_kinetic_energy(v, idx, cs, K, rs, nK, s3[2:5], s3[5:11], vold, omega, ws)
    return collides


class CollideExtended(Operation):
    """Extended MPCD collision (paper I, eqs. (2)-(9); thesis L6042): pairwise momentum exchange of
    the cell halves with probability p(du) (eq. 5 or 6), the angular-momentum correction and the
    kinetic-energy restoration where set. Buffers: half flags and normal velocities (2, N+G),
    colliding flags, the cells' draws, normals and half sums (9, C), the colliding cells' sums."""
    name = "collide_extended"

    def __init__(self, scene, sizes):
        super().__init__(scene, sizes)
        self.p = ExtendedParameters.of(scene.fluid)

    def how(self):
        return ("the halves' and the colliding cells' sums in C on the CPU (engine/native/cell_sums.c), "
                "the per-cell work and the draws as torch kernels" if native.runs_for(self.scene) else "")

    def what(self):
        p = self.p
        return ("extended MPCD, non-ideal EOS, eqs. (2)-(9) paper I, thesis L6090" + f", {p.probability} probability"
                + (", angular-momentum correction" if p.angular_momentum else "")
                + (" with the kinetic energy restored (kT exact)" if p.angular_momentum and p.restore_kT else ""))

    def scratch(self):
        import torch
        C, M = self.s.C, self.s.M
        out = {"ext_u": ("cell draws (2, C)", (2, C), None), "ext_e": ("cell plane normals and offsets (4, C)", (4, C), None),
               "ext_inA": ("half flags (N+G)", (M,), None), "ext_wn": ("normal velocities (N+G)", (M,), None),
               "ext_s2": ("half sums (3, C)", (3, C), None), "ext_slot": ("cell slots (C) int64", (C,), torch.int64)}
        if not native.runs_for(self.scene):      # the C pass finds the colliding particles without flags
            out["ext_flag"] = ("colliding flags (N+G) uint8", (M,), torch.uint8)
        if self.s.le:       # no position sums from the binning under Lees-Edwards shear
            out["ext_s1"] = ("cell position sums (3, C)", (3, C), None)
        return out

    def held(self):
        # (+ the colliding cells' particles, ~<chi> (N+G) of them: index, slot, draws, r (7 rows))
        s = self.s
        out = {}
        if self.p.angular_momentum:
            # 17 sums incl. inertia tensors and 11 per-cell rows over the colliding cells only
            # (<chi> = 0.05 measured at the papers' c = 0.01; sized for up to C/10)
            out["colliding-cell sums incl. inertia tensors (28, C/10)"] = 28 * s.C * s.isz // 10
        return out

    def __call__(self, sim):
        f, p = self.scene.fluid, self.p
        sim.last_chi = collide_extended(sim.v_all, sim.bins, sim.gen, sim.ws, p.c, p.probability,
                                         p.angular_momentum, restore_kT=p.restore_kT, kT=f.kT, mass=f.mass)


#: the collision probabilities a scene may choose: eq. (5) and eq. (6) of paper I (thesis
#: L6160-L6170); theory.PROBABILITIES also has eq. (4)'s unbounded form, which is not one
PROBABILITIES = ("bounded", "linear")


@dataclass(frozen=True)
class ExtendedParameters:
    """The extended rule's keys of a scene's `fluid` section (paper I)."""
    c: float = 0.01                   # collision parameter, eq. (5)
    probability: str = "bounded"      # bounded = eq. (5), linear = eq. (6)
    angular_momentum: bool = True     # the angular-momentum correction, second line of eq. (2)
    # with angular_momentum: give each colliding cell back the kinetic energy the correction takes
    # (non-rotational part rescaled; keeps kT exact); false = eq. (2) as printed
    restore_kT: bool = True
    thermostat: bool = True           # the Maxwell-Boltzmann part of eq. (8): always drawn

    @classmethod
    def of(cls, fluid):
        return RULE.params_of(fluid)

    def validate(self):
        if not _finite(self.c) or self.c <= 0:
            raise InputError("fluid.c", "a positive collision parameter (> 0), e.g. 0.01", self.c)
        if self.probability not in PROBABILITIES:
            raise InputError("fluid.probability", "one of bounded (eq. 5), linear (eq. 6)", self.probability)
        for name in ("angular_momentum", "restore_kT"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"fluid.{name}", "true or false", getattr(self, name))
        if self.thermostat is not True:
            raise InputError("fluid.thermostat", "true (the extended rule always draws the Maxwell-Boltzmann "
                             "part of eq. (8); a collision without it is not implemented)", self.thermostat)


class ExtendedRule(Rule):
    """Extended MPCD with a non-ideal equation of state (paper I, eqs. (2)-(9); thesis L6042):
    pairwise collisions of virtual particles with probability p(Δu), optional angular-momentum
    correction; its viscosity (eqs. 33 + 41) and pressure (eq. 21) are approximations."""

    def viscosity(self, f):
        p = self.params_of(f)
        return theory.extended_viscosity(f["n0"], f["dt"], p.c, p.probability, kT=f.get("kT", 1.0),
                                         m=f.get("mass", 1.0))

    def viscosity_references(self, f):
        return [{"value": self.viscosity(f)["total"], "error": 0.0, "kind": "approximation",
                 "name": "paper I eqs. (33)+(41) (closure n_A = n_B = n/2, eta_str approximate)"}]

    def pressure(self, f):
        p = self.params_of(f)
        return theory.extended_pressure(f["n0"], f["dt"], p.c, p.probability, kT=f.get("kT", 1.0),
                                        m=f.get("mass", 1.0))


RULE = register(ExtendedRule(
    name="extended", title="extended MPCD", operation=CollideExtended, conserves_angular_momentum=True,
    position_sums=True, paper_parameters=dict(n0=20, dt=0.005, c=0.01, probability="bounded"),
    params=ExtendedParameters,
    validation={"shear": (8, 200.0), "poiseuille": (8, 150.0), "kolmogorov": (8, 24, 150.0)}))
