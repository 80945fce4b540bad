"""Analysis of one run: every measure over the snapshots, the state, and a summary row.

:class:`RunAnalysis` reads a :class:`~analysis.io.RodTrajectory` (or a file), computes per
snapshot the clusters, φ_loc, order parameters, swim speed and the pair correlations,
accumulates C_v, C̃_v, ⟨ê_i·ê_j⟩(Δx), P(φ_loc), E(k) and C_e over the run, and classifies
the state (:mod:`analysis.states`). Uncertainties are standard errors over contiguous time
blocks; the confidence is the fraction of blocks whose own classification agrees with the
run's
(``block_agreement``); the ``confidence`` is the margin-based one of
:func:`analysis.states.decision_confidence`, from the features' block errors.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from .cluster_motion import LargestClusterMotion
from .clusters import RodClusters
from .correlations import OrientationalAutocorrelation, OrientationalPairCorrelation, VelocityPairCorrelation
from .geometry import RodGeometry, in_plane_unit
from .io import RodTrajectory, TrajectoryError, read_rod_trajectory
from .local_area_fraction import LocalAreaFraction
from .order import OrderParameters
from .spectrum import PowerSpectrum
from .states import (Reference, StateFeatures, StateThresholds, bimodal_dip, bimodality_coefficient, classify_state,
                     decision_confidence, reference_errors, student_sigmas, with_reference, zero_crossing_positions)

#: per-snapshot measures that get a mean and a block error in the summary row
SNAPSHOT_MEASURES = ("largest_cluster_fraction", "largest_cluster_polar_order", "clustered_fraction",
                     "large_cluster_speed", "swim_speed", "mean_speed", "polar_order", "nematic_order",
                     "phi_loc_mean", "phi_loc_std", "num_clusters")


def block_mean_error(values, n_blocks):
    """Mean of ``values`` (NaN ignored) and the standard error of the means of ``n_blocks``
    contiguous blocks (NaN for fewer than two blocks with data)."""
    values = np.asarray(values, dtype=np.float64)
    good = np.isfinite(values)
    if not good.any():
        return float("nan"), float("nan")
    mean = float(values[good].mean())
    blocks = [b[np.isfinite(b)] for b in np.array_split(values, max(1, min(n_blocks, values.size)))]
    means = np.array([b.mean() for b in blocks if b.size])
    err = float(means.std(ddof=1) / np.sqrt(means.size)) if means.size > 1 else float("nan")
    return mean, err


class RunAnalysis:
    """All measures of one run.

    Args:
        geometry: rod shape; default from the trajectory's /parameters.
        v0: squirmer speed; default from /parameters (v0 or 2/3 B1).
        cluster_cutoff: sphere distance joining rods (default 1.02 × 2R).
        bin_width: distance bins of the pair correlations (a0).
        n_blocks: time blocks for uncertainties and confidence.
        start: first snapshot analysed (skip equilibration).
        thresholds: :class:`~analysis.states.StateThresholds`.
        reference: :class:`~analysis.states.Reference`, the free rods of a dilute run of the
            same α, against which a big cluster's mobility is measured (None: that decision is
            undecided; the workflow's tables supply it from the study's dilute point).
        velocities: ``"displacement"`` (default): each rod's velocity is its displacement to the
            next snapshot over the interval (minimum image; the last snapshot uses the one before),
            the swimming motion with the thermal part averaged out; ``"instantaneous"``: the stored
            rod velocities. At reduced scale the rods are light (~10² m0) and their thermal velocity
            is ~2 v0 rms, against ~0.2 v0 for the papers' rods, so the instantaneous velocities
            bury every velocity correlation between rods (C̃_v, E(k)) and inflate small clusters'
            speeds (docs/states.md).
    """

    def __init__(self, geometry: RodGeometry | None = None, v0: float | None = None, cluster_cutoff=None,
                 bin_width: float = 1.0, n_blocks: int = 5, start: int = 0,
                 thresholds: StateThresholds = StateThresholds(), reference: Reference | None = None,
                 velocities: str = "displacement"):
        if velocities not in ("displacement", "instantaneous"):
            raise ValueError(f"RunAnalysis: velocities must be displacement or instantaneous, not {velocities!r}")
        self.velocity_estimator = velocities
        self._geometry, self._v0 = geometry, v0
        self.cluster_cutoff, self.bin_width = cluster_cutoff, float(bin_width)
        self.n_blocks, self.start, self.thresholds = int(n_blocks), int(start), thresholds
        self.reference = reference

    def compute(self, trajectory):
        """Analyse a trajectory (a :class:`RodTrajectory` or a path); returns self."""
        if not isinstance(trajectory, RodTrajectory):
            trajectory = read_rod_trajectory(trajectory)
        traj = self.trajectory = trajectory
        geometry = self.geometry = self._geometry or traj.geometry
        v0 = self.v0 = self._v0 or traj.v0
        frames = list(traj.frames(self.start))
        if not frames:
            raise TrajectoryError(traj.path, "/particles/rods/position/value",
                                  f"no snapshots after start = {self.start} (T = {traj.n_frames})")
        if traj.n_rods < 2:
            raise TrajectoryError(traj.path, "/particles/rods/position/value",
                                  f"{traj.n_rods} rod(s): clusters and pair correlations need at least 2")
        box = traj.box
        clusters = RodClusters(geometry, self.cluster_cutoff)
        phi = LocalAreaFraction(geometry)
        order = OrderParameters()
        cv = VelocityPairCorrelation(self.bin_width)
        ee = OrientationalPairCorrelation(self.bin_width)
        rows, self._phi_values, cv_sums, cv_counts, ee_sums, ee_counts, v_sq = [], [], [], [], [], [], []
        self._labels = []
        min_size = self.thresholds.swarm_min_size
        velocities = self._velocities(traj, frames)
        for t, v in zip(frames, velocities):
            r, e = traj.positions[t], traj.orientations[t]
            clusters.compute(box, r, e, v)
            phi.compute(box, r, e, reset=False)
            order.compute(e)
            cv.compute(box, r, v, reset=True)
            ee.compute(box, r, e, reset=True)
            cv_sums.append(cv.pair_sums), cv_counts.append(cv.pair_counts)
            ee_sums.append(ee.pair_sums), ee_counts.append(ee.pair_counts)
            v_sq.append(float((v[:, :2] ** 2).sum(axis=1).mean()))
            big = clusters.cluster_sizes >= min_size
            axis = in_plane_unit(e)
            self._phi_values.append(phi.phi_loc)
            self._labels.append(clusters.cluster_idx.copy())
            rows.append(dict(
                step=int(traj.steps[t]), time=float(traj.times[t]),
                num_clusters=clusters.num_clusters,
                largest_cluster_fraction=clusters.largest_cluster_fraction,
                largest_cluster_polar_order=float(clusters.cluster_polar_order[0]),
                clustered_fraction=float(clusters.cluster_sizes[big].sum() / traj.n_rods),
                large_cluster_speed=float(clusters.cluster_speeds[big].mean() / v0) if big.any() else np.nan,
                swim_speed=float((v[:, :2] * axis).sum(axis=1).mean() / v0),
                mean_speed=float(np.linalg.norm(v[:, :2], axis=1).mean() / v0),
                polar_order=order.polar, nematic_order=order.nematic,
                phi_loc_mean=float(phi.phi_loc.mean()), phi_loc_std=float(phi.phi_loc.std())))
        self.series = pd.DataFrame(rows)
        self.phi_loc = phi
        self.r = cv.bin_centers
        self._cv_sums, self._cv_counts = np.array(cv_sums), np.array(cv_counts)
        self._ee_sums, self._ee_counts = np.array(ee_sums), np.array(ee_counts)
        self._v_sq = np.array(v_sq)
        self._frames = np.array(frames)
        self._labels = np.array(self._labels)
        self._raw_features = self._compute_run_measures(np.arange(len(frames)), keep=True)
        blocks = np.array_split(np.arange(len(frames)), max(1, min(self.n_blocks, len(frames))))
        self._raw_block_features = [self._compute_run_measures(b) for b in blocks] if len(blocks) > 1 else []
        return self.with_reference(self.reference)

    def with_reference(self, reference: Reference | None):
        """Measure the mobility against ``reference`` (a dilute run of the same α) and classify
        again, without recomputing the measures; returns self."""
        self.reference = reference
        self.features = with_reference(self._raw_features, reference)
        block_features = [with_reference(bf, reference) for bf in self._raw_block_features]
        self.decision = classify_state(self.features, self.thresholds)
        self.block_states = [classify_state(bf, self.thresholds).state for bf in block_features]
        # standard error of each whole-run feature from the scatter of its block values
        self.feature_errors = {}
        for name in self.features.as_dict():
            vals = np.array([getattr(bf, name) for bf in block_features], dtype=np.float64)
            vals = vals[np.isfinite(vals)]
            self.feature_errors[name] = float(vals.std(ddof=1) / np.sqrt(vals.size)) if vals.size > 1 else float("nan")
        self.feature_errors = reference_errors(self.features, self.feature_errors, reference)
        return self

    def _velocities(self, traj, frames):
        """The rod velocity of every analysed snapshot (``velocities`` of the constructor)."""
        if self.velocity_estimator == "instantaneous" or traj.n_frames < 2:
            return [traj.velocities[t] for t in frames]
        lengths = np.asarray(traj.box_edges, dtype=np.float64)[:2]
        out = []
        for t in frames:
            a, b = (t, t + 1) if t + 1 < traj.n_frames else (t - 1, t)
            d = np.asarray(traj.positions[b], dtype=np.float64) - traj.positions[a]
            d[:, :2] -= lengths * np.round(d[:, :2] / lengths)
            out.append(d / (traj.times[b] - traj.times[a]))
        return out

    def _compute_run_measures(self, idx, keep=False) -> StateFeatures:
        """Features from the snapshots ``idx`` (positions in the analysed frames)."""
        traj, g, v0, t = self.trajectory, self.geometry, self.v0, self.thresholds
        with np.errstate(invalid="ignore", divide="ignore"):
            counts = self._cv_counts[idx].sum(axis=0)
            c_v = np.where(counts > 0, self._cv_sums[idx].sum(axis=0) / counts, np.nan)
            c_v_norm = c_v / self._v_sq[idx].mean()
            ee_counts = self._ee_counts[idx].sum(axis=0)
            ee = np.where(ee_counts > 0, self._ee_sums[idx].sum(axis=0) / ee_counts, np.nan)
        spectrum = PowerSpectrum(g.length).compute(self.r, c_v)
        ce = OrientationalAutocorrelation().compute(traj.times[self._frames[idx]],
                                                    traj.orientations[self._frames[idx]])
        time_unit = g.length / v0
        low, high = spectrum.low_k_fit, spectrum.high_k_fit
        phi_values = np.concatenate([self._phi_values[i] for i in idx])
        s = self.series.iloc[idx]
        dip, dense_peak = bimodal_dip(phi_values)
        in_window = (self.r >= g.length) & (self.r <= 2 * g.length) & np.isfinite(c_v_norm)
        cv_beyond = float(c_v_norm[in_window].mean()) if in_window.any() else float("nan")
        zeros = self._zero_crossings(idx)
        frames = self._frames[idx]
        motion = LargestClusterMotion(time_unit, g.length).compute(traj.box_edges, traj.times[frames], traj.positions[frames],
                                                         self._labels[idx])

        def mean(a):
            a = a[np.isfinite(a)]
            return float(a.mean() / v0) if a.size else float("nan")
        features = StateFeatures(
            largest_cluster_fraction=float(s.largest_cluster_fraction.mean()),
            largest_cluster_polar_order=float(s.largest_cluster_polar_order.mean()),
            clustered_fraction=float(s.clustered_fraction.mean()),
            large_cluster_speed=float(s.large_cluster_speed.mean()) if s.large_cluster_speed.notna().any() else np.nan,
            swim_speed=float(s.swim_speed.mean()),
            polar_order=float(s.polar_order.mean()), nematic_order=float(s.nematic_order.mean()),
            phi_loc_mean=float(phi_values.mean()), phi_loc_std=float(phi_values.std()),
            phi_loc_bimodality=bimodality_coefficient(phi_values),
            cv_zero_crossings=len(zeros),
            ek_peak=spectrum.k_peak / spectrum.k_c, ek_peak_interior=bool(spectrum.peak_is_interior),
            ek_low_slope=low.exponent, ek_low_r2=low.r_squared,
            ek_high_slope=high.exponent, ek_high_r2=high.r_squared,
            ce_probe=ce.value_at(t.ce_probe_lengths * time_unit),
            ce_decay_time=ce.decay_time / time_unit,
            phi_loc_dip=dip, phi_loc_dense_peak=dense_peak, cv_beyond_ls=cv_beyond,
            cv_first_zero=zeros[0] if zeros else float("nan"),
            cv_second_zero=zeros[1] if len(zeros) > 1 else float("nan"),
            cluster_drift_speed=mean(motion.drift_speeds), cluster_rotation_speed=mean(motion.rotation_speeds),
            cluster_turnover=float(np.nanmean(motion.turnover)) if np.isfinite(motion.turnover).any() else float("nan"),
            membership_turnover=float(motion.membership_turnover.mean()) if motion.membership_turnover.size else float("nan"),
            n_rods=int(traj.n_rods), n_snapshots=int(len(idx)),
            span=float(np.ptp(traj.times[self._frames[idx]]) / time_unit) if len(idx) else float("nan"),
            box_lengths=float(min(traj.box_edges[0], traj.box_edges[1]) / g.length))
        if keep:
            self.features = features
            self.velocity_correlation, self.velocity_correlation_normalized = c_v, c_v_norm
            self.orientational_correlation = ee
            self.spectrum = spectrum
            self.orientational_autocorrelation = ce
            self.cv_zero_crossings = list(zeros)       # significant sign changes of C̃_v, in l_S
        return features

    def _zero_crossings(self, idx) -> list:
        """Where C̃_v changes sign significantly over the snapshots ``idx`` (in l_S).

        C̃_v is re-binned to bins of ``cv_crossing_bin_lengths × l_S`` (the lobes of C̃_v
        are several l_S wide, thesis L9895-L9906) so that the weak return to positive
        values stands above the noise; each coarse bin's error is the standard error over
        time blocks (or 1/sqrt(pairs/2) with fewer than two blocks), and a bin counts where
        |C̃_v| exceeds the Student-t threshold of that error (`student_sigmas`).
        """
        t = self.thresholds
        m = max(1, int(round(t.cv_crossing_bin_lengths * self.geometry.length / self.bin_width)))
        n_bins = self._cv_sums.shape[1] // m * m

        def coarse(a):
            return a[..., :n_bins].reshape(a.shape[:-1] + (n_bins // m, m)).sum(axis=-1)
        sums, counts = coarse(self._cv_sums[idx]), coarse(self._cv_counts[idx])
        with np.errstate(invalid="ignore", divide="ignore"):
            c = sums.sum(axis=0) / counts.sum(axis=0) / self._v_sq[idx].mean()
            blocks = [b for b in np.array_split(np.arange(idx.size), min(self.n_blocks, idx.size)) if b.size]
            sigmas = t.cv_error_sigmas
            if len(blocks) < 2:
                error = 1.0 / np.sqrt(np.maximum(counts.sum(axis=0) / 2, 1))
            else:
                per_block = np.array([sums[b].sum(axis=0) / counts[b].sum(axis=0) / self._v_sq[idx][b].mean()
                                      for b in blocks])
                n_ok = np.isfinite(per_block).sum(axis=0)
                mean = np.nansum(per_block, axis=0) / n_ok
                var = np.nansum((per_block - mean) ** 2, axis=0) / (n_ok - 1)
                error = np.where(n_ok > 1, np.sqrt(var / n_ok), np.inf)
                sigmas = student_sigmas(t.cv_error_sigmas, n_ok - 1)    # an error from n_ok blocks
        r = self.r[:n_bins].reshape(-1, m).mean(axis=1) / self.geometry.length
        return zero_crossing_positions(c, r, t.cv_significance, error, sigmas)

    @property
    def state(self) -> str:
        return self.decision.state

    @property
    def confidence(self) -> float:
        """Probability that the weakest comparison of the decision holds, from the features'
        block errors (analysis.states.decision_confidence); NaN when undecided or with one block."""
        return decision_confidence(self.decision, self.feature_errors)

    @property
    def block_agreement(self) -> float:
        """Fraction of time blocks classified like the whole run (NaN for one block). Biased
        against states whose measures need long blocks (E(k), C_e); kept for comparison."""
        if not self.block_states:
            return float("nan")
        return float(np.mean([s == self.state for s in self.block_states]))

    def summary_row(self) -> pd.DataFrame:
        """One row: parameters, measures with block errors, features, state, confidence."""
        traj, g = self.trajectory, self.geometry
        row = dict(path=str(traj.path), n_rods=traj.n_rods, n_snapshots=len(self._frames),
                   Lx=float(traj.box_edges[0]), Ly=float(traj.box_edges[1]))
        params = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in traj.parameters.items()}
        for key, value in params.items():
            # a plain name that repeats a scene field (B1 = rods.B1, dt = fluid.dt, ...) is left out
            twins = [k for k in params if "." in k and k.rsplit(".", 1)[1] == key]
            if any(_same(params[t], value) for t in twins):
                continue
            row[key] = value
        row["aspect_ratio"] = g.aspect_ratio
        row.update(rod_length=g.length, rod_area=g.area, v0=self.v0,
                   phi_box=traj.n_rods * g.area / (traj.box_edges[0] * traj.box_edges[1]))
        for name in SNAPSHOT_MEASURES:
            row[name], row[name + "_err"] = block_mean_error(self.series[name].to_numpy(), self.n_blocks)
        counts = ("n_rods", "n_snapshots", "box_lengths")       # in the row already (n_rods, n_snapshots, Lx / l_S)
        for key, value in self.features.as_dict().items():
            if key not in counts:
                row["feature_" + key] = value
        for key, value in self.feature_errors.items():
            if key not in counts and key != "ek_peak_interior":
                row["feature_" + key + "_err"] = value
        ref = self.reference
        row.update(reference=ref.source if ref else "", reference_ce_decay_time=ref.ce_decay_time if ref else np.nan,
                   reference_swim_speed=ref.swim_speed if ref else np.nan)
        row.update(state=self.state, state_detail=self.decision.detail, confidence=self.confidence,
                   block_agreement=self.block_agreement,
                   undecided_reason=self.decision.undecided_reason, state_reason=self.decision.reason)
        return pd.DataFrame([row])


def _same(a, b) -> bool:
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b)))
    except (TypeError, ValueError):
        return a == b


def features_from_row(row, prefix: str = "feature_", error_suffix: str = "_err"):
    """(StateFeatures, errors) from a summary row (``feature_<name>`` and ``feature_<name>_err``
    columns; ``n_rods``, ``n_snapshots`` and the box from their own columns). A feature the row
    lacks is NaN, so that a rule that needs it says ``undecided``."""
    values, errors = {}, {}
    for fld in dataclasses.fields(StateFeatures):
        n = fld.name
        if n in ("n_rods", "n_snapshots"):
            values[n] = int(row[n]) if n in row and np.isfinite(row[n]) else 0
            continue
        if n == "box_lengths" and prefix + n not in row:
            values[n] = float(min(row["Lx"], row["Ly"]) / row["rod_length"]) if "Lx" in row else float("nan")
            continue
        v = row.get(prefix + n, np.nan)
        values[n] = bool(v) if n == "ek_peak_interior" else (int(v) if n == "cv_zero_crossings" and np.isfinite(v) else float(v))
        errors[n] = float(row.get(prefix + n + error_suffix, np.nan))
    return StateFeatures(**values), errors


def study_references(table: pd.DataFrame, thresholds: StateThresholds = StateThresholds(),
                     keys=("aspect_ratio", ("rods.chi", "chi"), ("fluid.rule", "rule"))) -> dict:
    """The dilute reference of every row of a runs table: {row index: Reference or None}. The
    reference of a row is the mean over the seeds of the lowest-φ runs with φ <=
    ``reference_phi_max`` (the requested φ, column ``phi``; ``phi_box`` where a row lacks it) that
    share its ``keys`` (the first of each set of alternative names
    that the table has): the same α, χ and rule."""
    keys = [next((a for a in ((k,) if isinstance(k, str) else k) if a in table.columns), None) for k in keys]
    keys = [k for k in keys if k is not None]
    # the φ a run asked for (rods.phi); the box's N A_rod / (Lx Ly) where the table lacks it. The
    # box's value differs from the request by the rounding of N, and may lie just above the bound.
    phi = table["phi"] if "phi" in table.columns else pd.Series(np.nan, index=table.index)
    if "phi_box" in table.columns:
        phi = phi.astype(float).fillna(table["phi_box"].astype(float))
    out = {}
    for i, row in table.iterrows():
        same = np.ones(len(table), dtype=bool)
        for k in keys:
            col = table[k].to_numpy()
            same &= np.isclose(col.astype(float), float(row[k])) if pd.api.types.is_numeric_dtype(table[k]) else col == row[k]
        dilute = same & (phi.to_numpy() <= thresholds.reference_phi_max + 1e-9)
        if not dilute.any():
            out[i] = None
            continue
        lowest = dilute & np.isclose(phi.to_numpy(), phi[dilute].min())
        ref = table[lowest]
        ce, v = ref["feature_ce_decay_time"].to_numpy(float), ref["feature_swim_speed"].to_numpy(float)
        if len(ref) > 1:      # several seeds: their scatter
            ce_err, v_err = ce.std(ddof=1) / np.sqrt(ce.size), v.std(ddof=1) / np.sqrt(v.size)
        else:
            ce_err = float(ref.get("feature_ce_decay_time_err", pd.Series([np.nan])).iloc[0])
            v_err = float(ref.get("feature_swim_speed_err", pd.Series([np.nan])).iloc[0])
        name = next((str(ref[c].iloc[0]) for c in ("point", "path") if c in ref), "dilute run")
        out[i] = Reference(float(ce.mean()), float(v.mean()), float(ce_err), float(v_err),
                           f"{name} (φ = {float(phi[lowest].iloc[0]):.3g}, {len(ref)} run(s))")
    return out


def classify_with_references(table: pd.DataFrame, thresholds: StateThresholds = StateThresholds()) -> pd.DataFrame:
    """The runs table with every run classified against its study's dilute reference
    (:func:`study_references`): state, state_detail, confidence, undecided_reason, state_reason
    and the reference columns replaced."""
    table = table.copy()
    for col in ("state", "state_detail", "undecided_reason", "state_reason", "reference"):
        if col not in table.columns:
            table[col] = ""
        table[col] = table[col].astype(object)
    for i, ref in study_references(table, thresholds).items():
        f, errors = features_from_row(table.loc[i])
        f = with_reference(f, ref)
        errors = reference_errors(f, errors, ref)
        d = classify_state(f, thresholds)
        table.loc[i, ["state", "state_detail", "undecided_reason", "state_reason", "reference"]] = [
            d.state, d.detail, d.undecided_reason, d.reason, ref.source if ref else ""]
        table.loc[i, "confidence"] = decision_confidence(d, errors)
        table.loc[i, "reference_ce_decay_time"] = ref.ce_decay_time if ref else np.nan
        table.loc[i, "reference_swim_speed"] = ref.swim_speed if ref else np.nan
        table.loc[i, "feature_ce_decay_ratio"], table.loc[i, "feature_speed_ratio"] = f.ce_decay_ratio, f.speed_ratio
    return table


def summary_table(paths, reference=None, **kwargs) -> pd.DataFrame:
    """Summary rows of several runs (``kwargs`` go to :class:`RunAnalysis`), each classified
    against the dilute run of its α among them (:func:`classify_with_references`), or against
    ``reference`` (a dilute run's trajectory, or a :class:`~analysis.states.Reference`)."""
    if reference is not None:
        if not isinstance(reference, Reference):
            run = RunAnalysis(**kwargs).compute(reference)
            reference = Reference.from_features(run.features, run.feature_errors, str(run.trajectory.path))
        return pd.concat([RunAnalysis(reference=reference, **kwargs).compute(p).summary_row() for p in paths],
                         ignore_index=True)
    table = pd.concat([RunAnalysis(**kwargs).compute(p).summary_row() for p in paths], ignore_index=True)
    return classify_with_references(table, kwargs.get("thresholds", StateThresholds()))


def write_summary_table(table: pd.DataFrame, stem) -> tuple[Path, Path]:
    """Write ``stem.parquet`` and ``stem.csv`` (design.md: results/tables/*.parquet, .csv)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    parquet, csv = stem.with_suffix(".parquet"), stem.with_suffix(".csv")
    table.to_parquet(parquet, index=False)
    table.to_csv(csv, index=False)
    return parquet, csv
