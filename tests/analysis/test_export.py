"""analysis.export: the rods for MDAnalysis (H5MD, read back by MDAnalysis' H5MDReader and pyh5md)
and for OVITO (GSD, read back by the gsd package): the same positions as h5py reads, one frame
per snapshot, the MPCD units recorded in /parameters/units."""
import h5py
import numpy as np
import pytest

from analysis.export import _quaternions, export
from analysis.io import read_rod_trajectory, write_rod_trajectory
from analysis.synthetic import single_swarm


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A moving swarm, written as the engine lays out a run (a fixed box, MPCD units)."""
    path = tmp_path_factory.mktemp("export") / "rods.h5"
    tr = single_swarm(seed=2)
    write_rod_trajectory(path, tr.box_edges, tr.positions, tr.orientations, tr.velocities,
                         steps=tr.steps, times=tr.times, parameters=tr.parameters)
    return path


def test_mdanalysis_and_pyh5md_read_the_h5md_export(source, tmp_path):
    mda = pytest.importorskip("MDAnalysis")
    pyh5md = pytest.importorskip("pyh5md")
    out = export(source, tmp_path / "rods.h5md")
    tr = read_rod_trajectory(source, check_area_fraction=False)
    u = mda.Universe.empty(tr.n_rods, trajectory=False)
    u.load_new(out, format="H5MD", convert_units=False)
    assert len(u.trajectory) == tr.n_frames
    for t in (0, tr.n_frames - 1):
        u.trajectory[t]
        assert np.allclose(u.atoms.positions, tr.positions[t], atol=1e-4)
        assert np.allclose(u.trajectory.ts.dimensions[:3], tr.box_edges)
        assert u.trajectory.ts.time == pytest.approx(tr.times[t])
    with pyh5md.File(str(out), "r") as f:
        el = pyh5md.element(f["particles/rods"], "orientation")
        assert np.allclose(el.value[()], tr.orientations)
    with h5py.File(out, "r") as f:
        assert f["parameters/units"].attrs["length"] == b"a0" and "observables" not in f
        assert float(f["parameters"].attrs["radius"]) == tr.geometry.radius
    # the export reads back through the project's own reader too (a time-dependent box)
    again = read_rod_trajectory(out, check_area_fraction=False)
    assert np.allclose(again.positions, tr.positions) and np.allclose(again.box_edges, tr.box_edges)


def test_gsd_export_draws_each_rod_as_its_spheres(source, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    out = export(source, tmp_path / "rods.gsd")
    tr = read_rod_trajectory(source, check_area_fraction=False)
    g = tr.geometry
    with gsd_hoomd.open(out) as frames:
        assert len(frames) == tr.n_frames
        f = frames[3]
        assert f.particles.N == tr.n_rods * g.n_spheres
        assert np.allclose(f.particles.diameter, 2 * g.radius)
        assert list(f.particles.body[: 2 * g.n_spheres]) == [0] * g.n_spheres + [1] * g.n_spheres
        L = tr.box_edges
        assert np.allclose(f.configuration.box[:3], L)
        # positions in the centred box, equal to the sphere centres modulo the box in x and y
        pos = f.particles.position.astype(np.float64)
        assert np.all(np.abs(pos[:, :2]) <= 0.5 * L[:2] + 1e-4)
        want = g.sphere_positions(tr.positions[3], tr.orientations[3]) - 0.5 * L
        d = pos - want
        d[:, :2] -= L[:2] * np.round(d[:, :2] / L[:2])
        assert np.abs(d).max() < 1e-3
        # the orientation quaternion turns x onto the rod axis
        q = f.particles.orientation[:: g.n_spheres].astype(np.float64)
        w, v = q[:, :1], q[:, 1:]
        x = np.array([1.0, 0.0, 0.0])
        rotated = x + 2 * w * np.cross(v, x) + 2 * np.cross(v, np.cross(v, x))
        assert np.allclose(rotated, tr.orientations[3], atol=1e-5)


def test_quaternion_of_the_reverse_axis_and_a_bad_suffix(source, tmp_path):
    q = _quaternions(np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    assert np.allclose(q[0], [0, 0, 0, 1]) and np.allclose(q[1], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    with pytest.raises(ValueError, match="--to: the suffix must be .gsd"):
        export(source, tmp_path / "rods.xyz")
