"""The four MPCD collision rules, vectorised over all cells (no loops over cells or particles).

Every rule acts in place on v (3, M) of all collision particles (fluid + ghosts), binned by
`engine.fluid.grid.bin_particles`; per-cell sums are `index_add_` reductions (`Binning.cell_sum`),
per-particle values of cell quantities are `index_select` gathers (`Binning.gather`).
Scratch tensors come from a `Workspace` so that no large buffer is allocated per step.
Rule names as on the command line: srd, at, at_a, extended.
"""
from __future__ import annotations

import functools
import math

import torch

from engine.fluid.grid import Binning
from engine.core.workspace import Workspace
from engine.core.operation import Operation


def cross(a: torch.Tensor, b: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
    """Cross product of (3, M) tensors (row layout; torch.linalg.cross wants the dim last)."""
    if out is None:
        out = torch.empty(3, a.shape[1], dtype=a.dtype, device=a.device)
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        torch.mul(a[j], b[k], out=out[i])
        out[i].addcmul_(a[k], b[j], value=-1.0)
    return out


def inertia_about_com(n, s_r, s_rr):
    """Moment-of-inertia tensor (per unit mass) of each cell about its centre of mass.

    n (C,), s_r = sum r (3, C), s_rr = sums (xx, yy, zz, xy, xz, yz) (6, C) about the cell corner.
    Returns the six independent components (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) and the centre xc.
    I = sum(|r|^2 1 - r r^T) - n(|xc|^2 1 - xc xc^T) (parallel-axis theorem)."""
    nn = n.clamp(min=1)
    xc = s_r / nn
    cxx = s_rr[0] - nn * xc[0] * xc[0]
    cyy = s_rr[1] - nn * xc[1] * xc[1]
    czz = s_rr[2] - nn * xc[2] * xc[2]
    cxy = s_rr[3] - nn * xc[0] * xc[1]
    cxz = s_rr[4] - nn * xc[0] * xc[2]
    cyz = s_rr[5] - nn * xc[1] * xc[2]
    I = torch.stack((cyy + czz, cxx + czz, cxx + cyy, -cxy, -cxz, -cyz))
    return I, xc


def solve_inertia(I: torch.Tensor, L: torch.Tensor) -> torch.Tensor:
    """omega = I^{-1} L per cell, I given by its six components (6, C), L (3, C).

    Closed-form adjugate inverse; cells whose inertia tensor is singular (n < 3 or collinear
    particles) use the pseudo-inverse, which for n = 2 restores the angular momentum about every
    axis it can carry; empty and single-particle cells get omega = 0 (no NaN)."""
    a, b, c, d, e, f = I  # xx, yy, zz, xy, xz, yz
    A00 = b * c - f * f
    A01 = e * f - d * c
    A02 = d * f - b * e
    A11 = a * c - e * e
    A12 = d * e - a * f
    A22 = a * b - d * d
    det = a * A00 + d * A01 + e * A02
    scale = (a + b + c).abs() ** 3
    tiny = torch.finfo(I.dtype).eps * 1e3
    good = det > tiny * scale
    inv_det = torch.where(good, 1.0 / torch.where(good, det, torch.ones_like(det)), torch.zeros_like(det))
    w0 = (A00 * L[0] + A01 * L[1] + A02 * L[2]) * inv_det
    w1 = (A01 * L[0] + A11 * L[1] + A12 * L[2]) * inv_det
    w2 = (A02 * L[0] + A12 * L[1] + A22 * L[2]) * inv_det
    omega = torch.stack((w0, w1, w2))
    bad = torch.nonzero(~good & (scale > 0)).squeeze(1)
    if bad.numel():
        Ib = I[:, bad].double()
        M = torch.stack((torch.stack((Ib[0], Ib[3], Ib[4]), -1),
                         torch.stack((Ib[3], Ib[1], Ib[5]), -1),
                         torch.stack((Ib[4], Ib[5], Ib[2]), -1)), -2)
        wb = (torch.linalg.pinv(M, hermitian=True, rtol=1e-9) @ L[:, bad].T.double().unsqueeze(-1)).squeeze(-1)
        omega[:, bad] = wb.T.to(I.dtype)
    return omega


def cell_angular_velocity(ws, n, sr, q, l, w):
    """omega = I^-1 L for every cell from the per-cell sums (see kernels.cell_rotation); cells
    with a singular inertia tensor get the pseudo-inverse solution (n = 2: exact restoration of
    the angular momentum it can carry; n < 2: omega = 0). sr, l, w: 3 rows, q: 6 rows (tensors or
    lists of 1-D tensors). Returns omega and x_xi as lists of 3 rows (C,)."""
    tiny = torch.finfo(n.dtype).eps * 1e3
    o0, o1, o2, good, x0, x1, x2 = ws.k.cell_rotation(n, sr[0], sr[1], sr[2], q[0], q[1], q[2], q[3], q[4], q[5],
                                                      l[0], l[1], l[2], w[0], w[1], w[2], tiny)
    omega, xc = [o0, o1, o2], [x0, x1, x2]
    bad = torch.nonzero(~good & (n > 1)).squeeze(1)
    if bad.numel():
        rows = lambda t, k: torch.stack([t[i].index_select(0, bad) for i in range(k)])  # noqa: E731
        nb = n.index_select(0, bad)
        I, xcb = inertia_about_com(nb, rows(sr, 3), rows(q, 6))
        Lb = rows(l, 3) - cross(xcb, rows(w, 3))
        wb = solve_inertia(I, Lb)
        for i in range(3):
            omega[i] = omega[i].index_copy(0, bad, wb[i])
    return omega, xc


def _inv_counts(b: Binning, dtype):
    return 1.0 / b.counts.to(dtype).clamp(min=1)


def collide_srd(v, b: Binning, gen, ws: Workspace, angle_deg: float, thermostat: bool = False,
                kT: float = 1.0, mass: float = 1.0):
    """Stochastic rotation dynamics, eq. (3.2), thesis L2712: v' = u + R(n, alpha)(v - u),
    random axis n per cell. With `thermostat`, the relative velocities of each cell are rescaled
    to a kinetic energy drawn from the Gamma distribution of 3(n-1) degrees of freedom (L2751)."""
    C, M = b.n_cells, v.shape[1]
    dt_, dev = v.dtype, v.device
    u = ws.zeros("srd_u", (3, C))
    ws.k.scatter_rows(list(u.unbind(0)), b.cell, list(v.unbind(0)))
    b.grid.fold(u)
    u.mul_(_inv_counts(b, dt_))
    axis = ws.get("srd_axis", (3, C))
    if ws.counter_rng is not None:
        ws.k.normal_rows(axis[0], axis[1], axis[2], ws.counter_rng.next_key(), 1.0)
    else:
        torch.randn(3, C, generator=gen, out=axis)
    ws.k.unit_rows(axis[0], axis[1], axis[2])    # (a strided norm over dim 0 cost 60 ms at L = 64)
    b.grid.mirror(axis)
    ca, sa = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if not thermostat:
        ws.k.srd_rotate(v[0], v[1], v[2], b.cell, list(u.unbind(0)), list(axis.unbind(0)), ca, sa)
        return None
    uu = b.gather(u, out=ws.get("srd_uu", (3, M)))
    nn = b.gather(axis, out=ws.get("srd_nn", (3, M)))
    w = ws.get("srd_w", (3, M))
    torch.sub(v, uu, out=w)
    tmp = ws.get("srd_tmp", (3, M))
    ndw = ws.get("srd_ndw", (M,))
    torch.mul(nn, w, out=tmp)
    torch.sum(tmp, 0, out=ndw)
    cr = cross(nn, w, out=tmp)
    # Rodrigues: R w = w cos + (n x w) sin + n (n.w)(1 - cos), stored back into w
    w.mul_(ca).add_(cr, alpha=sa).addcmul_(nn, ndw.expand(3, M), value=1.0 - ca)
    # cell thermostat (thesis L2751): rescale to an energy drawn from Gamma(3(n-1)/2, kT)
    cnt = b.counts.to(dt_)
    torch.mul(w, w, out=tmp)
    torch.sum(tmp, 0, out=ndw)
    e_old = b.cell_sum(ndw.view(1, M))[0] * (0.5 * mass)
    dof_half = 1.5 * (cnt - 1.0)
    ok = dof_half > 0
    e_new = torch._standard_gamma(torch.where(ok, dof_half, torch.ones_like(dof_half)), generator=gen) * kT
    b.grid.mirror(e_new)
    scale = torch.where(ok & (e_old > 0), torch.sqrt(e_new / e_old.clamp(min=1e-30)), torch.ones_like(e_old))
    w.mul_(b.gather(scale.view(1, C), out=ndw.view(1, M)))
    torch.add(uu, w, out=v)
    return None


def thermal_draws(ws: Workspace, gen, M: int, kT: float, mass: float) -> torch.Tensor:
    """Maxwell-Boltzmann velocities dv ~ N(0, kT/m) per component, (3, M), in a reused buffer:
    from the counter-based generator (fused kernel) when the run has one (run.rng), else from
    the torch generator."""
    dv = ws.get("at_dv", (3, M))
    if ws.counter_rng is not None:
        ws.k.normal_rows(dv[0], dv[1], dv[2], ws.counter_rng.next_key(), math.sqrt(kT / mass))
        return dv
    torch.randn(3, M, generator=gen, out=dv)
    if kT != mass:
        dv.mul_(math.sqrt(kT / mass))
    return dv


def collide_at(v, b: Binning, gen, ws: Workspace, kT: float = 1.0, mass: float = 1.0):
    """MPCD-AT, eq. (3.3), thesis L2790: v' = u + dv - <dv>, dv ~ N(0, kT/m) per component.
    Written as v' = dv + <v - dv>_cell: one per-cell sum and one gather."""
    C, M = b.n_cells, v.shape[1]
    dv = thermal_draws(ws, gen, M, kT, mass)
    mean = ws.zeros("at_mean", (3, C))
    rows = list(mean.unbind(0))
    ws.k.at_sums(rows, b.cell, v[0], v[1], v[2], dv[0], dv[1], dv[2])
    b.grid.fold(mean)
    mean.mul_(_inv_counts(b, v.dtype))
    ws.k.at_finish(v[0], v[1], v[2], dv[0], dv[1], dv[2], b.cell, rows)
    return None


def _position_moments(r, out):
    """Rows [x, y, z, xx, yy, zz, xy, xz, yz] of (3, M) positions r, written into out (9, M)."""
    out[0:3].copy_(r)
    torch.mul(r, r, out=out[3:6])
    torch.mul(r[0], r[1], out=out[6])
    torch.mul(r[0], r[2], out=out[7])
    torch.mul(r[1], r[2], out=out[8])
    return out


def collide_at_a(v, b: Binning, gen, ws: Workspace, kT: float = 1.0, mass: float = 1.0):
    """MPCD-AT+a, thesis L2797: v' = u + dv - <dv> + omega x x_c with
    I_xi omega = L_xi - L_rand (angular momentum about the cell centre of mass is unchanged)."""
    C, M = b.n_cells, v.shape[1]
    dv = thermal_draws(ws, gen, M, kT, mass)
    r = b.r
    s = ws.zeros("ata_sums", (15, C))
    ws.k.at_a_sums(list(s.unbind(0)), b.cell, r[0], r[1], r[2], v[0], v[1], v[2], dv[0], dv[1], dv[2])
    b.grid.fold(s)
    cnt = b.counts.to(v.dtype)
    # L about the centre of mass: sum (r - xc) x (v - dv) = sum r x w - xc x sum w
    omega, xc = cell_angular_velocity(ws, cnt, s[0:3], s[3:9], s[12:15], s[9:12])
    W = s[9:12].mul_(_inv_counts(b, v.dtype))
    ws.k.at_a_finish(v[0], v[1], v[2], dv[0], dv[1], dv[2], r[0], r[1], r[2], b.cell, list(W.unbind(0)) + omega + xc)
    return None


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


def collide_extended(v, b: Binning, gen, ws: Workspace, c: float = 0.01, probability: str = "bounded",
                     angular_momentum: bool = True, kT: float = 1.0, mass: float = 1.0):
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
    ws.k.extended_sides(inA, wn, b.cell, r[0], r[1], r[2], v[0], v[1], v[2], e, xcn)
    s2 = ws.zeros("ext_s2", (3, C))
    ws.k.extended_side_sums(list(s2.unbind(0)), b.cell, inA, wn)
    b.grid.fold(s2)
    nA, WA, W = s2.unbind(0)
    chi, chi_phys, gA, gB = ws.k.extended_cell(cnt, nA, WA, W, u[1], b.grid.physical_mask(dev).view(torch.uint8),
                                               float(c), probability == "bounded")
    collides = chi.view(torch.bool)
    # only the particles of colliding cells change (a small fraction of all at the papers' c)
    # (a uint8 gather and nonzero: 1.5 + 3 ms for 2.6e6 particles, against 6 + 5.5 ms for a
    # compiled float-to-flag loop and a float nonzero; measured)
    flag = ws.get("ext_flag", (M,), dtype=torch.uint8)
    torch.index_select(chi, 0, b.cell, out=flag)
    idx = torch.nonzero(flag).squeeze(1)
    m = idx.numel()
    if m == 0:
        return collides
    # the colliding cells get slots 0..K-1 (a periodic image shares its cell's slot), so that
    # the per-cell work below runs over K ~ <chi> C cells and needs no fold
    cells = torch.nonzero(chi_phys).squeeze(1)
    K = cells.numel()
    slot = ws.get("ext_slot", (C,), dtype=torch.int64)
    slot.index_copy_(0, cells, torch.arange(K, device=dev))
    b.grid.mirror(slot)
    cs = torch.empty(m, dtype=torch.int64, device=dev)
    ins, wns, mb = (torch.empty(m, dtype=dtype, device=dev) for _ in range(3))
    rs = torch.empty(3, m, dtype=dtype, device=dev)
    ws.k.extended_gather(cs, ins, wns, rs[0], rs[1], rs[2], idx, b.cell, slot, inA, wn, r[0], r[1], r[2])
    # eq. (8): Maxwell-Boltzmann normal draws for the colliding particles
    if ws.counter_rng is not None:
        ws.k.normal_row(mb, ws.counter_rng.next_key(), math.sqrt(kT / mass))
    else:
        torch.randn(m, generator=gen, out=mb)
        if kT != mass:
            mb.mul_(math.sqrt(kT / mass))
    s3 = torch.zeros(17 if angular_momentum else 2, K, dtype=dtype, device=dev)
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
    ws.k.extended_finish(v[0], v[1], v[2], idx, cs, ins, wns, mb, rs[0], rs[1], rs[2], table, angular_momentum)
    return collides


# ---------------------------------------------------------------- plan operations
class CollideSRD(Operation):
    """CollideSRD (plan operation 'collide_srd')"""
    name = "collide_srd"

    def what(self):
        f = self.scene.fluid
        return "SRD rotation of relative velocities, eq. (3.2) thesis L2712" + (
            " + cell thermostat (thesis L2751)" if f.srd_thermostat else "")

    def buffers(self):
        s, f = self.s, self.scene.fluid
        out = {"cell mean velocity + axis (6, C)": 6 * s.C * s.isz}
        if f.srd_thermostat:
            out["gathered u, axis, relative velocities (9, N+G)"] = 9 * s.M * s.isz
            out["cell energies and Gamma draws (3, C)"] = 3 * s.C * s.isz
        return out

    def __call__(self, sim):
        f = sim.scene.fluid
        collide_srd(sim.v_all, sim.bins, sim.gen, sim.ws, f.srd_angle, f.srd_thermostat, **sim._rule_kw)


class CollideAT(Operation):
    """CollideAT (plan operation 'collide_at')"""
    name = "collide_at"

    def what(self):
        return "MPCD-AT, eq. (3.3) thesis L2790"

    def buffers(self):   # per-particle gathers and sums are fused (engine.core.kernels): per-cell tables only
        s = self.s
        return {"thermal draws (3, N+G)": 3 * s.M * s.isz, "cell means (3, C)": 3 * s.C * s.isz}

    def __call__(self, sim):
        collide_at(sim.v_all, sim.bins, sim.gen, sim.ws, **sim._rule_kw)


class CollideATa(Operation):
    """CollideATa (plan operation 'collide_at_a')"""
    name = "collide_at_a"

    def what(self):
        return "MPCD-AT+a with angular-momentum conservation, thesis L2797"

    def buffers(self):
        s = self.s
        return {"thermal draws (3, N+G)": 3 * s.M * s.isz,
                "cell sums incl. inertia tensors (15, C)": 15 * s.C * s.isz,
                "cell mean, omega, centre (9, C)": 9 * s.C * s.isz}

    def __call__(self, sim):
        collide_at_a(sim.v_all, sim.bins, sim.gen, sim.ws, **sim._rule_kw)


class CollideExtended(Operation):
    """CollideExtended (plan operation 'collide_extended')"""
    name = "collide_extended"

    def what(self):
        f = self.scene.fluid
        return ("extended MPCD, non-ideal EOS, eqs. (2)-(9) paper I, thesis L6090" + f", {f.probability} probability"
                + (", angular-momentum correction" if f.angular_momentum else ""))

    def buffers(self):
        # (+ the colliding cells' particles, ~<chi> (N+G) of them: index, slot, draws, r (7 rows))
        s = self.s
        out = {"half flags, normal velocities (2, N+G)": 2 * s.M * s.isz, "colliding flags (N+G) uint8": s.M,
               "cell draws, normals, half sums (9, C)": 9 * s.C * s.isz, "cell slots (C) int64": 8 * s.C}
        if self.scene.fluid.angular_momentum:
            # 17 sums incl. inertia tensors and 11 per-cell rows over the colliding cells only
            # (<chi> = 0.05 measured at the papers' c = 0.01; sized for up to C/10)
            out["colliding-cell sums incl. inertia tensors (28, C/10)"] = 28 * s.C * s.isz // 10
        return out

    def __call__(self, sim):
        f = sim.scene.fluid
        sim.last_chi = collide_extended(sim.v_all, sim.bins, sim.gen, sim.ws, f.c, f.probability,
                                         f.angular_momentum, **sim._rule_kw)
