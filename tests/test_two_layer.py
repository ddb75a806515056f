"""Tests of multiscale.two_layer: the exact start-up flow of two Couette layers.

References, all independent of the module's eigenfunction series:

* equal fluids in both layers: the one-layer solution ``couette.velocity``
  (its erfc image / Fourier branches);
* a flux-conservative finite-difference solution of the composite diffusion
  equation, vertex-centred with a node on the interface (mass lumped half on
  each side, face conductances eta/h), integrated *exactly* in time through
  the generalised eigenproblem of the semi-discrete system, on two grids with
  Richardson extrapolation (the scheme is second order; measured errors drop
  4x per halving);
* the steady limit written out by hand.
"""

import numpy as np
import pytest
import scipy.linalg as sl

from multiscale import couette
from multiscale.errors import ParameterError
from multiscale.two_layer import TwoLayerCouette


def fd_velocity(m: TwoLayerCouette, n1: int, n2: int, times, y_eval):
    """u(t, y) of the semi-discrete composite diffusion equation, exact in time."""
    h1, h2 = m.d1 / n1, m.d2 / n2
    y = np.concatenate([np.arange(n1) * h1, m.d1 + np.arange(n2 + 1) * h2])
    n = len(y)
    lower = np.arange(n - 1) < n1                       # face i joins nodes i and i+1
    g = np.where(lower, m.eta1 / h1, m.eta2 / h2)       # face conductance (flux = g * jump)
    half_mass = np.where(lower, 0.5 * m.rho1 * h1, 0.5 * m.rho2 * h2)
    mass = np.zeros(n)
    mass[:-1] += half_mass
    mass[1:] += half_mass
    K = np.zeros((n, n))
    idx = np.arange(n - 1)
    K[idx, idx] += g
    K[idx + 1, idx + 1] += g
    K[idx, idx + 1] -= g
    K[idx + 1, idx] -= g
    inner = slice(1, n - 1)
    # steady state of the discrete problem (solved, not the exact formula)
    u_s = np.zeros(n)
    u_s[-1] = m.U0
    rhs = -K[inner, -1] * m.U0
    u_s[inner] = np.linalg.solve(K[inner, inner], rhs)
    scale = 1.0 / np.sqrt(mass[inner])
    lam, V = sl.eigh(scale[:, None] * K[inner, inner] * scale[None, :])
    a0 = V.T @ (-u_s[inner] / scale)
    out = []
    for t in times:
        u = u_s.copy()
        u[inner] += scale * (V @ (a0 * np.exp(-lam * t)))
        out.append(u)
    out = np.array(out)
    cols = [int(np.argmin(np.abs(y - v))) for v in y_eval]
    assert np.allclose(y[cols], y_eval, atol=1e-12), "evaluation points must be grid nodes"
    return out[:, cols]


@pytest.mark.parametrize("split", [0.5, 0.3, 0.8])
def test_equal_layers_reproduce_one_layer(split):
    d, nu, U0 = 2e-3, 3e-6, 0.01
    m = TwoLayerCouette(split * d, (1 - split) * d, 900.0, nu, 900.0, nu, U0)
    y = np.linspace(0, d, 61)
    for t_star in (1e-6, 1e-4, 1e-3, 0.01, 0.049, 0.051, 0.1, 0.3, 1.0, 10.0):
        u = m.velocity(t_star * d * d / nu, y) / U0
        ref = couette.velocity(t_star, 1.0 - y / d)
        assert np.max(np.abs(u - ref)) < 1e-10, t_star
    assert m.time_scale == pytest.approx(d * d / nu, rel=1e-14)


def test_equal_layers_half_time_is_the_one_layer_constant():
    m = TwoLayerCouette(0.5, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0)
    assert m.half_time == pytest.approx(couette.FO_HALF, rel=1e-10)


@pytest.mark.parametrize("eta_ratio, rho2", [(0.1, 1.0), (1.0, 1.0), (10.0, 1.0), (10.0, 2.5)])
def test_against_finite_differences(eta_ratio, rho2):
    d1, d2 = 0.4, 0.6
    nu2 = eta_ratio / rho2          # eta2/eta1 = eta_ratio with rho1 = nu1 = 1
    m = TwoLayerCouette(d1, d2, 1.0, 1.0, rho2, nu2, 1.0)
    # same diffusion resolution in both layers: nodes in proportion to d/sqrt(nu), multiples of 8
    N = 480
    f1 = m.a1 / (m.a1 + m.a2)
    n1, n2 = 8 * max(1, round(N * f1 / 8)), 8 * max(1, round(N * (1 - f1) / 8))
    y_eval = np.concatenate([d1 * np.arange(8) / 8, d1 + d2 * np.arange(9) / 8])
    times = np.array([1e-4, 3e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0]) * m.time_scale
    coarse = fd_velocity(m, n1, n2, times, y_eval)
    fine = fd_velocity(m, 2 * n1, 2 * n2, times, y_eval)
    ref = (4 * fine - coarse) / 3
    exact = np.array([m.velocity(t, y_eval) for t in times])
    err = np.abs(exact - ref).max()
    assert err < 1e-6, err
    # extrapolation moves the grids towards the series (the references converge onto it, not merely near it)
    assert err < 0.5 * np.abs(exact - coarse).max()


@pytest.mark.parametrize("eta_ratio", [0.1, 1.0, 10.0])
def test_steady_limit_exact(eta_ratio):
    d1, d2, U0 = 0.3e-3, 0.5e-3, 2e-3
    rho1, nu1, rho2 = 1000.0, 1e-6, 800.0
    nu2 = eta_ratio * rho1 * nu1 / rho2
    m = TwoLayerCouette(d1, d2, rho1, nu1, rho2, nu2, U0)
    eta1, eta2 = rho1 * nu1, rho2 * nu2
    tau = U0 / (d1 / eta1 + d2 / eta2)
    y = np.linspace(0, d1 + d2, 81)
    by_hand = np.where(y <= d1, tau * y / eta1, tau * d1 / eta1 + tau * (y - d1) / eta2)
    assert np.max(np.abs(m.steady(y) - by_hand)) < 1e-15 * U0 * 10
    assert m.tau == pytest.approx(tau, rel=1e-14)
    assert m.slope_ratio == pytest.approx(eta2 / eta1, rel=1e-14)
    assert float(m.steady(d1 + d2)) == pytest.approx(U0, rel=1e-14)
    # the series relaxes onto it
    late = m.velocity(30 * m.time_scale, y)
    assert np.max(np.abs(late - by_hand)) < 1e-12 * U0
    assert abs(float(m.interface_velocity(m.half_time)) - 0.5 * m.u_interface_steady) < 1e-12 * U0
    assert m.steady_time > m.half_time


def test_eigenvalues_solve_the_characteristic_equation():
    m = TwoLayerCouette(0.2, 0.8, 1.0, 1.0, 3.0, 0.02, 1.0)   # strong contrast: no root may be missed
    s = np.sqrt(m.eigenvalues(60))
    F = m.e1 * np.cos(s * m.a1) * np.sin(s * m.a2) + m.e2 * np.sin(s * m.a1) * np.cos(s * m.a2)
    scale = m.e1 + m.e2
    assert np.max(np.abs(F)) < 1e-10 * scale
    assert np.all(np.diff(s) > 0)
    # count check: sign changes of F on a fine grid below s_60 equal 60 (none missed, none doubled)
    grid = np.linspace(1e-9, s[-1] * (1 + 1e-9), 400001)
    Fg = m.e1 * np.cos(grid * m.a1) * np.sin(grid * m.a2) + m.e2 * np.sin(grid * m.a1) * np.cos(grid * m.a2)
    assert np.sum(np.sign(Fg[1:]) != np.sign(Fg[:-1])) == 60


def test_initial_state_and_bad_input():
    m = TwoLayerCouette(0.5, 0.5, 1.0, 1.0, 1.0, 5.0, 2.0)
    y = np.linspace(0, 1, 11)
    assert np.all(m.velocity(0.0, y)[:-1] == 0) and m.velocity(0.0, 1.0) == 2.0
    assert np.max(np.abs(m.velocity(1e-9 * m.time_scale, y[:-1]))) < 1e-12
    with pytest.raises(ParameterError):
        TwoLayerCouette(0.0, 0.5, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ParameterError):
        TwoLayerCouette(0.5, 0.5, 1.0, -1.0, 1.0, 1.0)
    with pytest.raises(ParameterError):
        m.velocity(-1.0, 0.5)
    with pytest.raises(ParameterError):
        m.velocity(1.0, 1.5)


def test_from_metadata_rebuilds_the_same_cell():
    """A cell rebuilt from its metadata (what a layered setup stores) has the same velocity field everywhere."""
    from multiscale.two_layer import TwoLayerCouette

    cell = TwoLayerCouette(4e-4, 6e-4, 1000.0, 1e-6, 900.0, 6e-6, 2e-3)
    again = TwoLayerCouette.from_metadata({k: v for k, v in cell.metadata().items() if k != "units"})
    t, y = np.linspace(0.0, cell.steady_time, 7)[:, None], np.linspace(0.0, 1e-3, 9)[None, :]
    assert np.array_equal(again.velocity(t, y), cell.velocity(t, y)) and again.half_time == cell.half_time
