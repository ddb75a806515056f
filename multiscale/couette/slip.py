"""Wall slip from the steady profile against the exact steady solution."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multiscale.errors import ParameterError

from ._checks import _as_float_array, _check_positions, _check_positive, _check_speed
from .solution import _steady, velocity

__all__ = ["SlipFit", "steady_slip"]

@dataclass(frozen=True)
class SlipFit:
    r"""Result of :func:`steady_slip`.

    Attributes
    ----------
    slip_top : float
        Slip at :math:`y = 0` (the moving wall), fraction of :math:`U_0`.
    slip_bottom : float
        Slip at :math:`y = d` (the wall at rest), fraction of :math:`U_0`.
    shear_rate : float
        Slope of the fitted line, :math:`\partial u/\partial y` (1/s).
    intercept : float
        Fitted velocity at :math:`y = 0` (m/s).
    rms : float
        RMS deviation of the central points from the line, fraction of
        :math:`U_0`.
    n_points : int
        Number of layers used.
    """

    slip_top: float
    slip_bottom: float
    shear_rate: float
    intercept: float
    rms: float
    n_points: int


def steady_slip(y, u_steady, d, U0, *, solution=velocity, central=0.8):
    r"""Wall slip from a straight-line fit to the steady profile.

    A line :math:`u_\ell(y) = a + b y` is fitted to the layers with
    :math:`|y/d - 1/2| \le \text{central}/2` (the central 80 % of the gap
    by default, away from wall layering) and extrapolated to the walls.
    For wall-bounded Couette flow (:math:`y` from the moving wall)

    .. math::

        s_\text{top} = \frac{U_0 - u_\ell(0)}{U_0}, \qquad
        s_\text{bottom} = \frac{u_\ell(d) - 0}{U_0}.

    Positive values mean the fluid lags the moving wall and is dragged by
    the resting one, i.e. the measured shear rate is
    :math:`(1 - s_\text{top} - s_\text{bottom})\,U_0/d`: both reduce the
    shear the walls impose.  Negative values mean overshoot.  For a general
    ``solution`` with steady profile :math:`u^*_\infty(y^*)` and steady
    slope sign :math:`\sigma = \operatorname{sign}(u^*_\infty(1) - u^*_\infty(0))`,
    :math:`s_\text{top} = \sigma\,[u^*_\ell(0) - u^*_\infty(0)]` and
    :math:`s_\text{bottom} = \sigma\,[u^*_\infty(1) - u^*_\ell(1)]`, which
    reduces to the formulas above and keeps "positive = reduced shear" for
    Lees--Edwards, where the names refer to :math:`y = 0` (box bottom) and
    :math:`y = L` respectively.

    Parameters
    ----------
    y : array_like, shape (Y,)
        Layer positions (m) in ``[0, d]``, from the moving wall
        (from the box bottom for Lees--Edwards).
    u_steady : array_like, shape (Y,)
        Steady (time-averaged) velocity (m/s, unit of ``U0``).
    d : float
        Gap (m), or the Lees--Edwards box height.
    U0 : float
        Wall speed (m/s), or the Lees--Edwards velocity jump.
    solution : callable, optional
        Exact solution whose :math:`t^* \to \infty` limit is the reference
        profile; default :func:`velocity` (:math:`1 - y^*`).
    central : float, optional
        Fraction of the gap, centred on the mid-plane, used in the fit
        (0 < central <= 1).

    Returns
    -------
    SlipFit

    Raises
    ------
    ParameterError
        For invalid inputs or fewer than 3 layers in the central band.
    """
    d = _check_positive(d, "d", "m")
    U0 = _check_speed(U0)
    y_star = _check_positions(y, d)
    u_steady = _as_float_array(u_steady, "u_steady")
    if u_steady.shape != y_star.shape:
        raise ParameterError(
            f"u_steady must have the same shape as y {y_star.shape}; got {u_steady.shape}"
        )
    central = float(central)
    if not (0.0 < central <= 1.0):
        raise ParameterError(f"central must be a fraction in (0, 1]; got {central!r}")
    sel = np.abs(y_star - 0.5) <= 0.5 * central + 1e-12
    sel &= np.isfinite(u_steady)
    if sel.sum() < 3:
        raise ParameterError(
            f"only {int(sel.sum())} finite layers in the central {100 * central:g} % of the gap; "
            "use more layers (at least 3) or widen central"
        )
    us = u_steady[sel] / U0
    slope, icpt = np.polyfit(y_star[sel], us, 1)
    line0, line1 = icpt, icpt + slope
    ref0 = float(_steady(solution, 0.0))
    ref1 = float(_steady(solution, 1.0))
    sigma = 1.0 if ref1 >= ref0 else -1.0
    rms = float(np.sqrt(np.mean((us - (icpt + slope * y_star[sel])) ** 2)))
    return SlipFit(
        slip_top=float(sigma * (line0 - ref0)),
        slip_bottom=float(sigma * (ref1 - line1)),
        shear_rate=float(slope * U0 / d),
        intercept=float(icpt * U0),
        rms=rms,
        n_points=int(sel.sum()),
    )
