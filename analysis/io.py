"""Reading and writing squirmer-rod trajectories in the H5MD layout of design.md.

Layout (what the engine writes and this module reads)::

    /h5md                                   attrs version = [1, 1]
    /particles/rods/box                     attrs dimension = 3,
                                            boundary = ["periodic", "periodic", "none"]
    /particles/rods/box/edges               [Lx, Ly, Lz]
    /particles/rods/<obs>/{step,time,value} obs in position, orientation, velocity,
                                            angular_velocity; step (T,) int64,
                                            time (T,) float64, value (T, N_rods, 3)
    /parameters                             attrs n_spheres, radius, spacing,
                                            aspect_ratio, chi, phi, B1, v0, dz, n0, dt, rule

Every defect of a file is reported as one :class:`TrajectoryError` naming the file and the
dataset, e.g. ``run.h5: /particles/rods/velocity/value: missing``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .geometry import RodGeometry, midplane_box

ROD_GROUP = "/particles/rods"
OBSERVABLES = ("position", "orientation", "velocity", "angular_velocity")
#: observables an analysis cannot do without; angular_velocity is read when present
REQUIRED_OBSERVABLES = ("position", "orientation", "velocity")
#: relative tolerance between /parameters phi and N A_rod / (Lx Ly) of the box
AREA_FRACTION_TOLERANCE = 0.1


class TrajectoryError(ValueError):
    """A trajectory file that cannot be analysed; the message names file and dataset."""

    def __init__(self, path, dataset, problem):
        self.path, self.dataset, self.problem = str(path), dataset, problem
        super().__init__(f"{path}: {dataset}: {problem}")


def write_rod_trajectory(path, box_edges, positions, orientations, velocities,
                         angular_velocities=None, steps=None, times=None, parameters=None):
    """Write a rod trajectory in the H5MD layout above (used by tests; the engine may reuse it).

    Args:
        path: file to create (overwritten).
        box_edges: [Lx, Ly, Lz].
        positions, orientations, velocities, angular_velocities: (T, N, 3) arrays;
            angular_velocities defaults to zeros.
        steps: (T,) int; defaults to 0..T-1.
        times: (T,) float; defaults to ``steps * parameters['dt']`` (dt defaults to 1).
        parameters: dict stored as attributes of /parameters.
    """
    positions = np.asarray(positions, dtype=np.float64)
    n_frames = positions.shape[0]
    parameters = dict(parameters or {})
    steps = np.arange(n_frames, dtype=np.int64) if steps is None else np.asarray(steps, dtype=np.int64)
    if times is None:
        times = steps * float(parameters.get("dt", 1.0))
    if angular_velocities is None:
        angular_velocities = np.zeros_like(positions)
    data = dict(position=positions, orientation=orientations, velocity=velocities,
                angular_velocity=angular_velocities)
    from engine.core import h5md
    with h5py.File(path, "w") as f:
        h5md.write_header(f, "squirmer-mpcd analysis", "test writer")
        h5md.write_box(f.require_group(ROD_GROUP), box_edges, ["periodic", "periodic", "none"])
        for name, value in data.items():
            g = f.create_group(f"{ROD_GROUP}/{name}")
            g.create_dataset("step", data=steps)
            g.create_dataset("time", data=np.asarray(times, dtype=np.float64))
            g.create_dataset("value", data=np.asarray(value, dtype=np.float64))
            h5md.set_units(g, name)
        p = f.create_group("parameters")
        for key, value in parameters.items():
            p.attrs[key] = value


@dataclass
class RodTrajectory:
    """A rod trajectory in memory.

    Attributes:
        path: the file it came from (or ``"<memory>"``).
        box_edges: [Lx, Ly, Lz].
        steps, times: (T,).
        positions, orientations, velocities, angular_velocities: (T, N, 3).
        parameters: the /parameters attributes as a plain dict.
    """

    path: str
    box_edges: np.ndarray
    steps: np.ndarray
    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    parameters: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_rods(self) -> int:
        return self.positions.shape[1]

    @property
    def box(self):
        """The periodic 2D midplane box Lx x Ly (freud)."""
        return midplane_box(self.box_edges[:2])

    def parameter(self, name, default=None):
        """A /parameters attribute by its name, or by a unique dotted name ending in it
        (the engine flattens its scene, e.g. ``rods.spacing``)."""
        p = self.parameters
        if name in p:
            return p[name]
        hits = [k for k in p if k.endswith("." + name)]
        if len(hits) > 1:
            raise TrajectoryError(self.path, "/parameters", f"attribute {name!r} is ambiguous: {sorted(hits)}")
        return p[hits[0]] if hits else default

    @property
    def geometry(self) -> RodGeometry:
        """Rod shape from /parameters (n_spheres 10, radius 3 by default; spacing or α)."""
        n = int(self.parameter("n_spheres", 10))
        r = float(self.parameter("radius", 3.0))
        spacing, alpha = self.parameter("spacing"), self.parameter("aspect_ratio")
        try:
            if spacing is not None:
                return RodGeometry(n_spheres=n, radius=r, spacing=float(spacing))
            if alpha is not None:
                return RodGeometry.from_aspect_ratio(float(alpha), n_spheres=n, radius=r)
        except ValueError as exc:
            raise TrajectoryError(self.path, "/parameters", str(exc)) from None
        raise TrajectoryError(self.path, "/parameters", "needs attribute 'spacing' or 'aspect_ratio'")

    @property
    def v0(self) -> float:
        """Squirmer speed v0 = 2/3 B1 (physics.md section 2); /parameters v0 wins if present."""
        v0, b1 = self.parameter("v0"), self.parameter("B1")
        if v0 is not None:
            return float(v0)
        if b1 is not None:
            return 2.0 / 3.0 * float(b1)
        raise TrajectoryError(self.path, "/parameters", "needs attribute 'v0' or 'B1'")

    def frames(self, start=0, stop=None):
        """Indices of the snapshots to analyse."""
        return range(self.n_frames)[start:stop]


def _dataset(f, path, name, ndim):
    if name not in f:
        raise TrajectoryError(path, name, "missing")
    obj = f[name]
    if not isinstance(obj, h5py.Dataset):
        raise TrajectoryError(path, name, "is a group, expected a dataset")
    data = obj[()]
    if np.ndim(data) != ndim:
        raise TrajectoryError(path, name, f"has {np.ndim(data)} dimensions, expected {ndim}")
    return np.asarray(data)


def read_rod_trajectory(path, check_area_fraction=True) -> RodTrajectory:
    """Read and validate a trajectory file; any defect raises :class:`TrajectoryError`.

    Checks: /h5md present; box edges [Lx, Ly, Lz] positive and matching the box
    ``dimension`` attribute; x, y periodic; every observable has step/time/value with
    T >= 1 snapshots, value (T, N, 3), the same T, steps and N as the positions; finite
    values; unit orientations; the /parameters area fraction (when given) matching
    N A_rod / (Lx Ly) within :data:`AREA_FRACTION_TOLERANCE` (a box of another run).
    """
    path = Path(path)
    if not path.exists():
        raise TrajectoryError(path, "/", "file does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise TrajectoryError(path, "/", f"not an HDF5 file ({exc})") from None
    with f:
        if "h5md" not in f:
            raise TrajectoryError(path, "/h5md", "missing (not an H5MD file)")
        box_name = f"{ROD_GROUP}/box"
        if box_name not in f:
            raise TrajectoryError(path, box_name, "missing")
        if isinstance(f.get(f"{box_name}/edges"), h5py.Group):      # time-dependent box (H5MD allows it)
            series = _dataset(f, path, f"{box_name}/edges/value", 2).astype(np.float64)
            if series.shape[0] == 0 or not np.allclose(series, series[:1]):
                raise TrajectoryError(path, f"{box_name}/edges/value",
                                      "a time-dependent box whose edges change (the analysis needs a fixed box)")
            edges = series[0]
        else:
            edges = _dataset(f, path, f"{box_name}/edges", 1).astype(np.float64)
        dim = int(f[box_name].attrs.get("dimension", edges.size))
        if edges.size != dim or dim != 3:
            raise TrajectoryError(path, f"{box_name}/edges",
                                  f"has {edges.size} edges but box dimension is {dim}; expected 3")
        if not np.all(np.isfinite(edges)) or np.any(edges[:2] <= 0):
            raise TrajectoryError(path, f"{box_name}/edges", f"edges must be finite and Lx, Ly > 0, got {edges}")
        boundary = f[box_name].attrs.get("boundary")
        if boundary is not None:
            b = [x.decode() if isinstance(x, bytes) else str(x) for x in np.ravel(boundary)]
            if len(b) < 2 or b[0] != "periodic" or b[1] != "periodic":
                raise TrajectoryError(path, f"{box_name} (attribute boundary)",
                                      f"x and y must be periodic, got {b}")
        data, ref_steps, ref_n = {}, None, None
        for obs in OBSERVABLES:
            group = f"{ROD_GROUP}/{obs}"
            if obs not in REQUIRED_OBSERVABLES and group not in f:
                continue
            steps = _dataset(f, path, f"{group}/step", 1)
            times = _dataset(f, path, f"{group}/time", 1)
            value = _dataset(f, path, f"{group}/value", 3)
            if value.shape[0] == 0 or steps.size == 0:
                raise TrajectoryError(path, f"{group}/value", "has no snapshots (T = 0)")
            if value.shape[2] != 3:
                raise TrajectoryError(path, f"{group}/value", f"shape {value.shape}, expected (T, N, 3)")
            if steps.size != value.shape[0] or times.size != value.shape[0]:
                raise TrajectoryError(path, f"{group}/step",
                                      f"{steps.size} steps and {times.size} times for {value.shape[0]} snapshots")
            if ref_steps is None:
                ref_steps, ref_times, ref_n = steps, times, value.shape[1]
            elif value.shape[1] != ref_n:
                raise TrajectoryError(path, f"{group}/value", f"has {value.shape[1]} rods, positions have {ref_n}")
            elif steps.size != ref_steps.size or np.any(steps != ref_steps):
                raise TrajectoryError(path, f"{group}/step", "differs from /particles/rods/position/step")
            if not np.all(np.isfinite(value)):
                raise TrajectoryError(path, f"{group}/value", "contains NaN or inf")
            data[obs] = value.astype(np.float64)
        if ref_n == 0:
            raise TrajectoryError(path, f"{ROD_GROUP}/position/value", "has no rods (N = 0)")
        if np.any(np.diff(ref_steps) <= 0):
            raise TrajectoryError(path, f"{ROD_GROUP}/position/step", "steps must increase")
        norms = np.linalg.norm(data["orientation"], axis=2)
        if np.any(np.abs(norms - 1) > 1e-3):
            raise TrajectoryError(path, f"{ROD_GROUP}/orientation/value",
                                  f"orientations must be unit vectors (|e| from {norms.min():.3g} to {norms.max():.3g})")
        parameters = {}
        if "parameters" in f:
            for key, value in f["parameters"].attrs.items():
                if isinstance(value, bytes):
                    value = value.decode()
                elif isinstance(value, np.ndarray) and value.size == 1:
                    value = value.item()
                elif isinstance(value, np.generic):
                    value = value.item()
                parameters[key] = value
    traj = RodTrajectory(path=str(path), box_edges=edges, steps=ref_steps.astype(np.int64),
                         times=ref_times.astype(np.float64), positions=data["position"],
                         orientations=data["orientation"], velocities=data["velocity"],
                         angular_velocities=data.get("angular_velocity", np.zeros_like(data["position"])),
                         parameters=parameters)
    if check_area_fraction and traj.parameter("phi") is not None:
        geometry = traj.geometry
        phi_box = traj.n_rods * geometry.area / (edges[0] * edges[1])
        phi = float(traj.parameter("phi"))
        if abs(phi_box - phi) > AREA_FRACTION_TOLERANCE * phi:
            raise TrajectoryError(path, f"{box_name}/edges",
                                  f"box {edges[0]:g} x {edges[1]:g} with {traj.n_rods} rods gives area fraction "
                                  f"{phi_box:.3f}, but /parameters phi = {phi:g} (box of another run?)")
    return traj


def compress_rod_trajectory(src, dst, value_dtype=np.float32):
    """A compressed copy of a rod trajectory for keeping beside the docs that use it: every
    dataset and attribute of ``src``, the per-snapshot ``value`` arrays stored as ``value_dtype``
    (float32 keeps positions of a 10³ a0 box to 10⁻⁴ a0), all gzip-9 with byte shuffling; written
    to a temporary name and renamed, so that an interrupted copy never looks complete.
    Returns the path of the copy."""
    import os

    import h5py
    dst = os.fspath(dst)
    os.makedirs(os.path.dirname(os.path.abspath(dst)), exist_ok=True)
    tmp = dst + ".partial"
    with h5py.File(src, "r") as fin, h5py.File(tmp, "w") as fout:
        def copy_attrs(a, b):
            for k, v in a.attrs.items():
                b.attrs[k] = v

        def visit(name, obj):
            if isinstance(obj, h5py.Group):
                copy_attrs(obj, fout.require_group(name))
                return
            data = obj[()]
            if name.endswith("/value") and np.issubdtype(data.dtype, np.floating):
                data = data.astype(value_dtype)
            if np.ndim(data) == 0:
                ds = fout.create_dataset(name, data=data)
            else:
                ds = fout.create_dataset(name, data=data, compression="gzip", compression_opts=9, shuffle=True)
            copy_attrs(obj, ds)
        copy_attrs(fin, fout)
        fin.visititems(visit)
    os.replace(tmp, dst)
    return dst
