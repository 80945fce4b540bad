"""Rigid-body molecular dynamics of squirmer rods (symmetric tops), vectorised over rods.

State (all (R, 3) tensors on one device, any float dtype): centres r, unit axes ê, linear
momenta P, angular momenta L (space frame); mass M and principal moments I_perp (two equal
eigenvalues ⊥ ê) and I_par (about ê) from :class:`engine.rods.geometry.RodShape`.

Angular velocity of a symmetric top: ω = L_⊥/I_perp + L_∥/I_par with L_∥ = (L·ê)ê.

Integrator (physics.md sec. 3; eqs. (3.19)-(3.23), thesis L3340-L3460), one MD substep
δt = dt/K:
  1. P ← P + F δt/2,  L ← L + τ δt/2                             eq. (3.20), thesis L3410
  2. r ← r + P δt/M                                                eq. (3.21), thesis L3414
  3. ê ← R(L̂, δt|L|/I_perp) ê                                     eq. (3.22), thesis L3432
  4. F, τ ← callback(r, ê)
  5. P ← P + F δt/2,  L ← L + τ δt/2                             eq. (3.23), thesis L3452
This is the Dullweber-Leimkuhler-McLachlan splitting (J. Chem. Phys. 107, 5840 (1997),
ref. [219] of the thesis) in its symmetric-top form: the kinetic (free-rotor) flow is not
split further into rotations about the body axes but solved *exactly*; for a symmetric top
the free flow keeps the space-frame L constant and rotates the body about L̂ at the rate
|L|/I_perp plus a spin about ê at rate L_∥(1/I_par − 1/I_perp). The spin (the R_z factor
of eq. (3.22)) does not move ê and is omitted, as in the thesis (L3440). Kick-drift-kick
with the exact free flow is symplectic and time-reversible, and exact when F = τ = 0.

Midplane confinement (Hele-Shaw slit, physics.md sec. 3):
* ``MidplaneConstraint`` (paper II, thesis L8100): after each substep v_z = 0 and
  ω_x = ω_y = 0. For a rod with ê in the xy plane, ω ∥ ẑ ⊥ ê means L = I_perp ω_z ẑ, i.e.
  P_z = L_x = L_y = 0; the forces and torques are projected the same way (F_z = τ_x =
  τ_y = 0) and ê is re-projected into the plane to remove round-off.
* ``MidplaneHarmonic`` (paper 4, thesis L9485): V = ½ k_z (z − z0)² + ½ k_e (ê·ẑ)², added
  to the force callback; force −k_z (z − z0) ẑ, torque τ = −ê × ∂V/∂ê = −k_e e_z (ê × ẑ).
  The papers give no stiffness; the defaults below are this module's choice.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Optional

import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape

__all__ = ["RodState", "RigidRodIntegrator", "MidplaneConstraint", "MidplaneHarmonic",
           "rotate_about", "angular_velocity", "free_rod_exact"]


@dataclass
class RodState:
    """Rigid-rod state; ``force``/``torque``/``potential`` cache the last callback values."""
    position: torch.Tensor
    axis: torch.Tensor
    momentum: torch.Tensor
    angular_momentum: torch.Tensor
    mass: float
    I_perp: float
    I_par: float
    force: Optional[torch.Tensor] = None
    torque: Optional[torch.Tensor] = None
    potential: Optional[torch.Tensor] = None

    @classmethod
    def from_shape(cls, shape: RodShape, rho0, position, axis, momentum=None, angular_momentum=None):
        """State with M = ρ0 V and (I_perp, I_par) of ``shape``; momenta default to zero."""
        i_perp, i_par = shape.inertia(rho0)
        axis = axis / axis.norm(dim=-1, keepdim=True)
        z = torch.zeros_like(position)
        return cls(position, axis, z.clone() if momentum is None else momentum,
                   z.clone() if angular_momentum is None else angular_momentum,
                   shape.mass(rho0), i_perp, i_par)

    @property
    def velocity(self):
        return self.momentum / self.mass

    @property
    def angular_velocity(self):
        return angular_velocity(self.angular_momentum, self.axis, self.I_perp, self.I_par)

    def kinetic_energy(self):
        """Σ P²/2M + Σ ½ L·ω (translational + rotational)."""
        return ((self.momentum ** 2).sum() / (2 * self.mass)
                + 0.5 * (self.angular_momentum * self.angular_velocity).sum())

    def clone(self):
        c = lambda t: None if t is None else t.clone()
        return replace(self, position=c(self.position), axis=c(self.axis), momentum=c(self.momentum),
                       angular_momentum=c(self.angular_momentum), force=c(self.force),
                       torque=c(self.torque), potential=c(self.potential))


def angular_velocity(L, e, I_perp, I_par):
    """ω = L_⊥/I_perp + L_∥/I_par for symmetric tops (I = diag(I1, I1, I3), thesis L3352)."""
    lpar = (L * e).sum(-1, keepdim=True) * e
    return (L - lpar) / I_perp + lpar / I_par


def rotate_about(v, axis_vec, angle):
    """Rodrigues rotation of ``v`` (…, 3) about the (not necessarily unit) ``axis_vec`` by
    ``angle`` (…,); a zero axis gives no rotation."""
    n = axis_vec.norm(dim=-1, keepdim=True)
    k = axis_vec / torch.where(n > 0, n, torch.ones_like(n))
    a = angle.unsqueeze(-1)
    c, s = torch.cos(a), torch.sin(a)
    return v * c + torch.linalg.cross(k, v, dim=-1) * s + k * (k * v).sum(-1, keepdim=True) * (1 - c)


def free_rod_exact(state: RodState, t: float):
    """Analytic free motion after time t: (r, ê). r = r0 + P t/M; L constant; ê precesses
    about L̂ at the rate |L|/I_perp (free symmetric top)."""
    r = state.position + state.momentum * (t / state.mass)
    ang = state.angular_momentum.norm(dim=-1) * (t / state.I_perp)
    return r, rotate_about(state.axis, state.angular_momentum, ang)


class MidplaneConstraint:
    """Keep rods in the plane z = const with ê in the plane: zero P_z, L_x, L_y (v_z = 0,
    ω_x = ω_y = 0 for in-plane ê; paper II, thesis L8100) and project F, τ likewise."""

    def project_forces(self, force, torque):
        force = force.clone()
        torque = torque.clone()
        force[:, 2] = 0
        torque[:, :2] = 0
        return force, torque

    def apply(self, state: RodState):
        state.momentum[:, 2] = 0
        state.angular_momentum[:, :2] = 0
        state.axis[:, 2] = 0
        state.axis = state.axis / state.axis.norm(dim=-1, keepdim=True)


class MidplaneHarmonic:
    """Stiff harmonic confinement V = ½ k_z (z − z0)² + ½ k_e (ê·ẑ)² (paper 4, thesis
    L9485). ``k_z`` in kBT/a0², ``k_e`` in kBT; defaults 1e3 (this module's choice)."""

    def __init__(self, z0: float, k_z: float = 1e3, k_e: float = 1e3):
        for name, v in (("k_z", k_z), ("k_e", k_e)):
            if not math.isfinite(float(v)) or float(v) < 0:
                raise InputError(f"rods.confinement.{name}", "a finite number >= 0", v)
        self.z0, self.k_z, self.k_e = float(z0), float(k_z), float(k_e)

    def __call__(self, positions, axes):
        dz = positions[:, 2] - self.z0
        ez = axes[:, 2]
        force = torch.zeros_like(positions)
        force[:, 2] = -self.k_z * dz
        zhat = torch.zeros_like(axes)
        zhat[:, 2] = 1
        torque = -self.k_e * ez.unsqueeze(-1) * torch.linalg.cross(axes, zhat, dim=-1)
        energy = 0.5 * self.k_z * (dz * dz).sum() + 0.5 * self.k_e * (ez * ez).sum()
        return force, torque, energy


def _unpack(res, positions):
    if res is None:
        z = torch.zeros_like(positions)
        return z, z.clone(), positions.new_zeros(())
    if hasattr(res, "force"):
        return res.force, res.torque, res.energy
    return res


class RigidRodIntegrator:
    """Symplectic MD of rigid rods with K substeps per MPCD step ``dt`` (δt = dt/K).

    ``forces``: list of callbacks ``f(positions, axes)`` returning ``(force, torque, energy)``
    or an object with ``.force``, ``.torque``, ``.energy`` (e.g. :class:`engine.rods.steric.RodWCA`,
    :class:`MidplaneHarmonic`). ``constraint``: ``None`` or :class:`MidplaneConstraint`.
    K = 10 (δt = dt/10) as in the thesis (L3396); paper 4 uses K = 3.
    """

    def __init__(self, dt: float, substeps: int = 10, forces=(), constraint=None):
        if not math.isfinite(float(dt)) or float(dt) <= 0:
            raise InputError("fluid.dt", "a finite number > 0", dt)
        if isinstance(substeps, bool) or not float(substeps).is_integer() or int(substeps) < 1:
            raise InputError("md.substeps", "a whole number >= 1 (MD steps per MPCD step)", substeps)
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.forces = list(forces) if isinstance(forces, (list, tuple)) else [forces]
        self.constraint = constraint

    @property
    def md_dt(self):
        return self.dt / self.substeps

    def compute_forces(self, state: RodState):
        f = torch.zeros_like(state.position)
        t = torch.zeros_like(state.position)
        e = state.position.new_zeros(())
        for cb in self.forces:
            fi, ti, ei = _unpack(cb(state.position, state.axis), state.position)
            f, t, e = f + fi, t + ti, e + ei
        if self.constraint is not None:
            f, t = self.constraint.project_forces(f, t)
        state.force, state.torque, state.potential = f, t, e
        return state

    def substep(self, state: RodState, h: float):
        """One kick-drift(exact rotation)-kick step of length h (eqs. (3.20)-(3.23))."""
        if state.force is None:
            self.compute_forces(state)
        state.momentum = state.momentum + 0.5 * h * state.force                 # eq. (3.20)
        state.angular_momentum = state.angular_momentum + 0.5 * h * state.torque
        state.position = state.position + (h / state.mass) * state.momentum     # eq. (3.21)
        ang = state.angular_momentum.norm(dim=-1) * (h / state.I_perp)         # eq. (3.22)
        e = rotate_about(state.axis, state.angular_momentum, ang)
        state.axis = e / e.norm(dim=-1, keepdim=True)
        self.compute_forces(state)
        state.momentum = state.momentum + 0.5 * h * state.force                 # eq. (3.23)
        state.angular_momentum = state.angular_momentum + 0.5 * h * state.torque
        if self.constraint is not None:
            self.constraint.apply(state)
        return state

    def step(self, state: RodState, n_md: Optional[int] = None):
        """Advance by one MPCD step dt (K substeps), or by ``n_md`` substeps of δt."""
        if self.constraint is not None:
            self.constraint.apply(state)   # momenta handed over by the fluid, paper II L8100
        for _ in range(self.substeps if n_md is None else int(n_md)):
            self.substep(state, self.md_dt)
        return state
