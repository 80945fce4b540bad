"""Throughput benchmark: particle-steps per second of a pure fluid (optionally in a slit)."""
from __future__ import annotations

import time

import torch

from .scene import Scene
from .simulation import Simulation


def bench(rule="srd", cells=64, n0=10.0, steps=20, device="cpu", dtype="float32", walls=False,
          warmup=20, breakdown=False, extra_fluid=None, compile=False, slit=0, rods_phi=0.0,
          aspect_ratio=2.5):
    """Throughput of one scene: a periodic L^3 box, or with `slit` = dz an L x L x dz Hele-Shaw
    slit (walls); with `rods_phi` > 0 squirmer rods (aspect ratio `aspect_ratio`, midplane
    constraint, 3 MD substeps as in paper 4) at that area fraction."""
    fluid = {"rule": rule, "n0": n0}
    fluid.update(extra_fluid or {})
    if rule == "at_a":
        fluid.setdefault("dt", 0.02)
    elif rule == "extended":
        fluid.setdefault("dt", 0.005)
    else:
        fluid.setdefault("dt", 0.1)
    walls = bool(walls or slit)
    d = {}
    if rods_phi:
        d["rods"] = {"enabled": True, "phi": float(rods_phi), "aspect_ratio": float(aspect_ratio),
                     "confinement": "constraint", "substeps": 3}
    sc = Scene.from_dict({"box": {"cells": [cells, cells, int(slit) if slit else cells]}, "fluid": fluid,
                          "boundaries": {"walls": walls}, **d,
                          "run": {"device": device, "dtype": dtype, "seed": 1, "compile": bool(compile),
                                  "check_every": 0}})
    sim = Simulation(sc)
    sim.run(warmup)
    timings = {}
    t0 = time.perf_counter()
    if breakdown:
        for _ in range(steps):
            sim.step_timed(timings)
    else:
        sim.run(steps)
    wall = time.perf_counter() - t0
    out = {"rule": rule, "cells": cells, "n0": n0, "dt": fluid["dt"], "steps": steps, "device": device,
           "dtype": dtype, "walls": walls, "compile": bool(compile), "slit": slit, "rods_phi": rods_phi,
           "n_rods": 0 if sim.rods is None else int(sim.rods.position.shape[0]), "n_particles": sim.n_fluid, "wall_s": wall,
           "particle_steps_per_s": sim.n_fluid * steps / wall, "torch": torch.__version__,
           "workspace_bytes": sim.ws.nbytes()}
    if device.startswith("cuda"):
        out["max_memory_bytes"] = torch.cuda.max_memory_allocated()
    if breakdown:
        out["breakdown_ms"] = {k: 1e3 * v / steps for k, v in timings.items()}
    return out
