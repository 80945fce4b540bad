"""Per-kernel time of a compiled periodic fluid step: every fused kernel of the step
(engine.core.kernels) wrapped with a timer, next to the plan operations' times (what an
operation spends outside its kernels is the difference). For finding where a rule's step goes,
e.g. MPCD-AT against the extended rule:

    python benchmarks/kernel_breakdown.py RULE [threads] [steps] [L] [n0]

Prints ms per step. Run it from the checkout to measure (A/B) on an otherwise idle machine.
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.getcwd())       # the checkout it is run from (A/B), else this one
sys.path.insert(1, ROOT)
import engine  # noqa: E402,F401  (before torch: sets the OpenMP spin count, engine/__init__.py)
import torch  # noqa: E402

from engine.bench import scene_for  # noqa: E402
from engine.core.simulation import Simulation  # noqa: E402
from kernel_timers import time_kernels  # noqa: E402  (benchmarks/kernel_timers.py)


def main():
    a = sys.argv[1:]
    rule = a[0] if a else "extended"
    threads, steps = (int(a[1]) if len(a) > 1 else 2), (int(a[2]) if len(a) > 2 else 20)
    L, n0 = (int(a[3]) if len(a) > 3 else 64), (float(a[4]) if len(a) > 4 else 10.0)
    torch.set_num_threads(threads)
    sim = Simulation(scene_for(rule, L, n0, compile=True))
    sim.run(20)                                 # compiles, sorts
    kernels, ops = {}, {}

    def record(name, seconds, args, result):
        kernels[name] = kernels.get(name, 0.0) + seconds
    time_kernels(sim, record)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step_timed(ops)
    wall = time.perf_counter() - t0
    print(f"{rule}, L = {L}, n0 = {n0:g}, {threads} thread(s): {1e3 * wall / steps:.1f} ms per step, "
          f"{sim.n_fluid * steps / wall:.3g} particle-steps/s")
    for n, v in sorted(ops.items(), key=lambda kv: -kv[1]):
        print(f"  operation {n:26s} {1e3 * v / steps:7.2f}")
    for n, v in sorted(kernels.items(), key=lambda kv: -kv[1]):
        print(f"    kernel {n:27s} {1e3 * v / steps:7.2f}")


if __name__ == "__main__":
    main()
