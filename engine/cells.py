"""Per-cell reductions (index_add_ along dim 1 of (K, M) tensors) and small per-cell algebra."""
from __future__ import annotations

import torch


def cell_sum(values: torch.Tensor, cell: torch.Tensor, n_cells: int) -> torch.Tensor:
    """Sum of (K, M) per-particle values into (K, n_cells)."""
    out = torch.zeros(values.shape[0], n_cells, dtype=values.dtype, device=values.device)
    return out.index_add_(1, cell, values)


def cross(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Cross product of (3, M) tensors (torch.linalg.cross wants the dim last; this avoids a copy)."""
    return torch.stack((a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0]))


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

    Closed-form adjugate inverse; cells whose inertia tensor is singular (n < 3 particles or
    collinear particles) use the pseudo-inverse, which for n = 2 restores the angular
    momentum about every axis it can carry; empty and single-particle cells get omega = 0."""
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
    bad = torch.nonzero(~good & (scale > tiny)).squeeze(1)
    if bad.numel():
        Ib = I[:, bad]
        M = torch.stack((torch.stack((Ib[0], Ib[3], Ib[4]), -1),
                         torch.stack((Ib[3], Ib[1], Ib[5]), -1),
                         torch.stack((Ib[4], Ib[5], Ib[2]), -1)), -2)
        wb = (torch.linalg.pinv(M.double(), hermitian=True) @ L[:, bad].T.double().unsqueeze(-1)).squeeze(-1)
        omega[:, bad] = wb.T.to(I.dtype)
    return omega
