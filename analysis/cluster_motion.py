"""How the largest cluster moves: drift of its centre, rotation about it, and membership turnover.

The thesis tells the single swarm ("stable in time", "continuous translational or rotational
motion", L8388-L8391, L8580-L8587) from the dynamic cluster (rods "join or leave constantly",
L9732-L9736) and the drifting from the static jammed cluster (L10180-L10192) by these motions.

:class:`LargestClusterMotion` works on consecutive snapshots, freud-style:
``compute(box_edges, times, positions, labels)`` with the cluster index of every rod per
snapshot (0 = the largest, :class:`analysis.clusters.RodClusters`). Velocities come from the
displacements between snapshots (minimum image), not from the instantaneous rod velocities, whose
thermal part would swamp the centre's motion of a cluster (it is averaged out over the interval).

Per pair of snapshots t, t+1, with A the members of the largest cluster at t:
- drift velocity V = mean over A of the displacements / Δt; ``drift_speeds`` = |V|;
- rotation Ω = Σ (r_i − r_c) × (u_i − V) / Σ |r_i − r_c|² about the centre r_c (the circular
  mean, periodic), the least-squares rigid rotation; ``rotation_speeds`` = |Ω| R_g, the speed of the
  rim at the radius of gyration R_g;
- ``membership_turnover`` per swim time: 1 − |A_t ∩ A_{t+k}| / |A_t ∪ A_{t+k}| over the lag of
  k snapshots nearest one ``time_unit`` (l_S / v0), divided by that lag in time units;
- ``turnover`` per swim time: the same Jaccard distance for the neighbourhood of every member
  (the rods whose centres lie within ``neighbour_radius``, l_S by default), averaged over the
  members. It sees rods leave and join, and also the rearrangements inside a cluster that spans
  the box, where membership is trivially constant; a rigidly translating or rotating swarm and a
  jammed cluster keep their neighbourhoods.
"""
from __future__ import annotations

import freud
import numpy as np


def _min_image(d, lengths):
    return d - lengths * np.round(d / lengths)


def periodic_centre(points, lengths):
    """Circular mean of ``points`` (N, 2) in a periodic box with edges ``lengths``."""
    angles = 2 * np.pi * points / lengths
    mean = np.arctan2(np.sin(angles).mean(axis=0), np.cos(angles).mean(axis=0))
    return np.mod(mean, 2 * np.pi) * lengths / (2 * np.pi)


class LargestClusterMotion:
    """Drift, rotation and membership turnover of the largest cluster (module docstring).

    Args:
        time_unit: the turnover lag (l_S / v0 for a swim time).
    """

    def __init__(self, time_unit: float, neighbour_radius: float):
        self.time_unit, self.neighbour_radius = float(time_unit), float(neighbour_radius)

    def compute(self, box_edges, times, positions, labels):
        """``positions`` (T, N, ≥2), ``labels`` (T, N) cluster index (0 = largest); returns self."""
        lengths = np.asarray(box_edges, dtype=np.float64)[:2]
        times = np.asarray(times, dtype=np.float64)
        pos = np.asarray(positions, dtype=np.float64)[..., :2]
        labels = np.asarray(labels)
        T, n = pos.shape[0], pos.shape[1]
        drift, rotation = np.full(max(T - 1, 0), np.nan), np.full(max(T - 1, 0), np.nan)
        for t in range(T - 1):
            a = labels[t] == 0
            if a.sum() < 2:
                continue
            dt = times[t + 1] - times[t]
            u = _min_image(pos[t + 1, a] - pos[t, a], lengths) / dt
            v = u.mean(axis=0)
            rel = _min_image(pos[t, a] - periodic_centre(pos[t, a], lengths), lengths)
            w = u - v
            r2 = (rel ** 2).sum(axis=1)
            omega = (rel[:, 0] * w[:, 1] - rel[:, 1] * w[:, 0]).sum() / r2.sum()
            drift[t] = np.hypot(*v)
            rotation[t] = abs(omega) * np.sqrt(r2.mean())
        self.drift_speeds, self.rotation_speeds = drift, rotation
        self.membership_turnover = self.turnover = np.full(0, np.nan)
        if T > 1:
            interval = float(np.median(np.diff(times)))
            k = max(1, int(round(self.time_unit / interval)))
            if T > k:
                box = freud.box.Box(Lx=lengths[0], Ly=lengths[1], is2D=True)
                neighbours = [self._neighbours(box, pos[t]) for t in range(T)]
                members, hoods = [], []
                for t in range(T - k):
                    lag = (times[t + k] - times[t]) / self.time_unit
                    a, b = labels[t] == 0, labels[t + k] == 0
                    members.append((1.0 - np.count_nonzero(a & b) / np.count_nonzero(a | b)) / lag)
                    (ka, da), (kb, db) = neighbours[t], neighbours[t + k]
                    shared = np.bincount(np.intersect1d(ka, kb, assume_unique=True) // n, minlength=n)
                    union = da + db - shared
                    keep = a & (union > 0)
                    j = 1.0 - shared[keep] / union[keep]
                    hoods.append(j.mean() / lag if j.size else np.nan)
                self.membership_turnover, self.turnover = np.array(members), np.array(hoods)
        return self

    def _neighbours(self, box, points):
        """The neighbour pairs of one snapshot as sorted keys i·N + j (centres within
        ``neighbour_radius``, minimum image, no self pairs) and each rod's count: sparse, so that
        memory grows with the pairs, not with N² per snapshot."""
        n = points.shape[0]
        p3 = np.zeros((n, 3))
        p3[:, :2] = points
        p3 = box.wrap(p3)
        nl = freud.locality.AABBQuery(box, p3).query(p3, dict(r_max=self.neighbour_radius, exclude_ii=True)).toNeighborList()
        i, j = np.asarray(nl.query_point_indices, dtype=np.int64), np.asarray(nl.point_indices, dtype=np.int64)
        return np.unique(i * n + j), np.bincount(i, minlength=n)
