"""The rods' one-body forces: a registry of fields that act on each rod alone (confinement,
external fields), beside the pair forces (WCA, eq. (3.17) thesis L3290) and the walls' WCA term
that the MD evaluates itself (engine.rods.md, engine.rods.steric).

A force is a callable `f(positions, axes) -> (force, torque, energy)` on the rods' (R, 3) centres
and unit axes, returning (R, 3) forces and torques and the scalar energy in kBT. It must be
written in torch operations without data-dependent shapes, so that the fused MD can compile it
(engine.rods.md.FusedRodMD), and it is called at every MD substep.

A scene selects forces by name (`rods.forces: [name, ...]`); `rods.confinement: harmonic` adds
the built-in `midplane_harmonic` (paper IV, thesis L9485). A force is registered with
`register(name, build)`, where `build(scene)` returns the callable for a scene (its parameters
come from the scene). Adding a force (docs/layout.md): a module that defines it and registers
it; its tests; its docs.
"""
from __future__ import annotations

from engine.core.errors import InputError

_FORCES: dict = {}


def register(name: str, build) -> None:
    """Make the force `name` available to scenes; `build(scene)` returns its callable."""
    _FORCES[str(name)] = build


def unregister(name: str) -> None:
    _FORCES.pop(str(name), None)


def names() -> list:
    return sorted(_FORCES)


def check(name, field: str = "rods.forces") -> None:
    """An unknown force is an input error naming the field and the registered forces."""
    if name not in _FORCES:
        raise InputError(field, "names of registered rod forces: " + (", ".join(names()) or "none"), name)


def for_scene(scene) -> list:
    """The one-body forces of a scene, in order: the confinement's, then `rods.forces`."""
    rs = scene.rods
    wanted = (["midplane_harmonic"] if rs.confinement == "harmonic" else []) + list(rs.forces)
    out = []
    for name in wanted:
        check(name, "rods.forces" if name in rs.forces else "rods.confinement")
        out.append(_FORCES[name](scene))
    return out


def _midplane_harmonic(scene):
    from engine.rods.rigid_body import MidplaneHarmonic
    return MidplaneHarmonic(0.5 * float(scene.box.cells[2]))      # the slit's (or the box's) midplane


register("midplane_harmonic", _midplane_harmonic)
