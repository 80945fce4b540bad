"""Temperature of the extended rule with and without the angular-momentum correction of eq. (2)
(paper I) and with restore_kT (engine.fluid.extended.restore_kinetic_energy).

    python studies/extended_temperature.py N0 DT [L]     # appends rows for seeds 1-3
    python studies/extended_temperature.py --table        # writes the Markdown table

Rows go to benchmarks/results/extended_temperature.jsonl, the table to extended_temperature.md."""
from __future__ import annotations

import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(os.path.dirname(HERE), "benchmarks", "results")
VARIANTS = {(False, False): "no correction", (True, False): "eq. (2) as printed", (True, True): "eq. (2) + restore_kT"}


def run(n0, dt, L=6, seeds=(1, 2, 3), steps=8000, equilibration=4000):
    from engine import Scene, Simulation
    with open(os.path.join(RESULTS, "extended_temperature.jsonl"), "a") as fh:
        for seed in seeds:
            for am, restore in VARIANTS:
                sc = Scene.from_dict({"box": {"cells": [L, L, L]},
                                      "fluid": {"rule": "extended", "n0": n0, "dt": dt, "angular_momentum": am,
                                                "restore_kT": restore},
                                      "observables": {"every": 2, "temperature": True, "pressure": True},
                                      "run": {"steps": steps, "equilibration": equilibration, "seed": seed,
                                              "dtype": "float32"}})
                t = time.time()
                sim = Simulation(sc)
                sim.run(steps + equilibration)
                row = dict(n0=n0, dt=dt, L=L, seed=seed, am=am, restore=restore, wall=time.time() - t,
                           **{k: float(v) for k, v in sim.summary().items()})
                fh.write(json.dumps(row) + "\n")
                fh.flush()


def table():
    from engine.stats import seed_consistency
    with open(os.path.join(RESULTS, "extended_temperature.jsonl")) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    out = ["# Temperature of the extended rule with and without the angular-momentum correction", "",
           "6³ cells, c = 0.01, bounded, float32, 4000 equilibration + 8000 sampled steps per seed, one thread",
           "each on the 2-core VM while the reduced study ran (`studies/extended_temperature.py`). kT is the",
           "kinetic temperature about the mean velocity (kT_global); the error of the mean is the larger of the",
           "stated and the scattered one (engine.stats.seed_consistency).", "",
           "| n0 | dt | collision | seeds | kT ± error | seed scatter | chi² (dof) | P |", "|---|---|---|---|---|---|---|---|"]
    for k in sorted({(r["n0"], r["dt"], r["am"], r["restore"]) for r in rows}):
        rr = [r for r in rows if (r["n0"], r["dt"], r["am"], r["restore"]) == k]
        s = seed_consistency([r["kT_global"] for r in rr], [r["kT_global_err"] for r in rr])
        p = seed_consistency([r["P"] for r in rr], [r["P_err"] for r in rr])
        out.append(f"| {k[0]:g} | {k[1]:g} | {VARIANTS[(k[2], k[3])]} | {len(rr)} | {s['mean']:.4f} ± "
                   f"{s['error_of_mean']:.4f} | {s['scatter']:.4f} | {s['chi2']:.2f} ({s['dof']}) | "
                   f"{p['mean']:.3f} ± {p['error_of_mean']:.3f} |")
    with open(os.path.join(RESULTS, "extended_temperature.md"), "w") as fh:
        fh.write("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    if sys.argv[1:] == ["--table"]:
        table()
    else:
        run(float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 6)
