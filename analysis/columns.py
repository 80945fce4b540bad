"""The column dictionary of the result tables: name, meaning, unit, source.

`describe(name)` resolves a column of the runs or points table (suffixes _err, _mean, _std,
_sem included); `dictionary(columns)` gives a DataFrame for a table's columns, written next to
the tables and rendered in the report. Units: a0 (cell size), t0 = a0 sqrt(m0/kBT), kBT, v0 =
2 B1 / 3 (the squirmer speed), l_S (rod length), k_c = 2π / l_S; "1" = dimensionless."""
from __future__ import annotations

import pandas as pd

RUN = "analysis.RunAnalysis (one run)"
SCENE = "the run's scene (engine/core/scene.py, docs/command_line.md)"
META = "run.json / H5MD /parameters (engine.core.provenance)"

#: measures of one run: meaning, unit
MEASURES = {
    "n_rods": ("number of rods", "1"), "n_snapshots": ("snapshots analysed", "1"),
    "Lx": ("box edge x", "a0"), "Ly": ("box edge y", "a0"), "path": ("trajectory file", ""),
    "rod_length": ("rod length l_S = (N_sq - 1) d + 2R", "a0"), "rod_area": ("midplane cross-section of one rod", "a0^2"),
    "v0": ("squirmer speed 2 B1 / 3", "a0 t0^-1"), "phi_box": ("area fraction N A_rod / (Lx Ly)", "1"),
    "aspect_ratio": ("rod aspect ratio l_S / 2R", "1"), "spacing": ("sphere spacing d on the rod", "a0"),
    "dz": ("slit height", "a0"), "phi": ("area fraction of the placement", "1"),
    "largest_cluster_fraction": ("largest cluster / N rods, mean over snapshots", "1"),
    "largest_cluster_polar_order": ("|Σ ê| / N_c of the largest cluster", "1"),
    "clustered_fraction": ("fraction of rods in clusters of >= swarm_min_size rods", "1"),
    "large_cluster_speed": ("mean |v_c| of clusters of >= swarm_min_size rods", "v0"),
    "swim_speed": ("⟨v·ê⟩ over rods and snapshots", "v0"), "mean_speed": ("⟨|v|⟩ over rods and snapshots", "v0"),
    "polar_order": ("|⟨ê⟩| over all rods", "1"), "nematic_order": ("nematic order parameter S", "1"),
    "phi_loc_mean": ("mean local area fraction (Voronoi)", "1"), "phi_loc_std": ("std of φ_loc", "1"),
    "num_clusters": ("number of clusters", "1"),
    "phi_loc_bimodality": ("Sarle's bimodality coefficient of P(φ_loc) (> 5/9: bimodal)", "1"),
    "cv_zero_crossings": ("significant sign changes of C̃_v(R)", "1"),
    "ek_peak": ("argmax of E(k)", "k_c"), "ek_peak_interior": ("the maximum has a fit window below it", "bool"),
    "ek_low_slope": ("power-law exponent of E(k) below the maximum", "1"), "ek_low_r2": ("R² of that fit", "1"),
    "ek_high_slope": ("power-law exponent of E(k) above the maximum", "1"), "ek_high_r2": ("R² of that fit", "1"),
    "ce_probe": ("C_e at the probe lag (ce_probe_lengths l_S / v0); NaN if the run is shorter", "1"),
    "ce_decay_time": ("first lag with C_e <= 1/e", "l_S / v0"),
    "phi_loc_dip": ("depth of the minimum between the two peaks of P(φ_loc), relative to the lower peak (0: one peak)", "1"),
    "phi_loc_dense_peak": ("φ_loc of the highest-φ peak of P(φ_loc)", "1"),
    "cv_beyond_ls": ("mean C̃_v(R) over l_S <= R <= 2 l_S (velocity correlation beyond a rod length)", "1"),
    "cv_first_zero": ("distance of the first significant sign change of C̃_v", "l_S"),
    "cv_second_zero": ("distance of the second significant sign change of C̃_v", "l_S"),
    "cluster_drift_speed": ("speed of the largest cluster's centre (from displacements between snapshots)", "v0"),
    "cluster_rotation_speed": ("rim speed |Ω| R_g of the largest cluster's rotation about its centre", "v0"),
    "cluster_turnover": ("neighbourhood turnover of the largest cluster's rods (1 − Jaccard overlap) per swim time", "(l_S / v0)^-1"),
    "membership_turnover": ("membership turnover of the largest cluster (1 − Jaccard overlap) per swim time", "(l_S / v0)^-1"),
    "ce_decay_ratio": ("C_e decay time over the dilute reference's (inf: no decay within the run)", "1"),
    "speed_ratio": ("⟨v·ê⟩ over the dilute reference's", "1"),
    "reference": ("the dilute run of the same α, χ and rule that mobility is measured against", ""),
    "reference_ce_decay_time": ("C_e decay time of the dilute reference", "l_S / v0"),
    "reference_swim_speed": ("⟨v·ê⟩ of the dilute reference", "v0"),
    "state_detail": ("single swarm: translating / rotating / translating and rotating; jammed cluster: static / drifting", ""),
    "span": ("analysed time", "l_S / v0"), "box_lengths": ("min(Lx, Ly) / l_S", "1"),
    "state": ("collective state (analysis.states) or undecided", ""),
    "confidence": ("probability that the weakest comparison of the decision holds (block errors)", "1"),
    "block_agreement": ("fraction of time blocks classified like the whole run", "1"),
    "undecided_reason": ("why the data cannot decide (empty if decided)", ""),
    "state_reason": ("the comparisons that led to the state", ""),
    "point": ("grid point (path name)", ""), "seed": ("random seed of the run", "1"),
    "n_seeds": ("seeds at the grid point", "1"), "seeds": ("the seeds", ""),
    "state_agreement": ("fraction of seeds with the majority state", "1"),
    "states": ("states of the seeds, state:count", ""), "confidence_mean": ("mean confidence over seeds", "1"),
}
#: units of scene fields
SCENE_UNITS = {"fluid.dt": "t0", "fluid.n0": "a0^-3", "fluid.kT": "kBT", "fluid.mass": "m0", "fluid.srd_angle": "deg",
               "box.cells": "a0", "rods.radius": "a0", "rods.spacing": "a0", "rods.B1": "a0 t0^-1", "rods.epsilon": "kBT",
               "rods.phi": "1", "rods.aspect_ratio": "1", "rods.chi": "1", "rods.beta": "1",
               "boundaries.lees_edwards.shear_rate": "t0^-1", "boundaries.body_force.g": "a0 t0^-2"}
PROVENANCE = {"version": "package version", "commit": "git commit of the engine's checkout",
              "dirty": "the checkout had uncommitted changes", "scene_hash": "SHA-256 (16 hex) of the canonical scene",
              "seed": "random seed", "device": "torch device", "dtype": "floating-point type", "torch": "torch version",
              "wall_s": "simulation wall time (counts pauses such as SIGSTOP)",
              "core_hours": "CPU time of the run's processes, summed over its segments (a pause does not count)",
              "segments": "processes that ran the run (a resume starts a new one)", "particle_steps_per_s": "fluid particle-steps per second",
              "threads": "torch CPU threads", "steps": "MPCD steps the run took (equilibration + production)"}
TARGET = {"observable": ("observable of run.target_error", ""), "value": ("its mean over the production run", ""),
          "error": ("its block error (autocorrelation floor) at the end", ""),
          "target": ("the error the run was to reach", ""), "met": ("whether the target was reached", ""),
          "steps": ("production steps the run needed", "1")}
GRID = {"alpha": ("rod aspect ratio α (grid)", "1"), "phi": ("area fraction φ (grid)", "1"),
        "chi": ("pusher/puller χ (grid)", "1"), "variant": ("scene variant (grid)", "")}
SUFFIXES = {"_err": "block standard error of", "_mean": "mean over seeds of", "_std": "standard deviation over seeds of",
            "_sem": "standard error over seeds of"}


def describe(name: str):
    """(meaning, unit, source) of a table column; meaning None if unknown."""
    if name in MEASURES:
        meaning, unit = MEASURES[name]
        return meaning, unit, RUN
    if name.startswith("feature_"):
        meaning, unit, _ = describe(name[len("feature_"):])
        return (f"classifier feature: {meaning}" if meaning else None, unit, "analysis.StateFeatures")
    for suffix, what in SUFFIXES.items():
        if name.endswith(suffix) and name != suffix:
            meaning, unit, source = describe(name[: -len(suffix)])
            return (f"{what} {name[: -len(suffix)]}" if meaning else None, unit, source)
    if name.startswith("grid."):
        meaning, unit = GRID.get(name[5:], (None, ""))
        return meaning, unit, "the config's grid"
    if name.startswith("provenance."):
        key = name[len("provenance."):]
        unit = {"wall_s": "s", "core_hours": "h", "segments": "1", "particle_steps_per_s": "s^-1"}.get(key, "")
        return PROVENANCE.get(key), unit, META
    if name.startswith("target_error."):
        meaning, unit = TARGET.get(name[len("target_error."):], (None, ""))
        return meaning, unit, META
    if "." in name and name.split(".")[0] in ("fluid", "rods", "box", "boundaries", "observables", "run"):
        return f"scene field {name}", SCENE_UNITS.get(name, ""), SCENE
    if name in MEASURES:
        meaning, unit = MEASURES[name]
        return meaning, unit, RUN
    return None, "", ""


def dictionary(columns) -> pd.DataFrame:
    rows = []
    for c in columns:
        meaning, unit, source = describe(c)
        rows.append({"column": c, "meaning": meaning or "", "unit": unit, "source": source})
    return pd.DataFrame(rows)
