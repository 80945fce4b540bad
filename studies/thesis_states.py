"""The classifier by the thesis' criteria on every real run the project has: the re-analysed
neutral study, the confusion table against the papers, and the threshold table with spreads.

    python studies/thesis_states.py [--stored data/reduced_round2/features.csv]
                                    [--runs runs/reduced runs/reduced_random_start ...]
                                    [--trajectories data/trajectories] [--out docs]

Inputs:
- ``--stored``: the features the round-2 analysis stored for the nine runs of config/reduced.yaml
  (their trajectories were not kept). They are classified again with the current rules; a rule
  whose input round 2 did not measure (cluster turnover, drift, rotation, C̃_v beyond l_S, the
  dip of P(φ_loc)) makes that run ``undecided``, naming the missing measure.
- ``--runs``: study directories (``<dir>/<point>/seed~<s>/trajectory.h5`` of complete runs) and
  ``--trajectories``: the rod trajectories committed under data/ (``<study>/<point>_seed~<s>.h5``).
  Each is analysed in full with the current code.

Every run is classified against the dilute reference of its α: all its runs at the lowest φ <= 0.2,
analysed and stored alike, their mean C_e decay time and ⟨v·ê⟩, with the scatter between the runs
as the error (one run: its block error).
Output: ``<out>/thesis_states_runs.csv``, ``<out>/thesis_states.md`` (the tables).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import numpy as np
import pandas as pd

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from studies.papers_states import PAPERS  # noqa: E402

#: the features each threshold of analysis.StateThresholds is compared with
THRESHOLD_FEATURES = {
    "single_cluster_fraction": "largest_cluster_fraction",
    "jammed_ce_ratio_min": "ce_decay_ratio", "jammed_speed_ratio_max": "speed_ratio",
    "drift_speed_min": "cluster_drift_speed", "collective_cv_min": "cv_beyond_ls",
    "single_swarm_turnover_max": "cluster_turnover", "cluster_motion_min": "cluster_rotation_speed",
    "bimodal_dip_min": "phi_loc_dip", "compact_phi_min": "phi_loc_dense_peak",
    "swarm_clustered_fraction_min": "clustered_fraction", "swarm_speed_min": "large_cluster_speed",
    "turbulent_min_zero_crossings": "cv_zero_crossings", "turbulent_peak_min": "ek_peak",
    "spectrum_min_box_lengths": "box_lengths",
}


def _grid(point):
    parts = dict(p.split("~") for p in point.split("_") if "~" in p)
    return float(parts["alpha"]), float(parts["phi"])


def stored_rows(path):
    """The round-2 rows: features f_<name>, block errors e_<name>."""
    df = pd.read_csv(path)
    df = df[df["status"] == "complete"].copy()
    df["source"] = "round 2, stored features (" + os.path.relpath(path, ROOT) + ")"
    df["study"] = "reduced"
    df["round2_state"] = df["state"]
    return df


#: the χ study's trajectory folders: classified by studies/chi_study.py against the dilute runs of
#: their own α, χ and rule, with paper IV's statements (docs/chi_study_points.md); this script's
#: references and confusion table are the neutral runs' (paper II)
CHI_STUDIES = ("chi_",)


def _trajectory_files(run_dirs, trajectory_dir):
    found = []
    for d in run_dirs or []:
        for p in sorted(glob.glob(os.path.join(d, "*", "seed~*", "trajectory.h5"))):
            meta = os.path.join(os.path.dirname(p), "run.json")
            if os.path.exists(meta) and json.load(open(meta)).get("status") == "complete":
                point, seed = p.split(os.sep)[-3], int(p.split(os.sep)[-2].split("~")[1])
                found.append((os.path.basename(os.path.normpath(d)), point, seed, p))
    if trajectory_dir:
        for p in sorted(glob.glob(os.path.join(trajectory_dir, "*", "*_seed~*.h5"))):
            if os.path.basename(os.path.dirname(p)).startswith(CHI_STUDIES):
                continue     # pushers and pullers: their references and paper IV's verdicts are chi_study.py's
            name = os.path.basename(p)[:-3]
            point, seed = name.rsplit("_seed~", 1)
            found.append((os.path.basename(os.path.dirname(p)), point, int(seed), p))
    seen, out = set(), []
    for study, point, seed, p in found:       # a committed copy and its run directory: once
        if (study, point, seed) not in seen:
            seen.add((study, point, seed))
            out.append((study, point, seed, p))
    return out


def analyse_trajectories(files, analysis):
    from analysis import RunAnalysis, read_rod_trajectory
    runs = {}
    for study, point, seed, path in files:
        tr = read_rod_trajectory(path)
        runs[(study, point, seed)] = RunAnalysis(
            start=analysis["start"], n_blocks=analysis["blocks"], bin_width=analysis["bin_width"],
            cluster_cutoff=analysis["cluster_cutoff_diameters"] * 2 * tr.geometry.radius).compute(tr)
    return runs


def classify_all(stored, runs):
    """One row per run (stored and analysed), each classified against its α's dilute reference."""
    from analysis.states import Reference, StateFeatures, StateThresholds, classify_state, decision_confidence
    from analysis.states import reference_errors, with_reference
    t = StateThresholds()
    # the reference of an α: every dilute run of it at hand (the lowest φ <= 0.2), analysed and
    # stored alike, as seeds of one point: their mean, and the scatter between them as its error
    # (one run: its block error, which does not cover the run-to-run scatter: 9.8 against 19.0
    # l_S/v0 for the two α = 3.25 runs at φ = 0.1, block errors 0.2 and 1.5). The selection is
    # analysis.study_references', on a table of all runs at hand (the same α; all are neutral AT).
    from analysis.summary import study_references
    pool = []
    for (study, point, seed), run in sorted(runs.items()):
        alpha, phi = _grid(point)
        pool.append(dict(aspect_ratio=alpha, phi=phi, point=f"{study}/{point} seed {seed}",
                         feature_ce_decay_time=run.features.ce_decay_time, feature_swim_speed=run.features.swim_speed,
                         feature_ce_decay_time_err=run.feature_errors.get("ce_decay_time", np.nan),
                         feature_swim_speed_err=run.feature_errors.get("swim_speed", np.nan)))
    for r in stored.itertuples():      # a stored run and its rerun are two runs of the point
        pool.append(dict(aspect_ratio=r.alpha, phi=r.phi, point=f"round-2 stored {r.point}",
                         feature_ce_decay_time=r.f_ce_decay_time, feature_swim_speed=r.f_swim_speed,
                         feature_ce_decay_time_err=r.e_ce_decay_time, feature_swim_speed_err=r.e_swim_speed))
    pool = pd.DataFrame(pool)
    refs = {}
    for i, ref in study_references(pool, t, keys=("aspect_ratio",)).items():
        refs.setdefault(pool.loc[i, "aspect_ratio"], (ref,))
    names = [f.name for f in __import__("dataclasses").fields(StateFeatures)]
    rows = []
    for r in stored.to_dict("records"):
        values = {n: r.get("f_" + n, np.nan) for n in names}
        values["ek_peak_interior"] = bool(values["ek_peak_interior"]) if values["ek_peak_interior"] == values["ek_peak_interior"] else False
        values["cv_zero_crossings"] = int(values["cv_zero_crossings"])
        values["n_rods"], values["n_snapshots"] = int(values["n_rods"]), int(values["n_snapshots"])
        f = StateFeatures(**values)
        ref = refs.get(r["alpha"], (None,))[0]
        f = with_reference(f, ref)
        errors = reference_errors(f, {n: r.get("e_" + n, np.nan) for n in names}, ref)
        d = classify_state(f, t)
        rows.append(_row("reduced", r["point"], int(r["seed"]), r["alpha"], r["phi"], r["source"], d, f,
                         decision_confidence(d, errors), ref, r["round2_state"], errors))
    for (study, point, seed), run in sorted(runs.items()):
        alpha, phi = _grid(point)
        ref = refs.get(alpha, (None,))[0]
        run.with_reference(ref)
        src = f"trajectory ({study})"
        rows.append(_row(study, point, seed, alpha, phi, src, run.decision, run.features, run.confidence, ref, "",
                         run.feature_errors))
    df = pd.DataFrame(rows)
    # a stored round-2 row whose run has been made again with its trajectory kept is superseded
    rerun = set(zip(df.loc[~df.source.str.startswith("round 2"), "study"], df.loc[~df.source.str.startswith("round 2"), "point"]))
    df["superseded"] = [r.source.startswith("round 2") and (r.study, r.point) in rerun for r in df.itertuples()]
    return df


def _row(study, point, seed, alpha, phi, source, d, f, confidence, ref, round2, errors):
    row = dict(study=study, point=point, seed=seed, alpha=alpha, phi=phi, source=source, state=d.state,
               detail=d.detail, label=d.label, confidence=confidence, reason=d.undecided_reason or d.reason,
               round2_state=round2, reference=ref.source if ref else "")
    row.update({"f_" + k: v for k, v in f.as_dict().items()})
    row.update({"e_" + k: v for k, v in errors.items()})
    paper = PAPERS.get((round(alpha, 2), round(phi, 2)))
    row["papers"] = paper[0] if paper else ""
    row["papers_source"] = paper[1] if paper else ""
    return row


def confusion(df):
    """Papers' state (rows) against the classifier's (columns), counting runs."""
    have = df[(df["papers"] != "") & ~df["superseded"]]
    table = pd.crosstab(have["papers"], have["state"], margins=True, margins_name="all")
    return table


def threshold_lines(df):
    from analysis import StateThresholds
    t = StateThresholds()
    lines = ["| threshold | value | feature | measured over the runs that have it (min / median / max) | per run (study α φ: value ± block error) |",
             "|---|---|---|---|---|"]
    for name, feat in THRESHOLD_FEATURES.items():
        col = "f_" + feat
        df = df[~df["superseded"]]
        vals = df[col].to_numpy(dtype=float)
        good = vals[np.isfinite(vals)]
        spread = f"{good.min():.3g} / {np.median(good):.3g} / {good.max():.3g}" if good.size else "not measured"
        per = ", ".join(f"{r.study.replace('reduced_', '')} {r.alpha:g} {r.phi:g}: {r[col]:.3g}"
                        + (f" ± {r['e_' + feat]:.2g}" if np.isfinite(r.get('e_' + feat, np.nan)) else "")
                        for _, r in df.sort_values(["alpha", "phi"]).iterrows() if np.isfinite(r[col]))
        lines.append(f"| `{name}` | {getattr(t, name):g} | {feat} | {spread} | {per or '-'} |")
    return "\n".join(lines) + "\n"


def markdown(df):
    def verdict(r):
        if not r["papers"]:
            return "no statement"
        if r["state"] == "undecided":
            return "undecided"
        return "agree" if r["state"] == r["papers"] else "disagree"
    out = ["## Runs, classified again (generated by studies/thesis_states.py)", "",
           "| study | α | φ | source | round 2 | now | confidence | papers | verdict | why |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in df.sort_values(["study", "alpha", "phi"]).iterrows():
        conf = "" if r["state"] == "undecided" else f"{r['confidence']:.2f}"
        changed = " **(changed)**" if r["round2_state"] and r["round2_state"] != r["state"] else ""
        if r["superseded"]:
            changed += " (superseded by the rerun below)"
        out.append(f"| {r['study']} | {r['alpha']:g} | {r['phi']:g} | {r['source']} | {r['round2_state'] or '-'} | "
                   f"{r['label']}{changed} | {conf} | {r['papers'] or '-'} | {verdict(r)} | {r['reason']} |")
    out += ["", "## Confusion table: the papers' state (rows) against the classifier's (columns), runs", "",
            "Superseded round-2 rows are left out.", "",
            confusion(df).to_markdown(), "", "## Thresholds and the values their features took", "",
            threshold_lines(df)]
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--stored", default=os.path.join(ROOT, "data", "reduced_round2", "features.csv"))
    ap.add_argument("--runs", nargs="*", default=[])
    ap.add_argument("--trajectories", default=os.path.join(ROOT, "data", "trajectories"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    a = ap.parse_args(argv)
    analysis = {"start": 0, "blocks": 5, "bin_width": 1.0, "cluster_cutoff_diameters": 1.02}
    stored = stored_rows(a.stored) if a.stored and os.path.exists(a.stored) else pd.DataFrame()
    runs = analyse_trajectories(_trajectory_files(a.runs, a.trajectories), analysis)
    df = classify_all(stored, runs)
    os.makedirs(a.out, exist_ok=True)
    df.to_csv(os.path.join(a.out, "thesis_states_runs.csv"), index=False)
    with open(os.path.join(a.out, "thesis_states_tables.md"), "w") as fh:
        fh.write(markdown(df))
    print(df[["study", "alpha", "phi", "round2_state", "label", "confidence", "papers"]].to_string(index=False))


if __name__ == "__main__":
    main()
