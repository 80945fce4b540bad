"""Rod trajectories for other programs: an H5MD file that MDAnalysis' ``H5MDReader`` opens, and a
GSD file (HOOMD-blue's format, through the ``gsd`` package) that OVITO opens.

    python -m analysis export RUN/trajectory.h5 --to rods.h5md     # MDAnalysis, pyh5md
    python -m analysis export RUN/trajectory.h5 --to rods.gsd      # OVITO, HOOMD-blue, freud

Why a copy rather than ``trajectory.h5`` itself: MDAnalysis' reader (2.x) takes every unit string
from its own list of physical units (ps, Angstrom, ...), and the project's units are the MPCD
units a0, t0, m0, kBT; it reads a box only as a time series (H5MD also allows a fixed box, which
the engine writes); and it reads every ``/observables`` entry at the rods' frame index, while
the fluid's observables are sampled on their own steps. The export therefore has:
- ``/particles/rods`` only: position, velocity, orientation, angular_velocity, all
  time-dependent (step, time, value), one frame per snapshot, and the box as a time series;
- no H5MD ``unit`` attributes; the MPCD units are recorded in ``/parameters/units`` (an attribute
  per quantity: length a0, time t0 = a0 sqrt(m0/kBT), ...), where a reader of the file finds them;
  MDAnalysis opens it with ``convert_units=False``;
- ``/parameters``: every attribute of the source (the scene, the rod shape, the provenance).

The GSD export draws each rod as its spheres: one particle per sphere (type ``sphere``, diameter
2R), ``body`` = the rod's index, the rod's orientation as a quaternion on each of its spheres, its
velocity on each sphere. Positions are shifted to the GSD box, which is centred on the origin,
and wrapped into it in x and y.
"""
from __future__ import annotations

import os

import numpy as np

from .io import read_rod_trajectory

#: the MPCD units of the rod fields, written to /parameters/units of an export (docs/physics.md)
MPCD_UNITS = {"length": "a0", "time": "t0 = a0 sqrt(m0/kBT)", "mass": "m0", "energy": "kBT",
              "position": "a0", "velocity": "a0 t0-1", "angular_velocity": "t0-1", "orientation": "1"}
FIELDS = ("position", "velocity", "orientation", "angular_velocity")


def _replace(tmp, dst):
    os.replace(tmp, dst)
    return dst


def export_h5md(src, dst):
    """A rods-only H5MD copy of ``src`` that MDAnalysis and pyh5md read (module docstring).
    Written to a temporary name and renamed: an interrupted export never looks complete."""
    import h5py

    from engine.core import h5md
    from engine.core.provenance import VERSION
    tr = read_rod_trajectory(src, check_area_fraction=False)
    dst = os.fspath(dst)
    tmp = dst + ".partial"
    with h5py.File(src, "r") as fin, h5py.File(tmp, "w") as f:
        h5md.write_header(f, "squirmer-mpcd export", VERSION)
        rods = f.create_group("particles/rods")
        T = tr.n_frames
        box = rods.create_group("box")
        box.attrs["dimension"] = np.int32(3)
        box.attrs["boundary"] = h5md.fixed_array(["periodic", "periodic", "none"])
        edges = box.create_group("edges")
        for name, data in (("step", tr.steps.astype(np.int64)), ("time", tr.times.astype(np.float64)),
                           ("value", np.repeat(tr.box_edges[None, :].astype(np.float64), T, axis=0))):
            edges.create_dataset(name, data=data)
        for name, data in zip(FIELDS, (tr.positions, tr.velocities, tr.orientations, tr.angular_velocities)):
            g = rods.create_group(name)
            g.create_dataset("step", data=tr.steps.astype(np.int64))
            g.create_dataset("time", data=tr.times.astype(np.float64))
            g.create_dataset("value", data=np.asarray(data, dtype=np.float64), compression="gzip", shuffle=True)
        p = f.create_group("parameters")
        for k, v in fin["parameters"].attrs.items():
            p.attrs[k] = v
        u = p.create_group("units")
        for k, v in MPCD_UNITS.items():
            u.attrs[k] = h5md.fixed(v)
    return _replace(tmp, dst)


def _quaternions(axes):
    """Unit quaternions (w, x, y, z) that turn the x axis onto each unit vector of ``axes`` (..., 3)."""
    a = np.asarray(axes, dtype=np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    x = np.array([1.0, 0.0, 0.0])
    w = 1.0 + a[..., 0]                               # 1 + x·a
    v = np.cross(np.broadcast_to(x, a.shape), a)      # x × a
    q = np.concatenate([w[..., None], v], axis=-1)
    anti = w < 1e-12                                  # a = -x: half a turn about z
    q[anti] = np.array([0.0, 0.0, 0.0, 1.0])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def export_gsd(src, dst):
    """A GSD copy of ``src``: each rod as its spheres (module docstring); one frame per snapshot."""
    import gsd.hoomd
    tr = read_rod_trajectory(src, check_area_fraction=False)
    g = tr.geometry
    L = tr.box_edges.astype(np.float64)
    n, k = tr.n_rods, g.n_spheres
    dst = os.fspath(dst)
    tmp = dst + ".partial"
    with gsd.hoomd.open(tmp, mode="w") as out:
        for t in range(tr.n_frames):
            spheres = g.sphere_positions(tr.positions[t], tr.orientations[t]).reshape(n * k, 3)
            pos = spheres - 0.5 * L
            pos[:, :2] -= L[:2] * np.round(pos[:, :2] / L[:2])          # periodic in x and y
            frame = gsd.hoomd.Frame()
            frame.configuration.step = int(tr.steps[t])
            frame.configuration.box = [L[0], L[1], L[2], 0.0, 0.0, 0.0]
            frame.particles.N = n * k
            frame.particles.types = ["sphere"]
            frame.particles.typeid = np.zeros(n * k, dtype=np.uint32)
            frame.particles.position = pos.astype(np.float32)
            frame.particles.diameter = np.full(n * k, 2.0 * g.radius, dtype=np.float32)
            frame.particles.body = np.repeat(np.arange(n, dtype=np.int32), k)
            frame.particles.orientation = np.repeat(_quaternions(tr.orientations[t]), k, axis=0).astype(np.float32)
            frame.particles.velocity = np.repeat(tr.velocities[t], k, axis=0).astype(np.float32)
            out.append(frame)
    return _replace(tmp, dst)


def export(src, dst):
    """Export by the suffix of ``dst``: .gsd (OVITO), .h5md or .h5 (MDAnalysis, pyh5md)."""
    suffix = os.path.splitext(os.fspath(dst))[1].lower()
    if suffix == ".gsd":
        return export_gsd(src, dst)
    if suffix in (".h5md", ".h5"):
        return export_h5md(src, dst)
    raise ValueError(f"--to: the suffix must be .gsd (OVITO) or .h5md (MDAnalysis), got {suffix or 'none'!r}")
