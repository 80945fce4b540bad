"""Micro-benchmarks behind the kernel choices quoted in README (Performance) and in the code
comments: cost of a serial scatter per summed row, binning and counting (with the extended rule's sums
of r) in one loop or two,
written-out length-3 dot products against .sum(-1), index_select against x[i], and the per-call
times of the rod MD and of the rod ghosts in the paper slit.

    python benchmarks/micro_kernels.py [--threads 2] [--rods]

Prints milliseconds per call (20 calls after one warm-up call). Run it on an otherwise idle
machine; single runs on a shared VM scatter by 15-30 %.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from engine.core import kernels as K  # noqa: E402


def per_call_ms(f, *args, n=20):
    f(*args)
    t0 = time.perf_counter()
    for _ in range(n):
        f(*args)
    return 1e3 * (time.perf_counter() - t0) / n


def scatter_rows_cost(L=64, n0=10):
    M, C = n0 * L ** 3, (L + 2) ** 3
    cell = torch.randint(0, C, (M,)).sort().values
    rows = [torch.rand(M) for _ in range(6)]
    f = torch.compile(K.KERNELS["scatter_rows"], dynamic=True, options={"cpp.threads": 1})
    for k in (1, 2, 3, 6):
        out = [torch.zeros(C) for _ in range(k)]
        print(f"serial scatter, {k} row(s), {M} particles: {per_call_ms(f, out, cell, rows[:k]):.2f} ms")


def binning(L=64, n0=10):
    """Binning: the parallel bin loop, then the serial count with or without the sums of r
    (extended rule), against one serial loop for all of it and against a separate 3-row sum."""
    nx = L + 2
    M, C = n0 * L ** 3, nx ** 3
    x = torch.rand(3, M) * L
    key = x[2].floor() * nx * nx + x[1].floor() * nx + x[0].floor()
    x = x[:, key.argsort()].contiguous()                       # sorted by cell, as after sort_by_cell
    s = torch.rand(3)
    r, cell = torch.empty(3, M), torch.empty(M, dtype=torch.int64)
    counts, sr = torch.zeros(C), [torch.zeros(C) for _ in range(3)]
    m = float(nx - 1)
    k = K.make_kernels(True)

    def one_loop(x0, x1, x2, s0, s1, s2, r0, r1, r2, cell, counts, sr, m: float, nx: int, nxy: int):
        xs = (x0 + s0, x1 + s1, x2 + s2)
        c = [torch.floor(t).clamp(0.0, m) for t in xs]
        a = [t - ci for t, ci in zip(xs, c)]
        for o, t in zip((r0, r1, r2), a):
            o.copy_(t)
        ci = c[0].to(torch.int64) + nx * c[1].to(torch.int64) + nxy * c[2].to(torch.int64)
        cell.copy_(ci)
        counts.index_add_(0, ci, torch.ones_like(a[0]))
        for o, t in zip(sr, a):
            o.index_add_(0, ci, t)

    f1 = torch.compile(one_loop, dynamic=True, options={"cpp.threads": 1})
    xs = (x[0], x[1], x[2], s[0], s[1], s[2], r[0], r[1], r[2], cell)
    tb = per_call_ms(k.bin_cells, *xs, m, m, m, nx, nx * nx)
    tc = per_call_ms(k.count_cells, counts, [], cell, r[0], r[1], r[2])
    tcs = per_call_ms(k.count_cells, counts, sr, cell, r[0], r[1], r[2])
    ts = per_call_ms(k.scatter_rows, sr, cell, [r[0], r[1], r[2]])
    print(f"binning loop {tb:.2f} ms; count {tc:.2f} ms, count + sums of r {tcs:.2f} ms "
          f"(a separate 3-row sum: {ts:.2f} ms); bin + count in one serial loop "
          f"{per_call_ms(f1, *xs, counts, [], m, nx, nx * nx):.2f} ms, with the sums of r "
          f"{per_call_ms(f1, *xs, counts, sr, m, nx, nx * nx):.2f} ms")


def small_tensor_forms():
    from engine.rods.geometry import dot3
    from engine.rods.steric import _all_pairs
    dx = torch.randn(15300, 3, dtype=torch.float64)
    print(f"(dx * dx).sum(-1) {1e3 * per_call_ms(lambda: (dx * dx).sum(-1), n=2000):.0f} us, "
          f"dot3 {1e3 * per_call_ms(lambda: dot3(dx, dx), n=2000):.0f} us (15300 x 3)")
    x = torch.randn(180, 3, dtype=torch.float64)
    i, j = _all_pairs(x, torch.arange(18).repeat_interleave(10), 18)
    print(f"x[i] - x[j] {1e3 * per_call_ms(lambda: x[i] - x[j], n=2000):.0f} us, index_select "
          f"{1e3 * per_call_ms(lambda: x.index_select(0, i) - x.index_select(0, j), n=2000):.0f} us "
          f"({i.numel()} pairs)")


def rods():
    from engine.core.scene import Scene
    from engine.core.simulation import Simulation
    sc = Scene.from_dict({"box": {"cells": [60, 60, 18]}, "fluid": {"rule": "extended", "n0": 20, "dt": 0.005},
                          "boundaries": {"walls": True},
                          "rods": {"enabled": True, "phi": 0.4, "aspect_ratio": 2.5, "confinement": "constraint",
                                   "substeps": 3},
                          "run": {"seed": 1, "compile": True, "check_every": 0}})
    sim = Simulation(sc)
    sim.run(25)

    ops = {op.name: op for op in sim.plan.ops}

    def ghosts():
        ops["rod_ghosts"](sim)
        sim.rod_coupling.ghost, sim.n_ghost = None, 0

    print(f"rod MD (18 rods, 3 substeps) {per_call_ms(lambda: ops['rod_md'](sim)):.2f} ms per step; "
          f"rod ghosts {per_call_ms(ghosts):.2f} ms per step (slit 60 x 60 x 18, n0 = 20)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rods", action="store_true", help="also the rod MD and ghost timings (compiles a rods slit)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    scatter_rows_cost()
    binning()
    torch.set_num_threads(1)
    small_tensor_forms()
    torch.set_num_threads(a.threads)
    if a.rods:
        rods()


if __name__ == "__main__":
    main()
