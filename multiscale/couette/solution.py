"""Exact start-up Couette solutions (walls and Lees-Edwards) and their half-time constants."""

from __future__ import annotations

import functools

import numpy as np
from scipy.optimize import brentq
from scipy.special import erfc

from multiscale.errors import ParameterError

from ._checks import _check_times, _check_unit_interval, _scalar_or_array

__all__ = ["FO_HALF", "FO_HALF_LEES_EDWARDS", "velocity", "velocity_lees_edwards", "half_time_constant"]

#: Fourier number at which the mid-gap velocity of start-up Couette flow
#: reaches a quarter of the wall speed, :math:`u^*(\mathrm{Fo}_{1/2}, 1/2) = 1/4`.
#: Computed by Brent root finding on both series of :func:`velocity`
#: (they agree to the last digit); the root is conditioned by
#: :math:`\partial u^*/\partial t^* = 2.464` so its error is below 1e-16.
FO_HALF = 0.09468695956784891

#: Half-time constant of the Lees--Edwards start-up
#: (:func:`velocity_lees_edwards`): :math:`u/U` at :math:`y^* = 3/4`
#: reaches half its steady value 1/4 (i.e. 1/8) at
#: :math:`t^* = \nu t / L^2 = \mathrm{Fo}_{1/2}/4`, exactly (see
#: :func:`velocity_lees_edwards` for the identity behind it).  By symmetry
#: :math:`y^* = 1/4` reaches :math:`-1/8` at the same time.
FO_HALF_LEES_EDWARDS = FO_HALF / 4.0

#: Below this Fourier number :func:`velocity` uses the image (erfc) series,
#: above it the Fourier series.  At the switch the image series needs
#: 3 images and the Fourier series 10 modes for full double precision.
_T_SWITCH = 0.05

#: Fourier number treated as "steady" when a solution's long-time limit is
#: needed (every mode of both built-in solutions is below exp(-9000)).
_T_STEADY = 1.0e3

#: Argument beyond which erfc(x) < 1e-18 / exponent beyond which exp(-x) is
#: negligible against 1 in double precision.
_ERFC_CUT = 6.2
_EXP_CUT = 41.5

def _velocity_fourier(t_star, y_star, terms=None):
    r"""Fourier-series branch of :func:`velocity` for 1-D arrays, t* > 0.

    .. math::

        u^* = 1 - y^* - \frac{2}{\pi}\sum_{n=1}^{N}\frac{1}{n}
              e^{-n^2\pi^2 t^*}\sin(n\pi y^*),

    with :math:`N` chosen so that :math:`N^2\pi^2 t^*_{\min} > 41.5` unless
    ``terms`` is given.
    """
    if t_star.size == 0:
        return np.empty(0)
    if terms is None:
        terms = int(np.ceil(np.sqrt(_EXP_CUT / (np.pi ** 2 * t_star.min())))) + 1
    n = np.arange(1, terms + 1, dtype=float)
    decay = np.exp(-np.multiply.outer(t_star, n ** 2 * np.pi ** 2))
    modes = np.sin(np.multiply.outer(y_star, n * np.pi)) / n
    series = np.einsum("ij,ij->i", decay, modes)
    return 1.0 - y_star - (2.0 / np.pi) * series


def _velocity_images(t_star, y_star):
    r"""Image (erfc) series branch of :func:`velocity` for 1-D arrays, t* > 0.

    .. math::

        u^* = \sum_{k=0}^{K}\left[
              \operatorname{erfc}\frac{2k + y^*}{2\sqrt{t^*}}
            - \operatorname{erfc}\frac{2k + 2 - y^*}{2\sqrt{t^*}}\right],

    with :math:`K` chosen so that :math:`2K/(2\sqrt{t^*_{\max}}) > 6.2`
    (the first neglected image is below 1e-18).
    """
    if t_star.size == 0:
        return np.empty(0)
    kmax = int(np.ceil(_ERFC_CUT * np.sqrt(t_star.max()))) + 1
    k = np.arange(0, kmax + 1, dtype=float)
    s = 2.0 * np.sqrt(t_star)[:, None]
    y = y_star[:, None]
    terms = erfc((2.0 * k + y) / s) - erfc((2.0 * k + 2.0 - y) / s)
    return terms.sum(axis=1)


def velocity(t_star, y_star, *, terms=None):
    r"""Exact start-up plane Couette velocity :math:`u^*(t^*, y^*)`.

    A Newtonian fluid at rest fills the gap :math:`0 \le y \le d`; at
    :math:`t = 0` the wall at :math:`y = 0` starts moving at :math:`U_0`
    while the wall at :math:`y = d` stays at rest.  The velocity solves
    :math:`\partial_t u = \nu\,\partial_y^2 u` with :math:`u(0,t) = U_0`,
    :math:`u(d,t) = 0`, :math:`u(y,0) = 0`:

    .. math::

        u^*(t^*, y^*) = 1 - y^* - \frac{2}{\pi}\sum_{n\ge1}\frac{1}{n}
            e^{-n^2\pi^2 t^*}\sin(n\pi y^*)

    (the steady line minus the sine series of :math:`1 - y^*`).  For small
    :math:`t^*` the Fourier series converges slowly, so below
    :math:`t^* = 0.05` the equivalent method-of-images form is used:

    .. math::

        u^*(t^*, y^*) = \sum_{k\ge0}\left[
            \operatorname{erfc}\frac{2k + y^*}{2\sqrt{t^*}}
          - \operatorname{erfc}\frac{2k + 2 - y^*}{2\sqrt{t^*}}\right].

    Each term solves the heat equation and vanishes at :math:`t^* = 0^+`
    for :math:`0 < y^* \le 1`; at :math:`y^* = 1` the two erfc of each term
    are equal (:math:`u^* = 0`), and at :math:`y^* = 0` the sum telescopes
    to :math:`\operatorname{erfc}(0) = 1`.  Uniqueness of the Dirichlet
    problem makes it the same function as the Fourier series.

    Parameters
    ----------
    t_star : float or array_like
        Fourier number :math:`t^* = \nu t/d^2` (dimensionless), finite and
        :math:`\ge 0`.
    y_star : float or array_like
        Distance from the moving wall over the gap, :math:`y/d \in [0, 1]`.
        Broadcast against ``t_star``.
    terms : int, optional
        If given, evaluate the Fourier series truncated after ``terms``
        modes everywhere (to study truncation, e.g. the report's Eq. 3).
        By default the branch and the number of terms are chosen so the
        result is exact to about 1e-15 (measured error < 1e-12 for
        :math:`t^* \in [10^{-8}, 100]`).

    Returns
    -------
    float or ndarray
        :math:`u^* = u/U_0`, with the broadcast shape of the inputs.
        :math:`u^*(0, y^*) = 0` for :math:`0 < y^* \le 1` and
        :math:`u^*(t^*, 0) = 1`.

    Raises
    ------
    ParameterError
        If a time is negative or non-finite, a position is outside
        :math:`[0, 1]`, or ``terms`` is not a positive integer.
    """
    t_star = _check_times(t_star)
    y_star = _check_unit_interval(y_star)
    t_b, y_b = np.broadcast_arrays(t_star, y_star)
    shape = t_b.shape
    t_f = t_b.ravel()
    y_f = y_b.ravel()
    out = np.empty(t_f.shape)
    if terms is not None:
        if isinstance(terms, bool) or not isinstance(terms, (int, np.integer)) or terms < 1:
            raise ParameterError(f"terms must be a positive integer or None; got {terms!r}")
        pos = t_f > 0.0
        out[pos] = _velocity_fourier(t_f[pos], y_f[pos], terms=int(terms))
    else:
        pos = t_f > 0.0
        small = pos & (t_f < _T_SWITCH)
        large = t_f >= _T_SWITCH
        out[small] = _velocity_images(t_f[small], y_f[small])
        out[large] = _velocity_fourier(t_f[large], y_f[large])
    rest = ~pos
    out[rest] = np.where(y_f[rest] == 0.0, 1.0, 0.0)
    return _scalar_or_array(out.reshape(shape))


velocity.half_point = 0.5
#: t* after which the slowest mode, exp(-pi^2 t*), is below 0.3 %
velocity.steady_fourier = 0.6


def velocity_lees_edwards(t_star, y_star):
    r"""Start-up shear flow in a Lees--Edwards periodic box.

    A fluid at rest fills a box periodic in :math:`y` with height
    :math:`L`; from :math:`t = 0` the periodic image above moves at
    :math:`+U` relative to the image below (Lees--Edwards sliding images,
    LAMMPS ``fix deform xy erate ... remap v``), so the velocity obeys the
    jump condition :math:`u(L^-, t) = u(0^+, t) + U` with a continuous
    shear stress :math:`\partial_y u(L^-) = \partial_y u(0^+)`.  Momentum is
    conserved, so the mean velocity stays zero and the steady profile is
    :math:`u/U = y/L - 1/2`.  Writing the transient as the steady line
    minus the Fourier series of the sawtooth
    :math:`y^* - 1/2 = -\sum_n \sin(2n\pi y^*)/(n\pi)` gives

    .. math::

        \frac{u}{U} = y^* - \frac{1}{2} + \frac{1}{\pi}\sum_{n\ge1}
            \frac{1}{n}e^{-4n^2\pi^2 t^*}\sin(2n\pi y^*),
        \qquad t^* = \frac{\nu t}{L^2},\quad y^* = \frac{y}{L},

    with :math:`y` measured from the bottom of the box.  Only the periodic
    modes :math:`\sin(2n\pi y^*)` appear, hence the rates
    :math:`4n^2\pi^2`.  The profile is antisymmetric about
    :math:`y^* = 1/2`, where :math:`u = 0` at all times, and
    :math:`u(0) = -U/2`, :math:`u(L) = +U/2` at all :math:`t > 0`.  Each
    half is therefore a wall-bounded Couette problem of gap :math:`L/2`
    and wall speed :math:`U/2`:

    .. math::

        \frac{u}{U}(t^*, y^*) = \begin{cases}
            \tfrac12\,u^*_{\mathrm{C}}\!\left(4t^*,\,2 - 2y^*\right), & y^* \ge 1/2,\\
           -\tfrac12\,u^*_{\mathrm{C}}\!\left(4t^*,\,2y^*\right), & y^* < 1/2,
        \end{cases}

    with :math:`u^*_{\mathrm{C}}` = :func:`velocity`; this is how the
    function is evaluated (same accuracy as :func:`velocity`).  It also
    gives the half-time constant exactly: at :math:`y^* = 3/4` the velocity
    reaches half its steady value (:math:`u/U = 1/8`) at
    :math:`t^* = \mathrm{Fo}_{1/2}/4` (:data:`FO_HALF_LEES_EDWARDS`).

    Parameters
    ----------
    t_star : float or array_like
        :math:`t^* = \nu t/L^2` (dimensionless), finite and :math:`\ge 0`.
    y_star : float or array_like
        :math:`y/L \in [0, 1]`, :math:`y` measured from the box bottom.

    Returns
    -------
    float or ndarray
        :math:`u/U` (zero-mean frame).  At :math:`t^* = 0` it is 0 inside
        the box and :math:`\mp 1/2` at :math:`y^* = 0, 1` (the boundary
        values the jump imposes).

    Raises
    ------
    ParameterError
        If a time is negative or non-finite or a position is outside [0, 1].
    """
    t_star = _check_times(t_star)
    y_star = _check_unit_interval(y_star)
    t_b, y_b = np.broadcast_arrays(t_star, y_star)
    upper = y_b >= 0.5
    xi = np.where(upper, 2.0 - 2.0 * y_b, 2.0 * y_b)
    sign = np.where(upper, 0.5, -0.5)
    out = sign * np.asarray(velocity(4.0 * t_b, xi))
    return _scalar_or_array(np.asarray(out, dtype=float))


velocity_lees_edwards.half_point = 0.75
#: slowest mode exp(-4 pi^2 t*) below 0.3 % -- four times sooner than between walls
velocity_lees_edwards.steady_fourier = 0.15
#: u(1 - y*) = -u(y*): the half-time signal can average the two mirror points
velocity_lees_edwards.odd_about_centre = True
velocity_lees_edwards.y_label = "y* = y / Ly (sliding images)"
velocity.y_label = "y* (distance from moving wall / d)"


def _steady(solution, y_star):
    return np.asarray(solution(_T_STEADY, y_star), dtype=float)


@functools.lru_cache(maxsize=64)
def _half_time_constant_cached(solution, y_star):
    return _half_time_constant_root(solution, y_star)


def _half_time_constant_root(solution, y_star):
    target = 0.5 * float(_steady(solution, y_star))
    if not np.isfinite(target) or abs(target) < 1e-12:
        raise ParameterError(
            f"the steady velocity of this solution at y*={y_star:g} is zero, so it has "
            "no half-time there; choose a reference position where the steady value is non-zero"
        )

    def f(fo):
        return float(solution(fo, y_star)) - target

    lo, hi = 1e-14, _T_STEADY
    if f(lo) * f(hi) > 0.0:
        raise ParameterError(
            f"the solution never crosses half its steady value at y*={y_star:g}; "
            "choose another reference position"
        )
    return brentq(f, lo, hi, xtol=1e-18, rtol=8.9e-16, maxiter=500)


def half_time_constant(solution=velocity, y_star=None):
    r"""Fourier number at which ``solution`` reaches half its steady value.

    Solves :math:`u^*(\mathrm{Fo}, y^*) = \tfrac12 u^*(\infty, y^*)` by Brent
    root finding.  For :func:`velocity` at :math:`y^* = 1/2` this is
    :data:`FO_HALF`; for :func:`velocity_lees_edwards` at :math:`y^* = 3/4`
    it is :data:`FO_HALF_LEES_EDWARDS`.

    Parameters
    ----------
    solution : callable, optional
        ``solution(t_star, y_star) -> u_star``; default :func:`velocity`.
    y_star : float, optional
        Reference position in [0, 1]; default ``solution.half_point``
        (1/2 when the attribute is missing).

    Returns
    -------
    float
        :math:`\mathrm{Fo}_{1/2}` (dimensionless).

    Raises
    ------
    ParameterError
        If the steady value at ``y_star`` is zero or never crossed.
    """
    if y_star is None:
        y_star = getattr(solution, "half_point", 0.5)
    y_star = float(_check_unit_interval(y_star))
    base = getattr(solution, "velocity", solution)   # a solutions.CouetteSolution wraps the function
    if base is velocity and y_star == 0.5:
        return FO_HALF
    if base is velocity_lees_edwards and y_star in (0.25, 0.75):
        return FO_HALF_LEES_EDWARDS
    try:
        return _half_time_constant_cached(solution, y_star)
    except TypeError:  # unhashable callable: no caching
        return _half_time_constant_root(solution, y_star)
