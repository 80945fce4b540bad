"""The compiled step (run.compile: true, torch.compile of engine.core.kernels) computes the same
trajectory as the eager step: same random numbers, same physics, to float round-off, with the
per-cell sums split over two threads."""
import pytest
import torch

from engine import Simulation
from engine.core import parallel_scatter


@pytest.fixture(autouse=True)
def split_sums(monkeypatch):
    """The compiled runs sum per cell in two parts (engine.core.parallel_scatter), as on a 2-core
    machine at full size: parts of 64 particles, 2 intra-op threads."""
    monkeypatch.setattr(parallel_scatter, "MIN_PART", 64)
    n = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(n)


# (MPCD-AT with walls and counter-based draws, the study's rule, is test_compiled_rods_equal_eager,
# with rods)
@pytest.mark.parametrize("rule,boundaries,rng", [
    ("srd", {}, "torch"), ("at", {"walls": True}, "torch"), ("at_a", {"lees_edwards": {"shear_rate": 0.05}}, "torch"),
    ("at_a", {}, "counter"), ("extended", {"walls": True}, "counter"),
])
def test_compiled_equals_eager(make_scene, rule, boundaries, rng):
    """With the torch generator the compiled and eager runs draw the same numbers; the
    counter-based generator is itself a kernel, and its compiled and eager transcendentals
    may differ in the last float32 bit, hence the looser bound there."""
    runs = []
    for compiled in (False, True):
        sc = make_scene(rule, cells=(5, 6, 7), n0=6, boundaries=boundaries, run={"compile": compiled, "rng": rng})
        if rule == "extended":
            sc.fluid.c = 0.3                   # with the angular-momentum correction (the default)
        sim = Simulation(sc)
        sim.run(4)
        runs.append(sim)
    a, b = runs
    tol = 1e-10 if rng == "torch" else 1e-5
    assert torch.allclose(a.x_fluid, b.x_fluid, rtol=0, atol=tol)
    assert torch.allclose(a.v_fluid, b.v_fluid, rtol=0, atol=tol)


def test_compiled_rods_equal_eager():
    """A slit with swimming rods (bounce-back with the clearance skin, repair passes, fused
    ghosts, MPCD-AT as in the study, counter-based draws): compiled and eager steps give the
    same trajectory to float round-off. dt = 0.025 keeps the skin on (Simulation.rod_coupling.skin_on)
    and still has repairs in 5 steps."""
    from engine import Scene
    runs = []
    for compiled in (False, True):
        sc = Scene.from_dict({"box": {"cells": [24, 24, 10]}, "boundaries": {"walls": True},
                              "fluid": {"rule": "at", "n0": 6, "dt": 0.025},
                              "rods": {"enabled": True, "count": 3, "aspect_ratio": 1.75, "B1": 0.1, "chi": 0.5,
                                       "confinement": "constraint"},
                              "run": {"dtype": "float64", "seed": 4, "compile": compiled, "rng": "counter"}})
        sim = Simulation(sc)
        sim.run(5)
        runs.append(sim)
    a, b = runs
    assert a.rod_stats["bounced"] == b.rod_stats["bounced"] > 0
    assert a.rod_stats["repaired"] == b.rod_stats["repaired"] > 0
    assert a.rod_coupling.skin_on and b.rod_coupling.skin_on
    assert torch.allclose(a.x_fluid, b.x_fluid, rtol=0, atol=1e-5)
    assert torch.allclose(a.v_fluid, b.v_fluid, rtol=0, atol=1e-5)
    assert torch.allclose(a.rods.position, b.rods.position, rtol=0, atol=1e-8)
