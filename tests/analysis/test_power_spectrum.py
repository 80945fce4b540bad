import numpy as np
import pytest

from analysis.spectrum import PowerSpectrum, fit_power_law, hankel_power_spectrum

R = np.arange(0.0, 400.0, 0.05) + 0.025
K = np.linspace(0.01, 3.0, 80)
# the trapezoid rule on bins of width h errs by k h²/12 × d(C R)/dR|_0 = 2.1e-4 k here
TRAPEZOID = 1e-3


def test_hankel_transform_of_a_gaussian():
    # ∫_0^∞ exp(−R²/2s²) J0(kR) R dR = s² exp(−k²s²/2)
    s = 3.0
    e = hankel_power_spectrum(R, np.exp(-R ** 2 / (2 * s * s)), K)
    np.testing.assert_allclose(e, K * s * s * np.exp(-K ** 2 * s * s / 2), atol=TRAPEZOID)


def test_hankel_transform_of_an_exponential():
    # ∫_0^∞ exp(−R/ξ) J0(kR) R dR = ξ^-1 / (ξ^-2 + k²)^{3/2}
    xi = 4.0
    e = hankel_power_spectrum(R, np.exp(-R / xi), K)
    np.testing.assert_allclose(e, K * (1 / xi) / (1 / xi ** 2 + K ** 2) ** 1.5, atol=TRAPEZOID)


def test_shift_by_half_a_rod_length():
    # C_v given as a Gaussian centred at l_S/2: after the shift it is the plain Gaussian
    s, l_s = 3.0, 19.5
    c = np.where(R >= l_s / 2, np.exp(-(R - l_s / 2) ** 2 / (2 * s * s)), 1.0)
    ps = PowerSpectrum(l_s, k=K).compute(R, c)
    np.testing.assert_allclose(ps.spectrum, K * s * s * np.exp(-K ** 2 * s * s / 2), atol=TRAPEZOID)
    assert ps.k_c == pytest.approx(2 * np.pi / l_s)


def test_empty_bins_are_interpolated():
    s = 3.0
    c = np.exp(-R ** 2 / (2 * s * s))
    holes = c.copy()
    holes[::7] = np.nan
    np.testing.assert_allclose(hankel_power_spectrum(R, holes, K), hankel_power_spectrum(R, c, K), atol=1e-4)


def test_two_power_laws_are_found():
    # E(k) = k^1.5 below the peak and k^-1.2 above: C_v from the inverse transform
    kc = 2 * np.pi / 10.0
    k = np.geomspace(0.02, 2 * kc, 160)
    kp = 0.2 * kc
    e = np.where(k < kp, (k / kp) ** 1.5, (k / kp) ** -1.2)
    ps = PowerSpectrum(10.0, k=k)
    ps._k_used, ps._e = k, e  # inject the spectrum to test the fit windows alone
    assert ps.k_peak / ps.k_c == pytest.approx(0.2, rel=0.05)
    assert ps.low_k_fit.exponent == pytest.approx(1.5, abs=1e-6)
    assert ps.high_k_fit.exponent == pytest.approx(-1.2, abs=1e-6)
    assert ps.peak_is_interior


def test_power_law_fit():
    x = np.geomspace(1, 100, 30)
    fit = fit_power_law(x, 2.5 * x ** -2.0)
    assert fit.exponent == pytest.approx(-2.0)
    assert fit.amplitude == pytest.approx(2.5)
    assert fit.r_squared == pytest.approx(1.0)
    assert np.isnan(fit_power_law(x[:2], x[:2]).exponent)
