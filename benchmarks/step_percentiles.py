"""Per-operation step-time percentiles of a scene, in process, for A/B comparisons on a noisy
machine (a slow spell only adds time, so low percentiles of single steps compare best). Compiled,
`warmup` steps, then `steps` steps timed one by one with `Simulation.step_timed`; prints, as JSON,
(min, 20th percentile, median) in ms for the step and for each plan operation. Run it
alternately from two checkouts (`git worktree add /tmp/base <commit>`):

    python benchmarks/step_percentiles.py [scene.yaml] [steps] [warmup] [threads]
"""
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.getcwd())       # the checkout it is run from (A/B), else this one
sys.path.insert(1, ROOT)
import engine  # noqa: E402,F401  (before torch: sets the OpenMP spin count, engine/__init__.py)
import torch  # noqa: E402
import yaml  # noqa: E402

from engine.core.scene import Scene  # noqa: E402
from engine.core.simulation import Simulation  # noqa: E402


def _q(a, f):
    a = sorted(a)
    return 1e3 * a[int(f * (len(a) - 1))]


def main():
    a = sys.argv[1:]
    scene = a[0] if a else os.path.join(ROOT, "benchmarks", "scenes", "small_slit.yaml")
    steps, warmup = (int(a[1]) if len(a) > 1 else 200), (int(a[2]) if len(a) > 2 else 80)
    torch.set_num_threads(int(a[3]) if len(a) > 3 else 1)
    d = yaml.safe_load(open(scene))
    d.setdefault("run", {}).update(compile=True, check_every=0)
    sim = Simulation(Scene.from_dict(d))
    sim.run(warmup)
    per, tot = {}, []
    for _ in range(steps):
        t = {}
        t0 = time.perf_counter()
        sim.step_timed(t)
        tot.append(time.perf_counter() - t0)
        for k, v in t.items():
            per.setdefault(k, []).append(v)
    out = {"step": [_q(tot, f) for f in (0.0, 0.2, 0.5)]}
    out.update({k: [_q(v, f) for f in (0.0, 0.2, 0.5)] for k, v in per.items()})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
