import numpy as np
import pytest
from scipy.special import jn_zeros

from analysis.correlations import OrientationalAutocorrelation, OrientationalPairCorrelation, VelocityPairCorrelation
from rod_configurations import axes


def vortex_lattice(n, L, k, rng):
    """Taylor–Green vortices v = (sin kx cos ky, −cos kx sin ky) at random points:
    angle-averaged C̃_v(R) = J0(√2 k R), zeros at j_{0,n} / (√2 k)."""
    p = np.zeros((n, 3))
    p[:, :2] = rng.uniform(-L / 2, L / 2, (n, 2))
    v = np.zeros((n, 3))
    v[:, 0] = np.sin(k * p[:, 0]) * np.cos(k * p[:, 1])
    v[:, 1] = -np.cos(k * p[:, 0]) * np.sin(k * p[:, 1])
    return p, v


def test_velocity_correlation_zero_crossings_of_a_vortex_lattice():
    rng = np.random.default_rng(0)
    L, k = 100.0, 2 * np.pi * 3 / 100.0
    p, v = vortex_lattice(3000, L, k, rng)
    cv = VelocityPairCorrelation(bin_width=0.5).compute([L, L], p, v)
    c = cv.normalized
    crossings = cv.bin_edges[1:-1][np.sign(c[1:]) != np.sign(c[:-1])]
    expected = jn_zeros(0, 4) / (np.sqrt(2) * k)
    np.testing.assert_allclose(crossings[:4], expected, atol=0.6)
    assert cv.mean_square == pytest.approx(0.5, rel=0.05)
    # and the whole curve follows J0(√2 k R)
    from scipy.special import j0
    np.testing.assert_allclose(c, j0(np.sqrt(2) * k * cv.bin_centers), atol=0.06)


def test_correlations_unchanged_by_translation_across_the_boundary():
    rng = np.random.default_rng(1)
    L = 80.0
    p, v = vortex_lattice(800, L, 2 * np.pi * 2 / L, rng)
    e = axes(rng.uniform(0, 2 * np.pi, 800))
    moved = p + np.array([0.31 * L, -0.77 * L, 0.0])
    for cls, vec in ((VelocityPairCorrelation, v), (OrientationalPairCorrelation, e)):
        a = cls(bin_width=1.0).compute([L, L], p, vec)
        b = cls(bin_width=1.0).compute([L, L], moved, vec)
        np.testing.assert_array_equal(a.pair_counts, b.pair_counts)
        np.testing.assert_allclose(a.correlation, b.correlation, atol=1e-5)


def test_orientational_pair_correlation_known_values():
    rng = np.random.default_rng(2)
    L = 60.0
    p = np.zeros((300, 3))
    p[:, :2] = rng.uniform(-L / 2, L / 2, (300, 2))
    aligned = OrientationalPairCorrelation(2.0).compute([L, L], p, axes(np.full(300, 0.3)))
    np.testing.assert_allclose(aligned.correlation, 1.0, atol=1e-5)
    # head and tail halves: ê·ê = −1 between halves, +1 within; x < 0 rods point +x, x > 0 point −x
    theta = np.where(p[:, 0] < 0, 0.0, np.pi)
    split = OrientationalPairCorrelation(2.0).compute([L, L], p, axes(theta))
    assert np.all(np.abs(split.correlation) <= 1 + 1e-6)
    assert split.correlation[0] > 0.8
    # accumulate two snapshots: the pair counts add
    acc = OrientationalPairCorrelation(2.0)
    acc.compute([L, L], p, axes(theta))
    acc.compute([L, L], p, axes(theta), reset=False)
    np.testing.assert_array_equal(acc.pair_counts, 2 * split.pair_counts)
    assert acc.pair_counts.sum() == pytest.approx(300 * 299 * np.pi * acc.bin_edges[-1] ** 2 / L ** 2 * 2, rel=0.1)


def test_orientational_autocorrelation_of_rotational_diffusion():
    # 2D rotational diffusion: C_e(t) = exp(−D_r t) = exp(−t/τ)
    rng = np.random.default_rng(4)
    n_rods, n_frames, dt, tau = 2000, 200, 0.5, 20.0
    d_r = 1.0 / tau
    theta = np.cumsum(rng.normal(0, np.sqrt(2 * d_r * dt), (n_frames, n_rods)), axis=0)
    e = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=-1)
    ce = OrientationalAutocorrelation().compute(np.arange(n_frames) * dt, e)
    lags = ce.lag_times
    sel = lags <= 3 * tau
    np.testing.assert_allclose(ce.correlation[sel], np.exp(-lags[sel] / tau), atol=0.02)
    assert ce.decay_time == pytest.approx(tau, rel=0.05)
    assert np.isnan(ce.value_at(1e9))          # beyond the run: unknown, never the last lag
    assert ce.value_at(lags[-1]) == pytest.approx(ce.correlation[-1])


def test_autocorrelation_needs_equal_spacing():
    with pytest.raises(ValueError, match="equally spaced"):
        OrientationalAutocorrelation().compute([0.0, 1.0, 3.0], np.zeros((3, 2, 3)) + [1, 0, 0])


def test_r_max_must_respect_minimum_image():
    with pytest.raises(ValueError, match="r_max"):
        VelocityPairCorrelation(r_max=60.0).compute([100.0, 100.0], np.zeros((2, 3)), np.zeros((2, 3)))
