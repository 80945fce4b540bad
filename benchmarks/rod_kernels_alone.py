"""The rods' compiled kernels alone against the rod operations of the step: how much of a rod
operation is the kernels' own work, and how much the rest (calls, `nonzero`, index operations,
Python). The first call of each rod kernel in a steady eager step is captured with its
arguments; each kernel is then compiled and timed alone on them (the median of 200 calls),
next to the operations' times in the compiled step (`Simulation.step_timed`).

    python benchmarks/rod_kernels_alone.py [SCENE] [--steps 40]

Default scene: benchmarks/scenes/small_slit.yaml. One thread. Prints microseconds per call and
milliseconds per step. Run it on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import engine  # noqa: E402,F401
import torch  # noqa: E402

from engine import Scene, Simulation  # noqa: E402
from engine.core import kernels as K  # noqa: E402

ROD_OPS = ("bounce_back_rods", "rod_ghosts", "rod_ghost_momentum", "rod_md", "repair_overlaps")


def _copy(a):
    if torch.is_tensor(a):
        return a.clone()
    if isinstance(a, list) and a and torch.is_tensor(a[0]):
        return [t.clone() for t in a]
    return a


def capture(scene: dict, warmup: int):
    """The arguments of the first call of each kernel in each rod operation of an eager step
    after `warmup` steps: {(operation, kernel): (args, kwargs)}."""
    d = dict(scene, run={**scene.get("run", {}), "compile": False, "check_every": 0})
    sim = Simulation(Scene.from_dict(d))
    sim.run(warmup)
    calls, k, current = {}, sim.ws.k, [None]
    for name, f in list(vars(k).items()):
        if callable(f):
            def grab(*a, _f=f, _n=name, **kw):
                if current[0] is not None:
                    calls.setdefault((current[0], _n), ([_copy(x) for x in a], kw))
                return _f(*a, **kw)
            setattr(k, name, grab)
    for i, op in enumerate(sim._ops):
        if op.name in ROD_OPS:
            def run(s, _op=op):
                current[0] = _op.name
                try:
                    _op(s)
                finally:
                    current[0] = None
            sim._ops[i] = type("Captured", (), {"name": op.name, "__call__": lambda self, s, _r=run: _r(s)})()
    sim.run(2)
    return calls


def _points(args):
    """The length of a call's first 1-D tensor argument (else of its first list of rows)."""
    plain = [x for x in args if torch.is_tensor(x) and x.dim() == 1]
    rows = [x[0] for x in args if isinstance(x, list) and x and torch.is_tensor(x[0])]
    return int((plain or rows or [torch.zeros(0)])[0].shape[0])


def alone_us(name, args, kw, n=200):
    f = K.CompiledKernel(K.KERNELS[name], K._options(name))
    for _ in range(3):
        f(*args, **kw)
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f(*args, **kw)
        ts.append(time.perf_counter() - t)
    return 1e6 * statistics.median(ts)


def main():
    import yaml
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", nargs="?", default=os.path.join(ROOT, "benchmarks", "scenes", "small_slit.yaml"))
    ap.add_argument("--steps", type=int, default=40)
    a = ap.parse_args()
    torch.set_num_threads(1)
    scene = yaml.safe_load(open(a.scene))
    calls = capture(scene, 30)
    sim = Simulation(Scene.from_dict(dict(scene, run={**scene.get("run", {}), "compile": True, "check_every": 0})))
    sim.run(60)
    t = {}
    for _ in range(a.steps):
        sim.step_timed(t)
    ops = {k: 1e3 * v / a.steps for k, v in t.items() if k in ROD_OPS}
    alone = {}
    print(f"{'operation':20s} {'kernel':22s} {'points':>8s} {'alone us/call':>14s}")
    for (op, name), (args, kw) in sorted(calls.items()):
        us = alone_us(name, args, kw)
        if name != "rod_cell_flags":        # the rods' cell list is rebuilt every few steps only
            alone[op] = alone.get(op, 0.0) + us
        print(f"{op:20s} {name:22s} {_points(args):8d} {us:14.1f}")
    print("\noperation            in the compiled step  its kernels alone (one call each)  ms per step")
    for op in ROD_OPS:
        if op in ops:
            ker = "(one compiled while_loop)" if op == "rod_md" else f"{alone.get(op, 0.0) / 1e3:.2f}"
            print(f"{op:20s} {ops[op]:10.2f} {ker:>30s}")
    print(f"{'all':20s} {sum(ops.values()):10.2f} {sum(alone.values()) / 1e3:30.2f} (+ rod_md)")


if __name__ == "__main__":
    main()
