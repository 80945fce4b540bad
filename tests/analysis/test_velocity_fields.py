import numpy as np
import pytest

from analysis.fields import CoarseGrainedVelocityField, spectral_vorticity
from rod_configurations import axes, rods


def test_single_rod_is_an_elliptic_gaussian(geometry):
    L = 100.0
    theta = np.pi / 6
    f = CoarseGrainedVelocityField(geometry, grid_spacing=1.0, min_weight=0.0).compute(
        [L, L], rods((0.5, 0.5)), axes([theta]), np.array([[1.0, 2.0, 0.0]]))
    X, Y = np.meshgrid(f.x, f.y)
    dx, dy = X - 0.5, Y - 0.5
    along = dx * np.cos(theta) + dy * np.sin(theta)
    across = -dx * np.sin(theta) + dy * np.cos(theta)
    q = (along / f.sigma_parallel) ** 2 + (across / f.sigma_perp) ** 2
    expected = np.where(q <= 9.0, np.exp(-0.5 * q), 0.0)
    np.testing.assert_allclose(f.weight, expected, atol=1e-12)
    assert f.sigma_parallel == pytest.approx(geometry.length / 2) and f.sigma_perp == geometry.radius
    # wherever the rod is felt the field is its velocity
    sel = f.velocity[f.weight > 0]
    np.testing.assert_allclose(sel, np.broadcast_to([1.0, 2.0], sel.shape))


def test_gaussians_wrap_across_the_boundary(geometry):
    L = 80.0
    f = CoarseGrainedVelocityField(geometry, grid_spacing=1.0, min_weight=0.0).compute(
        [L, L], rods((L / 2 - 0.5, 0.5)), axes([0.0]), np.array([[1.0, 0.0, 0.0]]))
    # the rod sits on grid column 79 (x = 39.5); column 0 (x = −39.5 ≡ 40.5) mirrors column 78
    assert f.weight[:, 79].max() == pytest.approx(1.0)
    np.testing.assert_allclose(f.weight[:, 0], f.weight[:, 78], atol=1e-12)
    np.testing.assert_allclose(f.weight[:, 9], f.weight[:, 69], atol=1e-12)
    assert f.weight.sum() == pytest.approx(2 * np.pi * f.sigma_parallel * f.sigma_perp * (1 - np.exp(-4.5)), rel=2e-3)


def test_spectral_vorticity_of_a_shear_wave():
    n, L = 64, 64.0
    x = (np.arange(n) + 0.5) * L / n
    X, Y = np.meshgrid(x, x)
    k = 2 * np.pi * 3 / L
    vx, vy = np.sin(k * Y), np.cos(2 * k * X)
    w = spectral_vorticity(vx, vy, L / n, L / n)
    np.testing.assert_allclose(w, -2 * k * np.sin(2 * k * X) - k * np.cos(k * Y), atol=1e-10)


def test_vorticity_of_a_rod_lattice_in_shear(geometry):
    # rods densely on a lattice with v_x = U sin(k y): the field is a smoothed shear wave,
    # ω = −∂_y v_x = −k × amplitude × cos(k y) with the amplitude measured from the field
    L = 120.0
    xs = np.arange(0, L, 2.0) - L / 2
    X, Y = np.meshgrid(xs, xs)
    p = np.zeros((X.size, 3))
    p[:, 0], p[:, 1] = X.ravel(), Y.ravel()
    k = 2 * np.pi / L
    v = np.zeros_like(p)
    v[:, 0] = np.sin(k * p[:, 1])
    f = CoarseGrainedVelocityField(geometry, grid_spacing=2.0).compute([L, L], p, axes(np.zeros(X.size)), v)
    vx = f.velocity[..., 0]
    amplitude = 2 * np.mean(vx * np.sin(k * f.y)[:, None])
    assert 0.8 < amplitude <= 1.0
    np.testing.assert_allclose(vx, np.broadcast_to(amplitude * np.sin(k * f.y)[:, None], vx.shape), atol=0.02)
    expected = np.broadcast_to(-k * amplitude * np.cos(k * f.y)[:, None], vx.shape)
    np.testing.assert_allclose(f.vorticity, expected, atol=0.05 * k)


def test_field_translates_with_the_configuration():
    from analysis.synthetic import dynamic_swarms
    tr = dynamic_swarms(n_frames=1)
    f = CoarseGrainedVelocityField(tr.geometry, grid_spacing=1.5)
    a = f.compute(tr.box, tr.positions[0], tr.orientations[0], tr.velocities[0])
    va, wa = a.velocity.copy(), a.vorticity.copy()
    shift = np.array([37, -61])  # grid points
    moved = tr.positions[0] + np.r_[shift * 1.5, 0.0]
    b = f.compute(tr.box, moved, tr.orientations[0], tr.velocities[0])
    np.testing.assert_allclose(b.velocity, np.roll(va, (shift[1], shift[0]), axis=(0, 1)), atol=1e-9)
    np.testing.assert_allclose(b.vorticity, np.roll(wa, (shift[1], shift[0]), axis=(0, 1)), atol=1e-9)
