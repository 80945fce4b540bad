"""H5MD 1.1 conventions shared by the engine's writer and the analysis' test writer
(https://www.nongnu.org/h5md/h5md.html): the /h5md group with its author and creator groups,
fixed-length strings, boxes with dimension and boundary, and `unit` attributes (H5MD units
module) in the project's units a0, m0, kBT, t0 = a0 sqrt(m0/kBT)."""
from __future__ import annotations

import getpass

import numpy as np

#: units of the rod fields (H5MD `unit` attribute of their value datasets)
UNITS = {"position": "a0", "orientation": "", "velocity": "a0 t0-1", "angular_velocity": "t0-1",
         "time": "t0", "edges": "a0"}


def fixed(text) -> np.bytes_:
    """A fixed-length (not variable-length) ASCII string, as H5MD asks for attributes."""
    return np.bytes_(str(text).encode("ascii", "replace"))


def fixed_array(items) -> np.ndarray:
    width = max(1, max(len(str(s)) for s in items))
    return np.array([str(s).encode("ascii", "replace") for s in items], dtype=f"S{width}")


def write_header(f, creator: str, version: str, author: str | None = None):
    """/h5md: version [1, 1], author (name) and creator (name, version) groups."""
    g = f.require_group("h5md")
    g.attrs["version"] = np.array([1, 1], dtype=np.int32)
    a = g.require_group("author")
    try:
        name = author or getpass.getuser()
    except Exception:            # no user name on some batch nodes
        name = "unknown"
    a.attrs["name"] = fixed(name)
    c = g.require_group("creator")
    c.attrs["name"] = fixed(creator)
    c.attrs["version"] = fixed(version)
    return g


def write_box(particles_group, edges, boundary):
    """A time-independent box: attributes dimension and boundary (fixed-length strings), and
    the edges dataset with its unit."""
    box = particles_group.require_group("box")
    box.attrs["dimension"] = np.int32(len(edges))
    box.attrs["boundary"] = fixed_array(boundary)
    if "edges" not in box:
        ds = box.create_dataset("edges", data=np.asarray(edges, dtype=np.float64))
        ds.attrs["unit"] = fixed(UNITS["edges"])
    return box


def set_units(group, field):
    """`unit` attributes of a time-dependent element (value and time)."""
    if UNITS.get(field):
        group["value"].attrs["unit"] = fixed(UNITS[field])
    if "time" in group:
        group["time"].attrs["unit"] = fixed(UNITS["time"])
