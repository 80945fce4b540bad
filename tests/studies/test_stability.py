"""Stability suite (studies.stability), small versions: stiff WCA against MD substeps, dense
lattice start, half-passive rods, the longest rod, dt edges, tiny n0, float32 vs float64,
fast swimmers, and every failure mode provoked and caught. Physics asserted, no timings."""
import math

import pytest
import torch

from studies import stability as S
from engine import theory

# one xdist worker runs this module (`make test` runs pytest -n 2): its module fixture is set up once
pytestmark = pytest.mark.xdist_group("test_stability")


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Small scenes: one intra-op thread (tests/conftest.py sets two, which only spin on a
    shared 2-core machine); restored afterwards."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_wca_energy_error_falls_with_substeps():
    """Symplectic MD: the collision's energy error falls about as K^-2; a stiff wall with one
    substep is unstable, ten substeps conserve energy to < 1e-3."""
    rows = S.wca_substeps(epsilons=(1e4,), substeps=(1, 3, 10))
    drift = [r["energy_drift_max"] for r in rows]
    assert drift[0] > drift[1] > drift[2]
    assert drift[0] / drift[2] > 30                  # ~ (10/1)^2 = 100 for a second-order scheme
    assert rows[0]["outcome"] == "unstable" and rows[2]["outcome"] == "stable"
    assert rows[2]["energy_drift_max"] < 1e-3
    assert all(r["collision_over"] for r in rows)    # the rods separated again
    assert all(0 < r["overlap_over_2R"] < S.OVERLAP_BOUND for r in rows)


def test_stiffer_wca_needs_more_substeps_and_overlaps_less():
    soft, stiff = S.wca_substeps(epsilons=(1e2, 1e5), substeps=(3,))
    assert soft["outcome"] == "stable" and stiff["outcome"] == "unstable"
    assert stiff["energy_drift_max"] > 10 * soft["energy_drift_max"]
    assert stiff["overlap_over_2R"] < soft["overlap_over_2R"]
    assert stiff["engine_min_substeps"] > soft["engine_min_substeps"]


def test_dense_lattice_start_runs_without_overlap_beyond_the_bound():
    """phi = 0.77, alpha = 4.75 lattice in a slit, health checked every step."""
    (r,) = S.dense_start(steps=20)            # 58 x 36 x 9 cells, n0 = 10, 10 rods
    assert r["outcome"] == "stable", r["detail"]
    assert r["n_rods"] == 10 and r["phi"] > 0.75
    assert r["steps_done"] == 20
    assert r["min_distance_over_2R"] > 1.0 - S.OVERLAP_BOUND


@pytest.mark.parametrize("chi", [-1.0, 1.0])
def test_half_passive_rods_swim_forward_and_conserve_momentum(chi):
    (r,) = S.half_passive(chis=(chi,), steps=60, cells=(32, 16, 16))
    assert r["outcome"] == "stable", r["detail"]
    assert r["v_over_v0"] > 0.3
    assert r["momentum_drift"] < 1e-4


def test_tiny_n0_stays_finite_and_conserves_momentum():
    """Cells with 0 or 1 particles (Poisson at n0 = 0.5, 1) under AT+a, extended and AT: finite,
    momentum to round-off, the Poisson occupancy, and kT within 0.1. That bound is a stability
    check, not a temperature measurement: 256-512 particles over 90 sampled steps scatter by
    0.02 from seed to seed (seeds 3-5 of all three rules: 0.965-1.042; the block error of one run,
    0.002-0.025, understates it), so 0.1 is 5 seed errors. The temperature itself is measured in
    tests/fluid/test_fluid_physics.py and the long tier."""
    rows = S.small_n0(n0s=(0.5, 1.0), rules=("at_a", "extended", "at"), cells=8, steps=120)
    for r in rows:
        assert r["finite"], r
        assert r["momentum_drift"] < 1e-12, r             # float64: round-off
        assert abs(r["empty_cell_fraction"] - math.exp(-r["n0"])) < 0.05
        assert r["single_cell_fraction"] > 0.25
        assert abs(r["kT"] - 1.0) < 0.1
        assert r["outcome"] == "stable", r["detail"]


def test_float64_momentum_drift_is_round_off_float32_is_bounded():
    rows = {(r["rule"], r["dtype"]): r for r in S.precision(rules=("srd", "at"), steps=300, samples=20)}
    for rule in ("srd", "at"):
        f32, f64 = rows[(rule, "float32")], rows[(rule, "float64")]
        assert f64["momentum_drift_max"] < 1e-12
        assert f64["momentum_drift_max"] < f32["momentum_drift_max"] < 1e-4
        assert f32["outcome"] == f64["outcome"] == "stable"
    # SRD conserves energy: the temperature drift is pure round-off
    assert abs(rows[("srd", "float64")]["kT_drift"]) < 1e-10
    assert abs(rows[("srd", "float32")]["kT_drift"]) < 1e-4


def test_fast_swimmers_report_mach_reynolds_and_warn_above_limits():
    slow, fast = S.fast_swimmers(B1s=(0.1, 0.5), steps=40, cells=(32, 16, 16))
    assert slow["outcome"] == "stable" and not slow["warnings"]
    assert slow["mach_estimate"] < theory.MACH_LIMIT
    assert fast["outcome"] == "warned" and "fast swimmers: Ma" in fast["detail"]
    assert fast["mach_estimate"] > theory.MACH_LIMIT
    assert fast["mach_measured"] > 2 * slow["mach_measured"]


def test_largest_aspect_ratio_runs_and_beyond_is_rejected():
    (r,) = S.largest_aspect_ratio(steps=40, cells=(36, 16, 16))
    assert r["alpha"] == pytest.approx(4.825)
    assert r["outcome"] == "stable", r["detail"]
    assert r["beyond_max"].startswith("rejected: rods.aspect_ratio")


def test_dt_edges_large_dt_is_gas_like_but_stable():
    """MPCD-AT at dt = 1: mean free path one cell, Schmidt number ~1 (no longer a liquid); the
    run itself stays finite and conserves momentum."""
    (big,) = S.dt_edges(dts={"at": (1.0,)}, max_steps=30, time_units=1.0)
    (ref,) = S.dt_edges(dts={"at": (0.1,)}, max_steps=30, time_units=1.0)
    assert big["outcome"] == "stable", big["detail"]
    assert big["schmidt"] < 1.5 < 10 < ref["schmidt"]
    assert big["mean_free_path"] == 1.0


def test_every_failure_mode_is_caught_with_step_and_cause(tmp_path):
    """NaN fluid, temperature run-away, rods overlapping, fluid inside a rod, NaN rod state, and
    `mpcd run` writing its failing state (failed_state.pt, no checkpoint of it) and a failed run.json."""
    rows = S.failure_detection(tmp_path)
    assert len(rows) == 6
    for r in rows:
        assert r["outcome"] == "caught", (r["provoked"], r["detail"])
        assert r["detail"].startswith("step ")
    ck = rows[-1]
    assert ck["exit_code"] == 1 and ck["status"] == "failed" and ck["checkpoint_step"] > 0
    assert (tmp_path / "run" / "failed_state.pt").exists()
    assert not (tmp_path / "run" / "checkpoint.pt").exists()       # checkpoint_every = 0: no good state


def test_judge_marks_a_broken_run():
    """The suite's verdicts can fail: NaN, momentum loss and a SimulationError are not 'stable'."""
    base = {"error": None, "finite": True, "momentum_drift": 0.0, "warnings": [], "v_over_v0": 1.0,
            "v_over_v0_err": 0.1}
    assert S._judge_single("x", dict(base))["outcome"] == "stable"
    assert S._judge_single("x", dict(base, finite=False))["outcome"] == "unstable"
    assert S._judge_single("x", dict(base, momentum_drift=1e-2))["outcome"] == "unstable"
    assert S._judge_single("x", dict(base, error="step 3: boom"))["outcome"] == "failed"
    assert S._judge_single("x", dict(base, v_over_v0=-0.2), require_forward=True)["outcome"] == "unstable"
