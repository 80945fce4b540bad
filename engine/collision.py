"""The four MPCD collision rules, vectorised over all cells (no loops over cells or particles).

Every rule acts in place on v (3, M) of all collision particles (fluid + ghosts), binned by
`engine.grid.bin_particles`. Rules draw their random numbers from one torch.Generator.
Rule names as on the command line: srd, at, at_a, extended.
"""
from __future__ import annotations

import math

import torch

from .cells import cell_sum, cross, inertia_about_com, solve_inertia
from .grid import Binning


def collide_srd(v, b: Binning, gen, angle_deg: float, thermostat: bool = False, kT: float = 1.0,
                mass: float = 1.0):
    """Stochastic rotation dynamics, eq. (3.2), thesis L2712: v' = u + R(n, alpha)(v - u),
    random axis n per cell. With `thermostat`, the relative velocities of each cell are rescaled
    to a kinetic energy drawn from the Gamma distribution of 3(n-1) degrees of freedom (L2751)."""
    C = b.n_cells
    cnt = b.counts.to(v.dtype)
    u = cell_sum(v, b.cell, C) / cnt.clamp(min=1)
    axis = torch.randn(3, C, generator=gen, dtype=v.dtype, device=v.device)
    axis /= axis.norm(dim=0).clamp(min=1e-30)
    uu = u.index_select(1, b.cell)
    w = v - uu
    nn = axis.index_select(1, b.cell)
    ca, sa = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    # Rodrigues: R w = w cos + (n x w) sin + n (n.w)(1 - cos)
    ndotw = (nn * w).sum(0)
    w_rot = w * ca + cross(nn, w) * sa + nn * (ndotw * (1.0 - ca))
    if thermostat:
        e_old = cell_sum((w * w).sum(0, keepdim=True), b.cell, C)[0] * (0.5 * mass)
        dof_half = 1.5 * (cnt - 1.0)
        ok = dof_half > 0
        e_new = torch._standard_gamma(torch.where(ok, dof_half, torch.ones_like(dof_half)), generator=gen) * kT
        scale = torch.where(ok & (e_old > 0), torch.sqrt(e_new / e_old.clamp(min=1e-30)), torch.ones_like(e_old))
        w_rot *= scale.index_select(0, b.cell)
    torch.add(uu, w_rot, out=v)
    return None


def collide_at(v, b: Binning, gen, kT: float = 1.0, mass: float = 1.0):
    """MPCD-AT, eq. (3.3), thesis L2790: v' = u + dv - <dv>, dv ~ N(0, kT/m) per component.
    Written as v' = dv + <v - dv>_cell: one per-cell sum and one gather."""
    dv = torch.randn(v.shape, generator=gen, dtype=v.dtype, device=v.device)
    dv *= math.sqrt(kT / mass)
    cnt = b.counts.to(v.dtype)
    mean = cell_sum(v - dv, b.cell, b.n_cells) / cnt.clamp(min=1)
    torch.add(dv, mean.index_select(1, b.cell), out=v)
    return None


def _position_moments(r):
    """Per-particle rows [x, y, z, xx, yy, zz, xy, xz, yz] used for centres and inertia tensors."""
    return torch.cat((r, r * r, torch.stack((r[0] * r[1], r[0] * r[2], r[1] * r[2]))), 0)


def collide_at_a(v, b: Binning, gen, kT: float = 1.0, mass: float = 1.0):
    """MPCD-AT+a, thesis L2797: v' = u + dv - <dv> + omega x x_c with
    I_xi omega = L_xi - L_rand (angular momentum about the cell centre of mass is unchanged)."""
    C = b.n_cells
    dv = torch.randn(v.shape, generator=gen, dtype=v.dtype, device=v.device)
    dv *= math.sqrt(kT / mass)
    w = v - dv
    rows = torch.cat((_position_moments(b.r), w, cross(b.r, w)), 0)  # 15 rows
    s = cell_sum(rows, b.cell, C)
    cnt = b.counts.to(v.dtype)
    I, xc = inertia_about_com(cnt, s[0:3], s[3:9])
    nn = cnt.clamp(min=1)
    W = s[9:12] / nn
    L = s[12:15] - cross(xc, s[9:12])          # sum (r - xc) x (v - dv)
    omega = solve_inertia(I, L)
    g = torch.cat((W, omega, xc), 0).index_select(1, b.cell)   # (9, M)
    v.copy_(dv)
    v += g[0:3]
    v += cross(g[3:6], b.r - g[6:9])
    return None


# 13 collision-plane normals of the extended rule: 3 faces, 6 edges, 4 corners (paper I fig. 1b, L6115)
def _extended_directions():
    d = [(1, 0, 0), (0, 1, 0), (0, 0, 1),
         (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1),
         (1, 1, 1), (1, 1, -1), (1, -1, 1), (1, -1, -1)]
    t = torch.tensor(d, dtype=torch.float64)
    return (t / t.norm(dim=1, keepdim=True)).T.contiguous()   # (3, 13)


EXTENDED_DIRECTIONS = _extended_directions()


def collision_probability(du, nA, nB, c: float, probability: str):
    """Collision probability of a cell: bounded eq. (5) p = Theta(du)[1 - exp(-c du nA nB)], or
    eq. (6) p = min(1, Theta(du) c du nA nB) (paper I, thesis L6160-L6170)."""
    rate = c * du.clamp(min=0) * nA * nB
    if probability == "bounded":
        return -torch.expm1(-rate)
    return rate.clamp(max=1.0)


def collide_extended(v, b: Binning, gen, c: float = 0.01, probability: str = "bounded",
                     angular_momentum: bool = True, kT: float = 1.0, mass: float = 1.0):
    """Extended MPCD with a non-ideal equation of state, eq. (2)-(9) of paper I (thesis L6090-L6185).

    Per cell: a random normal n out of 13, plane through the centre of mass, halves A (n points
    into A) and B. Mean normal velocities relative to n.u: vA, vB; du = vB - vA. With probability
    p(du) the cell collides: A takes over B's normal momentum and vice versa (eq. 7), plus
    Maxwell-Boltzmann noise with its mean per half removed (eqs. 8-9); then the angular-momentum
    correction (second line of eq. 2). Tangential components are untouched.
    Returns chi (n_cells,) bool, the cells that collided."""
    C = b.n_cells
    dtype, dev = v.dtype, v.device
    dirs = EXTENDED_DIRECTIONS.to(dtype=dtype, device=dev)
    k = torch.randint(0, 13, (C,), generator=gen, device=dev)
    cnt = b.counts.to(dtype)
    nn = cnt.clamp(min=1)
    xc = cell_sum(b.r, b.cell, C) / nn
    kc = k.index_select(0, b.cell)
    nhat = dirs.index_select(1, kc)                                  # (3, M)
    xcn = (xc * dirs.index_select(1, k)).sum(0)                      # n . x_xi per cell
    proj = (b.r * nhat).sum(0) - xcn.index_select(0, b.cell)         # n . (x_i - x_xi)
    inA = proj > 0
    wn = (v * nhat).sum(0)                                           # normal velocity
    inAf = inA.to(dtype)
    s = cell_sum(torch.stack((inAf, inAf * wn, wn)), b.cell, C)
    nA, WA, W = s[0], s[1], s[2]
    nB = cnt - nA
    un = W / nn                                                      # n . u_xi
    vA = torch.where(nA > 0, WA / nA.clamp(min=1) - un, torch.zeros_like(un))
    vB = torch.where(nB > 0, (W - WA) / nB.clamp(min=1) - un, torch.zeros_like(un))
    du = vB - vA                                                     # eq. (3)
    p = collision_probability(du, nA, nB, c, probability)
    chi = torch.rand(C, generator=gen, dtype=dtype, device=dev) < p
    # only particles of colliding cells change
    idx = torch.nonzero(chi.index_select(0, b.cell)).squeeze(1)
    if idx.numel() == 0:
        return chi
    cs = b.cell.index_select(0, idx)
    a_s = inA.index_select(0, idx)
    half = cs * 2 + a_s.to(torch.int64)                               # (cell, half) bins
    mb = torch.randn(idx.numel(), generator=gen, dtype=dtype, device=dev) * math.sqrt(kT / mass)
    nhalf = torch.stack((nB, nA), 1).reshape(-1)                      # index 2c: B, 2c+1: A
    mb_mean = torch.zeros(2 * C, dtype=dtype, device=dev).index_add_(0, half, mb) / nhalf.clamp(min=1)
    # eq. (7): A particles get (nB/nA) vB, B particles (nA/nB) vA; eq. (8): + dv_MB - <dv_MB>_half
    ratio_other = torch.where(a_s, (nB / nA.clamp(min=1)).index_select(0, cs) * vB.index_select(0, cs),
                              (nA / nB.clamp(min=1)).index_select(0, cs) * vA.index_select(0, cs))
    wn_new = un.index_select(0, cs) + ratio_other + mb - mb_mean.index_select(0, half)
    dw = wn_new - wn.index_select(0, idx)
    ns = nhat.index_select(1, idx)
    dv = ns * dw
    if angular_momentum:
        # second line of eq. (2): remove the angular momentum the normal kicks carry, I^-1 dL x x_c
        rs = b.r.index_select(1, idx) - xc.index_select(1, cs)
        rows = torch.cat((_position_moments(rs)[3:], cross(rs, dv)), 0)   # 6 + 3 rows about x_xi
        sc = cell_sum(rows, cs, C)
        zero = torch.zeros(3, C, dtype=dtype, device=dev)
        I, _ = inertia_about_com(cnt, zero, sc[0:6])
        omega = solve_inertia(I, sc[6:9])
        dv -= cross(omega.index_select(1, cs), rs)
    v.index_add_(1, idx, dv)
    return chi
