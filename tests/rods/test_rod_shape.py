"""Rod geometry: exact union volume, midplane area and inertia against Monte-Carlo
integration (fixed seed, tolerance 4 standard errors) and against appendix B of paper 1."""
import math

import numpy as np
import pytest

from engine.core.errors import InputError
from engine.rods.geometry import RodShape

RHO0 = 10.0
ALPHAS_MC = (1.0, 1.75, 3.25, 4.75)


def _inside(shape, pts):
    """Brute-force union membership: distance to any sphere centre on the x axis < R."""
    s = np.array(shape.offsets_list)
    d2 = (pts[:, None, 0] - s[None, :]) ** 2 + (pts[:, None, 1:] ** 2).sum(-1)
    return (d2 < shape.radius ** 2).any(axis=1)


@pytest.mark.parametrize("alpha", ALPHAS_MC)
def test_volume_and_inertia_match_monte_carlo(alpha):
    sh = RodShape(aspect_ratio=alpha)
    R, half = sh.radius, sh.length / 2
    n = 400_000
    rng = np.random.default_rng(12345)
    pts = rng.uniform([-half, -R, -R], [half, R, R], size=(n, 3))
    vbox = 2 * half * (2 * R) ** 2
    ind = _inside(sh, pts).astype(float)

    def mc(g):
        y = ind * g
        return vbox * y.mean(), vbox * y.std() / math.sqrt(n)

    v, sv = mc(1.0)
    ipar, sipar = mc(RHO0 * (pts[:, 1] ** 2 + pts[:, 2] ** 2))
    iperp, siperp = mc(RHO0 * (pts[:, 0] ** 2 + pts[:, 2] ** 2))
    exact_perp, exact_par = sh.inertia(RHO0)
    assert abs(v - sh.volume) < 4 * sv
    assert abs(ipar - exact_par) < 4 * sipar
    assert abs(iperp - exact_perp) < 4 * siperp
    assert sh.mass(RHO0) == pytest.approx(RHO0 * sh.volume)


@pytest.mark.parametrize("alpha", ALPHAS_MC)
def test_midplane_area_matches_monte_carlo(alpha):
    sh = RodShape(aspect_ratio=alpha)
    R, half = sh.radius, sh.length / 2
    n = 400_000
    rng = np.random.default_rng(777)
    xy = rng.uniform([-half, -R], [half, R], size=(n, 2))
    pts = np.concatenate([xy, np.zeros((n, 1))], axis=1)
    p = _inside(sh, pts).mean()
    abox = 2 * half * 2 * R
    assert abs(abox * p - sh.midplane_area) < 4 * abox * math.sqrt(p * (1 - p) / n)


def test_sphere_limits():
    for sh in (RodShape(n_spheres=1), RodShape(aspect_ratio=1.0)):   # one sphere, 10 coincident
        R = sh.radius
        assert sh.volume == pytest.approx(4 / 3 * math.pi * R ** 3, rel=1e-14)
        assert sh.midplane_area == pytest.approx(math.pi * R ** 2, rel=1e-14)
        assert sh.surface_area == pytest.approx(4 * math.pi * R ** 2, rel=1e-14)
        ip, ia = sh.inertia(RHO0)
        assert ip == pytest.approx(0.4 * sh.mass(RHO0) * R ** 2, rel=1e-14)
        assert ia == pytest.approx(ip, rel=1e-14)


@pytest.mark.parametrize("alpha", (1.75, 2.5, 3.25, 4.0, 4.75))
def test_inertia_equals_appendix_B_steiner_assembly(alpha):
    """Eqs. (28)-(33) of paper 1 (thesis L5500-L5625) for even N_sq: middle segments
    h ∈ [−d/2, d/2], caps [−d/2, R]; Steiner shifts of the segment COMs."""
    sh = RodShape(aspect_ratio=alpha)
    R, d, n = sh.radius, sh.spacing, sh.n_spheres
    r0 = RHO0
    m = lambda a, b: r0 * math.pi * ((R * R * b - b ** 3 / 3) - (R * R * a - a ** 3 / 3))
    izz = lambda a, b: r0 * math.pi / 2 * ((R ** 4 * b - 2 * R * R * b ** 3 / 3 + b ** 5 / 5)
                                           - (R ** 4 * a - 2 * R * R * a ** 3 / 3 + a ** 5 / 5))
    ixx0 = lambda a, b: r0 * math.pi / 2 * ((R ** 4 * b / 2 + R * R * b ** 3 / 3 - 3 * b ** 5 / 10)
                                            - (R ** 4 * a / 2 + R * R * a ** 3 / 3 - 3 * a ** 5 / 10))
    zc = lambda a, b: r0 * math.pi / m(a, b) * ((R * R * b * b / 2 - b ** 4 / 4) - (R * R * a * a / 2 - a ** 4 / 4))
    m_mid, m_cap = m(-d / 2, d / 2), m(-d / 2, R)
    zcap = zc(-d / 2, R)
    i_mid_xx = ixx0(-d / 2, d / 2)
    i_cap_xx = ixx0(-d / 2, R) - m_cap * zcap ** 2            # Steiner to the cap COM
    i_rod_zz = 2 * izz(-d / 2, R) + (n - 2) * izz(-d / 2, d / 2)   # eq. (32)
    cap_com = (n - 1) / 2 * d + zcap
    i_rod_xx = 2 * (sum(i_mid_xx + m_mid * ((2 * i - 1) / 2 * d) ** 2 for i in range(1, n // 2))
                    + i_cap_xx + m_cap * cap_com ** 2)           # eq. (33)
    ip, ia = sh.inertia(RHO0)
    assert ia == pytest.approx(i_rod_zz, rel=1e-12)
    assert ip == pytest.approx(i_rod_xx, rel=1e-12)


def test_aspect_ratio_and_spacing():
    sh = RodShape(spacing=2.0)
    assert sh.aspect_ratio == pytest.approx(4.0)
    assert sh.length == pytest.approx(24.0)
    assert RodShape(aspect_ratio=4.75).spacing == pytest.approx(2.5)
    assert RodShape(spacing=2.0, aspect_ratio=4.0).spacing == 2.0
    assert sh.surface_area == pytest.approx(4 * math.pi * 9 * 4.0)   # eq. (36): 4πR²α
    assert sh.offsets_list[0] == pytest.approx(-9.0) and sh.offsets_list[-1] == pytest.approx(9.0)


@pytest.mark.parametrize("kw, field", [
    (dict(spacing=2.6), "rods.spacing"),            # d > 0.85 R
    (dict(spacing=-1.0), "rods.spacing"),
    (dict(), "rods.spacing"),                       # neither d nor α for 10 spheres
    (dict(aspect_ratio=5.0), "rods.aspect_ratio"),  # implies d > 0.85 R
    (dict(aspect_ratio=0.9), "rods.aspect_ratio"),
    (dict(spacing=1.0, aspect_ratio=4.0), "rods.aspect_ratio"),
    (dict(spacing=1.0, chi=1.5), "rods.chi"),
    (dict(spacing=1.0, radius=0.0), "rods.radius"),
    (dict(spacing=1.0, n_spheres=0), "rods.n_spheres"),
    (dict(spacing=1.0, n_spheres=2.5), "rods.n_spheres"),
    (dict(spacing=1.0, B1=float("nan")), "rods.B1"),
])
def test_bad_shape_names_field(kw, field):
    with pytest.raises(InputError) as err:
        RodShape(**kw)
    assert err.value.field == field
    assert "\n" not in str(err.value)
