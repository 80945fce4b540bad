"""Polar and nematic order of rod axes in the midplane (swarms carry polar order, paper II L8402).

2D order parameters from the in-plane angles θ_i of ê_i:
polar P = |⟨e^{iθ}⟩| = |⟨ê⟩|, nematic S = |⟨e^{2iθ}⟩| (0 isotropic, 1 aligned).
freud.order.Nematic is not used: it builds the 3D Q tensor, whose S of rods isotropic
in a plane is 1/4 instead of 0.
"""
from __future__ import annotations

import numpy as np

from .geometry import in_plane_unit


class OrderParameters:
    """Polar and nematic order of one snapshot (``compute(orientations)`` returns self)."""

    def compute(self, orientations):
        e = in_plane_unit(orientations)
        z = e[:, 0] + 1j * e[:, 1]
        self._polar = np.mean(z)
        self._nematic = np.mean(z * z)
        return self

    @property
    def polar(self) -> float:
        """P = |⟨ê⟩|."""
        return float(abs(self._polar))

    @property
    def polar_direction(self) -> float:
        """Angle of ⟨ê⟩ (rad)."""
        return float(np.angle(self._polar))

    @property
    def nematic(self) -> float:
        """S = |⟨e^{2iθ}⟩|."""
        return float(abs(self._nematic))

    @property
    def director(self) -> float:
        """Angle of the nematic director (rad, in (−π/2, π/2])."""
        return float(0.5 * np.angle(self._nematic))
