"""Streaming step and boundaries: free flight (with body force), periodic wrap, Lees-Edwards
shear boundaries and no-slip bounce-back at slit walls (physics.md sec. 1 and 3)."""
from __future__ import annotations

import torch


def stream(x, v, dt: float):
    """Free flight, eq. (1) of paper I (thesis L6056): x += v dt."""
    x.add_(v, alpha=dt)


def body_force_acceleration(x, kind: str, g, Ly: float):
    """Per-particle acceleration along x for the double-Poiseuille set-up (thesis L6935):
    +g for y < Ly/2, -g above. Returns a (M,) tensor; uniform forces need no tensor."""
    return torch.where(x[1] < 0.5 * Ly, g[0], -g[0]).to(x.dtype)


def stream_accelerated(x, v, dt: float, kind: str, g, Ly: float):
    """Free flight under a constant body force: x += v dt + g dt^2/2, v += g dt."""
    if kind == "uniform":
        for d in range(3):
            if g[d] != 0.0:
                x[d].add_(v[d], alpha=dt).add_(0.5 * g[d] * dt * dt)
                v[d].add_(g[d] * dt)
            else:
                x[d].add_(v[d], alpha=dt)
        return
    ax = body_force_acceleration(x, kind, g, Ly)
    x.add_(v, alpha=dt)
    x[0].add_(ax, alpha=0.5 * dt * dt)
    v[0].add_(ax, alpha=dt)


def wrap_periodic(x, L: float, dim: int):
    """Fold coordinate `dim` back into [0, L] (x = L can occur by rounding; the binning's
    extended layers take it)."""
    xd = x[dim]
    xd.sub_(torch.floor(xd * (1.0 / L)) * L)


def wrap_box(x, L: torch.Tensor, inv_L: torch.Tensor, tmp: torch.Tensor):
    """Fold all three coordinates into the periodic box in three passes; L, inv_L (3, 1)."""
    torch.mul(x, inv_L, out=tmp)
    tmp.floor_()
    x.addcmul_(tmp, L, value=-1.0)


def lees_edwards_wrap(x, v, cells, offset: float, shear_rate: float):
    """Lees-Edwards boundary in y (thesis L6907-L6919): crossing the top (y >= Ly) re-enters at the
    bottom with x - offset and v_x - shear_rate*Ly; crossing the bottom the opposite. Wraps x and
    z periodically too. Returns the x momentum per unit mass the boundary added (for stress checks)."""
    Lx, Ly, Lz = cells
    y = x[1]
    k = torch.floor(y / Ly)                     # +1 crossed top, -1 crossed bottom
    moved = torch.nonzero(k != 0).squeeze(1)
    dp = 0.0
    if moved.numel():
        kk = k.index_select(0, moved)
        x[1, moved] -= kk * Ly
        x[0, moved] -= kk * offset
        dvx = -kk * (shear_rate * Ly)
        v[0, moved] += dvx
        dp = float(dvx.sum())
    wrap_periodic(x, Lx, 0)
    wrap_periodic(x, Lz, 2)
    wrap_periodic(x, Ly, 1)
    return dp


def gather_columns(x, idx):
    """x[:, idx] as a (3, P) tensor, gathered row by row: index_select along dim 1 of a strided
    view of the particle buffer first copies the whole buffer (5 ms for 300 columns of 1.3e6,
    measured)."""
    return torch.stack([x[i].index_select(0, idx) for i in range(3)])


def bounce_back_walls(x, v, Lz: float, dt: float, accel_x=None, ws=None):
    """No-slip bounce-back at walls z = 0 and z = Lz at the exact crossing point (thesis L3225,
    v' = -v at the wall). Particles that left [0, Lz] during the last free flight are taken back to
    the crossing point, their velocity reversed there, and streamed for the remaining time.
    `accel_x` is the body-force acceleration along x (a scalar or a per-particle tensor), which
    does not change the crossing time because it has no z component. `ws`: the run's workspace,
    for the fused search of the crossing particles.
    Returns the indices of the bounced particles (their momentum change goes to the walls)."""
    z = x[2]
    if ws is not None:                      # fused flag (engine.kernels.wall_flag)
        flag = ws.get("wall_flag", (z.shape[0],), dtype=torch.uint8)
        ws.k.wall_flag(flag, z, float(Lz))
        out = torch.nonzero(flag).squeeze(1)
    else:
        out = torch.nonzero((z < 0) | (z > Lz)).squeeze(1)
    if out.numel() == 0:
        return out
    zs = z.index_select(0, out)
    vs = gather_columns(v, out)
    over = torch.where(zs < 0, zs, zs - Lz)            # distance beyond the wall (signed like v_z)
    t_o = (over / vs[2]).clamp(min=0.0, max=dt)          # time since the crossing
    xs = gather_columns(x, out)
    xc = xs - vs * t_o
    vc = vs.clone()
    if accel_x is not None:
        a = accel_x if not torch.is_tensor(accel_x) or accel_x.dim() == 0 else accel_x.index_select(0, out)
        xc[0] += 0.5 * a * t_o * t_o
        vc[0] -= a * t_o
    vn = -vc
    xn = xc + vn * t_o
    if accel_x is not None:
        xn[0] += 0.5 * a * t_o * t_o
        vn[0] += a * t_o
    xn[2] = xn[2].clamp(0.0, Lz)
    x[:, out] = xn
    v[:, out] = vn
    return out
