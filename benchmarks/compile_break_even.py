"""Break-even of run.compile: the compilation time against the time a compiled step saves.

    python benchmarks/compile_break_even.py [--threads 1] [--only SUBSTRING] [--tag _machine]

For each scene, in a fresh process per mode (the inductor cache is emptied, so the compilation is
paid in full): the wall time of 120 steps and the steady step time (median of the last 40), compiled and eager.
Compilation time = the compiled run's excess over 120 steady steps minus the eager run's (graphs
built after the first steps, e.g. at the rods' first full overlap search, count too); break-even steps =
compilation time / (eager step - compiled step). Writes benchmarks/results/compile_break_even{tag}.{md,jsonl}
(--only: the scenes whose name contains SUBSTRING).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENES = {
    "small slit with rods (benchmarks/scenes/small_slit.yaml)": os.path.join(HERE, "scenes", "small_slit.yaml"),
    "periodic MPCD-AT fluid, L = 32, n0 = 10": {"box": {"cells": [32, 32, 32]}, "fluid": {"rule": "at", "n0": 10}},
    "periodic extended fluid, L = 32, n0 = 20": {"box": {"cells": [32, 32, 32]},
                                                 "fluid": {"rule": "extended", "n0": 20, "dt": 0.005}},
}
TIMER = r"""
import json, sys, time, statistics
import torch
torch.set_num_threads(int(sys.argv[3]))
from engine import Scene, Simulation
scene = json.loads(sys.argv[1]); compiled = sys.argv[2] == "1"
if isinstance(scene, str):
    scene = Scene.from_yaml(scene).to_dict()
scene.setdefault("run", {}).update(compile=compiled, check_every=0)   # rng auto: torch eager, counter compiled
t0 = time.perf_counter()
sim = Simulation(Scene.from_dict(scene))
sim.run(5)
first = time.perf_counter() - t0
times = []
for _ in range(int(sys.argv[4]) - 5):
    t = time.perf_counter(); sim.step(); times.append(time.perf_counter() - t)
# the steady step: the median of the last 40 steps; the whole run's excess over it is the start-up
# (compilation, including graphs first built after step 5, e.g. at the rods' first full search)
step = statistics.median(times[-40:])
print(json.dumps({"first5_s": first, "step_s": step, "total_s": first + sum(times), "steps": int(sys.argv[4])}))
"""


def run(scene, compiled, threads, steps=120):
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "PYTHONPATH": ROOT,
           "TORCHINDUCTOR_CACHE_DIR": tempfile.mkdtemp(prefix="inductor_")}
    out = subprocess.check_output([sys.executable, "-c", TIMER, json.dumps(scene), "1" if compiled else "0",
                                   str(threads), str(steps)], text=True, env=env, cwd=ROOT, stderr=subprocess.DEVNULL)
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--only", default="", help="only the scenes whose name contains this")
    ap.add_argument("--tag", default="", help="suffix of the result files (another machine)")
    a = ap.parse_args()
    rows = []
    lines = ["| scene | compilation s | eager ms/step | compiled ms/step | break-even steps |", "|---|---|---|---|---|"]
    for name, scene in SCENES.items():
        if a.only not in name:
            continue
        c, e = run(scene, True, a.threads), run(scene, False, a.threads)
        compile_s = (c["total_s"] - c["steps"] * c["step_s"]) - (e["total_s"] - e["steps"] * e["step_s"])
        saved = e["step_s"] - c["step_s"]
        be = compile_s / saved if saved > 0 else float("inf")
        rows.append({"scene": name, "compile_s": compile_s, "eager_step_s": e["step_s"], "compiled_step_s": c["step_s"],
                     "break_even_steps": be, "threads": a.threads, "machine": platform.node()})
        lines.append(f"| {name} | {compile_s:.1f} | {1e3 * e['step_s']:.2f} | {1e3 * c['step_s']:.2f} | {be:.0f} |")
        print(lines[-1], flush=True)
    with open(os.path.join(HERE, "results", f"compile_break_even{a.tag}.jsonl"), "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    with open(os.path.join(HERE, "results", f"compile_break_even{a.tag}.md"), "w") as fh:
        fh.write(f"# Break-even of run.compile ({platform.node()}, {platform.machine()} {os.cpu_count()} cores, {a.threads} thread)\n\n"
                 "`python benchmarks/compile_break_even.py`; run.rng auto (torch draws eager, counter draws compiled), as run.compile: auto chooses between them. Each mode starts with an empty inductor cache, so the compilation is paid in full (a warm cache makes it much cheaper).\n\n"
                 + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
