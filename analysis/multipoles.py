"""Multipole projections of averaged flow fields in the co-moving rod frame (physics.md §4).

Bulk, eq. (7) of paper II (thesis L8125; paper 1 eqs. (4), (6), L4085-L4140):
    u_r(r, θ) = Σ_n [A_n r^{−n} + B_n r^{−n−2}] P_n(cos θ),
    u_r,n(r) = (2n+1)/2 ∫_0^π u_r(r, θ) P_n(cos θ) sin θ dθ = A_n r^{−n} + B_n r^{−n−2},
θ measured from the rod axis ê. A_2 (force dipole) ~ r^−2, B_1 (source dipole) ~ r^−3,
A_3 (force quadrupole) ~ r^−3.

Slit (Hele-Shaw, height averaged), eq. (8) of paper II (thesis L8141; paper 1 eq. (9), L4215):
    ũ_ρ(ρ, φ) = Σ_n (𝒜_n + ℬ_n) ρ^{−(n+1)} cos(nφ),
    ũ_ρ,n(ρ) = (1/π) ∫_0^{2π} ũ_ρ cos(nφ) dφ   (1/2π for n = 0),
φ measured from ê: source dipole (n = 1) ~ ρ^−2, force dipole (n = 2) ~ ρ^−3, force
quadrupole and source octupole (n = 3) ~ ρ^−4.

Inputs are plain arrays on a grid: the radial velocity u[i_r, i_angle]. The θ integral
uses scipy's Simpson rule, P_n is scipy.special.eval_legendre; the φ integral uses the
trapezoid rule closed periodically, exact for trigonometric polynomials on a uniform grid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import simpson
from scipy.special import eval_legendre

from .spectrum import PowerLawFit, fit_power_law


def _check_grid(name, radius, angle, u):
    radius = np.asarray(radius, dtype=np.float64)
    angle = np.asarray(angle, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    if u.shape != (radius.size, angle.size):
        raise ValueError(f"{name}: field must have shape (n_radius, n_angle) = "
                         f"({radius.size}, {angle.size}), got {u.shape}")
    return radius, angle, u


@dataclass(frozen=True)
class MultipoleFit:
    """Linear least-squares amplitudes of one mode: u_n(r) = Σ_j c_j r^{p_j}."""

    n: int
    exponents: tuple
    coefficients: tuple
    errors: tuple


def _linear_fit(n, r, y, exponents, r_min, r_max):
    sel = np.isfinite(y) & (r > 0)
    if r_min is not None:
        sel &= r >= r_min
    if r_max is not None:
        sel &= r <= r_max
    if sel.sum() <= len(exponents):
        raise ValueError(f"multipole fit of mode {n}: {int(sel.sum())} radii in range, need more than {len(exponents)}")
    design = np.stack([r[sel] ** p for p in exponents], axis=1)
    coef, residual, _, _ = np.linalg.lstsq(design, y[sel], rcond=None)
    dof = sel.sum() - len(exponents)
    res = y[sel] - design @ coef
    cov = np.linalg.pinv(design.T @ design) * (res @ res) / max(dof, 1)
    return MultipoleFit(n, tuple(exponents), tuple(float(c) for c in coef),
                        tuple(float(np.sqrt(max(c, 0.0))) for c in np.diag(cov)))


class BulkMultipoles:
    """Legendre coefficients u_r,n(r) of a bulk flow field u_r(r, θ) (eq. (6), thesis L4135).

    Args:
        n_max: highest mode projected.
    """

    def __init__(self, n_max: int = 4):
        self.n_max = int(n_max)

    def compute(self, r, theta, u_r):
        """Project u_r[i_r, i_θ] given on radii r and polar angles θ ∈ [0, π]; returns self."""
        r, theta, u_r = _check_grid("BulkMultipoles", r, theta, u_r)
        if theta.min() < 0 or theta.max() > np.pi + 1e-12 or np.any(np.diff(theta) <= 0):
            raise ValueError("BulkMultipoles: theta must increase within [0, π]")
        x = np.cos(theta)
        self._r = r
        self._modes = np.stack([
            0.5 * (2 * n + 1) * simpson(u_r * eval_legendre(n, x)[None, :] * np.sin(theta)[None, :], x=theta, axis=1)
            for n in range(self.n_max + 1)])
        return self

    @property
    def radius(self) -> np.ndarray:
        return self._r

    @property
    def modes(self) -> np.ndarray:
        """(n_max+1, n_r) u_r,n(r)."""
        return self._modes

    def fit(self, n: int, r_min=None, r_max=None) -> MultipoleFit:
        """A_n, B_n of u_r,n = A_n r^{−n} + B_n r^{−n−2} (eq. (7), thesis L8125-L8133)."""
        return _linear_fit(n, self._r, self._modes[n], (-n, -n - 2), r_min, r_max)

    def power_law(self, n: int, r_min=None, r_max=None) -> PowerLawFit:
        """Free power law |u_r,n| ~ r^p (the sign of the mode is dropped)."""
        return fit_power_law(self._r, np.abs(self._modes[n]), r_min, r_max)


class SlitMultipoles:
    """cos(nφ) coefficients ũ_ρ,n(ρ) of a height-averaged slit flow (eq. (8), thesis L8141).

    Args:
        n_max: highest mode projected.
    """

    def __init__(self, n_max: int = 4):
        self.n_max = int(n_max)

    def compute(self, rho, phi, u_rho):
        """Project u_ρ[i_ρ, i_φ] given on radii ρ and a uniform periodic φ grid; returns self."""
        rho, phi, u_rho = _check_grid("SlitMultipoles", rho, phi, u_rho)
        dphi = np.diff(phi)
        if phi.size < 2 * self.n_max + 1 or np.any(dphi <= 0) or np.ptp(dphi) > 1e-9 * abs(dphi.mean()) \
                or abs(phi.size * dphi.mean() - 2 * np.pi) > 1e-9:
            raise ValueError("SlitMultipoles: phi must be uniform over one period "
                             f"[φ0, φ0 + 2π) with at least {2 * self.n_max + 1} points")
        self._rho = rho
        weight = 2.0 / phi.size  # (1/π) ∫ … dφ on the periodic trapezoid rule
        self._modes = np.stack([
            (0.5 if n == 0 else 1.0) * weight * (u_rho * np.cos(n * phi)[None, :]).sum(axis=1)
            for n in range(self.n_max + 1)])
        return self

    @property
    def radius(self) -> np.ndarray:
        return self._rho

    @property
    def modes(self) -> np.ndarray:
        """(n_max+1, n_ρ) ũ_ρ,n(ρ)."""
        return self._modes

    def fit(self, n: int, r_min=None, r_max=None) -> MultipoleFit:
        """𝒜_n + ℬ_n of ũ_ρ,n = (𝒜_n + ℬ_n) ρ^{−(n+1)} (eq. (8), thesis L8141-L8148)."""
        return _linear_fit(n, self._rho, self._modes[n], (-(n + 1),), r_min, r_max)

    def power_law(self, n: int, r_min=None, r_max=None) -> PowerLawFit:
        """Free power law |ũ_ρ,n| ~ ρ^p."""
        return fit_power_law(self._rho, np.abs(self._modes[n]), r_min, r_max)
