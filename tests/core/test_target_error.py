"""Runs that stop at a target error: the run extends itself in segments until the block error
(with the autocorrelation floor) of the named observable meets the target, and stops near the
step the measured correlation time predicts; out of budget it ends `failed` with the error it
reached; bad targets are one line."""
import json

import numpy as np
import pytest
import yaml

from engine.cli import main
from engine.core.scene import Scene
from engine.stats import autocorrelation_error

SCENE = {"box": {"cells": [5, 5, 5]}, "fluid": {"rule": "at", "n0": 8, "dt": 0.1},
         "observables": {"every": 2, "pressure": True},
         "run": {"steps": 200, "checkpoint_every": 200, "seed": 5, "dtype": "float64",
                 "target_error": {"observable": "P", "relative": 0.0015, "max_steps": 40000}}}


def _write(tmp_path, d):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_run_stops_at_the_target_error_near_the_predicted_step(tmp_path, capsys):
    p = _write(tmp_path, SCENE)
    out = tmp_path / "run"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    meta = json.loads((out / "run.json").read_text())
    st = meta["target_error"]
    assert meta["status"] == "complete" and st["met"]
    assert st["error"] <= 0.0015 * abs(st["value"])
    assert abs(st["value"] - 8.0) < 4 * st["error"]           # P = n kT for MPCD-AT
    assert meta["summary"]["P_err"] == pytest.approx(st["error"])
    # the prediction from the measured variance and integrated autocorrelation time of the
    # whole series: N* = 2 tau_int var / goal^2 samples
    import h5py
    with h5py.File(out / "trajectory.h5") as h5:
        x = np.asarray(h5["observables/pressure/value"])[:, 0]
    goal = 0.0015 * abs(x.mean())
    n_star = x.size * (autocorrelation_error(x) / goal) ** 2        # samples for the autocorrelation error
    assert 0.8 * n_star <= x.size <= 1.6 * n_star + 200, (x.size, n_star)
    assert st["steps"] > 200                                       # it did extend itself
    assert "more steps" in capsys.readouterr().err


def test_out_of_budget_fails_with_the_reached_error(tmp_path, capsys):
    d = json.loads(json.dumps(SCENE))
    d["run"]["target_error"] = {"observable": "P", "relative": 1e-5, "max_steps": 600}
    out = tmp_path / "run"
    assert main(["run", str(_write(tmp_path, d)), "--out", str(out), "--quiet"]) == 3
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "failed" and meta["step"] == 600
    assert "target error not reached" in meta["message"] and not meta["target_error"]["met"]
    assert meta["target_error"]["predicted_steps"] > 600
    # a larger budget on --resume continues the same run
    d["run"]["target_error"]["max_steps"] = 800
    assert main(["run", str(_write(tmp_path, d)), "--out", str(out), "--resume", "--quiet"]) == 3
    assert json.loads((out / "run.json").read_text())["step"] == 800


@pytest.mark.parametrize("te, needle", [
    ({"observable": "nope", "relative": 0.1, "max_steps": 1000}, "run.target_error.observable"),
    ({"observable": "P", "max_steps": 1000}, "exactly one of relative"),
    ({"observable": "P", "relative": 0.1, "max_steps": 10}, "run.target_error.max_steps"),
    ({"observable": "eta", "relative": 0.1, "max_steps": 1000}, "needs observables.shear_stress"),
    ({"observable": "swim_speed", "relative": 0.1, "max_steps": 1000}, "needs rods"),
])
def test_bad_targets_name_the_field(te, needle):
    d = json.loads(json.dumps(SCENE))
    d["run"]["target_error"] = te
    from engine.core.errors import InputError
    with pytest.raises(InputError, match=needle.replace(".", r"\.")):
        Scene.from_dict(d)
