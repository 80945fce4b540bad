"""MPCD-AT against MPCD-AT+a at one neutral point (α = 3.25, φ = 0.4, config/reduced.yaml's
settings otherwise): state, swim speed, cluster statistics, and the fluid's theory numbers that
the rule changes. The χ study's choice of rule (docs/chi_study.md, check 2).

    python studies/rule_check.py [--runs RUN.h5 ...] [--out docs/chi_study_rule_check.md]

Default runs: the AT run of config/reduced.yaml (data/trajectories/reduced/) and the AT+a run of
config/rule_check.yaml (data/trajectories/rule_check/), each against the α = 3.25 dilute
reference of the neutral study (its φ = 0.1 run); round 2's stored AT features of the same point
(data/reduced_round2/features.csv) give a second AT run for the scatter between runs.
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

POINT = "alpha~3.25_phi~0.40_chi~0.00_seed~1"
MEASURES = [("state", "state (confidence)"), ("swim_speed", "⟨v·ê⟩ / v0"),
            ("largest_cluster_fraction", "largest cluster / N"), ("clustered_fraction", "rods in clusters ≥ 10"),
            ("large_cluster_speed", "their speed / v0"), ("phi_loc_dip", "dip of P(φ_loc)"),
            ("phi_loc_dense_peak", "dense peak of P(φ_loc)"), ("cv_beyond_ls", "C̃_v over [l_S, 2 l_S]"),
            ("ce_decay_time", "C_e decay time (l_S/v0)"), ("polar_order", "polar order"),
            ("cluster_turnover", "neighbourhood turnover per swim time")]


REFERENCE = os.path.join(ROOT, "data", "trajectories", "reduced", "alpha~3.25_phi~0.10_chi~0.00_seed~1.h5")


def _runs(paths, ref_path=REFERENCE):
    from analysis import RunAnalysis, read_rod_trajectory
    from analysis.states import Reference
    rows = []
    ref = None
    if ref_path:
        ref_run = RunAnalysis().compute(ref_path)
        ref = Reference.from_features(ref_run.features, ref_run.feature_errors, os.path.relpath(ref_path, ROOT))
    for p in paths:
        tr = read_rod_trajectory(p)
        run = RunAnalysis(reference=ref, cluster_cutoff=1.02 * 2 * tr.geometry.radius).compute(tr)
        f, e = run.features.as_dict(), run.feature_errors
        meta_path = p[:-3] + ".run.json"
        meta = json.load(open(meta_path)) if os.path.exists(meta_path) else {}
        row = {"run": os.path.relpath(p, ROOT), "rule": str(tr.parameter("rule", "?")),
               "state": f"{run.state} ({run.confidence:.2f})", "wall_h": meta.get("wall_s", np.nan) / 3600,
               "steps": meta.get("step", np.nan)}
        for k, _ in MEASURES[1:]:
            row[k] = f"{f[k]:.3f} ± {e.get(k, np.nan):.3f}"
        rows.append(row)
    return rows


def _stored_at():
    """Round 2's stored features of the same point (the same scene and seed, an earlier stream)."""
    df = pd.read_csv(os.path.join(ROOT, "data", "reduced_round2", "features.csv"))
    r = df[df.point == POINT.rsplit("_seed~", 1)[0]].iloc[0]
    row = {"run": "round 2, stored features (velocities instantaneous)", "rule": "at",
           "state": f"{r['state']} (round 2's classifier)", "wall_h": np.nan, "steps": np.nan}
    for k, _ in MEASURES[1:]:
        v, e = r.get("f_" + k, np.nan), r.get("e_" + k, np.nan)
        row[k] = "not measured" if not np.isfinite(v) else f"{v:.3f} ± {e:.3f}"
    return row


def theory_rows():
    import math

    from engine.fluid import rules
    from engine.validate import fluid_params
    out = []
    for rule in ("at", "at_a"):
        f = fluid_params(rule, n0=5, dt=0.1)
        eta = rules.viscosity(f)["total"]
        R, v0 = 1.5, 2 / 3 * 0.11
        pe = R * v0 * 6 * math.pi * eta * R      # Pe = R v0 / D_T, D_T = kBT / (6 pi eta R), kBT = 1
        out.append({"rule": rule, "eta": eta, "peclet": pe, "reynolds": 5 * v0 * R / eta})
    return out


def markdown(rows, theory):
    def name(r):
        return r["run"] if r["run"].startswith("round 2") else os.path.basename(os.path.dirname(r["run"])) + " run"
    lines = ["| measure | " + " | ".join(f"{r['rule']}: {name(r)}" for r in rows) + " |",
             "|---|" + "---|" * len(rows)]
    for key, label in MEASURES:
        lines.append(f"| {label} | " + " | ".join(str(r[key]) for r in rows) + " |")
    lines.append("| wall time (h, one core) | " + " | ".join("–" if not np.isfinite(r["wall_h"]) else f"{r['wall_h']:.2f}"
                                                        for r in rows) + " |")
    lines += ["", "| rule | η (theory) | Pe = R v0 / D_T | Re = ρ v0 R / η |", "|---|---|---|---|"]
    for t in theory:
        lines.append(f"| {t['rule']} | {t['eta']:.2f} | {t['peclet']:.1f} | {t['reynolds']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", nargs="*", default=None)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "chi_study_rule_check.md"))
    ap.add_argument("--reference", default=REFERENCE, help="the dilute run a big cluster's mobility is measured "
                                                           "against ('' for none)")
    ap.add_argument("--title", help="the table's heading (default: the neutral pair's)")
    a = ap.parse_args(argv)
    if a.runs:
        rows = _runs(a.runs, a.reference)
        head = a.title or "MPCD-AT against MPCD-AT+a"
    else:
        paths = [os.path.join(ROOT, "data", "trajectories", "reduced", POINT + ".h5")] + sorted(
            glob.glob(os.path.join(ROOT, "data", "trajectories", "rule_check", "*.h5")))
        rows = _runs(paths, a.reference) + [_stored_at()]
        head = ("α = 3.25, φ = 0.4, config/reduced.yaml's scene otherwise (60 × 60 × 6, n0 = 5, dt = 0.1, thermal "
                "wall ghosts, 15 000 + 60 000 steps). Errors: block errors within a run; the two AT runs show the "
                "scatter between runs. Discussion: [chi_study.md](chi_study.md).")
    text = ("# Check 2 of the χ study: MPCD-AT against MPCD-AT+a (generated by `python studies/rule_check.py`)\n\n"
            + head + "\n\n" + markdown(rows, theory_rows()))
    with open(a.out, "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
