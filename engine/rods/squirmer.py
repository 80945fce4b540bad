"""Squirmer surface slip of spheres and squirmer rods (vectorised torch, any device/dtype).

Sphere (physics.md sec. 2; thesis L2201-L2380, paper 4 eq. (1), thesis L9230):
    v_s(x̂) = B1 (1 + β ê·x̂) [(ê·x̂) x̂ − ê],
x̂ the unit vector from the sphere centre to the surface point, ê the swimming direction;
the sphere swims with v0 = 2/3 B1 (β < 0 pusher, β > 0 puller).

Rod: every sphere of the rod carries the slip with ê = rod axis; a point of the union's
surface belongs to the sphere whose centre is nearest (see ``engine.rods.geometry``). The
pusher/puller envelope multiplies the slip (paper 4, thesis L9300):
    f(x*·ê, χ) = 1 + χ tanh(10 x*·ê / l_S),
x* from the rod centre to the surface point (χ < 0 pusher, χ > 0 puller).

The slip is the fluid velocity at the surface *relative to the rigid body motion*
V + ω × (x − r); the bounce-back rule eq. (3.15), thesis L3225, adds the rigid part.
"""
from __future__ import annotations

import torch

from engine.rods.geometry import RodShape, dot3, min_image, nearest_sphere_index, norm3

__all__ = ["sphere_slip", "sphere_slip_rows", "rod_envelope", "rod_surface_slip", "rod_surface_slip_rows",
           "minimum_image"]


def sphere_slip(xhat: torch.Tensor, e: torch.Tensor, B1, beta=0.0) -> torch.Tensor:
    """Squirmer slip v_s = B1 (1 + β ê·x̂)[(ê·x̂) x̂ − ê] for (…, 3) tensors (broadcasting)."""
    xhat, e = torch.broadcast_tensors(xhat, e)
    return torch.stack(sphere_slip_rows(xhat.unbind(-1), e.unbind(-1), B1, beta), -1)


def sphere_slip_rows(xhat, e, B1, beta=0.0, envelope=1.0):
    """`sphere_slip` on 3 rows per vector (x̂, ê: sequences of 3 tensors), times `envelope`
    (the rod's pusher/puller factor, or 1): the form the fused kernels use."""
    c = xhat[0] * e[0] + xhat[1] * e[1] + xhat[2] * e[2]  # ê·x̂ = cos θ
    # physics.md sec. 2; paper 4 eq. (1), thesis L9230 (β = 0 there)
    amp = B1 * (1.0 + beta * c) * envelope
    return [amp * (c * xhat[k] - e[k]) for k in range(3)]


def rod_envelope(s: torch.Tensor, chi, length) -> torch.Tensor:
    """Pusher/puller envelope f(x*·ê, χ) = 1 + χ tanh(10 x*·ê / l_S), s = x*·ê."""
    # paper 4 sec. 2.1, thesis L9300; physics.md sec. 2
    return 1.0 + chi * torch.tanh(10.0 * s / length)


def minimum_image(dx: torch.Tensor, box) -> torch.Tensor:
    """Minimum-image displacement for periodic box lengths ``box`` (geometry.min_image: None, 0 or
    inf marks a non-periodic direction; ``box=None``: no wrapping)."""
    return min_image(dx, box)


def rod_surface_slip(points: torch.Tensor, rod_centre: torch.Tensor, e: torch.Tensor,
                     shape: RodShape, box=None) -> torch.Tensor:
    """Slip velocity (lab frame, rigid motion excluded) at surface points of rods.

    ``points`` (…, 3) lie on (or next to) the union surface of the rod with centre
    ``rod_centre`` and unit axis ``e`` (both broadcastable to ``points``). Each point is
    assigned to the sphere with the nearest centre, x̂ is taken from that centre (so points
    slightly off the surface, e.g. ghost-particle projections, get the slip of their radial
    projection), and the sphere slip is multiplied by the envelope f(x*·ê, χ).
    ``box``: periodic lengths for the minimum image of x − r (see :func:`minimum_image`).
    """
    x = minimum_image(points - rod_centre, box)          # x* from the rod centre
    x, e = torch.broadcast_tensors(x, e)
    return torch.stack(rod_surface_slip_rows(x.unbind(-1), e.unbind(-1), shape), -1)


def rod_surface_slip_rows(x, e, shape: RodShape):
    """`rod_surface_slip` on 3 rows per vector: x = x* (points from the rod centre, minimum image
    taken) and the unit axis e, sequences of 3 tensors; returns the 3 rows of the slip."""
    s = x[0] * e[0] + x[1] * e[1] + x[2] * e[2]          # x*·ê
    k = nearest_sphere_index(s, shape)
    n = shape.n_spheres
    sk = (k.to(s.dtype) - 0.5 * (n - 1)) * shape.spacing
    rel = [x[i] - sk * e[i] for i in range(3)]           # from the owning sphere centre
    inv = 1.0 / torch.sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).clamp_min(torch.finfo(s.dtype).tiny)
    env = rod_envelope(s, shape.chi, shape.length) if shape.chi != 0.0 else 1.0
    return sphere_slip_rows([r * inv for r in rel], e, shape.B1, shape.beta, env)
