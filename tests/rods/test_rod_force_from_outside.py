"""A rod force added from outside the engine (issue 42's second proof of the design).

The force is defined here, in the test file: a uniform field that pushes every rod along x with
force f0 (an external force: the total momentum of fluid + rods grows by R f0 per unit time, and
by nothing else). Registered with engine.rods.forces, a scene names it in `rods.forces`; it runs
through the plan, the rods' MD (the fused MD of two or more rods), `mpcd run`, a checkpoint and a
resume, touching no file under engine/.
"""
import pytest
import torch

from engine import Scene, Simulation
from engine.core.errors import InputError
from engine.rods import forces as rod_forces

F0 = 0.02          # kBT / a0 per rod


class PushX:
    """F = f0 x on every rod, no torque, energy -f0 sum x (a test force)."""

    def __init__(self, f0):
        self.f0 = float(f0)

    def __call__(self, positions, axes):
        force = torch.zeros_like(positions)
        force[:, 0] = self.f0
        return force, torch.zeros_like(axes), -self.f0 * positions[:, 0].sum()


@pytest.fixture
def push_x():
    rod_forces.register("push_x", lambda scene: PushX(F0))
    yield "push_x"
    rod_forces.unregister("push_x")


def _scene(forces=(), steps=0, **run):
    return {"box": {"cells": [24, 24, 10]}, "fluid": {"rule": "at", "n0": 5},
            "rods": {"enabled": True, "count": 2, "aspect_ratio": 1.75, "radius": 1.5, "B1": 0.1,
                     "forces": list(forces)},
            "run": {"dtype": "float64", "seed": 6, "steps": steps, **run}}


@pytest.mark.parametrize("pushed", [True, False], ids=["push_x", "control"])
def test_a_rod_force_from_outside_adds_its_impulse_and_nothing_else(push_x, pushed):
    sim = Simulation(Scene.from_dict(_scene([push_x] if pushed else [])))
    assert ("push_x" in sim.plan.describe()) == pushed
    p0 = sim.total_momentum_with_rods()
    n = 30
    sim.run(n)
    dp = sim.total_momentum_with_rods() - p0
    expected = torch.tensor([2 * F0 * n * sim.scene.fluid.dt if pushed else 0.0, 0.0, 0.0], dtype=torch.float64)
    # fluid + rods conserve momentum to round-off; the field adds R f0 dt per step
    assert float((dp - expected).abs().max()) < 1e-9, (dp, expected)


def test_a_rod_force_from_outside_checkpoints_and_resumes_exactly(push_x, one_run_and_two_segments):
    a, b = one_run_and_two_segments(_scene([push_x], steps=10, checkpoint_every=5), 5)
    assert a["step"] == b["step"] == 10
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])
    for k in ("position", "axis", "momentum", "angular_momentum"):
        assert torch.equal(a["rods"][k], b["rods"][k])


def test_an_unknown_rod_force_names_the_field_and_the_registered_ones():
    with pytest.raises(InputError) as exc:
        Scene.from_dict(_scene(["push_x"]))
    assert str(exc.value).startswith("rods.forces: must be names of registered rod forces: midplane_harmonic")
