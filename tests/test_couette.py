"""Tests of multiscale.couette: exact start-up solutions and estimators.

The references used here are computed independently of the module:
direct Fourier summation in long double with as many modes as the decay
needs, a Crank-Nicolson finite-difference solution of the heat equation, and
Brent root finding on those references.
"""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from multiscale import couette as c
from multiscale.errors import ParameterError

PI = np.longdouble(np.pi)


# ---------------------------------------------------------------------------
# independent references
# ---------------------------------------------------------------------------

def ref_couette(t, y):
    """u*(t, y) by direct long-double Fourier summation (t > 0)."""
    t = np.longdouble(t)
    n_max = int(np.sqrt(50.0 / (np.pi ** 2 * float(t)))) + 3
    n = np.arange(1, n_max + 1, dtype=np.longdouble)[:, None]
    y = np.atleast_1d(np.asarray(y, dtype=np.longdouble))[None, :]
    s = np.sum(np.exp(-n * n * PI * PI * t) * np.sin(n * PI * y) / n, axis=0)
    return np.asarray(1 - y[0] - 2 / PI * s, dtype=float)


def ref_lees_edwards(t, y):
    """u/U of the Lees-Edwards start-up: sawtooth series with rates 4 n^2 pi^2."""
    t = np.longdouble(t)
    n_max = int(np.sqrt(50.0 / (4 * np.pi ** 2 * float(t)))) + 3
    n = np.arange(1, n_max + 1, dtype=np.longdouble)[:, None]
    y = np.atleast_1d(np.asarray(y, dtype=np.longdouble))[None, :]
    s = np.sum(np.exp(-4 * n * n * PI * PI * t) * np.sin(2 * n * PI * y) / n, axis=0)
    return np.asarray(y[0] - 0.5 + s / PI, dtype=float)


def crank_nicolson_couette(t_out, n_cells=200, dt=1e-4):
    """u_t = u_yy on [0, 1], u(0)=1, u(1)=0, u(y,0)=0 (Rannacher start)."""
    h = 1.0 / n_cells
    y = np.linspace(0.0, 1.0, n_cells + 1)
    m = n_cells - 1
    lap = (np.diag(-2.0 * np.ones(m)) + np.diag(np.ones(m - 1), 1)
           + np.diag(np.ones(m - 1), -1)) / h ** 2
    bc = np.zeros(m)
    bc[0] = 1.0 / h ** 2
    eye = np.eye(m)
    be = np.linalg.inv(eye - 0.5 * dt * lap)          # backward Euler, dt/2
    cn_l = np.linalg.inv(eye - 0.5 * dt * lap)
    step = cn_l @ (eye + 0.5 * dt * lap)               # one Crank-Nicolson step
    drive = cn_l @ (dt * bc)
    u = np.zeros(m)
    t = 0.0
    for _ in range(4):                                 # 4 half steps of BE
        u = be @ (u + 0.5 * dt * bc)
        t += 0.5 * dt
    out = {}
    for target in sorted(t_out):
        while t < target - 1e-12:
            u = step @ u + drive
            t += dt
        out[target] = np.concatenate([[1.0], u, [0.0]])
    return y, out


# ---------------------------------------------------------------------------
# velocity (wall-bounded)
# ---------------------------------------------------------------------------

def test_velocity_matches_long_double_fourier_everywhere():
    ys = np.linspace(0.0, 1.0, 21)
    worst = 0.0
    for t in np.logspace(-8, 2, 31):
        worst = max(worst, np.max(np.abs(c.velocity(t, ys) - ref_couette(t, ys))))
    assert worst < 1e-12


def test_velocity_range_of_brief_to_1e10():
    ys = np.linspace(0.0, 1.0, 41)
    ts = np.logspace(-6, 1, 36)
    got = c.velocity(ts[:, None], ys[None, :])
    ref = np.array([ref_couette(t, ys) for t in ts])
    assert got.shape == (36, 41)
    assert np.max(np.abs(got - ref)) < 1e-10


def test_both_series_agree_in_their_overlap():
    tt, yy = np.meshgrid(np.logspace(np.log10(0.003), 0.0, 40), np.linspace(0, 1, 41))
    tt, yy = tt.ravel(), yy.ravel()
    img = c.solution._velocity_images(tt, yy)
    fou = c.solution._velocity_fourier(tt, yy)
    assert np.max(np.abs(img - fou)) < 1e-13
    # the public function is continuous across the switch
    eps = 1e-12
    lo = c.velocity(c.solution._T_SWITCH - eps, yy[:41])
    hi = c.velocity(c.solution._T_SWITCH, yy[:41])
    assert np.max(np.abs(lo - hi)) < 1e-11


def test_velocity_agrees_with_finite_difference_heat_equation():
    times = [0.02, 0.05, 0.1, 0.3]
    y, sol = crank_nicolson_couette(times)
    for t in times:
        err = np.max(np.abs(sol[t] - c.velocity(t, y)))
        assert err < 5e-5, (t, err)
    # the check resolves a 1 % change in viscosity (i.e. in t*)
    assert np.max(np.abs(sol[0.1] - c.velocity(0.101, y))) > 1e-3


def test_fo_half_independent_root():
    fo = brentq(lambda s: ref_couette(s, 0.5)[0] - 0.25, 0.01, 1.0, xtol=1e-16, rtol=8.9e-16)
    assert abs(fo - c.FO_HALF) < 1e-12
    assert abs(c.FO_HALF - 0.0946869595678) < 1e-13
    assert c.half_time_constant() == c.FO_HALF
    # generic root finder, at another point, against the reference
    fo3 = brentq(lambda s: ref_couette(s, 0.3)[0] - 0.35, 1e-3, 1.0, xtol=1e-16, rtol=8.9e-16)
    assert abs(c.half_time_constant(c.velocity, 0.3) - fo3) < 1e-12


def test_initial_boundary_and_steady_values():
    y = np.linspace(0.0, 1.0, 101)
    u0 = c.velocity(0.0, y)
    assert u0[0] == 1.0 and np.all(u0[1:] == 0.0)
    assert np.max(np.abs(c.velocity(1e-12, y[1:]))) < 1e-300 + 1e-15
    t = np.logspace(-8, 2, 50)
    assert np.allclose(c.velocity(t, 0.0), 1.0, rtol=0, atol=1e-15)
    assert np.max(np.abs(c.velocity(t, 1.0))) < 1e-15
    assert np.max(np.abs(c.velocity(100.0, y) - (1.0 - y))) < 1e-15
    assert np.max(np.abs(c.velocity(5.0, y) - (1.0 - y))) < 1e-15
    assert np.max(np.abs(c.velocity(0.5, y) - (1.0 - y))) > 1e-3
    # monotone in time at every position
    uu = c.velocity(np.linspace(0, 2, 400)[:, None], y[None, 1:-1])
    assert np.all(np.diff(uu, axis=0) >= -1e-15)


def test_velocity_shapes_and_scalars():
    out = c.velocity(np.array([0.01, 0.1, 1.0])[:, None], np.linspace(0, 1, 4)[None, :])
    assert out.shape == (3, 4)
    s = c.velocity(0.1, 0.5)
    assert isinstance(s, float)
    assert c.velocity([0.1, 0.2], 0.5).shape == (2,)


def test_truncated_series_option():
    t, y = 0.01, np.linspace(0, 1, 11)
    one = 1 - y - 2 / np.pi * np.exp(-np.pi ** 2 * t) * np.sin(np.pi * y)
    assert np.allclose(c.velocity(t, y, terms=1), one, atol=1e-15)
    assert np.max(np.abs(c.velocity(t, y, terms=1) - c.velocity(t, y))) > 0.1
    assert np.allclose(c.velocity(t, y, terms=100), c.velocity(t, y), atol=1e-14)


# ---------------------------------------------------------------------------
# Lees-Edwards
# ---------------------------------------------------------------------------

def test_lees_edwards_matches_sawtooth_series():
    ys = np.linspace(0.0, 1.0, 41)
    worst = 0.0
    for t in np.logspace(-6, 1, 22):
        worst = max(worst, np.max(np.abs(c.velocity_lees_edwards(t, ys) - ref_lees_edwards(t, ys))))
    assert worst < 1e-12


def test_lees_edwards_satisfies_heat_equation_with_periodic_jump():
    le = c.velocity_lees_edwards

    def ext(t, y):  # periodic extension with the Lees-Edwards jump
        k = np.floor(y)
        return le(t, y - k) + k

    ht, hy = 1e-6, 1e-3
    y = np.linspace(0.0, 1.0, 41)            # includes the boundary points
    for t in (0.003, 0.01, 0.05):
        u_t = (ext(t + ht, y) - ext(t - ht, y)) / (2 * ht)
        u_yy = (ext(t, y + hy) - 2 * ext(t, y) + ext(t, y - hy)) / hy ** 2
        scale = np.max(np.abs(u_yy))
        assert np.max(np.abs(u_t - u_yy)) < 1e-4 * scale, t
    # jump and continuous shear stress across the periodic boundary
    for t in (1e-4, 0.01, 0.3):
        assert abs(le(t, 1.0) - le(t, 0.0) - 1.0) < 1e-14
        g0 = (le(t, hy) - le(t, 0.0)) / hy
        g1 = (le(t, 1.0) - le(t, 1.0 - hy)) / hy
        assert abs(g0 - g1) < 1e-9 * max(1.0, abs(g0))


def test_lees_edwards_zero_mean_initial_and_steady():
    le = c.velocity_lees_edwards
    for t in (1e-3, 0.01, 0.05, 0.5):
        mean, _ = quad(lambda s: le(t, s), 0.0, 1.0, points=[0.5], limit=200, epsabs=1e-13)
        assert abs(mean) < 1e-11
    y = np.linspace(0, 1, 51)
    u0 = le(0.0, y)
    assert np.all(u0[1:-1] == 0.0) and u0[0] == -0.5 and u0[-1] == 0.5
    assert np.max(np.abs(le(10.0, y) - (y - 0.5))) < 1e-15
    assert np.max(np.abs(le(0.02, y) - (y - 0.5))) > 1e-2


def test_lees_edwards_half_time_constant():
    fo = brentq(lambda s: ref_lees_edwards(s, 0.75)[0] - 0.125, 1e-3, 1.0,
                xtol=1e-16, rtol=8.9e-16)
    assert abs(fo - c.FO_HALF_LEES_EDWARDS) < 1e-12
    assert abs(c.solution._half_time_constant_cached(c.velocity_lees_edwards, 0.75) - fo) < 1e-12
    assert c.half_time_constant(c.velocity_lees_edwards) == c.FO_HALF_LEES_EDWARDS


# ---------------------------------------------------------------------------
# estimators on synthetic profiles
# ---------------------------------------------------------------------------

NU, D, U0 = 4.5e-5, 1.0e-3, 1.0e-3
TAU = D * D / NU


def synthetic(n_frames=200, n_layers=20, t_star_max=0.83, lag=0.0, solution=c.velocity,
              noise=0.0, seed=0):
    t = np.linspace(0.0, t_star_max * TAU, n_frames)
    y = (np.arange(n_layers) + 0.5) / n_layers * D
    ts = np.clip(NU * (t[:, None] - lag) / D ** 2, 0.0, None)
    u = U0 * solution(ts, y[None, :] / D)
    if noise:
        u = u + noise * U0 * np.random.default_rng(seed).standard_normal(u.shape)
    return t, y, u


def test_half_time_exact_profiles():
    t = np.linspace(0.0, 0.6 * TAU, 200)
    u_mid = U0 * c.velocity(NU * t / D ** 2, 0.5)
    nu, t_half = c.nu_from_half_time(t, u_mid, D, U0)
    assert abs(nu / NU - 1) < 1e-6
    assert abs(t_half / (c.FO_HALF * TAU) - 1) < 1e-6
    # PCHIP interpolation error shrinks with the frame spacing (about h^3)
    errs = []
    for n in (100, 800):
        t = np.linspace(0.0, TAU, n)
        errs.append(abs(c.nu_from_half_time(t, U0 * c.velocity(t / TAU, 0.5), D, U0)[0] / NU - 1))
    assert errs[1] < 1e-7 and errs[0] > 50 * errs[1]


def test_half_time_off_mid_plane_and_negative_speed():
    t = np.linspace(0.0, TAU, 400)
    u = U0 * c.velocity(t / TAU, 0.3)
    nu, _ = c.nu_from_half_time(t, u, D, U0, y_star=0.3)
    assert abs(nu / NU - 1) < 1e-6
    nu_neg, _ = c.nu_from_half_time(t, -U0 * c.velocity(t / TAU, 0.5), D, -U0)
    assert abs(nu_neg / NU - 1) < 1e-6
    # using the wrong reference position gives a wrong answer
    assert abs(c.nu_from_half_time(t, u, D, U0)[0] / NU - 1) > 0.1


def test_half_time_noisy_within_expected_scatter():
    t = np.linspace(0.0, 0.83 * TAU, 200)
    rng = np.random.default_rng(7)
    u_mid = U0 * c.velocity(t / TAU, 0.5) + 0.01 * U0 * rng.standard_normal(t.size)
    nu, _ = c.nu_from_half_time(t, u_mid, D, U0)
    # delta nu / nu ~ 4.29 delta u*: 1 % noise is ~4 % scatter; allow 4 sigma
    assert abs(nu / NU - 1) < 4 * 4.29 * 0.01


def test_fit_exact_profiles():
    t, y, u = synthetic()
    fit = c.fit_profiles(t, y, u, D, U0)
    assert abs(fit.nu / NU - 1) < 1e-6
    assert fit.rms < 1e-10
    assert fit.n_points == 200 * 20
    assert fit.residuals.shape == (200, 20)
    assert fit.lag_time == 0.0 and fit.lag_stderr == 0.0
    assert fit.converged
    assert fit.covariance.shape == (1, 1)
    # from a distant start as well
    fit2 = c.fit_profiles(t, y, u, D, U0, nu0=5 * NU)
    assert abs(fit2.nu / NU - 1) < 1e-6


def test_fit_noisy_profiles_and_stderr():
    t, y, u = synthetic(noise=0.01, seed=11)
    fit = c.fit_profiles(t, y, u, D, U0)
    err = fit.nu - NU
    assert abs(err / NU) < 0.02
    assert abs(err) < 4 * fit.nu_stderr
    assert 0.9e-2 < fit.rms < 1.1e-2
    assert np.isclose(np.sqrt(np.nanmean(fit.residuals ** 2)), fit.rms)


def test_fit_stderr_matches_scatter_over_seeds():
    t, y, u = synthetic(n_frames=100, n_layers=10)
    rng = np.random.default_rng(2024)
    errs, ses = [], []
    for _ in range(24):
        fit = c.fit_profiles(t, y, u + 0.01 * U0 * rng.standard_normal(u.shape), D, U0)
        errs.append(fit.nu / NU - 1)
        ses.append(fit.nu_stderr / NU)
    ratio = np.std(errs) / np.mean(ses)
    assert 0.6 < ratio < 1.5, ratio


def test_lag_fit_recovers_known_delay():
    lag = 0.05 * TAU
    t, y, u = synthetic(lag=lag)
    fit = c.fit_profiles(t, y, u, D, U0, lag=True)
    assert abs(fit.nu / NU - 1) < 1e-6
    assert abs(fit.lag_time / lag - 1) < 1e-6
    assert fit.covariance.shape == (2, 2)
    # ignoring the delay biases the viscosity
    assert abs(c.fit_profiles(t, y, u, D, U0).nu / NU - 1) > 0.01
    # with noise the delay is within its error bar
    t, y, u = synthetic(lag=lag, noise=0.01, seed=5)
    fit = c.fit_profiles(t, y, u, D, U0, lag=True)
    assert abs(fit.lag_time - lag) < 4 * fit.lag_stderr
    assert abs(fit.nu - NU) < 4 * fit.nu_stderr


def test_fit_tmin_mask_and_weights():
    t, y, u = synthetic()
    bad = u.copy()
    bad[:20] = 5 * U0                      # garbage in the first 20 frames
    assert abs(c.fit_profiles(t, y, bad, D, U0).nu / NU - 1) > 0.01
    fit = c.fit_profiles(t, y, bad, D, U0, tmin=t[20])
    assert abs(fit.nu / NU - 1) < 1e-6
    assert fit.n_points == 180 * 20
    assert np.all(np.isnan(fit.residuals[:20]))
    holes = u.copy()
    holes[:, 3] = np.nan                   # an empty bin
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, holes, D, U0)
    mask = np.ones(20, dtype=bool)
    mask[3] = False
    fit = c.fit_profiles(t, y, holes, D, U0, mask=mask)
    assert abs(fit.nu / NU - 1) < 1e-6 and fit.n_points == 200 * 19
    # a uniform weight changes neither the estimate nor its error bar
    t, y, u = synthetic(noise=0.01, seed=3)
    a = c.fit_profiles(t, y, u, D, U0)
    b = c.fit_profiles(t, y, u, D, U0, weights=100.0)
    assert np.isclose(a.nu, b.nu, rtol=1e-8) and np.isclose(a.nu_stderr, b.nu_stderr, rtol=1e-6)


def test_estimators_with_lees_edwards_solution():
    le = c.velocity_lees_edwards
    t, y, u = synthetic(solution=le, t_star_max=0.25)
    fit = c.fit_profiles(t, y, u, D, U0, solution=le)
    assert abs(fit.nu / NU - 1) < 1e-6
    # the wall-bounded model does not describe these data
    assert c.fit_profiles(t, y, u, D, U0).rms > 0.05
    t = np.linspace(0.0, 0.15 * TAU, 200)
    for ys in (0.75, 0.25):
        nu, t_half = c.nu_from_half_time(t, U0 * le(t / TAU, ys), D, U0, solution=le,
                                         y_star=ys if ys == 0.25 else None)
        assert abs(nu / NU - 1) < 1e-6
        assert abs(t_half / (c.FO_HALF_LEES_EDWARDS * TAU) - 1) < 1e-6


def test_steady_slip():
    y = (np.arange(20) + 0.5) / 20 * D
    line = U0 * (0.9 - 0.8 * y / D)        # 10 % slip at both walls
    u = line.copy()
    u[:2] += 0.3 * U0                      # wall layering, outside the central band
    u[-2:] -= 0.2 * U0
    s = c.steady_slip(y, u, D, U0)
    assert abs(s.slip_top - 0.1) < 1e-12 and abs(s.slip_bottom - 0.1) < 1e-12
    assert abs(s.shear_rate - (-0.8 * U0 / D)) < 1e-9
    assert s.n_points == 16 and s.rms < 1e-12
    # no slip on the exact steady profile
    s0 = c.steady_slip(y, U0 * (1 - y / D), D, U0)
    assert abs(s0.slip_top) < 1e-12 and abs(s0.slip_bottom) < 1e-12
    # overshoot at the moving wall is negative slip
    s1 = c.steady_slip(y, U0 * (1.1 - 1.1 * y / D), D, U0)
    assert abs(s1.slip_top + 0.1) < 1e-12 and abs(s1.slip_bottom) < 1e-12
    # Lees-Edwards: reduced shear is positive slip
    s2 = c.steady_slip(y, 0.9 * U0 * (y / D - 0.5), D, U0, solution=c.velocity_lees_edwards)
    assert abs(s2.slip_top - 0.05) < 1e-12 and abs(s2.slip_bottom - 0.05) < 1e-12


def test_helpers():
    assert np.isclose(c.reynolds(1e-3, 1e-3, 4.5e-5), 1e-6 / 4.5e-5)
    assert np.isclose(c.reynolds(-1e-3, 1e-3, 4.5e-5), 1e-6 / 4.5e-5)
    assert np.isclose(c.mach(1e-3, 0.2), 5e-3)
    assert np.isclose(c.diffusion_time(1e-3, 4.5e-5), 1e-6 / 4.5e-5)


# ---------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("t_star, y_star, kw", [
    (-1e-3, 0.5, {}),
    (np.nan, 0.5, {}),
    (np.inf, 0.5, {}),
    (0.1, 1.2, {}),
    (0.1, -0.1, {}),
    (0.1, np.nan, {}),
    ("abc", 0.5, {}),
    (0.1, 0.5, {"terms": 0}),
    (0.1, 0.5, {"terms": 2.5}),
])
def test_velocity_bad_inputs(t_star, y_star, kw):
    with pytest.raises(ParameterError):
        c.velocity(t_star, y_star, **kw)


def test_lees_edwards_bad_inputs():
    with pytest.raises(ParameterError):
        c.velocity_lees_edwards(-1.0, 0.5)
    with pytest.raises(ParameterError):
        c.velocity_lees_edwards(0.1, 1.5)


def test_half_time_bad_inputs():
    t = np.linspace(0.0, TAU, 50)
    u = U0 * c.velocity(t / TAU, 0.5)
    short = t < 0.05 * TAU
    with pytest.raises(ParameterError, match="never reaches"):
        c.nu_from_half_time(t[short], u[short], D, U0)
    with pytest.raises(ParameterError, match="first frame"):
        c.nu_from_half_time(t[10:], u[10:], D, U0)
    with pytest.raises(ParameterError, match="at least 3"):
        c.nu_from_half_time(t[:2], u[:2], D, U0)
    with pytest.raises(ParameterError, match="increasing"):
        c.nu_from_half_time(t[::-1], u[::-1], D, U0)
    with pytest.raises(ParameterError):
        c.nu_from_half_time(t, u[:-1], D, U0)
    with pytest.raises(ParameterError):
        c.nu_from_half_time(t - 1.0, u, D, U0)
    with pytest.raises(ParameterError):
        c.nu_from_half_time(t, u, 0.0, U0)
    with pytest.raises(ParameterError):
        c.nu_from_half_time(t, u, D, 0.0)
    with pytest.raises(ParameterError, match="zero"):
        c.nu_from_half_time(t, u, D, U0, y_star=1.0)
    with pytest.raises(ParameterError):
        c.half_time_constant(c.velocity_lees_edwards, 0.5)


def test_fit_and_slip_bad_inputs():
    t, y, u = synthetic(n_frames=20, n_layers=5)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, u.T, D, U0)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y * 2, u, D, U0)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, u, -D, U0)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, u, D, np.nan)
    with pytest.raises(ParameterError):
        c.fit_profiles(-t, y, u, D, U0)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, u, D, U0, nu0=-1.0)
    with pytest.raises(ParameterError):
        c.fit_profiles(t, y, u, D, U0, weights=-np.ones(5))
    with pytest.raises(ParameterError, match="usable points"):
        c.fit_profiles(t[:1], y[:2], u[:1, :2], D, U0, lag=True)
    with pytest.raises(ParameterError):
        c.steady_slip(y[:2], u[-1, :2], D, U0)
    with pytest.raises(ParameterError):
        c.steady_slip(y, u[-1], D, U0, central=0.0)
    with pytest.raises(ParameterError):
        c.reynolds(1e-3, 1e-3, 0.0)
    with pytest.raises(ParameterError):
        c.mach(0.0, 0.2)
    with pytest.raises(ParameterError):
        c.diffusion_time(-1.0, 1e-6)
    assert issubclass(ParameterError, ValueError)


def test_half_time_stderr_matches_the_spread_over_noise_realisations():
    """The half-time's error bar (scatter of u_mid about a local cubic over its slope) against the measured
    spread of nu_half over 300 noisy copies of the same exact history.  At 0.2 % of U0 they agree; at 1 % the
    stated error is the larger (the first crossing of a noisy curve is biased early and scatters less)."""
    from multiscale.viscometer.estimate import _half_time_stderr

    t = np.linspace(0.0, 0.6 * TAU, 500)
    exact = c.velocity(NU * t / D ** 2, 0.5)
    rng = np.random.default_rng(7)
    for sigma, lo, hi in ((0.002, 0.8, 1.25), (0.01, 1.0, 2.0)):
        nus, errs = [], []
        for _ in range(300):
            u = exact + sigma * rng.standard_normal(t.size)
            nu, th = c.nu_from_half_time(t, U0 * u, D, U0)
            nus.append(nu)
            errs.append(nu * _half_time_stderr(t, u, th) / th)
        spread, stated = np.std(nus) / NU, np.median(errs) / NU
        assert lo < stated / spread < hi, (sigma, stated, spread)
    # a smooth exact history has next to no scatter: the stated error is tiny, not nan
    th = c.FO_HALF * TAU
    assert 0 < _half_time_stderr(t, exact, th) / th < 1e-5
    assert np.isnan(_half_time_stderr(t[:40], exact[:40], th))    # too few frames near the crossing


@pytest.mark.parametrize("n", [5, 6, 7, 11])
def test_mid_plane_between_rows_does_not_bias_the_half_time(n):
    """An odd number of spacings puts y* = 1/2 between two rows: a straight line between them biased nu_half
    by +5.7 % at N = 5 (+1.1 % at 11) on exact profiles; the viscometer's spline reads it within 0.02 %."""
    from multiscale.viscometer.estimate import _at

    y = np.linspace(0.0, 1.0, n + 1)
    t = np.linspace(0.0, 0.6, 600)
    u = c.velocity(t[:, None], y[None, :])
    nu, _ = c.nu_from_half_time(t, _at(y, u, 0.5), 1.0, 1.0)
    assert abs(nu - 1) < 2e-4, nu
    linear, _ = c.nu_from_half_time(t, np.array([np.interp(0.5, y, r) for r in u]), 1.0, 1.0)
    assert (linear - 1 > 0.01) is (n % 2 == 1)          # the bias the spline removes, on odd N only
