"""Where a rule's fluid step goes, pass by pass, against the memory bound (issue 41, part 1).

    python benchmarks/fluid_passes.py [--rules srd,at,at_a,extended] [--cells 64] [--n0 10]
                                      [--steps 20] [--out benchmarks/results/fluid_passes_<tag>.md]

For each rule, a periodic fluid (L^3 cells, n0 per cell, float32, compiled) runs in two fresh
processes, one and two threads. In each, every fused kernel of the step (engine.core.kernels) is
wrapped with a timer and with a count of the bytes of its tensor arguments and results (each
distinct tensor counted once: the bytes the pass must read or write at least once, a lower
bound of its traffic); every plan operation is timed too, and what an operation spends outside
its kernels (torch operations between them: sorts, gathers, index copies, allocation) is its
own row. The copy bandwidth (`b.copy_(a)` of 2^26 floats, read + write) is measured in the same
process before and after the steps.

Per pass: ms per step, MB per step, the pass's rate (GB/s) and its fraction of the copy
bandwidth, and from the two-thread run the speed-up and the serial fraction s of Amdahl's law
(two threads: S = 1 / (s + (1 - s) / 2), so s = 2 / S - 1; s = 0 is a perfectly parallel pass,
s = 1 a serial one). Run it on an otherwise idle machine; the CPU's vector width is named in the
table (AVX-512 or AVX2).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _cpu():
    name, avx = platform.processor() or platform.machine(), "?"
    try:
        text = open("/proc/cpuinfo").read()
        name = next((ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("model name")), name)
        avx = "AVX-512" if " avx512f" in text else ("AVX2" if " avx2" in text else "no AVX2")
    except OSError:
        pass
    return name, avx


def _copy_gbs(torch):
    a, b = torch.empty(2 ** 26), torch.empty(2 ** 26)
    a.fill_(1.0)
    b.copy_(a)
    t = time.perf_counter()
    for _ in range(10):
        b.copy_(a)
    return 2 * 4 * 2 ** 26 * 10 / (time.perf_counter() - t) / 1e9


def _tensors(obj, out):
    import torch
    if isinstance(obj, torch.Tensor):
        out.append(obj)
    elif isinstance(obj, (list, tuple)):
        for o in obj:
            _tensors(o, out)
    return out


def _bytes(args, result):
    seen, n = set(), 0
    for t in _tensors(list(args) + [result], []):
        key = (t.data_ptr(), t.numel(), t.element_size())
        if key not in seen:
            seen.add(key)
            n += t.numel() * t.element_size()
    return n


def measure(rule, cells, n0, steps, threads):
    sys.path.insert(0, ROOT)
    import engine  # noqa: F401  (before torch: the OpenMP settings of engine/__init__.py)
    import torch
    from engine.bench import scene_for
    from engine.core.simulation import Simulation
    from kernel_timers import time_kernels          # benchmarks/kernel_timers.py
    torch.set_num_threads(threads)
    copy_before = _copy_gbs(torch)
    sim = Simulation(scene_for(rule, cells, n0, compile=True))
    sim.run(20)                                         # compiles, sorts
    kernels, current, overhead = {}, {"op": None}, {}

    def record(name, seconds, args, result):
        t1 = time.perf_counter()
        row = kernels.setdefault((current["op"], name), [0.0, 0])
        row[0] += seconds
        row[1] += _bytes(args, result)
        # the counting itself is left out of the operation's and the step's time
        overhead[current["op"]] = overhead.get(current["op"], 0.0) + time.perf_counter() - t1
    time_kernels(sim, record)

    class Tagged:                  # the plan's operation, naming itself to the kernel timers
        def __init__(self, op):
            self.op, self.name = op, op.name

        def __call__(self, s):
            current["op"] = self.name
            return self.op(s)
    sim._ops = [Tagged(o) for o in sim._ops]      # (a benchmark's hook into the step loop)
    ops = {}
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step_timed(ops)
    wall = time.perf_counter() - t0 - sum(overhead.values())
    ops = {n: v - overhead.get(n, 0.0) for n, v in ops.items()}
    copy_after = _copy_gbs(torch)
    return {"rule": rule, "threads": threads, "n_fluid": sim.n_fluid, "ms_per_step": 1e3 * wall / steps,
            "copy_gbs": [copy_before, copy_after],
            "ops_ms": {n: 1e3 * v / steps for n, v in ops.items()},
            "kernels": [{"op": o, "kernel": n, "ms": 1e3 * v[0] / steps, "mb": v[1] / steps / 1e6}
                        for (o, n), v in kernels.items()]}


def rows(one, two):
    """Per pass: (op, pass, ms, MB, GB/s, fraction of copy, speed-up, serial fraction)."""
    copy = sum(one["copy_gbs"]) / 2
    two_k = {(r["op"], r["kernel"]): r["ms"] for r in two["kernels"]}
    out = []
    for op, ms in one["ops_ms"].items():
        ks = [r for r in one["kernels"] if r["op"] == op]
        for r in sorted(ks, key=lambda r: -r["ms"]):
            gbs = r["mb"] / r["ms"] if r["ms"] > 0 else float("nan")     # MB/ms = GB/s
            t2 = two_k.get((op, r["kernel"]))
            S = r["ms"] / t2 if t2 else float("nan")
            out.append((op, r["kernel"], r["ms"], r["mb"], gbs, gbs / copy, S, 2.0 / S - 1.0 if S == S else float("nan")))
        rest = ms - sum(r["ms"] for r in ks)
        rest2 = two["ops_ms"].get(op, float("nan")) - sum(r["ms"] for r in two["kernels"] if r["op"] == op)
        S = rest / rest2 if rest2 > 0 else float("nan")
        out.append((op, "(outside kernels)" if ks else "(torch operations)", rest, float("nan"), float("nan"),
                    float("nan"), S, 2.0 / S - 1.0 if S == S else float("nan")))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rules", default="srd,at,at_a,extended")
    ap.add_argument("--cells", type=int, default=64)
    ap.add_argument("--n0", type=float, default=10.0)
    ap.add_argument("--steps", type=int, default=20)   # one sort at dt = 0.1 (every 20 steps)
    ap.add_argument("--out", default=None)
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)     # rule,threads: one measurement
    a = ap.parse_args()
    if a.one:
        rule, threads = a.one.split(",")
        print(json.dumps(measure(rule, a.cells, a.n0, a.steps, int(threads))))
        return
    name, avx = _cpu()
    lines = [f"# The fluid step pass by pass against the copy bandwidth (benchmarks/fluid_passes.py)", "",
             f"CPU: {name} ({avx}); periodic L = {a.cells}, n0 = {a.n0:g}, float32, compiled, {a.steps} steps "
             f"after 20; fresh process per rule and thread count.", ""]
    for rule in a.rules.split(","):
        res = {}
        for threads in (1, 2):
            env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
            out = subprocess.check_output([sys.executable, __file__, "--one", f"{rule},{threads}", "--cells", str(a.cells),
                                           "--n0", str(a.n0), "--steps", str(a.steps)], text=True, env=env,
                                          stderr=subprocess.DEVNULL)
            res[threads] = json.loads(out.strip().splitlines()[-1])
        one, two = res[1], res[2]
        copy = sum(one["copy_gbs"]) / 2
        lines += [f"## {rule}", "",
                  f"{one['n_fluid']:.3g} particles; 1 thread {one['ms_per_step']:.1f} ms/step "
                  f"({one['n_fluid'] / one['ms_per_step'] * 1e3:.3g} particle-steps/s), 2 threads "
                  f"{two['ms_per_step']:.1f} ms/step (speed-up {one['ms_per_step'] / two['ms_per_step']:.2f}); copy "
                  f"bandwidth 1 thread {one['copy_gbs'][0]:.1f} / {one['copy_gbs'][1]:.1f} GB/s (before / after), "
                  f"2 threads {two['copy_gbs'][0]:.1f} / {two['copy_gbs'][1]:.1f}.", "",
                  "| operation | pass | ms (1 thread) | MB | GB/s | of copy | speed-up, 2 threads | serial fraction |",
                  "|---|---|---|---|---|---|---|---|"]
        total_mb = 0.0
        for op, k, ms, mb, gbs, frac, S, s in rows(one, two):
            f = lambda x, p=2: "–" if x != x else f"{x:.{p}f}"
            lines.append(f"| {op} | {k} | {f(ms)} | {f(mb, 1)} | {f(gbs, 1)} | {f(frac)} | {f(S)} | {f(s)} |")
            total_mb += 0.0 if mb != mb else mb
        bound = total_mb / copy      # ms per step if every kernel byte moved at the copy rate
        lines += ["", f"Kernels move {total_mb:.0f} MB per step ({total_mb * 1e6 / one['n_fluid']:.0f} bytes per "
                      f"particle); at the copy bandwidth that is {bound:.1f} ms, so the step runs at "
                      f"{bound / one['ms_per_step']:.0%} of the copy bound (the bound: "
                      f"{one['n_fluid'] / bound * 1e3:.3g} particle-steps/s per thread).", ""]
        print("\n".join(lines[-(len(rows(one, two)) + 7):]), flush=True)
    if a.out:
        with open(a.out, "w") as fh:
            fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
