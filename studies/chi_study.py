"""The reduced pusher/puller study's tables and figures (docs/chi_study.md) from its runs.

    python studies/chi_study.py [--studies chi_reduced chi_box14] [--runs runs]
                                [--trajectories data/trajectories] [--out docs]

Each study is a config (``config/<study>.yaml``, whose `targets.box_rod_lengths` is its box in rod
lengths). Every complete run (``<runs>/<study>/<point>/seed~<s>/trajectory.h5`` with its run.json,
or a committed rod-only copy ``<trajectories>/<study>/<point>_seed~<s>.h5`` with ``.run.json``
beside it) is analysed in
full and, for the state against run length, on the first 25, 50 and 75 % of its snapshots. Each
run is classified against the dilute reference of its α, χ and rule (analysis.study_references:
the runs of the lowest φ <= 0.2 of that α, χ and rule); a truncated run keeps its full run's
reference. Output under ``<out>``:
A point is (α, φ, χ, box): the same α, φ, χ in a larger box is a point of its own.
- ``chi_study_points.md``: the points table (majority state over seeds, the papers' statement and
  the verdict), the state against run length, the turbulent candidates' E(k) slopes and C̃_v
  zero crossings, and the cost in core-hours;
- ``chi_study_runs.csv``: every run's features with their block errors;
- ``figures/chi/``: the χ–φ diagram at α = 3.25 and the pusher (χ = −1) and puller (χ = +1) α–φ
  diagrams (PNG and PDF), and E(k) and C̃_v of every turbulent candidate.
A point that has not run yet is listed as `not run`.
"""
from __future__ import annotations

import argparse
import dataclasses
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

from studies.papers_states import PAPERS_CHI  # noqa: E402

FRACTIONS = (0.25, 0.5, 0.75, 1.0)
#: the papers' slopes of E(k) in the turbulent state (paper IV L9944-L9960, L10326-L10340)
PAPERS_SLOPES = {"high": (-1.3, -1.1), "low": (1.0, 1.9)}


def _grid(point):
    parts = dict(p.split("~", 1) for p in point.split("_") if "~" in p)
    return float(parts["alpha"]), float(parts["phi"]), float(parts.get("chi", 0.0))


def find_runs(run_dir, trajectory_dir):
    """[(point, seed, trajectory path, run.json path)] of the complete runs; a committed copy and
    its run directory count once (the run directory wins)."""
    found = {}
    if trajectory_dir and os.path.isdir(trajectory_dir):
        for p in sorted(glob.glob(os.path.join(trajectory_dir, "*_seed~*.h5"))):
            point, seed = os.path.basename(p)[:-3].rsplit("_seed~", 1)
            found[(point, int(seed))] = (p, p[:-3] + ".run.json")
    if run_dir and os.path.isdir(run_dir):
        for p in sorted(glob.glob(os.path.join(run_dir, "*", "seed~*", "trajectory.h5"))):
            meta = os.path.join(os.path.dirname(p), "run.json")
            if os.path.exists(meta) and json.load(open(meta)).get("status") == "complete":
                found[(p.split(os.sep)[-3], int(p.split(os.sep)[-2].split("~")[1]))] = (p, meta)
    return [(point, seed, p, m) for (point, seed), (p, m) in sorted(found.items())]


def truncated(trajectory, fraction):
    """The first ``fraction`` of a trajectory's snapshots."""
    n = max(2, int(round(fraction * trajectory.n_frames)))
    cut = {f: getattr(trajectory, f)[:n] for f in ("steps", "times", "positions", "orientations", "velocities",
                                                   "angular_velocities")}
    return dataclasses.replace(trajectory, **cut)


def cost(meta_path):
    """(core-hours, how measured) of one run from its run.json: the CPU time of its segments, or
    (runs made before run.json recorded it) the wall time, an upper bound when runs shared cores."""
    if not os.path.exists(meta_path):
        return float("nan"), "no run.json"
    meta = json.load(open(meta_path))
    if meta.get("core_hours") is not None:
        return float(meta["core_hours"]), f"CPU time, {len(meta.get('segments') or [])} segment(s)"
    return float(meta.get("wall_s", np.nan)) / 3600.0, "wall time (upper bound)"


def analyse(runs, analysis):
    """{(point, seed): {fraction: RunAnalysis}} (no reference yet)."""
    from analysis import RunAnalysis, read_rod_trajectory
    out = {}
    for point, seed, path, _meta in runs:
        tr = read_rod_trajectory(path)
        kw = dict(start=analysis["start"], n_blocks=analysis["blocks"], bin_width=analysis["bin_width"],
                  cluster_cutoff=analysis["cluster_cutoff_diameters"] * 2 * tr.geometry.radius)
        out[(point, seed)] = {f: RunAnalysis(**kw).compute(tr if f == 1.0 else truncated(tr, f)) for f in FRACTIONS}
    return out


def runs_table(runs, analyses, boxes=None):
    """One row per run, classified against its α, χ and rule's dilute reference; the state of
    each run-length fraction against the same reference. `boxes`: {(point, seed): box in rod
    lengths} (column `box`; default: each trajectory's own L / l_S, to one decimal)."""
    from analysis.summary import classify_with_references, study_references
    rows = []
    for point, seed, path, meta in runs:
        run = analyses[(point, seed)][1.0]
        row = run.summary_row().iloc[0].to_dict()
        alpha, phi, chi = _grid(point)
        hours, how = cost(meta)
        box = (boxes or {}).get((point, seed))
        if box is None:
            box = round(float(run.trajectory.box_edges[0]) / run.geometry.length, 1)
        row.update(point=point, seed=seed, alpha=alpha, phi=phi, chi=chi, box=box, core_hours=hours,
                   cost_measured=how)
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    refs = study_references(table)
    table = classify_with_references(table)
    for i, (point, seed, _p, _m) in enumerate(runs):
        for f in FRACTIONS:
            run = analyses[(point, seed)][f].with_reference(refs[table.index[i]])
            table.loc[table.index[i], f"state_{int(100 * f)}"] = run.state
            table.loc[table.index[i], f"confidence_{int(100 * f)}"] = run.confidence
        full = analyses[(point, seed)][1.0].with_reference(refs[table.index[i]])
        table.loc[table.index[i], "cv_zeros_lS"] = " ".join(f"{z:.2f}" for z in full.cv_zero_crossings)
    return table


def verdict(state, papers):
    if state in ("undecided", "not run"):
        return state
    return "agree" if state == papers else "disagree"


def points_table(table, grid_points):
    """One row per grid point (α, φ, χ) or (α, φ, χ, box): majority state over seeds, the papers'
    statement and the verdict."""
    out = []
    for gp in grid_points:
        alpha, phi, chi = gp[:3]
        box = gp[3] if len(gp) > 3 else np.nan
        group = table[np.isclose(table.alpha, alpha) & np.isclose(table.phi, phi) & np.isclose(table.chi, chi)] \
            if not table.empty else table
        if np.isfinite(box) and not group.empty and "box" in group:
            group = group[np.isclose(group["box"].astype(float), box, atol=0.25)]
        papers = PAPERS_CHI.get((round(alpha, 2), round(phi, 2), round(chi, 2)), ("", "", ""))
        if group is None or group.empty:
            out.append(dict(alpha=alpha, phi=phi, chi=chi, box=box, seeds="", state="not run", confidence=np.nan,
                            detail="",
                            papers=papers[0], papers_source=papers[1], stated=papers[2],
                            verdict="not run" if papers[0] else ""))
            continue
        counts = group["state"].value_counts()
        state = counts.index[0] if counts.iloc[0] > len(group) / 2 else "undecided"
        conf = float(group.loc[group.state == state, "confidence"].mean()) if state != "undecided" else np.nan
        reasons = "; ".join(r for r in group["undecided_reason"].astype(str) if r and r != "nan")
        detail = ("seeds disagree: " + ", ".join(f"{s} {n}" for s, n in counts.items())
                  if len(counts) > 1 else reasons if state == "undecided" else str(group["state_detail"].iloc[0] or ""))
        out.append(dict(alpha=alpha, phi=phi, chi=chi, box=box, seeds=" ".join(str(s) for s in group["seed"]),
                        state=state,
                        confidence=conf, detail=detail, papers=papers[0], papers_source=papers[1], stated=papers[2],
                        verdict=verdict(state, papers[0]) if papers[0] else ""))
    return pd.DataFrame(out)


def grid_points(config_path, with_box=False):
    """The (α, φ, χ) of a study's config; with `with_box`, (α, φ, χ, box in rod lengths)."""
    import yaml
    cfg = yaml.safe_load(open(config_path))
    blocks = cfg["grid"] if isinstance(cfg["grid"], list) else [cfg["grid"]]
    box = float((cfg.get("targets") or {}).get("box_rod_lengths", np.nan))
    pts = []
    for b in blocks:
        for a in b["alpha"]:
            for p in b["phi"]:
                for c in b.get("chi", [0.0]):
                    pts.append((float(a), float(p), float(c)) + ((box,) if with_box else ()))
    return pts


def diagrams(points, out_dir):
    """The χ–φ diagram at α = 3.25 and the α–φ diagrams of χ = −1 and χ = +1 (PNG and PDF),
    the papers' state as a small grey label beside each marker."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from analysis.plots import plot_state_diagram
    made = []
    done = points[points.state != "not run"]
    for name, sel, x, y, title in (
            ("chi_phi_alpha325", np.isclose(done.alpha, 3.25), "phi", "chi", "α = 3.25"),
            ("pushers", np.isclose(done.chi, -1.0), "phi", "alpha", "pushers, χ = −1"),
            ("pullers", np.isclose(done.chi, 1.0), "phi", "alpha", "pullers, χ = +1")):
        sub = done[sel].rename(columns={"alpha": "aspect_ratio"})
        if sub.empty:
            continue
        yy = "aspect_ratio" if y == "alpha" else y
        boxes = sorted({float(b) for b in sub["box"] if np.isfinite(b)}) if "box" in sub else []
        if len(boxes) > 1:        # a larger box's marker beside the smaller one's, labelled
            sub = sub.copy()
            shift = {b: 0.025 * i for i, b in enumerate(boxes)}
            sub[x] = sub[x] + sub["box"].map(lambda b: shift.get(float(b), 0.0))
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        plot_state_diagram(sub, x=x, y=yy, ax=ax, confidence="confidence")
        for r in sub.itertuples():
            label = f"paper: {r.papers}" if r.papers else ""
            if len(boxes) > 1 and np.isfinite(r.box) and r.box != boxes[0]:
                label = f"L = {r.box:g} l_S" + (f"; paper: {r.papers}" if r.papers else "")
            if label:
                ax.annotate(label, (getattr(r, x), getattr(r, yy)), xytext=(6, -10 if len(boxes) < 2 or
                            r.box == boxes[0] else 6), textcoords="offset points", fontsize=6, color="0.45")
        ax.set_xlim(0.1, 0.85)
        ax.set_title(f"reduced χ study, {title} (L = {' and '.join(f'{b:g}' for b in boxes)} l_S, Δz = 6R)",
                     fontsize="small")
        fig.tight_layout()
        for ext in ("png", "pdf"):
            path = os.path.join(out_dir, f"{name}.{ext}")
            fig.savefig(path, dpi=150)
            made.append(path)
        plt.close(fig)
    return made


def turbulent_candidates(table):
    """Runs the papers call turbulent, the classifier calls turbulent, or whose C̃_v changes sign
    twice or more."""
    papers = [PAPERS_CHI.get((round(r.alpha, 2), round(r.phi, 2), round(r.chi, 2)), ("",))[0] for r in table.itertuples()]
    return table[(np.array(papers) == "turbulent") | (table.state == "turbulent")
                 | (table["feature_cv_zero_crossings"].fillna(0) >= 2)]


def spectrum_figures(candidates, analyses, out_dir):
    """E(k) with its fitted slopes and C̃_v with its zero crossings, one figure per candidate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from analysis.plots import plot_power_spectrum, plot_velocity_correlation
    made = []
    for r in candidates.itertuples():
        run = analyses[(r.point, r.seed)][1.0]
        fig, (a, b) = plt.subplots(1, 2, figsize=(8.4, 3.3))
        plot_power_spectrum(run.spectrum, ax=a)
        a.set_title(f"E(k); papers: k^{PAPERS_SLOPES['high'][0]}…{PAPERS_SLOPES['high'][1]} above the "
                    f"maximum, k^{PAPERS_SLOPES['low'][0]:g}…{PAPERS_SLOPES['low'][1]:g} below", fontsize=7)
        plot_velocity_correlation(run.r, run.velocity_correlation_normalized, run.geometry.length, ax=b)
        for z in run.cv_zero_crossings:
            b.axvline(z, color="C3", lw=0.8, ls="--")
        b.set_title(f"C̃_v: {len(run.cv_zero_crossings)} significant zero crossing(s)", fontsize=7)
        fig.suptitle(f"α = {r.alpha:g}, φ = {r.phi:g}, χ = {r.chi:g}, L = {r.box:g} l_S, seed {r.seed}: {r.state}",
                     fontsize=8)
        fig.tight_layout()
        path = os.path.join(out_dir, f"spectrum_{r.point}_seed~{r.seed}.png")
        fig.savefig(path, dpi=130)
        plt.close(fig)
        made.append(path)
    return made


def _fmt(x, digits=2):
    return "–" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


def markdown(points, table, candidates, figures):
    lines = ["# The reduced χ study: points, run length, turbulence, cost", "",
             "Generated by `python studies/chi_study.py`; the design and the discussion: "
             "[chi_study.md](chi_study.md).", "", "## Points", "",
             "| α | φ | χ | box L/l_S | seeds | state (confidence) | detail or undecided reason | papers (paper IV) | "
             "verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in points.itertuples():
        state = r.state if not np.isfinite(r.confidence) else f"{r.state} ({r.confidence:.2f})"
        paper = f"{r.papers}: {r.papers_source} ({r.stated})" if r.papers else "–"
        lines.append(f"| {r.alpha:g} | {r.phi:g} | {r.chi:g} | {_fmt(r.box, 1)} | {r.seeds or '–'} | {state} | "
                     f"{r.detail or ''} | "
                     f"{paper} | {r.verdict} |")
    done = points[points.state != "not run"]
    stated = done[done.papers != ""]
    lines += ["", f"Points run: {len(done)} of {len(points)}; with a statement of the papers: {len(stated)}, "
              f"of which agree {int((stated.verdict == 'agree').sum())}, disagree "
              f"{int((stated.verdict == 'disagree').sum())}, undecided {int((stated.verdict == 'undecided').sum())}.", ""]
    if not table.empty:
        lines += ["## State against run length", "",
                  "The state of each run re-analysed on the first 25 / 50 / 75 / 100 % of its sampled snapshots "
                  "(the reference stays the full dilute run's).", "",
                  "| α | φ | χ | box | seed | 25 % | 50 % | 75 % | 100 % | swim times sampled |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in table.itertuples():
            cells = [f"{getattr(r, f'state_{p}')} ({_fmt(getattr(r, f'confidence_{p}'))})" for p in (25, 50, 75, 100)]
            lines.append(f"| {r.alpha:g} | {r.phi:g} | {r.chi:g} | {r.box:g} | {r.seed} | " + " | ".join(cells)
                         + f" | {_fmt(r.feature_span, 0)} |")
        lines += ["", "## Turbulent candidates", "",
                  "Runs the papers call turbulent, or the classifier does, or whose C̃_v changes sign twice. "
                  "Papers: E(k) ~ k^−1.1…−1.3 above the maximum, k^+1…+1.9 below it, the maximum near 0.2 k_c "
                  "(L9944–L9960).", "",
                  "| α | φ | χ | box | seed | argmax E(k) / k_c | interior | slope above (R²) | slope below (R²) | "
                  "C̃_v zero crossings (l_S) | C̃_v measured to (l_S) | state |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in candidates.itertuples():
            lines.append(f"| {r.alpha:g} | {r.phi:g} | {r.chi:g} | {r.box:g} | {r.seed} | {_fmt(r.feature_ek_peak)} | "
                         f"{bool(r.feature_ek_peak_interior)} | {_fmt(r.feature_ek_high_slope)} ({_fmt(r.feature_ek_high_r2)}) | "
                         f"{_fmt(r.feature_ek_low_slope)} ({_fmt(r.feature_ek_low_r2)}) | {r.cv_zeros_lS or 'none'} | "
                         f"{_fmt(r.box / 2, 1)} | {r.state} |")
        if candidates.empty:
            lines.append("| – | | | | | | | | | | | no candidate among the runs so far |")
        lines += ["", "## Cost", "", "| α | φ | χ | box | seed | core-hours | measured by |", "|---|---|---|---|---|---|---|"]
        for r in table.itertuples():
            lines.append(f"| {r.alpha:g} | {r.phi:g} | {r.chi:g} | {r.box:g} | {r.seed} | {_fmt(r.core_hours)} | "
                         f"{r.cost_measured} |")
        lines.append(f"\nTotal: {np.nansum(table.core_hours.to_numpy(float)):.1f} core-hours for {len(table)} runs.")
    if figures:
        lines += ["", "## Figures", ""] + [f"- [{os.path.basename(f)}](figures/chi/{os.path.basename(f)})"
                                            for f in figures if not f.endswith(".pdf")]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--studies", nargs="+", default=["chi_reduced", "chi_box14"],
                    help="the studies (config/<study>.yaml) whose runs make the tables")
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs"), help="the run directories' root")
    ap.add_argument("--trajectories", default=os.path.join(ROOT, "data", "trajectories"),
                    help="the committed rod trajectories' root")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    a = ap.parse_args(argv)
    import yaml
    runs, analyses, boxes, pts = [], {}, {}, []
    for study in a.studies:
        config = os.path.join(ROOT, "config", f"{study}.yaml")
        cfg = yaml.safe_load(open(config))
        box = float(cfg["targets"]["box_rod_lengths"])
        found = find_runs(os.path.join(a.runs, study), os.path.join(a.trajectories, study))
        found = [(f"{point}_box~{box:g}", seed, path, meta) for point, seed, path, meta in found]
        analyses.update(analyse(found, cfg["analysis"]))
        boxes.update({(point, seed): box for point, seed, _p, _m in found})
        runs += found
        pts += grid_points(config, with_box=True)
    table = runs_table(runs, analyses, boxes)
    points = points_table(table, pts)
    fig_dir = os.path.join(a.out, "figures", "chi")
    os.makedirs(fig_dir, exist_ok=True)
    figures = diagrams(points, fig_dir)
    candidates = turbulent_candidates(table) if not table.empty else table
    if not table.empty:
        figures += spectrum_figures(candidates, analyses, fig_dir)
        table.to_csv(os.path.join(a.out, "chi_study_runs.csv"), index=False)
    with open(os.path.join(a.out, "chi_study_points.md"), "w") as fh:
        fh.write(markdown(points, table, candidates, figures))
    print(f"{len(runs)} runs, {int((points.state != 'not run').sum())} of {len(points)} points; "
          f"{os.path.join(a.out, 'chi_study_points.md')}")


if __name__ == "__main__":
    main()
