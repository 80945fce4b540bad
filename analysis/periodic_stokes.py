"""Flow of a force dipole or a source dipole in a periodic box: the finite-size reference for
the multipole fits (analysis.multipoles, physics.md sec. 4), bulk and Hele-Shaw slit.

In an unbounded fluid a force dipole decays as u_r,2 ~ r^-2 and a source dipole as
u_r,1 ~ r^-3 (paper 1 eqs. (4)-(6), thesis L4085-L4140). A simulation box of size L is periodic:
the periodic images of the singularity add a flow that is not small at r ~ L/3, so a power law
fitted there is not the unbounded exponent. This module computes the same singularities in the
same periodic box exactly (spectral Stokes solution, zero mean flow as in a momentum-conserving
simulation), so that the fit can be repeated on the reference field over the same radii:

- force dipole: force density f = F e [g(x - a e/2) - g(x + a e/2)], g a Gaussian of width
  sigma; Stokes flow eta k^2 u_k = (1 - k k / k^2) f_k (k != 0);
- source dipole: mass source density s = q [g(x - a e/2) - g(x + a e/2)]; potential flow
  u = grad phi with lap phi = s, u_k = -i k s_k / k^2.

Hele-Shaw slit (`geometry="slit"`, height-averaged 2D flow in a periodic L x L square,
paper 1 eq. (9), thesis L4215): the height-averaged flow obeys Darcy's law, u = kappa (f - grad p)
with div u = 0, so u_k = (1 - k k / k^2) f_k for the force dipole (a potential flow decaying as
rho^-3 in mode 2), and u_k = -i k s_k / k^2 for the source dipole (rho^-2 in mode 1).

All use numpy's FFT on an n^3 (n^2) grid of the box; the radial field u_r(r, theta) about the
centre (bulk: axisymmetric, theta from e in [0, pi]; slit: phi from e in [0, 2 pi)) is averaged
on the grid points in the same bins as engine.observables.FlowField. Amplitudes are arbitrary
(F = q = eta = kappa = 1): only the r dependence is used.
"""
from __future__ import annotations

import numpy as np

from .multipoles import BulkMultipoles, SlitMultipoles

KINDS = ("force_dipole", "source_dipole")
MODE = {"force_dipole": 2, "source_dipole": 1}
GEOMETRIES = ("bulk", "slit")


class PeriodicDipoleFlow:
    """Force or source dipole along x at the centre of a periodic cube of side L.

    Args:
        kind: "force_dipole" or "source_dipole".
        box: side L of the periodic cube.
        grid: grid points per side (default: two per unit length, at least 32; one per unit
            under-resolves the Gaussian poles of width 1).
        separation: distance a of the two Gaussian poles (far field r >> a).
        width: Gaussian width sigma of each pole.
        geometry: "bulk" (periodic cube, Stokes) or "slit" (periodic square, height-averaged
            Hele-Shaw flow).
    """

    def __init__(self, kind: str, box: float, grid: int | None = None, separation: float = 2.0,
                 width: float = 1.0, geometry: str = "bulk"):
        if kind not in KINDS:
            raise ValueError(f"PeriodicDipoleFlow: kind must be one of {', '.join(KINDS)}, got {kind!r}")
        if geometry not in GEOMETRIES:
            raise ValueError(f"PeriodicDipoleFlow: geometry must be bulk or slit, got {geometry!r}")
        self.geometry = geometry
        self.kind, self.L = kind, float(box)
        self.n = int(grid or max(32, int(round(2 * self.L))))
        self.a, self.sigma = float(separation), float(width)

    def compute(self):
        """Velocity field on the grid (3, n, n, n) (slit: (2, n, n)), centred; returns self."""
        if self.geometry == "slit":
            return self._compute_slit()
        n, L = self.n, self.L
        h = L / n
        x = (np.arange(n) - n // 2) * h                       # centre at index n // 2
        X, Y, Z = np.meshgrid(x, x, x, indexing="ij")

        def gauss(cx):
            d2 = (X - cx) ** 2 + Y ** 2 + Z ** 2
            return np.exp(-0.5 * d2 / self.sigma ** 2) / (2 * np.pi * self.sigma ** 2) ** 1.5

        rho = gauss(0.5 * self.a) - gauss(-0.5 * self.a)      # pole density (+ ahead, - behind)
        k1 = 2 * np.pi * np.fft.fftfreq(n, d=h)
        KX, KY, KZ = np.meshgrid(k1, k1, k1, indexing="ij")
        k2 = KX ** 2 + KY ** 2 + KZ ** 2
        k2[0, 0, 0] = 1.0                                      # the k = 0 mode (mean flow) is set to 0
        r_k = np.fft.fftn(np.fft.ifftshift(rho))
        if self.kind == "force_dipole":
            fx = r_k                                           # force along e = x
            kf = KX * fx
            u_k = [(fx - KX * kf / k2) / k2, (-KY * kf / k2) / k2, (-KZ * kf / k2) / k2]
        else:
            u_k = [-1j * K * r_k / k2 for K in (KX, KY, KZ)]
        for c in u_k:
            c[0, 0, 0] = 0.0
        self._u = np.stack([np.fft.fftshift(np.real(np.fft.ifftn(c))) for c in u_k])
        self._x = np.stack((X, Y, Z))
        return self

    def _compute_slit(self):
        n, L = self.n, self.L
        h = L / n
        x = (np.arange(n) - n // 2) * h
        X, Y = np.meshgrid(x, x, indexing="ij")

        def gauss(cx):
            return np.exp(-0.5 * ((X - cx) ** 2 + Y ** 2) / self.sigma ** 2) / (2 * np.pi * self.sigma ** 2)

        r_k = np.fft.fftn(np.fft.ifftshift(gauss(0.5 * self.a) - gauss(-0.5 * self.a)))
        k1 = 2 * np.pi * np.fft.fftfreq(n, d=h)
        KX, KY = np.meshgrid(k1, k1, indexing="ij")
        k2 = KX ** 2 + KY ** 2
        k2[0, 0] = 1.0
        if self.kind == "force_dipole":      # Darcy: u = (1 - k k / k^2) f, f along e = x
            u_k = [r_k - KX * KX * r_k / k2, -KY * KX * r_k / k2]
        else:
            u_k = [-1j * K * r_k / k2 for K in (KX, KY)]
        for c in u_k:
            c[0, 0] = 0.0
        self._u = np.stack([np.fft.fftshift(np.real(np.fft.ifftn(c))) for c in u_k])
        self._x = np.stack((X, Y))
        return self

    @property
    def velocity(self) -> np.ndarray:
        return self._u

    def radial_field(self, r_max: float, bins_r: int = 40, bins_angle: int | None = None):
        """Radial velocity about the centre, averaged over the grid points in each bin: bulk
        u_r(r, theta) (theta from e = x in [0, pi], default 36 bins), slit u_rho(rho, phi) (phi
        in [0, 2 pi), default 48 bins). Returns (r centres, angle centres, u (bins_r,
        bins_angle)), NaN where empty."""
        slit = self.geometry == "slit"
        bins_angle = bins_angle or (48 if slit else 36)
        a_max = 2 * np.pi if slit else np.pi
        r = np.sqrt((self._x ** 2).sum(0))
        ok = (r > 0) & (r < r_max)
        rr = r[ok]
        ur = (self._u[:, ok] * self._x[:, ok]).sum(0) / rr
        if slit:
            th = np.remainder(np.arctan2(self._x[1][ok], self._x[0][ok]), 2 * np.pi)
        else:
            th = np.arccos(np.clip(self._x[0][ok] / rr, -1.0, 1.0))
        ir = np.minimum((rr * bins_r / r_max).astype(int), bins_r - 1)
        ia = np.minimum((th * bins_angle / a_max).astype(int), bins_angle - 1)
        k = ir * bins_angle + ia
        s = np.bincount(k, weights=ur, minlength=bins_r * bins_angle).reshape(bins_r, bins_angle)
        c = np.bincount(k, minlength=bins_r * bins_angle).reshape(bins_r, bins_angle)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(c > 0, s / np.maximum(c, 1), np.nan)
        return ((np.arange(bins_r) + 0.5) * r_max / bins_r, (np.arange(bins_angle) + 0.5) * a_max / bins_angle, u)

    def unit_amplitude(self) -> float:
        """Far-field amplitude of the unbounded singularity (F = q = eta = 1): u_r,2 = F a /
        (4 pi eta r^2) for the force dipole (u_r = F a (3 cos^2 - 1) / (8 pi eta r^2)), u_r,1 =
        q a / (2 pi r^3) for the source dipole (u = grad of -q a cos / (4 pi r^2))."""
        return self.a / (4 * np.pi) if self.kind == "force_dipole" else self.a / (2 * np.pi)

    def exponent(self, r_min: float, r_max: float, bins_r: int = 40, bins_angle: int | None = None,
                 field_r_max=None):
        """Free power-law exponent of |u_r,n| (n = 2 force dipole, 1 source dipole) over
        [r_min, r_max], binned as the simulation's flow field (radial bins up to field_r_max,
        default L/2). Returns (exponent, error)."""
        radius, angle, u = self.radial_field(field_r_max or 0.5 * self.L, bins_r, bins_angle)
        proj = (SlitMultipoles if self.geometry == "slit" else BulkMultipoles)(n_max=3).compute(
            radius, angle, np.nan_to_num(u))
        pl = proj.power_law(MODE[self.kind], r_min=r_min, r_max=r_max)
        return pl.exponent, pl.exponent_error
