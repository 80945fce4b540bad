"""Body forces: a constant acceleration g per particle (uniform), +g_x below y = Ly/2 and -g_x
above (double Poiseuille flow, thesis L6935), or g_x sin(2 pi y / Ly) (Kolmogorov flow); free
flight under the force, x += v dt + g dt^2/2, v += g dt (the force of the particle's position at
the start of the step)."""
from __future__ import annotations

import math

import torch
from engine.core.operation import Operation


def body_force_acceleration(x, kind: str, g, Ly: float):
    """Per-particle acceleration along x: double Poiseuille (thesis L6935) +g for y < Ly/2, -g
    above; Kolmogorov g sin(2 pi y / Ly). Returns a (M,) tensor; uniform forces need no tensor."""
    if kind == "kolmogorov":
        return torch.sin(x[1] * (2.0 * math.pi / Ly)).mul_(g[0])
    return torch.where(x[1] < 0.5 * Ly, g[0], -g[0]).to(x.dtype)


def stream_accelerated(x, v, dt: float, kind: str, g, Ly: float):
    """Free flight under a constant body force: x += v dt + g dt^2/2, v += g dt."""
    if kind == "uniform":
        for d in range(3):
            if g[d] != 0.0:
                x[d].add_(v[d], alpha=dt).add_(0.5 * g[d] * dt * dt)
                v[d].add_(g[d] * dt)
            else:
                x[d].add_(v[d], alpha=dt)
        return
    ax = body_force_acceleration(x, kind, g, Ly)
    x.add_(v, alpha=dt)
    x[0].add_(ax, alpha=0.5 * dt * dt)
    v[0].add_(ax, alpha=dt)


# ---------------------------------------------------------------- plan operations
class StreamAccelerated(Operation):
    """Free flight under a body force: x += v dt + g dt^2/2, v += g dt (uniform, double-Poiseuille
    or Kolmogorov forcing; the kick g dt is bounded by MAX_BODY_KICK thermal speeds). No buffers."""
    name = "stream_accelerated"

    def what(self):
        return f"free flight under body force ({self.scene.boundaries.body_force.kind}), x += v dt + g dt^2/2, v += g dt"

    def held(self):
        return self.state_buffers()

    def __call__(self, sim):
        bf = sim.scene.boundaries.body_force
        if sim.walls:  # bounce-back needs the acceleration of this step
            sim.body_accel_x = (bf.g[0] if bf.kind == "uniform" else
                             body_force_acceleration(sim.x_fluid, bf.kind, bf.g, sim.cells[1]))
        stream_accelerated(sim.x_fluid, sim.v_fluid, sim.scene.fluid.dt, bf.kind, bf.g, sim.cells[1])
