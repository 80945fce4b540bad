"""Report of the reduced-scale neutral-rod study (config/reduced.yaml): the points table with the
papers' statement and agree / disagree / undecided, the state diagram, one figure per point, the
threshold table with the measured spreads, and the dimensionless groups against the papers'.

    python studies/reduced_study.py RUNS_DIR [--out docs]

RUNS_DIR holds the study's run directories (runs/reduced/<point>/seed~<s>/). Each complete
run is analysed with the current analysis code, with the config's analysis settings. Points that
are not complete yet are listed as "running" with the steps done. Output:
- <out>/reduced_study_points.{md,csv};
- <out>/reduced_study_thresholds.md;
- <out>/figures/reduced_state_diagram.{png,pdf,svg};
- <out>/figures/reduced/<point>.png.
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

from studies.papers_states import PAPERS  # noqa: E402,F401  (what the papers say at each point)
from studies.thesis_states import THRESHOLD_FEATURES  # noqa: E402


def _grid(point):
    parts = dict(p.split("~") for p in point.split("_"))
    return float(parts["alpha"]), float(parts["phi"])


def analyse(runs_dir, analysis):
    """One row per run directory: complete runs analysed, others with their progress."""
    from analysis import RunAnalysis, read_rod_trajectory
    rows, runs, seen = [], {}, set()
    for meta_path in sorted(glob.glob(os.path.join(runs_dir, "*", "seed~*", "run.json"))
                        + glob.glob(os.path.join(runs_dir, "*", "seed~*", "checkpoint.pt"))):
        d = os.path.dirname(meta_path)
        if d in seen:
            continue
        seen.add(d)
        point, seed = os.path.basename(os.path.dirname(d)), int(os.path.basename(d).split("~")[1])
        alpha, phi = _grid(point)
        meta = {}
        if os.path.exists(os.path.join(d, "run.json")):
            with open(os.path.join(d, "run.json")) as fh:
                meta = json.load(fh)
        if "step" not in meta and os.path.exists(os.path.join(d, "checkpoint.pt")):
            from engine.core import checkpoint
            try:
                meta["step"] = checkpoint.load(os.path.join(d, "checkpoint.pt"))["step"]
            except Exception:
                pass
        row = dict(point=point, seed=seed, alpha=alpha, phi=phi, status=meta.get("status", "running"),
                   steps=meta.get("step"), wall_s=meta.get("wall_s"))
        if row["status"] == "complete":
            tr = read_rod_trajectory(os.path.join(d, "trajectory.h5"))
            run = RunAnalysis(start=analysis["start"], n_blocks=analysis["blocks"], bin_width=analysis["bin_width"],
                              cluster_cutoff=analysis["cluster_cutoff_diameters"] * 2 * tr.geometry.radius).compute(tr)
            runs[d] = run
            f = run.features.as_dict()
            row.update(state=run.state, confidence=run.confidence, undecided_reason=run.decision.undecided_reason,
                       reason=run.decision.reason, n_rods=tr.n_rods, snapshots=len(run._frames),
                       swim_speed_v0=f["swim_speed"], speed_over_v0=run.series.mean_speed.mean(),
                       **{"f_" + k: v for k, v in f.items()},
                       **{"e_" + k: v for k, v in run.feature_errors.items()})
        rows.append(row)
    _with_references(rows, runs)
    return pd.DataFrame(rows), runs


STORED = os.path.join(ROOT, "data", "reduced_round2", "features.csv")


def _with_references(rows, runs):
    """Classify every complete run against the dilute run (φ <= 0.2) of its α: one of this
    study's, else the stored round-2 features of that α (data/reduced_round2/features.csv)."""
    from analysis.states import Reference, StateThresholds
    t = StateThresholds()
    refs = {}
    for row, (d, run) in zip([r for r in rows if r["status"] == "complete"], runs.items()):
        if row["phi"] <= t.reference_phi_max and (row["alpha"] not in refs or refs[row["alpha"]][1] > row["phi"]):
            refs[row["alpha"]] = (Reference.from_features(run.features, run.feature_errors, row["point"]), row["phi"])
    if os.path.exists(STORED):
        for r in pd.read_csv(STORED).itertuples():
            if r.status == "complete" and r.phi <= t.reference_phi_max and r.alpha not in refs:
                refs[r.alpha] = (Reference(r.f_ce_decay_time, r.f_swim_speed, r.e_ce_decay_time, r.e_swim_speed,
                                           f"round-2 stored features of {r.point}"), r.phi)
    for row, (d, run) in zip([r for r in rows if r["status"] == "complete"], runs.items()):
        run.with_reference(refs.get(row["alpha"], (None,))[0])
        f = run.features.as_dict()
        row.update(state=run.state, state_detail=run.decision.detail, confidence=run.confidence,
                   undecided_reason=run.decision.undecided_reason, reason=run.decision.reason,
                   **{"f_" + k: v for k, v in f.items()}, **{"e_" + k: v for k, v in run.feature_errors.items()})


def compare(row):
    paper = PAPERS.get((round(row["alpha"], 2), round(row["phi"], 2)))
    if paper is None:
        return "", "", "no statement"
    state, source, how = paper
    if row.get("status") != "complete":
        return state, source, "pending (run not complete)"
    if row["state"] == "undecided":
        return state, source, "undecided: " + row["undecided_reason"]
    verdict = "agree" if row["state"] == state else "disagree"
    return state, source, verdict


def points_table(df):
    out = []
    for _, r in df.sort_values(["alpha", "phi"]).iterrows():
        paper_state, source, verdict = compare(r)
        done = r.get("status") == "complete"
        out.append({"alpha": r["alpha"], "phi": r["phi"], "state": r["state"] if done else r["status"],
                    "confidence or reason": (f"{r['confidence']:.2f}" if done and r["state"] != "undecided"
                                             else (r["undecided_reason"] if done else f"at step {int(r['steps']) if pd.notna(r['steps']) else 0}")),
                    "largest cluster": f"{r['f_largest_cluster_fraction']:.2f}" if done else "",
                    "<v.e>/v0": f"{r['f_swim_speed']:.2f}" if done else "",
                    "std phi_loc": f"{r['f_phi_loc_std']:.3f}" if done else "",
                    "C_e(5 l_S/v0)": f"{r['f_ce_probe']:.2f}" if done else "",
                    "papers": paper_state, "source": source, "verdict": verdict})
    return pd.DataFrame(out)


def threshold_table(df):
    from analysis import StateThresholds
    t = StateThresholds()
    done = df[df["status"] == "complete"]
    lines = ["| threshold | value | feature | measured over the runs (min / median / max) | per run (α, φ: value ± block error) |",
             "|---|---|---|---|---|"]
    for name, feat in THRESHOLD_FEATURES.items():
        col = "f_" + feat
        if col not in done:
            continue
        vals = done[col].to_numpy(dtype=float)
        good = vals[np.isfinite(vals)]
        spread = (f"{good.min():.3g} / {np.median(good):.3g} / {good.max():.3g}" if good.size else "no finite value")
        per = ", ".join(f"({r.alpha:g}, {r.phi:g}): {r[col]:.3g}"
                        + (f" ± {r['e_' + feat]:.2g}" if np.isfinite(r.get('e_' + feat, np.nan)) else "")
                        for _, r in done.sort_values(["alpha", "phi"]).iterrows())
        lines.append(f"| `{name}` | {getattr(t, name):g} | {feat} | {spread} | {per} |")
    return "\n".join(lines) + "\n"


def figures(df, runs, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from analysis.plots import (plot_phi_loc_distribution, plot_power_spectrum, plot_snapshot,
                                plot_state_diagram, plot_velocity_correlation)
    figdir = os.path.join(out, "figures")
    os.makedirs(os.path.join(figdir, "reduced"), exist_ok=True)
    done = df[df["status"] == "complete"].rename(columns={"alpha": "aspect_ratio"})
    pending = df[df["status"] != "complete"].rename(columns={"alpha": "aspect_ratio"})
    fig, ax = plt.subplots(figsize=(6.4, 3.9), constrained_layout=True)
    plot_state_diagram(done, x="phi", y="aspect_ratio", ax=ax)
    if len(pending):
        ax.plot(pending["phi"], pending["aspect_ratio"], "o", mfc="none", mec="0.6", ms=9, ls="none")
        for _, r in pending.iterrows():
            ax.annotate(r["status"], (r["phi"], r["aspect_ratio"]), textcoords="offset points", xytext=(6, -10),
                        fontsize="x-small", color="0.5")
    for _, r in done.iterrows():
        paper = PAPERS.get((round(r["aspect_ratio"], 2), round(r["phi"], 2)))
        if paper and r["state"] not in ("undecided", paper[0]):
            ax.plot([r["phi"]], [r["aspect_ratio"]], "o", mfc="none", mec="tab:orange", ms=16, mew=1.5)
    ax.set_xticks(sorted(df["phi"].unique()))
    ax.set_yticks(sorted(df["alpha"].unique()))
    ax.set_xlim(0.0, 0.85)
    ax.set_title("reduced-scale neutral rods (MPCD-AT, L = 60, 1 seed)\norange ring: disagrees with paper II",
                 fontsize="small")
    for ext in ("png", "pdf", "svg"):
        fig.savefig(os.path.join(figdir, f"reduced_state_diagram.{ext}"), dpi=150)
    plt.close(fig)
    for d, run in runs.items():
        point = os.path.basename(os.path.dirname(d))
        tr = run.trajectory
        fig, axes = plt.subplots(2, 2, figsize=(9, 7.5), constrained_layout=True)
        plot_snapshot(tr.box, tr.positions[-1], tr.orientations[-1], tr.geometry, ax=axes[0, 0])
        axes[0, 0].set_title(f"last snapshot, t = {tr.times[-1]:.0f}", fontsize="small")
        plot_velocity_correlation(run.r, run.velocity_correlation_normalized, run.geometry.length, ax=axes[0, 1])
        axes[0, 1].set_title("C̃_v(R)", fontsize="small")
        if np.isfinite(run.spectrum.spectrum).any():
            plot_power_spectrum(run.spectrum, ax=axes[1, 0])
        plot_phi_loc_distribution(run.phi_loc.bin_centers, run.phi_loc.distribution, ax=axes[1, 1])
        conf = "" if run.state == "undecided" else f" (confidence {run.confidence:.2f})"
        fig.suptitle(f"{point}: {run.state}{conf}, {tr.n_rods} rods", fontsize="medium")
        fig.savefig(os.path.join(figdir, "reduced", f"{point}.png"), dpi=90)
        plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("runs_dir")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "reduced.yaml"))
    a = ap.parse_args(argv)
    import yaml
    cfg = yaml.safe_load(open(a.config))
    analysis = {"start": 0, "blocks": 5, "bin_width": 1.0, "cluster_cutoff_diameters": 1.02, **cfg.get("analysis", {})}
    df, runs = analyse(a.runs_dir, analysis)
    # grid points of the config without a run directory yet
    blocks = cfg["grid"] if isinstance(cfg["grid"], list) else [cfg["grid"]]
    have = {(round(r.alpha, 2), round(r.phi, 2)) for r in df.itertuples()}
    missing = [dict(point=f"alpha~{al:.2f}_phi~{ph:.2f}_chi~0.00", seed=1, alpha=al, phi=ph, status="not started",
                    steps=0, wall_s=None)
               for b in blocks for al in b["alpha"] for ph in b["phi"] if (round(al, 2), round(ph, 2)) not in have]
    df = pd.concat([df, pd.DataFrame(missing)], ignore_index=True) if missing else df
    table = points_table(df)
    os.makedirs(a.out, exist_ok=True)
    df.to_csv(os.path.join(a.out, "reduced_study_runs.csv"), index=False)
    with open(os.path.join(a.out, "reduced_study_points.md"), "w") as fh:
        fh.write(table.to_markdown(index=False) + "\n")
    with open(os.path.join(a.out, "reduced_study_thresholds.md"), "w") as fh:
        fh.write(threshold_table(df))
    figures(df, runs, a.out)
    print(table.to_string(index=False))
    wall = df["wall_s"].dropna()
    print(f"complete runs: {int((df['status'] == 'complete').sum())} of {len(df)}; "
          f"simulation wall time of the complete runs: {wall.sum() / 3600:.2f} h (one core each)")


if __name__ == "__main__":
    main()
