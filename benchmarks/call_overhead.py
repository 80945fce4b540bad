"""What a call of a compiled kernel costs before it runs: a kernel over 64 elements with T tensor
and F float arguments, eager, compiled with dynamic shapes (floats symbolic, each wrapped in a
0-d tensor per call), and through kernels.CompiledKernel (floats specialised at the first call).
One thread; microseconds per call, the median of 5 rounds of 2000 calls.

    python benchmarks/call_overhead.py
"""
import statistics
import time

import torch

from engine.core.kernels import CompiledKernel

torch.set_num_threads(1)


def make(nt, nf):
    """A fresh function (its own code object, so its own compiled variants): out = sum of the
    tensors + sum of the floats."""
    args = ", ".join([f"a{i}" for i in range(nt)] + [f"s{i}: float" for i in range(nf)])
    body = " + ".join([f"a{i}" for i in range(nt)] + [f"s{i}" for i in range(nf)])
    ns = {}
    exec(f"def f(out, {args}):\n    out.copy_({body})\n", ns)
    return ns["f"]


def per_call(fn, args, n=2000, rounds=5):
    for _ in range(3):
        fn(*args)
    t = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(n):
            fn(*args)
        t.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(t)


def main():
    print("| tensors | floats | eager µs | compiled, symbolic floats µs | CompiledKernel µs |")
    print("|---|---|---|---|---|")
    for nt, nf in ((1, 0), (1, 8), (16, 0), (16, 8)):
        args = [torch.empty(64)] + [torch.rand(64) for _ in range(nt)] + [0.1 * (i + 1) for i in range(nf)]
        e = per_call(make(nt, nf), args)
        c = per_call(torch.compile(make(nt, nf), dynamic=True), args)
        k = per_call(CompiledKernel(make(nt, nf)), args)
        print(f"| {nt} | {nf} | {e:.1f} | {c:.1f} | {k:.1f} |")


if __name__ == "__main__":
    main()
