"""The half-time estimator: nu from the time the mid-gap velocity takes to reach half its steady value."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from multiscale.errors import ParameterError

from ._checks import _as_float_array, _check_positive, _check_speed, _check_times, _check_unit_interval
from .solution import _steady, half_time_constant, velocity

__all__ = ["nu_from_half_time"]

def nu_from_half_time(t, u_mid, d, U0, solution=velocity, *, y_star=None):
    r"""Kinematic viscosity from the half-time of one velocity history.

    The reduced velocity :math:`u^*(t) = u(t)/U_0` recorded at the
    reference position :math:`y^*` is interpolated with a monotone cubic
    Hermite (PCHIP) interpolant; :math:`t_{1/2}` is its first crossing of
    half the steady value (1/4 at mid-gap for wall-bounded Couette), and

    .. math::

        \nu = \frac{\mathrm{Fo}_{1/2}\, d^2}{t_{1/2}}.

    At mid-gap :math:`\partial u^*/\partial t^* = 2.464` at the half-time,
    so :math:`\delta\nu/\nu \approx 4.29\,\delta u^*`: noise of 0.01 in
    :math:`u^*` is about 4 % in :math:`\nu`.  With noisy data the *first*
    crossing is biased early; use :func:`fit_profiles` for noisy runs.

    Parameters
    ----------
    t : array_like, shape (T,)
        Times since the start of the shear (s), finite, :math:`\ge 0`,
        strictly increasing, at least 3 frames.
    u_mid : array_like, shape (T,)
        Velocity at the reference position (m/s, same unit as ``U0``).
    d : float
        Gap (m); for Lees--Edwards the box height :math:`L`.
    U0 : float
        Wall speed (m/s); for Lees--Edwards the velocity jump :math:`U`.
    solution : callable, optional
        Exact solution ``solution(t_star, y_star)``; default :func:`velocity`.
    y_star : float, optional
        Where ``u_mid`` was recorded, as a fraction of ``d`` (from the
        moving wall; from the box bottom for Lees--Edwards).  Default
        ``solution.half_point`` (1/2 for :func:`velocity`, 3/4 for
        :func:`velocity_lees_edwards`).  Any position with a non-zero
        steady value works; :math:`\mathrm{Fo}_{1/2}` is recomputed there.

    Returns
    -------
    nu : float
        Kinematic viscosity (m²/s).
    t_half : float
        Half-time :math:`t_{1/2}` (s).

    Raises
    ------
    ParameterError
        For invalid inputs, if the first frame is already past the half
        value, or if the curve never reaches it (run longer).
    """
    d = _check_positive(d, "d", "m")
    U0 = _check_speed(U0)
    t = _check_times(t, "t")
    u_mid = _as_float_array(u_mid, "u_mid")
    if t.ndim != 1 or u_mid.shape != t.shape:
        raise ParameterError(
            f"t and u_mid must be 1-D arrays of the same length; got shapes {t.shape} and {u_mid.shape}"
        )
    if t.size < 3:
        raise ParameterError(
            f"need at least 3 frames to find a half-time, got {t.size}; record the profile more often"
        )
    if np.any(np.diff(t) <= 0.0):
        raise ParameterError("t must be strictly increasing; sort the frames and drop duplicates")
    if not np.all(np.isfinite(u_mid)):
        raise ParameterError("u_mid contains non-finite values; drop or repair those frames")
    if y_star is None:
        y_star = getattr(solution, "half_point", 0.5)
    y_star = float(_check_unit_interval(y_star, "y_star"))
    fo_half = half_time_constant(solution, y_star)
    target = 0.5 * float(_steady(solution, y_star))
    # orient so the curve rises towards a positive target
    sign = 1.0 if target > 0.0 else -1.0
    g = sign * u_mid / U0 - sign * target
    above = np.nonzero(g >= 0.0)[0]
    if above.size == 0:
        raise ParameterError(
            f"the velocity at y*={y_star:g} never reaches half its steady value "
            f"(u*={target:g}; largest seen {sign * g.max() + target:g}); run longer, or check "
            "that U0 and the wall-distance convention are right"
        )
    i = int(above[0])
    if i == 0:
        raise ParameterError(
            "the first frame is already at or past half the steady velocity; "
            "record frames from the start of the shear (t = 0)"
        )
    if g[i] == 0.0:
        t_half = float(t[i])
    else:
        interp = PchipInterpolator(t, g)
        t_half = float(brentq(lambda s: float(interp(s)), t[i - 1], t[i], xtol=1e-15 * t[i], rtol=8.9e-16))
    if t_half <= 0.0:
        raise ParameterError("the half-time came out as t = 0; record frames from the start of the shear")
    return fo_half * d * d / t_half, t_half
