import freud
import numpy as np
import pytest

from analysis.local_area_fraction import LocalAreaFraction, periodic_voronoi_areas
from rod_configurations import rod_lattice


@pytest.mark.parametrize("stagger", [False, True])
def test_perfect_rod_lattice(geometry, stagger):
    # every sphere cell is d × b, the rod cell N_sq d b: φ_loc = A_rod / (N_sq d b) = φ
    b = 6.5
    p, e, edges = rod_lattice(geometry, 6, 12, b, stagger=stagger)
    lf = LocalAreaFraction(geometry).compute(edges, p, e)
    expected = geometry.area / (geometry.n_spheres * geometry.spacing * b)
    np.testing.assert_allclose(lf.cell_areas, geometry.n_spheres * geometry.spacing * b, rtol=1e-9)
    np.testing.assert_allclose(lf.phi_loc, expected, rtol=1e-9)
    assert expected == pytest.approx(p.shape[0] * geometry.area / edges.prod())


def test_delaunay_areas_match_freud_voronoi():
    rng = np.random.default_rng(3)
    box = freud.box.Box.from_box([80.0, 50.0])
    for n in (7, 200, 3000):
        pts = np.zeros((n, 3))
        pts[:, :2] = rng.uniform(-0.5, 0.5, (n, 2)) * [80.0, 50.0]
        ours = periodic_voronoi_areas(box, pts)
        theirs = freud.locality.Voronoi().compute((box, pts)).volumes
        assert ours.sum() == pytest.approx(4000.0, rel=1e-12)
        # freud works in float32: agreement to its precision
        np.testing.assert_allclose(ours, theirs, rtol=2e-4, atol=1e-3)


def test_freud_method_agrees(geometry):
    from analysis.synthetic import dynamic_swarms
    tr = dynamic_swarms(n_frames=1)
    a = LocalAreaFraction(tr.geometry).compute(tr.box, tr.positions[0], tr.orientations[0])
    b = LocalAreaFraction(tr.geometry, method="freud").compute(tr.box, tr.positions[0], tr.orientations[0])
    np.testing.assert_allclose(a.phi_loc, b.phi_loc, rtol=1e-3)


def test_phi_loc_unchanged_by_translation_across_the_boundary():
    from analysis.synthetic import dynamic_swarms
    tr = dynamic_swarms(n_frames=1)
    lf = LocalAreaFraction(tr.geometry)
    a = lf.compute(tr.box, tr.positions[0], tr.orientations[0]).phi_loc.copy()
    moved = tr.positions[0] + np.array([0.43, 0.71, 0.0]) * tr.box_edges
    b = lf.compute(tr.box, moved, tr.orientations[0]).phi_loc
    np.testing.assert_allclose(a, b, rtol=1e-9)


def test_distribution_is_normalised_and_accumulates(geometry):
    p, e, edges = rod_lattice(geometry, 4, 8, 7.0)
    lf = LocalAreaFraction(geometry, bins=24, phi_max=1.2)
    lf.compute(edges, p, e)
    lf.compute(edges, p, e, reset=False)
    assert lf.histogram.sum() == 2 * p.shape[0]
    assert (lf.distribution * np.diff(lf.bin_edges)).sum() == pytest.approx(1.0)
    peak = lf.bin_centers[np.argmax(lf.distribution)]
    assert abs(peak - lf.phi_loc[0]) <= 0.05
