"""The long tier (`make test-long`): statistics the fast tier cannot resolve. Their last results,
with the commit, are in docs/validation.md."""
import pytest

from engine import Scene, Simulation
from engine.fluid import rules
from engine.validate import validate_kolmogorov

pytestmark = pytest.mark.long


@pytest.mark.parametrize("seed", [3, 4])
def test_extended_viscosity_against_eq33_41(seed):
    """The extended rule (n0 = 20, dt = 0.005, c = 0.01, bounded) in Kolmogorov flow against
    paper I's eqs. (33) + (41) (an approximation: the validation table measures 2-5 % below it at
    these settings), within 3 errors + 8 %. One run: ~100 s on the 2-core VM, a 10 % error."""
    out = validate_kolmogorov(rule="extended", cells=6, length=16, steps=6000, seed=seed)
    th = rules.viscosity({"rule": "extended", "n0": 20, "dt": 0.005, "c": 0.01,
                                  "probability": "bounded"})["total"]
    assert out["theory"] == pytest.approx(th)
    assert abs(out["measured"] - th) < 3 * out["stat_error"] + 0.08 * th, out
    assert out["relaxation_time_source"] == "measured"


@pytest.mark.parametrize("n0", [20])
def test_extended_temperature_to_a_tenth_of_a_percent(n0):
    """kT of the extended rule with the angular-momentum correction and restore_kT, 40 000 steps
    (6^3, n0 = 20, dt = 0.02; ~4 min on a quiet core): within 3 block errors + 0.1 % of fluid.kT.
    Without the restoration the printed eq. (2) was 0.2 % low at n0 = 20 and 0.5 % at n0 = 8
    (benchmarks/results/extended_temperature.md); at 4000 steps the error is still 0.13 %, so the
    fast tier cannot see it. (n0 = 8 would need ~10^5 steps for the same resolution.)"""
    sc = Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "extended", "n0": n0, "dt": 0.02},
                          "observables": {"every": 1, "temperature": True},
                          "run": {"steps": 40000, "equilibration": 200, "dtype": "float32", "seed": 3}})
    sim = Simulation(sc)
    sim.run(40200, progress=False)
    s = sim.summary()
    assert s["kT_global_err"] < 0.0012
    assert abs(s["kT_global"] - 1.0) < 3 * s["kT_global_err"] + 0.001, s


def test_extended_slit_poiseuille_no_slip():
    """No-slip walls for the extended rule (n0 = 20, dt = 0.005; the reflected-mean ghosts over
    5 time units): the fitted parabola's zero lies at the wall within 3 errors + 0.01 a0, and eta
    from the curvature within 3 errors + 4 % of eqs. (33) + (41). 150 time units (30 000 steps)
    of a 12 x 12 x 10 slit: ~18 min on one core (benchmarks/results/wall_slip.md: +0.008 ± 0.012
    over 4 seeds)."""
    from studies.wall_slip import slip_run
    r = slip_run("extended", "mirror", seed=4, cells=(12, 12, 10), time_units=150.0, v_max=0.3)
    b, eb = r["slip_length"], r["slip_length_err"]
    assert eb < 0.03
    assert abs(b) < 3 * eb + 0.01, r
    assert abs(r["eta"] - r["eta_reference"]) < 3 * r["eta_err"] + 0.04 * r["eta_reference"], r


@pytest.mark.parametrize("aspect_ratio", [1.0, 1.75])
def test_swim_speed_against_theory(aspect_ratio):
    """One squirmer (alpha = 1: Lighthill-Blake, v = 2/3 B1 = v0 exactly in Stokes flow) and one
    neutral rod (alpha = 1.75: eq. (15)'s surface average, thesis L4740) in a 24-wide periodic box,
    MPCD-AT, 3000 steps: v/v0 within 3 errors + 5 % of the theory (5 %: the bounce-back resolution
    of an R = 3 surface; the sphere measured 0.90 +- 0.05 and the rod 1.22 +- 0.04 against 1.21,
    benchmarks/results/swim.md). ~3 min each on one core."""
    from engine.validate import validate_swim
    out = validate_swim(rule="at", aspect_ratio=aspect_ratio, cells=24, steps=3000, seed=2)
    assert out["stat_error"] < 0.05
    assert abs(out["measured"] - out["theory"]) < 3 * out["stat_error"] + 0.05 * out["theory"], out
