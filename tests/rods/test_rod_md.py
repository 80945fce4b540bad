"""The fused MD step (engine.rods.md.FusedRodMD) integrates the same equations as the reference
integrator (RigidRodIntegrator + RodWCA): same trajectories in float64, eager and compiled,
for all-pairs and Verlet-list systems, with walls, constraint or harmonic confinement."""
import pytest
import torch

from engine.rods.rigid_body import MidplaneConstraint, MidplaneHarmonic, RigidRodIntegrator, RodState
from engine.rods.geometry import RodShape
from engine.rods.md import FusedRodMD
from engine.rods.steric import RodWCA
from engine import native

F64 = torch.float64


def _state(n, box, shape, seed, planar):
    g = torch.Generator().manual_seed(seed)
    L = torch.tensor(box, dtype=F64)
    # rods on a jittered lattice, randomly oriented, with velocities that make them collide
    side = int(n ** 0.5) + 1
    k = torch.arange(n)
    p = torch.stack(((k % side + 0.5) * box[0] / side, (k // side + 0.5) * box[1] / side,
                     torch.full((n,), box[2] / 2, dtype=F64)), 1).to(F64)
    p[:, :2] += 0.1 * torch.randn(n, 2, generator=g, dtype=F64)
    a = torch.randn(n, 3, generator=g, dtype=F64)
    if planar:
        a[:, 2] = 0
    st = RodState.from_shape(shape, 5.0, p % L, a)
    st.momentum = 100.0 * torch.randn(n, 3, generator=g, dtype=F64)        # |v| ~ 1: many contacts
    st.angular_momentum = 300.0 * torch.randn(n, 3, generator=g, dtype=F64)
    if planar:
        MidplaneConstraint().apply(st)
    return st


NO_C = pytest.mark.skipif(not native.available(), reason="no native library here")
NATIVE = pytest.param(True, marks=NO_C)


def c_row(*values):
    """A parameter row whose last value, the substeps in C (rod_md.c), needs the native library."""
    return pytest.param(*values, True, marks=NO_C)


@pytest.mark.parametrize("n, box, walls, conf, compiled, use_c", [
    (12, (40.0, 40.0, 6.0), True, "constraint", False, False),    # all pairs (<= 384 spheres)
    c_row(12, (40.0, 40.0, 6.0), True, "constraint", False),      # the substeps in C (rod_md.c)
    (60, (80.0, 80.0, 6.0), True, "constraint", False, False),    # Verlet list
    c_row(60, (80.0, 80.0, 6.0), True, "constraint", False),
    (60, (80.0, 80.0, 6.0), True, "constraint", True, False),     # compiled
    (20, (50.0, 50.0, 12.0), True, "harmonic", False, False),
    (49, (70.0, 70.0, 70.0), False, "none", False, False),        # bulk, periodic
    c_row(49, (70.0, 70.0, 70.0), False, "none", False),
])
def test_fused_md_equals_reference_integrator(n, box, walls, conf, compiled, use_c):
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    planar = conf != "none"
    ref = _state(n, box, shape, 3, planar)
    fus = ref.clone()
    constraint = MidplaneConstraint() if conf == "constraint" else None
    harmonic = MidplaneHarmonic(0.5 * box[2]) if conf == "harmonic" else None
    forces = [RodWCA(shape, 1e4, box, walls=walls)] + ([harmonic] if harmonic else [])
    a = RigidRodIntegrator(0.1, 10, forces=forces, constraint=constraint)
    b = FusedRodMD(shape, 1e4, box, 0.1, 10, walls=walls, constraint=constraint, forces=forces[1:],
                   compiled=compiled, native_ok=use_c)
    assert b.runs_native(fus) == use_c
    contacts = 0
    for _ in range(60):
        a.step(ref)
        b.step(fus)
        contacts += int(forces[0].last.n_pairs > 0)
        for name in ("position", "axis", "momentum", "angular_momentum", "force", "torque"):
            x, y = getattr(ref, name), getattr(fus, name)
            # a grazing WCA contact turns round-off in r (1e-13) into ~1e-8 of force (stiffness)
            atol = 1e-6 if name in ("force", "torque") else 1e-9 * float(x.abs().max().clamp_min(1.0))
            assert torch.allclose(x, y, rtol=1e-9, atol=atol), name
        assert torch.allclose(ref.potential, fus.potential, rtol=1e-8, atol=1e-8)
    assert contacts >= 3             # the test exercises contacts, not free flight
    if n * shape.n_spheres > 384:
        assert b.builds >= 1


@pytest.mark.parametrize("use_c", [False, NATIVE])
def test_stale_list_inside_a_step_is_redone(use_c):
    """A rod that jumps farther than the skin inside one step makes the step run again with a
    fresh list (forces stay equal to all pairs)."""
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    box = (80.0, 80.0, 6.0)
    st = _state(60, box, shape, 5, True)
    md = FusedRodMD(shape, 1e4, box, 0.1, 10, walls=True, constraint=MidplaneConstraint(), native_ok=use_c)
    md.step(st)
    # pretend rod 0 had moved 0.15 a0 since the list was built (not stale at the step's start:
    # < skin / 4), then give it 0.3 a0 in this step: 0.45 > skin / 2 inside the step
    from engine.rods.steric import _spheres
    md._x_ref = _spheres(st.position, st.axis, shape)[0].clone()
    md._x_ref[:10, 0] -= 0.15
    st.momentum[0, 0] += 0.3 * st.mass / 0.1
    st.force = None
    ref = st.clone()
    md.step(st)
    assert md.redone == 1
    a = RigidRodIntegrator(0.1, 10, forces=[RodWCA(shape, 1e4, box, walls=True)], constraint=MidplaneConstraint())
    a.step(ref)
    assert torch.allclose(ref.position, st.position, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("use_c", [False, NATIVE])
def test_rods_moved_in_place_between_steps_are_caught(use_c):
    """The list's staleness at a step's start comes from the last step's largest displacement
    while the positions are the tensor that step returned. A rod moved in place in between (which
    that estimate cannot see) onto another one is caught by the step's own displacement check: the
    step is redone with a fresh list and its contact forces equal the reference integrator's."""
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    box = (80.0, 80.0, 6.0)
    st = _state(60, box, shape, 5, True)
    md = FusedRodMD(shape, 1e4, box, 0.1, 10, walls=True, constraint=MidplaneConstraint(), native_ok=use_c)
    md.step(st)
    builds, redone = md.builds, md.redone
    # rod 0 put in place beside rod 1, parallel, 2.98 apart (inside the WCA range 2R = 3) and
    # moving towards it: a contact from the step's start that the old list does not hold (its
    # initial forces, computed from that list, must be recomputed for the redo)
    side = torch.stack((-st.axis[1, 1], st.axis[1, 0], torch.zeros((), dtype=F64)))    # in-plane normal
    st.position[0] = st.position[1] + 2.98 * side
    st.axis[0] = st.axis[1]
    st.momentum[:2] = 0.0
    st.angular_momentum[:2] = 0.0
    st.momentum[0] = -0.2 * st.mass * side
    st.force = None
    ref = st.clone()
    md.step(st)
    assert md.redone == redone + 1 and md.builds == builds + 1
    a = RigidRodIntegrator(0.1, 10, forces=[RodWCA(shape, 1e4, box, walls=True)], constraint=MidplaneConstraint())
    a.step(ref)
    p0 = -0.2 * st.mass * side
    assert float((ref.momentum[0] - p0).norm()) > 1.0        # the contact pushed rod 0
    for name in ("position", "axis", "momentum", "angular_momentum"):
        assert torch.allclose(getattr(ref, name), getattr(st, name), rtol=1e-9, atol=1e-9), name
    assert torch.allclose(ref.force, st.force, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("use_c", [False, NATIVE])
def test_fused_md_keeps_pair_forces_along_z_with_walls(use_c):
    """With slit walls and 3-d rod axes, the sphere pairs push along z too: the walls' WCA term is
    added to the pair forces' z component, not put in its place (the reference integrator's sum)."""
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    box = (40.0, 40.0, 24.0)
    ref = _state(20, box, shape, 3, False)
    fus = ref.clone()
    a = RigidRodIntegrator(0.1, 10, forces=[RodWCA(shape, 1e4, box, walls=True)])
    b = FusedRodMD(shape, 1e4, box, 0.1, 10, walls=True, native_ok=use_c)
    along_z = 0.0
    for _ in range(10):              # before contacts grow stiff enough for round-off to matter
        a.step(ref)
        b.step(fus)
        along_z = max(along_z, float(ref.force[:, 2].abs().max()))
        for name in ("position", "axis", "momentum", "force", "torque"):
            x, y = getattr(ref, name), getattr(fus, name)
            assert torch.allclose(x, y, rtol=1e-9, atol=1e-6 * float(x.abs().max().clamp_min(1.0))), name
    assert along_z > 1.0             # the test exercises z forces


def test_substep_loop_forms_agree():
    """md_substeps_loop (the while_loop that torch.compile builds once) and md_substeps (the
    Python loop of the eager runs) give the same substeps, run eagerly, contacts included."""
    from engine.rods import md as M
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    box = (80.0, 80.0, 6.0)
    st = _state(60, box, shape, 3, True)
    b = FusedRodMD(shape, 1e4, box, 0.1, 10, walls=True, constraint=MidplaneConstraint())
    touched = 0
    for _ in range(40):
        b.step(st)
        args = (st.position, st.axis, st.momentum, st.angular_momentum, st.force, st.torque,
                b._spheres_on(st.position), *b._pairs, b._x_ref, 10, 0.01, float(st.mass), float(st.I_perp),
                1e4, 1.5, box, b.periodic, True, True, ())
        a, c = M.md_substeps(*args), M.md_substeps_loop(*args)
        assert len(a) == len(c) == 9
        for x, y in zip(a, c):
            assert torch.equal(x, y)
        touched += float(a[6]) > 0
    assert touched >= 3               # substeps with WCA contacts were compared


@NO_C
@pytest.mark.parametrize("n, box, walls, conf", [(60, (80.0, 80.0, 6.0), True, "constraint"),
                                                 (20, (40.0, 40.0, 24.0), True, "none"),
                                                 (49, (70.0, 70.0, 70.0), False, "none")])
def test_native_substeps_equal_the_torch_substeps_in_float32(n, box, walls, conf):
    """The run's type is float32 (the state; the pair terms are float64 on both paths): one step
    of the substeps in C equals the torch substeps to float32 rounding, contacts included (over
    many steps the two drift apart as any two roundings of a chaotic many-body system do)."""
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    st = _state(n, box, shape, 3, conf == "constraint")
    constraint = MidplaneConstraint() if conf == "constraint" else None
    for k in ("position", "axis", "momentum", "angular_momentum"):
        setattr(st, k, getattr(st, k).to(torch.float32))
    mds = [FusedRodMD(shape, 1e4, box, 0.1, 10, walls=walls, constraint=constraint, native_ok=c) for c in (False, True)]
    states = [st.clone(), st.clone()]
    for _ in range(60):                         # until a contact: compare the step that has it first
        for md, s in zip(mds, states):
            md.step(s)
        if mds[0].last_min_pair_distance < 3.0:
            break
    assert mds[0].last_min_pair_distance < 3.0, "no contact: the test would not test the pair forces"
    assert mds[1].runs_native(states[1]) and not mds[0].runs_native(states[0])
    for name in ("position", "axis", "momentum", "angular_momentum", "force", "torque"):
        x, y = getattr(states[0], name), getattr(states[1], name)
        assert x.dtype == y.dtype == torch.float32
        scale = float(x.abs().max().clamp_min(1.0))
        assert float((x - y).abs().max()) < 1e-4 * scale, name
    assert abs(mds[0].last_min_pair_distance - mds[1].last_min_pair_distance) < 1e-5


@NO_C
def test_native_substeps_refuse_a_pair_outside_the_spheres():
    shape = RodShape(radius=1.5, aspect_ratio=3.25)
    st = _state(4, (40.0, 40.0, 6.0), shape, 3, True)
    md = FusedRodMD(shape, 1e4, (40.0, 40.0, 6.0), 0.1, 10, walls=True, constraint=MidplaneConstraint())
    md.step(st)
    S = md._x_ref.shape[0]
    with pytest.raises(ValueError, match="pair index"):
        native.rod_md(st.clone(), md._offsets, torch.tensor([0]), torch.tensor([S]), md._x_ref, 10, 0.01, 1e4,
                      1.5, (40.0, 40.0, 6.0), md.periodic, True, True)
