"""Rod clusters: spheres of different rods closer than a cutoff join (paper II L8319-L8325).

The text says "Δx < 1.02R"; contact of two spheres is at 2R, so this is read as 1.02 times
the diameter (physics.md section 5) and kept a parameter. Cluster size N_c is counted in
rods; the cluster velocity is the instantaneous mean rod velocity over the cluster.
"""
from __future__ import annotations

import freud
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .geometry import RodGeometry, in_plane, in_plane_unit, midplane_box

#: cutoff in units of the sphere diameter 2R (paper II L8321, read as 1.02 × 2R)
DEFAULT_CUTOFF_DIAMETERS = 1.02


class RodClusters:
    """Clusters of rods connected by sphere–sphere distances below ``cutoff``.

    Args:
        geometry: the rod shape.
        cutoff: sphere centre-to-centre distance that joins two rods; default 1.02 × 2R.

    ``freud.cluster.Cluster`` clusters the sphere centres (periodic); a rod's spheres are closer
    than the cutoff to their neighbours on the rod, so each sphere cluster is a union of whole
    rods. For a cutoff below the sphere spacing the rods' graph of sphere contacts is split with
    scipy's connected components instead.
    """

    def __init__(self, geometry: RodGeometry, cutoff: float | None = None):
        self.geometry = geometry
        self.cutoff = DEFAULT_CUTOFF_DIAMETERS * 2 * geometry.radius if cutoff is None else float(cutoff)
        if not self.cutoff > 0:
            raise ValueError(f"RodClusters: cutoff must be > 0, got {cutoff}")

    def compute(self, box, positions, orientations, velocities=None):
        """Find the clusters of one snapshot; returns self.

        Args:
            box: periodic midplane box (freud 2D box or edges [Lx, Ly(, Lz)]).
            positions, orientations: (N, 3) rod centres of mass and unit axes.
            velocities: (N, 3) rod velocities, for :attr:`cluster_velocities`.
        """
        box = midplane_box(box)
        positions = np.asarray(positions, dtype=np.float64)
        n_rods, n_sq = positions.shape[0], self.geometry.n_spheres
        if self.cutoff >= 0.5 * min(box.Lx, box.Ly):
            raise ValueError(f"RodClusters: cutoff {self.cutoff} must be below half the box ({box.Lx} x {box.Ly})")
        axes = np.zeros((n_rods, 3))
        axes[:, :2] = in_plane_unit(orientations)
        spheres = in_plane(box, self.geometry.sphere_positions(positions, axes))
        if self.geometry.spacing < self.cutoff:
            # the spheres of one rod are chained closer than the cutoff, so freud's clusters of
            # sphere centres are the rod clusters (4.5-5x faster than a rod graph, same partition)
            cl = freud.cluster.Cluster()
            cl.compute((box, spheres), neighbors=dict(r_max=self.cutoff, exclude_ii=True))
            sphere_labels = cl.cluster_idx.reshape(n_rods, n_sq)
            labels = sphere_labels[:, 0]
            # dense labels 0..n-1 in order of first appearance over the rods
            _, labels = np.unique(labels, return_inverse=True)
            n_clusters = int(labels.max()) + 1 if n_rods else 0
        else:                                   # a cutoff below the sphere spacing: the rod graph
            nlist = freud.locality.AABBQuery(box, spheres).query(
                spheres, dict(r_max=self.cutoff, exclude_ii=True)).toNeighborList()
            rod_i = nlist.query_point_indices // n_sq
            rod_j = nlist.point_indices // n_sq
            other = rod_i != rod_j
            graph = coo_matrix((np.ones(int(other.sum()), dtype=np.int8), (rod_i[other], rod_j[other])),
                               shape=(n_rods, n_rods))
            n_clusters, labels = connected_components(graph, directed=False)
        sizes = np.bincount(labels, minlength=n_clusters)
        # relabel so that cluster 0 is the largest (stable for equal sizes)
        order = np.argsort(-sizes, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(n_clusters)
        self._cluster_idx = rank[labels]
        self._sizes = sizes[order]
        self._n_rods = n_rods
        e = axes[:, :2]
        self._polar = np.linalg.norm(np.stack([np.bincount(self._cluster_idx, e[:, c], n_clusters)
                                               for c in range(2)], axis=1), axis=1) / self._sizes
        if velocities is not None:
            v = np.asarray(velocities, dtype=np.float64)
            sums = np.stack([np.bincount(self._cluster_idx, v[:, c], n_clusters) for c in range(v.shape[1])], axis=1)
            self._velocities = sums / self._sizes[:, None]
        else:
            self._velocities = None
        return self

    @property
    def cluster_idx(self) -> np.ndarray:
        """(N_rods,) cluster index of every rod; cluster 0 is the largest."""
        return self._cluster_idx

    @property
    def num_clusters(self) -> int:
        return int(self._sizes.size)

    @property
    def cluster_sizes(self) -> np.ndarray:
        """(num_clusters,) sizes N_c in rods, largest first."""
        return self._sizes

    @property
    def largest_cluster_fraction(self) -> float:
        """max N_c / N_rods."""
        return float(self._sizes[0] / self._n_rods)

    @property
    def cluster_velocities(self) -> np.ndarray:
        """(num_clusters, 3) mean rod velocity per cluster (paper II L8324)."""
        if self._velocities is None:
            raise ValueError("RodClusters: compute(...) was called without velocities")
        return self._velocities

    @property
    def cluster_speeds(self) -> np.ndarray:
        """|v_c| of every cluster."""
        return np.linalg.norm(self.cluster_velocities, axis=1)

    @property
    def cluster_polar_order(self) -> np.ndarray:
        """|Σ ê| / N_c in the midplane for every cluster."""
        return self._polar
