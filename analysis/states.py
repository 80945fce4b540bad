"""Classification of a run into the six collective states of the papers.

States (paper II L8369-L8400 for neutral rods; paper 4 L9646-L9770 for pushers):
disordered, dynamic swarms, single swarm, jammed cluster, turbulent, dynamic cluster.

Decision (each comparison uses a named threshold of :class:`StateThresholds`):

1. **turbulent** — C̃_v is not purely positive (>= ``turbulent_min_zero_crossings``
   significant zero crossings; anti-correlation is "distinctive for pushers", thesis
   L9884-L9886) *and* E(k) has an interior maximum near 0.2 k_c between two power laws
   (rising at small k, falling at large k; thesis L9940-L9970). The spectrum is the
   papers' main criterion against the dynamic cluster and the disordered state (thesis
   L9738-L9742, L9981-L9984), so it is tested first.
2. **one big cluster** (largest cluster >= ``single_cluster_fraction`` of the rods):
   - **jammed cluster** if rods barely swim, ⟨v·ê⟩/v0 < ``jammed_speed_max``
     (jammed ≈ 0.18 v0, thesis L9752), and the arrangement is static,
     C_e at the probe lag >= ``jammed_ce_min`` (thesis L10180-L10190);
   - **single swarm** if the cluster is polar, polar order >= ``single_swarm_polar_min``
     (swarms are clusters with polar order moving collectively, paper II L8385);
   - otherwise **dynamic cluster** (deforming, rods join and leave, ⟨v·ê⟩ ≈ 0.4 v0,
     C_e decays, thesis L9732-L9760).
3. **dynamic swarms** if P(φ_loc) is broad (std >= ``swarm_phi_loc_std_min``, bimodal in
   the papers, L8466), a fraction >= ``swarm_clustered_fraction_min`` of the rods sits in
   clusters of >= ``swarm_min_size`` rods, and those clusters move
   (|v_c|/v0 >= ``swarm_speed_min``; collision groups are slow, L8458-L8463).
4. otherwise **disordered** (narrow P(φ_loc), small slow clusters; L8450-L8455).

**undecided** replaces a label the data cannot support, with the reason: fewer rods than
``min_rods`` or snapshots than ``min_snapshots``; a sign-changing C̃_v in a box too small for
E(k) to show a maximum near 0.2 k_c (L/l_S < ``spectrum_min_box_lengths``), so turbulence can
be neither confirmed nor excluded; a slow big cluster in a run shorter than the C_e probe lag,
so jammed cannot be told from a slowly rearranging cluster. Nothing is clamped: C_e beyond the
run is NaN, not the last lag.

**Confidence** (:func:`decision_confidence`): every comparison on the decision path is
recorded with its feature; with the feature's standard error over time blocks σ, the
comparison holds with probability Φ(|value − threshold| / σ); the confidence is the smallest of
these. It needs no block to be classified on its own, so states whose measures need long
blocks (E(k), C_e) are not rated down for that.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.stats import kurtosis, norm, skew, t as student_t

DISORDERED = "disordered"
DYNAMIC_SWARMS = "dynamic swarms"
SINGLE_SWARM = "single swarm"
JAMMED_CLUSTER = "jammed cluster"
TURBULENT = "turbulent"
DYNAMIC_CLUSTER = "dynamic cluster"
STATES = (DISORDERED, DYNAMIC_SWARMS, SINGLE_SWARM, JAMMED_CLUSTER, TURBULENT, DYNAMIC_CLUSTER)
UNDECIDED = "undecided"
OUTCOMES = STATES + (UNDECIDED,)


@dataclass(frozen=True)
class StateThresholds:
    """Every threshold of the classification, with its meaning and origin.

    Attributes:
        cv_significance: |C̃_v| below this is noise; a zero crossing is a sign change
            between two bins that both exceed it and ``cv_error_sigmas`` times their
            block standard error.
        cv_error_sigmas: significance of a C̃_v bin in units of its block error, as the
            Gaussian equivalent: with an error from n time blocks the threshold is the
            Student-t quantile (n − 1 degrees of freedom) of the same confidence, 2.87 block
            errors for 5 blocks (2 Gaussian sigmas let 12 % of pure-noise bins through).
        cv_crossing_bin_lengths: zero crossings are counted on C̃_v re-binned to bins of
            this many rod lengths (lobes are several l_S wide; wide bins beat the noise).
        turbulent_min_zero_crossings: significant sign changes of C̃_v. The default 1 asks
            for the negative lobe; the papers' turbulent curves also return to positive
            values beyond twice the first crossing (thesis L9900-L9906), a lobe of
            |C̃_v| ~ 0.01 that needs ~10^3 snapshots to resolve: set 2 to demand it.
        turbulent_peak_min, turbulent_peak_max: the maximum of E(k) in units of k_c
            (turbulent maxima "roughly at 0.2 k_c", thesis L9955).
        turbulent_low_slope_min: the small-k power law must rise at least as k^this
            (papers: k^1 … k^1.9, thesis L9968-L9978).
        turbulent_high_slope_max: the large-k power law must fall at least as k^this
            (papers: k^−1.1 … k^−1.3, thesis L9966-L9970).
        power_law_r2_min: both log-log fits must reach this R² (spectra of finite runs are
            noisy: 10–16 snapshots of 650 rods with a prescribed two-power-law spectrum
            give R² 0.6–0.9).
        single_cluster_fraction: the largest cluster holds at least this fraction of the
            rods (single swarm "almost reaches the total number of rods", L8499).
        jammed_speed_max: ⟨v·ê⟩/v0 below this is jammed (0.18 jammed, 0.4 dynamic
            cluster, thesis L9752, L9759).
        jammed_ce_min: C_e at the probe lag at least this for a static arrangement.
        ce_probe_lengths: the probe lag is the time to swim this many rod lengths at v0
            (dynamic clusters decorrelate after 3–5 l_S, thesis L9918-L9924).
        single_swarm_polar_min: polar order of the largest cluster for a single swarm.
        swarm_min_size: clusters of at least this many rods count as swarms (the papers
            use N_c > 50 in 10^3-rod systems to drop collision groups, L8492).
        swarm_clustered_fraction_min: fraction of rods in such clusters.
        swarm_speed_min: mean |v_c|/v0 of those clusters (swarms move, collision
            groups are slow, L8458-L8463).
        swarm_phi_loc_std_min: standard deviation of φ_loc of a broad P(φ_loc).
        min_rods: fewer rods give no cluster or φ_loc statistics (undecided).
        min_snapshots: fewer analysed snapshots give no time average (undecided).
        spectrum_min_box_lengths: E(k) can show an interior maximum at 0.2 k_c with a fit window
            below it only for L/l_S >= this: k starts at 2π/L and the maximum needs
            k_peak / peak_ratio >= min_window · k_min, i.e. L >= 1.5 · 1.3 l_S / 0.2 ≈ 10 l_S.
    """

    cv_significance: float = 0.005
    cv_error_sigmas: float = 2.0
    cv_crossing_bin_lengths: float = 0.5
    turbulent_min_zero_crossings: int = 1
    turbulent_peak_min: float = 0.05
    turbulent_peak_max: float = 0.6
    turbulent_low_slope_min: float = 0.5
    turbulent_high_slope_max: float = -0.5
    power_law_r2_min: float = 0.6
    single_cluster_fraction: float = 0.6
    jammed_speed_max: float = 0.3
    jammed_ce_min: float = 0.5
    ce_probe_lengths: float = 5.0
    single_swarm_polar_min: float = 0.6
    swarm_min_size: int = 10
    swarm_clustered_fraction_min: float = 0.2
    swarm_speed_min: float = 0.4
    swarm_phi_loc_std_min: float = 0.12
    min_rods: int = 10
    min_snapshots: int = 10
    spectrum_min_box_lengths: float = 10.0


@dataclass
class StateFeatures:
    """The measures the classification reads (all kept in the output).

    Speeds are in units of v0, wave numbers in k_c, times in l_S / v0.
    """

    largest_cluster_fraction: float
    largest_cluster_polar_order: float
    clustered_fraction: float
    large_cluster_speed: float
    swim_speed: float
    polar_order: float
    nematic_order: float
    phi_loc_mean: float
    phi_loc_std: float
    phi_loc_bimodality: float
    cv_zero_crossings: int
    ek_peak: float
    ek_peak_interior: bool
    ek_low_slope: float
    ek_low_r2: float
    ek_high_slope: float
    ek_high_r2: float
    ce_probe: float
    ce_decay_time: float
    n_rods: int = 0
    n_snapshots: int = 0
    span: float = float("nan")           # analysed time in l_S / v0
    box_lengths: float = float("nan")    # min(Lx, Ly) / l_S

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Comparison:
    """One threshold comparison on the decision path: ``feature`` ``op`` ``threshold``
    (op ">=" or "<"), whether it held, and the value."""

    feature: str
    value: float
    op: str
    threshold: float
    holds: bool


@dataclass
class StateDecision:
    """The state (or ``undecided``), the comparisons that led to it, and the features.
    ``undecided_reason`` says what the data lack when the state is undecided."""

    state: str
    reasons: list = field(default_factory=list)
    features: StateFeatures | None = None
    comparisons: list = field(default_factory=list)
    undecided_reason: str = ""

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons)


def decision_confidence(decision: StateDecision, errors: dict) -> float:
    """min over the decision's comparisons of Φ(|value − threshold| / σ), σ = errors[feature]
    (standard error over time blocks). A comparison whose σ is unknown (NaN) or zero counts as
    certain when it is not exactly at the threshold. NaN for undecided outcomes and when no
    comparison has an error."""
    if decision.state == UNDECIDED:
        return float("nan")
    probs = []
    for c in decision.comparisons:
        sigma = errors.get(c.feature, float("nan"))
        margin = abs(c.value - c.threshold)
        if not np.isfinite(sigma):
            continue
        probs.append(1.0 if sigma == 0 and margin > 0 else float(norm.cdf(margin / sigma)) if sigma > 0 else 0.5)
    return float(min(probs)) if probs else float("nan")


def student_sigmas(n_sigma: float, dof):
    """The threshold in units of a standard error estimated with ``dof`` degrees of freedom
    (time blocks − 1) that has the confidence of ``n_sigma`` Gaussian sigmas (two-sided): the
    Student-t quantile; ``n_sigma`` itself where dof is infinite or NaN (a known error)."""
    dof = np.asarray(dof, dtype=np.float64)
    known = ~(np.isfinite(dof) & (dof > 0))
    return np.where(known, n_sigma, student_t.ppf(norm.cdf(n_sigma), np.where(known, 1.0, dof)))


def significant_values(c, significance: float, error=None, n_sigma=2.0):
    """Mask of the values of ``c`` that count: finite, |c| > significance and, when an ``error``
    per value is given, |c| > n_sigma × error (n_sigma: a number or one per value)."""
    c = np.asarray(c, dtype=np.float64)
    keep = np.isfinite(c) & (np.abs(c) > significance)
    if error is not None:
        error = np.asarray(error, dtype=np.float64)
        keep &= ~(np.abs(c) <= np.asarray(n_sigma) * np.where(np.isfinite(error), error, np.inf))
    return keep


def count_zero_crossings(c, significance: float, error=None, n_sigma=2.0) -> int:
    """Sign changes of ``c`` between values that are significant (`significant_values`; NaN
    ignored)."""
    c = np.asarray(c, dtype=np.float64)
    signs = np.sign(c[significant_values(c, significance, error, n_sigma)])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def bimodality_coefficient(x) -> float:
    """Sarle's bimodality coefficient b = (g² + 1) / (κ + 3(n−1)²/((n−2)(n−3))); b > 5/9 hints
    at a bimodal distribution (g skewness, κ excess kurtosis, bias-corrected)."""
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if n < 4 or np.ptp(x) == 0:
        return float("nan")
    g = skew(x, bias=False)
    k = kurtosis(x, bias=False)
    return float((g * g + 1) / (k + 3 * (n - 1) ** 2 / ((n - 2) * (n - 3))))


class _Path:
    """Records the comparisons of one classification."""

    def __init__(self, f: StateFeatures):
        self.f, self.comparisons, self.reasons = f, [], []

    def ge(self, name: str, threshold: float) -> bool:
        value = float(getattr(self.f, name))
        holds = bool(value >= threshold)
        self.comparisons.append(Comparison(name, value, ">=", float(threshold), holds))
        return holds

    def lt(self, name: str, threshold: float) -> bool:
        value = float(getattr(self.f, name))
        holds = bool(value < threshold)
        self.comparisons.append(Comparison(name, value, "<", float(threshold), holds))
        return holds

    def done(self, state, undecided=""):
        if undecided:
            self.reasons.append(undecided)
        return StateDecision(state, self.reasons, self.f, self.comparisons, undecided)


def classify_state(f: StateFeatures, t: StateThresholds = StateThresholds()) -> StateDecision:
    """Apply the decision of the module docstring to the features."""
    p = _Path(f)
    reasons = p.reasons
    if f.n_rods and f.n_rods < t.min_rods:
        return p.done(UNDECIDED, f"only {f.n_rods} rods (< {t.min_rods}): no cluster or φ_loc statistics")
    if f.n_snapshots and f.n_snapshots < t.min_snapshots:
        return p.done(UNDECIDED, f"only {f.n_snapshots} snapshots analysed (< {t.min_snapshots})")
    oscillating = f.cv_zero_crossings >= t.turbulent_min_zero_crossings
    spectrum_ok = not (np.isfinite(f.box_lengths) and f.box_lengths < t.spectrum_min_box_lengths)
    if oscillating and not spectrum_ok:
        return p.done(UNDECIDED, f"C̃_v changes sign ({f.cv_zero_crossings} zero crossings), but L/l_S = "
                                 f"{f.box_lengths:.1f} < {t.spectrum_min_box_lengths:g} is too small for E(k) to "
                                 f"show a maximum near 0.2 k_c: turbulence can be neither confirmed nor excluded")
    if oscillating:
        sub = _Path(f)
        two_cascades = (bool(f.ek_peak_interior) and sub.ge("ek_peak", t.turbulent_peak_min)
                        and sub.lt("ek_peak", t.turbulent_peak_max + 1e-12)
                        and sub.ge("ek_low_slope", t.turbulent_low_slope_min)
                        and sub.lt("ek_high_slope", t.turbulent_high_slope_max + 1e-12)
                        and sub.ge("ek_low_r2", t.power_law_r2_min) and sub.ge("ek_high_r2", t.power_law_r2_min))
        if two_cascades:
            p.comparisons += sub.comparisons
            reasons.append(f"C̃_v zero crossings {f.cv_zero_crossings} >= {t.turbulent_min_zero_crossings}")
            reasons.append(f"E(k) peak {f.ek_peak:.3f} k_c between k^{f.ek_low_slope:.2f} (R² {f.ek_low_r2:.2f}) "
                           f"and k^{f.ek_high_slope:.2f} (R² {f.ek_high_r2:.2f})")
            return p.done(TURBULENT)
        if sub.comparisons:
            p.comparisons.append(sub.comparisons[-1])     # the comparison that failed
        reasons.append(f"not turbulent (zero crossings {f.cv_zero_crossings}, no two-cascade E(k): peak "
                       f"{f.ek_peak:.3f} k_c, slopes {f.ek_low_slope:.2f} / {f.ek_high_slope:.2f})")
    else:
        reasons.append(f"not turbulent (C̃_v zero crossings {f.cv_zero_crossings} < {t.turbulent_min_zero_crossings})")
    if p.ge("largest_cluster_fraction", t.single_cluster_fraction):
        reasons.append(f"largest cluster {f.largest_cluster_fraction:.2f} >= {t.single_cluster_fraction}")
        if p.lt("swim_speed", t.jammed_speed_max):
            if not np.isfinite(f.ce_probe):
                return p.done(UNDECIDED, f"a slow big cluster (<v·e>/v0 {f.swim_speed:.2f} < {t.jammed_speed_max}) "
                                         f"but the run spans {f.span:.2f} l_S/v0 < the C_e probe lag "
                                         f"{t.ce_probe_lengths:g} l_S/v0: jammed cannot be told from a slowly "
                                         f"rearranging (dynamic) cluster")
            if p.ge("ce_probe", t.jammed_ce_min):
                reasons.append(f"<v·e>/v0 {f.swim_speed:.2f} < {t.jammed_speed_max}")
                reasons.append(f"C_e(probe) {f.ce_probe:.2f} >= {t.jammed_ce_min}")
                return p.done(JAMMED_CLUSTER)
        reasons.append(f"not jammed (<v·e>/v0 {f.swim_speed:.2f}, C_e(probe) {f.ce_probe:.2f})")
        if p.ge("largest_cluster_polar_order", t.single_swarm_polar_min):
            reasons.append(f"cluster polar order {f.largest_cluster_polar_order:.2f} >= {t.single_swarm_polar_min}")
            return p.done(SINGLE_SWARM)
        reasons.append(f"cluster polar order {f.largest_cluster_polar_order:.2f} < {t.single_swarm_polar_min}")
        return p.done(DYNAMIC_CLUSTER)
    reasons.append(f"largest cluster {f.largest_cluster_fraction:.2f} < {t.single_cluster_fraction}")
    swarm_speed = f.large_cluster_speed if np.isfinite(f.large_cluster_speed) else 0.0
    if (p.ge("phi_loc_std", t.swarm_phi_loc_std_min) and p.ge("clustered_fraction", t.swarm_clustered_fraction_min)
            and swarm_speed >= t.swarm_speed_min and p.ge("large_cluster_speed", t.swarm_speed_min)):
        reasons.append(f"std φ_loc {f.phi_loc_std:.3f} >= {t.swarm_phi_loc_std_min}")
        reasons.append(f"rods in clusters >= {t.swarm_min_size}: {f.clustered_fraction:.2f} "
                       f">= {t.swarm_clustered_fraction_min}, moving at {swarm_speed:.2f} v0 >= {t.swarm_speed_min}")
        return p.done(DYNAMIC_SWARMS)
    reasons.append(f"no moving swarms (std φ_loc {f.phi_loc_std:.3f}, clustered {f.clustered_fraction:.2f}, "
                   f"swarm speed {swarm_speed:.2f} v0)")
    return p.done(DISORDERED)
