"""Conservation laws of the four collision rules, cell by cell, to round-off (float64)."""
import math

import numpy as np
import pytest
import torch

from engine import Simulation
from engine.fluid import rules as _rules
from engine.fluid.cells import cross

RULES = list(_rules.names())        # every registered rule


def _prepare(sim):
    """Run every plan operation up to (not including) the collision; return the collide op."""
    ops = sim._ops
    k = next(i for i, op in enumerate(ops) if op.name.startswith("collide"))
    for op in ops[:k]:
        op(sim)
    return lambda: ops[k](sim)


def _cell_sums(sim, v):
    b = sim.bins
    mom = b.cell_sum(v.clone())
    rc = b.r - b.gather(b.cell_sum(b.r.clone()) / b.counts.clamp(min=1).to(v.dtype))
    ang = b.cell_sum(cross(rc, v))
    energy = b.cell_sum((v * v).sum(0, keepdim=True))[0]
    return mom, ang, energy


def _sums_around_collision(sim, velocities=None):
    """Per-cell (momentum, angular momentum, energy) just before and just after the collision;
    with a list ``velocities``, the velocities before and after are appended to it."""
    collide = _prepare(sim)
    before = _cell_sums(sim, sim.v_all)
    v0 = sim.v_all.clone()
    collide()
    if velocities is not None:
        velocities += [v0, sim.v_all.clone()]
    return before, _cell_sums(sim, sim.v_all)


def scene_for(make_scene, rule, **kw):
    # extended: a large c makes most cells collide, so the tests exercise the collision branch
    sc = make_scene(rule, **kw)
    if rule == "extended":
        sc.fluid.c = 0.5
    return sc


@pytest.mark.parametrize("rule", RULES)
def test_cell_momentum_conserved(make_scene, rule):
    sim = Simulation(scene_for(make_scene, rule))
    sim.run(3)
    v = []
    (m0, _, _), (m1, _, _) = _sums_around_collision(sim, v)
    assert torch.allclose(m0, m1, rtol=0, atol=1e-11 * float(m0.abs().max()) + 1e-12)
    # and the collision did something: a rule that leaves the velocities as they are conserves
    # momentum too, so the velocities must change by a thermal amount (sqrt(kT/m) = 1 here) in
    # a good part of the particles (the extended rule collides ~40 % of the cells at c = 0.5;
    # the others all of them)
    assert _collided(*v)
    # the negative control: the same check on a collision that does nothing
    assert not _collided(v[0], v[0].clone())


def _collided(v0, v1):
    dv = (v1 - v0).norm(dim=0)
    moved = dv > 0.05
    return bool(moved.double().mean() > 0.3) and bool(moved.any() and dv[moved].mean() > 0.3)


@pytest.mark.parametrize("rule,conserves", [("at_a", True), ("extended", True), ("at", False), ("srd", False)])
def test_cell_angular_momentum(make_scene, rule, conserves):
    sim = Simulation(scene_for(make_scene, rule))
    sim.run(2)
    (_, L0, _), (_, L1, _) = _sums_around_collision(sim)
    err = float((L1 - L0).abs().max())
    if conserves:
        assert err < 1e-10 * max(1.0, float(L0.abs().max()))
    else:
        assert err > 1e-3   # the rule does not conserve it: the check can fail


def test_at_a_no_nan_in_sparse_cells(make_scene):
    """Cells with 0, 1, 2 particles (singular inertia tensors) must not produce NaN."""
    sim = Simulation(make_scene("at_a", n0=1.0, cells=(8, 8, 8)))
    for _ in range(5):
        collide = _prepare(sim)
        counts = sim.bins.counts
        assert (counts == 1).any() and (counts == 2).any()
        _, L0, _ = _cell_sums(sim, sim.v_all)
        collide()
        _, L1, _ = _cell_sums(sim, sim.v_all)
        assert torch.isfinite(sim.v_all).all()
        assert float((L1 - L0).abs().max()) < 1e-10
        for op in sim._ops[[o.name for o in sim._ops].index("collide_at_a") + 1:]:
            op(sim)
        sim.step_count += 1


def test_extended_sparse_cells_finite(make_scene):
    sc = scene_for(make_scene, "extended", n0=1.5, cells=(8, 8, 8))
    sim = Simulation(sc)
    sim.run(20)
    assert torch.isfinite(sim.v_fluid).all()


def test_srd_conserves_energy(make_scene):
    sim = Simulation(make_scene("srd", n0=8))
    e0 = sim.kinetic_energy()
    sim.run(10)
    assert abs(sim.kinetic_energy() - e0) < 1e-11 * e0


def test_srd_cell_energy_conserved_and_thermostat_changes_it(make_scene):
    sim = Simulation(make_scene("srd"))
    collide = _prepare(sim)
    _, _, e0 = _cell_sums(sim, sim.v_all)
    collide()
    _, _, e1 = _cell_sums(sim, sim.v_all)
    assert torch.allclose(e0, e1, rtol=1e-12, atol=1e-12)
    sc = make_scene("srd")
    sc.fluid.srd_thermostat = True
    sim = Simulation(sc)
    collide = _prepare(sim)
    m0, _, e0 = _cell_sums(sim, sim.v_all)
    collide()
    m1, _, e1 = _cell_sums(sim, sim.v_all)
    assert torch.allclose(m0, m1, atol=1e-11)
    assert float((e1 - e0).abs().max()) > 1e-3


@pytest.mark.parametrize("rule", RULES)
def test_total_momentum_periodic(make_scene, rule):
    sim = Simulation(scene_for(make_scene, rule))
    p0 = sim.total_momentum()
    sim.run(25)
    assert float((sim.total_momentum() - p0).abs().max()) < 1e-10


@pytest.mark.parametrize("rule", RULES)
def test_lees_edwards_momentum_balance(make_scene, rule):
    """Under Lees-Edwards shear, p_y and p_z are conserved and p_x changes only by the
    momentum the boundary hands over to particles crossing it."""
    sc = scene_for(make_scene, rule, boundaries={"lees_edwards": {"shear_rate": 0.05}})
    sim = Simulation(sc)
    p0 = sim.total_momentum()
    sim.run(30)
    p1 = sim.total_momentum()
    assert abs(float(p1[1] - p0[1])) < 1e-10 and abs(float(p1[2] - p0[2])) < 1e-10
    assert sim.le_momentum != 0.0
    assert abs(float(p1[0] - p0[0]) - sim.le_momentum) < 1e-9


@pytest.mark.parametrize("rule", RULES)
def test_collision_with_wall_ghosts_conserves_momentum(make_scene, rule):
    """In a slit, the collision conserves the momentum of fluid + ghost particles per cell;
    the ghosts are present in the cut layers only."""
    sc = scene_for(make_scene, rule, cells=(6, 6, 5), boundaries={"walls": True})
    sim = Simulation(sc)
    sim.run(2)
    collide = _prepare(sim)
    assert sim.n_ghost > 0
    z_ghost = sim.x_all[2, sim.n_fluid:]
    assert bool(((z_ghost < 0) | (z_ghost > 5)).all())
    m0, _, _ = _cell_sums(sim, sim.v_all)
    collide()
    m1, _, _ = _cell_sums(sim, sim.v_all)
    assert torch.allclose(m0, m1, atol=1e-11)


def test_walls_keep_particles_inside(make_scene):
    sim = Simulation(make_scene("at", cells=(5, 5, 4), boundaries={"walls": True}))
    for _ in range(30):
        sim.step()
        z = sim.x_fluid[2]
        assert float(z.min()) >= 0.0 and float(z.max()) <= 4.0


@pytest.mark.parametrize("walls", [False, True])
def test_binning_counts_and_position_sums(make_scene, walls):
    """The binning's per-cell counts and sums of r (used by the extended rule for the centre
    of mass its plane goes through) equal direct index_add_ sums over the binned particles,
    folded over the periodic images. (The operations up to the binning only. The compiled
    binning is tested through the compiled extended rule with walls, whose trajectory equals
    the eager one, tests/fluid/test_compiled_kernels.py.)"""
    sc = scene_for(make_scene, "extended", boundaries={"walls": walls}, run={"compile": False})
    sim = Simulation(sc)
    _prepare(sim)
    b = sim.bins
    assert b.sr is not None
    M = b.cell.shape[0]
    counts = b.cell_sum(torch.ones(1, M, dtype=b.r.dtype))[0]
    assert torch.equal(b.counts, counts)
    assert int(counts[b.grid.physical_mask(counts.device)].sum()) == M
    assert torch.allclose(b.sr, b.cell_sum(b.r.clone()), rtol=0, atol=1e-12)


@pytest.mark.parametrize("n0", [8, 3])
def test_extended_restore_kT_gives_each_cell_the_uncorrected_energy(n0):
    """restore_kT: after one collision each cell has the kinetic energy (about its mean velocity)
    of the collision without the angular-momentum correction, whose thermostat is exact, and the
    angular momentum and momentum of the corrected one (same random numbers in all three runs).
    At n0 = 3 a fifth of the cells hold two particles: their inertia tensor is singular, and the
    scale comes from the pseudo-inverse (extended._restore_scale)."""
    import torch
    from engine import Scene, Simulation

    def one_step(am, restore):
        sc = Scene.from_dict({"box": {"cells": [4, 4, 4]},
                              "fluid": {"rule": "extended", "n0": n0, "dt": 0.02, "c": 0.5,
                                        "angular_momentum": am, "restore_kT": restore},
                              "run": {"steps": 1, "seed": 12, "dtype": "float64", "sort_every": 0}})
        sim = Simulation(sc)
        sim.run(1)
        return sim

    plain, corrected, restored = one_step(False, False), one_step(True, False), one_step(True, True)
    x = restored.x_fluid
    assert torch.equal(x, plain.x_fluid) and torch.equal(x, corrected.x_fluid)
    shift = restored.shift.view(3, 1)
    cell = torch.floor(x + shift).to(torch.int64) % 4
    cid = cell[0] + 4 * (cell[1] + 4 * cell[2])
    r = x + shift - torch.floor(x + shift)                    # position in the cell

    def per_cell(sim):
        v = sim.v_fluid
        n = torch.zeros(64, dtype=v.dtype).index_add_(0, cid, torch.ones_like(v[0]))
        p = torch.stack([torch.zeros(64, dtype=v.dtype).index_add_(0, cid, v[d]) for d in range(3)])
        e = torch.zeros(64, dtype=v.dtype).index_add_(0, cid, (v * v).sum(0)) - (p * p).sum(0) / n.clamp(min=1)
        lv = torch.linalg.cross(r.T, v.T).T
        L = torch.stack([torch.zeros(64, dtype=v.dtype).index_add_(0, cid, lv[d]) for d in range(3)])
        rc = torch.stack([torch.zeros(64, dtype=v.dtype).index_add_(0, cid, r[d]) for d in range(3)]) / n.clamp(min=1)
        L = L - torch.linalg.cross(rc.T, p.T).T              # about the centre of mass
        return p, e, L

    p0, e0, _ = per_cell(plain)
    p1, e1, L1 = per_cell(corrected)
    p2, e2, L2 = per_cell(restored)
    changed = (e1 - e0).abs() > 1e-9                          # cells whose correction changed the energy
    assert changed.sum() > 5
    assert torch.allclose(e2, e0, atol=1e-9)                  # energy of the uncorrected collision
    assert torch.allclose(L2, L1, atol=1e-9)                  # angular momentum of the corrected one
    assert torch.allclose(p2, p0, atol=1e-9) and torch.allclose(p1, p0, atol=1e-9)


def test_extended_restore_cell_kernel_equals_the_torch_reference():
    """The fused per-cell scale of restore_kT (extended.extended_restore_cell) gives the lambda, u,
    omega and x_xi of the torch formulas (extended._restore_scale) in every cell with a regular
    inertia tensor, and marks the cells of one or two particles as singular (those the caller
    redoes with the pseudo-inverse)."""
    import torch
    from engine.fluid.extended import _restore_scale, extended_restore_cell
    g = torch.Generator().manual_seed(3)
    K = 300
    n = torch.randint(1, 9, (K,), generator=g)
    cell = torch.repeat_interleave(torch.arange(K), n)
    m = int(cell.numel())
    r = torch.rand(3, m, generator=g, dtype=torch.float64)
    vo, vn = (torch.randn(3, m, generator=g, dtype=torch.float64) for _ in range(2))

    def csum(val):
        return torch.zeros(K, dtype=torch.float64).index_add_(0, cell, val)

    sr = torch.stack([csum(r[i]) for i in range(3)])
    q = torch.stack([csum(r[i] * r[j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))])
    rxv = torch.linalg.cross(r.T, vo.T).T
    sums = torch.stack([csum(rxv[0]), csum(rxv[1]), csum(rxv[2]), csum(vo[0]), csum(vo[1]), csum(vo[2]),
                        csum((vn * vn).sum(0))])
    kick = 0.1 * torch.randn(3, K, generator=g, dtype=torch.float64)
    tiny = torch.finfo(torch.float64).eps * 1e3
    nf = n.to(torch.float64)
    out = torch.empty(11, K, dtype=torch.float64)
    extended_restore_cell(list(out.unbind(0)), nf, *sr, *q, *sums, *kick, tiny)
    lam, u, om, xc = _restore_scale(nf, sr, q, sums, kick, tiny)
    good = out[10] == 1.0
    assert bool((~good[n <= 2]).all()) and bool(good[n >= 4].all())
    ref = torch.cat((lam.unsqueeze(0), u, om, xc))
    assert torch.allclose(out[:10, good], ref[:, good], rtol=1e-9, atol=1e-12)
    assert int((lam[good] != 1.0).sum()) > 100                # the scale does change the cells
