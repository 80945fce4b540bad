"""Eager steps with the rods' MD compiled alone (run.compile: auto between
scene.COMPILE_MD_AUTO_STEPS and COMPILE_AUTO_STEPS) against fully eager steps: the time of the
first steps (the MD's compilation) and the step time with its rod_md part, in alternating fresh
processes, one thread:

    python benchmarks/compile_md_only.py SCENE.yaml [rounds] [steps]

Run it on an otherwise idle machine; TORCHINDUCTOR_CACHE_DIR pointing at an empty folder
measures the compilation with an empty cache."""
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def one(path, mode, steps):
    sys.path.insert(0, ROOT)
    import engine  # noqa: F401  (before torch: OpenMP spin count)
    import torch
    from engine.core.scene import Scene
    from engine.core.simulation import Simulation
    torch.set_num_threads(1)
    d = Scene.from_yaml(path).to_dict()
    d["run"]["compile"] = False
    sim = Simulation(Scene.from_dict(d), md_compiled=(mode == "md_compiled"))
    t0 = time.perf_counter()
    sim.run(20)
    first = time.perf_counter() - t0
    t, t0 = {}, time.perf_counter()
    for _ in range(steps):
        sim.step_timed(t)
    wall = time.perf_counter() - t0
    print(json.dumps({"mode": mode, "first_20_steps_s": first, "ms_per_step": 1e3 * wall / steps,
                      "rod_md_ms": 1e3 * t["rod_md"] / steps}))


def main():
    a = sys.argv[1:]
    if a and a[0] == "--one":
        return one(a[1], a[2], int(a[3]))
    path = a[0] if a else os.path.join(ROOT, "benchmarks", "scenes", "small_slit.yaml")
    rounds, steps = (int(a[1]) if len(a) > 1 else 2), (int(a[2]) if len(a) > 2 else 60)
    rows = []
    for _ in range(rounds):
        for mode in ("eager", "md_compiled"):
            out = subprocess.run([sys.executable, __file__, "--one", path, mode, str(steps)],
                                 capture_output=True, text=True, check=True).stdout
            rows.append(json.loads(out.strip().splitlines()[-1]))
            print(json.dumps(rows[-1]), flush=True)
    for mode in ("eager", "md_compiled"):
        r = sorted(x["ms_per_step"] for x in rows if x["mode"] == mode)
        print(f"{mode}: median {r[len(r) // 2]:.1f} ms/step over {len(r)} processes")


if __name__ == "__main__":
    main()
