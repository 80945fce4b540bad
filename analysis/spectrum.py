"""Power spectral density E(k) of rod velocities from C_v(R) (paper 4 L9806-L9845, L9940-L10010).

eq. (4), thesis L9828:  E(k) = k ∫_0^{R_max} C_v(R) J0(kR) R dR,
the isotropic Wiener–Khinchin transform (a Hankel transform of order 0) of the velocity
pair correlation, with C_v shifted by l_S/2 to smaller R first because C_v at small R
only exists for rods side by side (thesis L9841). Turbulence shows a maximum near
0.2 k_c, k_c = 2π/l_S, between two power laws (small k: ~k^1…k^1.9, large k:
~k^-1.1…-1.3; thesis L9945-L9970).

J0 is scipy.special.j0; the integral is the trapezoid rule on the C_v bins; power laws are
fitted with scipy.stats.linregress on log E against log k.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import j0
from scipy.stats import linregress


def hankel_power_spectrum(r, c_v, k, shift=0.0) -> np.ndarray:
    """E(k) = k ∫ C_v(R + shift) J0(kR) R dR over R ∈ [0, r_max − shift], eq. (4), thesis L9828.

    Args:
        r: (M,) increasing distances where C_v is given (bin centres).
        c_v: (M,) C_v(r); NaN bins (no pairs) are filled by linear interpolation between
            valid bins, and by the nearest valid value at the ends.
        k: wave numbers.
        shift: the l_S/2 shift of C_v to smaller R (thesis L9841).
    """
    r = np.asarray(r, dtype=np.float64)
    c_v = np.asarray(c_v, dtype=np.float64)
    valid = np.isfinite(c_v)
    if valid.sum() < 2:
        raise ValueError("hankel_power_spectrum: C_v needs at least two finite values")
    c_v = np.interp(r, r[valid], c_v[valid])
    big_r = r - shift
    keep = big_r > 0
    big_r, c = big_r[keep], c_v[keep]
    # the integrand C J0 R vanishes at R = 0; start the trapezoid there
    big_r = np.concatenate([[0.0], big_r])
    c = np.concatenate([[c[0]], c])
    k = np.atleast_1d(np.asarray(k, dtype=np.float64))
    integrand = c[None, :] * j0(k[:, None] * big_r[None, :]) * big_r[None, :]
    return k * np.trapezoid(integrand, big_r, axis=1)


@dataclass(frozen=True)
class PowerLawFit:
    """y = amplitude · x^exponent fitted on log-log axes over [x_min, x_max]."""

    exponent: float
    amplitude: float
    exponent_error: float
    r_squared: float
    x_min: float
    x_max: float
    n_points: int


def fit_power_law(x, y, x_min=None, x_max=None) -> PowerLawFit:
    """Least-squares fit of log|y| = log a + p log x on the points with x in [x_min, x_max]
    and y > 0 (negative or zero values cannot be on a power law and are left out).
    Needs 3 points; otherwise every field is NaN."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    sel = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if x_min is not None:
        sel &= x >= x_min
    if x_max is not None:
        sel &= x <= x_max
    if sel.sum() < 3:
        nan = float("nan")
        return PowerLawFit(nan, nan, nan, nan, nan, nan, int(sel.sum()))
    res = linregress(np.log(x[sel]), np.log(y[sel]))
    return PowerLawFit(float(res.slope), float(np.exp(res.intercept)), float(res.stderr),
                       float(res.rvalue ** 2), float(x[sel].min()), float(x[sel].max()), int(sel.sum()))


class PowerSpectrum:
    """E(k) of the rod velocities from a velocity pair correlation, with its two power laws.

    Args:
        rod_length: l_S; C_v is shifted by l_S/2 and k_c = 2π/l_S.
        k: wave numbers; default 120 log-spaced from π/r_max (= 2π/L for r_max = L/2, the
            largest scale of the box) to 2 k_c.
        peak_ratio: the fit windows stay a factor ``peak_ratio`` away from the maximum.
        high_k_max: the large-k fit ends at ``high_k_max × k_c``: the power law lies between
            the maximum and the drop of E(k) to zero close to k_c (thesis L9950).
        min_window: the maximum is interior when the small-k window [k_min, k_peak /
            peak_ratio] spans at least this factor in k.
    """

    def __init__(self, rod_length: float, k=None, peak_ratio: float = 1.5, high_k_max: float = 0.6,
                 min_window: float = 1.3):
        self.rod_length = float(rod_length)
        self.k_c = 2 * np.pi / self.rod_length
        self._k = None if k is None else np.asarray(k, dtype=np.float64)
        self.peak_ratio, self.high_k_max, self.min_window = float(peak_ratio), float(high_k_max), float(min_window)

    def compute(self, r, c_v):
        """E(k) from C_v(r) (bin centres r); returns self."""
        r = np.asarray(r, dtype=np.float64)
        k = self._k
        if k is None:
            k = np.geomspace(np.pi / r.max(), 2 * self.k_c, 120)
        self._k_used = k
        if np.isfinite(np.asarray(c_v, dtype=np.float64)).sum() < 2:   # too few pairs: no spectrum
            self._e = np.full(k.shape, np.nan)
            return self
        self._e = hankel_power_spectrum(r, c_v, k, shift=0.5 * self.rod_length)
        return self

    @property
    def k(self) -> np.ndarray:
        return self._k_used

    @property
    def spectrum(self) -> np.ndarray:
        """E(k)."""
        return self._e

    @property
    def k_peak(self) -> float:
        """argmax E(k) over k ≤ k_c (NaN without a spectrum)."""
        sel = (self._k_used <= self.k_c) & np.isfinite(self._e)
        if not sel.any():
            return float("nan")
        return float(self._k_used[sel][np.argmax(self._e[sel])])

    @property
    def peak_is_interior(self) -> bool:
        """The maximum lies inside the range with room for a fit window below it."""
        return bool(self.k_peak / self.peak_ratio >= self.min_window * self._k_used[0])

    @property
    def low_k_fit(self) -> PowerLawFit:
        """Power law on [k_min, k_peak / peak_ratio]."""
        return fit_power_law(self._k_used, self._e, x_max=self.k_peak / self.peak_ratio)

    @property
    def high_k_fit(self) -> PowerLawFit:
        """Power law on [k_peak × peak_ratio, high_k_max × k_c]."""
        return fit_power_law(self._k_used, self._e, x_min=self.k_peak * self.peak_ratio,
                             x_max=self.high_k_max * self.k_c)
