"""Statistical errors of correlated time series (engine.stats.block_error): on AR(1) series
with a known integrated autocorrelation time tau = (1 + phi) / (2 (1 - phi)) the error of the
mean matches sigma sqrt(2 tau / n) within 20 %, also when n / 16 samples per block are only a
few tau (where blocking alone falls short), and 2-error intervals cover the true mean about
95 % of the time. (At n = 20 tau every estimate from one series is low: 0.76 of the true error
for phi = 0.99, n = 2000, against 0.60 from 16 blocks alone.)"""
import math

import numpy as np
import pytest
from scipy.signal import lfilter

from engine.stats import autocorrelation_error, block_error


def _ar1(phi, n, rng, runs):
    e = rng.standard_normal((runs, n))
    e[:, 0] /= math.sqrt(1 - phi * phi)             # stationary start
    return lfilter([1.0], [1.0, -phi], e, axis=1)


@pytest.mark.parametrize("phi", [0.0, 0.9, 0.98])
def test_error_of_the_mean_of_ar1_series(phi):
    n, runs = 4000, 120
    x = _ar1(phi, n, np.random.default_rng(3), runs)
    tau = (1 + phi) / (2 * (1 - phi))
    true = math.sqrt(2 * tau / n) / math.sqrt(1 - phi * phi)
    res = [block_error(r) for r in x]
    est = np.array([e for _, e in res])
    means = np.array([m for m, _ in res])
    # the mean estimate scatters by ~10-25 % from run to run (fewer independent blocks at large tau)
    assert abs(est.mean() / true - 1) < 0.2
    cover = np.mean(np.abs(means) < 2 * est)
    assert 0.88 < cover <= 1.0
    # blocking alone (16 blocks of 250 samples) falls short at tau ~ 50 (0.87 of the true error
    # with this seed); the autocorrelation estimate lifts it
    if phi == 0.98:
        only_blocks = np.mean([np.std(r.reshape(16, -1).mean(1), ddof=1) / 4 for r in x])
        assert only_blocks < 0.92 * true and est.mean() > 1.05 * only_blocks


def test_autocorrelation_error_columns_and_constant():
    rng = np.random.default_rng(4)
    a = np.stack([rng.standard_normal(2000), np.full(2000, 3.0)], 1)
    e = autocorrelation_error(a)
    assert e.shape == (2,) and e[1] == 0.0
    assert abs(e[0] * math.sqrt(2000) - 1) < 0.15
    m, err = block_error(a)
    assert err.shape == (2,) and err[1] == 0.0
