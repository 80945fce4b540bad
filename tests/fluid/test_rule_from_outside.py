"""A collision rule added from outside the engine (issue 42's proof of the registry).

The rule is defined here, in the test file: reverse every particle's velocity relative to its
cell's mean, v' = 2 u - v (an MPCD rule that conserves each cell's momentum and energy, and not its
angular momentum). Registered with engine.fluid.rules, it runs a scene through the plan, `mpcd
run`, a checkpoint and a resume, touching no file under engine/. The test checks the physics of
the rule as the built-in rules are checked, and that resume is exact.
"""
from dataclasses import dataclass

import pytest
import torch
import yaml

from engine import Scene, Simulation
from engine.cli import main
from engine.core.errors import InputError
from engine.core.operation import Operation
from engine.fluid import rules
from engine.fluid.cells import _inv_counts


@dataclass(frozen=True)
class ReverseParameters:
    """The test rule's own key of the scene's `fluid` section: v' - u = -strength (v - u)."""
    strength: float = 1.0

    def validate(self):
        if not (0.0 < float(self.strength) <= 1.0):
            raise InputError("fluid.strength", "a number in (0, 1] (the reversal's strength)", self.strength)


class CollideReverse(Operation):
    """v' = u_cell - s (v - u_cell): each velocity reversed relative to its cell's mean, scaled by
    the strength s (test rule; s = 1: v' = 2 u - v)."""
    name = "collide_reverse"

    def __init__(self, scene, sizes):
        super().__init__(scene, sizes)
        self.p = rules.get(scene.fluid.rule).params_of(scene.fluid)      # the rule's parameters

    def what(self):
        return (f"v' = u - {self.p.strength:g} (v - u) per cell (a rule defined in "
                f"tests/fluid/test_rule_from_outside.py)")

    def buffers(self):
        return {"cell means (3, C)": 3 * self.s.C * self.s.isz}

    def __call__(self, sim):
        v, b = sim.v_all, sim.bins
        mean = torch.zeros((3, b.n_cells), dtype=v.dtype, device=v.device)
        for i in range(3):
            mean[i].index_add_(0, b.cell, v[i])
        b.grid.fold(mean)
        mean.mul_(_inv_counts(b, v.dtype))
        u = mean.index_select(1, b.cell)
        v.sub_(u).mul_(-float(self.p.strength)).add_(u)


class ReverseRule(rules.Rule):
    """The test rule: an ideal gas (the base class' pressure), no viscosity theory."""


@pytest.fixture
def reverse_rule():
    rules.register(ReverseRule(name="reverse", title="velocity reversal", operation=CollideReverse,
                               paper_parameters=dict(n0=10, dt=0.1), params=ReverseParameters))
    yield "reverse"
    rules.unregister("reverse")


def test_a_rule_from_outside_runs_with_its_physics(reverse_rule):
    sc = Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": reverse_rule, "n0": 10},
                          "run": {"dtype": "float64", "seed": 3}})
    sim = Simulation(sc)
    assert "collide_reverse" in sim.plan.names and "v' = u - 1 (v - u)" in sim.plan.describe()
    p0, e0 = sim.total_momentum(), sim.kinetic_energy()
    v0 = sim.v_fluid.clone()
    sim.run(20)
    assert float((sim.total_momentum() - p0).abs().max()) < 1e-9       # momentum per cell
    assert abs(sim.kinetic_energy() - e0) < 1e-9 * e0                  # and energy: v' - u = -(v - u)
    assert not torch.equal(sim.v_fluid, v0)
    assert rules.pressure({"rule": reverse_rule, "n0": 10, "dt": 0.1})["total"] == 10.0
    with pytest.raises(NotImplementedError):
        rules.viscosity({"rule": reverse_rule, "n0": 10, "dt": 0.1})


def test_a_rule_from_outside_checkpoints_and_resumes_exactly(reverse_rule, one_run_and_two_segments):
    scene = {"box": {"cells": [6, 6, 6]}, "fluid": {"rule": reverse_rule, "n0": 10},
             "run": {"steps": 10, "checkpoint_every": 5, "seed": 4, "dtype": "float64"}}
    a, b = one_run_and_two_segments(scene, 5)
    assert a["step"] == b["step"] == 10
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])


def test_the_rule_is_gone_when_unregistered():
    with pytest.raises(Exception) as exc:
        Scene.from_dict({"fluid": {"rule": "reverse"}})
    assert str(exc.value).startswith("fluid.rule: must be one of srd, at, at_a, extended")


def test_a_rule_from_outside_brings_its_own_scene_key(reverse_rule, tmp_path):
    """The rule's parameter is a key of the scene's fluid section like the built-in rules' (flat),
    checked by the rule's own dataclass; the engine's files were not touched to add it."""
    sc = Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": reverse_rule, "n0": 10, "strength": 0.5},
                          "run": {"dtype": "float64", "seed": 3}})
    sim = Simulation(sc)
    assert "v' = u - 0.5 (v - u)" in sim.plan.describe()
    p0, e0 = sim.total_momentum(), sim.kinetic_energy()
    sim.run(10)
    assert float((sim.total_momentum() - p0).abs().max()) < 1e-9       # momentum per cell
    assert sim.kinetic_energy() < 0.9 * e0                             # s < 1 removes relative energy
    assert Scene.from_dict(sc.to_dict()).fluid.rule_keys == {"strength": 0.5}     # round trip
    with pytest.raises(InputError) as exc:
        Scene.from_dict({"fluid": {"rule": reverse_rule, "strength": 2.0}})
    assert exc.value.field == "fluid.strength"
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": reverse_rule, "strength": 0.5},
                                 "run": {"steps": 4}}))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0


def test_a_key_of_no_registered_rule_is_unknown():
    with pytest.raises(InputError) as exc:
        Scene.from_dict({"fluid": {"rule": "srd", "strength": 0.5}})
    assert exc.value.field == "fluid.strength" and "known key" in str(exc.value)
