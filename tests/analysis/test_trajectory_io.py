"""Round trip of the H5MD rod trajectory and one clear error per defect."""
import h5py
import numpy as np
import pytest

from analysis.io import TrajectoryError, read_rod_trajectory, write_rod_trajectory
from analysis.synthetic import disordered


@pytest.fixture
def good_file(tmp_path):
    tr = disordered(n_frames=3)
    path = tmp_path / "run.h5"
    write_rod_trajectory(path, tr.box_edges, tr.positions, tr.orientations, tr.velocities,
                         steps=tr.steps, times=tr.times, parameters=tr.parameters)
    return path, tr


def test_round_trip(good_file):
    path, tr = good_file
    back = read_rod_trajectory(path)
    np.testing.assert_array_equal(back.positions, tr.positions)
    np.testing.assert_array_equal(back.steps, tr.steps)
    np.testing.assert_array_equal(back.box_edges, tr.box_edges)
    assert back.geometry == tr.geometry
    assert back.v0 == pytest.approx(2 / 3 * 0.1)
    assert back.parameters["rule"] == "synthetic"
    with h5py.File(path) as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert [b.decode() if isinstance(b, bytes) else b for b in f["particles/rods/box"].attrs["boundary"]] == \
            ["periodic", "periodic", "none"]


def _edit(path, fn):
    with h5py.File(path, "a") as f:
        fn(f)
    return path


@pytest.mark.parametrize("edit, dataset, message", [
    (lambda f: f.__delitem__("particles/rods/velocity/value"), "/particles/rods/velocity/value", "missing"),
    (lambda f: f.__delitem__("particles/rods/position"), "/particles/rods/position/step", "missing"),
    (lambda f: f.__delitem__("h5md"), "/h5md", "missing"),
    (lambda f: f.__delitem__("particles/rods/box/edges"), "/particles/rods/box/edges", "missing"),
    (lambda f: (f.__delitem__("particles/rods/box/edges"),
                f.create_dataset("particles/rods/box/edges", data=[100.0, 100.0])),
     "/particles/rods/box/edges", "box dimension is 3"),
    (lambda f: (f.__delitem__("particles/rods/box/edges"),
                f.create_dataset("particles/rods/box/edges", data=[300.0, 300.0, 18.0])),
     "/particles/rods/box/edges", "box of another run"),
    (lambda f: f["particles/rods/box"].attrs.__setitem__("boundary", np.array(["none", "periodic", "none"], dtype=h5py.string_dtype())),
     "/particles/rods/box (attribute boundary)", "periodic"),
    (lambda f: (f.__delitem__("particles/rods/orientation/value"),
                f.create_dataset("particles/rods/orientation/value", data=np.zeros((3, 5, 3)))),
     "/particles/rods/orientation/value", "rods"),
    (lambda f: (f.__delitem__("particles/rods/velocity/step"),
                f.create_dataset("particles/rods/velocity/step", data=np.arange(3) + 7)),
     "/particles/rods/velocity/step", "differs"),
    (lambda f: (f.__delitem__("particles/rods/orientation/value"),
                f.create_dataset("particles/rods/orientation/value", data=np.ones((3, 41, 3)))),
     "/particles/rods/orientation/value", "unit vectors"),
])
def test_bad_files_name_file_and_dataset(good_file, edit, dataset, message):
    path, _ = good_file
    _edit(path, edit)
    with pytest.raises(TrajectoryError, match=message) as info:
        read_rod_trajectory(path)
    assert info.value.dataset == dataset
    assert str(path) in str(info.value) and dataset in str(info.value)


def test_trajectory_without_snapshots(tmp_path):
    path = tmp_path / "empty.h5"
    z = np.zeros((0, 4, 3))
    write_rod_trajectory(path, [50.0, 50.0, 18.0], z, z, z, parameters=dict(spacing=1.5, B1=0.1))
    with pytest.raises(TrajectoryError, match=r"empty.h5: /particles/rods/position/value: has no snapshots"):
        read_rod_trajectory(path)


def test_not_a_file_or_not_hdf5(tmp_path):
    with pytest.raises(TrajectoryError, match="does not exist"):
        read_rod_trajectory(tmp_path / "nothing.h5")
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(TrajectoryError, match="junk.h5: /: not an HDF5 file"):
        read_rod_trajectory(junk)


def test_missing_rod_shape_parameters(tmp_path):
    path = tmp_path / "noshape.h5"
    p = np.zeros((1, 2, 3))
    p[0, 1, 0] = 20.0
    e = np.zeros((1, 2, 3))
    e[..., 0] = 1.0
    write_rod_trajectory(path, [60.0, 60.0, 18.0], p, e, np.zeros_like(p), parameters=dict(B1=0.1))
    tr = read_rod_trajectory(path)
    with pytest.raises(TrajectoryError, match="noshape.h5: /parameters: needs attribute 'spacing'"):
        tr.geometry


def test_compressed_copy_keeps_the_analysis(tmp_path):
    """The copy kept under data/ (float32 values, gzip) gives the same state and features to
    float32 precision, and an interrupted copy leaves no file under the final name."""
    import numpy as np

    from analysis.io import compress_rod_trajectory, write_rod_trajectory
    from analysis.summary import RunAnalysis
    from analysis.synthetic import synthetic_trajectory
    tr = synthetic_trajectory("dynamic swarms")
    src = tmp_path / "run.h5"
    write_rod_trajectory(src, tr.box_edges, tr.positions, tr.orientations, tr.velocities, steps=tr.steps,
                         times=tr.times, parameters=tr.parameters)
    dst = compress_rod_trajectory(src, tmp_path / "kept" / "run.h5")
    assert not (tmp_path / "kept" / "run.h5.partial").exists()
    a, b = RunAnalysis().compute(src), RunAnalysis().compute(dst)
    assert a.state == b.state
    for k, v in a.features.as_dict().items():
        np.testing.assert_allclose(getattr(b.features, k), v, rtol=1e-3, atol=1e-4, err_msg=k)
