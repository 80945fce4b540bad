"""Cost of the thermal draws, compiled: ns per normal number (`normal_rows`, 3 per particle) and
per ghost point (`uniform_cells`: a cell and 3 uniforms) of the counter-based generator
(engine.core.random_numbers) against torch's generator (randn; rand + random_), one thread,
float64 outputs, 20th percentile of `reps` alternating calls. With a second checkout, both
versions' kernels alternate in one process (A/B on a noisy machine):

    python benchmarks/bench_draws.py [n] [reps] [other_checkout]
"""
import importlib.util
import json
import os
import platform
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _load(tag, root):
    spec = importlib.util.spec_from_file_location(f"rn_{tag}", os.path.join(root, "engine", "core", "random_numbers.py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    roots = {"this": ROOT} | ({"other": sys.argv[3]} if len(sys.argv) > 3 else {})
    torch.set_num_threads(1)
    o = torch.empty(3, n, dtype=torch.float64)
    cell = torch.empty(n, dtype=torch.int64)
    fns, compile_s = {}, {}
    for tag, root in roots.items():
        m = _load(tag, root)
        key = m.CounterRNG(5, "cpu").next_key()
        fn, fu = torch.compile(m.normal_rows, dynamic=True), torch.compile(m.uniform_cells, dynamic=True)
        t = time.time()
        fn(o[0], o[1], o[2], key, 1.0)
        fu(cell, o[0], o[1], o[2], key, 1000)
        compile_s[tag] = round(time.time() - t, 1)
        fns[tag] = (lambda fn=fn, key=key: fn(o[0], o[1], o[2], key, 1.0),
                    lambda fu=fu, key=key: fu(cell, o[0], o[1], o[2], key, 1000))
    fns["torch"] = (lambda: torch.randn(3, n, out=o), lambda: (torch.rand(3, n, out=o), cell.random_(0, 1000)))
    t_n = {k: [] for k in fns}
    t_u = {k: [] for k in fns}
    for _ in range(reps):
        for k, (a, b) in fns.items():
            t0 = time.perf_counter()
            a()
            t1 = time.perf_counter()
            b()
            t2 = time.perf_counter()
            t_n[k].append(t1 - t0)
            t_u[k].append(t2 - t1)
    p20 = lambda v: sorted(v)[len(v) // 5]   # noqa: E731
    out = {"machine": f"{platform.machine()} {os.cpu_count()} cores", "n": n, "reps": reps, "compile_s": compile_s,
           "ns_per_normal": {k: round(p20(v) / (3 * n) * 1e9, 2) for k, v in t_n.items()},
           "ns_per_ghost_point": {k: round(p20(v) / n * 1e9, 2) for k, v in t_u.items()}}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
