"""Viscosity methods that need no reference value: Kolmogorov flow and double Poiseuille flow
from rest with the measured start-up discarded; the seeds' scatter against the stated errors."""
import math

import numpy as np

from engine import theory
from engine.stats import relaxation_fit, seed_consistency
from engine.validate import kolmogorov_shape, validate_kolmogorov, validate_poiseuille, validate_seeds


def test_kolmogorov_viscosity_at():
    """MPCD-AT in Kolmogorov flow: eta = n g / (k^2 A) against the exact eq. (3.10); the start-up
    relaxation time rho / (eta k^2) is measured, not assumed."""
    out = validate_kolmogorov(rule="at", cells=6, length=16, steps=3000, seed=3)
    th = theory.at_viscosity(10, 0.1)["total"]
    assert out["reference_kind"] == "exact theory" and out["theory"] == th
    # the stated error of 3000 steps in this box: 3.9-7.1 % of eta over seeds 1-5 (measured, with
    # either order of the particles within a cell after a sort); the bound leaves room above that
    assert out["stat_error"] < 0.10 * th
    assert abs(out["measured"] - th) < 3 * out["stat_error"] + 0.01 * th
    assert out["relaxation_time_source"] == "measured" and out["transient_ok"]
    # a small box: thermal noise is ~15 % of the amplitude, the fitted start-up is rough
    assert 0.4 < out["relaxation_time"] / out["relaxation_time_theory"] < 2.5
    assert out["equilibration"] == round(7 * out["relaxation_time"] / 0.1)


def test_kolmogorov_viscosity_at_a():
    """MPCD-AT+a in Kolmogorov flow against its measured reference, 16.2 (engine.theory, no
    closed form for the angular-momentum correction at these n0 and dt). The AT+a correction
    lowers eta well below AT's at the same settings, so a rule that silently ran as AT fails."""
    out = validate_kolmogorov(rule="at_a", cells=6, length=16, steps=3000, seed=3)
    # the stated error: 4.0-8.0 % of eta over seeds 1-5 (measured, as for AT)
    assert out["theory"] == 16.2 and out["stat_error"] < 0.10 * out["theory"]
    assert abs(out["measured"] - out["theory"]) < 3 * out["stat_error"] + 0.01 * out["theory"]
    at = theory.at_viscosity(out["n0"], out["dt"])["total"]
    assert abs(out["measured"] - at) > 5 * out["stat_error"]      # not AT's viscosity
    assert out["relaxation_time_source"] == "measured" and out["transient_ok"]


def test_kolmogorov_bin_average():
    """The profile observer averages over bins: the least-squares basis is the bin-averaged sine."""
    Ly, bins = 16, 8
    y = (np.arange(160000) + 0.5) * Ly / 160000
    fine = np.sin(2 * math.pi * y / Ly).reshape(bins, -1).mean(1)
    assert np.allclose(kolmogorov_shape(Ly, bins), fine, atol=1e-6)


def test_poiseuille_from_rest():
    """Double Poiseuille flow starting from rest: no reference enters the measurement; the
    measured slowest-mode relaxation sets the discarded start-up."""
    out = validate_poiseuille(rule="srd", cells=6, steps=3000, seed=2)
    th = theory.srd_viscosity(10, 0.1, 130.0)["total"]
    assert out["relaxation_time_source"] == "measured" and out["transient_ok"]
    assert abs(out["measured"] - th) < 3 * out["stat_error"] + 0.05 * th


def test_relaxation_fit_known_answer():
    rng = np.random.default_rng(1)
    t = np.arange(1, 2001) * 0.5
    a = 2.0 * (1 - np.exp(-t / 40.0)) + rng.normal(0, 0.05, t.size)
    a_inf, tau, err = relaxation_fit(t, a, 25.0)
    assert abs(a_inf - 2.0) < 0.01 and abs(tau - 40.0) < 4 * err and err < 2.0


def test_seed_consistency_detects_small_errors():
    """chi^2 of the seeds: errors that are the true scatter pass, errors half of it fail."""
    rng = np.random.default_rng(7)
    x = 5.0 + rng.normal(0, 0.2, 20)
    good = seed_consistency(x, np.full(20, 0.2))
    bad = seed_consistency(x, np.full(20, 0.1))
    assert good["consistent"] and not bad["consistent"]
    assert bad["chi2"] > bad["chi2_range_95"][1]
    assert math.isclose(bad["error_of_mean"], x.std(ddof=1) / math.sqrt(20))


def test_stated_errors_cover_seed_scatter():
    """The stated error of a known-answer case (MPCD-AT viscosity in Kolmogorov flow) is
    consistent with the scatter of six seeds: chi^2 within its 95 % range for 5 dof, and the
    mean within 3 errors of the exact theory."""
    out = validate_seeds("kolmogorov", 6, seed=11, rule="at", cells=6, length=16, steps=2000)
    lo, hi = out["chi2_range_95"]
    assert out["dof"] == 5 and lo <= out["chi2"] <= hi, out
    assert out["errors_cover_scatter"] is True
    th = theory.at_viscosity(10, 0.1)["total"]
    assert abs(out["measured"] - th) < 3 * out["stat_error"]


def test_shear_stress_observable_against_eqs_34_and_24():
    """The `shear_stress` observable in Lees-Edwards shear (MPCD-AT, n0 = 10, dt = 0.1, 8^3, rate
    0.05, 4000 steps): its kinetic part against eq. (34) and its collisional part against eq. (24)
    of paper I (thesis L6445, L6751), and their sum against the exact total, each within 3 of its
    block errors + 2 %; the kinetic part, 8 % of the total, has a ~10 % error at this size and a
    molecular-chaos theory, so it is held to 3 errors + 25 %. A stress summed with the wrong sign
    or without its collisional flux is off by 90 % or more."""
    from engine.validate import validate_shear
    out = validate_shear(rule="at", cells=8, steps=4000, seed=2)
    assert out["stat_error"] < 0.04 * out["theory"], out
    assert abs(out["measured"] - out["theory"]) < 3 * out["stat_error"] + 0.02 * out["theory"], out
    c, ec, tc = out["eta_collisional"], out["eta_collisional_err"], out["eta_collisional_theory"]
    assert abs(c - tc) < 3 * ec + 0.02 * tc, out
    k, ek, tk = out["eta_kinetic"], out["eta_kinetic_err"], out["eta_kinetic_theory"]
    assert abs(k - tk) < 3 * ek + 0.25 * tk, out
