"""WCA steric forces between rods and against slit walls: cell list equals brute force,
Newton's third law, forces/torques are −∇E, no overflow at large ε in float32."""
import math

import pytest
import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape
from engine.rods.steric import RodWCA, rod_wca, rod_wca_bruteforce, wca_energy_force

F64 = torch.float64


def _random_rods(n, box, gen, planar=False, dtype=F64):
    L = torch.tensor(box, dtype=dtype)
    p = torch.rand(n, 3, generator=gen, dtype=dtype) * L
    a = torch.randn(n, 3, generator=gen, dtype=dtype)
    if planar:
        p[:, 2] = box[2] / 2
        a[:, 2] = 0
    return p, a / a.norm(dim=1, keepdim=True)


def _assert_same(r1, r2):
    assert r1.n_pairs == r2.n_pairs
    scale = r2.force.abs().max().clamp_min(1.0)
    assert torch.allclose(r1.force, r2.force, rtol=1e-11, atol=1e-12 * scale)
    tscale = torch.maximum(r2.torque.abs().max(), 30.0 * scale)   # |lever| <= l_S/2 < 30
    assert torch.allclose(r1.torque, r2.torque, rtol=1e-11, atol=1e-12 * tscale)
    assert torch.allclose(r1.energy, r2.energy, rtol=1e-12)
    assert r1.min_pair_distance == r2.min_pair_distance
    assert r1.min_wall_distance == r2.min_wall_distance


@pytest.mark.parametrize("alpha, box, walls, n, planar", [
    (3.25, (60.0, 50.0, 40.0), False, 60, False),    # bulk, periodic in 3D
    (4.0, (80.0, 70.0, 18.0), True, 80, True),       # slit midplane
    (1.75, (40.0, 30.0, 9.0), True, 30, False),      # thin slit, rods touching walls
    (1.0, (12.0, 13.0, 12.5), False, 12, False),     # minimum box 4R: 2 cells per direction
    (2.5, (25.0, 19.0, 30.0), False, 25, False),     # 3 and 4 cells, pairs across boundaries
])
def test_cell_list_equals_brute_force(alpha, box, walls, n, planar):
    sh = RodShape(aspect_ratio=alpha)
    g = torch.Generator().manual_seed(11)
    for _ in range(3):
        p, a = _random_rods(n, box, g, planar)
        r1 = rod_wca(p, a, sh, 1e4, box, walls)
        _assert_same(r1, rod_wca_bruteforce(p, a, sh, 1e4, box, walls))
        assert r1.n_pairs > 0


def test_pair_across_periodic_boundary():
    sh = RodShape(aspect_ratio=2.5)
    box = (50.0, 50.0, 50.0)
    p = torch.tensor([[1.0, 25.0, 25.0], [48.0, 25.0, 25.0]], dtype=F64)   # 3 apart via x-boundary
    a = torch.tensor([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]], dtype=F64)
    r = rod_wca(p, a, sh, 100.0, box)
    _assert_same(r, rod_wca_bruteforce(p, a, sh, 100.0, box))
    assert r.min_pair_distance.item() == pytest.approx(3.0)
    assert r.force[0, 0] > 0 and r.force[1, 0] < 0          # pushed apart through the boundary
    assert torch.allclose(r.torque, torch.zeros_like(r.torque), atol=1e-9 * r.force.abs().max())
    # shifting by a box length changes nothing
    r2 = rod_wca(p + torch.tensor([50.0, -100.0, 0.0], dtype=F64), a, sh, 100.0, box)
    assert torch.allclose(r2.force, r.force, rtol=1e-12)


def test_newton_third_law_total_force_and_angular_momentum():
    sh = RodShape(aspect_ratio=4.0)
    box = (400.0, 400.0, 400.0)
    g = torch.Generator().manual_seed(5)
    p, a = _random_rods(40, (60.0, 60.0, 60.0), g)            # cluster far from any image
    p = p + 150.0
    r = rod_wca(p, a, sh, 1e4, box)
    fscale = r.force.abs().max()
    assert r.force.sum(0).abs().max() < 1e-13 * fscale * 40
    ltot = (torch.linalg.cross(p, r.force, dim=-1) + r.torque).sum(0)
    assert ltot.abs().max() < 1e-13 * fscale * 40 * 200


def test_forces_and_torques_are_energy_gradients():
    sh = RodShape(aspect_ratio=3.25)
    box = (40.0, 40.0, 14.0)
    p = torch.tensor([[10.0, 10.0, 7.0], [10.0 + 5.5, 14.0, 6.0], [30.0, 20.0, 2.8]], dtype=F64)
    a = torch.tensor([[1.0, 0.2, 0.1], [0.3, 1.0, -0.2], [0.0, 1.0, 0.3]], dtype=F64)
    a = a / a.norm(dim=1, keepdim=True)
    eps = 50.0
    r = rod_wca(p, a, sh, eps, box, walls=True)
    assert r.n_pairs > 0 and r.min_wall_distance < sh.radius
    h = 1e-6
    for k in range(3):
        for d in range(3):
            dp = torch.zeros_like(p)
            dp[k, d] = h
            de = (rod_wca(p + dp, a, sh, eps, box, True).energy - rod_wca(p - dp, a, sh, eps, box, True).energy) / (2 * h)
            assert -de.item() == pytest.approx(r.force[k, d].item(), rel=1e-6, abs=1e-6)
            n = torch.zeros(3, dtype=F64)
            n[d] = 1.0
            rot = lambda ang: a.clone().index_put_((torch.tensor([k]),), (a[k] * math.cos(ang) + torch.linalg.cross(n, a[k], dim=-1) * math.sin(ang) + n * (n @ a[k]) * (1 - math.cos(ang))).unsqueeze(0))
            de = (rod_wca(p, rot(h), sh, eps, box, True).energy - rod_wca(p, rot(-h), sh, eps, box, True).energy) / (2 * h)
            assert -de.item() == pytest.approx(r.torque[k, d].item(), rel=1e-6, abs=1e-6)


def test_wall_force_formula_and_contact():
    sh = RodShape(n_spheres=1)
    box = (20.0, 20.0, 10.0)
    p = torch.tensor([[5.0, 5.0, 2.5], [15.0, 15.0, 7.0]], dtype=F64)   # 0.5 into the bottom cut-off
    a = torch.tensor([[1.0, 0, 0], [1.0, 0, 0]], dtype=F64)
    r = rod_wca(p, a, sh, 10.0, box, walls=True)
    sw = 3.0 / 2 ** (1 / 6)
    v, f = wca_energy_force(torch.tensor(2.5 ** 2, dtype=F64), 10.0, sw)
    assert r.force[0, 2].item() == pytest.approx((f * 2.5).item())
    assert r.force[1].abs().max() == 0     # 3.0 from the top wall: exactly at the cut-off
    assert r.energy.item() == pytest.approx(v.item())
    assert r.min_wall_distance.item() == pytest.approx(2.5)
    # WCA is zero with zero slope at contact 2R, the pair cut-off
    v, f = wca_energy_force(torch.tensor(36.0, dtype=F64), 1e4, 6.0 / 2 ** (1 / 6))
    assert abs(v.item()) < 1e-9 and abs(f.item()) < 1e-9


@pytest.mark.parametrize("eps", (1e4, 1e5, 1e6))
def test_large_epsilon_float32_no_overflow_and_overlap_reported(eps):
    sh = RodShape(aspect_ratio=2.5)
    box = (60.0, 60.0, 60.0)
    p = torch.tensor([[20.0, 20.0, 20.0], [20.0, 20.3, 20.0]], dtype=torch.float32)   # deep overlap
    a = torch.tensor([[1.0, 0, 0], [1.0, 0, 0]], dtype=torch.float32)
    r = rod_wca(p, a, sh, eps, box)
    assert r.force.dtype == torch.float32
    assert torch.isfinite(r.force).all() and torch.isfinite(r.torque).all() and torch.isfinite(r.energy)
    assert r.min_pair_distance.item() == pytest.approx(0.3, rel=1e-5)     # reported, not clamped
    r64 = rod_wca(p.double(), a.double(), sh, eps, box)
    assert torch.allclose(r.force.double(), r64.force, rtol=1e-5)


def test_box_too_small_and_bad_epsilon():
    sh = RodShape(aspect_ratio=2.5)
    with pytest.raises(InputError) as e:
        rod_wca(torch.zeros(1, 3), torch.tensor([[1.0, 0, 0]]), sh, 1.0, (11.0, 40.0, 40.0))
    assert e.value.field == "box.cells[0]"
    with pytest.raises(InputError) as e:
        RodWCA(sh, -1.0, (40.0, 40.0, 40.0))
    assert e.value.field == "md.epsilon"


def test_verlet_list_forces_equal_all_pairs_along_a_trajectory():
    """RodWCA above BRUTE_FORCE_SPHERES keeps its cell-list candidates (within 2R + skin) until a
    sphere moved skin/2: along a trajectory of random displacements and rotations, every call
    equals the all-pairs result (pairs, forces, torques, energy, minimum distances), the list is
    reused between small moves and rebuilt after large ones, and a fresh instance (as after a
    resume) gives bit-identical forces."""
    from engine.rods.steric import BRUTE_FORCE_SPHERES
    sh = RodShape(aspect_ratio=2.5)
    box, n = (40.0, 36.0, 18.0), 48
    assert n * sh.n_spheres > BRUTE_FORCE_SPHERES
    g = torch.Generator().manual_seed(5)
    p, a = _random_rods(n, box, g, planar=True)
    w = RodWCA(sh, 1e3, box, walls=True)
    step = 0.02 * sh.radius            # per call; the skin/2 = 0.25 R is crossed after ~10 calls
    for k in range(40):
        big = k in (20, 21)            # jumps of R: a rebuild each
        d = torch.randn(n, 3, generator=g, dtype=F64) * (sh.radius if big else step)
        d[:, 2] = 0
        p = p + d
        p[:, :2] = torch.remainder(p[:, :2], torch.tensor(box[:2], dtype=F64))
        a = a + 0.02 * torch.randn(n, 3, generator=g, dtype=F64)
        a[:, 2] = 0
        a = a / a.norm(dim=1, keepdim=True)
        r = w(p, a)
        _assert_same(r, rod_wca_bruteforce(p, a, sh, 1e3, box, walls=True))
        if k == 19:
            builds_small = w.builds
    assert r.n_pairs > 0
    assert 2 <= builds_small <= 10            # reused between small moves
    assert w.builds >= builds_small + 2       # rebuilt after each jump
    fresh = RodWCA(sh, 1e3, box, walls=True)(p, a)
    assert torch.equal(fresh.force, r.force) and torch.equal(fresh.torque, r.torque)
