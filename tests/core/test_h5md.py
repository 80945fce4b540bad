"""trajectory.h5 follows H5MD 1.1: pyh5md opens it; author and creator groups, fixed-length
strings, units, the initial configuration; provenance in /parameters and run.json; the
analysis reader accepts a time-dependent (constant) box too."""
import json

import h5py
import numpy as np
import pytest
import yaml

from engine.cli import main

# one xdist worker runs this module (`make test` runs pytest -n 2): its module fixture is set up once
pytestmark = pytest.mark.xdist_group("test_h5md")

SCENE = {"box": {"cells": [24, 24, 6]}, "boundaries": {"walls": True}, "fluid": {"rule": "at", "n0": 3, "dt": 0.1},
         "rods": {"enabled": True, "count": 3, "radius": 1.5, "aspect_ratio": 2.5, "confinement": "constraint",
                  "trajectory_every": 5},
         "run": {"steps": 20, "seed": 2}}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("h5md")
    p = d / "s.yaml"
    p.write_text(yaml.safe_dump(SCENE))
    assert main(["run", str(p), "--out", str(d / "r"), "--quiet"]) == 0
    return d / "r"


def test_pyh5md_opens_the_trajectory(run_dir):
    pyh5md = pytest.importorskip("pyh5md")
    from analysis import read_rod_trajectory
    tr = read_rod_trajectory(run_dir / "trajectory.h5")
    with pyh5md.File(str(run_dir / "trajectory.h5"), "r") as f:
        rods = f.particles_group("rods")
        assert f["h5md/creator"].attrs["name"] == b"squirmer-mpcd"
        # every time-dependent element, with its steps and times, equals what h5py and the analysis read
        read = {}
        for name in ("position", "orientation", "velocity", "angular_velocity"):
            el = pyh5md.element(rods, name)
            assert el.value.shape == (4, 3, 3), name
            assert list(el.step[:]) == [5, 10, 15, 20], name
            np.testing.assert_allclose(el.time[:], 0.1 * np.array([5, 10, 15, 20]), err_msg=name)
            read[name] = el.value[:]
        np.testing.assert_array_equal(read["position"], tr.positions)
        np.testing.assert_array_equal(read["orientation"], tr.orientations)
        np.testing.assert_allclose(np.linalg.norm(read["orientation"], axis=-1), 1.0, rtol=1e-6)
        np.testing.assert_array_equal(read["velocity"], tr.velocities)
        edges = rods["box"]["edges"]
        np.testing.assert_allclose(np.asarray(edges[()]).ravel()[:3], [24.0, 24.0, 6.0])


def test_h5md_layout_units_and_initial_configuration(run_dir):
    with h5py.File(run_dir / "trajectory.h5") as f:
        h = f["h5md"]
        assert list(h.attrs["version"]) == [1, 1] and "name" in h["author"].attrs
        assert set(h["creator"].attrs) == {"name", "version"}
        box = f["particles/rods/box"]
        assert box.attrs["boundary"].dtype.kind == "S" and list(box.attrs["boundary"]) == [b"periodic", b"periodic", b"none"]
        assert f["particles/rods/position/value"].attrs["unit"] == b"a0"
        assert f["particles/rods/velocity/value"].attrs["unit"] == b"a0 t0-1"
        assert f["particles/rods/position/time"].attrs["unit"] == b"t0"
        init = f["particles/rods_initial"]
        assert init["position"].shape == (3, 3) and "box" in init
        assert np.allclose(init["position"][:, 2], 3.0)          # the midplane
        p = f["parameters"].attrs
        assert len(p["provenance.scene_hash"]) == 16 and p["provenance.seed"] == 2
        assert p["provenance.commit"] and p["provenance.torch"]
        scene_hash = p["provenance.scene_hash"]
    meta = json.loads((run_dir / "run.json").read_text())
    assert meta["provenance"]["scene_hash"] == scene_hash


def test_reader_accepts_a_time_dependent_box(run_dir, tmp_path):
    import shutil

    from analysis import read_rod_trajectory
    from analysis.io import TrajectoryError
    path = tmp_path / "t.h5"
    shutil.copy(run_dir / "trajectory.h5", path)
    with h5py.File(path, "a") as f:
        edges = f["particles/rods/box/edges"][()]
        del f["particles/rods/box/edges"]
        g = f.create_group("particles/rods/box/edges")
        g["value"] = np.tile(edges, (4, 1))
        g["step"] = f["particles/rods/position/step"]          # hard link, as H5MD suggests
        g["time"] = f["particles/rods/position/time"]
    tr = read_rod_trajectory(path, check_area_fraction=False)
    assert np.allclose(tr.box_edges, edges)
    with h5py.File(path, "a") as f:
        f["particles/rods/box/edges/value"][2, 0] += 1.0
    with pytest.raises(TrajectoryError, match="change"):
        read_rod_trajectory(path, check_area_fraction=False)
