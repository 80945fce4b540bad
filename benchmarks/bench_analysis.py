"""Benchmark: analyse one snapshot of 1000 rods × 10 spheres in a 300 × 300 box.

Measures timed (issue 4, "Must show" 3): clusters, Voronoi φ_loc, velocity pair correlation
C_v (with C̃_v) and the orientational pair correlation, each on the one snapshot, plus the
sum. Goal: under one second on one core. Run with one thread:

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_analysis.py [--repeats 5] [--json]

The snapshot: α = 1.75 rods (d = R/6, R = 3, l_S = 10.5, A_rod = 55.2) on 1000 random sites
of a side-by-side lattice (pitch l_S + 0.1 along the axis, 2R + 0.1 across), axes ±x with
0.02 rad jitter, velocities v0 ê plus noise: φ = 0.61, clustered as in a dense run.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import freud
import numpy as np

from analysis import (LocalAreaFraction, OrientationalPairCorrelation, RodClusters, RodGeometry,
                      VelocityPairCorrelation)


def snapshot(n_rods=1000, box=300.0, seed=0):
    g = RodGeometry(n_spheres=10, radius=3.0, spacing=0.5)
    pitch_x, pitch_y = g.length + 0.1, 2 * g.radius + 0.1
    nx, ny = int(box // pitch_x), int(box // pitch_y)
    if nx * ny < n_rods:
        raise SystemExit(f"{n_rods} rods do not fit on the {nx} x {ny} lattice")
    rng = np.random.default_rng(seed)
    sites = rng.choice(nx * ny, n_rods, replace=False)
    p = np.zeros((n_rods, 3))
    p[:, 0] = (sites % nx + 0.5) * pitch_x - box / 2
    p[:, 1] = (sites // nx + 0.5) * pitch_y - box / 2
    theta = np.where(rng.random(n_rods) < 0.5, 0.0, np.pi) + rng.normal(0, 0.02, n_rods)
    e = np.stack([np.cos(theta), np.sin(theta), np.zeros(n_rods)], axis=1)
    v0 = 2 / 3 * 0.1
    v = v0 * e + rng.normal(0, 0.1 * v0, (n_rods, 3)) * [1, 1, 0]
    return g, np.array([box, box]), p, e, v


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args()
    freud.parallel.set_num_threads(1)
    g, box, p, e, v = snapshot()
    measures = {
        "clusters": lambda: RodClusters(g).compute(box, p, e, v),
        "phi_loc": lambda: LocalAreaFraction(g).compute(box, p, e),
        "velocity_correlation": lambda: VelocityPairCorrelation(bin_width=1.0).compute(box, p, v).normalized,
        "orientational_correlation": lambda: OrientationalPairCorrelation(bin_width=1.0).compute(box, p, e),
    }
    for fn in measures.values():  # warm-up (imports, first calls)
        fn()
    times = {name: [] for name in measures}
    totals = []
    for _ in range(args.repeats):
        t_total = time.perf_counter()
        for name, fn in measures.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
        totals.append(time.perf_counter() - t_total)
    clusters = RodClusters(g).compute(box, p, e, v)
    result = dict(
        benchmark="analysis_snapshot", n_rods=len(p), n_spheres=len(p) * g.n_spheres, box=box.tolist(),
        area_fraction=round(len(p) * g.area / box.prod(), 3), num_clusters=clusters.num_clusters,
        largest_cluster_fraction=round(clusters.largest_cluster_fraction, 3),
        seconds={name: round(float(np.median(t)), 4) for name, t in times.items()},
        total_seconds_median=round(float(np.median(totals)), 4), total_seconds_min=round(float(min(totals)), 4),
        repeats=args.repeats, threads=1, omp_num_threads=os.environ.get("OMP_NUM_THREADS"),
        cpu=platform.processor() or platform.machine(), python=platform.python_version(),
        freud=freud.__version__, goal_seconds=1.0)
    result["under_goal"] = result["total_seconds_median"] < 1.0
    if args.json:
        print(json.dumps(result))
    else:
        for name, s in result["seconds"].items():
            print(f"{name:28s} {s:8.4f} s")
        print(f"{'total (median of %d)' % args.repeats:28s} {result['total_seconds_median']:8.4f} s "
              f"(goal < 1 s; {result['n_rods']} rods, {result['n_spheres']} spheres, phi = {result['area_fraction']})")


if __name__ == "__main__":
    main()
