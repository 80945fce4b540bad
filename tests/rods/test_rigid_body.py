"""Rigid-rod integrator (physics.md sec. 3, eqs. (3.19)-(3.23)): exact free motion,
energy conservation in stiff WCA collisions, momentum conservation, midplane confinement."""
import math

import pytest
import torch

from engine.core.errors import InputError
from engine.rods.rigid_body import (MidplaneConstraint, MidplaneHarmonic, RigidRodIntegrator, RodState, angular_velocity)
from engine.rods.geometry import RodShape
from engine.rods.placement import place_rods
from engine.rods.steric import RodWCA

F64 = torch.float64
RHO0 = 10.0          # m0 n0 with n0 = 10
DT = 0.02            # MPCD time step


def _total_L(st):
    return (torch.linalg.cross(st.position, st.momentum, dim=-1) + st.angular_momentum).sum(0)


def _energy(st):
    return (st.kinetic_energy() + st.potential).item()


def test_free_rod_motion_is_exact():
    """No forces: COM moves uniformly, L constant, ê precesses about L̂ at |L|/I_perp.
    Reference written independently of the integrator: ê(t) = (ê·L̂)L̂ + cos(Ωt) ê⊥ +
    sin(Ωt) L̂ × ê⊥."""
    sh = RodShape(aspect_ratio=3.25)
    g = torch.Generator().manual_seed(4)
    n = 16
    e0 = torch.randn(n, 3, generator=g, dtype=F64)
    st = RodState.from_shape(sh, RHO0, torch.rand(n, 3, generator=g, dtype=F64) * 50, e0,
                             momentum=torch.randn(n, 3, generator=g, dtype=F64) * 50.0,
                             angular_momentum=torch.randn(n, 3, generator=g, dtype=F64) * 1e6)
    ref = st.clone()
    integ = RigidRodIntegrator(DT, substeps=10)
    nsteps = 300
    for _ in range(nsteps):
        integ.step(st)
    t = nsteps * DT
    Lh = ref.angular_momentum / ref.angular_momentum.norm(dim=1, keepdim=True)
    om = ref.angular_momentum.norm(dim=1, keepdim=True) / ref.I_perp
    par = (ref.axis * Lh).sum(1, keepdim=True) * Lh
    perp = ref.axis - par
    e_ref = par + torch.cos(om * t) * perp + torch.sin(om * t) * torch.linalg.cross(Lh, perp, dim=-1)
    assert (om * t).max() > 20 * math.pi           # many precession turns
    assert (st.axis - e_ref).abs().max() < 1e-11
    assert (st.position - (ref.position + ref.momentum * t / ref.mass)).abs().max() < 1e-10
    assert torch.equal(st.angular_momentum, ref.angular_momentum)
    assert torch.equal(st.momentum, ref.momentum)
    # ė = ω × ê with ω = L_⊥/I_perp + L_∥/I_par: the spin part does not move ê
    w = angular_velocity(ref.angular_momentum, ref.axis, ref.I_perp, ref.I_par)
    assert torch.allclose(torch.linalg.cross(w, ref.axis, dim=-1),
                          torch.linalg.cross(ref.angular_momentum / ref.I_perp, ref.axis, dim=-1), atol=1e-15)


def _two_rod_collision(eps, substeps, steps):
    sh = RodShape(aspect_ratio=4.0)
    box = (80.0, 80.0, 80.0)
    # rod 0 along x hits the side of rod 1 (along y) off-centre: translation + rotation
    pos = torch.tensor([[20.0, 40.0, 40.0], [20.0 + 9.0 + 6.0 + 0.05, 42.0, 40.0]], dtype=F64)
    ax = torch.tensor([[1.0, 0, 0], [0, 1.0, 0]], dtype=F64)
    st = RodState.from_shape(sh, RHO0, pos, ax)
    st.momentum[0, 0] = 0.1 * st.mass            # relative speed 0.2 (≈ 2.5 swim speeds)
    st.momentum[1, 0] = -0.1 * st.mass
    integ = RigidRodIntegrator(DT, substeps, forces=[RodWCA(sh, eps, box)])
    integ.compute_forces(st)
    E0, P0, L0 = _energy(st), st.momentum.sum(0).clone(), _total_L(st)
    dE, vmax = 0.0, 0.0
    for _ in range(steps):
        integ.step(st)
        dE = max(dE, abs(_energy(st) - E0))
        vmax = max(vmax, st.potential.item())
    return st, E0, P0, L0, dE, vmax


def test_two_rod_collision_conserves_energy_and_momentum():
    """ε = 10⁴ kBT, default K = 10, dt = 0.02: max |E − E0|/E0 measured 8e-6 over the
    collision (tolerance 5e-5); P exactly, L to round-off."""
    st, E0, P0, L0, dE, vmax = _two_rod_collision(1e4, 10, 85)
    assert vmax > 0.5 * E0                          # a real collision: most KE stored in V
    assert st.potential.item() < 1e-3 * E0           # and it is over
    assert abs(st.angular_momentum[1, 2]) > 100      # rod 1 was set spinning
    assert dE / E0 < 5e-5
    assert (st.momentum.sum(0) - P0).abs().max() < 1e-9
    assert (_total_L(st) - L0).abs().max() < 1e-12 * 40 * st.mass * 0.1 * 100


def test_n_rods_conserve_total_linear_and_angular_momentum():
    sh = RodShape(aspect_ratio=2.5)
    pl = place_rods(sh, (90.0, 90.0, 18.0), phi=0.7, generator=torch.Generator().manual_seed(8))
    g = torch.Generator().manual_seed(9)
    pos = (pl.position - 45.0) * torch.tensor([0.985, 0.985, 1.0], dtype=F64) + 200.0   # compress: contacts
    st = RodState.from_shape(sh, RHO0, pos, pl.axis + 0.05 * torch.randn(pl.n_rods, 3, generator=g, dtype=F64),
                             momentum=torch.randn(pl.n_rods, 3, generator=g, dtype=F64) * 100,
                             angular_momentum=torch.randn(pl.n_rods, 3, generator=g, dtype=F64) * 1e4)
    wca = RodWCA(sh, 1e4, (400.0, 400.0, 400.0))
    integ = RigidRodIntegrator(DT, 10, forces=[wca])
    integ.compute_forces(st)
    assert wca.last.n_pairs > 50
    P0, L0, E0 = st.momentum.sum(0), _total_L(st), _energy(st)
    integ.step(st)
    integ.step(st)
    fscale = st.force.abs().max().item()
    assert (st.momentum.sum(0) - P0).abs().max() < 1e-13 * fscale * pl.n_rods
    assert (_total_L(st) - L0).abs().max() < 1e-13 * fscale * pl.n_rods * 250
    assert abs(_energy(st) - E0) < 1e-3 * E0


def test_midplane_constraint_keeps_rods_in_plane():
    sh = RodShape(aspect_ratio=4.0)
    box = (100.0, 100.0, 18.0)
    pl = place_rods(sh, box, phi=0.3, generator=torch.Generator().manual_seed(2))
    g = torch.Generator().manual_seed(3)
    st = RodState.from_shape(sh, RHO0, pl.position, pl.axis,
                             momentum=torch.randn(pl.n_rods, 3, generator=g, dtype=F64) * 300,
                             angular_momentum=torch.randn(pl.n_rods, 3, generator=g, dtype=F64) * 3e4)
    integ = RigidRodIntegrator(DT, 10, forces=[RodWCA(sh, 1e4, box, walls=True)], constraint=MidplaneConstraint())
    integ.step(st)      # out-of-plane momenta (as handed over by the fluid) are removed first
    E1 = _energy(st)
    for _ in range(20):
        integ.step(st)
    assert (st.position[:, 2] - 9.0).abs().max() < 1e-12
    assert st.axis[:, 2].abs().max() == 0 and st.momentum[:, 2].abs().max() == 0
    assert st.angular_momentum[:, :2].abs().max() == 0
    w = st.angular_velocity
    assert w[:, :2].abs().max() < 1e-15          # ω ∥ ẑ
    assert abs(_energy(st) - E1) < 1e-5 * E1


def test_midplane_harmonic_confinement():
    """V = ½k_z(z − z0)² + ½k_e e_z²: energy conserved, z oscillates at √(k_z/M), tilt at
    √(k_e/I_perp) (small angles)."""
    sh = RodShape(aspect_ratio=4.0)
    conf = MidplaneHarmonic(z0=9.0, k_z=1e3, k_e=1e5)
    st = RodState.from_shape(sh, RHO0, torch.tensor([[10.0, 10.0, 9.2]], dtype=F64),
                             torch.tensor([[1.0, 0.0, 0.02]], dtype=F64))
    integ = RigidRodIntegrator(DT, 10, forces=[conf])
    integ.compute_forces(st)
    E0 = _energy(st)
    wz = math.sqrt(conf.k_z / st.mass)
    we = math.sqrt(conf.k_e / st.I_perp)
    t_half = math.pi / wz                        # half z period
    n = int(round(t_half / DT))
    for _ in range(n):
        integ.step(st)
    t = n * DT
    assert st.position[0, 2].item() == pytest.approx(9.0 + 0.2 * math.cos(wz * t), abs=2e-3)
    ez0 = 0.02 / math.sqrt(1 + 0.02 ** 2)
    assert st.axis[0, 2].item() == pytest.approx(ez0 * math.cos(we * t), abs=2e-3)
    assert abs(_energy(st) - E0) < 1e-4 * E0


def test_bad_integrator_input():
    with pytest.raises(InputError) as e:
        RigidRodIntegrator(0.02, substeps=0)
    assert e.value.field == "md.substeps"
    with pytest.raises(InputError) as e:
        MidplaneHarmonic(9.0, k_z=-1.0)
    assert e.value.field == "rods.confinement.k_z"
