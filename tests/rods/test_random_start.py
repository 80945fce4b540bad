"""A random start at any area fraction (rods.placement: random): random sequential addition at
φ = 0.35 in an enlarged box, compressed to the box with the overlaps relaxed."""
import math

import pytest
import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape
from engine.rods.placement import place_rods, rod_pair_min_distance


def _min_distance(pl, shape, L):
    n = pl.n_rods
    ia, ib = torch.triu_indices(n, n, 1)
    return float(rod_pair_min_distance(pl.position[ia, :2], pl.axis[ia, :2], pl.position[ib, :2], pl.axis[ib, :2],
                                       shape.interaction_offsets(), L, L).min())


def test_dense_random_start_has_no_overlap_and_no_imprinted_order():
    shape = RodShape(n_spheres=10, radius=1.5, aspect_ratio=1.75)
    g = torch.Generator().manual_seed(3)
    L = 22.0
    pl = place_rods(shape, [L, L, 6], phi=0.77, generator=g, method="random")
    assert pl.method == "compressed" and pl.n_rods == round(0.77 * L * L / shape.midplane_area)
    assert _min_distance(pl, shape, L) >= 2 * shape.radius        # WCA contact distance, every pair
    assert torch.all(pl.position[:, 2] == 3.0) and torch.all(pl.axis[:, 2] == 0)
    theta = torch.atan2(pl.axis[:, 1], pl.axis[:, 0])
    # random in-plane axes: polar and nematic order of N random axes are ~ 1/sqrt(N) = 0.11
    polar = float(pl.axis[:, :2].mean(0).norm())
    nematic = float(torch.stack((torch.cos(2 * theta), torch.sin(2 * theta))).mean(1).norm())
    assert polar < 4 / math.sqrt(pl.n_rods) and nematic < 4 / math.sqrt(pl.n_rods)
    # the papers' lattice start, for contrast: perfect nematic order along x
    lat = place_rods(shape, [L, L, 6], phi=0.77, generator=torch.Generator().manual_seed(3))
    assert lat.method == "lattice" and torch.allclose(lat.axis[:, 0].abs(), torch.ones(lat.n_rods, dtype=lat.axis.dtype))


def test_random_start_that_jams_names_the_field():
    shape = RodShape(n_spheres=10, radius=1.5, aspect_ratio=3.25)
    with pytest.raises(InputError, match="rods.phi.*random start"):
        place_rods(shape, [22, 22, 6], phi=0.95, generator=torch.Generator().manual_seed(0), method="random")
    with pytest.raises(InputError, match="rods.placement"):
        place_rods(shape, [30, 30, 6], phi=0.3, method="spiral")
