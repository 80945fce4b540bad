"""Step time of a periodic L^3 fluid, in process, for A/B comparisons of two versions on a noisy
machine: 20 warm-up steps, then 7 rounds of 20 steps; prints the best and the median round in ms
per step as JSON. Run it alternately from two checkouts (`git worktree add /tmp/base <commit>`):

    python benchmarks/step_time.py extended 2          # rule, threads [, L [, dtype]]
"""
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import engine  # noqa: E402,F401  (before torch: sets the OpenMP spin count, engine/__init__.py)
import torch  # noqa: E402

from engine.core.scene import Scene  # noqa: E402
from engine.core.simulation import Simulation  # noqa: E402


def main():
    rule, threads = sys.argv[1], int(sys.argv[2])
    L = int(sys.argv[3]) if len(sys.argv) > 3 else 64
    dtype = sys.argv[4] if len(sys.argv) > 4 else "float32"
    torch.set_num_threads(threads)
    dt = {"at_a": 0.02, "extended": 0.005}.get(rule, 0.1)
    sc = Scene.from_dict({"box": {"cells": [L, L, L]}, "fluid": {"rule": rule, "n0": 10, "dt": dt},
                          "run": {"seed": 1, "compile": True, "check_every": 0, "dtype": dtype}})
    sim = Simulation(sc)
    sim.run(20)
    rounds = []
    for _ in range(7):
        t0 = time.perf_counter()
        sim.run(20)
        rounds.append((time.perf_counter() - t0) / 20 * 1e3)
    rounds.sort()
    print(json.dumps({"rule": rule, "threads": threads, "cells": L, "dtype": dtype,
                      "best_ms": rounds[0], "median_ms": rounds[3]}))


if __name__ == "__main__":
    main()
