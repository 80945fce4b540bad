"""Stability suite at full size (issue 6): every case of studies.stability, one report.

    python studies/stability_suite.py                      # all cases, then the report
    python studies/stability_suite.py run dense_start --out results/studies/stability/dense_start.jsonl
    python studies/stability_suite.py report results/studies/stability/*.jsonl \
        --out-dir results/studies/stability --copy-to benchmarks/results
    (`snakemake --cores 1 stability` runs one job per case, then the report)

One thread, one case after another; each row has the case's parameters, measurements,
``outcome`` and ``detail`` (engine/stability.py documents the criteria).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from studies.error_vs_runtime import machine  # noqa: E402

#: full-size parameters per case: a list of keyword sets for studies.stability.CASES[case]
SUITE = {
    "wca_substeps": [dict(epsilons=(1e2, 1e3, 1e4, 1e5), substeps=(1, 2, 3, 5, 10, 20, 50))],
    "dense_start": [dict(steps=100, substeps=None), dict(steps=100, substeps=3)],
    "half_passive": [dict(chis=(-1.0, 1.0), steps=600)],
    "largest_aspect_ratio": [dict(steps=600)],
    "dt_edges": [dict(time_units=20.0, max_steps=300)],
    "small_n0": [dict(n0s=(0.5, 1.0, 2.0, 3.0), cells=12, steps=400)],
    "precision": [dict(steps=6000)],
    "fast_swimmers": [dict(B1s=(0.05, 0.1, 0.3, 1.0), steps=300)],
    "failure_detection": [dict()],
}

#: columns shown in the report per case (besides outcome and detail)
COLUMNS = {
    "wca_substeps": ["epsilon", "substeps", "engine_min_substeps", "energy_drift_max", "energy_drift_final",
                     "overlap_over_2R", "collision_energy_kT"],
    "dense_start": ["phi", "alpha", "n_rods", "substeps", "steps_done", "start_min_distance_over_2R",
                    "min_distance_over_2R", "relocated"],
    "half_passive": ["chi", "alpha", "steps_done", "v_over_v0", "v_over_v0_err", "momentum_drift"],
    "largest_aspect_ratio": ["alpha", "steps_done", "v_over_v0", "v_over_v0_err", "momentum_drift", "beyond_max"],
    "dt_edges": ["rule", "dt", "n0", "steps_done", "kT", "v_over_v0", "momentum_drift", "schmidt",
                 "beta_ratio_theory", "eta_theory"],
    "small_n0": ["rule", "n0", "empty_cell_fraction", "single_cell_fraction", "kT", "momentum_drift"],
    "precision": ["rule", "dtype", "steps", "momentum_drift_max", "kT_mean", "kT_drift"],
    "fast_swimmers": ["B1", "mach_estimate", "reynolds_estimate", "mach_measured", "reynolds_measured", "v_over_v0"],
    "failure_detection": ["provoked"],
}


def run_case(case, out):
    import torch

    from studies import stability
    torch.set_num_threads(1)
    rows = []
    for kw in SUITE[case]:
        rows += stability.CASES[case](**kw)
    m = machine()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as fh:
        for r in rows:
            r["machine"] = m
            fh.write(json.dumps(r, default=str) + "\n")
            print(r["case"], r["outcome"], r["detail"][:150], flush=True)
    return rows


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        return "x".join(str(x) for x in v)
    return "" if v is None else str(v)


def markdown(rows):
    m = rows[0].get("machine", "") if rows else ""
    out = [f"Machine: {m}.", ""]
    counts = {}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    out.append("Outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ".")
    for case, cols in COLUMNS.items():
        sel = [r for r in rows if r["case"] == case]
        if not sel:
            continue
        out += ["", f"### {case}", "", "| " + " | ".join(cols + ["outcome", "detail"]) + " |",
                "|" + "---|" * (len(cols) + 2)]
        for r in sel:
            out.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + f" | {r['outcome']} | "
                       + r["detail"].replace("|", "/") + " |")
    return "\n".join(out) + "\n"


def report(inputs, out_dir, copy_to=None):
    rows = []
    for p in inputs:
        with open(p) as fh:
            rows += [json.loads(line) for line in fh if line.strip()]
    order = {c: i for i, c in enumerate(SUITE)}
    rows.sort(key=lambda r: order.get(r["case"], 99))
    os.makedirs(out_dir, exist_ok=True)
    base = os.path.join(out_dir, "stability")
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(base + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in r.items()})
    with open(base + ".jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    md = markdown(rows)
    with open(base + ".md", "w") as fh:
        fh.write(md)
    if copy_to:
        os.makedirs(copy_to, exist_ok=True)
        for ext in (".md", ".csv", ".jsonl"):
            shutil.copy(base + ext, os.path.join(copy_to, "stability" + ext))
    print(md)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd")
    r = sub.add_parser("run")
    r.add_argument("case", choices=list(SUITE))
    r.add_argument("--out", required=True)
    p = sub.add_parser("report")
    p.add_argument("inputs", nargs="+")
    p.add_argument("--out-dir", required=True)
    p.add_argument("--copy-to")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run_case(a.case, a.out)
    elif a.cmd == "report":
        report(a.inputs, a.out_dir, a.copy_to)
    else:
        out_dir = os.path.join(ROOT, "results", "studies", "stability")
        files = []
        for case in SUITE:
            files.append(os.path.join(out_dir, f"{case}.jsonl"))
            run_case(case, files[-1])
        report(files, out_dir, os.path.join(os.path.dirname(HERE), "benchmarks", "results"))


if __name__ == "__main__":
    main()
