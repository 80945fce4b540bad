"""Issue 41: the fluid step with the native cell passes (engine/native/cell_sums.c) against the
torch passes, steps interleaved in one process (the VM's speed drifts within minutes).

    python benchmarks/native_fluid_interleaved.py [--rules at,at_a] [--cells 64] [--n0 10] [--steps 20] [--threads 1]

A periodic fluid per rule (L^3 cells, n0, dt = 0.1, float32, compiled, one thread); the steps
take turns over the rules and, within a rule, between the torch path (engine.native.rows_take
patched to False) and the native one. Medians over the steps, in ms and particle-steps/s.
"""
import argparse
import statistics
import sys
import os
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rules", default="at,at_a")
    ap.add_argument("--cells", type=int, default=64)
    ap.add_argument("--n0", type=float, default=10.0)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    import torch
    from engine import Scene, Simulation, native
    from engine.bench import compiled_graphs
    torch.set_num_threads(a.threads)
    real = native.rows_take
    sims = {}
    for rule in a.rules.split(","):
        sims[rule] = Simulation(Scene.from_dict({"box": {"cells": [a.cells] * 3},
                                                 "fluid": {"rule": rule, "n0": a.n0, "dt": 0.1},
                                                 "run": {"compile": True, "dtype": "float32", "seed": 1}}))
        for use in (False, True):
            native.rows_take = real if use else (lambda *x: False)
            sims[rule].run(a.warmup, progress=False)
    rows = {(r, p): [] for r in sims for p in ("torch", "native")}
    for _ in range(a.steps):
        for (rule, path), out in rows.items():
            native.rows_take = real if path == "native" else (lambda *x: False)
            sim, t = sims[rule], {}
            g = compiled_graphs()
            t0 = time.perf_counter()
            sim.step_timed(t)
            w = time.perf_counter() - t0
            if compiled_graphs() == g:
                out.append((w, t))
    native.rows_take = real
    n = {r: s.n_fluid for r, s in sims.items()}
    print(f"periodic L = {a.cells}, n0 = {a.n0:g}, dt = 0.1, float32, compiled, {a.threads} thread(s); interleaved steps, "
          f"medians of {min(len(v) for v in rows.values())}")
    print("| rule | path | ms/step | particle-steps/s | collision ms | quartiles of the step |")
    print("|---|---|---|---|---|---|")
    for (rule, path), out in rows.items():
        ms = 1e3 * statistics.median(w for w, _ in out)
        col = 1e3 * statistics.median(sum(v for k, v in t.items() if k.startswith("collide")) for _, t in out)
        q = statistics.quantiles([1e3 * w for w, _ in out], n=4)
        print(f"| {rule} | {path} | {ms:.1f} | {n[rule] / ms * 1e3:.3g} | {col:.1f} | {q[0]:.1f}-{q[2]:.1f} |")


if __name__ == "__main__":
    main()
