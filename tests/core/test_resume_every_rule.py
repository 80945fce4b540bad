"""Resume is exact for every collision rule, with walls and rods (issue 43; HOOMD's habit of one
test parametrised over every method of a kind).

A run in three segments, each a new Simulation loaded from the checkpoint of the one before, equals
one uninterrupted run bit for bit: fluid positions and velocities, the rods' four state arrays, the
no-slip ghosts' near-wall flow, and the rods' trajectory (same steps, same values, no duplicate
frames). The scene has everything a study's scene has: a slit with thermal ghosts, squirmer rods
with a force dipole, the wall constraint and a body force.
"""
import h5py
import numpy as np
import pytest
import torch
import yaml

from engine.cli import main
from engine.core import checkpoint
from engine.fluid import rules as _rules

RULES = list(_rules.names())        # every registered rule


def _scene(rule, compile_=False):
    fluid = {"rule": rule, "n0": 5, "dt": 0.1 if rule != "extended" else 0.02}
    if rule == "at_a":
        fluid["angular_momentum"] = True
    return {"box": {"cells": [20, 20, 6]},
            "boundaries": {"walls": {"enabled": True, "ghosts": "thermal"},
                           "body_force": {"kind": "uniform", "g": [0.002, 0.0, 0.0]}},
            "fluid": fluid,
            "rods": {"enabled": True, "count": 3, "aspect_ratio": 1.75, "chi": -0.5, "B1": 0.1,
                     "confinement": "constraint", "trajectory_every": 2},
            "observables": {"every": 2, "temperature": True},
            "run": {"steps": 12, "checkpoint_every": 4, "seed": 5, "dtype": "float64",
                    "compile": compile_}}


def _run_in_segments(tmp_path, scene):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    one, seg = tmp_path / "one", tmp_path / "seg"
    assert main(["run", str(p), "--out", str(one), "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(seg), "--until", "5", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(seg), "--resume", "auto", "--until", "9", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(seg), "--resume", "auto", "--quiet"]) == 0
    return one, seg


def _assert_identical(one, seg):
    a, b = checkpoint.load(one / "checkpoint.pt"), checkpoint.load(seg / "checkpoint.pt")
    assert a["step"] == b["step"] == 12
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])
    assert a["rods"] is not None
    for k in ("position", "axis", "momentum", "angular_momentum"):
        assert torch.equal(a["rods"][k], b["rods"][k]), k
    assert (a["wall_flow"] is None) == (b["wall_flow"] is None)        # thermal ghosts keep none
    if a["wall_flow"] is not None:
        assert torch.equal(a["wall_flow"], b["wall_flow"])
    with h5py.File(one / "trajectory.h5") as h1, h5py.File(seg / "trajectory.h5") as h2:
        s1, s2 = h1["particles/rods/position/step"][:], h2["particles/rods/position/step"][:]
        assert list(s1) == list(s2) == [2, 4, 6, 8, 10, 12]
        assert np.array_equal(h1["particles/rods/position/value"][:], h2["particles/rods/position/value"][:])
        t1, t2 = h1["observables/temperature/value"][:], h2["observables/temperature/value"][:]
        assert np.array_equal(t1, t2)
        # the rods moved: the equality above is not that of a frozen state
        pos = h1["particles/rods/position/value"][:]
        assert np.abs(pos[-1] - pos[0]).max() > 1e-3


@pytest.mark.parametrize("rule", RULES)
def test_three_segments_equal_one_run_every_rule_with_walls_and_rods(tmp_path, rule):
    one, seg = _run_in_segments(tmp_path, _scene(rule))
    _assert_identical(one, seg)


@pytest.mark.long
def test_three_segments_equal_one_run_compiled_in_one_process(tmp_path):
    """Compiled (torch.compile, inductor) with rods and walls: segments resumed in the same process
    equal the uninterrupted run bit for bit. Across processes a compiled AT+a step is not
    bit-reproducible (inductor may choose another reduction order for a fresh compile; seen in 2 of
    3 process pairs, docs/validation.md), so this test holds what the engine guarantees: within
    one process, and with the same compiled graphs. Long tier: compiling the rods' kernels takes
    ~2 CPU-minutes."""
    one, seg = _run_in_segments(tmp_path, _scene("at", compile_=True))
    _assert_identical(one, seg)
