"""Validation tables of the fluid engine (issue: fluid engine, must-show 2 and 3).

    python studies/validation_table.py viscosity   # eta by Lees-Edwards, Poiseuille, Kolmogorov, 4 rules, 3 seeds
    python studies/validation_table.py eos         # P/P_id and beta/beta_id vs n0, extended rule
    python studies/validation_table.py swim        # single-rod swim speed vs aspect ratio

Each case is one `mpcd validate ... --json` run (engine.validate) at its defaults; results go to
benchmarks/results/<table>.jsonl (one JSON object per case) and a Markdown table <table>.md.
Runs cases in `--jobs` worker processes with one thread each.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(os.path.dirname(HERE), "benchmarks", "results")
#: seeds per viscosity case: the error quoted is the larger of the stated and the scattered
#: error of the mean, and chi^2 of the seeds says whether the stated errors cover the scatter
SEEDS = 3


def cases(table, only=None):
    """The cases of a table; `only`: a set of "case:rule" (or "case", "rule") names to keep."""
    if table == "viscosity":
        for rule in ("srd", "at", "at_a", "extended"):
            for case in ("shear", "poiseuille", "kolmogorov"):
                if only and not ({f"{case}:{rule}", case, rule} & only):
                    continue
                yield [case, "--rule", rule, "--seeds", str(SEEDS)]
    elif table == "swim":
        for alpha in (1.0, 1.75, 2.5, 3.25, 4.0, 4.75):
            yield ["swim", "--rule", "at", "--aspect-ratio", str(alpha), "--cells", "24", "--steps", "1500"]
    elif table == "eos":
        for prob in ("bounded", "linear"):
            for n0 in (7, 10, 15, 20, 25, 30, 35):
                yield ["eos", "--rule", "extended", "--n0", str(n0), "--dt", "0.005", "--probability", prob,
                       "--compressibility", "--cells", "8", "--steps", "3000"]


def run_case(args):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "engine.cli", "validate", *args, "--threads", "1", "--json"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=os.path.dirname(HERE))
    if r.returncode:
        return {"args": args, "error": r.stderr.strip()}
    out = json.loads(r.stdout)
    out["command"] = "mpcd validate " + " ".join(args) + " --json"
    return out


def markdown(table, rows):
    if table == "viscosity":
        lines = ["| rule | method | box | time units per seed | seeds | eta ± error | seed scatter | chi² (dof) "
                 "| reference (kind) | rel. difference | wall s |",
                 "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if "error" in r and "measured" not in r:
                continue
            box = "×".join(str(c) for c in r["cells"])
            tu = r["steps"] * r["dt"]
            chi2 = f"{r['chi2']:.2f} ({r['dof']})" + ("" if r.get("errors_cover_scatter") else " ✗")
            lines.append(f"| {r['rule']} | {r['case']} | {box} | {tu:.0f} | {r.get('seeds', 1)} | "
                         f"{r['measured']:.3f} ± {r['stat_error']:.3f} | {r.get('scatter', float('nan')):.3f} | {chi2} | "
                         f"{r['theory']:.3f}" + (f" ± {r['theory_error']:.2f}" if r.get("theory_error") else "")
                         + f" ({r.get('reference_kind', '')}) | {100 * r['rel_error']:+.1f} % | {r['wall_s']:.0f} |")
    elif table == "swim":
        lines = ["| alpha | v/v0 measured | eq. (15) estimate | papers | box | steps | wall s |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            if "measured" not in r:
                continue
            lines.append(f"| {r['aspect_ratio']:.2f} | {r['measured']:.3f} ± {r['stat_error']:.3f} | {r['theory']:.3f} | "
                         f"1.1-1.2 | {r['cells']} | {r['steps']} | {r['wall_s']:.0f} |")
    else:
        lines = ["| probability | n0 | P/P_id measured | theory | rel. error | beta/beta_id measured | theory |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            if "measured" not in r:
                continue
            lines.append(f"| {r['probability']} | {r['n0']:g} | {r['measured']:.4f} ± {r['stat_error']:.4f} | "
                         f"{r['theory']:.4f} | {100 * r['rel_error']:+.2f} % | {r['beta_ratio']:.3f} ± "
                         f"{r['beta_ratio_err']:.3f} | {r['beta_ratio_theory']:.3f} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("table", choices=["viscosity", "eos", "swim"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="+", help="viscosity: keep only these case:rule, case or rule names")
    a = ap.parse_args()
    os.makedirs(RESULTS, exist_ok=True)
    todo = list(cases(a.table, set(a.only or ())))
    with ThreadPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(run_case, todo))
    with open(os.path.join(RESULTS, f"{a.table}.jsonl"), "w") as fh:
        for r in rows:
            r["machine"] = f"{platform.node()} {os.cpu_count()} cores"
            fh.write(json.dumps({k: v for k, v in r.items() if k not in ("profile_y", "profile_vx")}) + "\n")
    md = markdown(a.table, rows)
    with open(os.path.join(RESULTS, f"{a.table}.md"), "w") as fh:
        fh.write(md)
    print(md)


if __name__ == "__main__":
    main()
