"""Every column of a run's summary row has a meaning and a source in the column dictionary;
no plain parameter repeats a scene field."""
import numpy as np
import yaml

from analysis import RunAnalysis
from analysis.columns import describe, dictionary
from engine.cli import main


def test_every_summary_column_is_in_the_dictionary(tmp_path):
    scene = {"box": {"cells": [24, 24, 6]}, "boundaries": {"walls": True}, "fluid": {"rule": "at", "n0": 3},
             "rods": {"enabled": True, "count": 12, "radius": 1.5, "aspect_ratio": 2.5, "confinement": "constraint",
                      "trajectory_every": 2}, "run": {"steps": 24}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    row = RunAnalysis().compute(tmp_path / "r" / "trajectory.h5").summary_row()
    d = dictionary(row.columns)
    unknown = list(d[d.meaning == ""].column)
    assert not unknown, unknown
    for plain, dotted in (("B1", "rods.B1"), ("dt", "fluid.dt"), ("chi", "rods.chi"), ("n0", "fluid.n0")):
        assert dotted in row.columns and plain not in row.columns
    assert "provenance.scene_hash" in row.columns and "provenance.commit" in row.columns
    assert describe("swim_speed_err")[1] == "v0" and describe("feature_ek_peak")[1] == "k_c"
    assert np.isfinite(row["confidence"].iloc[0]) or row["state"].iloc[0] == "undecided"
