"""Configurations with known answers for the analysis tests (helpers, not tests)."""
import numpy as np

from analysis.geometry import RodGeometry

#: α = 3.25 rods of the papers: N_sq = 10, R = 3, d = R/2
PAPER_ROD = RodGeometry(n_spheres=10, radius=3.0, spacing=1.5)


def axes(theta):
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    e = np.zeros((theta.size, 3))
    e[:, 0], e[:, 1] = np.cos(theta), np.sin(theta)
    return e


def rods(*xy):
    p = np.zeros((len(xy), 3))
    p[:, :2] = xy
    return p


def rod_lattice(geometry, nx, ny, row_pitch, stagger=False):
    """Rods along x tiling the box with a uniform sphere lattice: axial pitch N_sq d, so every
    sphere's Voronoi cell is d × row_pitch; ``stagger`` shifts every other row by d/2."""
    pitch_x = geometry.n_spheres * geometry.spacing
    x = (np.arange(nx) + 0.5) * pitch_x
    y = (np.arange(ny) + 0.5) * row_pitch
    X, Y = np.meshgrid(x, y)
    if stagger:
        X = X + 0.5 * geometry.spacing * (np.arange(ny)[:, None] % 2)
    p = np.zeros((X.size, 3))
    p[:, 0], p[:, 1] = X.ravel(), Y.ravel()
    return p, axes(np.zeros(X.size)), np.array([nx * pitch_x, ny * row_pitch])
