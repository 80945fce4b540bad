"""Cost of squirmer rods: a Hele-Shaw slit with rods at area fraction phi against the same slit
without rods (`mpcd bench --slit 18 --rods-phi 0.4`), per step, with the per-operation
breakdown, and the memory bandwidth measured in the same run. Each configuration runs `--repeats`
times, alternating with and without rods; the ratio is that of the median step times.

    python benchmarks/bench_rods.py [--cells 60] [--n0 10,20] [--threads 1,2]

Writes benchmarks/results/rods_cpu.{jsonl,md}. Run it on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_fluid import bandwidth  # noqa: E402

ROD_OPS = ("bounce_back_rods", "rod_ghosts", "rod_ghost_momentum", "rod_md", "repair_overlaps")


def run(cells, n0, phi, threads, steps, rule, aspect_ratio):
    cmd = [sys.executable, "-m", "engine.cli", "bench", "--rule", rule, "--cells", str(cells), "--slit", "18",
           "--n0", str(n0), "--steps", str(steps), "--warmup", "20", "--threads", str(threads), "--compile",
           "--breakdown", "--json", "--aspect-ratio", str(aspect_ratio)] + (["--rods-phi", str(phi)] if phi else [])
    out = subprocess.check_output(cmd, text=True, cwd=os.path.dirname(HERE), stderr=subprocess.DEVNULL)
    r = json.loads(out.strip().splitlines()[-1])
    r["command"] = "mpcd " + " ".join(cmd[3:])
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=60)
    ap.add_argument("--n0", default="10,20")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--phi", type=float, default=0.4)
    ap.add_argument("--rule", default="extended")
    ap.add_argument("--aspect-ratio", type=float, default=2.5)
    ap.add_argument("--tag", default="", help="suffix of the result files (rods_cpu<tag>.md/.jsonl)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="alternating runs with and without rods; the ratio is that of the median step times "
                         "(single runs on this VM scatter by +-15 %%)")
    a = ap.parse_args()
    rows, lines = [], ["| n0 | threads | rods | step ms without rods (median) | step ms with rods (median) | ratio | "
                       "ratio per pair (median, range) | rod operations ms | copy GB/s |", "|---|---|---|---|---|---|---|---|---|"]
    machine = f"{platform.node()} {platform.machine()} {os.cpu_count()} cores"
    for th in (int(t) for t in a.threads.split(",")):
        bw = bandwidth(th)
        for n0 in (float(x) for x in a.n0.split(",")):
            bases, rodss = [], []
            for _ in range(a.repeats):
                bases.append(run(a.cells, n0, 0.0, th, a.steps, a.rule, a.aspect_ratio))
                rodss.append(run(a.cells, n0, a.phi, th, a.steps, a.rule, a.aspect_ratio))
            # each pair ran back to back: its ratio sees the same machine state (the VM drifts)
            pair = sorted(sum(r["breakdown_ms"].values()) / sum(b["breakdown_ms"].values())
                          for b, r in zip(bases, rodss))
            t0s = sorted(sum(b["breakdown_ms"].values()) for b in bases)
            t1s = sorted(sum(r["breakdown_ms"].values()) for r in rodss)
            t0, t1 = t0s[len(t0s) // 2], t1s[len(t1s) // 2]
            base = min(bases, key=lambda b: abs(sum(b["breakdown_ms"].values()) - t0))
            rods = min(rodss, key=lambda r: abs(sum(r["breakdown_ms"].values()) - t1))
            rod_ms = {k: round(v, 2) for k, v in rods["breakdown_ms"].items() if k in ROD_OPS}
            row = {"cells": [a.cells, a.cells, 18], "n0": n0, "threads": th, "phi": a.phi, "n_rods": rods["n_rods"],
                   "rule": a.rule, "step_ms_without": t0, "step_ms_with": t1, "ratio": t1 / t0,
                   "step_ms_without_all": t0s, "step_ms_with_all": t1s,
                   "pair_ratios": pair, "pair_ratio_median": pair[len(pair) // 2],
                   "rod_ops_ms": rod_ms, "breakdown_without": base["breakdown_ms"],
                   "breakdown_with": rods["breakdown_ms"], "copy_bandwidth_GBs": bw, "machine": machine,
                   "commands": [base["command"], rods["command"]]}
            rows.append(row)
            lines.append(f"| {n0:g} | {th} | {rods['n_rods']} | {t0:.1f} | {t1:.1f} | {t1 / t0:.2f} | "
                         f"{pair[len(pair) // 2]:.2f} ({pair[0]:.2f}-{pair[-1]:.2f}) | "
                         + ", ".join(f"{k} {v:.1f}" for k, v in rod_ms.items()) + f" | {bw:.1f} |")
            print(lines[-1], flush=True)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    base = os.path.join(HERE, "results", "rods_cpu" + a.tag)
    with open(base + ".jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    with open(base + ".md", "w") as fh:
        fh.write(f"Slit {a.cells} x {a.cells} x 18 (`python benchmarks/bench_rods.py --cells {a.cells} --n0 {a.n0} "
                 f"--threads {a.threads} --repeats {a.repeats}`), {a.rule}, rods alpha = {a.aspect_ratio:g} at phi = {a.phi:g}, "
                 f"compiled, {machine}\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
