import numpy as np
import pytest

from analysis.clusters import RodClusters
from rod_configurations import axes, rods

L = 100.0


def test_side_by_side_rods_join_across_the_periodic_boundary(geometry):
    # two rods along y at x = ±(L/2 − 3.05): sphere distance 6.1 < 1.02 × 6 through the boundary
    c = RodClusters(geometry).compute([L, L], rods((-L / 2 + 3.05, 0), (L / 2 - 3.05, 0)), axes([np.pi / 2] * 2))
    assert c.num_clusters == 1
    np.testing.assert_array_equal(c.cluster_sizes, [2])
    assert c.largest_cluster_fraction == 1.0


def test_gap_just_beyond_the_cutoff_separates(geometry):
    gap = 1.02 * 6 + 0.01
    c = RodClusters(geometry).compute([L, L], rods((-L / 2 + gap / 2, 0), (L / 2 - gap / 2, 0)), axes([np.pi / 2] * 2))
    assert c.num_clusters == 2
    c = RodClusters(geometry, cutoff=gap + 0.01).compute(
        [L, L], rods((-L / 2 + gap / 2, 0), (L / 2 - gap / 2, 0)), axes([np.pi / 2] * 2))
    assert c.num_clusters == 1


def test_head_to_tail_chain_wrapping_the_corner(geometry):
    # a chain of 4 rods along the diagonal through the corner (±L/2, ±L/2), plus a T-junction
    # rod touching the chain end, plus two isolated rods; sizes 5, 1, 1
    step = geometry.length + 0.05  # end spheres 6.05 apart
    u = np.array([1.0, 1.0]) / np.sqrt(2)
    corner = np.array([L / 2, L / 2])
    chain = [corner + (k - 1.5) * step * u for k in range(4)]
    end = corner + 1.5 * step * u
    t_rod = end + (geometry.length / 2 - geometry.radius) * u + (geometry.length / 2 + 3.02) * np.array([-u[1], u[0]])
    positions = rods(*chain, t_rod, (0.0, -20.0), (-20.0, 10.0))
    theta = [np.pi / 4] * 4 + [3 * np.pi / 4, 0.0, 0.0]
    c = RodClusters(geometry).compute([L, L], positions, axes(theta))
    np.testing.assert_array_equal(c.cluster_sizes, [5, 1, 1])
    assert len(set(c.cluster_idx[:5])) == 1


def test_cluster_velocity_is_mean_rod_velocity(geometry):
    positions = rods((0, 0), (6.05, 0), (30, 30))
    v = np.array([[1.0, 0, 0], [0.0, 1, 0], [5.0, 5, 0]])
    c = RodClusters(geometry).compute([L, L], positions, axes([np.pi / 2] * 3), v)
    np.testing.assert_allclose(c.cluster_velocities, [[0.5, 0.5, 0], [5, 5, 0]])
    np.testing.assert_allclose(c.cluster_polar_order, [1.0, 1.0])


def test_clusters_unchanged_by_translation_across_the_boundary(geometry):
    from analysis.synthetic import dynamic_swarms
    tr = dynamic_swarms(n_frames=1)
    c1 = RodClusters(tr.geometry).compute(tr.box, tr.positions[0], tr.orientations[0], tr.velocities[0])
    moved = tr.positions[0] + np.array([0.37, -0.61, 0.0]) * tr.box_edges
    c2 = RodClusters(tr.geometry).compute(tr.box, moved, tr.orientations[0], tr.velocities[0])
    np.testing.assert_array_equal(c1.cluster_sizes, c2.cluster_sizes)
    np.testing.assert_array_equal(c1.cluster_idx, c2.cluster_idx)
    np.testing.assert_allclose(c1.cluster_velocities, c2.cluster_velocities)


def test_cutoff_must_fit_the_box(geometry):
    with pytest.raises(ValueError, match="half the box"):
        RodClusters(geometry, cutoff=60).compute([L, L], rods((0, 0)), axes([0.0]))


def test_freud_sphere_clusters_equal_the_rod_graph():
    """freud.cluster.Cluster on the sphere centres gives the partition of the rod graph of
    sphere contacts (brute force over all sphere pairs, periodic minimum image)."""
    import numpy as np
    from scipy.sparse.csgraph import connected_components

    from analysis.clusters import RodClusters
    from analysis.geometry import in_plane_unit
    from analysis.synthetic import synthetic_trajectory
    for state in ("dynamic swarms", "disordered"):
        tr = synthetic_trajectory(state, n_frames=2)
        g, (Lx, Ly) = tr.geometry, tr.box_edges[:2]
        c = RodClusters(g).compute(tr.box, tr.positions[1], tr.orientations[1], tr.velocities[1])
        axes = np.zeros_like(tr.positions[1])
        axes[:, :2] = in_plane_unit(tr.orientations[1])
        s = g.sphere_positions(tr.positions[1], axes)[:, :2]
        d = s[:, None, :] - s[None, :, :]
        d -= np.array([Lx, Ly]) * np.round(d / np.array([Lx, Ly]))
        close = (d ** 2).sum(-1) < c.cutoff ** 2
        n, k = tr.n_rods, g.n_spheres
        rod_graph = close.reshape(n, k, n, k).any(axis=(1, 3))
        _, labels = connected_components(rod_graph, directed=False)
        ours = {tuple(np.flatnonzero(c.cluster_idx == i)) for i in range(c.num_clusters)}
        ref = {tuple(np.flatnonzero(labels == i)) for i in np.unique(labels)}
        assert ours == ref
