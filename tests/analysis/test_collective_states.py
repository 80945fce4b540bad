"""Known answers: trajectories whose motion is built to carry the thesis' signature of each label
(analysis.synthetic) come out as that label, their near-boundary twins as the neighbouring label;
each rule follows its named threshold."""
import dataclasses

import numpy as np
import pytest

from analysis.states import (CIRCLING, DISORDERED, DRIFTING, DYNAMIC_CLUSTER, DYNAMIC_SWARMS, JAMMED_CLUSTER,
                             ROTATING, SINGLE_SWARM, STATIC, SWARMING, TRANSLATING, TURBULENT, UNDECIDED, Reference,
                             StateFeatures, StateThresholds, bimodal_dip, bimodality_coefficient, classify_state,
                             count_zero_crossings, significant_values, student_sigmas, zero_crossing_positions)
from analysis.summary import RunAnalysis
from analysis.synthetic import reference, synthetic_trajectory

# one xdist worker runs this module (`make test` runs pytest -n 2): its module fixture is set up once
pytestmark = pytest.mark.xdist_group("test_collective_states")

#: construction -> (label, detail); the twins sit across one boundary of the decision
EXPECTED = {
    "disordered": (DISORDERED, ""),
    "dynamic swarms": (DYNAMIC_SWARMS, ""),
    "single swarm": (SINGLE_SWARM, TRANSLATING),
    "rotating swarm": (SINGLE_SWARM, ROTATING),
    "jammed cluster": (JAMMED_CLUSTER, STATIC),
    "drifting jam": (JAMMED_CLUSTER, DRIFTING),
    "turbulent": (TURBULENT, ""),
    "dynamic cluster": (DYNAMIC_CLUSTER, ""),
    "swarming": (SWARMING, ""),
    "dense disordered": (DISORDERED, ""),        # twin of the jam (mobile) and of "dense correlated"
    "dense correlated": (DYNAMIC_CLUSTER, ""),   # twin of dense disorder (correlated velocities)
}


@pytest.fixture(scope="module")
def ref():
    return reference()


@pytest.fixture(scope="module")
def runs(ref):
    return {name: RunAnalysis(reference=ref).compute(synthetic_trajectory(name)) for name in EXPECTED}


@pytest.mark.parametrize("name", EXPECTED)
def test_synthetic_state_is_recognised(runs, name):
    run = runs[name]
    features = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in run.features.as_dict().items())
    print(f"\n{name}: classified {run.decision.label} (confidence {run.confidence:.2f})\n  {features}\n  "
          f"{run.decision.reason}")
    assert (run.state, run.decision.detail) == EXPECTED[name], run.decision.reason


def test_near_boundary_twins_differ_in_the_measure_their_rule_reads(runs):
    f = {name: r.features for name, r in runs.items()}
    t = StateThresholds()
    # mobility: the jam's orientations persist (ratio inf), dense disorder's decorrelate like free rods'
    assert f["jammed cluster"].ce_decay_ratio >= t.jammed_ce_ratio_min > f["dense disordered"].ce_decay_ratio
    assert 0.5 < f["dense disordered"].ce_decay_ratio < 2.0
    # both slow: ⟨v·ê⟩ alone would call dense disorder jammed (the classifier of round 2)
    assert f["dense disordered"].speed_ratio < t.jammed_speed_ratio_max
    # collective motion: the same packing, lanes reversing together or rods alone
    assert f["dense correlated"].cv_beyond_ls >= t.collective_cv_min > f["dense disordered"].cv_beyond_ls
    # a single swarm keeps its neighbours, a dynamic cluster's rows slide past each other
    assert f["single swarm"].cluster_turnover <= t.single_swarm_turnover_max < f["dynamic cluster"].cluster_turnover
    assert f["rotating swarm"].cluster_turnover <= t.single_swarm_turnover_max
    # a cluster spanning the box keeps its members whatever it does: membership cannot tell these apart
    assert f["dynamic cluster"].membership_turnover < 0.01 and f["jammed cluster"].membership_turnover < 0.01
    # translation and rotation of the swarm, the drift of the jam
    assert f["single swarm"].cluster_drift_speed == pytest.approx(0.8, abs=0.05)
    assert f["rotating swarm"].cluster_rotation_speed == pytest.approx(0.5, abs=0.05)
    assert f["rotating swarm"].cluster_drift_speed < 0.1
    assert f["drifting jam"].cluster_drift_speed == pytest.approx(0.12, abs=0.01)
    assert f["jammed cluster"].cluster_drift_speed < 0.01
    # P(φ_loc): bimodal with a compact dense peak for swarms, loose groups for the pullers' swarming
    assert f["dynamic swarms"].phi_loc_dip >= t.bimodal_dip_min
    assert f["dynamic swarms"].phi_loc_dense_peak >= t.compact_phi_min > f["swarming"].phi_loc_dense_peak
    # rotating swarm: opposite sides anti-parallel, no polar order (thesis L8580-L8585)
    assert runs["rotating swarm"].features.largest_cluster_polar_order < 0.1


def test_signatures_of_the_papers(runs):
    f = {s: r.features for s, r in runs.items()}
    # jammed ⟨v·ê⟩ ≈ 0.18 v0 < dynamic cluster ≈ 0.4 v0 (thesis L9752, L9759)
    assert f[JAMMED_CLUSTER].swim_speed < 0.3 < f[DYNAMIC_CLUSTER].swim_speed
    assert f[DISORDERED].phi_loc_mean < 0.2
    # turbulence: maximum of E(k) near 0.2 k_c (thesis L9955), C̃_v +, −, + (L9887-L9893)
    assert 0.1 < f[TURBULENT].ek_peak < 0.35
    assert f[TURBULENT].ek_low_slope > 0 > f[TURBULENT].ek_high_slope
    assert f[TURBULENT].cv_second_zero >= 2 * f[TURBULENT].cv_first_zero
    # pullers' swarming: C̃_v positive beyond l_S and never negative (L10103-L10113)
    assert f[SWARMING].cv_zero_crossings == 0 and f[SWARMING].cv_beyond_ls > 0.05
    assert f[SINGLE_SWARM].largest_cluster_polar_order > 0.9 > f[JAMMED_CLUSTER].largest_cluster_polar_order


def test_turbulence_with_the_papers_exponents_is_undecided_not_guessed(ref):
    """E(k) ∝ k^1.9 | k^−1.2 (the papers' α = 1.75): two cascades, but C̃_v's return to
    positive values (|C̃_v| ≈ 0.005) is not resolved by 20 snapshots."""
    run = RunAnalysis(reference=ref).compute(synthetic_trajectory("turbulent", low=1.9, high=-1.2))
    assert run.state == UNDECIDED
    assert "return to positive" in run.decision.undecided_reason
    assert run.features.ek_peak_interior and run.features.cv_zero_crossings == 1


def test_big_cluster_without_a_reference_is_undecided():
    run = RunAnalysis().compute(synthetic_trajectory("jammed cluster", n_frames=10))
    assert run.state == UNDECIDED and "reference" in run.decision.undecided_reason
    assert np.isnan(run.features.ce_decay_ratio) and np.isnan(run.confidence)


def test_every_measure_unchanged_by_translation_across_the_boundary(runs, ref):
    tr = synthetic_trajectory(DYNAMIC_SWARMS)
    moved = dataclasses.replace(tr, positions=tr.positions + np.array([0.29, -0.83, 0.0]) * tr.box_edges)
    a, b = runs[DYNAMIC_SWARMS], RunAnalysis(reference=ref).compute(moved)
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
    """A jammed cluster's features, against a reference whose decay time and speed are 1."""
    base = dict(largest_cluster_fraction=1.0, largest_cluster_polar_order=0.1, clustered_fraction=1.0,
                large_cluster_speed=0.1, swim_speed=0.15, polar_order=0.1, nematic_order=0.9,
                phi_loc_mean=0.8, phi_loc_std=0.05, phi_loc_bimodality=0.3, cv_zero_crossings=0, ek_peak=0.07,
                ek_peak_interior=False, ek_low_slope=np.nan, ek_low_r2=np.nan, ek_high_slope=-0.5,
                ek_high_r2=0.1, ce_probe=0.95, ce_decay_time=np.inf, phi_loc_dip=0.0, phi_loc_dense_peak=0.85,
                cv_beyond_ls=0.01, cluster_drift_speed=0.0, cluster_rotation_speed=0.0, cluster_turnover=0.0)
    base.update(changes)
    return StateFeatures(**base)


def test_decisions_follow_the_named_thresholds():
    t = StateThresholds()
    ref = Reference(ce_decay_time=1.0, swim_speed=1.0)

    def label(t=t, **changes):
        d = classify_state(_features(**changes), t, ref)
        return (d.state, d.detail)
    assert label() == (JAMMED_CLUSTER, STATIC)
    assert label(cluster_drift_speed=0.06) == (JAMMED_CLUSTER, DRIFTING)
    assert label(cluster_drift_speed=0.06, t=dataclasses.replace(t, drift_speed_min=0.1)) == (JAMMED_CLUSTER, STATIC)
    # mobile by orientation (decay ratio 1.5 < 2) or by speed (0.35 >= 0.3): then the range of C̃_v decides
    assert label(ce_decay_time=1.5) == (DISORDERED, "")
    assert label(swim_speed=0.35) == (DISORDERED, "")
    assert label(ce_decay_time=1.5, t=dataclasses.replace(t, jammed_ce_ratio_min=1.4))[0] == JAMMED_CLUSTER
    mobile = dict(ce_decay_time=1.5, swim_speed=0.6, cv_beyond_ls=0.2)
    assert label(**mobile) == (DYNAMIC_CLUSTER, "")                                 # stable, not moving
    assert label(**mobile, cluster_drift_speed=0.3) == (SINGLE_SWARM, TRANSLATING)
    assert label(**mobile, cluster_rotation_speed=0.3) == (SINGLE_SWARM, ROTATING)
    assert label(**mobile, cluster_drift_speed=0.3, cluster_rotation_speed=0.3) == (SINGLE_SWARM, CIRCLING)
    assert label(**mobile, cluster_drift_speed=0.3, cluster_turnover=0.2) == (DYNAMIC_CLUSTER, "")
    assert label(**mobile, cluster_drift_speed=0.3, cluster_turnover=np.nan)[0] == UNDECIDED
    turbulent = dict(cv_zero_crossings=2, cv_first_zero=1.0, cv_second_zero=2.5, ek_peak=0.2, ek_peak_interior=True,
                     ek_low_slope=1.2, ek_low_r2=0.9, ek_high_slope=-1.2, ek_high_r2=0.9, box_lengths=15.0)
    assert label(**turbulent) == (TURBULENT, "")
    assert label(**{**turbulent, "cv_second_zero": 1.8})[0] == UNDECIDED           # return too close
    assert label(**{**turbulent, "cv_zero_crossings": 1, "cv_second_zero": np.nan})[0] == UNDECIDED
    assert label(**{**turbulent, "cv_zero_crossings": 0}) == (JAMMED_CLUSTER, STATIC)
    assert label(**{**turbulent, "ek_peak": 0.9}) == (JAMMED_CLUSTER, STATIC)     # a negative lobe, one cascade
    assert label(**{**turbulent, "box_lengths": 6.0})[0] == UNDECIDED
    small = dict(largest_cluster_fraction=0.2, clustered_fraction=0.5, large_cluster_speed=0.8, cv_beyond_ls=0.1,
                 phi_loc_dip=0.5, phi_loc_dense_peak=0.9)
    assert label(**small) == (DYNAMIC_SWARMS, "")
    assert label(**{**small, "phi_loc_dip": 0.05}) == (SWARMING, "")
    assert label(**{**small, "phi_loc_dense_peak": 0.6}) == (SWARMING, "")
    assert label(**{**small, "phi_loc_dense_peak": 0.6, "cv_zero_crossings": 1, "cv_first_zero": 2.0})[0] == UNDECIDED
    assert label(**{**small, "large_cluster_speed": 0.2})[0] == UNDECIDED          # the transition
    assert label(**{**small, "cv_beyond_ls": 0.01}) == (DISORDERED, "")
    d = classify_state(_features(**small), t, ref)
    assert "0.50" in d.reason and d.features.phi_loc_dip == 0.5
    assert classify_state(_features()).state == UNDECIDED                          # no reference


def test_cluster_motion_of_prescribed_motions():
    """Rigid rotation, drift and a known exchange of members give Ω R_g, |V| and the turnover."""
    from analysis.cluster_motion import LargestClusterMotion
    rng = np.random.default_rng(0)
    n, T, L = 50, 6, 200.0
    base = rng.uniform(-20, 20, (n, 2))
    base -= base.mean(axis=0)
    omega, v = 0.01, np.array([0.3, -0.4])
    times = np.arange(T) * 2.0
    pos = np.zeros((T, n, 3))
    for k, t in enumerate(times):
        c, s = np.cos(omega * t), np.sin(omega * t)
        pos[k, :, :2] = base @ np.array([[c, s], [-s, c]]) + v * t + [L / 2 - 3, 7]    # across the boundary
    pos[..., :2] %= L
    labels = np.zeros((T, n), dtype=int)
    labels[3:, :10] = 1                                   # ten rods leave after the third snapshot
    m = LargestClusterMotion(time_unit=4.0, neighbour_radius=1e-3).compute([L, L], times, pos, labels)
    rg = np.sqrt((base ** 2).sum(1).mean())
    np.testing.assert_allclose(m.drift_speeds[:2], 0.5, rtol=1e-3)
    np.testing.assert_allclose(m.rotation_speeds[:2], omega * rg, rtol=0.02)
    # lag of 2 snapshots = 4 time units = one time unit: 10 of 50 leave between t = 1 and 3, 2 and 4
    np.testing.assert_allclose(m.membership_turnover, [0.0, 0.2, 0.2, 0.0])


def test_bimodal_dip_and_zero_crossing_positions():
    rng = np.random.default_rng(1)
    dip, peak = bimodal_dip(np.r_[rng.normal(0.25, 0.05, 4000), rng.normal(0.9, 0.03, 4000)])
    assert dip > 0.9 and peak == pytest.approx(0.9, abs=0.03)
    dip, peak = bimodal_dip(rng.normal(0.5, 0.08, 8000))
    assert dip == 0.0 and peak == pytest.approx(0.5, abs=0.04)
    dip, _ = bimodal_dip(np.r_[rng.normal(0.3, 0.16, 4000), rng.normal(0.6, 0.16, 4000)])   # 2σ apart: one peak
    assert dip < 0.1
    c = np.array([1.0, 0.5, 0.2, -0.1, -0.2, -0.05, 0.06, 0.1])
    assert zero_crossing_positions(c, np.arange(8) * 0.5, 0.01) == [1.25, 2.75]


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


def test_displacement_velocities_see_through_thermal_noise(ref):
    """Light rods at reduced scale have a thermal velocity of ~2 v0 rms: added to the stored
    velocities of a single swarm, it buries C̃_v for the instantaneous estimator, while the
    displacements between snapshots (the default) keep the swarm's correlation."""
    tr = synthetic_trajectory("single swarm")
    rng = np.random.default_rng(5)
    noisy = dataclasses.replace(tr, velocities=tr.velocities + rng.normal(0, 2 * tr.v0, tr.velocities.shape) * [1, 1, 0])
    clean = RunAnalysis(reference=ref).compute(tr).features.cv_beyond_ls
    shown = RunAnalysis(reference=ref).compute(noisy).features.cv_beyond_ls
    buried = RunAnalysis(reference=ref, velocities="instantaneous").compute(noisy).features.cv_beyond_ls
    assert shown == pytest.approx(clean, rel=1e-9)
    assert buried < 0.2 * clean and clean > 0.3
