"""Statistical errors of time series by block averaging (Flyvbjerg & Petersen 1989)."""
from __future__ import annotations

import numpy as np


def autocorrelation_error(series) -> np.ndarray | float:
    """Standard error of the mean from the integrated autocorrelation time (Sokal's automatic
    window): tau_int(W) = 1/2 + sum_{t=1..W} rho(t) with the smallest window W >= 5 tau_int(W);
    error = std sqrt(2 tau_int / n). Per column for a 2-D series (axis 0 = time)."""
    a = np.asarray(series, dtype=np.float64)
    one = a.ndim == 1
    a = a.reshape(a.shape[0], -1)
    n = a.shape[0]
    out = np.full(a.shape[1], np.nan)
    if n < 2:
        return float(out[0]) if one else out
    x = a - a.mean(axis=0)
    f = np.fft.rfft(x, n=2 * n, axis=0)
    acf = np.fft.irfft(f * np.conj(f), axis=0)[:n] / np.arange(n, 0, -1)[:, None]
    for k in range(a.shape[1]):
        c0 = acf[0, k]
        if not c0 > 0:
            out[k] = 0.0
            continue
        tau = 0.5 + np.cumsum(acf[1:, k] / c0)
        w = np.nonzero(np.arange(1, n) >= 5.0 * tau)[0]
        t = tau[w[0]] if w.size else tau[-1]
        out[k] = np.sqrt(c0 * max(2.0 * t, 1.0) / n)
    return float(out[0]) if one else out


def block_error(series, min_blocks: int = 16) -> tuple[float, float]:
    """Mean and its standard error for a correlated time series (axis 0).

    The series is repeatedly halved into blocks of doubling length; the error estimate at each
    level is std(block means)/sqrt(n_blocks - 1). Correlations make it grow until blocks are
    longer than the correlation time, then it plateaus. We return the largest estimate over the
    levels that still have >= min_blocks blocks (conservative plateau value), or the error from
    the integrated autocorrelation time (autocorrelation_error) where that is larger: with
    min_blocks blocks a series shorter than ~16 x several correlation times never reaches the
    plateau (the extended rule's kT at dt = 0.02, tau_int ~ 90 steps: 2000 steps gave half the
    scatter of 20 seeds)."""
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
    best = np.maximum(best, autocorrelation_error(a))
    return (float(mean), float(best)) if np.ndim(mean) == 0 else (mean, best)


def relaxation_fit(t, a, tau_guess: float):
    """Fit a(t) = a_inf (1 - exp(-t / tau)) to the start-up of a flow from rest (one dominant
    mode: exact for Kolmogorov flow, the slowest mode for Poiseuille flow). Returns
    (a_inf, tau, tau_error); tau_error is inf when the fit failed (then tau = tau_guess)."""
    from scipy.optimize import curve_fit
    t = np.asarray(t, dtype=np.float64)
    a = np.asarray(a, dtype=np.float64)
    late = a[t > 3.0 * tau_guess]
    a0 = float(late.mean()) if late.size else float(a[-1])
    try:
        p, cov = curve_fit(lambda tt, ai, ta: ai * (1.0 - np.exp(-tt / ta)), t, a, p0=(a0, tau_guess),
                           bounds=((-np.inf, 1e-3 * tau_guess), (np.inf, 1e3 * tau_guess)))
        err = float(np.sqrt(cov[1, 1]))
        if not np.isfinite(err):
            raise RuntimeError("no error")
        return float(p[0]), float(p[1]), err
    except (RuntimeError, ValueError):
        return a0, float(tau_guess), float("inf")


#: the start-up discarded before averaging, in measured relaxation times: exp(-7) < 1e-3 of the
#: steady amplitude is left of the transient
DISCARD_RELAXATION_TIMES = 7.0


def seed_consistency(values, errors) -> dict:
    """Several independent runs (seeds) of one measurement: their mean, the error of the mean
    from the stated errors (sqrt(sum e_i^2)/K) and from the scatter (std/sqrt K), and
    chi^2 = sum (x_i - mean)^2 / e_i^2 with K - 1 degrees of freedom and its central 95 % range.
    `consistent` says whether chi^2 lies in that range: above it, the stated errors are smaller
    than the seed-to-seed scatter; below it, they overstate it."""
    from scipy.stats import chi2 as chi2_dist
    x = np.asarray(values, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    k = x.size
    mean = float(x.mean())
    out = {"seeds": int(k), "mean": mean, "values": x.tolist(), "errors": e.tolist(),
           "stated_error_of_mean": float(np.sqrt((e ** 2).sum()) / k) if k else float("nan"),
           "scatter": float(x.std(ddof=1)) if k > 1 else float("nan"),
           "scatter_error_of_mean": float(x.std(ddof=1) / np.sqrt(k)) if k > 1 else float("nan")}
    if k > 1 and np.all(e > 0):
        c2 = float((((x - mean) / e) ** 2).sum())
        dof = k - 1
        lo, hi = float(chi2_dist.ppf(0.025, dof)), float(chi2_dist.ppf(0.975, dof))
        out.update(chi2=c2, dof=dof, chi2_range_95=[lo, hi], chi2_p=float(chi2_dist.sf(c2, dof)),
                   consistent=bool(lo <= c2 <= hi))
        # the error to quote: the larger of the two estimates of the error of the mean
        out["error_of_mean"] = max(out["stated_error_of_mean"], out["scatter_error_of_mean"])
    else:
        out.update(chi2=float("nan"), dof=max(k - 1, 0), chi2_range_95=[float("nan")] * 2, chi2_p=float("nan"),
                   consistent=None, error_of_mean=out["stated_error_of_mean"])
    return out
