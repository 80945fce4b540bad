"""Does a refactor slow the step? `mpcd bench` of this checkout against another commit, alternating,
each measurement a fresh process (issue 42: "the large fluid box for all four rules, and the small
slit with and without rods", compiled, one thread).

    python benchmarks/refactor_speed.py --against COMMIT [--rounds 2] [--budget-s 900] [--out FILE]

The other commit runs from a temporary git worktree (PYTHONPATH), both on the same machine in the
same window; rounds alternate before/after per case. Prints a markdown table of ms per step
(median over rounds, and every round's value) and the after/before ratio. Run it on a quiet
machine (pause any study: kill -STOP).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CASES = [(f"L = 64 fluid, {r}", ["--rule", r, "--cells", "64"]) for r in ("srd", "at", "at_a", "extended")] + [
    ("small slit with rods", ["--scene", "benchmarks/scenes/small_slit.yaml"]),
    ("small slit without rods", ["--scene", "benchmarks/scenes/small_slit.yaml", "--no-rods"]),
]


def bench(src, args):
    env = dict(os.environ, PYTHONPATH=src, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "engine.cli", "bench", *args, "--compile", "--threads", "1", "--steps", "20",
           "--json"]
    r = subprocess.run(cmd, cwd=src, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} in {src}: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    return 1e3 * float(out["wall_s"]) / float(out["steps"])


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--budget-s", type=float, default=900.0, help="stop starting rounds after this")
    ap.add_argument("--out", default=None, help="also write the table here")
    a = ap.parse_args(argv)
    t0 = time.time()
    res = {name: {"before": [], "after": []} for name, _ in CASES}
    with tempfile.TemporaryDirectory() as tmp:
        wt = os.path.join(tmp, "before")
        subprocess.run(["git", "worktree", "add", "--detach", wt, a.against], cwd=ROOT, check=True, capture_output=True)
        try:
            for k in range(a.rounds):
                if time.time() - t0 > a.budget_s:
                    break
                for name, args in CASES:
                    order = (("before", wt), ("after", ROOT)) if k % 2 == 0 else (("after", ROOT), ("before", wt))
                    for side, src in order:
                        res[name][side].append(bench(src, args))
                        print(f"round {k + 1} {name} {side}: {res[name][side][-1]:.2f} ms", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", wt], cwd=ROOT, capture_output=True)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    lines = [f"{cpu_name()}, one thread, compiled, float32; `mpcd bench --compile --threads 1 --steps 20`, fresh "
             f"processes, before/after alternating; before = {a.against}, after = {head}", "",
             "| case | before ms/step (rounds) | after ms/step (rounds) | after / before |", "|---|---|---|---|"]
    for name, _ in CASES:
        b, f = res[name]["before"], res[name]["after"]
        if not b or not f:
            continue
        mb, mf = statistics.median(b), statistics.median(f)
        lines.append(f"| {name} | {mb:.2f} ({', '.join(f'{x:.2f}' for x in b)}) | {mf:.2f} "
                     f"({', '.join(f'{x:.2f}' for x in f)}) | {mf / mb:.3f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "a") as fh:
            fh.write("\n" + text)


if __name__ == "__main__":
    main()
