"""Rod geometry and the periodic box of the midplane analyses.

A squirmer rod is ``n_spheres`` spheres of radius ``radius`` on a line with centre spacing
``spacing`` (physics.md section 2, thesis L2201-L2380, paper 4 L9202). Rods swim in the
midplane of the slit, so every analysis in this package is two-dimensional in (x, y) with
the box ``Lx x Ly`` periodic in both directions (physics.md section 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import freud
import numpy as np


@dataclass(frozen=True)
class RodGeometry:
    """Shape of one squirmer rod.

    Attributes:
        n_spheres: number of spheres N_sq (papers: 10).
        radius: sphere radius R (papers: 3).
        spacing: centre-to-centre distance d of neighbouring spheres.
    """

    n_spheres: int = 10
    radius: float = 3.0
    spacing: float = 1.5

    def __post_init__(self):
        if int(self.n_spheres) != self.n_spheres or self.n_spheres < 1:
            raise ValueError(f"RodGeometry: n_spheres must be a positive integer, got {self.n_spheres}")
        if not self.radius > 0:
            raise ValueError(f"RodGeometry: radius must be > 0, got {self.radius}")
        if self.n_spheres > 1 and not 0 < self.spacing < 2 * self.radius:
            raise ValueError(
                f"RodGeometry: spacing must lie in (0, 2R) = (0, {2 * self.radius}) so the "
                f"spheres overlap into one rod, got {self.spacing}")

    @classmethod
    def from_aspect_ratio(cls, aspect_ratio: float, n_spheres: int = 10, radius: float = 3.0):
        """Rod with α = l_S/(2R), l_S = (N_sq-1) d + 2R (physics.md section 2, thesis L2330)."""
        spacing = 2 * radius * (aspect_ratio - 1) / (n_spheres - 1)
        return cls(n_spheres=n_spheres, radius=radius, spacing=spacing)

    @property
    def length(self) -> float:
        """Rod length l_S = (N_sq - 1) d + 2R."""
        return (self.n_spheres - 1) * self.spacing + 2 * self.radius

    @property
    def aspect_ratio(self) -> float:
        """α = l_S / (2R)."""
        return self.length / (2 * self.radius)

    @property
    def area(self) -> float:
        """Midplane cross-section A_rod of the union of the spheres' discs.

        For equal discs on a line the part of disc k+1 covered by any earlier disc lies in
        disc k (distance to a point is convex along the line of centres), so the union is
        exactly N_sq π R² − (N_sq − 1) × lens(d), lens = area of two discs at distance d.
        """
        r, d = self.radius, self.spacing
        if self.n_spheres == 1:
            return np.pi * r * r
        lens = 2 * r * r * np.arccos(d / (2 * r)) - 0.5 * d * np.sqrt(4 * r * r - d * d)
        return self.n_spheres * np.pi * r * r - (self.n_spheres - 1) * lens

    @property
    def sphere_offsets(self) -> np.ndarray:
        """(k − (N_sq−1)/2) d for k = 0..N_sq−1: sphere centres along the axis from the COM."""
        return (np.arange(self.n_spheres) - 0.5 * (self.n_spheres - 1)) * self.spacing

    @property
    def wavenumber(self) -> float:
        """k_c = 2π / l_S, where activity injects energy (paper 4, thesis L9950)."""
        return 2 * np.pi / self.length

    def sphere_positions(self, positions, orientations) -> np.ndarray:
        """Sphere centres r_i + (k − (N_sq−1)/2) d ê_i, shape (N_rods * N_sq, 3), rod-major.

        Sphere ``k`` of rod ``i`` is row ``i * n_spheres + k``. Not wrapped into a box.
        """
        positions = np.asarray(positions, dtype=np.float64)
        orientations = np.asarray(orientations, dtype=np.float64)
        spheres = positions[:, None, :] + self.sphere_offsets[None, :, None] * orientations[:, None, :]
        return spheres.reshape(-1, positions.shape[1])


def midplane_box(box) -> freud.box.Box:
    """The explicit periodic 2D box ``Lx x Ly`` of the midplane analyses.

    Accepts a freud 2D box, or edges ``[Lx, Ly]`` / ``[Lx, Ly, Lz]`` (Lz, the slit height,
    is not periodic and is dropped). A freud 3D box is refused: its z would be treated as
    periodic, which the slit is not.
    """
    if isinstance(box, freud.box.Box):
        if not box.is2D:
            raise ValueError("midplane analyses need a 2D box; pass edges [Lx, Ly] or a 2D freud box")
        if box.xy != 0:
            raise ValueError("midplane analyses need an orthorhombic box (xy = 0)")
        return box
    edges = np.asarray(box, dtype=np.float64).ravel()
    if edges.size not in (2, 3) or not np.all(np.isfinite(edges[:2])) or np.any(edges[:2] <= 0):
        raise ValueError(f"box edges must be [Lx, Ly] or [Lx, Ly, Lz] with Lx, Ly > 0, got {edges}")
    return freud.box.Box.from_box([edges[0], edges[1]])


def in_plane(box: freud.box.Box, vectors) -> np.ndarray:
    """Points for freud: x, y wrapped into [-L/2, L/2) of the 2D box, z = 0 (freud needs z = 0 in 2D).

    Wrapped here in float64 (freud's own ``Box.wrap`` works in float32).
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    out = np.zeros((vectors.shape[0], 3))
    lengths = np.array([box.Lx, box.Ly])
    xy = vectors[:, :2]
    out[:, :2] = xy - lengths * np.floor(xy / lengths + 0.5)
    return out


def in_plane_unit(vectors) -> np.ndarray:
    """x, y components of ``vectors`` normalised to unit length (rod axes in the midplane)."""
    v = np.asarray(vectors, dtype=np.float64)[:, :2]
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("an orientation has no component in the midplane")
    return v / norm
