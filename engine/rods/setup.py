"""The rods of a run: built once from its scene (`attach_rods`), checked by the run's health check
(`check_rods`).

`attach_rods(sim)` gives the simulation its rods: the shape (engine.rods.geometry.RodShape), the
placement (engine.rods.placement), the rigid-body state (engine.rods.rigid_body.RodState), the
MD (engine.rods.md.FusedRodMD with the pair forces and the one-body forces of engine.rods.forces;
one free rod: RigidRodIntegrator), and the state the rod operations share
(engine.rods.coupling_state.RodCoupling). It refuses MD substeps that cannot resolve a WCA
contact (theory.md_substeps_needed) and warns about fast swimmers (Mach and Reynolds numbers).
"""
from __future__ import annotations

import dataclasses
import math
import warnings

import torch

from engine import theory
from engine.core.errors import InputError, SimulationError
from engine.fluid import rules
from engine.rods import forces as rod_forces


def attach_rods(sim) -> None:
    """Set sim.rod_shape, rod_box, rod_periodic, rods, md_substeps, rod_integrator, rod_coupling
    and swimmer_numbers from sim.scene (placement draws from sim.gen)."""
    from engine.rods.coupling_state import RodCoupling
    from engine.rods.placement import place_rods
    from engine.rods.rigid_body import MidplaneConstraint, RigidRodIntegrator, RodState
    rs, f = sim.scene.rods, sim.scene.fluid
    sim.rod_shape = shape = rs.shape()
    box = [float(c) for c in sim.cells]
    sim.rod_box = box
    sim.rod_periodic = (True, True, not sim.walls)
    dev, dt_ = sim.device, sim.dtype
    if rs.count == 1:
        pos = torch.tensor([list(rs.position) if rs.position else [0.5 * b for b in box]], dtype=dt_, device=dev)
        ax = torch.tensor([list(rs.axis)], dtype=dt_, device=dev)
    else:
        pl = place_rods(shape, box, phi=rs.phi if not rs.count else None, n_rods=rs.count or None,
                        generator=sim.gen, dtype=dt_, device=dev, method=rs.placement)
        pos, ax = pl.position, pl.axis
    sim.rods = RodState.from_shape(shape, f.n0 * f.mass, pos, ax)
    sim.md_substeps = substeps = rs.md_substeps(f)
    interacting = pos.shape[0] > 1 or sim.walls
    if interacting:
        k_min = theory.md_substeps_needed(rs.epsilon, shape.radius, sim.rods.mass, f.dt)
        if substeps < k_min:
            raise InputError("rods.substeps", f"at least {k_min} for rods.epsilon = {rs.epsilon:g} kBT, "
                             f"rod mass {sim.rods.mass:.4g} and dt = {f.dt:g} (WCA contacts need "
                             f"omega dt/K <= 0.5), or a softer epsilon", substeps)
        k_acc = theory.md_substeps_needed(rs.epsilon, shape.radius, sim.rods.mass, f.dt, theory.MD_PHASE_ACCURATE)
        if substeps < k_acc:
            warnings.warn(f"rods.substeps = {substeps} resolves WCA contacts only coarsely at rods.epsilon = "
                          f"{rs.epsilon:g} kBT: {k_acc} keep the energy error of a contact below 1 % "
                          f"(stability suite)", stacklevel=3)
    constraint = MidplaneConstraint() if rs.confinement == "constraint" else None
    one_body = rod_forces.for_scene(sim.scene)
    if interacting:
        # all K substeps as one fixed-shape function (engine.rods.md), compiled with the run,
        # or alone in shorter runs (run.compile auto: scene.COMPILE_MD_AUTO_STEPS)
        from engine.rods.md import FusedRodMD, native_for
        sim.rod_integrator = FusedRodMD(shape, rs.epsilon, box, f.dt, substeps, walls=sim.walls,
                                        constraint=constraint, forces=one_body, compiled=sim.md_compiled,
                                        native_ok=native_for(sim.scene))
    else:                       # one free rod: no steric forces
        sim.rod_integrator = RigidRodIntegrator(f.dt, substeps, forces=one_body, constraint=constraint)
    bf = sim.scene.boundaries.body_force
    accel_bound = 0.0 if bf.kind == "none" else float(max(abs(float(g)) for g in bf.g)) * math.sqrt(3.0)
    sim.rod_coupling = RodCoupling(sim.rods, shape, box, sim.rod_periodic, f.kT, f.mass, f.dt,
                                   accel_bound=accel_bound, kernels=sim.ws.k)
    # Mach and Reynolds numbers of the swimmers (at the estimate eq. 15); warn beyond limits
    eta = rules.viscosity(dataclasses.asdict(f))["total"]
    v = theory.rod_swim_speed_estimate(shape) if shape.B1 else 0.0
    sim.swimmer_numbers = theory.swimmer_numbers(shape.radius, shape.length, v, f.n0, eta, f.kT, f.mass)
    sim.swimmer_numbers["eta"] = eta
    if sim.swimmer_numbers["mach"] > theory.MACH_LIMIT or sim.swimmer_numbers["reynolds"] > theory.REYNOLDS_LIMIT:
        warnings.warn(f"fast swimmers: Ma = {sim.swimmer_numbers['mach']:.3g} (limit {theory.MACH_LIMIT}), "
                      f"Re = {sim.swimmer_numbers['reynolds']:.3g} (limit {theory.REYNOLDS_LIMIT}); "
                      f"compressibility or inertia affect the flow (lower rods.B1)", stacklevel=3)


def check_rods(sim) -> None:
    """Rods overlapping deeper than 20 % of the contact distance 2R, NaN rod states, or fluid
    particles left inside a rod stop the run (SimulationError naming the likely cause)."""
    from engine.rods.coupling import inside_rods
    from engine.rods.steric import rod_wca
    st, sh = sim.rods, sim.rod_shape
    if not bool(torch.isfinite(st.position).all() and torch.isfinite(st.momentum).all()):
        raise SimulationError(f"step {sim.step_count}: rod positions or momenta are NaN/Inf "
                              f"(likely cause: WCA epsilon too stiff for the MD substeps, or dt too large)")
    if st.position.shape[0] > 1:
        res = rod_wca(st.position, st.axis, sh, sim.scene.rods.epsilon, sim.rod_box, walls=sim.walls)
        dmin = float(res.min_pair_distance)
        if dmin < 0.8 * 2 * sh.radius:
            raise SimulationError(
                f"step {sim.step_count}: rods overlap, minimum sphere distance {dmin:.3g} < 0.8 x 2R "
                f"(likely cause: too few MD substeps (rods.substeps = {sim.md_substeps}) for "
                f"rods.epsilon = {sim.scene.rods.epsilon:g}, or a start configuration that overlaps)")
    occ = sim.rod_occupancy()
    near = occ.near(sim.x_fluid)
    ins = inside_rods(sim.x_fluid[:, near].T, st.position, st.axis, sh, sim.rod_box, sim.rod_periodic, occ)
    n_in = int((ins >= 0).sum())
    if n_in:
        raise SimulationError(f"step {sim.step_count}: {n_in} fluid particles inside rods "
                              f"(likely cause: rods moved more than 0.4 a0 in one step -- rod speed or "
                              f"dt too large)")
