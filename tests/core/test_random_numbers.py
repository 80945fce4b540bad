"""The counter-based thermal draws (engine.core.random_numbers, run.rng: counter): Gaussian to the
precision a test of 10^6 numbers resolves, independent between rows, calls and seeds, and
reproducible across a checkpoint."""
import math

import numpy as np
import pytest
import torch
from scipy import stats

from engine import Simulation
from engine.core.random_numbers import CounterRNG, normal_rows, threefry2x32, uniform_pair, uniform_rows


def _draw(seed=5, n=400_000, calls=1, dtype=torch.float64):
    rng = CounterRNG(seed, "cpu")
    out = []
    for _ in range(calls):
        o = torch.empty(3, n, dtype=dtype)
        normal_rows(o[0], o[1], o[2], rng.next_key(), 1.0)
        out.append(o)
    return torch.cat(out, 1).numpy()


def test_normal_moments_and_ks():
    x = _draw().ravel()
    n = x.size
    assert abs(x.mean()) < 4 / math.sqrt(n)
    assert abs(x.var() - 1) < 4 * math.sqrt(2 / n)
    kurt = (x ** 4).mean()
    assert abs(kurt - 3) < 4 * math.sqrt(96 / n)          # var of x^4 is 105 - 9 = 96
    assert stats.kstest(x[:200_000], "norm").pvalue > 1e-3


def test_rows_calls_and_seeds_uncorrelated():
    a = _draw(seed=5, n=200_000, calls=2)
    b = _draw(seed=6, n=200_000)
    n = 200_000
    bound = 5 / math.sqrt(n)                              # correlation coefficient ~ N(0, 1/n)
    pairs = [(a[0, :n], a[1, :n]), (a[0, :n], a[2, :n]), (a[1, :n], a[2, :n]),
             (a[0, :n], a[0, n:]),                          # same row, consecutive calls
             (a[0, :n], b[0]),                              # another seed
             (a[0, :n - 1], a[0, 1:n])]                     # neighbouring particles
    for u, w in pairs:
        assert abs(np.corrcoef(u, w)[0, 1]) < bound
    # squared values too (Box-Muller pairs share a radius: rows 0 and 1 of a particle)
    for u, w in pairs[1:]:
        assert abs(np.corrcoef(u * u, w * w)[0, 1]) < bound
    # row 2's halves of one call are the cosines and sines of the same pairs (normal_rows)
    h = n // 2
    u, w = a[2, :h], a[2, h:n]
    assert abs(np.corrcoef(u, w)[0, 1]) < 5 / math.sqrt(h)
    assert abs(np.corrcoef(u * u, w * w)[0, 1]) < 5 / math.sqrt(h)
    assert stats.kstest(u * u + w * w, "chi2", args=(2,)).pvalue > 1e-3


@pytest.mark.parametrize("ctr, key, expected", [
    ((0, 0), (0, 0), (0x6B200159, 0x99BA4EFE)),
    ((0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, 0xFFFFFFFF), (0x1CB996FC, 0xBB002BE7)),
    ((0x243F6A88, 0x85A308D3), (0x13198A2E, 0x03707344), (0xC4923A9C, 0x483DF7A0)),
])
def test_threefry_known_answers(ctr, key, expected):
    """Threefry-2x32-20 against the known-answer vectors of Random123 (kat_vectors)."""
    def i32(v):
        return torch.tensor([v - (1 << 32) if v >= 1 << 31 else v], dtype=torch.int32)
    x0, x1 = threefry2x32(i32(ctr[0]), i32(ctr[1]), i32(key[0])[0], i32(key[1])[0])
    assert (int(x0) & 0xFFFFFFFF, int(x1) & 0xFFFFFFFF) == expected


def test_threefry_bits_uniform():
    """Each of the 64 output bits of consecutive counters under a key from CounterRNG is set half
    of the time (binomial bound)."""
    n = 100_000
    key = CounterRNG(3, "cpu").next_key()
    i = torch.arange(n, dtype=torch.int32)
    x0, x1 = threefry2x32(i, torch.zeros_like(i), (key & 0xFFFFFFFF).to(torch.int32), (key >> 32).to(torch.int32))
    bits = torch.stack([(w >> k) & 1 for w in (x0, x1) for k in range(32)]).double().mean(1)
    assert float((bits - 0.5).abs().max()) < 5 * 0.5 / math.sqrt(n)


def test_uniform_rows_in_unit_interval_and_uniform():
    """The ghosts' positions inside a cell: U[0, 1) (never 1.0) and uniform by Kolmogorov-Smirnov."""
    n = 200_000
    u = torch.empty(3, n, dtype=torch.float64)
    uniform_rows(u[0], u[1], u[2], CounterRNG(9, "cpu").next_key())
    assert float(u.min()) >= 0.0 and float(u.max()) < 1.0
    for row in u.numpy():
        assert stats.kstest(row, "uniform").pvalue > 1e-3


def test_checkpoint_of_the_old_generator_warns_and_continues():
    rng = CounterRNG(3, "cpu")
    with pytest.warns(UserWarning, match="squares64"):
        rng.load_state({"base": 5, "calls": 7})
    assert rng.calls == 7 and rng.state()["generator"] == "threefry2x32-20"


def test_uniform_pair_uniform_and_independent():
    """The extended rule's two per-cell uniforms (low and high half of one 64-bit draw): each
    U[0, 1) by Kolmogorov-Smirnov, the pair, neighbouring cells and calls uncorrelated, and the
    13 plane normals floor(13 u) equally likely (chi-square)."""
    n = 200_000
    rng = CounterRNG(7, "cpu")
    u = torch.empty(4, n, dtype=torch.float64)
    uniform_pair(u[0], u[1], rng.next_key())
    uniform_pair(u[2], u[3], rng.next_key())
    a = u.numpy()
    assert a.min() >= 0.0 and a.max() < 1.0
    for row in a:
        assert stats.kstest(row, "uniform").pvalue > 1e-3
    bound = 5 / math.sqrt(n)
    for x, y in ((a[0], a[1]), (a[0], a[2]), (a[1], a[3]), (a[0, :-1], a[0, 1:])):
        assert abs(np.corrcoef(x, y)[0, 1]) < bound
    k = np.bincount(np.floor(13 * a[0]).astype(int), minlength=13)
    assert len(k) == 13 and stats.chisquare(k).pvalue > 1e-3


@pytest.mark.parametrize("rule", ["at", "at_a"])
def test_counter_rng_maxwell_boltzmann_and_momentum(make_scene, rule):
    sc = make_scene(rule, cells=(8, 8, 8), n0=6, dt=0.05, run={"rng": "counter"})
    sc.fluid.kT = 1.4
    sim = Simulation(sc)
    p0 = sim.total_momentum().clone()
    sim.run(15)
    assert torch.allclose(sim.total_momentum(), p0, rtol=0, atol=1e-9)
    v = sim.v_fluid.numpy().ravel() / math.sqrt(1.4)
    assert stats.kstest(v, "norm").pvalue > 1e-3
    assert abs(v.var() - 1) < 4 * math.sqrt(2 / v.size)


def test_counter_rng_checkpoint_resume_bit_identical(make_scene):
    def scene():
        return make_scene("at", cells=(4, 5, 6), n0=5, run={"rng": "counter", "seed": 11})
    full = Simulation(scene())
    full.run(12)
    part = Simulation(scene())
    part.run(5)
    st = part.state_dict()
    resumed = Simulation(scene(), init=False)
    resumed.load_state_dict(st)
    resumed.run(7)
    assert torch.equal(full.v_fluid, resumed.v_fluid) and torch.equal(full.x_fluid, resumed.x_fluid)
    other = Simulation(make_scene("at", cells=(4, 5, 6), n0=5, run={"rng": "counter", "seed": 12}))
    other.run(12)
    assert not torch.equal(full.v_fluid, other.v_fluid)


def test_rng_field_validated(make_scene):
    from engine import InputError
    with pytest.raises(InputError, match="run.rng"):
        make_scene("at", run={"rng": "philox"}).validate()


@pytest.mark.parametrize("kind", ["torch", "counter"])
@pytest.mark.parametrize("mean", [0.3, 5.0])
def test_poisson_cell_points_counts_are_poisson_per_cell(kind, mean):
    """The ghost particles' point process (random_numbers.poisson_cell_points: one Poisson total,
    each point in a uniform cell): the counts of 20 000 cells over 5 draws are Poisson(mean) by
    a chi-square test of their histogram against the Poisson distribution (the cell-by-cell
    draw it replaces), uncorrelated between neighbouring cells, and the places inside the cells
    are U[0, 1)."""
    from engine.core.kernels import eager_kernels
    from engine.core.random_numbers import poisson_cell_points
    n_cells = 20_000
    gen = torch.Generator().manual_seed(3)
    crng = CounterRNG(11, "cpu") if kind == "counter" else None
    counts, places = [], []
    for _ in range(5):
        cell, u = poisson_cell_points(n_cells, mean, torch.float64, "cpu", gen, eager_kernels(), crng)
        assert cell.dtype == torch.int64 and int(cell.min()) >= 0 and int(cell.max()) < n_cells
        counts.append(np.bincount(cell.numpy(), minlength=n_cells))
        places.append(u.numpy())
    k = np.concatenate(counts)
    kmax = int(stats.poisson.ppf(1 - 1e-4, mean))
    obs = np.bincount(np.minimum(k, kmax), minlength=kmax + 1)
    pmf = stats.poisson.pmf(np.arange(kmax + 1), mean)
    pmf[-1] = stats.poisson.sf(kmax - 1, mean)
    assert stats.chisquare(obs, pmf * k.size).pvalue > 1e-3
    assert abs(k.mean() - mean) < 5 * math.sqrt(mean / k.size)
    assert abs(np.corrcoef(k[:-1], k[1:])[0, 1]) < 5 / math.sqrt(k.size)
    u = np.concatenate(places, 1)
    assert u.min() >= 0.0 and u.max() < 1.0
    for row in u:
        assert stats.kstest(row, "uniform").pvalue > 1e-3
