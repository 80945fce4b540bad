"""Local area fraction φ_loc of rods from a periodic Voronoi tessellation (paper II L8424-L8435).

The Voronoi tessellation of all sphere centres, with periodic images; a rod's cell is the
union of its spheres' cells (no longer convex) and φ_loc = A_rod / A_cell. P(φ_loc) is
narrow in the disordered state, bimodal for dynamic swarms and has one peak near 1 in a
single swarm (paper II L8450-L8510).

Cell areas: ``method="delaunay"`` (default) triangulates the sphere centres plus the
periodic images within a margin with scipy's qhull and sums, for every point, the signed
pieces (a, m_ab, O, m_ca) of its incident Delaunay triangles (O the circumcentre, m the edge
midpoints) -- exactly the area of its Voronoi cell. It is used instead of freud's periodic
Voronoi (voro++) because it is ~15 times faster on 10^4 spheres (0.03 s against 0.5 s on
one core), which the 1 s budget per snapshot needs; ``method="freud"`` uses
freud.locality.Voronoi, and the tests check that both agree.
"""
from __future__ import annotations

import freud
import numpy as np
from scipy.spatial import Delaunay

from .geometry import RodGeometry, in_plane, in_plane_unit, midplane_box


def periodic_voronoi_areas(box: freud.box.Box, points, margin=None) -> np.ndarray:
    """Voronoi cell areas of 2D points in the periodic box (points (N, 2) or (N, 3)).

    Periodic images within ``margin`` of the box are added; the margin grows until every
    circumcircle of a triangle touching a real point lies inside the padded region, which
    makes those triangles Delaunay triangles of the infinite periodic tiling.
    """
    box = midplane_box(box)
    p = in_plane(box, points)[:, :2]
    n = p.shape[0]
    lx, ly = box.Lx, box.Ly
    if margin is None:
        margin = 3.0 * np.sqrt(lx * ly / max(n, 1))
    while True:
        margin = min(margin, max(lx, ly))
        shifts = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=np.float64) * (lx, ly)
        images = (p[None, :, :] + shifts[:, None, :]).reshape(-1, 2)
        keep = (np.abs(images[:, 0]) < 0.5 * lx + margin) & (np.abs(images[:, 1]) < 0.5 * ly + margin)
        # real points first, so indices < n are the originals
        real = np.zeros(images.shape[0], dtype=bool)
        real[4 * n:5 * n] = True
        order = np.concatenate([np.flatnonzero(real), np.flatnonzero(keep & ~real)])
        pts = images[order]
        tri = Delaunay(pts)
        s = tri.simplices[np.any(tri.simplices < n, axis=1)]  # triangles touching a real point
        a, b, c = pts[s[:, 0]], pts[s[:, 1]], pts[s[:, 2]]
        ab, ac = b - a, c - a
        cross = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
        ab2, ac2 = (ab ** 2).sum(1), (ac ** 2).sum(1)
        flat = np.abs(cross) <= 1e-12 * (ab2 + ac2)
        if np.any(flat):
            # a flat triangle at a real point means the padding did not surround it
            margin *= 2.0
            if margin < 2 * max(lx, ly):
                continue
            raise ValueError("periodic_voronoi_areas: degenerate triangulation (coincident or collinear points)")
        # circumcentre O of every triangle, relative to a
        ox = (ac[:, 1] * ab2 - ab[:, 1] * ac2) / (2 * cross)
        oy = (ab[:, 0] * ac2 - ac[:, 0] * ab2) / (2 * cross)
        centre = a + np.stack([ox, oy], axis=1)
        ext = np.abs(centre) + np.sqrt(ox ** 2 + oy ** 2)[:, None]
        inside = (ext[:, 0] < 0.5 * lx + margin) & (ext[:, 1] < 0.5 * ly + margin)
        if np.all(inside) or margin >= max(lx, ly):
            break
        margin *= 2.0
    sign = np.sign(cross)
    areas = np.zeros(n)
    for k in range(3):
        ia, ib, ic = s[:, k], s[:, (k + 1) % 3], s[:, (k + 2) % 3]
        pa = pts[ia]
        m_ab = 0.5 * (pa + pts[ib]) - pa
        m_ca = 0.5 * (pa + pts[ic]) - pa
        o = centre - pa
        piece = 0.5 * sign * ((m_ab[:, 0] * o[:, 1] - m_ab[:, 1] * o[:, 0])
                              + (o[:, 0] * m_ca[:, 1] - o[:, 1] * m_ca[:, 0]))
        mine = ia < n
        areas += np.bincount(ia[mine], piece[mine], minlength=n)
    return areas


class LocalAreaFraction:
    """φ_loc = A_rod / A_cell of every rod, and the accumulated distribution P(φ_loc).

    Args:
        geometry: the rod shape (A_rod = :attr:`RodGeometry.area`).
        bins: histogram bins of P(φ_loc) on [0, phi_max].
        phi_max: upper end of the histogram (φ_loc can exceed 1 for overlapping rods).
        method: "delaunay" (default, see module docstring) or "freud".
    """

    def __init__(self, geometry: RodGeometry, bins: int = 50, phi_max: float = 1.2, method: str = "delaunay"):
        if method not in ("delaunay", "freud"):
            raise ValueError(f"LocalAreaFraction: method must be 'delaunay' or 'freud', got {method!r}")
        self.geometry, self.method = geometry, method
        self.bin_edges = np.linspace(0.0, phi_max, bins + 1)
        self._counts = np.zeros(bins)
        self._phi = None

    def compute(self, box, positions, orientations, reset=True):
        """φ_loc of one snapshot; added to the histogram unless reset. Returns self."""
        box = midplane_box(box)
        if reset:
            self._counts[:] = 0
        n_rods = np.asarray(positions).shape[0]
        axes = np.zeros((n_rods, 3))
        axes[:, :2] = in_plane_unit(orientations)
        spheres = in_plane(box, self.geometry.sphere_positions(positions, axes))
        if self.method == "freud":
            areas = freud.locality.Voronoi().compute((box, spheres)).volumes
        else:
            # voids next to rods are about a rod long: start the image padding at 2 l_S
            # (periodic_voronoi_areas widens it until the triangulation is verified)
            areas = periodic_voronoi_areas(box, spheres, margin=2.0 * self.geometry.length)
        self._cell = areas.reshape(n_rods, self.geometry.n_spheres).sum(axis=1)
        self._phi = self.geometry.area / self._cell
        self._counts += np.histogram(np.clip(self._phi, 0, self.bin_edges[-1] - 1e-12), self.bin_edges)[0]
        return self

    @property
    def cell_areas(self) -> np.ndarray:
        """(N_rods,) area of each rod's Voronoi cell (union of its spheres' cells)."""
        return self._cell

    @property
    def phi_loc(self) -> np.ndarray:
        """(N_rods,) local area fraction of the last snapshot."""
        return self._phi

    @property
    def bin_centers(self) -> np.ndarray:
        return 0.5 * (self.bin_edges[1:] + self.bin_edges[:-1])

    @property
    def histogram(self) -> np.ndarray:
        """Accumulated counts per bin."""
        return self._counts.copy()

    @property
    def distribution(self) -> np.ndarray:
        """P(φ_loc), normalised so that Σ P Δφ = 1."""
        total = self._counts.sum()
        return self._counts / (total * np.diff(self.bin_edges)) if total else self._counts.copy()
