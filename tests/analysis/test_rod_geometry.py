import numpy as np
import pytest

from analysis.geometry import RodGeometry, midplane_box


def test_aspect_ratio_and_length_of_the_papers():
    # α = 1 + 4.5 d/R for N_sq = 10 (physics.md section 2)
    for alpha, d_over_r in [(1.75, 1 / 6), (2.5, 1 / 3), (3.25, 1 / 2), (4.0, 2 / 3), (4.75, 5 / 6)]:
        g = RodGeometry.from_aspect_ratio(alpha)
        assert g.spacing / g.radius == pytest.approx(d_over_r)
        assert g.aspect_ratio == pytest.approx(alpha)
        assert g.length == pytest.approx(2 * g.radius * alpha)


@pytest.mark.parametrize("spacing", [0.5, 1.5, 2.5, 5.0])
def test_rod_area_is_the_union_of_discs(spacing):
    g = RodGeometry(n_spheres=10, radius=3.0, spacing=spacing)
    # midpoint-rule area of the union on a fine grid
    h = 0.02
    x = np.arange(-g.length / 2, g.length / 2, h) + h / 2
    y = np.arange(-3, 3, h) + h / 2
    X, Y = np.meshgrid(x, y)
    inside = np.zeros(X.shape, dtype=bool)
    for c in g.sphere_offsets:
        inside |= (X - c) ** 2 + Y ** 2 < 9.0
    assert g.area == pytest.approx(inside.sum() * h * h, rel=2e-3)


def test_sphere_positions_along_the_axis():
    g = RodGeometry(n_spheres=3, radius=1.0, spacing=1.0)
    s = g.sphere_positions(np.array([[1.0, 2.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(s, [[1, 1, 0], [1, 2, 0], [1, 3, 0]])


def test_bad_geometry_and_box():
    with pytest.raises(ValueError, match="spacing"):
        RodGeometry(spacing=7.0)
    with pytest.raises(ValueError, match="box edges"):
        midplane_box([10.0, -1.0])
    import freud
    with pytest.raises(ValueError, match="2D box"):
        midplane_box(freud.box.Box.cube(10))
