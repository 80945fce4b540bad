"""Rods in the slit midplane at a target area fraction (paper 4, thesis L9485-L9492)."""
import pytest
import torch

from engine.core.errors import InputError
from engine.rods.geometry import RodShape
from engine.rods.placement import place_rods, rod_pair_min_distance


def _min_sphere_distance(pl, shape, box):
    n = pl.n_rods
    i, j = torch.triu_indices(n, n, offset=1)
    off = shape.interaction_offsets(pl.position.dtype)
    d = rod_pair_min_distance(pl.position[i, :2], pl.axis[i, :2], pl.position[j, :2], pl.axis[j, :2],
                              off, box[0], box[1])
    return d.min().item()


@pytest.mark.parametrize("alpha, phi", [(1.0, 0.3), (2.5, 0.4), (4.75, 0.35), (4.0, 0.6), (1.75, 0.75), (4.75, 0.85)])
def test_phi_reached_without_overlaps(alpha, phi):
    sh = RodShape(aspect_ratio=alpha)
    box = (120.0, 100.0, 18.0)
    pl = place_rods(sh, box, phi, generator=torch.Generator().manual_seed(21))
    assert pl.method == ("lattice" if phi >= 0.6 else "random")
    assert abs(pl.phi - phi) <= sh.midplane_area / (box[0] * box[1])      # within one rod
    assert pl.phi == pytest.approx(pl.n_rods * sh.midplane_area / (box[0] * box[1]))
    assert _min_sphere_distance(pl, sh, box) >= 2 * sh.radius * 0.99
    assert torch.all(pl.position[:, 2] == 9.0) and torch.all(pl.axis[:, 2] == 0)
    assert torch.allclose(pl.axis.norm(dim=1), torch.ones(pl.n_rods, dtype=torch.float64))
    if pl.method == "lattice":
        assert torch.all(pl.axis[:, 1] == 0)
        plus = (pl.axis[:, 0] > 0).sum().item()
        # random ± head/tail: binomial(N, 1/2) within 4 standard deviations
        assert abs(plus - pl.n_rods / 2) < 4 * (pl.n_rods / 4) ** 0.5
        assert 0 < plus < pl.n_rods
    else:
        ang = torch.atan2(pl.axis[:, 1], pl.axis[:, 0])
        # orientations spread over the circle: mean resultant length ~ 1/sqrt(N)
        assert pl.axis[:, :2].mean(0).norm() < 4 / pl.n_rods ** 0.5
        assert ang.std() > 1.0


def test_reproducible_from_seed():
    sh = RodShape(aspect_ratio=2.5)
    a = place_rods(sh, (80.0, 80.0, 18.0), 0.4, generator=torch.Generator().manual_seed(3))
    b = place_rods(sh, (80.0, 80.0, 18.0), 0.4, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a.position, b.position) and torch.equal(a.axis, b.axis)


@pytest.mark.parametrize("kw, field", [
    (dict(box=(100.0, 100.0, 5.0), phi=0.3), "box.cells[2]"),           # slit narrower than 2R
    (dict(box=(24.0, 100.0, 18.0), phi=0.3), "box.cells"),               # rod (l_S = 24) longer than the box
    (dict(box=(100.0, 100.0, 18.0), phi=0.95), "rods.phi"),              # above the lattice packing limit
    (dict(box=(100.0, 100.0, 18.0), phi=1.2), "rods.phi"),
    (dict(box=(100.0, 100.0, 18.0), phi=0.001), "rods.phi"),             # not a single rod
    (dict(box=(60.0, 60.0, 18.0), phi=0.58, max_candidates=20000), "rods.phi"),   # beyond random packing
])
def test_unreachable_targets_name_the_field(kw, field):
    sh = RodShape(aspect_ratio=4.0)
    with pytest.raises(InputError) as e:
        place_rods(sh, generator=torch.Generator().manual_seed(1), **kw)
    assert e.value.field == field
    assert "\n" not in str(e.value)
