"""Squirmer slip of spheres and rods; swim-speed estimate eq. (14)-(15) of paper 1."""
import math

import numpy as np
import pytest
import torch

from engine import theory
from engine.rods.geometry import RodShape
from engine.rods.squirmer import rod_envelope, rod_surface_slip, sphere_slip

ALPHAS = (1.0, 1.75, 2.5, 3.25, 4.0, 4.75)


def _unit(v):
    return v / v.norm(dim=-1, keepdim=True)


def test_sphere_slip_tangential_and_formula():
    g = torch.Generator().manual_seed(0)
    x = _unit(torch.randn(1000, 3, generator=g, dtype=torch.float64))
    e = _unit(torch.randn(1000, 3, generator=g, dtype=torch.float64))
    v = sphere_slip(x, e, 0.1, -0.7)
    assert (v * x).sum(-1).abs().max() < 1e-15                   # slip is tangential
    c = (x * e).sum(-1)
    # |v_s| = B1 |1 + β cos θ| sin θ
    assert torch.allclose(v.norm(dim=-1), 0.1 * (1 - 0.7 * c).abs() * (1 - c * c).sqrt(), atol=1e-15)


def test_sphere_surface_average_gives_v0():
    """U = −<v_s> over the sphere (eq. (35), thesis L5660) = 2/3 B1 ê for any β (MC)."""
    g = torch.Generator().manual_seed(1)
    n = 200_000
    x = _unit(torch.randn(n, 3, generator=g, dtype=torch.float64))
    e = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    for beta in (0.0, -3.0, 3.0):
        v = -sphere_slip(x, e, 0.1, beta)
        m, se = v.mean(0), v.std(0) / math.sqrt(n)
        ref = torch.tensor([0.0, 0.0, theory.squirmer_swim_speed(0.1)], dtype=torch.float64)
        assert ((m - ref).abs() < 4 * se + 1e-12).all()


def test_eq15_quadrature_matches_closed_form_and_sphere():
    v0 = theory.squirmer_swim_speed(0.1)
    assert v0 == pytest.approx(0.2 / 3)
    for a in ALPHAS:
        est = theory.rod_swim_speed_estimate(RodShape(aspect_ratio=a))
        assert est == pytest.approx(theory.rod_swim_speed_eq15(a), rel=1e-13)
    # α = 1 reproduces the sphere (paper 1 below eq. (15), thesis L4752)
    assert theory.rod_swim_speed_estimate(RodShape(n_spheres=1)) == pytest.approx(v0, rel=1e-14)
    assert theory.rod_swim_speed_eq15(1.0) == pytest.approx(v0, rel=1e-14)
    # printed N_sq = 10 polynomial of eq. (15), thesis L4748
    a = 4.0
    printed = v0 * (1.5 - 1 / (2 * a) - 1 / 54 + 1 / (162 * a) + a / 54 - a * a / 162)
    assert theory.rod_swim_speed_eq15(a) == pytest.approx(printed, rel=1e-14)
    # χ and β individually do not change the estimate (odd integrands on a symmetric rod)
    base = theory.rod_swim_speed_estimate(RodShape(aspect_ratio=4.0))
    assert theory.rod_swim_speed_estimate(RodShape(aspect_ratio=4.0, chi=-1.0)) == pytest.approx(base, rel=1e-12)
    assert theory.rod_swim_speed_estimate(RodShape(aspect_ratio=4.0, beta=2.0)) == pytest.approx(base, rel=1e-12)


def test_peclet_number():
    eta, R, v0 = 16.05, 3.0, 0.2 / 3 * 1.15
    dt = 1.0 / (6 * math.pi * eta * R)
    assert theory.translational_diffusion(R, eta) == pytest.approx(dt)
    assert theory.peclet_number(R, v0, eta) == pytest.approx(R * v0 / dt)


def _rod_surface_points(shape, n, g):
    """Random points on the union surface: pick a sphere, a point on it, keep if exposed."""
    k = torch.randint(0, shape.n_spheres, (n,), generator=g)
    s = shape.offsets(torch.float64)[k]
    u = _unit(torch.randn(n, 3, generator=g, dtype=torch.float64))
    p = torch.stack([s, torch.zeros_like(s), torch.zeros_like(s)], 1) + shape.radius * u
    d2 = ((p[:, None, :] - torch.stack([shape.offsets(torch.float64), torch.zeros(shape.n_spheres, dtype=torch.float64),
                                        torch.zeros(shape.n_spheres, dtype=torch.float64)], 1)[None]) ** 2).sum(-1)
    exposed = d2.min(1).values >= shape.radius ** 2 * (1 - 1e-12)
    return p[exposed], k[exposed]


def _mirror(p):
    q = p.clone()
    q[..., 0] = -q[..., 0]
    return q


def test_rod_slip_uses_owning_sphere_and_envelope():
    sh = RodShape(aspect_ratio=4.0, chi=0.5, beta=-0.4)
    g = torch.Generator().manual_seed(2)
    p, k = _rod_surface_points(sh, 4000, g)
    e = torch.tensor([1.0, 0, 0], dtype=torch.float64)
    c = torch.zeros(3, dtype=torch.float64)
    v = rod_surface_slip(p, c, e, sh)
    ck = torch.stack([sh.offsets(torch.float64)[k], torch.zeros(len(k), dtype=torch.float64),
                      torch.zeros(len(k), dtype=torch.float64)], 1)
    ref = sphere_slip(_unit(p - ck), e, sh.B1, sh.beta) * rod_envelope(p[:, 0], sh.chi, sh.length)[:, None]
    assert torch.allclose(v, ref, atol=1e-15)
    # translated, rotated rod in a periodic box: same slip in the rotated frame
    rot = torch.tensor([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=torch.float64)
    centre = torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64)
    box = (40.0, 40.0, 40.0)
    q = p @ rot.T + centre + torch.tensor([0.0, 40.0, 0.0], dtype=torch.float64)   # one image away
    v2 = rod_surface_slip(q, centre, e @ rot.T, sh, box=box)
    assert torch.allclose(v2, v @ rot.T, atol=1e-14)


def test_chi_zero_is_head_tail_symmetric_and_chi_sign_flips():
    g = torch.Generator().manual_seed(3)
    e = torch.tensor([1.0, 0, 0], dtype=torch.float64)
    c = torch.zeros(3, dtype=torch.float64)
    sh0 = RodShape(aspect_ratio=4.0)
    p, _ = _rod_surface_points(sh0, 4000, g)
    v = rod_surface_slip(p, c, e, sh0)
    vm = rod_surface_slip(_mirror(p), c, e, sh0)
    # β = χ = 0: v(Px) = −P v(x) (mirror x → −x along the axis), so ê·v and |v| are even
    assert torch.allclose(vm, -_mirror(v), atol=1e-15)
    shp, shm = RodShape(aspect_ratio=4.0, chi=0.7), RodShape(aspect_ratio=4.0, chi=-0.7)
    vp = rod_surface_slip(p, c, e, shp)
    vmm = rod_surface_slip(_mirror(p), c, e, shm)
    # χ → −χ is the head-tail mirror image
    assert torch.allclose(vmm, -_mirror(vp), atol=1e-15)
    front = p[:, 0] > 0
    amp = lambda vv, m: vv[m].norm(dim=-1).mean()
    assert amp(vp, front) > 1.5 * amp(vp, ~front)      # puller: slip at the front
    vpush = rod_surface_slip(p, c, e, shm)
    assert amp(vpush, ~front) > 1.5 * amp(vpush, front)   # pusher: slip at the back
    # χ = ±1 leaves half of the rod (nearly) passive
    v1 = rod_surface_slip(p, c, e, RodShape(aspect_ratio=4.0, chi=-1.0))
    tip = p[:, 0] > 0.5 * sh0.length / 2
    assert v1[tip].norm(dim=-1).max() < 0.02 * sh0.B1


@pytest.mark.parametrize("dtype", (torch.float32, torch.float64))
def test_dtype_follows_input(dtype):
    sh = RodShape(aspect_ratio=2.5, chi=0.3)
    p = torch.tensor([[0.5, 3.0, 0.0]], dtype=dtype)      # equator of the sphere at s = d/2
    v = rod_surface_slip(p, torch.zeros(3, dtype=dtype), torch.tensor([1.0, 0, 0], dtype=dtype), sh)
    assert v.dtype == dtype
    f = 1 + 0.3 * math.tanh(10 * 0.5 / sh.length)
    assert torch.allclose(v.double(), torch.tensor([[-0.1 * f, 0, 0]], dtype=torch.float64), atol=1e-7)
