"""Synthetic trajectories built to be each state are classified as that state."""
import dataclasses

import numpy as np
import pytest

from analysis.states import (DISORDERED, DYNAMIC_CLUSTER, DYNAMIC_SWARMS, JAMMED_CLUSTER, SINGLE_SWARM, STATES,
                             TURBULENT, StateThresholds, bimodality_coefficient, classify_state, count_zero_crossings,
                             significant_values, student_sigmas)
from analysis.summary import RunAnalysis
from analysis.synthetic import synthetic_trajectory

# one xdist worker runs this module (`make test` runs pytest -n 2): its module fixture is set up once
pytestmark = pytest.mark.xdist_group("test_collective_states")


@pytest.fixture(scope="module")
def runs():
    return {state: RunAnalysis().compute(synthetic_trajectory(state)) for state in STATES}


@pytest.mark.parametrize("state", STATES)
def test_synthetic_state_is_recognised(runs, state):
    run = runs[state]
    features = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in run.features.as_dict().items())
    print(f"\n{state}: classified {run.state} (confidence {run.confidence:.2f})\n  {features}\n  {run.decision.reason}")
    assert run.state == state, run.decision.reason


def test_signatures_of_the_papers(runs):
    f = {s: r.features for s, r in runs.items()}
    # jammed ⟨v·ê⟩ ≈ 0.18 v0 < dynamic cluster ≈ 0.4 v0 (thesis L9752, L9759)
    assert f[JAMMED_CLUSTER].swim_speed < 0.3 < f[DYNAMIC_CLUSTER].swim_speed
    # P(φ_loc): narrow and low in the dilute disordered state, broad with swarms
    assert f[DISORDERED].phi_loc_std < f[DYNAMIC_SWARMS].phi_loc_std
    assert f[DISORDERED].phi_loc_mean < 0.2
    # turbulence: maximum of E(k) near 0.2 k_c (thesis L9955)
    assert 0.1 < f[TURBULENT].ek_peak < 0.35
    assert f[TURBULENT].ek_low_slope > 0 > f[TURBULENT].ek_high_slope
    # a single swarm is polar, a jammed cluster is not
    assert f[SINGLE_SWARM].largest_cluster_polar_order > 0.9 > f[JAMMED_CLUSTER].largest_cluster_polar_order


def test_every_measure_unchanged_by_translation_across_the_boundary(runs):
    tr = synthetic_trajectory(DYNAMIC_SWARMS)
    moved = dataclasses.replace(tr, positions=tr.positions + np.array([0.29, -0.83, 0.0]) * tr.box_edges)
    a, b = runs[DYNAMIC_SWARMS], RunAnalysis().compute(moved)
    fa, fb = a.features.as_dict(), b.features.as_dict()
    for key in fa:
        np.testing.assert_allclose(fb[key], fa[key], rtol=1e-6, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(b.velocity_correlation, a.velocity_correlation, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(b.orientational_correlation, a.orientational_correlation, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(b.spectrum.spectrum, a.spectrum.spectrum, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(b.phi_loc.distribution, a.phi_loc.distribution)
    np.testing.assert_allclose(b.series.drop(columns=["step", "time"]), a.series.drop(columns=["step", "time"]),
                               rtol=1e-6, atol=1e-9)


def _features(**changes):
    base = dict(largest_cluster_fraction=1.0, largest_cluster_polar_order=0.1, clustered_fraction=1.0,
                large_cluster_speed=0.1, swim_speed=0.15, polar_order=0.1, nematic_order=0.9,
                phi_loc_mean=0.8, phi_loc_std=0.05, phi_loc_bimodality=0.3, cv_zero_crossings=0, ek_peak=0.07,
                ek_peak_interior=False, ek_low_slope=np.nan, ek_low_r2=np.nan, ek_high_slope=-0.5,
                ek_high_r2=0.1, ce_probe=0.95, ce_decay_time=np.inf)
    base.update(changes)
    from analysis.states import StateFeatures
    return StateFeatures(**base)


def test_decisions_follow_the_named_thresholds():
    t = StateThresholds()
    assert classify_state(_features()).state == JAMMED_CLUSTER
    assert classify_state(_features(swim_speed=0.45)).state == DYNAMIC_CLUSTER
    assert classify_state(_features(ce_probe=0.1)).state == DYNAMIC_CLUSTER
    assert classify_state(_features(swim_speed=0.7, largest_cluster_polar_order=0.9)).state == SINGLE_SWARM
    assert classify_state(_features(swim_speed=0.45), dataclasses.replace(t, jammed_speed_max=0.5)).state \
        == JAMMED_CLUSTER
    turbulent = dict(cv_zero_crossings=2, ek_peak=0.2, ek_peak_interior=True, ek_low_slope=1.2, ek_low_r2=0.9,
                     ek_high_slope=-1.2, ek_high_r2=0.9)
    assert classify_state(_features(**turbulent)).state == TURBULENT
    assert classify_state(_features(**{**turbulent, "cv_zero_crossings": 0})).state == JAMMED_CLUSTER
    assert classify_state(_features(**{**turbulent, "ek_peak": 0.9})).state == JAMMED_CLUSTER
    small = dict(largest_cluster_fraction=0.2, clustered_fraction=0.5, large_cluster_speed=0.8, phi_loc_std=0.3)
    assert classify_state(_features(**small)).state == DYNAMIC_SWARMS
    assert classify_state(_features(**{**small, "large_cluster_speed": 0.2})).state == DISORDERED
    assert classify_state(_features(**{**small, "phi_loc_std": 0.05})).state == DISORDERED
    d = classify_state(_features(**small))
    assert "0.30" in d.reason and d.features.phi_loc_std == 0.3


def test_zero_crossing_significance_is_calibrated_for_block_errors():
    """A pure-noise C̃_v bin whose error is the standard error of 5 time blocks counts as
    significant in 4.55 % of cases, the two-sided confidence of 2 Gaussian sigmas, with the
    Student-t threshold (the mean over its standard error is exactly t-distributed with 4
    degrees of freedom); 2 block errors would let 12 % through."""
    from scipy.stats import norm
    rng = np.random.default_rng(3)
    n = 40000
    blocks = rng.normal(0.0, 1.0, (5, n))
    c, se = blocks.mean(0), blocks.std(0, ddof=1) / np.sqrt(5)
    expected = 2 * norm.sf(2.0)
    frac = significant_values(c, 0.0, se, student_sigmas(2.0, np.full(n, 4))).mean()
    assert abs(frac - expected) < 4 * np.sqrt(expected * (1 - expected) / n)
    assert significant_values(c, 0.0, se, 2.0).mean() > 0.10
    assert float(student_sigmas(2.0, 4)) == pytest.approx(2.869, abs=1e-3)
    assert float(student_sigmas(2.0, np.inf)) == 2.0


def test_zero_crossings_and_bimodality():
    c = np.array([1.0, 0.5, 0.001, -0.002, 0.003, -0.2, -0.1, np.nan, 0.05])
    assert count_zero_crossings(c, 0.01) == 2
    assert count_zero_crossings(c, 0.01, error=np.full(c.size, 0.04)) == 1
    rng = np.random.default_rng(0)
    assert bimodality_coefficient(np.r_[rng.normal(0.2, 0.03, 500), rng.normal(0.9, 0.03, 500)]) > 5 / 9
    assert bimodality_coefficient(rng.normal(0.5, 0.05, 1000)) < 5 / 9
