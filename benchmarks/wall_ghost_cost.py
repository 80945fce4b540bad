"""Cost of the no-slip mirror ghosts by parts, on the small slit without rods (eager, 1 thread):
the ghost fill with the reflection, without it, and the wall-layer average (run every
WALL_FLOW_EVERY steps).

    python benchmarks/wall_ghost_cost.py
"""
import os
import time

import torch
import yaml

torch.set_num_threads(1)
from engine import Scene, Simulation  # noqa: E402
from engine.boundaries import walls as W  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
d = yaml.safe_load(open(os.path.join(HERE, "scenes", "small_slit.yaml")))
d["rods"]["enabled"] = False
d["run"]["compile"] = False
sim = Simulation(Scene.from_dict(d))
sim.run(10)
f, shift = sim.scene.fluid, sim.shift


def ms(fn, n=50):
    t0 = time.perf_counter()
    for _ in range(n):
        r = fn()
    return (time.perf_counter() - t0) / n * 1e3, r


t_fill, (gx, gv) = ms(lambda: W.fill_wall_ghosts(sim.cells, shift, f.n0, f.kT, f.mass, sim.gen, sim.dtype, sim.device))
t_mir, _ = ms(lambda: W.fill_wall_ghosts(sim.cells, shift, f.n0, f.kT, f.mass, sim.gen, sim.dtype, sim.device,
                                         flow=sim.wall_flow))
t_avg, _ = ms(lambda: W.update_wall_flow(sim.wall_flow, sim.x_fluid, sim.v_fluid, sim.cells, False, W.wall_flow_weight(f.dt)))
print(f"{sim.n_fluid} fluid particles, {gx.shape[1]} ghosts: fill {t_fill:.2f} ms, with the reflection "
      f"{t_mir:.2f} ms, wall-layer average {t_avg:.2f} ms (every {W.WALL_FLOW_EVERY} steps)")
