"""Geometry, mass and inertia of a squirmer rod (union of N_sq collinear equal spheres).

A rod is N_sq spheres of radius R whose centres lie on the rod axis ê at spacing d
(physics.md sec. 2; thesis L2201-L2380, paper 1 L3956, paper 4 L9202):

* length l_S = (N_sq − 1) d + 2R, aspect ratio α = l_S / (2R) = 1 + (N_sq − 1) d / (2R);
* sphere centres at axial offsets s_k = (k − (N_sq − 1)/2) d from the rod centre.

Exact integrals over the union. All spheres have the same radius, so at axial position s
the union's cross-section is the disk of the sphere with the *nearest* centre (it has the
largest radius sqrt(R² − (s − s_k)²)); the union therefore splits exactly along the axis
into Voronoi slabs: sphere k owns s − s_k ∈ [−d/2, d/2] (middle spheres) and the end
spheres own [−d/2, R] (outward). This holds for any overlap, next-nearest included (for
d < R every sphere overlaps its next-nearest neighbours, which changes nothing here). The
slab integrals are the closed forms of appendix B of paper 1, eqs. (28)-(31), thesis
L5453-L5600, assembled with Steiner's theorem for any N_sq (eqs. (32)-(33) are the same
sums written for even N_sq). The midplane section (a plane containing ê) is the 2D union of
disks, split the same way.

Units: a0 = 1; ``rho0 = m0 n0`` is passed in where a mass enters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import torch

from engine.core.errors import finite_number

from engine.core.errors import InputError

__all__ = ["RodShape", "MAX_SPACING_OVER_R", "nearest_sphere_index"]

# Largest spacing accepted, d <= 0.85 R. The papers stay at d <= 0.8-0.83 R so that the rod
# surface is smooth (paper 4, thesis L9215); α = 4.75 for N_sq = 10 is d = 5R/6.
MAX_SPACING_OVER_R = 0.85


_finite = finite_number


@dataclass
class RodShape:
    """Squirmer rod: ``n_spheres`` spheres of ``radius`` R at ``spacing`` d on the axis.

    Give either ``spacing`` d or ``aspect_ratio`` α (or both, consistent);
    α = 1 + (N_sq − 1) d / (2R). With neither, a single sphere (d = 0) is assumed only for
    ``n_spheres == 1``. ``chi`` is the pusher/puller envelope parameter (χ < 0 pusher,
    χ > 0 puller), ``B1`` the squirmer slip amplitude and ``beta`` the per-sphere squirmer
    parameter β (physics.md sec. 2). Invalid values raise :class:`InputError` naming
    ``rods.<field>``.
    """
    n_spheres: int = 10
    radius: float = 3.0
    spacing: Optional[float] = None
    aspect_ratio: Optional[float] = None
    chi: float = 0.0
    B1: float = 0.1
    beta: float = 0.0

    def __post_init__(self):
        self.validate()

    # -- validation ------------------------------------------------------------------
    def validate(self):
        n = self.n_spheres
        if isinstance(n, bool) or not _finite(n) or not float(n).is_integer() or int(n) < 1:
            raise InputError("rods.n_spheres", "a whole number >= 1", n)
        self.n_spheres = n = int(n)
        if not _finite(self.radius) or float(self.radius) <= 0:
            raise InputError("rods.radius", "a finite number > 0 (sphere radius R in a0)", self.radius)
        self.radius = R = float(self.radius)
        dmax = MAX_SPACING_OVER_R * R
        d = self.spacing
        if d is not None:
            if not _finite(d) or float(d) < 0 or float(d) > dmax * (1 + 1e-12):
                raise InputError("rods.spacing", f"a number in [0, 0.85 R] = [0, {dmax:g}] "
                                 "(larger spacings leave a corrugated rod surface)", d)
            d = float(d)
        a = self.aspect_ratio
        if a is not None:
            amax = 1.0 + (n - 1) * dmax / (2 * R)
            if not _finite(a) or float(a) < 1.0 or float(a) > amax * (1 + 1e-12):
                raise InputError("rods.aspect_ratio",
                                 f"a number in [1, {amax:g}] for {n} spheres (spacing d <= 0.85 R)", a)
            a = float(a)
            if n == 1:
                if a != 1.0:
                    raise InputError("rods.aspect_ratio", "1 for a single sphere (n_spheres = 1)", a)
                d_a = 0.0
            else:
                d_a = (a - 1.0) * 2 * R / (n - 1)
            if d is not None and abs(d_a - d) > 1e-9 * max(R, 1.0):
                raise InputError("rods.aspect_ratio",
                                 f"consistent with rods.spacing = {d:g} (α = {1 + (n - 1) * d / (2 * R):g}), "
                                 "or give only one of them", a)
            d = d_a
        if d is None:
            if n != 1:
                raise InputError("rods.spacing", "given (or rods.aspect_ratio) for a rod of "
                                 f"{n} spheres", None)
            d = 0.0
        self.spacing = d
        self.aspect_ratio = 1.0 + (n - 1) * d / (2 * R)
        if not _finite(self.chi) or not -1.0 <= float(self.chi) <= 1.0:
            raise InputError("rods.chi", "a number in [-1, 1] (χ < 0 pusher, χ > 0 puller)", self.chi)
        self.chi = float(self.chi)
        if not _finite(self.B1):
            raise InputError("rods.B1", "a finite number (slip amplitude B1)", self.B1)
        self.B1 = float(self.B1)
        if not _finite(self.beta):
            raise InputError("rods.beta", "a finite number (squirmer parameter β)", self.beta)
        self.beta = float(self.beta)

    # -- simple geometry -------------------------------------------------------------
    @property
    def length(self) -> float:
        """Rod length l_S = (N_sq − 1) d + 2R (physics.md sec. 2, thesis L9210)."""
        return (self.n_spheres - 1) * self.spacing + 2.0 * self.radius

    @property
    def half_span(self) -> float:
        """Distance of the end-sphere centres from the rod centre, (N_sq − 1) d / 2."""
        return 0.5 * self.length - self.radius

    @property
    def capsule(self):
        """The capsule around the union of spheres (the cylinder of radius R on the axis segment
        +- half_span and two end hemispheres): (volume, fraction of it that is the cylinder)."""
        R = self.radius
        v_cyl = math.pi * R * R * 2.0 * self.half_span
        volume = v_cyl + 4.0 / 3.0 * math.pi * R ** 3
        return volume, v_cyl / volume

    @property
    def offsets_list(self) -> list:
        """Axial offsets s_k = (k − (N_sq − 1)/2) d of the sphere centres (python floats)."""
        n, d = self.n_spheres, self.spacing
        return [(k - 0.5 * (n - 1)) * d for k in range(n)]

    def offsets(self, dtype=torch.float64, device=None) -> torch.Tensor:
        """Axial offsets s_k of the sphere centres from the rod centre, shape (N_sq,)."""
        return torch.tensor(self.offsets_list, dtype=dtype, device=device)

    def interaction_offsets(self, dtype=torch.float64, device=None) -> torch.Tensor:
        """Offsets of the *distinct* sphere centres (d = 0 collapses the rod to one sphere),
        used for the steric spheres so that a d = 0 rod repels like one sphere."""
        if self.spacing == 0.0:
            return torch.zeros(1, dtype=dtype, device=device)
        return self.offsets(dtype, device)

    def _slabs(self):
        """Voronoi slabs of the union along the axis: list of (s_k, z_lo, z_hi) with z the
        axial coordinate relative to sphere centre k."""
        n, d, R = self.n_spheres, self.spacing, self.radius
        out = []
        for k, s in enumerate(self.offsets_list):
            lo = -R if k == 0 else -0.5 * d
            hi = R if k == n - 1 else 0.5 * d
            if hi > lo:
                out.append((s, lo, hi))
        return out

    # -- exact integrals (appendix B of paper 1, thesis L5453-L5600) ----------------------
    @property
    def volume(self) -> float:
        """Exact volume of the union of spheres, V = Σ_k π[R² z − z³/3]_{lo}^{hi}."""
        R2 = self.radius ** 2
        # eq. (28), thesis L5500: m = ρ0 π [R² z − z³/3]_{h_min}^{h_max}
        f = lambda z: math.pi * (R2 * z - z ** 3 / 3.0)
        return sum(f(hi) - f(lo) for _, lo, hi in self._slabs())

    @property
    def surface_area(self) -> float:
        """Exposed (outer) surface of the union; each slab is a spherical zone of area
        2πR (z_hi − z_lo) (Archimedes), so S_rod = 4πR² α (eq. (36), thesis L5680)."""
        R = self.radius
        return sum(2 * math.pi * R * (hi - lo) for _, lo, hi in self._slabs())

    @property
    def midplane_area(self) -> float:
        """Exact area A_rod of the rod's midplane section (2D union of disks of radius R):
        Σ_k [z sqrt(R² − z²) + R² asin(z/R)]_{lo}^{hi} (the same Voronoi split in 2D).
        This is the A_rod of the area fraction φ = N A_rod / (Lx Ly) (paper 4, thesis L9488)."""
        R = self.radius
        f = lambda z: z * math.sqrt(max(R * R - z * z, 0.0)) + R * R * math.asin(max(-1.0, min(1.0, z / R)))
        return sum(f(hi) - f(lo) for _, lo, hi in self._slabs())

    def mass(self, rho0: float) -> float:
        """Rod mass M = ρ0 V, ρ0 = m0 n0 the fluid mass density (physics.md sec. 2)."""
        return float(rho0) * self.volume

    def inertia(self, rho0: float):
        """Principal moments of inertia about the centre of mass, ``(I_perp, I_par)``.

        Per slab (z from the sphere centre, eqs. (29)-(31), thesis L5510-L5560):
        I_zz = (π ρ0/2) [R⁴ z − 2R² z³/3 + z⁵/5]  (about the axis, ∫ ½ r(z)² dm),
        I_xx' = π ρ0 [R⁴ z/4 + R² z³/6 − 3 z⁵/20]  (⊥ axis through the sphere centre,
        ∫ (¼ r(z)² + z²) dm), first moment π ρ0 [R² z²/2 − z⁴/4]. Steiner shifts each slab
        from its sphere centre to the rod centre (eqs. (32)-(33), thesis L5590-L5625):
        I_perp = Σ_k [I_xx'_k + 2 s_k m z̄_k + m_k s_k²] (exact: ∫(z + s_k)² dm), and the
        rod centre is the centre of mass by symmetry.
        """
        rho0 = float(rho0)
        R = self.radius
        R2, R4 = R * R, R ** 4
        izz = lambda z: 0.5 * math.pi * (R4 * z - 2.0 * R2 * z ** 3 / 3.0 + z ** 5 / 5.0)
        ixx = lambda z: math.pi * (R4 * z / 4.0 + R2 * z ** 3 / 6.0 - 3.0 * z ** 5 / 20.0)
        m1 = lambda z: math.pi * (R2 * z * z / 2.0 - z ** 4 / 4.0)
        m0 = lambda z: math.pi * (R2 * z - z ** 3 / 3.0)
        i_par = i_perp = 0.0
        for s, lo, hi in self._slabs():
            i_par += izz(hi) - izz(lo)
            i_perp += (ixx(hi) - ixx(lo)) + 2.0 * s * (m1(hi) - m1(lo)) + s * s * (m0(hi) - m0(lo))
        return rho0 * i_perp, rho0 * i_par


def norm3(x: torch.Tensor) -> torch.Tensor:
    """|x| over the last dimension of size 3, written out: torch's reduction over a length-3
    inner dimension was measured 10x slower (3.5 ms for 36k points)."""
    return torch.sqrt(dot3(x, x))


def dot3(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a . b over the last dimension of size 3, written out (see norm3; (a * b).sum(-1) was about
    5x slower for 15300 pairs, benchmarks/micro_kernels.py)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def min_image(d: torch.Tensor, box, periodic=None) -> torch.Tensor:
    """Minimum image of displacements d (..., k) in a box of k edge lengths: d_i - L_i round(d_i /
    L_i) in each periodic direction (`periodic[i]`; default: L_i is finite and positive, so that
    None, 0 or inf marks a bounded direction), d_i elsewhere. `box=None`: no wrapping. The
    engine's one minimum image for tensors of points; min_image_row and min_image_rows are its
    forms for the fused kernels' rows."""
    if box is None:
        return d
    out = d.clone()
    for i, L in enumerate(box):
        p = periodic[i] if periodic is not None else (L is not None and 0 < float(L) < float("inf"))
        if p:
            L = float(L)
            out[..., i] = d[..., i] - L * torch.round(d[..., i] / L)
    return out


def min_image_row(d: torch.Tensor, L: float, periodic: bool) -> torch.Tensor:
    """Minimum image of one row of separations along a direction of length L (unchanged where
    the direction is not periodic); the rows form of the fused kernels."""
    return d - L * torch.round(d * (1.0 / L)) if periodic else d


def nearest_sphere_index(s: torch.Tensor, shape: RodShape) -> torch.Tensor:
    """Index k of the sphere centre nearest to axial coordinate ``s`` (from the rod centre).

    Points of the union's surface belong to this sphere (Voronoi split, module docstring).
    """
    n = shape.n_spheres
    if n == 1 or shape.spacing == 0.0:
        return torch.zeros(s.shape, dtype=torch.long, device=s.device)
    k = torch.round(s / shape.spacing + 0.5 * (n - 1))
    return k.clamp(0, n - 1).long()


def min_image_rows(d0, d1, d2, L0: float, L1: float, L2: float, m0: float, m1: float, m2: float):
    """Minimum image of separation rows (m_i = 1.0 where direction i is periodic, else 0.0)."""
    return (d0 - m0 * L0 * torch.round(d0 * (1.0 / L0)), d1 - m1 * L1 * torch.round(d1 * (1.0 / L1)),
            d2 - m2 * L2 * torch.round(d2 * (1.0 / L2)))
