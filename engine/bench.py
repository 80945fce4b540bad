"""Throughput benchmark: particle-steps per second of a pure fluid (optionally in a slit)."""
from __future__ import annotations

import time

import torch

from engine.core.scene import Scene
from engine.core.simulation import Simulation


def scene_for(rule="srd", cells=64, n0=10.0, device="cpu", dtype="float32", walls=False, extra_fluid=None,
              compile=False, slit=0, rods_phi=0.0, aspect_ratio=2.5):
    """The benchmark scene: a periodic L^3 box, or with `slit` = dz an L x L x dz Hele-Shaw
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
    return sc


def bench(rule="srd", cells=64, n0=10.0, steps=20, device="cpu", dtype="float32", walls=False,
          warmup=20, breakdown=False, extra_fluid=None, compile=False, slit=0, rods_phi=0.0,
          aspect_ratio=2.5, scene=None, no_rods=False):
    """Throughput of a scene: `scene` (a Scene, a dict or a YAML path; its run.compile,
    run.device and run.dtype are replaced by `compile`, `device` and `dtype`; `no_rods` drops its
    rods: the same slit without them), or the built-in one of `scene_for`."""
    if scene is None:
        sc = scene_for(rule, cells, n0, device, dtype, walls, extra_fluid, compile, slit, rods_phi, aspect_ratio)
    else:
        d = (Scene.from_yaml(scene) if isinstance(scene, str) else
             scene if isinstance(scene, Scene) else Scene.from_dict(scene)).to_dict()
        d["run"].update(device=device, dtype=dtype, compile=bool(compile), check_every=0)
        if no_rods:
            d["rods"]["enabled"] = False
        sc = Scene.from_dict(d)
        f, b = sc.fluid, sc.box.cells
        rule, cells, n0, walls = f.rule, list(b), f.n0, sc.boundaries.walls.enabled
        slit, rods_phi = (b[2] if walls else 0), (sc.rods.phi if sc.rods.enabled else 0.0)
        extra_fluid = {"dt": f.dt}
    fluid = {"dt": sc.fluid.dt}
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
    out = {"rule": rule, "cells": cells, "n0": n0, "dt": fluid["dt"], "scene": scene if isinstance(scene, str) else None, "steps": steps, "device": device,
           "dtype": dtype, "walls": walls, "compile": bool(compile), "slit": slit, "rods_phi": rods_phi,
           "n_rods": 0 if sim.rods is None else int(sim.rods.position.shape[0]), "n_particles": sim.n_fluid, "wall_s": wall,
           "particle_steps_per_s": sim.n_fluid * steps / wall, "torch": torch.__version__,
           "workspace_bytes": sim.ws.nbytes()}
    if device.startswith("cuda"):
        out["max_memory_bytes"] = torch.cuda.max_memory_allocated()
    if breakdown:
        out["breakdown_ms"] = {k: 1e3 * v / steps for k, v in timings.items()}
    return out
