"""Statistical errors of time series by block averaging (Flyvbjerg & Petersen 1989)."""
from __future__ import annotations

import numpy as np


def block_error(series, min_blocks: int = 16) -> tuple[float, float]:
    """Mean and its standard error for a correlated time series (axis 0).

    The series is repeatedly halved into blocks of doubling length; the error estimate at each
    level is std(block means)/sqrt(n_blocks - 1). Correlations make it grow until blocks are
    longer than the correlation time, then it plateaus. We return the largest estimate over the
    levels that still have >= min_blocks blocks (conservative plateau value)."""
    a = np.asarray(series, dtype=np.float64)
    if a.shape[0] == 0:
        return float("nan"), float("nan")
    mean = a.mean(axis=0)
    if a.shape[0] < 2:
        return mean, np.full_like(mean, np.nan) if np.ndim(mean) else float("nan")
    best = None
    x = a
    while x.shape[0] >= max(min_blocks, 2):
        n = x.shape[0]
        err = x.std(axis=0, ddof=1) / np.sqrt(n)
        best = err if best is None else np.maximum(best, err)
        m = n // 2
        x = 0.5 * (x[0:2 * m:2] + x[1:2 * m:2])
    if best is None:   # too short for blocking: naive error
        best = a.std(axis=0, ddof=1) / np.sqrt(a.shape[0])
    return (float(mean), float(best)) if np.ndim(mean) == 0 else (mean, best)


def ratio_error(a, ea, b, eb):
    """Error of a/b for independent a, b."""
    r = a / b
    return abs(r) * np.sqrt((ea / a) ** 2 + (eb / b) ** 2)
