"""Synthetic rod trajectories built to be each of the states (for tests and demos).

These are kinematic constructions, not simulations: the motion is prescribed (rods swim,
turn, rattle in cages, swarms translate or rotate, rows slide, groups follow a leader) and the
positions follow from it, so that each trajectory carries the signature the papers give for its state
(:mod:`analysis.states`). Rods are α = 1.75 (N_sq = 10, R = 3, d = R/6 = 0.5, l_S = 10.5),
v0 = 2/3 B1 with B1 = 0.1, snapshots ``frame_interval`` apart.

``python -m analysis.synthetic`` classifies one trajectory per state and prints the features.
"""
from __future__ import annotations

import numpy as np

from .geometry import RodGeometry
from .io import RodTrajectory

GEOMETRY = RodGeometry(n_spheres=10, radius=3.0, spacing=0.5)
B1 = 0.1
V0 = 2.0 / 3.0 * B1


def _unit(theta):
    e = np.zeros(theta.shape + (3,))
    e[..., 0], e[..., 1] = np.cos(theta), np.sin(theta)
    return e


def _wrap(p, lengths):
    p = p.copy()
    p[..., :2] -= lengths * np.floor(p[..., :2] / lengths + 0.5)
    return p


def _random_sequential(rng, n, lengths, theta, geometry=GEOMETRY, avoid=None, gap=0.3, tries=20000):
    """Place n rods with axes ``theta`` at random without sphere overlaps (periodic)."""
    placed = []
    have = np.zeros((0, 2)) if avoid is None else avoid
    for i in range(n):
        for _ in range(tries):
            c = rng.uniform(-0.5, 0.5, 2) * lengths
            s = c + geometry.sphere_offsets[:, None] * np.array([np.cos(theta[i]), np.sin(theta[i])])
            if have.shape[0]:
                d = s[:, None, :] - have[None, :, :]
                d -= lengths * np.round(d / lengths)
                if (d ** 2).sum(-1).min() < (2 * geometry.radius + gap) ** 2:
                    continue
            placed.append(c)
            have = np.vstack([have, s])
            break
        else:
            raise RuntimeError("could not place the rods; lower the area fraction")
    out = np.zeros((n, 3))
    out[:, :2] = placed
    return out


def _lattice(nx, ny, pitch_x, pitch_y, origin=(0.0, 0.0)):
    """Rod centres of a rectangular block of nx × ny aligned rods (axes along x)."""
    x = origin[0] + (np.arange(nx) - 0.5 * (nx - 1)) * pitch_x
    y = origin[1] + (np.arange(ny) - 0.5 * (ny - 1)) * pitch_y
    X, Y = np.meshgrid(x, y)
    p = np.zeros((X.size, 3))
    p[:, 0], p[:, 1] = X.ravel(), Y.ravel()
    return p


def _rotate(p, angle, centre):
    c, s = np.cos(angle), np.sin(angle)
    q = p.copy()
    d = p[:, :2] - centre
    q[:, 0] = centre[0] + c * d[:, 0] - s * d[:, 1]
    q[:, 1] = centre[1] + s * d[:, 0] + c * d[:, 1]
    return q


def _trajectory(name, lengths, pos, e, vel, frame_interval, phi=None):
    n_frames, n = pos.shape[:2]
    dt = 0.005
    steps = np.arange(n_frames, dtype=np.int64) * int(round(frame_interval / dt))
    params = dict(n_spheres=GEOMETRY.n_spheres, radius=GEOMETRY.radius, spacing=GEOMETRY.spacing,
                  aspect_ratio=GEOMETRY.aspect_ratio, chi=0.0, B1=B1, v0=V0, dz=18.0, n0=20, dt=dt,
                  rule="synthetic", synthetic_state=name,
                  phi=n * GEOMETRY.area / (lengths[0] * lengths[1]) if phi is None else phi)
    return RodTrajectory(path=f"<synthetic {name}>", box_edges=np.array([lengths[0], lengths[1], 18.0]),
                         steps=steps, times=steps * dt, positions=_wrap(pos, lengths), orientations=e,
                         velocities=vel, angular_velocities=np.zeros_like(pos), parameters=params)


def disordered(seed=0, n_frames=10, box=150.0, phi=0.1, frame_interval=100.0):
    """Dilute rods at random, random axes, swimming at 1.1 v0 with rotational diffusion."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    n = int(round(phi * box * box / GEOMETRY.area))
    theta = rng.uniform(0, 2 * np.pi, n)
    p = _random_sequential(rng, n, lengths, theta)
    pos, e = [], []
    for _ in range(n_frames):
        pos.append(p.copy()), e.append(_unit(theta))
        p = p + 1.1 * V0 * frame_interval * _unit(theta)
        theta = theta + rng.normal(0, 0.6, n)
    pos, e = np.array(pos), np.array(e)
    vel = 1.1 * V0 * e + rng.normal(0, 0.05 * V0, e.shape) * [1, 1, 0]
    return _trajectory("disordered", lengths, pos, e, vel, frame_interval)


def _swarm_block(nx, ny, centre, angle, geometry=GEOMETRY, gap=0.1):
    """A compact polar block of nx × ny rods side by side, rotated to ``angle``."""
    block = _lattice(nx, ny, geometry.length + gap, 2 * geometry.radius + gap, centre)
    return _rotate(block, angle, np.asarray(centre))


def dynamic_swarms(seed=0, n_frames=10, box=150.0, frame_interval=100.0):
    """Four compact polar swarms of 15 rods moving in their own directions through a
    dilute disordered background; swarms exchange members with the background."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    centres = np.array([[-40.0, -40.0], [40.0, -40.0], [-40.0, 40.0], [40.0, 40.0]])
    angles = rng.uniform(0, 2 * np.pi, 4)
    blocks = [_swarm_block(3, 5, c, a) for c, a in zip(centres, angles)]
    swarm_p = np.concatenate(blocks)
    swarm_theta = np.repeat(angles, 15)
    avoid = GEOMETRY.sphere_positions(swarm_p, _unit(swarm_theta))[:, :2]
    n_bg = 50
    bg_theta = rng.uniform(0, 2 * np.pi, n_bg)
    bg_p = _random_sequential(rng, n_bg, lengths, bg_theta, avoid=avoid, gap=2.0)
    pos, e, vel = [], [], []
    for t in range(n_frames):
        shift = np.repeat(_unit(angles), 15, axis=0) * 0.9 * V0 * frame_interval * t
        turn = np.repeat(rng.normal(0, 0.05, 4), 15)
        p = np.concatenate([swarm_p + shift, bg_p + 1.1 * V0 * frame_interval * t * _unit(bg_theta)])
        th = np.concatenate([swarm_theta + turn, bg_theta + rng.normal(0, 0.3, n_bg)])
        pos.append(p), e.append(_unit(th))
        vel.append(np.concatenate([0.9 * V0 * _unit(swarm_theta), 1.1 * V0 * _unit(bg_theta)]))
    return _trajectory("dynamic swarms", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def single_swarm(seed=0, n_frames=10, box=150.0, frame_interval=100.0):
    """One compact polar swarm holding ~90 % of the rods, moving at 0.8 v0, turning slowly."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    heading = rng.uniform(0, 2 * np.pi)
    swarm_p = _swarm_block(8, 14, (0.0, 0.0), heading)
    n_sw = swarm_p.shape[0]
    avoid = GEOMETRY.sphere_positions(swarm_p, _unit(np.full(n_sw, heading)))[:, :2]
    n_bg = 12
    bg_theta = rng.uniform(0, 2 * np.pi, n_bg)
    bg_p = _random_sequential(rng, n_bg, lengths, bg_theta, avoid=avoid, gap=4.0)
    pos, e, vel = [], [], []
    centre = np.zeros(2)
    for t in range(n_frames):
        th_sw = heading + rng.normal(0, 0.05, n_sw)
        p = np.concatenate([swarm_p + np.r_[centre, 0.0], bg_p + 1.1 * V0 * frame_interval * t * _unit(bg_theta)])
        th = np.concatenate([th_sw, bg_theta])
        pos.append(p), e.append(_unit(th))
        vel.append(np.concatenate([0.8 * V0 * _unit(np.full(n_sw, heading)), 1.1 * V0 * _unit(bg_theta)]))
        centre = centre + 0.8 * V0 * frame_interval * np.array([np.cos(heading), np.sin(heading)])
    return _trajectory("single swarm", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def _dense_packing(nx, ny, geometry=GEOMETRY, gap=0.1):
    pitch_x, pitch_y = geometry.length + gap, 2 * geometry.radius + gap
    return _lattice(nx, ny, pitch_x, pitch_y), np.array([nx * pitch_x, ny * pitch_y])


def _thermal(rng, shape, level=0.3):
    """The thermal part of instantaneous rod velocities (in-plane), ``level`` × v0 per component."""
    return rng.normal(0, level * V0, shape) * [1, 1, 0]


def _caged(rng, sites, rattle=0.05):
    """Rods rattling about their sites (no net displacement)."""
    return sites + rng.uniform(-rattle, rattle, sites.shape) * [1, 1, 0]


def jammed_cluster(seed=0, n_frames=20, frame_interval=100.0, drift=0.0, polar=0.5):
    """A box-spanning dense packing whose rods are blocked: axes ±x (a fraction ``polar`` along
    +x) that barely turn, rods swimming at 0.15 v0 against their neighbours; the whole packing
    moves at ``drift`` v0 along x (a drifting jam) or stays (static, drift 0)."""
    rng = np.random.default_rng(seed)
    p, lengths = _dense_packing(14, 24)
    n = p.shape[0]
    theta = np.where(rng.random(n) < polar, 0.0, np.pi) + rng.normal(0, 0.02, n)
    pos, e, vel = [], [], []
    offset = np.zeros(3)
    for _ in range(n_frames):
        th = theta + rng.normal(0, 0.02, n)
        pos.append(_caged(rng, p) + offset), e.append(_unit(th))
        vel.append(0.15 * V0 * _unit(th) + drift * V0 * np.array([1.0, 0.0, 0.0]) + _thermal(rng, (n, 3)))
        offset = offset + drift * V0 * frame_interval * np.array([1.0, 0.0, 0.0])
    return _trajectory("jammed cluster", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def _lanes(p, width=4):
    """Lane index of every rod of a packing: ``width`` neighbouring rows per lane."""
    rows = np.round((p[:, 1] - p[:, 1].min()) / (2 * GEOMETRY.radius + 0.1)).astype(int)
    return rows // width


def dense_disordered(seed=0, n_frames=20, frame_interval=100.0, correlated=False, flip=0.09):
    """A box-spanning packing (its contacts percolate) whose rods are caged but reorient: each
    rod reverses its axis with probability ``flip`` per snapshot on its own (C_e decays as fast
    as the free rods' of :func:`disordered`) and swims at 0.22 v0 against the cage: dense
    disorder. ``correlated``: the near-boundary twin, whose rods reverse together in lanes of
    four rows (2.3 l_S wide) and swim with their lane, back and forth as it reverses, so that
    their velocities are correlated beyond a rod length."""
    rng = np.random.default_rng(seed)
    p, lengths = _dense_packing(14, 24)
    n = p.shape[0]
    lane = _lanes(p)
    theta = np.where(rng.random(n) < 0.5, 0.0, np.pi)
    if correlated:
        theta = np.where(rng.random(lane.max() + 1) < 0.5, 0.0, np.pi)[lane]
    pos, e, vel = [], [], []
    offset = np.zeros((n, 3))
    for _ in range(n_frames):
        th = theta + rng.normal(0, 0.03, n)
        pos.append(_caged(rng, p) + offset), e.append(_unit(th))
        vel.append(0.22 * V0 * _unit(th) + _thermal(rng, (n, 3)))
        if correlated:     # the lanes swim, back and forth as they reverse
            offset = offset + 0.22 * V0 * frame_interval * _unit(th)
        flips = rng.random(lane.max() + 1)[lane] < flip if correlated else rng.random(n) < flip
        theta = np.where(flips, theta + np.pi, theta)
    name = "dense correlated" if correlated else "dense disordered"
    return _trajectory(name, lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def rotating_swarm(seed=0, n_frames=20, box=150.0, frame_interval=100.0, rim_speed=0.5):
    """One compact swarm of 8 × 14 side-by-side rods rotating rigidly about its centre: the
    rods of the two halves point in opposite directions (anti-parallel sides, thesis
    L8580-L8585), so that the swarm spins with its rim (at the radius of gyration) moving at
    ``rim_speed`` v0; a few dilute rods around it."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    block = _swarm_block(8, 14, (0.0, 0.0), 0.0)
    n_sw = block.shape[0]
    theta0 = np.where(block[:, 1] >= 0, 0.0, np.pi)
    rg = np.sqrt((block[:, :2] ** 2).sum(axis=1).mean())
    omega = -rim_speed * V0 / rg          # the upper half swims along +x: clockwise
    avoid = GEOMETRY.sphere_positions(block, _unit(theta0))[:, :2]
    n_bg = 12
    bg_theta = rng.uniform(0, 2 * np.pi, n_bg)
    reach = np.sqrt((block[:, :2] ** 2).sum(axis=1)).max() + GEOMETRY.length
    bg_p = _random_sequential(rng, n_bg, lengths, bg_theta, avoid=np.vstack([avoid, _ring(reach)]), gap=4.0)
    pos, e, vel = [], [], []
    for t in range(n_frames):
        angle = omega * frame_interval * t
        p = _rotate(block, angle, np.zeros(2))
        th = theta0 + angle + rng.normal(0, 0.03, n_sw)
        v_rot = np.zeros((n_sw, 3))
        v_rot[:, 0], v_rot[:, 1] = -omega * p[:, 1], omega * p[:, 0]
        bg = bg_p + 1.1 * V0 * frame_interval * t * _unit(bg_theta)
        pos.append(np.concatenate([p, bg])), e.append(_unit(np.concatenate([th, bg_theta])))
        vel.append(np.concatenate([v_rot, 1.1 * V0 * _unit(bg_theta)]) + _thermal(rng, (n_sw + n_bg, 3)))
    return _trajectory("rotating swarm", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def _ring(radius, n=200):
    """Points on a circle (kept free of background rods)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)


def dynamic_cluster(seed=0, n_frames=20, frame_interval=100.0, reverse=0.15):
    """A box-spanning dense cluster that deforms: lanes of four rows of rods (axes ±x, one sign
    per lane) slide past each other at 0.4 v0 in their rods' direction, so that the rods'
    neighbours change within a swim time (rods "join or leave constantly", thesis L9732-L9736);
    a lane reverses with probability ``reverse`` per snapshot (C_e decays)."""
    rng = np.random.default_rng(seed)
    p, lengths = _dense_packing(14, 24)
    n = p.shape[0]
    lane = _lanes(p)
    sign = np.where(rng.random(lane.max() + 1) < 0.5, 1.0, -1.0)
    pos, e, vel = [], [], []
    x = np.zeros(lane.max() + 1)
    for _ in range(n_frames):
        shift = np.zeros((n, 3))
        shift[:, 0] = x[lane]
        th = np.where(sign[lane] > 0, 0.0, np.pi) + rng.normal(0, 0.05, n)
        pos.append(_caged(rng, p) + shift), e.append(_unit(th))
        vel.append(0.4 * V0 * _unit(th) + _thermal(rng, (n, 3)))
        x = x + sign * 0.4 * V0 * frame_interval
        sign = np.where(rng.random(sign.size) < reverse, -sign, sign)
    return _trajectory("dynamic cluster", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def swarming(seed=0, n_frames=30, box=300.0, frame_interval=100.0, n_groups=16, speed=0.8):
    """The pullers' swarming (thesis L10055-L10066): groups of a leader and two arms of five
    followers behind it, each arm a chain of rods touching end to end and pointing inwards at
    the leader's path ("comet tails"), moving as one at ``speed`` v0 on gently curved paths,
    in a dilute background of free rods."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    h = 0.5 * GEOMETRY.length - GEOMETRY.radius       # centre to end sphere
    contact = 2 * GEOMETRY.radius * 1.01
    tail = np.array([-h, 0.0])
    local, local_th = [np.zeros(2)], [0.0]
    for side in (1, -1):
        arm = np.pi - np.deg2rad(35) * side          # the arms trail behind the leader's tail
        u = np.array([np.cos(arm), np.sin(arm)])
        for k in range(5):
            local.append(tail + u * (contact + h + k * (2 * h + contact))), local_th.append(arm + np.pi)
    local, local_th = np.array(local), np.array(local_th)
    m = local.shape[0]
    grid = int(np.ceil(np.sqrt(n_groups)))
    centres = np.array([[((i % grid) + 0.5) / grid * box - box / 2, ((i // grid) + 0.5) / grid * box - box / 2]
                        for i in range(n_groups)])
    heading = rng.uniform(0, 2 * np.pi, n_groups)
    turn = rng.normal(0, 0.005, n_groups)
    def place(c, h):
        pts = _rotate(np.c_[local, np.zeros(m)], h, np.zeros(2))[:, :2] + c
        return pts, local_th + h
    avoid = np.concatenate([GEOMETRY.sphere_positions(np.c_[place(c, h)[0], np.zeros(m)], _unit(place(c, h)[1]))[:, :2]
                            for c, h in zip(centres, heading)])
    n_bg = 40
    bg_theta = rng.uniform(0, 2 * np.pi, n_bg)
    bg_p = _random_sequential(rng, n_bg, lengths, bg_theta, avoid=avoid, gap=3.0)
    pos, e, vel = [], [], []
    c = centres.copy()
    bg = bg_p.copy()
    for t in range(n_frames):
        ps, ths, vs = [], [], []
        for g in range(n_groups):
            pts, th = place(c[g], heading[g])
            ps.append(np.c_[pts, np.zeros(m)]), ths.append(th + rng.normal(0, 0.03, m))
            vs.append(np.tile(speed * V0 * _unit(np.array(heading[g])), (m, 1)))
        pos.append(np.concatenate(ps + [bg.copy()])), e.append(_unit(np.concatenate(ths + [bg_theta])))
        bg = bg + 1.1 * V0 * frame_interval * _unit(bg_theta)
        vel.append(np.concatenate(vs + [1.1 * V0 * _unit(bg_theta)]) + _thermal(rng, (n_groups * m + n_bg, 3)))
        c = c + speed * V0 * frame_interval * np.stack([np.cos(heading), np.sin(heading)], axis=1)
        heading = heading + turn
        bg_theta = bg_theta + rng.normal(0, 0.3, n_bg)
    return _trajectory("swarming", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


def turbulent_velocity_field(rng, lengths, n_grid, k_peak, k_cut, low=1.5, high=-1.2, shift=0.0):
    """A random solenoidal 2D field whose velocity correlation, shifted by ``shift`` to
    smaller distances, has the shell spectrum E(k) ∝ k^low below ``k_peak`` and k^high above
    (cut at ``k_cut``); returns a function sampling the field at points (N, 2).

    With ``shift = l_S/2`` the papers' estimator (C_v shifted by l_S/2, thesis L9841) sees
    the prescribed two power laws: the target correlation C_t(R) is built from E(k), moved
    outwards to C_f(R) = C_t(max(R − shift, 0)), and the field is drawn with the (clipped
    non-negative) 2D spectrum of C_f.
    """
    nx, ny = n_grid
    kx = 2 * np.pi * np.fft.fftfreq(nx, lengths[0] / nx)
    ky = 2 * np.pi * np.fft.fftfreq(ny, lengths[1] / ny)
    KX, KY = np.meshgrid(kx, ky)
    k = np.hypot(KX, KY)
    with np.errstate(divide="ignore", invalid="ignore"):
        shell = np.where(k < k_peak, (k / k_peak) ** low, (k / k_peak) ** high)
        shell[(k == 0) | (k > k_cut)] = 0.0
        spectrum = shell / np.where(k > 0, k, 1.0)  # |v̂|² per mode = E(k) / k in 2D
    if shift > 0:
        c_t = np.fft.ifft2(spectrum).real
        dx = np.fft.fftfreq(nx, 1.0 / nx) * lengths[0] / nx
        dy = np.fft.fftfreq(ny, 1.0 / ny) * lengths[1] / ny
        dist = np.hypot(*np.meshgrid(dx, dy))
        edges = np.arange(0.0, dist.max() + 2.0, 1.0)
        which = np.digitize(dist.ravel(), edges) - 1
        profile = np.bincount(which, c_t.ravel(), edges.size) / np.maximum(np.bincount(which, None, edges.size), 1)
        centres = np.concatenate([[0.0], 0.5 * (edges[1:] + edges[:-1])])
        profile = np.concatenate([[c_t[0, 0]], profile[:-1]])
        c_f = np.interp(np.maximum(dist - shift, 0.0), centres, profile)
        spectrum = np.clip(np.fft.fft2(c_f).real, 0.0, None)
        spectrum[0, 0] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = np.sqrt(spectrum) / np.where(k > 0, k, 1.0)  # stream function ψ̂ = v̂ / k
    amp[k == 0] = 0.0
    psi_hat = amp * np.exp(2j * np.pi * rng.random(k.shape))
    vx = np.fft.ifft2(1j * KY * psi_hat).real
    vy = np.fft.ifft2(-1j * KX * psi_hat).real
    norm = np.sqrt((vx ** 2 + vy ** 2).mean())
    vx, vy = vx / norm, vy / norm

    def sample(points):
        i = np.floor((points[:, 0] / lengths[0] + 0.5) * nx).astype(int) % nx
        j = np.floor((points[:, 1] / lengths[1] + 0.5) * ny).astype(int) % ny
        return np.stack([vx[j, i], vy[j, i]], axis=1)
    return sample


def turbulent(seed=0, n_frames=20, box=300.0, phi=0.4, frame_interval=100.0, low=4.0, high=-2.5):
    """Rods at φ = 0.4 in a chaotic pattern of vortices and streaks: velocities sampled from
    a random solenoidal field with E(k) ∝ k^low up to 0.2 k_c and k^high beyond, axes along
    the local velocity; the rods move with it to the next snapshot, where a fresh realisation
    of the field takes over.

    The default spectrum is more sharply peaked than the papers' (k^1 … k^1.9 below, k^−1.1 …
    k^−1.3 above, thesis L9966-L9978), so that 20 snapshots resolve C̃_v's return to positive
    values beyond twice its first zero; with the papers' α = 1.75 exponents (``low=1.9,
    high=-1.2``) that lobe is |C̃_v| ≈ 0.005 and the classifier says ``undecided``."""
    rng = np.random.default_rng(seed)
    lengths = np.array([box, box])
    n = int(round(phi * box * box / GEOMETRY.area))
    k_c = GEOMETRY.wavenumber
    pos, e, vel = [], [], []
    grid = (int(box), int(box))
    p = np.zeros((n, 3))
    p[:, :2] = rng.uniform(-0.5, 0.5, (n, 2)) * lengths
    for _ in range(n_frames):
        v2 = turbulent_velocity_field(rng, lengths, grid, 0.2 * k_c, k_c,
                                      low=low, high=high, shift=0.5 * GEOMETRY.length)(p[:, :2])
        theta = np.arctan2(v2[:, 1], v2[:, 0])
        v = np.zeros((n, 3))
        v[:, :2] = V0 * v2
        pos.append(p.copy()), e.append(_unit(theta)), vel.append(v + _thermal(rng, (n, 3)))
        p = p + v * frame_interval        # the rods move with the pattern until the next snapshot
    return _trajectory("turbulent", lengths, np.array(pos), np.array(e), np.array(vel), frame_interval)


BUILDERS = {"disordered": disordered, "dynamic swarms": dynamic_swarms, "single swarm": single_swarm,
            "jammed cluster": jammed_cluster, "turbulent": turbulent, "dynamic cluster": dynamic_cluster,
            "swarming": swarming}
#: more constructions: the sub-labels and the near-boundary twins (tests/analysis/test_thesis_states.py)
VARIANTS = {"rotating swarm": rotating_swarm, "dense disordered": dense_disordered,
            "dense correlated": lambda **kw: dense_disordered(correlated=True, **kw),
            "drifting jam": lambda **kw: jammed_cluster(drift=0.12, polar=0.8, **kw)}


def reference(seed=0):
    """The dilute reference of these rods: :func:`disordered` analysed
    (:class:`analysis.states.Reference`)."""
    from .states import Reference
    from .summary import RunAnalysis
    run = RunAnalysis().compute(disordered(seed=seed, n_frames=20))
    return Reference.from_features(run.features, run.feature_errors, "synthetic disordered")


def synthetic_trajectory(state: str, seed: int = 0, **kwargs) -> RodTrajectory:
    """A trajectory built to be ``state`` (one of :data:`analysis.states.STATES`)."""
    builders = {**BUILDERS, **VARIANTS}
    if state not in builders:
        raise ValueError(f"unknown state {state!r}; choose from {sorted(builders)}")
    return builders[state](seed=seed, **kwargs)


def main():
    import time

    from .summary import RunAnalysis
    ref = reference()
    for state in {**BUILDERS, **VARIANTS}:
        t0 = time.perf_counter()
        run = RunAnalysis(reference=ref).compute(synthetic_trajectory(state))
        print(f"{state:16s} -> {run.decision.label:30s} confidence {run.confidence:.2f} "
              f"({run.trajectory.n_rods} rods, {run.trajectory.n_frames} snapshots, {time.perf_counter() - t0:.2f} s)")
        print("   " + ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                for k, v in run.features.as_dict().items()))
        print("   because: " + run.decision.reason)


if __name__ == "__main__":
    main()
