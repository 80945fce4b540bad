"""Per-cell quantities shared by the collision rules: cross products in the row layout, inertia
tensors about the cell centre of mass and their solution, the cell angular velocity, the
thermal draws of the Andersen-thermostat rules; the fused cell-rotation kernel."""
from __future__ import annotations

import math

import torch

from engine.core.workspace import Workspace
from engine.fluid.grid import Binning
from engine.core.kernel_registry import kernel


def inertia_rows(n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5):
    """Per cell, in rows: the centre of mass x_xi = sum r / n and the inertia tensor (per unit
    mass) about it, I = sum(|r|^2 - r r) - n(|x_xi|^2 - x_xi x_xi), as its six components
    (xx, yy, zz, xy, xz, yz); sr = sum r, q = sums (xx, yy, zz, xy, xz, yz) about the cell corner.
    Returns (x_xi (3), I (6)). The row form of inertia_about_com, for the fused kernels."""
    nn = n.clamp(min=1.0)
    x0, x1, x2 = sr0 / nn, sr1 / nn, sr2 / nn
    cxx = q0 - nn * x0 * x0
    cyy = q1 - nn * x1 * x1
    czz = q2 - nn * x2 * x2
    I = (cyy + czz, cxx + czz, cxx + cyy, nn * x0 * x1 - q3, nn * x0 * x2 - q4, nn * x1 * x2 - q5)
    return (x0, x1, x2), I


def solve_rows(I, L0, L1, L2, tiny: float):
    """omega = I^-1 L per cell by the closed-form adjugate inverse, I as six component rows;
    `good` is False where det(I) <= tiny trace(I)^3 (n < 3 or collinear particles), and omega
    is 0 there: the caller treats those cells with a pseudo-inverse (solve_inertia). The row
    form of solve_inertia's regular branch, for the fused kernels. Returns (o0, o1, o2, good)."""
    a, b, c, d, e, f = I
    A00, A01, A02 = b * c - f * f, e * f - d * c, d * f - b * e
    A11, A12, A22 = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A00 + d * A01 + e * A02
    tr = a + b + c
    good = det > tiny * tr * tr * tr
    inv_det = torch.where(good, 1.0 / torch.where(good, det, torch.ones_like(det)), torch.zeros_like(det))
    return ((A00 * L0 + A01 * L1 + A02 * L2) * inv_det, (A01 * L0 + A11 * L1 + A12 * L2) * inv_det,
            (A02 * L0 + A12 * L1 + A22 * L2) * inv_det, good)


@kernel
def cell_rotation(n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5, l0, l1, l2, w0, w1, w2, tiny: float):
    """Per-cell angular velocity omega = I^-1 L (thesis L2797; eq. (2) of paper I).

    n: particles per cell; sr = sum r, q = sums (xx, yy, zz, xy, xz, yz) about the cell corner;
    l = sum r x w and w = sum w, so that L about the centre of mass is l - x_xi x w (pass zeros
    for w when l is already about the centre). I and x_xi: inertia_rows; omega: solve_rows
    (`good` False where the caller needs the pseudo-inverse).
    Returns omega (3), good, x_xi (3)."""
    (x0, x1, x2), I = inertia_rows(n, sr0, sr1, sr2, q0, q1, q2, q3, q4, q5)
    o0, o1, o2, good = solve_rows(I, l0 - (x1 * w2 - x2 * w1), l1 - (x2 * w0 - x0 * w2),
                                  l2 - (x0 * w1 - x1 * w0), tiny)
    return o0, o1, o2, good, x0, x1, x2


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


# Ghost noise in the collision (Rule.ghost_noise_in_collision, engine.fluid.rules): the rules whose
# collision draws a thermal velocity dv for every particle of a cell, ghosts included (MPCD-AT
# eq. (3.3), MPCD-AT+a). A ghost enters such a collision only through v - dv:
# the cell sums take v - dv, and its new velocity dv + <v - dv> (+ omega x r for AT+a), so its
# momentum change v' - v handed to a rod (eq. 3.16), depends on v and dv only through dv - v.
# A ghost's velocity is its mean u_g (rigid motion + slip, the mirror flow) plus a Maxwell-Boltzmann
# part eta, so dv - v = (dv - eta) - u_g with dv - eta ~ N(0, 2 kT/m). The ghosts of these rules
# therefore get their mean velocity only, and the collision draws their dv with twice the
# variance (thermal_draws, n_fluid): every fluid velocity and rod impulse has the same
# distribution, from one draw per ghost instead of two (1.9 ms of the small slit's step, measured).
# SRD and the extended rule draw no dv and keep the ghosts' own thermal velocities.


def thermal_draws(ws: Workspace, gen, M: int, kT: float, mass: float, n_fluid: int | None = None) -> torch.Tensor:
    """Maxwell-Boltzmann velocities dv ~ N(0, kT/m) per component, (3, M), in a reused buffer:
    from the counter-based generator (fused kernel) when the run has one (run.rng), else from
    the torch generator. With `n_fluid`, the columns from n_fluid on are ghosts without a thermal
    velocity of their own, whose dv has variance 2 kT/m (GHOST_NOISE_IN_COLLISION)."""
    from engine.core.random_numbers import fill_normal_rows
    dv = fill_normal_rows(ws.get("at_dv", (3, M)), math.sqrt(kT / mass), gen, ws.k, ws.counter_rng)
    if n_fluid is not None and n_fluid < M:
        dv[:, n_fluid:].mul_(math.sqrt(2.0))
    return dv

