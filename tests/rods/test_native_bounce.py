"""The native bounce-back pass (engine/native/rod_bounce.c) against the torch implementation it
replaces on CPU (engine.rods.coupling: the search kernels and rod_bounce_hits), on every call
signature: float32 and float64, all particles or a subset (the clearance bounds), pushers and
pullers with β, a slit and a periodic box, rods of several spheres and one. From the same state
both find the same particles near a rod and bounce the same ones; positions, velocities,
clearances and the rods' momentum and angular-momentum changes agree to the rounding of the type
(the native pass sums the rods' changes in double, in another order)."""
import pytest
import torch

import engine.rods.coupling as C
from engine import Scene, Simulation, native

pytestmark = pytest.mark.skipif(not native.available(), reason="the native library is not built here")


def _state(dtype, walls, chi, beta, aspect):
    d = {"box": {"cells": [24, 24, 8 if walls else 24]}, "fluid": {"rule": "at", "n0": 6, "dt": 0.1},
         "rods": {"enabled": True, "count": 5, "radius": 1.5, "aspect_ratio": aspect, "B1": 0.08, "chi": chi,
                  "beta": beta, "confinement": "constraint"},
         "run": {"dtype": dtype, "seed": 5, "compile": False}}
    if walls:
        d["boundaries"] = {"walls": {"enabled": True, "ghosts": "thermal"}}
    sim = Simulation(Scene.from_dict(d))
    sim.run(3)
    c = sim.rod_coupling
    c.refresh_occupancy()
    # one streaming step ahead: the positions the bounce-back sees
    x = sim.x_fluid + sim.v_fluid * sim.scene.fluid.dt
    for i, L in enumerate(c.box):
        x[i] = torch.remainder(x[i], L) if c.periodic[i] else x[i].clamp(1e-6, L - 1e-6)
    return sim, x.contiguous(), sim.v_fluid.clone()


def _torch_path(monkeypatch):
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setattr(native, "_TRIED", True)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("scene", ["slit pushers", "periodic pullers with beta", "spheres"])
@pytest.mark.parametrize("subset", [False, True])
def test_native_bounce_equals_the_torch_pass(monkeypatch, dtype, scene, subset):
    walls, chi, beta, aspect = {"slit pushers": (True, -0.5, 0.0, 3.25), "periodic pullers with beta": (False, 1.0, 0.5, 2.5),
                                "spheres": (True, 0.0, 0.0, 1.0)}[scene]
    sim, x, v = _state(dtype, walls, chi, beta, aspect)
    c = sim.rod_coupling
    near = c.occupancy.near(x)[::2].contiguous() if subset else None   # a subset, as the clearance bounds give
    args = (1.0, sim.scene.fluid.dt, sim.rods, c.shape, c.box, c.periodic, c.occupancy)
    xa, va = x.clone(), v.clone()
    a = C.bounce_back_rods(xa, va, *args, near=near)
    with monkeypatch.context() as m:
        _torch_path(m)
        xb, vb = x.clone(), v.clone()
        b = C.bounce_back_rods(xb, vb, *args, near=near)
    assert a[2] == b[2] > 0                                  # the same number bounced
    assert torch.equal(a[3][0], b[3][0])                     # the same particles tested
    tol = 1e-5 if dtype == "float32" else 1e-12
    L = max(c.box)
    assert torch.allclose(xa, xb, rtol=0, atol=tol * L) and torch.allclose(va, vb, rtol=0, atol=tol * 10)
    assert torch.allclose(a[3][1], b[3][1], rtol=0, atol=tol * 10)
    for k in (0, 1):
        scale = b[k].abs().max()
        assert torch.allclose(a[k], b[k], rtol=0, atol=tol * 10 * float(scale)), (k, (a[k] - b[k]).abs().max(), scale)
    changed = (xa != x).any(0)
    assert int(changed.sum()) == a[2]                       # only the bounced particles moved


def test_native_bounce_reports_a_nan_position():
    from engine.core.errors import SimulationError
    sim, x, v = _state("float32", True, 0.0, 0.0, 2.5)
    c = sim.rod_coupling
    x[0, 3] = float("nan")
    with pytest.raises(SimulationError, match="NaN"):
        C.bounce_back_rods(x, v, 1.0, 0.1, sim.rods, c.shape, c.box, c.periodic, c.occupancy)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("scene", ["slit pushers", "periodic pullers with beta", "spheres"])
@pytest.mark.parametrize("subset", [False, True])
def test_native_membership_equals_the_torch_search(dtype, scene, subset):
    """repair_overlaps' search (engine.native.rods_containing against _particles_in_rods): the
    same particles inside a rod, with the same rod, in the same order."""
    walls, chi, beta, aspect = {"slit pushers": (True, -0.5, 0.0, 3.25), "periodic pullers with beta": (False, 1.0, 0.5, 2.5),
                                "spheres": (True, 0.0, 0.0, 1.0)}[scene]
    sim, x, _ = _state(dtype, walls, chi, beta, aspect)
    c = sim.rod_coupling
    near = c.occupancy.near(x)[1::2].contiguous() if subset else None
    a = native.rods_containing(x, near, c.occupancy, sim.rods.position, sim.rods.axis,
                               C.membership_constants(c.box, c.periodic, c.shape))
    b = C._particles_in_rods(x, sim.rods, c.shape, c.box, c.periodic, c.occupancy, near)
    assert a[0].numel() > 0
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("periodic", [(True, True, False), (True, True, True)])
def test_native_ghost_impulse_equals_the_torch_kernel(dtype, periodic):
    """The rod ghosts' momentum to their rods (rod_md.c) against the torch kernel
    (coupling.rod_ghost_impulse): the same sums to the rounding of the type, ghosts across the
    periodic boundary included; a rod index outside the rods is refused."""
    from engine.core.kernel_registry import EAGER
    g = torch.Generator().manual_seed(11)
    R, G, box = 7, 3000, (20.0, 16.0, 6.0)
    pos = torch.rand(R, 3, generator=g, dtype=torch.float64) * torch.tensor(box, dtype=torch.float64)
    rod = torch.randint(0, R, (G,), generator=g)
    x = ((pos[rod].T.to(dtype) + 2.0 * torch.randn(3, G, generator=g, dtype=dtype)) % torch.tensor(box, dtype=dtype).view(3, 1)).contiguous()
    b, a = torch.randn(3, G, generator=g, dtype=dtype), torch.randn(3, G, generator=g, dtype=dtype)
    out = torch.zeros(6, R, dtype=dtype)
    native.rod_ghost_impulse(out, list(x), list(b), list(a), rod, pos, 1.5, box, periodic)
    ref = torch.zeros(6, R, dtype=dtype)
    flags = [1.0 if p else 0.0 for p in periodic]
    EAGER.rod_ghost_impulse(list(ref.unbind(0)), x[0], x[1], x[2], b[0], b[1], b[2], a[0], a[1], a[2], rod,
                            list(pos.T.to(dtype)), 1.5, *box, *flags)
    tol = 1e-4 if dtype == torch.float32 else 1e-10
    assert float((out - ref).abs().max()) < tol * float(ref.abs().max())
    assert float(ref[3:].abs().max()) > 1.0           # torques: the arms matter
    with pytest.raises(ValueError, match="outside"):
        native.rod_ghost_impulse(torch.zeros(6, R, dtype=dtype), list(x), list(b), list(a), rod + R, pos, 1.5, box,
                                 periodic)
