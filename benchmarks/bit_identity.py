"""Is a refactor free of changes to results? Checkpoints of fixed-seed runs, bit for bit, between
this checkout and another commit (issue 42: "a checkpoint written after N steps is bit-identical
before and after for every rule, with and without rods and walls").

    python benchmarks/bit_identity.py --against COMMIT [--steps 30] [--compiled]

The other commit is checked out into a temporary git worktree and its engine runs in a fresh
process (PYTHONPATH set to that worktree), so both sides run on the same machine, the same torch
and the same thread count (1). Each scene (every rule x {periodic, slit with thermal ghosts and
rods}) runs `--steps` steps from the same seed; the table lists, per scene, whether the fluid
state, the rods' state and the random-number state are identical, and the largest difference
where they are not. Exit 1 when any scene differs.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

RULES = ("srd", "at", "at_a", "extended")


def scenes(steps, compiled):
    out = {}
    for rule in RULES:
        fluid = {"rule": rule, "n0": 5, "dt": 0.1 if rule != "extended" else 0.02}
        run = {"steps": steps, "seed": 11, "dtype": "float64", "compile": bool(compiled)}
        out[f"{rule}-periodic"] = {"box": {"cells": [8, 8, 8]}, "fluid": fluid, "run": run}
        out[f"{rule}-slit-rods"] = {
            "box": {"cells": [20, 20, 6]}, "fluid": fluid, "run": run,
            "boundaries": {"walls": {"enabled": True, "ghosts": "thermal"}},
            "rods": {"enabled": True, "count": 3, "aspect_ratio": 1.75, "chi": -0.5, "B1": 0.1,
                     "confinement": "constraint"}}
    return out


CHILD = r"""
import json, sys, torch
torch.set_num_threads(1)
import engine
from engine import Scene, Simulation
print(engine.__file__)
for name, d in json.loads(sys.argv[1]).items():
    sim = Simulation(Scene.from_dict(d))
    sim.run(d["run"]["steps"])
    st = sim.state_dict()
    torch.save({k: st[k] for k in ("x", "v", "rods", "generator", "step")}, sys.argv[2] + "/" + name + ".pt")
"""


def run_side(src_root, scene_set, out_dir):
    env = dict(os.environ, PYTHONPATH=src_root, OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, json.dumps(scene_set), out_dir], env=env, cwd=src_root,
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{src_root}: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode}")
    used = r.stdout.strip().splitlines()[0]
    if not os.path.realpath(used).startswith(os.path.realpath(src_root) + os.sep):
        raise SystemExit(f"the engine run for {src_root} was {used} (an installed copy shadows PYTHONPATH)")


def compare(a, b):
    import torch
    rows = {}
    for k in ("x", "v"):
        rows[k] = (bool(torch.equal(a[k], b[k])), float((a[k] - b[k]).abs().max()))
    if a["rods"] is not None:
        same = all(torch.equal(a["rods"][k], b["rods"][k]) for k in a["rods"])
        diff = max(float((a["rods"][k] - b["rods"][k]).abs().max()) for k in a["rods"])
        rows["rods"] = (same, diff)
    rows["rng"] = (bool(torch.equal(a["generator"], b["generator"])), 0.0)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, help="the commit to compare with (a hash, a tag, HEAD~3)")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--compiled", action="store_true", help="compiled kernels (default: eager)")
    a = ap.parse_args(argv)
    import torch
    sc = scenes(a.steps, a.compiled)
    with tempfile.TemporaryDirectory() as tmp:
        wt = os.path.join(tmp, "other")
        subprocess.run(["git", "worktree", "add", "--detach", wt, a.against], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            os.makedirs(os.path.join(tmp, "here"))
            os.makedirs(os.path.join(tmp, "there"))
            run_side(ROOT, sc, os.path.join(tmp, "here"))
            run_side(wt, sc, os.path.join(tmp, "there"))
            bad = 0
            print(f"| scene ({a.steps} steps, {'compiled' if a.compiled else 'eager'}, float64) | fluid x | fluid v | "
                  "rods | random state |")
            print("|---|---|---|---|---|")
            for name in sc:
                A = torch.load(os.path.join(tmp, "here", name + ".pt"), weights_only=True)
                B = torch.load(os.path.join(tmp, "there", name + ".pt"), weights_only=True)
                rows = compare(A, B)
                cells = []
                for k in ("x", "v", "rods", "rng"):
                    if k not in rows:
                        cells.append("–")
                        continue
                    same, diff = rows[k]
                    bad += not same
                    cells.append("identical" if same else f"differs (max {diff:.2e})")
                print(f"| {name} | " + " | ".join(cells) + " |")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", wt], cwd=ROOT, capture_output=True)
    print(f"\n{'all identical' if not bad else f'{bad} field(s) differ'} against {a.against}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
