"""Fluid throughput on this machine: `mpcd bench` for every rule, 1 and 2 threads, with the
memory bandwidth (tensor copy) measured in the same run. With --repeats K every configuration
runs K times, the rules taking turns (round robin), and the table gives the median and the
range: single runs on a shared VM scatter by 15-30 %.

    python benchmarks/bench_fluid.py [--cells 64] [--n0 10] [--steps 40] [--dtypes float32,float64] [--repeats 3]

Writes benchmarks/results/fluid_<device>.jsonl and .md. Run it on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def bandwidth(threads):
    code = ("import torch,time;torch.set_num_threads(%d);a=torch.empty(2**26);b=torch.empty(2**26);"
            "a.fill_(1);b.copy_(a);t=time.perf_counter();[b.copy_(a) for _ in range(10)];"
            "print(2*4*2**26*10/(time.perf_counter()-t)/1e9)") % threads
    return float(subprocess.check_output([sys.executable, "-c", code], text=True))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=64)
    ap.add_argument("--n0", type=float, default=10)
    ap.add_argument("--steps", type=int, default=40)   # two sorts at dt = 0.1 (every 20 steps); at_a and
    # extended (dt = 0.02, 0.005) sort every 100 and 400 steps, outside the window (~2 and 0.5 % of a step)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--rules", default="srd,at,at_a,extended")
    ap.add_argument("--dtypes", default="float32,float64")
    ap.add_argument("--tag", default="")
    ap.add_argument("--modes", default="eager,compiled")
    ap.add_argument("--repeats", type=int, default=1, help="runs per configuration, rules in turn; median")
    a = ap.parse_args()
    rows = []
    for dtype in a.dtypes.split(","):
        for threads in (int(t) for t in a.threads.split(",")):
            bw = bandwidth(threads) if a.device == "cpu" else None
            configs = [(r, m) for r in a.rules.split(",") for m in a.modes.split(",")]
            runs = {c: [] for c in configs}
            for rep in range(a.repeats):
                for rule, mode in configs:
                    cmd = [sys.executable, "-m", "engine.cli", "bench", "--rule", rule, "--cells", str(a.cells),
                           "--n0", str(a.n0), "--steps", str(a.steps), "--device", a.device, "--dtype", dtype,
                           "--threads", str(threads), "--json"] + (["--compile"] if mode == "compiled" else [])
                    r = json.loads(subprocess.check_output(cmd, text=True, cwd=os.path.dirname(HERE)))
                    r["command"] = "mpcd " + " ".join(cmd[3:])
                    runs[(rule, mode)].append(r)
                    print(f"{dtype} threads={threads} {rule:9s} {mode:8s} run {rep + 1}: "
                          f"{r['particle_steps_per_s']:.3g} particle-steps/s", flush=True)
            for c in configs:
                rates = [x["particle_steps_per_s"] for x in runs[c]]
                r = dict(runs[c][0])
                r.update(particle_steps_per_s=statistics.median(rates), runs_particle_steps_per_s=rates,
                         copy_bandwidth_GBs=bw, repeats=a.repeats,
                         machine=f"{platform.node()} {platform.machine()} {os.cpu_count()} cores")
                rows.append(r)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    base = os.path.join(HERE, "results", f"fluid_{a.device.split(':')[0]}{a.tag}")
    with open(base + ".jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    lines = ["| rule | dt | dtype | threads | mode | particle-steps/s (median) | range | copy GB/s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        bw = f"{r['copy_bandwidth_GBs']:.1f}" if r["copy_bandwidth_GBs"] else "-"
        mode = "compiled" if r.get("compile") else "eager"
        rr = r["runs_particle_steps_per_s"]
        lines.append(f"| {r['rule']} | {r['dt']} | {r['dtype']} | {r['threads']} | {mode} | "
                     f"{r['particle_steps_per_s']:.3g} | {min(rr):.3g}-{max(rr):.3g} | {bw} |")
    with open(base + ".md", "w") as fh:
        fh.write(f"L = {a.cells}, n0 = {a.n0:g}, {a.device}, {rows[0]['machine']}, median of {a.repeats} "
                 f"run(s) of {a.steps} steps, rules in turn\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
