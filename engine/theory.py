"""Analytic transport coefficients and equation of state of the MPCD collision rules.

Plain numpy/scipy reference formulas that the engine's measurements are checked against.
Source: A. W. Zantop, PhD thesis (2023), text extraction in
``shared/reference/zantop-thesis-2023.txt``; line numbers are cited as ``thesis L1234``.
"Paper I" is Zantop & Stark, J. Chem. Phys. 154, 024105 (2021), "extended MPCD"
(thesis L6042-L7470); equation numbers ``eq. (N)`` without prefix refer to paper I, ``eq. (3.N)``
to the thesis chapter 3.

Units: cell size a0 = 1 throughout (every a0 factor of the text is dropped); particle mass
``m`` and thermal energy ``kT`` default to 1 and are keyword arguments where they enter.

Conventions for the extended (non-ideal) MPCD rule, paper I sec. II-IV:

* ``Δu = v̄_B − v̄_A`` (eq. (3), thesis L6136) is Gaussian with zero mean and variance
  ``σ² = kT/(m n_A) + kT/(m n_B) = 4 kT/(m n)`` for ``n_A = n_B = n/2`` (eq. (A4), thesis L7227).
  In shear flow its mean is shifted by ``μ`` (eq. (B3)); the coefficients below are the
  expansions in ``μ``:
  ``<χ>(μ) = Γ + O(μ)`` (eq. (27)) and ``<χ Δu>(μ) = Ξ + Ω μ + O(μ²)`` (eq. (28)).
* Collision probabilities ``p_χ(Δu)`` with ``a = c n_A n_B = c n²/4``:

  - ``"unbounded"``: ``Θ(Δu) a Δu`` (eq. (4), thesis L6146; not a probability for large Δu,
    gives the second-virial pressure eq. (19)),
  - ``"bounded"``:   ``Θ(Δu) [1 − exp(−a Δu)]`` (eq. (5), thesis L6147; the papers' default),
  - ``"linear"``:    ``min(1, Θ(Δu) a Δu)`` (eq. (6), thesis L6153).

Every average has a closed form here (derived from the defining integrals, the bounded one
agrees with appendix C of paper I) and a quadrature version (``method="quad"``) used by the
tests to check them.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, special

__all__ = [
    "ALPHA_P",
    "ALPHA_ETA_YA",
    "PROBABILITIES",
    "srd_viscosity",
    "at_viscosity",
    "at_a_viscosity",
    "delta_u_variance",
    "collision_probability",
    "conditional_averages",
    "collision_coefficients",
    "extended_collision_rate",
    "extended_pressure",
    "extended_compressibility_ratio",
    "extended_viscosity",
    "ideal_gas_pressure",
    "ideal_gas_compressibility",
]

PROBABILITIES = ("bounded", "linear", "unbounded")

# Geometric pressure factor, eq. (16), thesis L6332-L6336:
#   α_P = (1/26) [1/2 + 4 (1/(3√2) + 13/(48√3))] ≈ 0.0796.
# It is the average over the 13 collision vectors n̂ of (ŷ·n̂) ∫dy0 ∫dV sign(x·n̂) Θ(y − y0)
# (eq. (15), L6323): 1/4 for n̂ = ŷ, 1/6·1/√2 for the four edge vectors with ŷ·n̂ ≠ 0 and
# 13/96·1/√3 for the four corner vectors; tests/test_theory.py re-derives it on a grid.
ALPHA_P = (0.5 + 4.0 * (1.0 / (3.0 * math.sqrt(2.0)) + 13.0 / (48.0 * math.sqrt(3.0)))) / 26.0

# Average over the 13 collision vectors of (x̂·n̂)² α_η,n̂ y_A, times 78, from Table I of
# paper I (thesis L6570-L6582): eq. (32), thesis L6657, gives 361/576 (the text at L6730
# misprints it as 361/567). With the angular-momentum correction the paper replaces it by
# 0.5034 ≈ 1/2 (eq. (33), thesis L6730-L6739); extended_viscosity uses the 1/2 of eq. (33).
ALPHA_ETA_YA = 361.0 / 576.0


def _as_float(x):
    """Return a numpy scalar/array as float, plain Python float for 0-d input."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def _check_probability(probability: str) -> None:
    if probability not in PROBABILITIES:
        raise ValueError(f"probability must be one of {PROBABILITIES}, got {probability!r}")


# ----------------------------------------------------------------------------------------
# Traditional MPCD rules (3D)
# ----------------------------------------------------------------------------------------

def srd_viscosity(n, dt, alpha_deg, kT=1.0, m=1.0):
    """Shear viscosity of SRD with rotation angle ``alpha_deg`` (degrees), 3D, a0 = 1.

    Returns ``dict(kinetic, collisional, total)``.
    """
    n = np.asarray(n, dtype=float)
    a = np.deg2rad(alpha_deg)
    nn = n - 1.0 + np.exp(-n)
    # eq. (3.9), thesis L3027-L3034:
    #   η_str = n kT dt [5n / ((n−1+e^{−n})(4 − 2cos α − 2cos 2α)) − 1/2],
    #   η_coll = m (n−1+e^{−n}) (1 − cos α) / (18 dt).
    kin = n * kT * dt * (5.0 * n / (nn * (4.0 - 2.0 * np.cos(a) - 2.0 * np.cos(2.0 * a))) - 0.5)
    coll = m * nn * (1.0 - np.cos(a)) / (18.0 * dt)
    return {"kinetic": _as_float(kin), "collisional": _as_float(coll),
            "total": _as_float(kin + coll)}


def at_viscosity(n, dt, kT=1.0, m=1.0):
    """Shear viscosity of MPCD-AT (Andersen thermostat, no angular-momentum conservation), 3D.

    Returns ``dict(kinetic, collisional, total)``.
    """
    n = np.asarray(n, dtype=float)
    nn = n - 1.0 + np.exp(-n)
    # eq. (3.10), thesis L3037-L3045:
    #   η_str = n kT dt [n/(n−1+e^{−n}) − 1/2],  η_coll = m (n−1+e^{−n}) / (12 dt).
    kin = n * kT * dt * (n / nn - 0.5)
    coll = m * nn / (12.0 * dt)
    return {"kinetic": _as_float(kin), "collisional": _as_float(coll),
            "total": _as_float(kin + coll)}


def at_self_diffusion(n, dt, kT=1.0, m=1.0):
    """Self-diffusion coefficient of MPCD-AT in molecular chaos (approximation):
    D = (kT dt / m) [n / (n - 1 + e^-n) - 1/2] (Gompper, Ihle, Kroll, Winkler, Adv. Polym. Sci.
    221, 1 (2009)). Used for the Schmidt number Sc = eta / (rho D) of `engine.choose`."""
    n = np.asarray(n, dtype=float)
    return _as_float(kT * dt / m * (n / (n - 1.0 + np.exp(-n)) - 0.5))


__all__ += ["at_self_diffusion"]


def at_a_viscosity(n, dt, kT=1.0, m=1.0, d=3):
    """Shear viscosity of MPCD-AT+a (angular-momentum conserving), large-n form.

    Only the large-density expression is given in the text; the papers' *measured* value at
    n = 10, dt = 0.02 is η = 16.05 (thesis L4462), below this formula's 18.05.
    Returns ``dict(kinetic, collisional, total)``.
    """
    n = np.asarray(n, dtype=float)
    # eq. (3.12), thesis L3092-L3100:
    #   η_str = n kT dt [n/(n − (d+2)/4) − 1/2],  η_coll = m (n − 7/5) / (24 dt).
    kin = n * kT * dt * (n / (n - (d + 2) / 4.0) - 0.5)
    coll = m * (n - 7.0 / 5.0) / (24.0 * dt)
    return {"kinetic": _as_float(kin), "collisional": _as_float(coll),
            "total": _as_float(kin + coll)}


def _cross_matrices(r):
    """(..., 3) vectors r -> (..., 3, 3) matrices C with C v = r x v."""
    C = np.zeros(r.shape + (3,), dtype=float)
    C[..., 0, 1], C[..., 0, 2] = -r[..., 2], r[..., 1]
    C[..., 1, 0], C[..., 1, 2] = r[..., 2], -r[..., 0]
    C[..., 2, 0], C[..., 2, 1] = -r[..., 1], r[..., 0]
    return C


def _rotation_memory(N, samples, rng):
    """Per cell of N particles at uniform random positions (the random grid shift): the
    molecular-chaos memory terms of a collision that keeps the centre-of-mass velocity and, by
    omega = I^-1 L about the centre of mass, the angular momentum (MPCD-AT+a, thesis L2797).
    Returns per-sample arrays (k, c):
    k = sum_ij (K_ij S K_ij^T)_xy with K_ij the map from v_j to the deterministic part of v_i'
    and S = e_x e_y^T + e_y e_x^T (the xy kinetic stress a cell keeps, per unit stress of its
    particles; 1 for MPCD-AT); c = sum_i y_i [y_i - (omega x r_i)_x] for the linear profile
    v_j = y_j e_x (the momentum a collision moves across y; sum (y_i - y_cm)^2 for MPCD-AT)."""
    r = rng.random((samples, N, 3))
    r -= r.mean(axis=1, keepdims=True)
    inertia = (r * r).sum((1, 2))[:, None, None] * np.eye(3) - np.einsum("bni,bnj->bij", r, r)
    Ip = np.linalg.pinv(inertia, hermitian=True)        # N = 2: the rotation a pair can carry
    C = _cross_matrices(r)                              # (B, N, 3, 3)
    y = r[..., 1]
    L = np.cross(r, np.stack([y, np.zeros_like(y), np.zeros_like(y)], -1)).sum(1)
    rot = np.cross(np.einsum("bij,bj->bi", Ip, L)[:, None, :], r)
    c = (y * y).sum(1) - (y * rot[..., 0]).sum(1)
    # K_ij = I/N - C_i Ip C_j and sum_j C_j = 0 (r about the centre of mass), so
    # k = 1 + sum_i (C_i Ip T Ip C_i^T)_xy with T = sum_j C_j S C_j^T: O(N) per sample
    S = np.zeros((3, 3))
    S[0, 1] = S[1, 0] = 1.0
    T = np.einsum("bjak,kl,bjcl->bac", C, S, C)
    G = C @ Ip[:, None]                                 # C_i Ip
    H = G @ T[:, None] @ np.swapaxes(G, -1, -2)         # C_i Ip T Ip C_i^T
    k = 1.0 + H[..., 0, 1].sum(1)
    return k, c


def at_a_viscosity_poisson(n, dt, kT=1.0, m=1.0, samples=4000, seed=1, angular_momentum=True):
    """Shear viscosity of MPCD-AT+a: the molecular-chaos expressions averaged exactly over the
    Poisson-distributed cell occupation N and the particle positions in a cell (Monte Carlo over
    `samples` cells per N; the large-n expansion of the same expressions is at_a_viscosity,
    eq. (3.12)). Kinetic part n kT dt [1/(1 - <k>/n) - 1/2] with the particle-weighted stress
    memory <k>/n; collisional part m <c> / dt (see _rotation_memory). With
    angular_momentum=False the same code gives MPCD-AT's exact eq. (3.10) (a check).
    At n = 10, dt = 0.02 it gives 16.96 +- 0.01, between the measured 16.2 +- 0.1 (correlated
    leftover rotations at small dt, which molecular chaos ignores) and the large-n 18.05.
    Returns dict(kinetic, collisional, total, error) where error is the Monte Carlo standard
    error of the total."""
    from scipy.stats import poisson
    rng = np.random.default_rng(seed)
    n = float(n)
    mk = mc = var_c = var_k = 0.0
    for N in range(1, int(n + 10.0 * math.sqrt(n) + 6)):
        p = float(poisson.pmf(N, n))
        if N == 1 or not angular_momentum:
            k = np.ones(1)
            c = np.full(1, (N - 1) / 12.0)   # sum (y - y_cm)^2 = (N-1) var(U(0,1))
        else:
            k, c = _rotation_memory(N, samples, rng)
            var_k += p * p * k.var() / samples
            var_c += p * p * c.var() / samples
        mk += p * k.mean()
        mc += p * c.mean()
    f = mk / n
    kin = n * kT * dt * (1.0 / (1.0 - f) - 0.5)
    coll = m * mc / dt
    err = math.hypot(m * math.sqrt(var_c) / dt, n * kT * dt * math.sqrt(var_k) / n / (1.0 - f) ** 2)
    return {"kinetic": kin, "collisional": coll, "total": kin + coll, "error": err}


#: the measured MPCD-AT+a viscosity at the papers' n0 = 10, dt = 0.02 (issue "Validation you can
#: trust"): double Poiseuille 4x32x4 over 9310 time units 16.21 +- 0.04 and 16x32x16 over 1030
#: 16.15 +- 0.04, Lees-Edwards 8^3 over 7140 16.11 +- 0.06 (this engine); Kolmogorov flow
#: 4x4x32 16.13 +- 0.09 and 8x8x32 16.28 +- 0.06 (NIAMH-MPCD, an independent code). The
#: papers' 16.05 (thesis L4462, from Blaschke et al., Soft Matter 12, 9821 (2016)) is within 1 %.
AT_A_MEASURED = {"n0": 10.0, "dt": 0.02, "eta": 16.2, "error": 0.1,
                 "source": "long runs, this engine (double Poiseuille, Lees-Edwards) and "
                           "NIAMH-MPCD (Kolmogorov); papers: 16.05 (Blaschke et al. 2016)"}

#: kinds of reference values: a closed result of the rule's kinetic theory that the engine must
#: reproduce ("exact theory"), an expansion or closure known to be off by O(1/n) or more
#: ("approximation"), or the value of long independent measurements ("measured reference")
REFERENCE_KINDS = ("exact theory", "approximation", "measured reference")


__all__ += ["at_a_viscosity_poisson", "AT_A_MEASURED", "REFERENCE_KINDS"]


# ----------------------------------------------------------------------------------------
# Extended MPCD (paper I): collision statistics
# ----------------------------------------------------------------------------------------

def delta_u_variance(n, kT=1.0, m=1.0):
    """Variance of Δu = v̄_B − v̄_A for n_A = n_B = n/2."""
    # eq. (A4), thesis L7220-L7227 (also L6340): <Δu²> = kT/(n_A m) + kT/(n_B m) = 4 kT/(m n).
    return 4.0 * kT / (m * np.asarray(n, dtype=float))


def collision_probability(du, n, c, probability="bounded"):
    """Collision probability p_χ(Δu) with n_A = n_B = n/2 (array-valued in ``du``)."""
    _check_probability(probability)
    du = np.asarray(du, dtype=float)
    a = c * np.asarray(n, dtype=float) ** 2 / 4.0  # c n_A n_B
    pos = np.maximum(du, 0.0)  # Θ(Δu) Δu
    if probability == "unbounded":
        return a * pos  # eq. (4), thesis L6146
    if probability == "bounded":
        return -np.expm1(-a * pos)  # eq. (5), thesis L6147
    return np.minimum(1.0, a * pos)  # eq. (6), thesis L6153


def conditional_averages(n, c, mu=0.0, kT=1.0, m=1.0, probability="bounded"):
    """``(<χ>, <χ Δu>)`` for Δu ~ N(mu, 4kT/(m n)), by numerical quadrature.

    The defining integrals, eqs. (14), (27), (28) and (C1)-(C7) (thesis L6306, L6544, L6604,
    L7287-L7444): ``<χ> = ∫_0^∞ p_χ(Δu) p(Δu−μ) dΔu``, ``<χΔu> = ∫_0^∞ Δu p_χ(Δu) p(Δu−μ) dΔu``.
    Scalar arguments only.
    """
    _check_probability(probability)
    sigma = math.sqrt(4.0 * kT / (m * n))
    a = c * n * n / 4.0

    def pdf(u):
        return math.exp(-0.5 * ((u - mu) / sigma) ** 2) / (sigma * math.sqrt(2.0 * math.pi))

    def pchi(u):
        return float(collision_probability(u, n, c, probability))

    # integrate on [0, ∞) split where the integrand changes character: the kink of eq. (6)
    # at Δu = 1/a and the Gaussian's bulk.
    hi = max(mu, 0.0) + 40.0 * sigma
    pts = [0.0, max(mu, 0.0), hi]
    if probability == "linear" and 1.0 / a < hi:
        pts.append(1.0 / a)
    pts = sorted(set(pts))

    def quad(f):
        tot = 0.0
        for lo, up in zip(pts[:-1], pts[1:]):
            tot += integrate.quad(f, lo, up, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        return tot

    chi = quad(lambda u: pchi(u) * pdf(u))
    chi_du = quad(lambda u: u * pchi(u) * pdf(u))
    return chi, chi_du


def _coefficients_quad(n, c, kT, m, probability):
    sigma2 = 4.0 * kT / (m * n)
    chi, chi_du = conditional_averages(n, c, 0.0, kT, m, probability)
    # Ω = d<χΔu>/dμ at μ = 0 = (1/σ²) ∫_0^∞ Δu² p_χ(Δu) p(Δu) dΔu, since ∂_μ p(Δu−μ)|_0 =
    # (Δu/σ²) p(Δu) (definition below eq. (28), thesis L6604).
    sigma = math.sqrt(sigma2)
    a = c * n * n / 4.0
    hi = 40.0 * sigma
    pts = [0.0, hi]
    if probability == "linear" and 1.0 / a < hi:
        pts.insert(1, 1.0 / a)
    f = (lambda u: u * u * float(collision_probability(u, n, c, probability))
         * math.exp(-0.5 * u * u / sigma2) / math.sqrt(2.0 * math.pi * sigma2))
    om = sum(integrate.quad(f, lo, up, epsabs=0.0, epsrel=1e-13, limit=200)[0]
             for lo, up in zip(pts[:-1], pts[1:])) / sigma2
    return chi, chi_du, om


def collision_coefficients(n, c, kT=1.0, m=1.0, probability="bounded", method="closed"):
    """Zeroth/first-order coefficients of the extended collision statistics.

    Returns ``dict(Gamma=Γ, Xi=Ξ, Omega=Ω)`` with ``Γ = <χ>`` (mean collision rate, eq. (27)),
    ``Ξ = <χ Δu>`` at μ = 0 and ``Ω = ∂<χ Δu>/∂μ`` at μ = 0 (eq. (28)).
    ``method="closed"`` (vectorised in ``n``) or ``"quad"`` (numerical quadrature).

    Closed forms, with σ² = 4kT/(m n), a = c n²/4:

    * unbounded (eq. 4): Γ = aσ/√(2π), Ξ = aσ²/2 = c n kT/(2m), Ω = 2Γ
      (eqs. (27), (28), (C2), (C4), thesis L6544, L6604, L7311, L7351).
    * bounded (eq. 5), x = aσ/√2 = c n^{3/2} √(kT/(8m)), g = exp(x²) erfc(x):
      Γ = ½ (1 − g), Ξ = c n kT/(2m) · g, Ω = ½ [1 + 2x/√π − (1 + 2x²) g]
      (eqs. (C6), (C7), thesis L7383, L7444).  The extracted text of eq. (C6) reads
      "1 − exp(...) erfc(...)" without the factor ½; the ½ is present in the μ-dependent
      form (C5), L7361, is required by the quadrature (tests agree to 1e-10) and is what
      reproduces the paper's Γ ≈ 9/65 ≈ 0.14 at c = 0.01, n = 20 (L6665, L6963).
    * linear (eq. 6), t = 1/(aσ) (cut-off 1/a in units of σ), φ standard normal density,
      Q(t) = ½ erfc(t/√2):
      Γ = [φ(0) − φ(t)]/t + Q(t), Ξ = aσ² [½ − Q(t)], Ω = 2[φ(0) − φ(t)]/t + Q(t)
      (derived here from the defining integrals; not in the text).
    """
    _check_probability(probability)
    if method == "quad":
        res = np.vectorize(lambda nn: _coefficients_quad(nn, c, kT, m, probability),
                           otypes=[float, float, float])(n)
        return {"Gamma": _as_float(res[0]), "Xi": _as_float(res[1]), "Omega": _as_float(res[2])}
    if method != "closed":
        raise ValueError("method must be 'closed' or 'quad'")

    n = np.asarray(n, dtype=float)
    sigma = np.sqrt(delta_u_variance(n, kT, m))
    a = c * n ** 2 / 4.0
    if probability == "unbounded":
        # eq. (27) = (C2), thesis L6544/L7311: Γ = c √(kT n³/(8π m));
        # eq. (28) = (C4), thesis L6604/L7351: Ξ = c n kT/(2m), Ω = c √(kT n³/(2π m)).
        gam = a * sigma / np.sqrt(2.0 * np.pi)
        xi = a * sigma ** 2 / 2.0
        om = 2.0 * gam
    elif probability == "bounded":
        x = a * sigma / np.sqrt(2.0)
        g = special.erfcx(x)  # exp(x²) erfc(x), overflow-safe
        # eq. (C6), thesis L7383 (with the ½ of eq. (C5), L7361):
        gam = 0.5 * (1.0 - g)
        # eq. (C7), thesis L7420-L7444 (Ξ is also the bracket of eq. (21), L6378):
        xi = a * sigma ** 2 / 2.0 * g
        om = 0.5 * (1.0 + 2.0 * x / np.sqrt(np.pi) - (1.0 + 2.0 * x ** 2) * g)
    else:  # linear, eq. (6): closed forms derived from eqs. (14), (27), (28)
        t = 1.0 / (a * sigma)
        phi0 = 1.0 / np.sqrt(2.0 * np.pi)
        phit = phi0 * np.exp(-0.5 * t ** 2)
        q = 0.5 * special.erfc(t / np.sqrt(2.0))
        gam = (phi0 - phit) / t + q
        xi = a * sigma ** 2 * (0.5 - q)
        om = 2.0 * (phi0 - phit) / t + q
    return {"Gamma": _as_float(gam), "Xi": _as_float(xi), "Omega": _as_float(om)}


def extended_collision_rate(n, c, kT=1.0, m=1.0, probability="bounded"):
    """Mean collision rate Γ = <χ> of the extended rule (the engine measures <χ>)."""
    return collision_coefficients(n, c, kT=kT, m=m, probability=probability)["Gamma"]


# ----------------------------------------------------------------------------------------
# Extended MPCD: equation of state
# ----------------------------------------------------------------------------------------

def ideal_gas_pressure(n, kT=1.0):
    """P_id = n kT (streaming contribution, thesis L6207)."""
    return _as_float(np.asarray(n, dtype=float) * kT)


def ideal_gas_compressibility(n, kT=1.0):
    """β_id = 1/(n kT) (below eq. (20), thesis L6368)."""
    return _as_float(1.0 / (np.asarray(n, dtype=float) * kT))


def extended_pressure(n, dt, c, probability="bounded", kT=1.0, m=1.0, method="closed"):
    """Pressure of extended MPCD: ``dict(ideal, collisional, total, ratio=total/ideal)``.

    P_coll follows from eq. (13), thesis L6302: P_coll = (m/dt) <χΔu> · n α_P, i.e.
    P_coll = n m α_P Ξ / dt. For ``"unbounded"`` this is the second-virial form
    eq. (18)/(19), thesis L6353/L6359: P_coll = c α_P kT n²/(2 dt); for ``"bounded"``
    it is eq. (21), thesis L6378-L6390: P_coll = (c α_P kT n²/(2 dt)) exp(x²) erfc(x),
    x = c n^{3/2} √(kT/(8m)) (prefactor checked against quadrature in the tests);
    ``"linear"`` (eq. (6)) has no formula in the text and uses the closed form of
    :func:`collision_coefficients` (or quadrature with ``method="quad"``).
    """
    n_arr = np.asarray(n, dtype=float)
    xi = np.asarray(collision_coefficients(n_arr, c, kT, m, probability, method)["Xi"])
    # eq. (13) with <Σ sign(x_i·n̂)(ŷ·n̂)> = n α_P (eq. (15), thesis L6302-L6323)
    p_coll = n_arr * m * ALPHA_P * xi / dt
    p_id = n_arr * kT
    return {"ideal": _as_float(p_id), "collisional": _as_float(p_coll),
            "total": _as_float(p_id + p_coll), "ratio": _as_float((p_id + p_coll) / p_id)}


def _excess_f(n, dt, c, probability, kT, m):
    """f(n) = P/P_id − 1 = P_coll/(n kT)."""
    xi = np.asarray(collision_coefficients(n, c, kT, m, probability)["Xi"])
    return m * ALPHA_P * xi / (kT * dt)


def extended_compressibility_ratio(n, dt, c, probability="bounded", kT=1.0, m=1.0,
                                   rel_step=1e-4):
    """β/β_id = 1/(1 + f + n ∂f/∂n) with P = P_id (1 + f).

    eq. (43), thesis L7010-L7016; β = (1/n)(∂n/∂P). The derivative is a central difference
    of the closed-form f with relative step ``rel_step`` (error ~1e-9 relative). For the
    unbounded rule this is eq. (20), thesis L6368: 1/(1 + c α_P n/dt).
    """
    n = np.asarray(n, dtype=float)
    h = rel_step * n
    f = _excess_f(n, dt, c, probability, kT, m)
    dfdn = (_excess_f(n + h, dt, c, probability, kT, m)
            - _excess_f(n - h, dt, c, probability, kT, m)) / (2.0 * h)
    return _as_float(1.0 / (1.0 + f + n * dfdn))


# ----------------------------------------------------------------------------------------
# Extended MPCD: shear viscosity
# ----------------------------------------------------------------------------------------

def extended_viscosity(n, dt, c, probability="bounded", kT=1.0, m=1.0):
    """Shear viscosity of extended MPCD with angular-momentum conservation.

    Returns ``dict(kinetic=η_str, collisional=η_coll, total, Gamma, Omega)``.
    Paper values at c = 0.01, n = 20, dt = 0.005, bounded rule: Γ ≈ 9/65, Ω ≈ 1/4,
    η ≈ 16 (thesis L6665, L6971).
    """
    n = np.asarray(n, dtype=float)
    co = collision_coefficients(n, c, kT=kT, m=m, probability=probability)
    gam, om = np.asarray(co["Gamma"]), np.asarray(co["Omega"])
    # eq. (33), thesis L6733-L6739:
    #   η_coll = m/(78 dt) {13/6 [Γ/2 (n−1) + Ω] + Ω/2 (n−1)}
    coll = m / (78.0 * dt) * (13.0 / 6.0 * (0.5 * gam * (n - 1.0) + om) + 0.5 * om * (n - 1.0))
    # eq. (41), thesis L6863-L6867 (factor b of eq. (40), L6859, in eq. (37), L6802):
    #   η_str = n kT dt [18 n² / ((14 − 13n + 8n²) Γ) − 1/2]
    kin = n * kT * dt * (18.0 * n ** 2 / ((14.0 - 13.0 * n + 8.0 * n ** 2) * gam) - 0.5)
    return {"kinetic": _as_float(kin), "collisional": _as_float(coll),
            "total": _as_float(kin + coll), "Gamma": _as_float(gam), "Omega": _as_float(om)}


# ----------------------------------------------------------------------------------------
# Squirmers and squirmer rods (physics.md sec. 2)
# ----------------------------------------------------------------------------------------

def squirmer_swim_speed(B1):
    """Swim speed of a spherical squirmer, v0 = 2/3 B1 (physics.md sec. 2, thesis L9260)."""
    return _as_float(2.0 / 3.0 * np.asarray(B1, dtype=float))


def rod_swim_speed_eq15(alpha, n_spheres=10, B1=0.1):
    """Closed form of eq. (15) of paper 1 (thesis L4748) for a neutral rod (β = χ = 0).

    Derived from eqs. (36)-(39), thesis L5660-L5740: with c = (α − 1)/(N_sq − 1) = d/(2R),
    S_rod = 4πR² α and −∫ ê·v_s dS = 4πR² B1 [2/3 + (α − 1) − (α − 1)³/(3 (N_sq − 1)²)], so
    v_rod = (3/2) v0 [1 − 1/(3α) − (α − 1)³ / (3 (N_sq − 1)² α)]; for N_sq = 10 this is the
    printed v0 [3/2 − 1/(2α) − 1/54 + 1/(162α) + α/54 − α²/162] (the extraction drops the
    signs); α = 1 gives v0.
    """
    a = np.asarray(alpha, dtype=float)
    v0 = 2.0 / 3.0 * B1
    if n_spheres == 1:
        return _as_float(v0 + 0.0 * a)
    return _as_float(1.5 * v0 * (1.0 - 1.0 / (3.0 * a) - (a - 1.0) ** 3 / (3.0 * (n_spheres - 1) ** 2 * a)))


def rod_swim_speed_estimate(shape, n_quad=64):
    """Swim-speed estimate of a squirmer rod: minus the surface average of ê·v_s over the
    exposed rod surface, eq. (14) of paper 1 (thesis L4740; appendix C, L5640-L5740).

    ``shape`` is an ``engine.rods.geometry.RodShape`` (any object with ``n_spheres``,
    ``radius``, ``spacing``, ``length``, ``B1``, ``beta``, ``chi``). The surface is split
    into the exposed spherical zones (sphere k owns z = x·ê − s_k in [−d/2, d/2], the end
    spheres out to ±R); on a zone dS = 2πR dz and ê·x̂ = z/R, and
    ê·v_s = B1 (1 + β z/R)(z²/R² − 1) f(s_k + z, χ); each zone is integrated with
    ``n_quad``-point Gauss-Legendre quadrature (exact for χ = 0). Sign: the slip pushes the
    fluid backwards (ê·v_s ≤ 0) and the body forward, U = −<v_s> (eq. (35), thesis L5660);
    the paper writes eq. (14) without the sign.
    """
    R, d, n = float(shape.radius), float(shape.spacing), int(shape.n_spheres)
    x, w = np.polynomial.legendre.leggauss(n_quad)
    total = area = 0.0
    for k in range(n):
        sk = (k - 0.5 * (n - 1)) * d
        lo = -R if k == 0 else -0.5 * d
        hi = R if k == n - 1 else 0.5 * d
        if hi <= lo:
            continue
        z = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
        wz = 0.5 * (hi - lo) * w
        c = z / R
        f = 1.0 + shape.chi * np.tanh(10.0 * (sk + z) / shape.length)
        ev = shape.B1 * (1.0 + shape.beta * c) * (c * c - 1.0) * f
        total += 2.0 * np.pi * R * np.sum(wz * ev)
        area += 2.0 * np.pi * R * (hi - lo)
    return float(-total / area)


def translational_diffusion(R, eta, kT=1.0):
    """Stokes-Einstein translational diffusion D_T = kT/(6πηR) (physics.md sec. 3)."""
    return _as_float(kT / (6.0 * np.pi * np.asarray(eta, dtype=float) * np.asarray(R, dtype=float)))


def peclet_number(R, v0, eta, kT=1.0):
    """Péclet number Pe = R v0 / D_T with D_T = kT/(6πηR) (physics.md sec. 3; ≈ 350 in the
    papers)."""
    return _as_float(np.asarray(R, dtype=float) * np.asarray(v0, dtype=float)
                     / translational_diffusion(R, eta, kT))


__all__ += ["squirmer_swim_speed", "rod_swim_speed_eq15", "rod_swim_speed_estimate",
            "translational_diffusion", "peclet_number"]


def swimmer_numbers(R, length, v, n0, eta, kT=1.0, m=1.0):
    """Dimensionless numbers of a swimmer of sphere radius R (rod length l_S) moving at speed v
    in an MPCD fluid of density n0 and viscosity eta: Mach Ma = v / sqrt(kT/m) (isothermal
    sound speed of the ideal MPCD gas), Reynolds Re = rho v R / eta (rho = m n0; the rod-length
    Reynolds number is Re l_S / R) and Peclet Pe = R v / D_T. The papers' parameters
    (v0 = 0.067, n0 = 10, eta = 16, R = 3) give Ma = 0.07, Re = 0.13."""
    rho = m * n0
    return {"mach": _as_float(v / math.sqrt(kT / m)), "reynolds": _as_float(rho * v * R / eta),
            "reynolds_length": _as_float(rho * v * length / eta), "peclet": peclet_number(R, v, eta, kT)}


#: limits above which a run warns that compressibility or inertia matter (issue: stability)
MACH_LIMIT = 0.1
REYNOLDS_LIMIT = 1.0

__all__ += ["swimmer_numbers", "MACH_LIMIT", "REYNOLDS_LIMIT"]


def wca_stiffness(epsilon, sigma):
    """Curvature of the WCA potential at its cutoff r_c = 2^(1/6) sigma, where it is largest
    for thermal collisions: V''(r_c) = 72 epsilon / r_c^2 (thesis eq. 3.17, L3312)."""
    rc = 2.0 ** (1.0 / 6.0) * sigma
    return 72.0 * epsilon / rc ** 2


MD_PHASE_STABLE = 0.5      # omega dt/K above this: stiff rods explode (refused)
MD_PHASE_ACCURATE = 0.25   # ... above this: energy error of a contact above ~1 % (warned)


def md_substeps_needed(epsilon, radius, mass, dt, max_phase=MD_PHASE_STABLE):
    """Smallest number of MD substeps K (delta t = dt/K) that resolves a WCA contact between two
    rods of mass M: omega delta t <= max_phase with omega = sqrt(2 V''(r_c) / M) (the reduced
    mass of two equal rods is M/2). The stability suite (benchmarks/results/stability.md)
    measured the energy error of a head-on collision: max_phase = 0.5 (no blow-up) left 4 % at
    eps = 1e4 kBT and 2 % at 1e5; below 1 % needs max_phase = 0.25 (MD_PHASE_ACCURATE)."""
    sigma = 2.0 * radius / 2.0 ** (1.0 / 6.0)
    omega = math.sqrt(2.0 * wca_stiffness(epsilon, sigma) / mass)
    return max(1, int(math.ceil(omega * dt / max_phase)))


__all__ += ["wca_stiffness", "md_substeps_needed", "MD_PHASE_STABLE", "MD_PHASE_ACCURATE"]


# the viscosity, its references and the pressure by a scene's rule: engine.fluid.rules

