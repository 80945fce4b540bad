"""The compiled step (run.compile: true, torch.compile of engine.kernels) computes the same
trajectory as the eager step: same random numbers, same physics, to float round-off."""
import pytest
import torch

from engine import Simulation


@pytest.mark.parametrize("rule,boundaries", [
    ("srd", {}), ("at", {"walls": True}), ("at_a", {"lees_edwards": {"shear_rate": 0.05}}), ("extended", {}),
])
def test_compiled_equals_eager(make_scene, rule, boundaries):
    runs = []
    for compiled in (False, True):
        sc = make_scene(rule, cells=(5, 6, 7), n0=6, boundaries=boundaries, run={"compile": compiled})
        if rule == "extended":
            sc.fluid.c = 0.3
        sim = Simulation(sc)
        sim.run(4)
        runs.append(sim)
    a, b = runs
    assert torch.allclose(a.x_fluid, b.x_fluid, rtol=0, atol=1e-10)
    assert torch.allclose(a.v_fluid, b.v_fluid, rtol=0, atol=1e-10)
