"""Time the variants of at_a_sums_variants.c (build it first, see there) on the binning of a periodic
AT+a fluid (L = 64, n0 = 10, after 8 steps), in the order the binning leaves the particles and
sorted by cell, alternating, medians of 7; each variant checked against the base loop."""
import sys, time, torch, ctypes, statistics as st
sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.abspath(__file__)))))
from engine import Scene, Simulation
torch.set_num_threads(1)
lib = ctypes.CDLL("/tmp/libsums.so")
sim = Simulation(Scene.from_dict({"box": {"cells": [64, 64, 64]}, "fluid": {"rule": "at_a", "n0": 10, "dt": 0.1},
                                  "run": {"compile": True, "dtype": "float32", "seed": 1}}))
sim.run(8, progress=False)
b = sim.bins; M, C = b.cell.numel(), b.n_cells
r = [t.contiguous() for t in b.r]; v = [sim.v_all[k].contiguous() for k in range(3)]; dv = [torch.randn(M) for _ in range(3)]
cell = b.cell.clone(); o = torch.sort(cell, stable=True).indices
sets = {"binned": (cell, r, v, dv), "sorted": (cell[o].contiguous(), [t[o].contiguous() for t in r], [t[o].contiguous() for t in v], [t[o].contiguous() for t in dv])}
res = {}; ref = {}
for rep in range(7):
    for sname, (c, rr, vv, dd) in sets.items():
        for f in ("base", "rstr", "runlen", "aos"):
            out = torch.zeros(16 * C) if f == "aos" else torch.zeros(15, C)
            ptrs = [c.data_ptr()] + [t.data_ptr() for t in (*rr, *vv, *dd)] + [out.data_ptr()]
            t0 = time.perf_counter(); getattr(lib, f)(ctypes.c_int64(M), *[ctypes.c_void_p(p) for p in ptrs], ctypes.c_int64(C)); res.setdefault((sname, f), []).append(time.perf_counter() - t0)
            val = out.view(C, 16)[:, :15].T if f == "aos" else out
            if rep == 0:
                if f == "base": ref[sname] = val.clone()
                else: assert torch.allclose(val, ref[sname], atol=1e-3, rtol=1e-4), (sname, f, float((val - ref[sname]).abs().max()))
for k, t in res.items(): print(k, round(1e3 * st.median(t), 2), "ms")
