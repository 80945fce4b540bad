"""Slip at the slit walls: Poiseuille flow between walls z = 0 and z = Lz for each collision rule,
with the papers' zero-mean ghosts (`boundaries.walls.ghosts: thermal`, thesis eq. 3.16) and with
the reflected-mean ghosts (`mirror`, engine.boundaries.walls.wall_ghost_state).

    python studies/wall_slip.py [--rules srd at at_a extended] [--seeds 1 2] [--time 600] [--table]

The profile v_x(z) (2 bins per cell) is fitted per sample by A [z (Lz - z) - w^2/12] + B (the
bin average of the parabola), so v_slip = B, the slip length b = B / (A Lz) (the distance beyond
the wall where the parabola extrapolates to zero), and eta = n0 m g / (2 A); errors are block
errors of the per-sample fits (with the autocorrelation floor). Writes
benchmarks/results/wall_slip.{jsonl,md}."""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from engine import Scene, Simulation
from engine.fluid import rules
from engine.boundaries.walls import WALL_FLOW_TIME
from engine.stats import block_error, seed_consistency
from engine.fluid import rules

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(os.path.dirname(HERE), "benchmarks", "results")


def slip_run(rule, ghosts, seed=1, cells=(12, 12, 10), time_units=300.0, v_max=0.1):
    """One Poiseuille run between walls; returns the fitted slip length, eta and kT."""
    f = rules.paper_parameters(rule)
    Lz = cells[2]
    eta_guess = rules.viscosity(f)["total"]
    g = 8 * eta_guess * v_max / (f["n0"] * Lz * Lz)
    tau = f["n0"] * Lz * Lz / (np.pi ** 2 * eta_guess)
    eq = int(np.ceil(8 * tau / f["dt"]))
    steps = int(np.ceil(time_units / f["dt"]))
    every = max(1, int(round(0.5 / f["dt"])))
    sc = Scene.from_dict({"box": {"cells": list(cells)}, "fluid": f,
                          "boundaries": {"walls": {"enabled": True, "ghosts": ghosts},
                                         "body_force": {"kind": "uniform", "g": [g, 0.0, 0.0]}},
                          "observables": {"every": every, "temperature": True, "profiles": [{"quantity": "vx", "axis": "z", "bins": 2 * Lz}]},
                          "run": {"steps": steps, "equilibration": eq, "seed": seed, "dtype": "float32"}})
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(eq + steps)
    prof = next(o for o in sim.observers if o.name.startswith("profile"))
    kT, kT_err = sim.summary()["kT_global"], sim.summary()["kT_global_err"]
    a, z, w = prof.series(), prof.centres(), 0.5
    basis = np.stack([z * (Lz - z) - w * w / 12.0, np.ones_like(z)], 1)
    coef = np.linalg.lstsq(basis, a.T, rcond=None)[0]
    A, eA = block_error(coef[0])
    B, eB = block_error(coef[1])
    b = B / (A * Lz)
    eta = f["n0"] * g / (2 * A)
    return {"rule": rule, "ghosts": ghosts, "seed": seed, "cells": list(cells), "n0": f["n0"], "dt": f["dt"],
            "g": g, "time_units": time_units, "equilibration": eq, "steps": steps,
            "slip_length": b, "slip_length_err": abs(b) * float(np.hypot(eB / B if B else 0.0, eA / A)) if B else abs(eB / (A * Lz)),
            "v_slip_over_vmax": B / (A * Lz * Lz / 4), "eta": eta, "eta_err": eta * eA / A,
            "eta_reference": rules.viscosity_references(f)[0]["value"],
            "eta_reference_kind": rules.viscosity_references(f)[0]["kind"], "kT": kT, "kT_err": kT_err,
            "wall_flow_time": WALL_FLOW_TIME if ghosts == "mirror" else None,
            "wall_s": time.perf_counter() - t0}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rules", nargs="+", default=["srd", "at", "at_a", "extended"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--time", type=float, default=600.0, help="sampled time units per run")
    ap.add_argument("--cells", type=int, nargs=3, default=[24, 24, 10])
    ap.add_argument("--vmax", type=float, default=0.15)
    ap.add_argument("--table", action="store_true", help="only rewrite wall_slip.md from the jsonl")
    ap.add_argument("--ghosts", nargs="+", default=["thermal", "mirror"])
    a = ap.parse_args()
    os.makedirs(RESULTS, exist_ok=True)
    if not a.table:
        with open(os.path.join(RESULTS, "wall_slip.jsonl"), "a") as fh:
            for rule in a.rules:
                for ghosts in a.ghosts:
                    for seed in a.seeds:
                        r = slip_run(rule, ghosts, seed, cells=tuple(a.cells), time_units=a.time, v_max=a.vmax)
                        fh.write(json.dumps(r) + "\n")
                        fh.flush()
                        print(json.dumps(r), flush=True)
    table()


def _window(r):
    """The mirror ghosts' wall-flow averaging time of a run (before WALL_FLOW_TIME: 50 steps)."""
    if r["ghosts"] != "mirror":
        return 0.0
    return float(r.get("wall_flow_time") or 50 * r["dt"])


def table():
    """benchmarks/results/wall_slip.md from every run in wall_slip.jsonl."""
    # the table over every run in the jsonl (several invocations may have appended to it)
    with open(os.path.join(RESULTS, "wall_slip.jsonl")) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    rules = list(dict.fromkeys(r["rule"] for r in rows))
    lines = ["| rule | ghosts (mirror: wall-flow average) | box | time units | seeds | slip length b / a0 | v_slip / v_max | eta (curvature) "
             "| reference (kind) | kT | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    groups = dict.fromkeys((r["rule"], r["ghosts"], _window(r)) for r in rows)
    for rule, ghosts, win in sorted(groups, key=lambda k: (rules.index(k[0]), k[1] != "thermal", k[2])):
        rr = [r for r in rows if (r["rule"], r["ghosts"], _window(r)) == (rule, ghosts, win)]
        label = ghosts if ghosts == "thermal" else f"mirror, {win:g} time unit{'' if win == 1 else 's'}"
        sb = seed_consistency([r["slip_length"] for r in rr], [r["slip_length_err"] for r in rr])
        se = seed_consistency([r["eta"] for r in rr], [r["eta_err"] for r in rr])
        vs = np.mean([r["v_slip_over_vmax"] for r in rr])
        kt = seed_consistency([r["kT"] for r in rr], [r["kT_err"] for r in rr])
        lines.append(f"| {rule} | {label} | {'×'.join(map(str, rr[0]['cells']))} | {rr[0]['time_units']:.0f} | "
                     f"{len(rr)} | {sb['mean']:+.3f} ± {sb['error_of_mean']:.3f} | "
                     f"{100 * vs:+.1f} % | {se['mean']:.2f} ± {se['error_of_mean']:.2f} | "
                     f"{rr[0]['eta_reference']:.2f} ({rr[0]['eta_reference_kind']}) | "
                     f"{kt['mean']:.4f} ± {kt['error_of_mean']:.4f} | {sum(r['wall_s'] for r in rr):.0f} |")
    md = "\n".join(lines) + "\n"
    with open(os.path.join(RESULTS, "wall_slip.md"), "w") as fh:
        fh.write(md)
    print(md)


if __name__ == "__main__":
    main()
