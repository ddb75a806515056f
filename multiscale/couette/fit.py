"""The profile fit: nu (and a time lag) from every recorded velocity profile of a start-up."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from multiscale.errors import ParameterError

from ._checks import _as_float_array, _check_positions, _check_positive, _check_speed, _check_times
from .solution import velocity

__all__ = ["CouetteFit", "fit_profiles"]

@dataclass(frozen=True, eq=False)
class CouetteFit:
    r"""Result of :func:`fit_profiles`.

    Attributes
    ----------
    nu : float
        Fitted kinematic viscosity (m²/s).
    nu_stderr : float
        Standard error of ``nu`` (m²/s), from the Jacobian at the optimum
        scaled by the residual variance.
    lag_time : float
        Fitted start delay :math:`t_0` (s); 0 when the lag is not fitted.
    lag_stderr : float
        Standard error of ``lag_time`` (s); 0 when the lag is not fitted.
    rms : float
        RMS of :math:`u^* - u^*_{\text{exact}}` over the points used
        (dimensionless, unweighted).
    n_points : int
        Number of (frame, layer) points that entered the fit.
    residuals : ndarray, shape (T, Y)
        :math:`u^* - u^*_{\text{exact}}` at the fit (unweighted); NaN at
        points left out (mask, ``tmin``, zero weight).
    covariance : ndarray, shape (p, p)
        Covariance of the fitted parameters in physical units: ``nu``
        (m²/s) and, with ``lag=True``, ``lag_time`` (s).
    converged : bool
        Whether the least-squares solver reported success.
    """

    nu: float
    nu_stderr: float
    lag_time: float
    lag_stderr: float
    rms: float
    n_points: int
    residuals: np.ndarray = field(repr=False)
    covariance: np.ndarray = field(repr=False)
    converged: bool = True


def _model(solution, nu, t0, t, y_star, d):
    t_star = np.clip(nu * (t[:, None] - t0) / (d * d), 0.0, None)
    return np.asarray(solution(t_star, y_star[None, :]), dtype=float)


def fit_profiles(t, y, u, d, U0, *, lag=False, nu0=None, solution=velocity,
                 weights=None, tmin=None, mask=None):
    r"""Least-squares fit of the whole transient profile for :math:`\nu`.

    Minimises

    .. math::

        \sum_{i,j} w_{ij}^2\left[\frac{u_{ij}}{U_0}
            - u^*\!\left(\frac{\nu\,\max(t_i - t_0, 0)}{d^2},
                         \frac{y_j}{d}\right)\right]^2

    over :math:`\ln\nu` (and the start delay :math:`t_0` when
    ``lag=True``) with :func:`scipy.optimize.least_squares`.  Standard
    errors come from the Jacobian :math:`J` at the optimum,
    :math:`C = s^2 (J^\mathsf{T}J)^{-1}` with
    :math:`s^2 = \sum r^2/(N - p)`, propagated to :math:`\nu` by
    :math:`\sigma_\nu = \nu\,\sigma_{\ln\nu}`.

    Parameters
    ----------
    t : array_like, shape (T,)
        Times since the start of the shear (s), finite and :math:`\ge 0`.
    y : array_like, shape (Y,)
        Layer positions (m): distance from the moving wall (wall-bounded),
        or from the box bottom (Lees--Edwards), in ``[0, d]``.
    u : array_like, shape (T, Y)
        Streamwise velocity (m/s or the unit of ``U0``).
    d : float
        Gap (m); for Lees--Edwards the box height :math:`L`.
    U0 : float
        Wall speed (m/s); for Lees--Edwards the velocity jump.
    lag : bool, optional
        Also fit a start delay :math:`t_0` (s), e.g. the time the walls
        take to grip the fluid.
    nu0 : float, optional
        Starting value (m²/s).  By default the best of a logarithmic grid
        spanning :math:`\nu t_{\max}/d^2 \in [10^{-3}, 10^{3}]`.
    solution : callable, optional
        Exact solution ``solution(t_star, y_star)``; default :func:`velocity`.
    weights : array_like, optional
        Multipliers of the residuals, broadcastable to (T, Y), finite and
        :math:`\ge 0` (use :math:`1/\sigma_{ij}`); zero weight drops a point.
    tmin : float, optional
        Ignore frames with :math:`t < t_{\min}` (s).
    mask : array_like of bool, optional
        Broadcastable to (T, Y); only points where it is True are used
        (e.g. to drop empty bins or wall layers).  ``u`` may be non-finite
        where the mask is False.

    Returns
    -------
    CouetteFit

    Raises
    ------
    ParameterError
        For invalid inputs or fewer usable points than parameters + 2.
    """
    d = _check_positive(d, "d", "m")
    U0 = _check_speed(U0)
    t = _check_times(t, "t")
    if t.ndim != 1 or t.size == 0:
        raise ParameterError(f"t must be a non-empty 1-D array of times; got shape {t.shape}")
    y_star = _check_positions(y, d)
    u = _as_float_array(u, "u")
    shape = (t.size, y_star.size)
    if u.shape != shape:
        raise ParameterError(
            f"u must have shape (len(t), len(y)) = {shape}; got {u.shape}"
        )
    use = np.ones(shape, dtype=bool)
    if mask is not None:
        try:
            use &= np.broadcast_to(np.asarray(mask, dtype=bool), shape)
        except ValueError as exc:
            raise ParameterError(f"mask must broadcast to {shape}") from exc
    if tmin is not None:
        tmin = float(tmin)
        if not np.isfinite(tmin):
            raise ParameterError("tmin must be a finite time in s")
        use &= (t >= tmin)[:, None]
    if weights is None:
        w = np.ones(shape)
    else:
        try:
            w = np.broadcast_to(_as_float_array(weights, "weights"), shape)
        except ValueError as exc:
            raise ParameterError(f"weights must broadcast to {shape}") from exc
        if not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise ParameterError("weights must be finite and >= 0 (use 1/sigma; 0 drops a point)")
        use &= w > 0.0
    if not np.all(np.isfinite(u[use])):
        raise ParameterError(
            "u contains non-finite values at points used by the fit; exclude them with mask="
        )
    n_par = 2 if lag else 1
    n_points = int(use.sum())
    if n_points < n_par + 2:
        raise ParameterError(
            f"only {n_points} usable points for {n_par} parameter(s); record more frames or layers"
        )
    t_max = float(t[use.any(axis=1)].max())
    if t_max <= 0.0:
        raise ParameterError("all usable frames are at t = 0; record frames after the start of the shear")

    u_obs = u / U0
    u_used = u_obs[use]
    w_used = w[use]
    nu_ref = d * d / t_max          # nu such that the last frame is at t* = 1

    def unpack(x):
        nu = nu_ref * np.exp(x[0])
        t0 = x[1] * t_max if lag else 0.0
        return nu, t0

    def resid(x):
        nu, t0 = unpack(x)
        model = _model(solution, nu, t0, t, y_star, d)
        return w_used * (u_used - model[use])

    if nu0 is None:
        grid = np.linspace(np.log(1e-3), np.log(1e3), 31)
        costs = [np.sum(resid(np.array([g, 0.0][:n_par])) ** 2) for g in grid]
        x0 = np.array([grid[int(np.argmin(costs))], 0.0][:n_par])
    else:
        nu0 = _check_positive(nu0, "nu0", "m^2/s")
        x0 = np.array([np.log(nu0 / nu_ref), 0.0][:n_par])

    res = least_squares(resid, x0, jac="3-point", method="trf",
                        ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=2000)
    nu, t0 = unpack(res.x)
    dof = n_points - n_par
    s2 = 2.0 * res.cost / dof
    jac = np.atleast_2d(res.jac)
    try:
        cov_x = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov_x = np.full((n_par, n_par), np.inf)
    scale = np.array([nu, t_max][:n_par])
    cov = cov_x * np.outer(scale, scale)

    model = _model(solution, nu, t0, t, y_star, d)
    residuals = np.where(use, u_obs - model, np.nan)
    rms = float(np.sqrt(np.mean((u_used - model[use]) ** 2)))
    return CouetteFit(
        nu=float(nu),
        nu_stderr=float(np.sqrt(cov[0, 0])),
        lag_time=float(t0),
        lag_stderr=float(np.sqrt(cov[1, 1])) if lag else 0.0,
        rms=rms,
        n_points=n_points,
        residuals=residuals,
        covariance=cov,
        converged=bool(res.success),
    )
