"""Green-Kubo integrator on processes whose integral is known exactly."""

import numpy as np
import pytest

from multiscale.analysis.green_kubo import GreenKubo, autocorrelation
from multiscale.errors import ParameterError


def _ou(n, tau, sigma, dt, k, seed):
    """Ornstein-Uhlenbeck samples: ACF = sigma^2 exp(-t/tau), integral sigma^2 tau."""
    rng = np.random.default_rng(seed)
    a = np.exp(-dt / tau)
    x = np.empty((n, k))
    x[0] = rng.normal(0, sigma, k)
    noise = rng.normal(0, sigma * np.sqrt(1 - a * a), (n, k))
    for i in range(1, n):
        x[i] = a * x[i - 1] + noise[i]
    return x


def test_autocorrelation_matches_direct_sum():
    x = np.random.default_rng(0).normal(size=(500, 2))
    acf = autocorrelation(x, 20)
    direct = np.array([[np.mean(x[: 500 - l, c] * x[l:, c]) for c in range(2)] for l in range(20)])
    np.testing.assert_allclose(acf, direct, rtol=1e-10, atol=1e-12)


def test_ou_integral_recovered_within_error():
    tau, sigma, dt = 0.5, 2.0, 0.05
    x = _ou(200_000, tau, sigma, dt, 3, seed=4)
    gk = GreenKubo(x, dt, prefactor=1.0, n_blocks=10, max_lag=6 * tau).compute()
    exact = sigma ** 2 * tau
    assert abs(gk.results["value"] - exact) < 4 * gk.results["stderr"] + 0.02 * exact
    assert gk.results["stderr"] < 0.1 * exact
    assert gk.results["plateau_found"]


def test_short_or_bad_series_refused():
    with pytest.raises(ParameterError, match="too short"):
        GreenKubo(np.zeros((50, 3)), 0.1, max_lag=2.0).compute()
    bad = np.ones((1000, 3))
    bad[5, 1] = np.nan
    with pytest.raises(ParameterError, match="NaN"):
        GreenKubo(bad, 0.1).compute()
