"""Throughput benchmark: particle-steps per second of a pure fluid (optionally in a slit)."""
from __future__ import annotations

import time

import torch

from engine.core.scene import Scene
from engine.fluid import rules
from engine.core.simulation import Simulation


def scene_for(rule="srd", cells=64, n0=10.0, device="cpu", dtype="float32", walls=False, extra_fluid=None,
              compile=False, slit=0, rods_phi=0.0, aspect_ratio=2.5):
    """The benchmark scene: a periodic L^3 box, or with `slit` = dz an L x L x dz Hele-Shaw
    slit (walls); with `rods_phi` > 0 squirmer rods (aspect ratio `aspect_ratio`, midplane
    constraint, 3 MD substeps as in paper 4) at that area fraction."""
    fluid = {"rule": rule, "n0": n0}
    fluid.update(extra_fluid or {})
    fluid.setdefault("dt", rules.get(rule).paper_parameters["dt"])     # the papers' time step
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


def compiled_graphs() -> int:
    """Graphs torch.compile has built in this process so far (dynamo's counter)."""
    try:
        from torch._dynamo.utils import counters
        return int(counters["stats"]["unique_graphs"])
    except Exception:                   # noqa: BLE001 -- an internal counter; absent: no check
        return 0


def timed_steps(sim, steps: int, breakdown: bool = False, max_tries: int = 3):
    """Time `steps` steps one at a time. A step in which torch.compile built a graph (a shape
    seen for the first time, e.g. a single particle to test, which dynamic shapes specialise) is
    left out and replaced by another, up to `max_tries` x steps in all: such a one-off
    compilation costs 0.1-1 s and read as a slow operation in short benchmarks of the small
    slit. Returns (wall seconds of the kept steps, their per-operation seconds, kept, left out)."""
    sync = torch.cuda.synchronize if sim.device.type == "cuda" else (lambda: None)
    wall, timings, kept, left_out = 0.0, {}, 0, 0
    for _ in range(max_tries * steps):
        if kept == steps:
            break
        g, t = compiled_graphs(), {}
        sync()
        t0 = time.perf_counter()
        if breakdown:
            sim.step_timed(t)
        else:
            sim.step()
        sync()
        dt = time.perf_counter() - t0
        if compiled_graphs() != g:
            left_out += 1
            continue
        wall, kept = wall + dt, kept + 1
        for k, v in t.items():
            timings[k] = timings.get(k, 0.0) + v
    return wall, timings, kept, left_out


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
    wall, timings, steps, left_out = timed_steps(sim, steps, breakdown)
    if steps == 0:
        raise RuntimeError(f"torch.compile built a graph in every one of {left_out} timed steps: no steady "
                           "step to time (raise --warmup)")
    out = {"rule": rule, "cells": cells, "n0": n0, "dt": fluid["dt"], "scene": scene if isinstance(scene, str) else None, "steps": steps, "device": device,
           "dtype": dtype, "walls": walls, "compile": bool(compile), "slit": slit, "rods_phi": rods_phi,
           "n_rods": 0 if sim.rods is None else int(sim.rods.position.shape[0]), "n_particles": sim.n_fluid, "wall_s": wall,
           "particle_steps_per_s": sim.n_fluid * steps / wall, "torch": torch.__version__,
           "workspace_bytes": sim.ws.nbytes(), "warmup": warmup,
           "steps_left_out_compiling": left_out}
    if device.startswith("cuda"):
        out["max_memory_bytes"] = torch.cuda.max_memory_allocated()
    if breakdown:
        out["breakdown_ms"] = {k: 1e3 * v / steps for k, v in timings.items()}
    return out
