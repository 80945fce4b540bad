"""Figures in the papers' style: state diagram, P(φ_loc), C̃_v(R), E(k), snapshot, fields.

Every function draws on a given matplotlib Axes (or a new figure) and returns the Axes.
State markers follow paper II fig. 6 (thesis L8402-L8406): red circles disordered, green
circles dynamic swarms, black stars single swarm, black squares jammed cluster; paper 4
adds turbulent, dynamic cluster and the pullers' swarming (here blue triangles, purple diamonds
and orange pentagons).
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from .geometry import RodGeometry, in_plane, in_plane_unit, midplane_box
from .states import (DISORDERED, DYNAMIC_CLUSTER, DYNAMIC_SWARMS, JAMMED_CLUSTER, SINGLE_SWARM, SWARMING, TURBULENT,
                     UNDECIDED)

STATE_MARKERS = {
    DISORDERED: dict(marker="o", color="tab:red"),
    DYNAMIC_SWARMS: dict(marker="o", color="tab:green"),
    SINGLE_SWARM: dict(marker="*", color="black", markersize=11),
    JAMMED_CLUSTER: dict(marker="s", color="black"),
    TURBULENT: dict(marker="^", color="tab:blue"),
    DYNAMIC_CLUSTER: dict(marker="D", color="tab:purple"),
    SWARMING: dict(marker="p", color="tab:orange"),
    UNDECIDED: dict(marker="X", color="0.55"),
}


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 3.5), constrained_layout=True)
    return ax


def plot_state_diagram(table, x="phi", y="aspect_ratio", state="state", ax=None, confidence="confidence"):
    """One marker per grid point at (x, y) in the style of its state (papers: α over φ, or χ over
    φ). The legend, outside the axes, lists all seven states and `undecided` with fixed markers;
    with a ``confidence`` column the marker's opacity shows it (faint = low, NaN = half)."""
    from matplotlib.lines import Line2D
    ax = _axes(ax)
    conf = table[confidence].to_numpy(dtype=float) if confidence in table else np.full(len(table), np.nan)
    for (_, row), c in zip(table.iterrows(), conf):
        style = STATE_MARKERS.get(row[state], STATE_MARKERS[UNDECIDED])
        alpha = 0.5 if not np.isfinite(c) else 0.25 + 0.75 * float(np.clip(c, 0.0, 1.0))
        ax.plot([row[x]], [row[y]], linestyle="none", alpha=alpha, **{"markersize": 9, **style})
    labels = {"phi": "area fraction φ", "aspect_ratio": "aspect ratio α", "chi": "dipole strength χ"}
    ax.set_xlabel(labels.get(x, x))
    ax.set_ylabel(labels.get(y, y))
    handles = [Line2D([], [], linestyle="none", label=name, **{"markersize": 8, **style})
               for name, style in STATE_MARKERS.items()]
    ax.legend(handles=handles, fontsize="small", frameon=False, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              title="opacity: confidence", title_fontsize="x-small")
    return ax


def plot_phi_loc_distribution(bin_centers, distribution, label=None, ax=None):
    """P(φ_loc) against φ_loc (paper II fig. 7a)."""
    ax = _axes(ax)
    ax.plot(bin_centers, distribution, label=label)
    ax.set_xlim(0.0, 1.0)                  # φ_loc = A_rod / A_cell lies in (0, 1]
    ax.set_xlabel("local area fraction φ_loc")
    ax.set_ylabel("P(φ_loc)")
    if label is not None:
        ax.legend(frameon=False)
    return ax


def plot_velocity_correlation(r, c_v_normalized, rod_length, label=None, ax=None):
    """C̃_v against R / l_S with the zero line (paper 4 fig. 5)."""
    ax = _axes(ax)
    ax.plot(np.asarray(r) / rod_length, c_v_normalized, label=label)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("R / l_S")
    ax.set_ylabel("C̃_v(R)")
    if label is not None:
        ax.legend(frameon=False)
    return ax


def plot_power_spectrum(spectrum, label=None, ax=None):
    """E(k) against k / k_c on log-log axes over the whole k range, with the fitted power laws
    (paper 4 fig. 6). Negative values (finite runs) are drawn as |E| with open markers."""
    ax = _axes(ax)
    k, e = spectrum.k / spectrum.k_c, spectrum.spectrum
    positive, negative = e > 0, e < 0
    ax.loglog(k[positive], e[positive], label=label or "E(k)")
    if negative.any():
        ax.loglog(k[negative], -e[negative], "o", mfc="none", ms=3, color="0.5", label="|E(k)|, E < 0")
    for fit, style in ((spectrum.low_k_fit, "--"), (spectrum.high_k_fit, ":")):
        if np.isfinite(fit.exponent):
            kk = np.geomspace(fit.x_min, fit.x_max, 20)
            ax.loglog(kk / spectrum.k_c, fit.amplitude * kk ** fit.exponent, style, color="k",
                      label=f"fit k^{fit.exponent:.2f} (R² {fit.r_squared:.2f})")
    ax.axvline(1.0, color="0.7", lw=0.8)
    ax.axvline(0.2, color="0.85", lw=0.8, ls="--")
    ax.set_xlim(k.min(), k.max())
    # plain tick labels: a box of a few rod lengths spans about one decade of k, where the log
    # axis would label its minor ticks on top of each other
    from matplotlib.ticker import NullFormatter
    ticks = [t for t in (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20) if k.min() <= t <= k.max()]
    if len(ticks) >= 2:
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.set_xlabel("k / k_c   (k_c = 2π / l_S)")
    ax.set_ylabel("E(k)")
    ax.legend(frameon=False, fontsize="x-small")
    return ax


def plot_snapshot(box, positions, orientations, geometry: RodGeometry, ax=None, cmap="hsv"):
    """Rods as their union of spheres, in data units (so overlaps are real), each rod coloured
    by the in-plane angle of ê (paper 4 fig. 4a); periodic images at the box edges."""
    from matplotlib.collections import EllipseCollection
    ax = _axes(ax)
    box = midplane_box(box)
    e = in_plane_unit(orientations)
    axes3 = np.zeros((e.shape[0], 3))
    axes3[:, :2] = e
    centres = in_plane(box, geometry.sphere_positions(np.asarray(positions, dtype=np.float64), axes3))[:, :2]
    angle = np.repeat(np.mod(np.arctan2(e[:, 1], e[:, 0]), 2 * np.pi), geometry.n_spheres)
    L = np.array([box.Lx, box.Ly])
    shifts = [np.array([i, j]) * L for i in (-1, 0, 1) for j in (-1, 0, 1)]
    pts = np.concatenate([centres + s for s in shifts])
    ang = np.tile(angle, len(shifts))
    keep = np.all(np.abs(pts) < 0.5 * L + geometry.radius, axis=1)
    d = 2 * geometry.radius
    circles = EllipseCollection(np.full(keep.sum(), d), np.full(keep.sum(), d), np.zeros(keep.sum()), units="xy",
                                offsets=pts[keep], offset_transform=ax.transData, array=ang[keep], cmap=cmap,
                                norm=plt.Normalize(0, 2 * np.pi), linewidths=0)
    ax.add_collection(circles)
    ax.set_xlim(-0.5 * box.Lx, 0.5 * box.Lx)
    ax.set_ylim(-0.5 * box.Ly, 0.5 * box.Ly)
    ax.set_aspect("equal")
    ax.set_xlabel("x / a0")
    ax.set_ylabel("y / a0")
    ax.figure.colorbar(circles, ax=ax, label="orientation angle of ê")
    return ax


def plot_velocity_field(field, color="vorticity", ax=None, density=1.2):
    """Streamlines of a :class:`~analysis.fields.CoarseGrainedVelocityField`, coloured by
    vorticity ω or speed |v| (paper 4 fig. 4b, c)."""
    ax = _axes(ax)
    if color not in ("vorticity", "speed"):
        raise ValueError(f"color must be 'vorticity' or 'speed', got {color!r}")
    values = field.vorticity if color == "vorticity" else field.speed
    extent = [field.x[0], field.x[-1], field.y[0], field.y[-1]]
    limit = np.abs(values).max() or 1.0
    image = ax.imshow(values, origin="lower", extent=extent, cmap="RdBu_r" if color == "vorticity" else "viridis",
                      vmin=-limit if color == "vorticity" else 0.0, vmax=limit)
    ax.streamplot(field.x, field.y, field.velocity[..., 0], field.velocity[..., 1], color="k",
                  linewidth=0.6, density=density, arrowsize=0.6)
    ax.set_aspect("equal")
    ax.figure.colorbar(image, ax=ax, label="ω" if color == "vorticity" else "|v|")
    return ax
