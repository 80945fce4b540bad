"""Each rule's parameters are its own dataclass (Rule.params), read from the scene's flat `fluid`
keys: one set of defaults (the scene's equal the rule's), each bad value refused naming its
field, and a setting the engine does not implement refused instead of silently ignored."""
import dataclasses

import pytest

from engine import Scene, Simulation
from engine.core.errors import InputError
from engine.core.scene import Fluid
from engine.fluid import rules


def test_the_scene_defaults_are_the_rules_defaults():
    fluid = Fluid()
    checked = 0
    for rule in rules.REGISTRY.values():
        if rule.params is None:
            continue
        for f in dataclasses.fields(rule.params):
            assert getattr(fluid, f.name) == f.default, (rule.name, f.name)
            checked += 1
        assert rule.parameters == tuple(f.name for f in dataclasses.fields(rule.params))
    assert checked >= 8


@pytest.mark.parametrize("fluid,field", [
    ({"rule": "srd", "srd_angle": 180.0}, "fluid.srd_angle"),
    ({"rule": "srd", "srd_thermostat": "yes"}, "fluid.srd_thermostat"),
    ({"rule": "extended", "c": 0.0}, "fluid.c"),
    ({"rule": "extended", "probability": "unbounded"}, "fluid.probability"),
    ({"rule": "extended", "restore_kT": 1}, "fluid.restore_kT"),
    # settings that used to be accepted and did nothing
    ({"rule": "extended", "thermostat": False}, "fluid.thermostat"),
    ({"rule": "at_a", "angular_momentum": False}, "fluid.angular_momentum"),
])
def test_a_bad_parameter_names_its_field(fluid, field):
    with pytest.raises(InputError) as exc:
        Scene.from_dict({"fluid": fluid})
    assert exc.value.field == field


def test_the_extended_rule_without_its_correction_is_still_a_choice():
    sim = Simulation(Scene.from_dict({"box": {"cells": [4, 4, 4]},
                                      "fluid": {"rule": "extended", "n0": 5, "dt": 0.02, "angular_momentum": False}}))
    op = next(o for o in sim.plan.ops if o.name == "collide_extended")
    assert op.p.angular_momentum is False and "angular-momentum" not in op.what()
    sim.run(2)


def test_theory_reads_the_rules_parameters_and_their_defaults():
    # a fluid section without the rule's keys takes the rule's defaults, as a scene does
    a = rules.viscosity({"rule": "extended", "n0": 20, "dt": 0.005})
    b = rules.viscosity({"rule": "extended", "n0": 20, "dt": 0.005, "c": 0.01, "probability": "bounded"})
    assert a == b
    assert rules.viscosity({"rule": "srd", "n0": 10, "dt": 0.1}) == \
        rules.viscosity({"rule": "srd", "n0": 10, "dt": 0.1, "srd_angle": 130.0})
