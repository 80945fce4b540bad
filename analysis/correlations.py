"""Pair and time correlations of rods (paper II L8519-L8560, paper 4 L9780-L9800, L10140).

- Velocity pair correlation, eq. (3) of paper 4 (thesis L9786):
  C_v(R) = ⟨Σ_{i≠j} v_i·v_j δ(|r_ij| − R)⟩ / ⟨Σ_{i≠j} δ(|r_ij| − R)⟩, normalised
  C̃_v = C_v / ⟨v_i²⟩ (thesis L9851).
- Orientational pair correlation ⟨ê_i·ê_j⟩(Δx) (paper II L8521).
- Orientational autocorrelation C_e(δt) = ⟨ê_i(t)·ê_i(t+δt)⟩ (paper 4 L10140).

The pair sums use freud.density.CorrelationFunction on the periodic box with the complex
value v_x + i v_y, whose Re(c_i c_j*) is v_i·v_j in the plane; a z component, if any, is
added with a second, real correlation. Time averages are ratios of accumulated sums, as in
eq. (3).
"""
from __future__ import annotations

import freud
import numpy as np

from .geometry import in_plane, midplane_box


def _default_r_max(box, r_max):
    half = 0.5 * min(box.Lx, box.Ly)
    if r_max is None:
        return half * (1 - 1e-9)
    if not 0 < r_max < half:
        raise ValueError(f"r_max must lie in (0, L/2) = (0, {half}) for the minimum image, got {r_max}")
    return float(r_max)


class _VectorPairCorrelation:
    """Accumulates Σ_{i≠j} a_i·a_j and pair counts in distance bins."""

    def __init__(self, bin_width: float = 1.0, r_max: float | None = None):
        if not bin_width > 0:
            raise ValueError(f"bin_width must be > 0, got {bin_width}")
        self.bin_width, self.r_max = float(bin_width), r_max
        self._sums = self._counts = None
        self._sq_sum, self._n_values = 0.0, 0

    def _accumulate(self, box, positions, vectors, reset):
        box = midplane_box(box)
        r_max = _default_r_max(box, self.r_max)
        bins = max(1, int(np.floor(r_max / self.bin_width)))
        r_max = bins * self.bin_width
        if reset or self._sums is None or self._sums.size != bins:
            self._sums, self._counts = np.zeros(bins), np.zeros(bins)
            self._sq_sum, self._n_values = 0.0, 0
            self._edges = np.linspace(0.0, r_max, bins + 1)
        points = in_plane(box, positions)
        a = np.asarray(vectors, dtype=np.float64)
        if a.shape != (points.shape[0], a.shape[1]) or a.shape[1] not in (2, 3):
            raise ValueError(f"vectors must be (N, 2) or (N, 3) for N = {points.shape[0]} positions, got {a.shape}")
        cf = freud.density.CorrelationFunction(bins=bins, r_max=r_max)
        cf.compute((box, points), a[:, 0] + 1j * a[:, 1])
        counts = np.asarray(cf.bin_counts, dtype=np.float64)
        sums = np.real(np.asarray(cf.correlation)) * counts
        if a.shape[1] == 3 and np.any(a[:, 2] != 0):
            cf.compute((box, points), a[:, 2].astype(np.complex128))
            sums += np.real(np.asarray(cf.correlation)) * counts
        self._sums += sums
        self._counts += counts
        self._sq_sum += float((a * a).sum())
        self._n_values += a.shape[0]

    @property
    def bin_edges(self) -> np.ndarray:
        return self._edges

    @property
    def bin_centers(self) -> np.ndarray:
        return 0.5 * (self._edges[1:] + self._edges[:-1])

    @property
    def pair_counts(self) -> np.ndarray:
        """Accumulated number of ordered pairs (i ≠ j) per bin."""
        return self._counts.copy()

    @property
    def pair_sums(self) -> np.ndarray:
        """Accumulated Σ a_i·a_j per bin (with :attr:`pair_counts`, to combine runs or blocks)."""
        return self._sums.copy()

    @property
    def correlation(self) -> np.ndarray:
        """Σ a_i·a_j / Σ pairs per bin; NaN where a bin has no pairs."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._counts > 0, self._sums / np.maximum(self._counts, 1), np.nan)

    @property
    def mean_square(self) -> float:
        """⟨a_i²⟩ over all rods and snapshots accumulated."""
        return self._sq_sum / self._n_values


class VelocityPairCorrelation(_VectorPairCorrelation):
    """C_v(R) of eq. (3), paper 4 (thesis L9786), and C̃_v = C_v / ⟨v²⟩.

    Args:
        bin_width: width of the distance bins (a0).
        r_max: largest distance; default just below half the shorter box edge.

    ``compute(box, positions, velocities, reset=True)`` adds one snapshot.
    """

    def compute(self, box, positions, velocities, reset=True):
        self._accumulate(box, positions, velocities, reset)
        return self

    @property
    def normalized(self) -> np.ndarray:
        """C̃_v(R) = C_v(R) / ⟨v_i²⟩ (thesis L9851)."""
        return self.correlation / self.mean_square


class OrientationalPairCorrelation(_VectorPairCorrelation):
    """⟨ê_i·ê_j⟩ as a function of the centre distance Δx (paper II L8521).

    ``compute(box, positions, orientations, reset=True)`` adds one snapshot.
    """

    def compute(self, box, positions, orientations, reset=True):
        self._accumulate(box, positions, orientations, reset)
        return self


def _time_autocorrelation(x: np.ndarray) -> np.ndarray:
    """Σ_c ⟨x_c(t) x_c(t+lag)⟩ over origins t and items, for lags 0..T-1, by zero-padded FFT.

    x has shape (T, N, C).
    """
    n_frames = x.shape[0]
    size = 1 << int(np.ceil(np.log2(2 * n_frames)))
    spectrum = np.fft.rfft(x, n=size, axis=0)
    acf = np.fft.irfft((spectrum * spectrum.conj()).real, n=size, axis=0)[:n_frames]
    acf = acf.sum(axis=2).mean(axis=1)
    return acf / (n_frames - np.arange(n_frames))


class OrientationalAutocorrelation:
    """C_e(δt) = ⟨ê_i(t)·ê_i(t+δt)⟩ over rods and time origins (paper 4 L10140).

    ``compute(times, orientations)`` with times (T,) equally spaced and orientations
    (T, N, 3). Under pure rotational diffusion in the plane C_e = exp(−D_r δt).
    """

    def compute(self, times, orientations):
        times = np.asarray(times, dtype=np.float64)
        e = np.asarray(orientations, dtype=np.float64)
        if e.ndim != 3 or e.shape[0] != times.size:
            raise ValueError(f"orientations must be (T, N, 3) with T = {times.size}, got {e.shape}")
        if times.size > 1:
            dt = np.diff(times)
            if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
                raise ValueError("OrientationalAutocorrelation needs equally spaced, increasing times")
        self._lags = times - times[0]
        self._ce = _time_autocorrelation(e)
        return self

    @property
    def lag_times(self) -> np.ndarray:
        return self._lags

    @property
    def correlation(self) -> np.ndarray:
        return self._ce

    def value_at(self, lag_time: float) -> float:
        """C_e at ``lag_time`` (linear interpolation); NaN if the run is shorter than the lag
        (never the last lag instead: a short run would look static)."""
        if self._lags.size == 0 or lag_time > self._lags[-1] * (1 + 1e-9):
            return float("nan")
        return float(np.interp(lag_time, self._lags, self._ce))

    @property
    def decay_time(self) -> float:
        """First δt with C_e ≤ 1/e (interpolated); inf if C_e stays above within the data."""
        below = np.flatnonzero(self._ce <= np.exp(-1.0))
        if below.size == 0:
            return float("inf")
        k = below[0]
        if k == 0:
            return 0.0
        t0, t1, c0, c1 = self._lags[k - 1], self._lags[k], self._ce[k - 1], self._ce[k]
        return float(t0 + (c0 - np.exp(-1.0)) * (t1 - t0) / (c0 - c1))
