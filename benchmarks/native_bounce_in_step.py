"""Issue 40: the rods' bounce-back as the native pass (engine/native/rod_bounce.c, the engine's
CPU path) against the torch pass it replaces, timed inside the real step.

    python benchmarks/native_bounce_in_step.py [--scene small|chi] [--repeats 3] [--eager]
    python benchmarks/native_bounce_in_step.py --interleaved [--scene small|chi] [--steps 150]

Variants, each a fresh process, alternating: `torch` (engine.native.takes, rows_take and
md_takes patched to False, so the torch passes run: the rods' search kernels and
rod_bounce_hits, MPCD-AT+a's at_a_sums and at_a_finish, the MD substeps), `native` (the engine as it is), `norods` (the same scene without rods). One thread; `--steps` timed steps after
`--warmup`, with the per-operation breakdown. Run it on an otherwise idle machine.

`--interleaved`: one process holds the scene with rods and the scene without, and the steps
take turns: a torch step, a native step (the same simulation, the path switched), a step without
rods on each path (each ratio is against the no-rods step of its own path). Medians over the steps. On a VM whose speed drifts by tens of per cent within minutes this
is the comparison that holds: every variant sees the same machine state.
"""
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

SCENES = {"small": "small_slit.yaml", "chi": "chi_alpha325_phi077.yaml"}
ROD_OPS = ("bounce_back_rods", "rod_ghosts", "rod_ghost_momentum", "rod_md", "repair_overlaps")
OPS = ROD_OPS + ("collide_at", "collide_at_a")


def _paths(native, use):
    """Switch the engine's native passes on (use) or off (the torch passes)."""
    if not hasattr(native, "_real"):
        native._real = (native.takes, native.rows_take, native.md_takes)
    native.takes, native.rows_take, native.md_takes = native._real if use else ((lambda *a: False),) * 3


def _scene(name, rods, compiled):
    import yaml
    d = yaml.safe_load(open(os.path.join(ROOT, "benchmarks", "scenes", SCENES[name])))
    d["run"].update(compile=compiled, check_every=0)
    d["rods"]["enabled"] = rods
    return d


def time_variant(variant, scene, compiled, steps, warmup):
    import torch
    from engine import Scene, Simulation, native
    from engine.bench import timed_steps
    torch.set_num_threads(1)
    if variant == "torch":
        _paths(native, False)
    sim = Simulation(Scene.from_dict(_scene(scene, variant != "norods", compiled)))
    sim.run(warmup, progress=False)
    wall, t, kept, left = timed_steps(sim, steps, breakdown=True)
    return {"variant": variant, "ms": 1e3 * wall / kept, "left_out": left, "native": native.available(),
            "breakdown": {k: 1e3 * v / kept for k, v in t.items()}}


def interleaved(scene, compiled, steps, warmup):
    import torch
    from engine import Scene, Simulation, native
    from engine.bench import compiled_graphs
    torch.set_num_threads(1)
    rods = Simulation(Scene.from_dict(_scene(scene, True, compiled)))
    bare = Simulation(Scene.from_dict(_scene(scene, False, compiled)))
    for path in ("torch", "native"):
        _paths(native, path == "native")
        rods.run(warmup, progress=False)
    bare.run(warmup, progress=False)
    rows = {"torch": [], "native": [], "norods (torch)": [], "norods": []}
    import time
    for _ in range(steps):
        for v in rows:
            _paths(native, "torch" not in v)
            sim = bare if v.startswith("norods") else rods
            g, t = compiled_graphs(), {}
            t0 = time.perf_counter()
            sim.step_timed(t)
            wall = time.perf_counter() - t0
            if compiled_graphs() == g:
                rows[v].append((wall, t))
    _paths(native, True)
    import statistics as st
    med = {v: 1e3 * st.median(w for w, _ in r) for v, r in rows.items()}
    print(f"scene {scene}, {'compiled' if compiled else 'eager'}, one thread, interleaved steps, medians of "
          f"{min(len(r) for r in rows.values())}")
    ops_run = [k for k in OPS if any(k in t for _, t in rows["torch"])]
    print("| variant | ms/step | against no rods | " + " | ".join(ops_run) + " | quartiles of the step |")
    print("|---" * (4 + len(ops_run)) + "|")
    for v, r in rows.items():
        ops = " | ".join(f"{1e3 * st.median(t.get(k, 0.0) for _, t in r):.2f}" for k in ops_run)
        q = st.quantiles([1e3 * w for w, _ in r], n=4)
        base = med["norods (torch)"] if "torch" in v else med["norods"]
        print(f"| {v} | {med[v]:.2f} | {med[v] / base:.2f} | {ops} | {q[0]:.2f}-{q[2]:.2f} |")


def main():
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", choices=sorted(SCENES), default="small")
    ap.add_argument("--variant")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--eager", action="store_true")
    ap.add_argument("--interleaved", action="store_true")
    a = ap.parse_args()
    if a.interleaved:
        return interleaved(a.scene, not a.eager, a.steps, a.warmup)
    if a.variant:
        print(json.dumps(time_variant(a.variant, a.scene, not a.eager, a.steps, a.warmup)))
        return
    rows = []
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for _ in range(a.repeats):
        for v in ("torch", "native", "norods"):
            cmd = [sys.executable, __file__, "--variant", v, "--scene", a.scene, "--steps", str(a.steps),
                   "--warmup", str(a.warmup)] + (["--eager"] if a.eager else [])
            out = subprocess.check_output(cmd, text=True, env=env, stderr=subprocess.DEVNULL)
            rows.append(json.loads(out.strip().splitlines()[-1]))
            print(json.dumps(rows[-1]), flush=True)
    base = statistics.median(r["ms"] for r in rows if r["variant"] == "norods")
    print(f"\nscene {a.scene}, {'eager' if a.eager else 'compiled'}, one thread, medians of {a.repeats}")
    print("| variant | ms/step | against no rods | " + " | ".join(ROD_OPS) + " | the rounds |")
    print("|---" * (4 + len(ROD_OPS)) + "|")
    for v in ("torch", "native", "norods"):
        rs = [r for r in rows if r["variant"] == v]
        ms = statistics.median(r["ms"] for r in rs)
        ops = " | ".join(f"{statistics.median(r['breakdown'].get(k, 0.0) for r in rs):.2f}" for k in ROD_OPS)
        runs = ", ".join(f"{r['ms']:.2f}" for r in rs)
        print(f"| {v} | {ms:.2f} | {ms / base:.2f} | {ops} | {runs} |")


if __name__ == "__main__":
    main()
