"""Fluid physics against theory: distributions, temperature, flow profiles, collision rate, EOS."""
import math

import numpy as np
import pytest
import torch
from scipy import stats

from engine import Scene, Simulation, theory
from engine.stats import block_error


def test_at_velocities_maxwell_boltzmann(make_scene):
    """MPCD-AT samples the canonical ensemble: every velocity component ~ N(0, kT/m)."""
    sc = make_scene("at", cells=(8, 8, 8), n0=6)
    sc.fluid.kT, sc.fluid.mass = 1.7, 1.3
    sim = Simulation(sc)
    sim.run(20)
    v = sim.v_fluid.numpy().ravel()
    sigma = math.sqrt(1.7 / 1.3)
    ks = stats.kstest(v / sigma, "norm")
    assert ks.pvalue > 1e-3, ks
    # sample variance within 4 standard errors (var of s^2 = 2 sigma^4 / n for a Gaussian)
    n = v.size
    assert abs(v.var() - sigma ** 2) < 4 * math.sqrt(2 / n) * sigma ** 2


@pytest.mark.parametrize("rule", ["at", "at_a", "extended", "srd_thermostat"])
def test_temperature_observable(make_scene, rule):
    sc = make_scene("srd" if rule == "srd_thermostat" else rule, cells=(6, 6, 6), n0=8,
                    observables={"every": 1, "temperature": True}, run={"steps": 200, "equilibration": 20})
    sc.fluid.kT = 0.8
    sc.fluid.srd_thermostat = rule == "srd_thermostat"
    steps = 220
    if rule == "extended":
        sc.fluid.dt = 0.02
        sc.fluid.angular_momentum = False   # see test_extended_angular_momentum_cooling
        # the extended rule's temperature has an integrated autocorrelation time of ~90 steps at
        # this dt (measured: the 2000-step means of 20 seeds scatter by 0.005, twice the 16-block
        # error): 4000 steps in 4 blocks of 1000, each ~11 correlation times long
        steps = 4100
        sc.run.steps, sc.run.equilibration = 4000, 100
    sc.validate()
    sim = Simulation(sc)
    sim.run(steps)
    s = sim.summary()
    if rule == "extended":
        t = next(o for o in sim.observers if o.name == "temperature")
        s["kT_cell"], s["kT_cell_err"] = block_error(t.series()[:, 0], min_blocks=4)
    assert abs(s["kT_cell"] - 0.8) < 4 * s["kT_cell_err"] + 2e-3


def _profile_fit(x, y, err, basis):
    """Weighted least squares y = basis @ p; returns p and its covariance."""
    w = 1.0 / np.maximum(err, 1e-12) ** 2
    A = basis * np.sqrt(w)[:, None]
    cov = np.linalg.inv(A.T @ A)
    p = cov @ (A.T @ (y * np.sqrt(w)))
    chi2 = float(np.sum(w * (basis @ p - y) ** 2))
    return p, cov, chi2 / max(len(y) - basis.shape[1], 1)


def test_lees_edwards_linear_profile(make_scene):
    rate = 0.05
    sc = make_scene("at", cells=(6, 12, 6), n0=10, dtype="float32",
                    boundaries={"lees_edwards": {"shear_rate": rate}},
                    observables={"every": 2, "profiles": [{"quantity": "vx", "axis": "y"}]},
                    run={"steps": 3000, "equilibration": 200})
    sim = Simulation(sc)
    sim.run(3200)
    prof = sim.observers[0]
    m, e = block_error(prof.series())
    y = prof.centres() - 6.0
    p, cov, chi2 = _profile_fit(y, m, e, np.stack([y, np.ones_like(y)], 1))
    slope, slope_err = p[0], math.sqrt(cov[0, 0])
    assert slope_err < 0.05 * rate
    assert abs(slope - rate) < 4 * slope_err
    assert chi2 < 3.0   # linear within the errors


@pytest.mark.parametrize("rule, ghosts, time_units", [("srd", "mirror", 300.0), ("at", "mirror", 300.0),
                                                      ("at", "thermal", 300.0), ("at_a", "mirror", 200.0)])
def test_slit_poiseuille_no_slip(rule, ghosts, time_units):
    """Poiseuille flow between walls (each rule at its paper parameters, studies/wall_slip.py): the
    fitted parabola's zero lies at the wall within its error with the reflected-mean ghosts
    (`mirror`); the papers' zero-mean ghosts (`thermal`) leave a slip length of about 0.17 a0
    (measured for every rule, 7 % of v_max: benchmarks/results/wall_slip.md). eta from the
    curvature matches the rule's reference (exact theory for SRD and AT, the measured 16.2 for
    AT+a) within 3 sigma + 4 %. The extended rule (dt = 0.005) is in the long tier."""
    from studies.wall_slip import slip_run
    r = slip_run(rule, ghosts, seed=4, cells=(12, 12, 10), time_units=time_units, v_max=0.3)
    b, eb = r["slip_length"], r["slip_length_err"]
    assert eb < 0.03
    if ghosts == "mirror":
        assert abs(b) < 3 * eb + 0.01, r
    else:
        assert b > 0.08 and b > 3 * eb, r
    assert abs(r["eta"] - r["eta_reference"]) < 3 * r["eta_err"] + 0.04 * r["eta_reference"], r


def test_extended_collision_rate_equals_gamma(make_scene):
    """<chi> over occupied cells against Gamma = 1/2 [1 - exp(x^2) erfc(x)] (eq. C5/C6).
    The theory sets n_A = n_B = n0/2; the measured rate lies within 3 % of it."""
    sc = make_scene("extended", cells=(8, 8, 8), n0=20, dt=0.005, dtype="float32",
                    observables={"every": 1, "collision_rate": True}, run={"steps": 300, "equilibration": 30})
    sim = Simulation(sc)
    sim.run(330)
    s = sim.summary()
    gamma = theory.extended_collision_rate(20, 0.01)
    assert s["chi_err"] < 0.01 * gamma
    assert abs(s["chi"] - gamma) < 0.03 * gamma + 3 * s["chi_err"]


@pytest.mark.parametrize("rule", ["srd", "at", "at_a"])
def test_ideal_gas_pressure(make_scene, rule):
    """SRD, AT, AT+a have the ideal-gas equation of state P = n kT (no collisional flux on average)."""
    sc = make_scene(rule, cells=(6, 6, 6), n0=10, dtype="float32",
                    observables={"every": 1, "pressure": True}, run={"steps": 400, "equilibration": 10})
    sim = Simulation(sc)
    sim.run(410)
    s = sim.summary()
    assert abs(s["P"] - 10.0) < 4 * s["P_err"] + 1e-3
    assert abs(s["P_coll"]) < 4 * s["P_coll_err"] + 1e-3


def test_extended_pressure_against_eq21(make_scene):
    """Bounded extended rule: P/P_id against eq. (21) (n_A = n_B = n/2 closure: within 3 %)."""
    sc = make_scene("extended", cells=(6, 6, 6), n0=20, dt=0.005, dtype="float32",
                    observables={"every": 1, "pressure": True}, run={"steps": 400, "equilibration": 10})
    sim = Simulation(sc)
    sim.run(410)
    s = sim.summary()
    th = theory.extended_pressure(20, 0.005, 0.01)
    assert s["P_err"] < 0.01 * th["total"]
    assert abs(s["P"] - th["total"]) < 0.03 * th["total"] + 3 * s["P_err"]
    assert s["P_coll"] > 0.5 * th["collisional"]     # clearly non-ideal


@pytest.mark.parametrize("n0", [8, 20])
def test_extended_temperature_with_angular_momentum(make_scene, n0):
    """The extended rule with the angular-momentum correction and restore_kT (the default) keeps
    kT: within 3 errors + 0.3 % of fluid.kT at n0 = 8 and 20. Measured over 3 seeds x 8000
    steps (6^3, dt = 0.005, benchmarks/results/extended_temperature.md): eq. (2) as printed
    0.9950 +- 0.0021 (n0 = 8) and 0.9979 +- 0.0006 (n0 = 20), without the correction 0.9991 and
    0.9995, with restore_kT 1.0001 +- 0.0014 and 0.9989 +- 0.0005. This test itself runs 400
    sampled steps at dt = 0.02: it catches errors of the temperature above ~1.5 % (n0 = 8) and
    ~0.6 % (n0 = 20), not the 0.1-0.5 % effects above (4000 steps still leave 0.3 % and 0.13 %
    errors; those need the long measurement of the benchmark)."""
    sc = make_scene("extended", cells=(6, 6, 6), n0=n0, dt=0.02, dtype="float32",
                    observables={"every": 1, "temperature": True}, run={"steps": 400, "equilibration": 200})
    sim = Simulation(sc)
    sim.run(600)
    s = sim.summary()
    assert abs(s["kT_global"] - 1.0) < 3 * s["kT_global_err"] + 0.003, s


def test_at_self_diffusion_against_molecular_chaos():
    """MPCD-AT self-diffusion from the mean-square displacement (8^3, n0 = 10, dt = 1.0: a mean free
    path of one cell, where molecular chaos holds) against D = kT dt/m [n/(n - 1 + e^-n) - 1/2]
    (theory.at_self_diffusion; Gompper et al. 2009): within 6 % (three times the seed scatter of
    2 %, seeds 1-3: 0.989-1.018). At dt = 0.1 the same measurement gives 1.11-1.14 times the
    formula, the known excess of correlated collisions at small mean free paths, so the test uses
    dt = 1. Particles are not reordered (run.sort_every 0), so each keeps its index; the
    displacement is summed from the velocities each streaming step uses."""
    sc = Scene.from_dict({"box": {"cells": [8, 8, 8]}, "fluid": {"rule": "at", "n0": 10, "dt": 1.0},
                          "run": {"dtype": "float64", "seed": 1, "sort_every": 0}})
    sim = Simulation(sc)
    sim.run(20)
    disp = torch.zeros_like(sim.x_fluid)
    msd = []
    for _ in range(200):
        disp += sim.v_fluid * 1.0          # the next streaming step moves each particle by v dt
        sim.step()
        msd.append(float((disp ** 2).sum(0).mean()))
    t = np.arange(1, 201, dtype=float)
    D = np.polyfit(t[50:], np.asarray(msd)[50:], 1)[0] / 6.0
    D_th = theory.at_self_diffusion(10, 1.0)
    assert abs(D / D_th - 1.0) < 0.06, (D, D_th)
