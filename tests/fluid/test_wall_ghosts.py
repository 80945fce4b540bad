"""Wall ghosts of a slit (engine.boundaries.walls.fill_wall_ghosts, eq. (3.16)): both cut layers
in one draw and one fused pass (`wall_ghost_state`)."""
import math

import numpy as np
import pytest
import torch
from scipy import stats

from engine.boundaries.walls import fill_wall_ghosts
from engine.core.random_numbers import CounterRNG

CELLS = (12, 10, 4)
N0, KT, MASS = 6.0, 1.3, 2.0
SHIFT = torch.tensor([0.3, 0.65, 0.25], dtype=torch.float64)


def _draw(kind, seed, flow=None, n=1):
    gen = torch.Generator().manual_seed(seed)
    crng = CounterRNG(seed + 100, "cpu") if kind == "counter" else None
    return [fill_wall_ghosts(CELLS, SHIFT, N0, KT, MASS, gen, torch.float64, "cpu", counter_rng=crng, flow=flow)
            for _ in range(n)]


@pytest.mark.parametrize("kind", ["torch", "counter"])
def test_wall_ghosts_fill_the_wall_parts_at_density_n0(kind):
    """Every ghost lies in the wall part of a cut layer of the shifted grid (bottom z in [-s, 0),
    top z in [Lz, Lz + 1 - s), x and y in the shifted box); each layer holds Poisson(n0 x its wall
    volume) ghosts, uniform in z; velocities are Maxwell-Boltzmann of a wall at rest."""
    Lx, Ly, Lz = CELLS
    sx, sy, sz = SHIFT.tolist()
    draws = _draw(kind, 5, n=60)
    n_bot, n_top, zb, zt, vs = [], [], [], [], []
    for x, v in draws:
        x, v = x.numpy(), v.numpy()
        bot, top = x[2] < 0.0, x[2] >= Lz
        assert np.all(bot | top)
        assert x[2][bot].min() >= -sz and x[2][top].max() < Lz + 1.0 - sz
        assert x[0].min() >= -sx and x[0].max() < Lx - sx and x[1].min() >= -sy and x[1].max() < Ly - sy
        n_bot.append(bot.sum())
        n_top.append(top.sum())
        zb.append((x[2][bot] + sz) / sz)
        zt.append((x[2][top] - Lz) / (1.0 - sz))
        vs.append(v)
    for counts, frac in ((n_bot, sz), (n_top, 1.0 - sz)):
        mean = N0 * frac * Lx * Ly
        assert abs(np.mean(counts) - mean) < 4.0 * math.sqrt(mean / len(counts))
        assert abs(np.var(counts, ddof=1) / mean - 1.0) < 4.0 * math.sqrt(2.0 / (len(counts) - 1))
    for z in (np.concatenate(zb), np.concatenate(zt)):
        assert stats.kstest(z, "uniform").pvalue > 1e-3
    v = np.concatenate(vs, 1)
    sigma = math.sqrt(KT / MASS)
    for row in v:
        assert stats.kstest(row / sigma, "norm").pvalue > 1e-3


@pytest.mark.parametrize("kind", ["torch", "counter"])
def test_mirror_ghosts_add_the_odd_reflection_of_the_wall_flow(kind):
    """With the mirror ghosts, each ghost's velocity is its thermal velocity (the same draws as
    without) minus 2 u_layer d, d its depth behind the wall and u_layer the flow of its column's
    wall layer (bottom: columns 0 .. Lx Ly - 1, top: Lx Ly .. 2 Lx Ly - 1), computed here apart."""
    Lx, Ly, Lz = CELLS
    flow = torch.randn(2, 3, Lx * Ly, generator=torch.Generator().manual_seed(9), dtype=torch.float64)
    (x0, v0), = _draw(kind, 7)
    (x1, v1), = _draw(kind, 7, flow=flow)
    assert torch.equal(x0, x1)
    x, v_th, v = x0.numpy(), v0.numpy(), v1.numpy()
    top = x[2] >= Lz
    col = np.floor(x[0]).astype(int) % Lx + Lx * (np.floor(x[1]).astype(int) % Ly)
    depth = np.where(top, x[2] - Lz, -x[2])
    assert depth.min() >= 0.0
    u = flow.numpy()[top.astype(int), :, col].T               # (3, G)
    np.testing.assert_allclose(v, v_th - 2.0 * depth * u, rtol=0, atol=1e-12)
