"""Coarse-grained velocity and vorticity fields of the rods (paper 4 L9700-L9710, L9866-L9872).

Each rod is an elliptic Gaussian with standard deviations σ∥ along ê and σ⊥ across,
matching the rod's shape; a grid point gets the average rod velocity weighted by the
Gaussians, v(x) = Σ_i w_i(x) v_i / Σ_i w_i(x) (thesis L9869). The vorticity
ω = (∇ × v)_z = ∂_x v_y − ∂_y v_x is taken by FFT, which obeys the periodic boundaries
(thesis L9708).
"""
from __future__ import annotations

import numpy as np

from .geometry import RodGeometry, in_plane, in_plane_unit, midplane_box


def spectral_vorticity(vx, vy, dx, dy) -> np.ndarray:
    """ω = ∂_x v_y − ∂_y v_x of periodic fields indexed [iy, ix], by FFT."""
    ny, nx = vx.shape
    kx = 2 * np.pi * np.fft.fftfreq(nx, dx)
    ky = 2 * np.pi * np.fft.fftfreq(ny, dy)
    if nx % 2 == 0:
        kx[nx // 2] = 0.0  # the Nyquist mode has no well-defined odd derivative
    if ny % 2 == 0:
        ky[ny // 2] = 0.0
    w = 1j * kx[None, :] * np.fft.fft2(vy) - 1j * ky[:, None] * np.fft.fft2(vx)
    return np.fft.ifft2(w).real


class CoarseGrainedVelocityField:
    """Velocity field v(x, y) and vorticity ω(x, y) from rod velocities on a regular grid.

    Args:
        geometry: rod shape; defaults σ∥ = l_S/2, σ⊥ = R (half length, half width).
        grid_spacing: target grid spacing (a0); the grid has round(L / spacing) points.
        sigma_parallel, sigma_perp: override the Gaussian widths.
        truncate: Gaussians are cut at ``truncate`` standard deviations.
        min_weight: where Σ w < min_weight (no rod nearby) the velocity is set to 0.
    """

    def __init__(self, geometry: RodGeometry, grid_spacing: float = 2.0, sigma_parallel=None,
                 sigma_perp=None, truncate: float = 3.0, min_weight: float = 1e-3):
        self.geometry = geometry
        self.grid_spacing = float(grid_spacing)
        self.sigma_parallel = 0.5 * geometry.length if sigma_parallel is None else float(sigma_parallel)
        self.sigma_perp = geometry.radius if sigma_perp is None else float(sigma_perp)
        self.truncate, self.min_weight = float(truncate), float(min_weight)
        if min(self.grid_spacing, self.sigma_parallel, self.sigma_perp, self.truncate) <= 0:
            raise ValueError("CoarseGrainedVelocityField: spacing, widths and truncate must be > 0")

    def compute(self, box, positions, orientations, velocities):
        """Build the fields of one snapshot; returns self."""
        box = midplane_box(box)
        p = in_plane(box, positions)[:, :2]
        e = in_plane_unit(orientations)
        v = np.asarray(velocities, dtype=np.float64)[:, :2]
        nx = max(2, int(round(box.Lx / self.grid_spacing)))
        ny = max(2, int(round(box.Ly / self.grid_spacing)))
        dx, dy = box.Lx / nx, box.Ly / ny
        reach = self.truncate * max(self.sigma_parallel, self.sigma_perp)
        hx, hy = int(np.ceil(reach / dx)), int(np.ceil(reach / dy))
        if 2 * hx + 1 > nx or 2 * hy + 1 > ny:
            raise ValueError("CoarseGrainedVelocityField: the Gaussians are wider than the box")
        # grid point (ix, iy) sits at (-L/2 + (i + 1/2) d); patch of (2h+1)^2 points per rod
        ix0 = np.floor((p[:, 0] + 0.5 * box.Lx) / dx).astype(np.int64)
        iy0 = np.floor((p[:, 1] + 0.5 * box.Ly) / dy).astype(np.int64)
        ox, oy = np.arange(-hx, hx + 1), np.arange(-hy, hy + 1)
        ix = ix0[:, None, None] + ox[None, None, :]
        iy = iy0[:, None, None] + oy[None, :, None]
        rx = -0.5 * box.Lx + (ix + 0.5) * dx - p[:, 0, None, None]
        ry = -0.5 * box.Ly + (iy + 0.5) * dy - p[:, 1, None, None]
        along = rx * e[:, 0, None, None] + ry * e[:, 1, None, None]
        across = -rx * e[:, 1, None, None] + ry * e[:, 0, None, None]
        w = np.exp(-0.5 * ((along / self.sigma_parallel) ** 2 + (across / self.sigma_perp) ** 2))
        w[(along / self.sigma_parallel) ** 2 + (across / self.sigma_perp) ** 2 > self.truncate ** 2] = 0.0
        flat = ((iy % ny) * nx + (ix % nx)).ravel()
        w_flat = w.ravel()
        size = nx * ny
        weight = np.bincount(flat, w_flat, size)
        wvx = np.bincount(flat, (w * v[:, 0, None, None]).ravel(), size)
        wvy = np.bincount(flat, (w * v[:, 1, None, None]).ravel(), size)
        ok = (weight > 0) & (weight >= self.min_weight)
        vx = np.where(ok, wvx / np.where(ok, weight, 1.0), 0.0).reshape(ny, nx)
        vy = np.where(ok, wvy / np.where(ok, weight, 1.0), 0.0).reshape(ny, nx)
        self._x = -0.5 * box.Lx + (np.arange(nx) + 0.5) * dx
        self._y = -0.5 * box.Ly + (np.arange(ny) + 0.5) * dy
        self._weight = weight.reshape(ny, nx)
        self._v = np.stack([vx, vy], axis=-1)
        self._omega = spectral_vorticity(vx, vy, dx, dy)
        return self

    @property
    def x(self) -> np.ndarray:
        """(nx,) grid x coordinates."""
        return self._x

    @property
    def y(self) -> np.ndarray:
        """(ny,) grid y coordinates."""
        return self._y

    @property
    def weight(self) -> np.ndarray:
        """(ny, nx) Σ_i w_i, the summed Gaussians."""
        return self._weight

    @property
    def velocity(self) -> np.ndarray:
        """(ny, nx, 2) weighted mean rod velocity."""
        return self._v

    @property
    def speed(self) -> np.ndarray:
        """(ny, nx) |v|."""
        return np.linalg.norm(self._v, axis=-1)

    @property
    def vorticity(self) -> np.ndarray:
        """(ny, nx) ω = ∂_x v_y − ∂_y v_x (spectral)."""
        return self._omega
