"""Compiled MD substeps: the while_loop that FusedRodMD compiles (built once, C++ wrapper) against
the same loop with inductor's Python wrapper and the K substeps unrolled by torch.compile
(md_substeps, as before). For each form, in a fresh process
with an empty inductor cache: the first step (the compilation) and the 20th percentile and median
of `steps` steps, on the 60-rod Verlet-list system of tests/rods/test_rod_md.py (530 spheres,
K = 10, walls, midplane constraint), one thread.

    python benchmarks/bench_md_loop.py [steps]
"""
import json
import os
import platform
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TIMER = r"""
import json, sys, time, torch
torch.set_num_threads(1)
sys.path.insert(0, sys.argv[3])
from engine.rods import md as M
from engine.rods.geometry import RodShape
from engine.rods.rigid_body import MidplaneConstraint
sys.path.insert(0, sys.argv[3] + "/tests/rods")
from test_rod_md import _state
shape, box = RodShape(radius=1.5, aspect_ratio=3.25), (80.0, 80.0, 6.0)
st = _state(60, box, shape, 3, True)
md = M.FusedRodMD(shape, 1e4, box, 0.1, 10, walls=True, constraint=MidplaneConstraint(), compiled=True)
if sys.argv[1] == "unrolled":
    md._fn = torch.compile(M.md_substeps, dynamic=True)
if sys.argv[1] == "loop-python-wrapper":
    md._fn = torch.compile(M.md_substeps_loop, dynamic=False)
t = time.time(); md.step(st); first = time.time() - t
ts = []
for _ in range(int(sys.argv[2])):
    t = time.perf_counter(); md.step(st); ts.append(time.perf_counter() - t)
ts.sort()
print(json.dumps({"form": sys.argv[1], "first_step_s": round(first, 1), "p20_ms": round(1e3 * ts[len(ts) // 5], 3),
                  "median_ms": round(1e3 * ts[len(ts) // 2], 3), "position_sum": float(st.position.sum())}))
"""


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    for form in ("loop", "loop-python-wrapper", "unrolled"):
        env = {**os.environ, "OMP_NUM_THREADS": "1", "TORCHINDUCTOR_CACHE_DIR": tempfile.mkdtemp(prefix="inductor_")}
        out = subprocess.check_output([sys.executable, "-c", TIMER, form, str(steps), ROOT], text=True, env=env,
                                      stderr=subprocess.DEVNULL)
        r = json.loads(out.strip().splitlines()[-1])
        r["machine"] = f"{platform.machine()} {os.cpu_count()} cores"
        print(json.dumps(r), flush=True)


if __name__ == "__main__":
    main()
