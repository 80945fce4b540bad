"""The compiled step (run.compile: true, torch.compile of engine.kernels) computes the same
trajectory as the eager step: same random numbers, same physics, to float round-off."""
import pytest
import torch

from engine import Simulation


@pytest.mark.parametrize("rule,boundaries,rng", [
    ("srd", {}, "torch"), ("at", {"walls": True}, "torch"), ("at_a", {"lees_edwards": {"shear_rate": 0.05}}, "torch"),
    ("extended", {}, "torch"), ("at", {"walls": True}, "counter"), ("at_a", {}, "counter"),
])
def test_compiled_equals_eager(make_scene, rule, boundaries, rng):
    """With the torch generator the compiled and eager runs draw the same numbers; the
    counter-based generator is itself a kernel, and its compiled and eager transcendentals
    may differ in the last float32 bit, hence the looser bound there."""
    runs = []
    for compiled in (False, True):
        sc = make_scene(rule, cells=(5, 6, 7), n0=6, boundaries=boundaries, run={"compile": compiled, "rng": rng})
        if rule == "extended":
            sc.fluid.c = 0.3
        sim = Simulation(sc)
        sim.run(4)
        runs.append(sim)
    a, b = runs
    tol = 1e-10 if rng == "torch" else 1e-5
    assert torch.allclose(a.x_fluid, b.x_fluid, rtol=0, atol=tol)
    assert torch.allclose(a.v_fluid, b.v_fluid, rtol=0, atol=tol)
