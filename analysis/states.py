"""Classification of a run into the collective states of the papers, by the thesis' criteria.

States: disordered, dynamic swarms, single swarm (translating, rotating, or both), dynamic
cluster, jammed cluster (static or drifting), turbulent, swarming (pullers), or ``undecided``.
Paper II (neutral rods, thesis L8369-L8600), paper IV (pushers and pullers, L9646-L10210).

Decision (every comparison uses a named threshold of :class:`StateThresholds`; the line cited is
where the thesis states the criterion):

1. **turbulent**: E(k) has an interior maximum between two power laws (rising below, falling
   above; the "main criterion" against the dynamic cluster and the disordered state, L9738-L9742,
   L9953-L9978) *and* C̃_v is +, −, + with its return to positive values beyond twice the first
   zero (L9887-L9893). A negative lobe in a box too small for E(k) (L < 10 l_S), or two cascades
   whose C̃_v return is not resolved, is ``undecided``. A negative lobe without two cascades is
   not turbulence (pushers' disordered states, L9893-L9895) and the decision goes on.
2. **one big contact cluster** (largest cluster >= ``single_cluster_fraction``, L8499, L8582).
   Mobility is measured against a *dilute reference run of the same α* (:class:`Reference`): the
   C_e decay time ratio and the ⟨v·ê⟩ ratio. Without a reference this branch is ``undecided``.
   - **jammed cluster** when both are blocked: C_e decays at least ``jammed_ce_ratio_min`` times
     slower than the free rods' (or not at all within the run: a plateau, L10180-L10190) and
     ⟨v·ê⟩ is below ``jammed_speed_ratio_max`` of theirs ("all movements inside the cluster are
     blocked", L8394-L8396; 0.18 v0 against 0.4 v0 in the dynamic cluster, L9752-L9759).
     *drifting* when the cluster's centre moves at >= ``drift_speed_min`` (L8396, L10180),
     else *static* (L10190-L10192).
   - **disordered** when the rods are mobile and their velocities are uncorrelated beyond a rod
     length (C̃_v over [l_S, 2 l_S] below ``collective_cv_min``): the contact network percolates
     at such φ whatever the state, but the disordered state extends to high density below
     α_min (L8379-L8381) with short-ranged velocity correlations (L9762-L9764).
   - **single swarm** when the cluster keeps its members (turnover per swim time <=
     ``single_swarm_turnover_max``: "stable in time", L8388, L8499) and moves as a whole: drift
     (*translating*) or rotation of its rim (*rotating*) >= ``cluster_motion_min`` v0; both:
     *translating and rotating*, "it moves on a circle" (L8389-L8391, L8580-L8587).
   - otherwise **dynamic cluster**: it deforms while rods join or leave constantly (L9732-L9736).
3. **no big cluster**:
   - **disordered** when velocities are uncorrelated beyond l_S (L8450-L8455, L9762-L9764);
   - **dynamic swarms** when P(φ_loc) is bimodal with a compact dense peak (a dilute background
     and swarms "close to the maximum φ_loc = 1", L8464-L8470) and a fraction >= ``swarm_clustered_fraction_min`` of the rods sits in clusters
     of >= ``swarm_min_size`` rods that move at >= ``swarm_speed_min`` v0 (collision groups are
     slow, L8458-L8463);
   - **swarming** (the pullers' loose comet-tail groups, L10055-L10066) when those clusters
     move, C̃_v stays positive (no sign change, L10103-L10113) and they are not compact;
   - otherwise ``undecided``: correlated rods whose clusters are slow collision groups, the
     thesis' transition from disordered to swarms (L8455-L8463).

**undecided** also replaces a label the data cannot support: fewer rods than ``min_rods`` or
snapshots than ``min_snapshots``; a measure that is NaN (a run too short for the turnover lag or
for C_e). Nothing is clamped and no rule falls back to a default label.

**Confidence** (:func:`decision_confidence`): every comparison on the decision path is
recorded with its feature; with the feature's standard error over time blocks σ, the
comparison holds with probability Φ(|value − threshold| / σ); the confidence is the smallest of
these.
"""
from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.stats import kurtosis, norm, skew, t as student_t

DISORDERED = "disordered"
DYNAMIC_SWARMS = "dynamic swarms"
SINGLE_SWARM = "single swarm"
JAMMED_CLUSTER = "jammed cluster"
TURBULENT = "turbulent"
DYNAMIC_CLUSTER = "dynamic cluster"
SWARMING = "swarming"
STATES = (DISORDERED, DYNAMIC_SWARMS, SINGLE_SWARM, JAMMED_CLUSTER, TURBULENT, DYNAMIC_CLUSTER, SWARMING)
UNDECIDED = "undecided"
OUTCOMES = STATES + (UNDECIDED,)
#: the sub-labels of two states (the ``detail`` of a decision)
TRANSLATING, ROTATING, CIRCLING = "translating", "rotating", "translating and rotating"
STATIC, DRIFTING = "static", "drifting"
DETAILS = {SINGLE_SWARM: (TRANSLATING, ROTATING, CIRCLING), JAMMED_CLUSTER: (STATIC, DRIFTING)}


@dataclass(frozen=True)
class StateThresholds:
    """Every threshold of the classification, with its meaning and origin.

    Attributes:
        cv_significance: |C̃_v| below this is noise; a zero crossing is a sign change
            between two bins that both exceed it and ``cv_error_sigmas`` times their
            block standard error.
        cv_error_sigmas: significance of a C̃_v bin in units of its block error, as the
            Gaussian equivalent (Student-t quantile for an error from few blocks).
        cv_crossing_bin_lengths: zero crossings are counted on C̃_v re-binned to bins of
            this many rod lengths (lobes are several l_S wide; wide bins beat the noise).
        turbulent_min_zero_crossings: sign changes of C̃_v of turbulence: +, −, + (L9887-L9893).
        turbulent_return_ratio_min: the return to positive values lies beyond this many times
            the first zero ("at more than twice the first zero-crossing distance", L9890).
        turbulent_peak_min, turbulent_peak_max: the maximum of E(k) in units of k_c
            (turbulent maxima "roughly at 0.2 k_c", thesis L9955).
        turbulent_low_slope_min: the small-k power law must rise at least as k^this
            (papers: k^1 … k^1.9, thesis L9968-L9978).
        turbulent_high_slope_max: the large-k power law must fall at least as k^this
            (papers: k^−1.1 … k^−1.3, thesis L9966-L9970).
        power_law_r2_min: both log-log fits must reach this R².
        spectrum_min_box_lengths: E(k) can show an interior maximum at 0.2 k_c with a fit
            window below it only for L/l_S >= this (k starts at 2π/L; L >= 1.5 · 1.3 l_S / 0.2).
        single_cluster_fraction: the largest contact cluster holds at least this fraction of
            the rods (single swarm "almost reaches the total number of rods", L8499).
        jammed_ce_ratio_min: C_e decay time over the dilute reference's at least this for a
            blocked arrangement (a dynamic cluster decorrelates after 3–5 l_S at 0.4 v0, i.e.
            7.5–12.5 l_S/v0, L9917-L9925, like free rods; jammed: "very slow decrease", L10190).
        jammed_speed_ratio_max: ⟨v·ê⟩ over the reference's below this for blocked rods
            (0.18 v0 jammed, 0.4 v0 dynamic cluster, free rods 1.1 v0: L9752-L9759, L8329).
        drift_speed_min: centre-of-mass speed of a jammed cluster (in v0) that counts as drift.
        collective_cv_min: mean C̃_v over [l_S, 2 l_S] of rods that move collectively
            (disordered: short-ranged, L9762-L9764; pullers' swarms: positive to 2 l_S, L10113).
        single_swarm_turnover_max: turnover of the neighbourhoods of the largest cluster's rods
            per swim time (1 − Jaccard overlap after l_S/v0, :mod:`analysis.cluster_motion`) of a
            swarm that is "stable in time" (L8388); a dynamic cluster deforms while rods join or
            leave (L9732-L9736).
        cluster_motion_min: drift speed or rim speed |Ω| R_g of the largest cluster (in v0) of a
            swarm in "continuous translational or rotational motion" (L8389-L8391).
        bimodal_dip_min: P(φ_loc) is bimodal when its minimum between the two peaks lies at
            least this fraction below the lower peak (L8465).
        compact_phi_min: the dense peak of P(φ_loc) of compact swarms lies at least this high
            ("close to the maximum φ_loc = 1", L8468-L8469); the pullers' comet-tail groups are
            loose (L10060-L10066).
        swarm_min_size: clusters of at least this many rods count as swarms (the papers
            use N_c > 50 in 10^3-rod systems to drop collision groups, L8492).
        swarm_clustered_fraction_min: fraction of rods in such clusters.
        swarm_speed_min: mean |v_c|/v0 of those clusters (swarms move, collision
            groups are slow, L8458-L8463).
        ce_probe_lengths: C_e is also reported at the lag of swimming this many rod lengths at v0
            (``ce_probe``; a measure for the tables, not a criterion: a dynamic cluster
            decorrelates only after 7.5–12.5 l_S/v0, L9917-L9925).
        reference_phi_max: a run of the same α with φ at most this is a dilute reference.
        min_rods: fewer rods give no cluster or φ_loc statistics (undecided).
        min_snapshots: fewer analysed snapshots give no time average (undecided).
    """

    cv_significance: float = 0.005
    cv_error_sigmas: float = 2.0
    cv_crossing_bin_lengths: float = 0.5
    turbulent_min_zero_crossings: int = 2
    turbulent_return_ratio_min: float = 2.0
    turbulent_peak_min: float = 0.05
    turbulent_peak_max: float = 0.6
    turbulent_low_slope_min: float = 0.5
    turbulent_high_slope_max: float = -0.5
    power_law_r2_min: float = 0.6
    spectrum_min_box_lengths: float = 10.0
    single_cluster_fraction: float = 0.6
    jammed_ce_ratio_min: float = 2.0
    jammed_speed_ratio_max: float = 0.3
    drift_speed_min: float = 0.05
    collective_cv_min: float = 0.05
    single_swarm_turnover_max: float = 0.1
    cluster_motion_min: float = 0.2
    bimodal_dip_min: float = 0.1
    compact_phi_min: float = 0.75
    swarm_min_size: int = 10
    swarm_clustered_fraction_min: float = 0.2
    swarm_speed_min: float = 0.4
    ce_probe_lengths: float = 5.0
    reference_phi_max: float = 0.2
    min_rods: int = 10
    min_snapshots: int = 10


@dataclass
class StateFeatures:
    """The measures the classification reads (all kept in the output).

    Speeds are in units of v0, wave numbers in k_c, times in l_S / v0, distances in l_S.
    ``ce_decay_ratio`` and ``speed_ratio`` are relative to a dilute reference run
    (:func:`with_reference`); NaN without one.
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
    phi_loc_dip: float = float("nan")          # depth of the dip between the two peaks of P(φ_loc)
    phi_loc_dense_peak: float = float("nan")   # φ_loc of the highest-φ peak
    cv_beyond_ls: float = float("nan")         # mean C̃_v over [l_S, 2 l_S]
    cv_first_zero: float = float("nan")        # distance of the first significant sign change
    cv_second_zero: float = float("nan")       # ... and of the second
    cluster_drift_speed: float = float("nan")  # |centre velocity| of the largest cluster
    cluster_rotation_speed: float = float("nan")   # |Ω| R_g of the largest cluster
    cluster_turnover: float = float("nan")     # neighbourhood turnover of its rods per l_S/v0
    membership_turnover: float = float("nan")  # 1 − Jaccard overlap of its members per l_S/v0
    ce_decay_ratio: float = float("nan")
    speed_ratio: float = float("nan")
    n_rods: int = 0
    n_snapshots: int = 0
    span: float = float("nan")           # analysed time in l_S / v0
    box_lengths: float = float("nan")    # min(Lx, Ly) / l_S

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Reference:
    """The free rods of a dilute run of the same α (and χ, rule): their C_e decay time
    (l_S / v0) and ⟨v·ê⟩ (v0), with block errors, and where they come from."""

    ce_decay_time: float
    swim_speed: float
    ce_decay_time_err: float = float("nan")
    swim_speed_err: float = float("nan")
    source: str = ""

    @classmethod
    def from_features(cls, f: StateFeatures, errors: dict | None = None, source: str = ""):
        errors = errors or {}
        return cls(float(f.ce_decay_time), float(f.swim_speed), float(errors.get("ce_decay_time", np.nan)),
                   float(errors.get("swim_speed", np.nan)), source)


def with_reference(f: StateFeatures, ref: Reference | None) -> StateFeatures:
    """The features with ``ce_decay_ratio`` and ``speed_ratio`` against ``ref`` (NaN for None).
    A C_e that does not decay within the run has an infinite decay time and ratio."""
    out = dataclasses.replace(f)
    if ref is None or not (np.isfinite(ref.ce_decay_time) and ref.ce_decay_time > 0 and ref.swim_speed > 0):
        out.ce_decay_ratio = out.speed_ratio = float("nan")
    else:
        out.ce_decay_ratio = float(f.ce_decay_time / ref.ce_decay_time)
        out.speed_ratio = float(f.swim_speed / ref.swim_speed)
    return out


def reference_errors(f: StateFeatures, errors: dict, ref: Reference | None) -> dict:
    """``errors`` with the ratios' errors: the run's block errors and the reference's added
    in quadrature (relative)."""
    out = dict(errors)
    if ref is None:
        return out
    for ratio, name, ref_value, ref_err in (("ce_decay_ratio", "ce_decay_time", ref.ce_decay_time, ref.ce_decay_time_err),
                                            ("speed_ratio", "swim_speed", ref.swim_speed, ref.swim_speed_err)):
        value, err = getattr(f, name), errors.get(name, np.nan)
        r = getattr(f, ratio)
        if np.isfinite(r) and value:
            rel = np.hypot(err / value if np.isfinite(err) else 0.0, ref_err / ref_value if np.isfinite(ref_err) else 0.0)
            out[ratio] = float(abs(r) * rel) if (np.isfinite(err) or np.isfinite(ref_err)) else float("nan")
    return out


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
    detail: str = ""          # translating / rotating / ... for a single swarm, static / drifting for a jam

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons)

    @property
    def label(self) -> str:
        """The state with its detail, e.g. ``single swarm (rotating)``."""
        return f"{self.state} ({self.detail})" if self.detail else self.state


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
    return len(zero_crossing_positions(c, np.arange(np.asarray(c).size), significance, error, n_sigma))


def zero_crossing_positions(c, r, significance: float, error=None, n_sigma=2.0) -> list:
    """Where ``c(r)`` changes sign between significant values: the midpoint of the two
    significant bins either side of each change, in the units of ``r``."""
    c, r = np.asarray(c, dtype=np.float64), np.asarray(r, dtype=np.float64)
    keep = significant_values(c, significance, error, n_sigma)
    signs, where = np.sign(c[keep]), r[keep]
    change = np.flatnonzero(signs[1:] != signs[:-1])
    return [float(0.5 * (where[i] + where[i + 1])) for i in change]


def bimodal_dip(values, bins: int = 50, smooth: float = 0.03):
    """(dip, high peak) of the distribution of ``values`` in [0, 1] (φ_loc): a histogram of
    ``bins`` bins smoothed by a Gaussian of width ``smooth``; among its local maxima that reach
    a tenth of the highest, the highest-φ one and the highest one below it at least 0.2
    lower. dip = 1 − (minimum between them) / (the lower of the two); 0 for one peak."""
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size < 4:
        return float("nan"), float("nan")
    h, edges = np.histogram(np.clip(x, 0.0, 1.0), bins=bins, range=(0.0, 1.0), density=True)
    centres = 0.5 * (edges[1:] + edges[:-1])
    width = smooth / (edges[1] - edges[0])
    k = np.arange(-int(4 * width) - 1, int(4 * width) + 2)
    kernel = np.exp(-0.5 * (k / width) ** 2)
    p = np.convolve(np.pad(h, k.size, mode="constant"), kernel / kernel.sum(), mode="same")[k.size:-k.size]
    interior = (p[1:-1] >= p[:-2]) & (p[1:-1] > p[2:])
    peaks = [i for i in np.flatnonzero(interior) + 1 if p[i] >= 0.1 * p.max()]
    if p[0] > p[1] and p[0] >= 0.1 * p.max():
        peaks = [0] + peaks
    if p[-1] > p[-2] and p[-1] >= 0.1 * p.max():
        peaks = peaks + [p.size - 1]
    if not peaks:
        return 0.0, float(centres[int(np.argmax(p))])
    high = peaks[-1]
    lower = [i for i in peaks if centres[high] - centres[i] >= 0.2]
    if not lower:
        return 0.0, float(centres[high])
    low = max(lower, key=lambda i: p[i])
    dip = 1.0 - p[low:high + 1].min() / min(p[low], p[high])
    return float(max(dip, 0.0)), float(centres[high])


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


def classify_state(f: StateFeatures, t: StateThresholds = StateThresholds(),
                   reference: Reference | None = None) -> StateDecision:
    """Apply the decision of the module docstring to the features; ``reference`` (a dilute run
    of the same α) gives the mobility ratios, unless ``f`` carries them already."""
    if reference is not None:
        f = with_reference(f, reference)
    p = _Path(f)
    reasons = p.reasons
    if f.n_rods and f.n_rods < t.min_rods:
        return p.done(UNDECIDED, f"only {f.n_rods} rods (< {t.min_rods}): no cluster or φ_loc statistics")
    if f.n_snapshots and f.n_snapshots < t.min_snapshots:
        return p.done(UNDECIDED, f"only {f.n_snapshots} snapshots analysed (< {t.min_snapshots})")

    # 1. turbulence: two cascades in E(k) and C̃_v +, −, + (L9738-L9742, L9887-L9893)
    negative_lobe = f.cv_zero_crossings >= 1
    spectrum_ok = not (np.isfinite(f.box_lengths) and f.box_lengths < t.spectrum_min_box_lengths)
    if negative_lobe and not spectrum_ok:
        return p.done(UNDECIDED, f"C̃_v changes sign ({f.cv_zero_crossings} zero crossings), but L/l_S = "
                                 f"{f.box_lengths:.1f} < {t.spectrum_min_box_lengths:g} is too small for E(k) to "
                                 f"show a maximum near 0.2 k_c: turbulence can be neither confirmed nor excluded")
    if negative_lobe:
        sub = _Path(f)
        two_cascades = (bool(f.ek_peak_interior) and sub.ge("ek_peak", t.turbulent_peak_min)
                        and sub.lt("ek_peak", t.turbulent_peak_max + 1e-12)
                        and sub.ge("ek_low_slope", t.turbulent_low_slope_min)
                        and sub.lt("ek_high_slope", t.turbulent_high_slope_max + 1e-12)
                        and sub.ge("ek_low_r2", t.power_law_r2_min) and sub.ge("ek_high_r2", t.power_law_r2_min))
        cascades = (f"E(k) peak {f.ek_peak:.3f} k_c between k^{f.ek_low_slope:.2f} (R² {f.ek_low_r2:.2f}) "
                    f"and k^{f.ek_high_slope:.2f} (R² {f.ek_high_r2:.2f})")
        if two_cascades:
            p.comparisons += sub.comparisons
            returns = (f.cv_zero_crossings >= t.turbulent_min_zero_crossings and np.isfinite(f.cv_second_zero)
                       and f.cv_second_zero >= t.turbulent_return_ratio_min * f.cv_first_zero)
            if not returns:
                return p.done(UNDECIDED, f"{cascades}, but C̃_v's return to positive values beyond "
                                         f"{t.turbulent_return_ratio_min:g}× its first zero ({f.cv_first_zero:.2f} l_S) "
                                         f"is not resolved ({f.cv_zero_crossings} significant zero crossing(s)): "
                                         f"turbulence is neither confirmed nor excluded (L9887-L9893)")
            reasons.append(f"C̃_v +, −, + with zeros at {f.cv_first_zero:.2f} and {f.cv_second_zero:.2f} l_S")
            reasons.append(cascades)
            return p.done(TURBULENT)
        if sub.comparisons:
            p.comparisons.append(sub.comparisons[-1])     # the comparison that failed
        reasons.append(f"not turbulent (C̃_v changes sign, but no two-cascade E(k): peak {f.ek_peak:.3f} k_c, "
                       f"slopes {f.ek_low_slope:.2f} / {f.ek_high_slope:.2f})")
    else:
        reasons.append("not turbulent (C̃_v does not change sign)")

    def missing(*names):
        bad = [n for n in names if not np.isfinite(getattr(f, n))]
        return ", ".join(bad)

    # 2. one big contact cluster
    if p.ge("largest_cluster_fraction", t.single_cluster_fraction):
        reasons.append(f"largest cluster {f.largest_cluster_fraction:.2f} >= {t.single_cluster_fraction}")
        if not (np.isfinite(f.speed_ratio) and not np.isnan(f.ce_decay_ratio)):
            return p.done(UNDECIDED, "one big cluster, but no dilute reference run of the same α (φ <= "
                                     f"{t.reference_phi_max:g}) to measure the rods' mobility against: jammed cannot "
                                     "be told from a mobile cluster")
        if not np.isfinite(f.ce_decay_time) and not np.isinf(f.ce_decay_time):
            return p.done(UNDECIDED, "the C_e decay time is not measurable in this run")
        blocked_e = p.ge("ce_decay_ratio", t.jammed_ce_ratio_min)
        blocked_v = p.lt("speed_ratio", t.jammed_speed_ratio_max)
        if blocked_e and blocked_v:
            reasons.append(f"blocked: C_e decays {f.ce_decay_ratio:.2f}× slower than free rods "
                           f"(>= {t.jammed_ce_ratio_min:g}) and ⟨v·ê⟩ is {f.speed_ratio:.2f} of theirs "
                           f"(< {t.jammed_speed_ratio_max:g})")
            if missing("cluster_drift_speed"):
                return p.done(JAMMED_CLUSTER)
            drifting = p.ge("cluster_drift_speed", t.drift_speed_min)
            reasons.append(f"centre speed {f.cluster_drift_speed:.3f} v0 {'>=' if drifting else '<'} {t.drift_speed_min:g}")
            out = p.done(JAMMED_CLUSTER)
            out.detail = DRIFTING if drifting else STATIC
            return out
        reasons.append(f"mobile: C_e decay ratio {f.ce_decay_ratio:.2f}, ⟨v·ê⟩ ratio {f.speed_ratio:.2f}")
        if missing("cv_beyond_ls"):
            return p.done(UNDECIDED, "a mobile big cluster, but C̃_v over [l_S, 2 l_S] (cv_beyond_ls) is NaN: not "
                                     "measured, or no pairs at that distance")
        if p.lt("cv_beyond_ls", t.collective_cv_min):
            reasons.append(f"velocities uncorrelated beyond l_S: C̃_v [l_S, 2 l_S] {f.cv_beyond_ls:.3f} < "
                           f"{t.collective_cv_min:g} (dense disorder: the contacts percolate, the rods move alone)")
            return p.done(DISORDERED)
        reasons.append(f"collective: C̃_v [l_S, 2 l_S] {f.cv_beyond_ls:.3f} >= {t.collective_cv_min:g}")
        lack = missing("cluster_turnover", "cluster_drift_speed", "cluster_rotation_speed")
        if lack:
            return p.done(UNDECIDED, f"a mobile collective cluster, but {lack} NaN: not measured, or the run is "
                                     f"shorter than the turnover lag of one swim time")
        if p.lt("cluster_turnover", t.single_swarm_turnover_max + 1e-12):
            translating = f.cluster_drift_speed >= t.cluster_motion_min
            rotating = f.cluster_rotation_speed >= t.cluster_motion_min
            if translating or rotating:
                p.ge("cluster_drift_speed" if translating else "cluster_rotation_speed", t.cluster_motion_min)
                reasons.append(f"stable: turnover {f.cluster_turnover:.3f} per swim time <= {t.single_swarm_turnover_max:g}; "
                               f"moves: drift {f.cluster_drift_speed:.2f} v0, rim {f.cluster_rotation_speed:.2f} v0")
                out = p.done(SINGLE_SWARM)
                out.detail = CIRCLING if translating and rotating else TRANSLATING if translating else ROTATING
                return out
            p.lt("cluster_drift_speed", t.cluster_motion_min)
            reasons.append(f"stable but not moving as a whole (drift {f.cluster_drift_speed:.2f} v0, rim "
                           f"{f.cluster_rotation_speed:.2f} v0 < {t.cluster_motion_min:g})")
        else:
            reasons.append(f"rods join and leave: turnover {f.cluster_turnover:.3f} per swim time > "
                           f"{t.single_swarm_turnover_max:g}")
        return p.done(DYNAMIC_CLUSTER)
    reasons.append(f"largest cluster {f.largest_cluster_fraction:.2f} < {t.single_cluster_fraction}")

    # 3. no big cluster
    if missing("cv_beyond_ls"):
        return p.done(UNDECIDED, "C̃_v over [l_S, 2 l_S] (cv_beyond_ls) is NaN: not measured, or no pairs at "
                                 "that distance")
    if p.lt("cv_beyond_ls", t.collective_cv_min):
        reasons.append(f"velocities uncorrelated beyond l_S: C̃_v [l_S, 2 l_S] {f.cv_beyond_ls:.3f} < {t.collective_cv_min:g}")
        return p.done(DISORDERED)
    reasons.append(f"collective: C̃_v [l_S, 2 l_S] {f.cv_beyond_ls:.3f} >= {t.collective_cv_min:g}")
    swarm_speed = f.large_cluster_speed if np.isfinite(f.large_cluster_speed) else 0.0
    moving = (p.ge("clustered_fraction", t.swarm_clustered_fraction_min) and swarm_speed >= t.swarm_speed_min
              and p.ge("large_cluster_speed", t.swarm_speed_min))
    bimodal = np.isfinite(f.phi_loc_dip) and f.phi_loc_dip >= t.bimodal_dip_min
    if moving:
        reasons.append(f"rods in clusters >= {t.swarm_min_size}: {f.clustered_fraction:.2f}, moving at "
                       f"{swarm_speed:.2f} v0 >= {t.swarm_speed_min}")
        compact = np.isfinite(f.phi_loc_dense_peak) and f.phi_loc_dense_peak >= t.compact_phi_min
        if bimodal and compact:
            p.ge("phi_loc_dip", t.bimodal_dip_min)
            p.ge("phi_loc_dense_peak", t.compact_phi_min)
            reasons.append(f"P(φ_loc) bimodal (dip {f.phi_loc_dip:.2f} >= {t.bimodal_dip_min:g}) with compact "
                           f"clusters (dense peak {f.phi_loc_dense_peak:.2f} >= {t.compact_phi_min:g})")
            return p.done(DYNAMIC_SWARMS)
        if f.cv_zero_crossings == 0:
            p.lt("phi_loc_dense_peak" if not compact else "phi_loc_dip",
                 t.compact_phi_min if not compact else t.bimodal_dip_min)
            reasons.append(f"loose groups (P(φ_loc) dip {f.phi_loc_dip:.2f}, dense peak {f.phi_loc_dense_peak:.2f}) "
                           f"and C̃_v stays positive: swarming")
            return p.done(SWARMING)
        return p.done(UNDECIDED, "moving clusters, neither compact in a bimodal P(φ_loc) (dynamic swarms) nor with "
                                 "a positive C̃_v (swarming): C̃_v changes sign")
    return p.done(UNDECIDED, f"correlated rods (C̃_v [l_S, 2 l_S] {f.cv_beyond_ls:.3f}) whose clusters are slow "
                             f"collision groups ({f.clustered_fraction:.2f} of the rods at {swarm_speed:.2f} v0"
                             f"{', bimodal P(φ_loc)' if bimodal else ''}): the transition from disordered to swarms "
                             f"(L8455-L8463)")
