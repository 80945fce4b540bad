"""Dump one bounce-back's inputs (a scene of benchmarks/native_bounce_in_step.py after 5 eager
steps, one streaming step ahead) as raw files for harness.c, which times
engine/native/rod_bounce.c without Python: the way to compare variants of the C pass on a VM
whose speed drifts (alternate builds in one go), or to count its instructions under valgrind.

    python benchmarks/native_harness/dump.py small|chi          # -> dump_small/ or dump_chi/
    gcc -O2 benchmarks/native_harness/harness.c engine/native/_native*.so -o /tmp/h -Wl,-rpath,$PWD/engine/native
    /tmp/h dump_chi 20                                           # best of 20 calls
"""
import sys, torch, numpy as np
ROOT = __import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.dirname(__import__("os").path.abspath(__file__))))
sys.path.insert(0, ROOT); sys.path.insert(0, ROOT + "/benchmarks")
torch.set_num_threads(1)
import native_bounce_in_step as N
from engine import Scene, Simulation
import engine.rods.coupling as C
name = sys.argv[1]
sim = Simulation(Scene.from_dict(N._scene(name, True, False)))
sim.run(5, progress=False)
c = sim.rod_coupling; c.refresh_occupancy(); occ = c.occupancy
x = sim.x_fluid + sim.v_fluid * sim.scene.fluid.dt
for i, L in enumerate(c.box):
    x[i] = torch.remainder(x[i], L) if c.periodic[i] else x[i].clamp(1e-6, L - 1e-6)
v = sim.v_fluid.clone()
r = sim.rods
vel, omg = C._rigid_velocities(r.momentum, r.angular_momentum, r.axis, float(r.mass), float(r.I_perp), float(r.I_par))
d = f"dump_{name}"
import os; os.makedirs(d, exist_ok=True)
x.contiguous().numpy().tofile(f"{d}/x.bin"); v.contiguous().numpy().tofile(f"{d}/v.bin")
for k, t in (("count", occ.count), ("start", occ.start), ("rods", occ.rods)):
    t.contiguous().numpy().astype(np.int64).tofile(f"{d}/{k}.bin")
for k, t in (("pos", r.position), ("ax", r.axis), ("vel", vel), ("omg", omg)):
    t.float().contiguous().numpy().tofile(f"{d}/{k}.bin")
consts = C.membership_constants(c.box, c.periodic, c.shape)
off = c.shape.offsets_list
with open(f"{d}/params.txt", "w") as f:
    f.write(f"{x.shape[1]} {r.position.shape[0]} {occ.rods.numel()} {occ.dims[0]} {occ.dims[1]} {occ.dims[2]} {len(off)}\n")
    f.write(" ".join(repr(float(q)) for q in consts) + "\n")
    f.write(" ".join(repr(float(q)) for q in off) + "\n")
    s = c.shape
    f.write(f"{sim.scene.fluid.dt!r} 1.0 {float(s.B1)!r} {float(s.beta)!r} {float(s.chi)!r} {float(s.length)!r}\n")
print("dumped", d)
