"""Error against run time (issue: error vs run time; first part).

For each collision rule and validation case, runs `mpcd validate` at increasing run lengths
and records (rule, case, parameters, steps, wall seconds, particle-steps, error against theory,
statistical error). Writes benchmarks/results/error_vs_runtime.{jsonl,md} and a log-log figure
"error vs wall time" per case (benchmarks/results/error_vs_runtime.png).

    python benchmarks/error_vs_runtime.py [--jobs 2]

Cases: viscosity by Lees-Edwards shear (papers' parameters per rule, small boxes) and the
extended rule's equation of state. Each point is one run with its own seed.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from validation_table import run_case  # noqa: E402

SHEAR_STEPS = {"srd": 8000, "at": 8000, "at_a": 10000, "extended": 40000}   # the defaults
FRACTIONS = (1 / 16, 1 / 8, 1 / 4, 1 / 2, 1)


def cases():
    for rule, full in SHEAR_STEPS.items():
        for k, fr in enumerate(FRACTIONS):
            yield ["shear", "--rule", rule, "--steps", str(int(full * fr)), "--seed", str(11 + k)]
    for k, steps in enumerate((250, 500, 1000, 2000, 4000)):
        yield ["eos", "--rule", "extended", "--steps", str(steps), "--cells", "8", "--seed", str(21 + k)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    with ThreadPoolExecutor(a.jobs) as ex:
        rows = [r for r in ex.map(run_case, list(cases())) if "measured" in r]
    out = os.path.join(HERE, "results", "error_vs_runtime")
    with open(out + ".jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps({k: v for k, v in r.items() if k not in ("profile_y", "profile_vx")}) + "\n")
    lines = ["| case | rule | steps | wall s | particle-steps | measured | theory | |error| | stat. error |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['rule']} | {r['steps']} | {r['wall_s']:.1f} | {r['particle_steps']:.3g} | "
                     f"{r['measured']:.4g} | {r['theory']:.4g} | {100 * abs(r['rel_error']):.2f} % | "
                     f"{100 * r['rel_stat_error']:.2f} % |")
    with open(out + ".md", "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, case in zip(axes, ("shear", "eos")):
        for rule in ("srd", "at", "at_a", "extended"):
            pts = sorted((r["wall_s"], abs(r["rel_error"]), r["rel_stat_error"]) for r in rows
                         if r["case"] == case and r["rule"] == rule)
            if not pts:
                continue
            w, e, s = zip(*pts)
            line, = ax.loglog(w, s, "-", label=f"{rule}: statistical error")
            ax.loglog(w, e, "o", color=line.get_color(), label=f"{rule}: |measured − theory|")
        ax.set_xlabel("wall time (s, one core)")
        ax.set_ylabel("relative error")
        ax.set_title({"shear": "viscosity (Lees–Edwards)", "eos": "pressure, extended rule"}[case])
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out + ".png", dpi=120)


if __name__ == "__main__":
    main()
