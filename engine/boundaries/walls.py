"""No-slip slit walls normal to z at z = 0 and z = Lz (physics.md sec. 3): bounce-back at the
crossing point, v' = -v (thesis eq. 3.15, L3225), and ghost particles of a wall at rest in the
wall parts of the cut cell layers (thesis eq. 3.16, L3260)."""
from __future__ import annotations

import torch

from engine.core.random_numbers import fill_normal_rows, poisson_group_points
from engine.core.workspace import flat_rows
from engine.core.operation import Operation
from engine.core.kernel_registry import kernel


def wall_ghost_layers(cells, shift_z: float):
    """The two cut cell layers of a slit and the part of each inside a wall: [(layer, z_lo, z_hi)]
    (thesis eq. 3.16, L3260). Layer 0 spans z in [-s, 1 - s), layer Lz spans [Lz - s, Lz + 1 - s)."""
    Lz = cells[2]
    out = []
    if 0.0 < shift_z < 1.0:
        out.append((0, -shift_z, 0.0))
        out.append((Lz, float(Lz), Lz + 1.0 - shift_z))
    return out


@kernel
def wall_ghost_state(x, v, cell, u, s, flow, n_bottom, Lx: int, Ly: int, Lz: float):
    """Wall ghosts of both cut layers in one pass (eq. (3.16), thesis L3260): the first n_bottom
    points (a 0-d tensor) lie in the bottom layer's wall part z in [-s_z, 0), the others in the
    top layer's, z in [Lz, Lz + 1 - s_z); point i at place u in its column cell (cell (i, j)
    covers x in [i - s_x, i + 1 - s_x), y likewise; s the grid shift (3,)). Positions into the
    rows x. v holds the thermal velocities; with the mirror ghosts (`flow`: 3 rows of the
    time-averaged near-wall flow over 2 Lx Ly columns, else an empty list) the odd reflection of
    the near-wall flow is added (no slip): -2 u_layer d at depth d behind the wall, where u_layer (update_wall_flow) is the time-averaged
    fluid velocity of the cell layer next to the wall of the ghost's column (a flow that vanishes
    at the wall and is linear across the layer has mean u_layer there, gradient 2 u_layer).
    Why: with zero-mean ghosts the mean velocity of a cut cell in a shear flow v = g z exceeds the
    no-slip (odd) extension at the cell's centre by g s^2 / 2 (the fluid part [0, 1 - s) has mean
    g (1 - s) / 2 and weight 1 - s; the odd extension gives g (1/2 - s)), so collisions drag the
    wall layer: a slip length of 0.16 a0 for MPCD-AT (measured). The reflected flow makes the cut
    cell's mean that of the odd extension, exact for flows linear near the wall."""
    top = torch.arange(cell.shape[0], device=cell.device) >= n_bottom
    sz = s[2]
    gx = torch.remainder(cell, Lx).to(u[0].dtype) + u[0] - s[0]
    gy = torch.div(cell, Lx, rounding_mode="floor").to(u[0].dtype) + u[1] - s[1]
    gz = torch.where(top, Lz + (1.0 - sz) * u[2], sz * u[2] - sz)
    x[0].copy_(gx)
    x[1].copy_(gy)
    x[2].copy_(gz)
    if flow:
        col = (torch.remainder(torch.floor(gx).to(torch.int64), Lx)
               + Lx * torch.remainder(torch.floor(gy).to(torch.int64), Ly) + (Lx * Ly) * top.to(torch.int64))
        depth = torch.where(top, gz - Lz, -gz)                   # > 0 behind the wall
        for k in range(3):
            v[k].copy_(v[k] - 2.0 * depth * flow[k].index_select(0, col))


def fill_wall_ghosts(cells, shift, n0: float, kT: float, mass: float,
                     gen: torch.Generator, dtype, device, kernels=None, counter_rng=None, flow=None,
                     thermal: bool = True):
    """Ghost particles in the wall parts of cut cells: Poisson(n0 * wall volume) per cell,
    uniform positions in the wall part, Maxwell-Boltzmann velocities of a wall at rest
    (thesis eq. 3.16, L3260); with `flow` (2, 3, Lx Ly), the mirror ghosts' reflected near-wall
    flow added (`wall_ghost_state`). Both layers are drawn together
    (random_numbers.poisson_group_points) and built by one fused pass (`wall_ghost_state`). The
    draws come from `counter_rng` through the fused kernels when given (engine.core.random_numbers),
    else from the torch generator. `shift`: the grid shift (3,) tensor. `thermal=False`: the mean
    velocities only, for a collision that draws the ghosts' thermal part
    (fluid.rules.Rule.ghost_noise_in_collision). Returns (x, v) (3, Ng)."""
    from engine.core.kernel_registry import EAGER
    kern = kernels or EAGER
    Lx, Ly, _ = cells
    s = shift.to(dtype)
    sz = float(s[2])
    if not wall_ghost_layers(cells, sz):
        z = torch.zeros(3, 0, dtype=dtype, device=device)
        return z, z.clone()
    cell, u, counts = poisson_group_points(Lx * Ly, (n0 * sz, n0 * (1.0 - sz)), dtype, device, gen, kern,
                                           counter_rng)
    ng = cell.shape[0]
    x = torch.empty(3, ng, dtype=dtype, device=device)
    v = flat_rows((3, ng), dtype, device)           # rows to normal_rows as the workspace's
    if ng == 0:
        return x, v
    if thermal:
        fill_normal_rows(v, (kT / mass) ** 0.5, gen, kern, counter_rng)
    else:
        v.zero_()
    rows = list(flow.transpose(0, 1).reshape(3, 2 * Lx * Ly)) if flow is not None else []
    kern.wall_ghost_state(list(x), list(v), cell, list(u), s, rows,
                          torch.tensor(counts[0], dtype=torch.int64, device=device), int(Lx), int(Ly),
                          float(cells[2]))
    return x, v


#: relaxation time, in time units, of the time-averaged near-wall flow that mirror ghosts reflect:
#: the instantaneous mean of the ~n0 particles of a column's wall layer is mostly thermal noise,
#: and reflecting the noise feeds it back (an SRD slit heats without bound). The window is in
#: time units, not steps, so that it averages over the same physical time at every rule's dt (at
#: the extended rule's dt = 0.005 a window of a fixed number of steps would be nearly the
#: instantaneous, noisy mean)
WALL_FLOW_TIME = 5.0
#: the average is updated every WALL_FLOW_EVERY steps (weight WALL_FLOW_EVERY dt / WALL_FLOW_TIME):
#: the same response time at a fifth of the cost (1.5 ms per update for 1.1e5 particles,
#: benchmarks/wall_ghost_cost.py)
WALL_FLOW_EVERY = 5


def wall_flow_weight(dt: float) -> float:
    """Weight of one update of the exponential wall-flow average (one every WALL_FLOW_EVERY steps)."""
    return min(1.0, WALL_FLOW_EVERY * dt / WALL_FLOW_TIME)


def update_wall_flow(flow, x_f, v_f, cells, first: bool, weight: float):
    """Exponential time average (weight per update, wall_flow_weight) of the fluid velocity in
    the layer next to each wall, per (x, y) column of the unshifted grid: flow (2, 3, Lx Ly),
    [bottom z in [0, 1), top z in [Lz - 1, Lz)]. Columns without particles this time keep their value."""
    Lx, Ly, Lz = cells
    dev, dt_ = flow.device, flow.dtype
    w = 1.0 if first else weight
    z = x_f[2]
    f = torch.nonzero((z < 1.0) | (z >= Lz - 1.0)).squeeze(1)
    if f.numel() == 0:
        return
    xs = x_f.index_select(1, f)
    layer = (xs[2] >= 0.5 * Lz).to(torch.int64)                 # 0 bottom, 1 top
    col = (torch.floor(xs[0]).to(torch.int64).clamp_(0, Lx - 1)
           + Lx * torch.floor(xs[1]).to(torch.int64).clamp_(0, Ly - 1) + Lx * Ly * layer)
    vals = torch.cat([v_f.index_select(1, f), torch.ones(1, f.numel(), dtype=dt_, device=dev)]).T
    sums = torch.zeros(2 * Lx * Ly, 4, dtype=dt_, device=dev).index_add_(0, col, vals)
    cnt = sums[:, 3]
    mean = (sums[:, :3] / cnt.clamp(min=1.0).unsqueeze(1)).T.reshape(3, 2, Lx * Ly).transpose(0, 1)
    have = (cnt > 0).reshape(2, 1, Lx * Ly)
    flow.copy_(torch.where(have, flow + w * (mean - flow), flow))


@kernel
def wall_bounce_hits(x, v, idx, a, Lz: float, dt: float):
    """The particles idx (H,) that left [0, Lz] in the last free flight, bounced at the wall
    (thesis L3225, v' = -v at the wall), as one fused pass: taken back to the crossing point,
    their velocity reversed there, streamed for the remaining time. `a`: the body-force
    acceleration along x (a 1-element or per-particle tensor, or None), which does not change the
    crossing time because it has no z component. Returns the new (x, v) (3, H)."""
    xs = [x[k].index_select(0, idx) for k in range(3)]
    vs = [v[k].index_select(0, idx) for k in range(3)]
    over = torch.where(xs[2] < 0, xs[2], xs[2] - Lz)          # distance beyond the wall (signed like v_z)
    t = (over / vs[2]).clamp(min=0.0, max=dt)                 # time since the crossing
    xc = [xs[k] - vs[k] * t for k in range(3)]
    vn = [-vs[k] for k in range(3)]
    if a is not None:
        ai = a if a.shape[0] == 1 else a.index_select(0, idx)
        xc[0] = xc[0] + 0.5 * ai * t * t
        vn[0] = vn[0] + ai * t
    xn = [xc[k] + vn[k] * t for k in range(3)]
    if a is not None:
        xn[0] = xn[0] + 0.5 * ai * t * t
        vn[0] = vn[0] + ai * t
    xn[2] = xn[2].clamp(0.0, Lz)
    return torch.stack(xn, 0), torch.stack(vn, 0)


def bounce_back_walls(x, v, Lz: float, dt: float, accel_x=None, ws=None):
    """No-slip bounce-back at walls z = 0 and z = Lz at the exact crossing point (thesis L3225,
    v' = -v at the wall): the particles that left [0, Lz] (kernels.wall_flag) bounced by
    `wall_bounce_hits`. `accel_x` is the body-force acceleration along x (a scalar or a
    per-particle tensor). `ws`: the run's workspace (its kernels, compiled or not).
    Returns the indices of the bounced particles (their momentum change goes to the walls)."""
    from engine.core.kernel_registry import EAGER
    z = x[2]
    if ws is not None:
        k = ws.k
        flag = ws.get("wall_flag", (z.shape[0],), dtype=torch.uint8)
    else:
        k = EAGER
        flag = torch.empty(z.shape[0], dtype=torch.uint8, device=z.device)
    k.wall_flag(flag, z, float(Lz))
    out = torch.nonzero(flag).squeeze(1)
    if out.numel() == 0:
        return out
    a = None
    if accel_x is not None:
        a = torch.as_tensor(accel_x, dtype=x.dtype, device=x.device).reshape(-1)
    xn, vn = k.wall_bounce_hits(x, v, out, a, float(Lz), float(dt))
    x.index_copy_(1, out, xn)
    v.index_copy_(1, out, vn)
    return out


# ---------------------------------------------------------------- plan operations
class BounceBackWalls(Operation):
    """No-slip bounce-back at the walls z = 0 and z = Lz: a particle that crossed a wall is put
    back at the crossing point with reversed velocity for the rest of the step (thesis L3225).
    Buffer: the flags of the particles that left the slit (N, uint8)."""
    name = "bounce_back_walls"

    def what(self):
        return "no-slip bounce-back at z = 0, Lz at the crossing point (thesis L3225)"

    def scratch(self):
        return {"wall_flag": ("particles out of the slit (N) uint8", (self.s.N,), torch.uint8)}

    def __call__(self, sim):
        accel = sim.body_accel_x
        bounce_back_walls(sim.x_fluid, sim.v_fluid, float(sim.cells[2]), sim.scene.fluid.dt, accel, ws=sim.ws)


class WallGhosts(Operation):
    """Ghost particles at density n0 in the wall parts of cut cells (eq. (3.16)): zero mean
    velocity (`thermal`, the papers') or the reflected mean of the near-wall flow (`mirror`).
    Buffer: the ghosts' random numbers (6, G)."""
    name = "wall_ghosts"

    def what(self):
        return ("ghost particles in the wall parts of cut cells, eq. (3.16) thesis L3260"
                + (", mean velocity the odd reflection of the time-averaged near-wall flow (no slip)"
                   if self.scene.boundaries.walls.ghosts == "mirror" else ", zero mean"))

    def held(self):
        return {"ghost random numbers (6, G)": 6 * self.s.G * self.s.isz}

    def __call__(self, sim):
        f = sim.scene.fluid
        flow = None
        if sim.scene.boundaries.walls.ghosts == "mirror":
            Lx, Ly, _ = sim.cells
            first = sim.wall_flow is None
            if first:
                sim.wall_flow = torch.zeros(2, 3, Lx * Ly, dtype=sim.dtype, device=sim.device)
            if first or sim.step_count % WALL_FLOW_EVERY == 0:
                update_wall_flow(sim.wall_flow, sim.x_fluid, sim.v_fluid, sim.cells, first,
                                 wall_flow_weight(f.dt))
            flow = sim.wall_flow
        gx, gv = fill_wall_ghosts(sim.cells, sim.shift, f.n0, f.kT, f.mass, sim.gen, sim.dtype, sim.device,
                                  kernels=sim.ws.k, counter_rng=sim.ws.counter_rng, flow=flow,
                                  thermal=not sim.ghost_noise_in_collision)
        sim.append_ghosts(gx, gv)


@kernel
def wall_flag(flag, z, Lz: float):
    """flag (uint8) = 1 where z left [0, Lz] (crossed a wall in the last free flight)."""
    flag.copy_(torch.where((z < 0.0) | (z > Lz), 1, 0).to(torch.uint8))
