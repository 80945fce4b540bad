"""Small systems: the reduced-study slit (benchmarks/scenes/small_slit.yaml: 60 x 60 x 6,
MPCD-AT n0 = 5, 53 rods of R = 1.5, alpha = 3.25 at phi = 0.4, 10 MD substeps) with and without
rods, eager and compiled, 1 and 2 threads, with the per-operation breakdown.

    python benchmarks/bench_small.py [--repeats 3] [--threads 1,2] [--modes eager,compiled]
                                     [--code . --code /path/to/old/checkout]

Every configuration runs `--repeats` times; the configurations (and the code versions given
with --code, e.g. a `git worktree` of an older commit) take turns, so that a drifting machine
affects all of them alike. Reported: medians of the step time, the rods/no-rods ratio and the
fluid particle-steps/s. Each run is a fresh process (the timing loop below needs only
`Simulation`, so older checkouts can be timed too). Writes benchmarks/results/small_cpu<tag>.{md,jsonl}.
Run it on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENE = os.path.join(HERE, "scenes", "small_slit.yaml")

TIMER = r"""
import json, sys, time
import torch
torch.set_num_threads(int(sys.argv[2]))
from engine import Scene, Simulation
cfg = json.loads(sys.argv[1])
sim = Simulation(Scene.from_dict(cfg["scene"]))
# time steps one at a time, leaving out any step in which torch.compile built a graph:
# engine.bench.timed_steps of this checkout, whose source _timer() puts on the next line, so that
# older checkouts without it are timed the same way
TIMING_CODE
sim.run(cfg["warmup"])
wall, t, kept, left_out = timed_steps(sim, cfg["steps"], breakdown=True)
print(json.dumps({"ms_per_step": 1e3 * wall / kept, "n_fluid": sim.n_fluid,
                  "n_rods": 0 if sim.rods is None else int(sim.rods.position.shape[0]),
                  "steps_left_out_compiling": left_out,
                  "breakdown_ms": {k: 1e3 * v / kept for k, v in t.items()}}))
"""


def _timer():
    import inspect
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    from engine import bench
    return TIMER.replace("TIMING_CODE", inspect.getsource(bench.compiled_graphs) + "\n\n"
                         + inspect.getsource(bench.timed_steps))


def scene_dict(rods: bool, compiled: bool, scene=None):
    import yaml
    d = yaml.safe_load(open(scene or SCENE))
    d.setdefault("run", {}).update(compile=compiled, check_every=0)
    d["rods"]["enabled"] = rods
    return d


def run_once(code, rods, compiled, threads, steps, warmup, scene=None):
    cfg = {"scene": scene_dict(rods, compiled, scene), "steps": steps, "warmup": warmup}
    env = {**os.environ, "PYTHONPATH": os.path.abspath(code), "OMP_NUM_THREADS": str(threads)}
    out = subprocess.check_output([sys.executable, "-c", _timer(), json.dumps(cfg), str(threads)], text=True,
                                  cwd=os.path.abspath(code), env=env, stderr=subprocess.DEVNULL)
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--modes", default="eager,compiled")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--code", action="append", help="checkout to time (default: this one); repeat to compare")
    ap.add_argument("--tag", default="")
    ap.add_argument("--scene", default=SCENE, help="the scene (default: the small slit); the chi study's largest: "
                                                   "benchmarks/scenes/chi_alpha325_phi077.yaml")
    a = ap.parse_args()
    codes = a.code or [ROOT]
    configs = [(code, th, mode, rods) for th in map(int, a.threads.split(",")) for mode in a.modes.split(",")
               for code in codes for rods in (False, True)]
    samples = {c: [] for c in configs}
    for r in range(a.repeats):
        for c in configs:
            code, th, mode, rods = c
            samples[c].append(run_once(code, rods, mode == "compiled", th, a.steps, a.warmup, a.scene))
            print(f"repeat {r + 1}: {os.path.basename(os.path.abspath(code))} {th} thr {mode} "
                  f"{'rods' if rods else 'no rods'}: {samples[c][-1]['ms_per_step']:.2f} ms", flush=True)
    machine = f"{platform.node()} {platform.machine()} {os.cpu_count()} cores"
    rows, lines = [], ["| code | threads | mode | ms/step without rods | ms/step with rods | ratio | "
                       "fluid particle-steps/s with rods | rod operations ms (median run) |",
                       "|---|---|---|---|---|---|---|---|"]
    for code in codes:
        for th in map(int, a.threads.split(",")):
            for mode in a.modes.split(","):
                base, rods = samples[(code, th, mode, False)], samples[(code, th, mode, True)]
                t0 = statistics.median(s["ms_per_step"] for s in base)
                t1 = statistics.median(s["ms_per_step"] for s in rods)
                med = min(rods, key=lambda s: abs(s["ms_per_step"] - t1))
                rod_ops = {k: round(v, 2) for k, v in med["breakdown_ms"].items()
                           if k in ("bounce_back_rods", "rod_ghosts", "rod_ghost_momentum", "rod_md", "repair_overlaps")}
                pss = med["n_fluid"] / (t1 * 1e-3)
                row = {"code": os.path.abspath(code), "threads": th, "mode": mode, "ms_without": t0, "ms_with": t1,
                       "ratio": t1 / t0, "particle_steps_per_s_with_rods": pss, "rod_ops_ms": rod_ops,
                       "all_without": [s["ms_per_step"] for s in base], "all_with": [s["ms_per_step"] for s in rods],
                       "breakdown_with": med["breakdown_ms"], "n_rods": med["n_rods"], "machine": machine}
                rows.append(row)
                lines.append(f"| {os.path.basename(os.path.abspath(code))} | {th} | {mode} | {t0:.2f} | {t1:.2f} | "
                             f"{t1 / t0:.2f} | {pss:.3g} | " + ", ".join(f"{k} {v}" for k, v in rod_ops.items()) + " |")
    late = [s.get("steps_left_out_compiling", 0) for v in samples.values() for s in v]
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", f"small_cpu{a.tag}.jsonl"), "w") as fh:
        for row in rows:
            fh.write(json.dumps(row) + "\n")
    with open(os.path.join(HERE, "results", f"small_cpu{a.tag}.md"), "w") as fh:
        fh.write(f"# Small slit with rods ({machine})\n\n`python benchmarks/bench_small.py "
                 f"{' '.join(sys.argv[1:])}`: medians of {a.repeats} alternating runs, {a.steps} timed steps "
                 f"after {a.warmup}; steps in which torch.compile built a graph were left out and replaced "
                 f"({sum(late)} in all runs).\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
