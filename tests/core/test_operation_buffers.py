"""Operations own their buffers (issue 42): when the simulation is built, each operation of the
plan reserves the scratch buffers its step fetches by name (Operation.attach), at the scene's
bounds. Parametrised over every registered rule and over the scenes that switch buffers on or
off (bulk, Lees-Edwards shear, a body force, the SRD thermostat, a slit with rods at a time step
with and without clearance bounds). After a few steps:
- every buffer of the workspace was reserved by an operation of the plan: none was fetched by a
  step that did not declare it;
- none had to grow: the reservation held every step's request (ghosts vary per step);
- `buffers()` reports the reserved buffers as allocated: the bytes the workspace holds, at least
  the estimate and at most the headroom above it (engine.core.workspace.headroom).
"""
import pytest
import torch

from engine import Scene, Simulation
from engine.core.workspace import Workspace, headroom
from engine.fluid import rules

RULES = [r for r in rules.names()]


def _fluid(rule):
    return {"rule": rule, "n0": 5, "dt": 0.02 if rule == "extended" else 0.1}


SCENES = {
    "bulk": lambda rule: {"box": {"cells": [8, 8, 8]}, "fluid": _fluid(rule)},
    "sheared": lambda rule: {"box": {"cells": [8, 8, 8]}, "fluid": _fluid(rule),
                             "boundaries": {"lees_edwards": {"shear_rate": 0.01}}},
    "body force": lambda rule: {"box": {"cells": [8, 8, 8]}, "fluid": _fluid(rule),
                                "boundaries": {"body_force": {"kind": "uniform", "g": [0.001, 0.0, 0.0]}}},
    "slit with rods": lambda rule: {
        "box": {"cells": [16, 16, 6]}, "fluid": _fluid(rule),
        "boundaries": {"walls": {"enabled": True, "ghosts": "thermal"}},
        "rods": {"enabled": True, "count": 3, "radius": 1.5, "aspect_ratio": 1.75, "B1": 0.05,
                 "confinement": "constraint"}},
    "slit with rods, clearance bounds": lambda rule: {
        "box": {"cells": [16, 16, 6]}, "fluid": {**_fluid(rule), "dt": 0.01},
        "boundaries": {"walls": {"enabled": True, "ghosts": "thermal"}},
        "rods": {"enabled": True, "count": 3, "radius": 1.5, "aspect_ratio": 1.75, "B1": 0.05,
                 "confinement": "constraint"}},
}


def _check(sim):
    names = set(sim.plan.names)
    ledger = sim.ws.ledger()
    assert ledger, "the plan reserved no buffers"
    unowned = [(n, str(d)) for n, d, owner, _b in ledger if owner not in names]
    assert not unowned, f"fetched by the step without a reservation: {unowned}"
    assert not sim.ws.grown, f"grew after their reservation: {sorted(sim.ws.grown)}"
    for op in sim.plan.ops:
        assert op.workspace is sim.ws
        reported = op.buffers()
        for key, (label, shape, dtype) in op.scratch().items():
            n = 1
            for d in shape:
                n *= int(d)
            size = (dtype or sim.dtype).itemsize
            assert reported[label] == sim.ws.nbytes_of(key, dtype) == headroom(n) * size, (op.name, key)


@pytest.mark.parametrize("where", sorted(SCENES))
@pytest.mark.parametrize("rule", RULES)
def test_every_operation_reserves_what_its_step_uses(rule, where):
    sc = Scene.from_dict({**SCENES[where](rule), "run": {"steps": 4, "seed": 3, "compile": False}})
    sim = Simulation(sc)
    sim.run(4, progress=False)
    _check(sim)
    if where == "slit with rods, clearance bounds":
        assert sim.rod_coupling.skin_on and "rod_flag" in {n for n, *_ in sim.ws.ledger()}


def test_srd_thermostat_buffers():
    sc = Scene.from_dict({"box": {"cells": [8, 8, 8]}, "fluid": {"rule": "srd", "n0": 5, "srd_thermostat": True},
                          "run": {"steps": 3, "compile": False}})
    sim = Simulation(sc)
    sim.run(3, progress=False)
    _check(sim)
    assert {"srd_uu", "srd_nn", "srd_w", "srd_tmp", "srd_ndw"} <= {n for n, *_ in sim.ws.ledger()}


def test_the_ledger_sees_an_unreserved_fetch_and_a_growth():
    """The checks above can fail: a buffer fetched without a reservation has no owner, and one
    fetched larger than reserved is marked grown."""
    ws = Workspace(torch.device("cpu"), torch.float32)
    ws.reserve("a", (3, 10), owner="op")
    ws.get("a", (3, 8))
    assert not ws.grown
    ws.get("a", (3, 40))         # beyond the headroom of (3, 10)
    assert ws.grown == {("a", torch.float32)}
    ws.get("b", (4,))
    assert ("b", torch.float32, None, headroom(4) * 4) in ws.ledger()
