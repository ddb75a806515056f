r"""Estimators of the layered viscometer: interface velocity, slopes, slip, temperatures, heat flow.

Everything here works on arrays already read from a run (no LAMMPS):

* the steady profile of each layer is fitted by a straight line on its
  interior bins (the bins touching a wall or the interface are left out:
  that is where the discreteness of the two methods shows); the two lines
  extrapolated to the interface plane give the interface velocity (their
  mean) and the interface slip (their difference);
* the slope ratio is lower over upper, to compare with eta2/eta1;
* per-layer temperatures are profile-unbiased (the centre-of-mass velocity
  of every y-bin is removed before the kinetic energy is counted), in units
  of the thermal region's kT;
* the heat flow is the power of the cross forces on the athermal region;
* the steady wall stress is the walls' tangential force per length (the
  force ``fix setforce`` removes from each rigid wall row), the one
  estimator of the layers' steady viscosities that does not rest on the
  start-up: for one fluid it is :math:`\eta U_0/d`, for two
  :math:`U_0/(d_1/\eta_1 + d_2/\eta_2)`, and the per-layer viscosity is
  :math:`\tau/\dot\gamma_k` with the layer's interior slope;
* each layer's own viscosity in the transient (:func:`layer_viscosities`):
  the whole profile fitted by the exact two-layer solution with the two
  layers' viscosities scaled by free factors (and a start delay); a one-nu
  fit of a cell whose layers differ reads neither of them;
* the packing of a layer is its particles per bin over the lattice's (one
  row of ``nx`` per bin) in the bins away from the walls and the interface:
  a region is placed at the lattice's density, and depletion zones at the
  interface or a wall squeeze the rest of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["LineFit", "fit_layer", "InterfaceFit", "interface_fit", "transient_rms", "interface_mixing_profile",
           "layer_temperature", "WallStress", "wall_stress", "packing", "LayerViscosities", "layer_viscosities"]


@dataclass(frozen=True)
class LineFit:
    """u = slope (y - y0) + value_at_y0 fitted on *n* bins, with standard errors."""

    slope: float
    slope_stderr: float
    value: float        # at the reference height y0
    value_stderr: float
    y0: float
    n: int


def fit_layer(y: np.ndarray, u: np.ndarray, y0: float) -> LineFit:
    """Least-squares straight line through (y, u), evaluated at *y0* (same units as y)."""
    y = np.asarray(y, float)
    u = np.asarray(u, float)
    ok = np.isfinite(u)
    y, u = y[ok], u[ok]
    if len(y) < 3:
        raise ParameterError(f"only {len(y)} bins to fit a layer's steady profile: need 3 or more "
                             "(use a thicker layer or a finer resolution)")
    A = np.column_stack([y - y0, np.ones_like(y)])
    coef, res, *_ = np.linalg.lstsq(A, u, rcond=None)
    dof = max(1, len(y) - 2)
    resid = u - A @ coef
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    return LineFit(float(coef[0]), float(np.sqrt(cov[0, 0])), float(coef[1]), float(np.sqrt(cov[1, 1])), float(y0),
                   int(len(y)))


@dataclass(frozen=True)
class InterfaceFit:
    """Steady two-layer profile reduced to what the exact solution predicts (fractions of U0)."""

    lower: LineFit
    upper: LineFit
    interface_velocity: float     # mean of the two extrapolations, / U0
    interface_slip: float         # upper minus lower extrapolation, / U0
    slope_ratio: float            # lower over upper
    slope_ratio_stderr: float


def interface_fit(y, u_steady, y_interface: float, d: float, U0: float, *, lower_bins, upper_bins) -> InterfaceFit:
    """Fit both layers' steady profiles (boolean masks select the interior bins) and meet them at the interface."""
    y = np.asarray(y, float)
    u = np.asarray(u_steady, float) / U0
    lo = fit_layer(y[lower_bins], u[lower_bins], y_interface)
    up = fit_layer(y[upper_bins], u[upper_bins], y_interface)
    ratio = lo.slope / up.slope if up.slope != 0 else float("nan")
    err = abs(ratio) * float(np.hypot(lo.slope_stderr / lo.slope, up.slope_stderr / up.slope)) if lo.slope else float("nan")
    return InterfaceFit(lo, up, 0.5 * (lo.value + up.value), up.value - lo.value, ratio, err)


@dataclass(frozen=True)
class LayerViscosities:
    """Each layer's kinematic viscosity over its target (-), fitted to the whole profile, and the start delay (s)."""

    lower: float
    lower_stderr: float
    upper: float
    upper_stderr: float
    lag_time: float
    rms: float          # of the residual, in U0


def layer_viscosities(t, y, u_star, model) -> LayerViscosities:
    r"""Both layers' viscosities from the whole profile: the two-layer fit with one factor per layer.

    Minimises

    .. math::

        \sum_{i,j}\left[u^*_{ij} - \frac{u_{a\nu_1,\,b\nu_2}(\max(t_i - t_0, 0), y_j)}{U_0}\right]^2

    over :math:`(\ln a, \ln b, t_0)`, with :math:`u_{\nu_1,\nu_2}` the exact start-up of the two-layer cell
    *model* (:class:`~multiscale.two_layer.TwoLayerCouette`; densities and thicknesses held).  Standard errors
    from the Jacobian at the optimum, :math:`C = s^2 (J^\mathsf{T}J)^{-1}`, as for
    :func:`multiscale.couette.fit_profiles` (frames taken as independent).

    Parameters
    ----------
    t : array_like, shape (T,)
        Times since the wall started (s).
    y : array_like, shape (Y,)
        Bin heights from the wall at rest (m).
    u_star : array_like, shape (T, Y)
        Measured velocity over U0.
    model : TwoLayerCouette
        The cell at its target viscosities.

    Returns
    -------
    LayerViscosities
        ``lower = a``, ``upper = b`` (fractions of each layer's target).

    Examples
    --------
    >>> import numpy as np
    >>> from multiscale.two_layer import TwoLayerCouette
    >>> cell = TwoLayerCouette(5e-4, 5e-4, 1000.0, 1e-6, 1000.0, 1e-6, 1e-3)
    >>> fast = TwoLayerCouette(5e-4, 5e-4, 1000.0, 1.1e-6, 1000.0, 1e-6, 1e-3)
    >>> t, y = np.linspace(0.01, 0.8, 20), np.linspace(0.0, 1e-3, 11)
    >>> f = layer_viscosities(t, y, fast.velocity(t[:, None], y[None, :]) / 1e-3, cell)
    >>> round(f.lower, 4), round(f.upper, 4)
    (1.1, 1.0)
    """
    from scipy.optimize import least_squares

    from multiscale.two_layer import TwoLayerCouette

    t, y, u = np.asarray(t, float), np.asarray(y, float), np.asarray(u_star, float)
    if u.shape != (t.size, y.size):
        raise ParameterError(f"u_star must have shape (len(t), len(y)) = {(t.size, y.size)}, got {u.shape}")
    ok = np.isfinite(u)
    if ok.sum() < 5:
        raise ParameterError("fewer than 5 finite profile points: no two-viscosity fit")
    scale = model.steady_time

    def residual(p):
        cell = TwoLayerCouette(model.d1, model.d2, model.rho1, math.exp(p[0]) * model.nu1, model.rho2,
                               math.exp(p[1]) * model.nu2, model.U0)
        tt = np.clip(t - p[2] * scale, 0.0, None)
        return (np.asarray(cell.velocity(tt[:, None], y[None, :])) / model.U0 - u)[ok]

    fit = least_squares(residual, [0.0, 0.0, 0.0], x_scale=[0.05, 0.05, 1e-3],
                        bounds=([-2.0, -2.0, -0.1], [2.0, 2.0, 0.1]))
    r = fit.fun
    dof = max(1, r.size - 3)
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.inv(fit.jac.T @ fit.jac)
        err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        err = np.full(3, np.nan)
    a, b = math.exp(fit.x[0]), math.exp(fit.x[1])
    return LayerViscosities(lower=a, lower_stderr=a * float(err[0]), upper=b, upper_stderr=b * float(err[1]),
                            lag_time=float(fit.x[2] * scale), rms=float(np.sqrt(np.mean(r ** 2))))


def transient_rms(u_star: np.ndarray, u_exact: np.ndarray) -> float:
    """RMS of u* - u*_exact over every recorded frame and bin (both fractions of U0)."""
    diff = np.asarray(u_star, float) - np.asarray(u_exact, float)
    diff = diff[np.isfinite(diff)]
    return float(np.sqrt(np.mean(diff ** 2))) if diff.size else float("nan")


def _masked_mean(values, mask) -> tuple[float, float]:
    """Mean and standard error of the finite *values* in *mask* (NaN error for one value)."""
    v = np.asarray(values, float)[np.asarray(mask, bool)]
    v = v[np.isfinite(v)]
    if not v.size:
        return float("nan"), float("nan")
    err = float(np.std(v, ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")
    return float(np.mean(v)), err


def layer_temperature(y, temperature, mask) -> tuple[float, float]:
    """Mean and standard error of the binned temperature over the bins in *mask*."""
    return _masked_mean(temperature, mask)


@dataclass(frozen=True)
class WallStress:
    """Steady tangential stress on each wall (Pa), with standard errors; ``value`` is their weighted mean."""

    bottom: float
    bottom_stderr: float
    top: float
    top_stderr: float
    samples: int          # independent start-ups (replicas) behind each figure; 1: no error bars

    def _weights(self) -> list[float]:
        return [1.0 / e ** 2 if e > 0 and np.isfinite(e) else 0.0 for e in (self.bottom_stderr, self.top_stderr)]

    @property
    def value(self) -> float:
        w = self._weights()
        if sum(w) == 0:
            return 0.5 * (self.bottom + self.top)
        return (w[0] * self.bottom + w[1] * self.top) / sum(w)

    @property
    def stderr(self) -> float:
        total = sum(self._weights())
        return float(1.0 / np.sqrt(total)) if total > 0 else float("nan")


def _mean_and_error(per_run: list[np.ndarray]) -> tuple[float, float]:
    """Mean of the runs' means; the error is their spread (independent start-ups), NaN for one run.

    Block errors of one run are not used: the wall force of a thermal layer is correlated over the slowest
    mode of the gap, i.e. over the steady part itself (one quick-cell run: blocks read 0.47 x tau where
    reference replicas scatter by 0.67 x tau per run; docs/coupling.md, fifth pass).
    """
    means = [float(np.mean(v)) for v in per_run if len(v)]
    if not means:
        return float("nan"), float("nan")
    if len(means) > 1:
        return float(np.mean(means)), float(np.std(means, ddof=1) / np.sqrt(len(means)))
    return means[0], float("nan")


def wall_stress(forces: list[np.ndarray], length: float, steady_step: float) -> WallStress:
    """Steady shear stress on the two walls from ``fix ave/time`` rows of (step, F_bottom_x, F_top_x).

    Parameters
    ----------
    forces : list of array, shape (n, 3)
        One array per start-up: the step (counted from the start of the shear) and the x force (N per metre of
        depth in 2D) the fluid exerts on the bottom (fixed) and top (moving) wall rows, window-averaged.
    length : float
        Periodic length Lx (m).
    steady_step : float
        First step of the steady part (windows ending at or before it are left out).

    Returns
    -------
    WallStress
        ``bottom`` = <F_bottom>/Lx and ``top`` = -<F_top>/Lx (Pa): in steady Couette flow both equal the
        shear stress, the fluid dragging the fixed wall forward and the moving one back.
    """
    if not (length > 0 and np.isfinite(length)):
        raise ParameterError(f"the cell length must be a positive length in m, got {length!r}")
    rows = [np.asarray(f, float) for f in forces if np.asarray(f).ndim == 2 and np.asarray(f).shape[1] >= 3]
    steady = [f[f[:, 0] > steady_step] for f in rows]
    bottom = _mean_and_error([f[:, 1] / length for f in steady])
    top = _mean_and_error([-f[:, 2] / length for f in steady])
    return WallStress(bottom[0], bottom[1], top[0], top[1], sum(1 for f in steady if len(f)))


def interface_mixing_profile(series, interface_row: int) -> dict:
    """How many of the lower region's particles sit above the interface plane, and how that grows.

    Parameters
    ----------
    series : array, shape (frames, bins)
        Lower-region particles per bin (bins in y order, bin k = row k) over the shear, frame by frame.
    interface_row : int
        First row of the upper region (the plane is half a row below it).

    Returns
    -------
    dict
        ``interface_mixing`` (the second half of the shear), ``interface_mixing_first`` and
        ``interface_mixing_last`` (its first and last tenth): fractions of the lower particles above the plane.
    """
    c = np.asarray(series, float)
    if c.ndim != 2 or len(c) < 2:
        raise ParameterError(f"need a (frames, bins) series of at least two frames, got shape {c.shape}")
    total = np.maximum(c.sum(axis=1), 1e-300)
    frac = c[:, interface_row:].sum(axis=1) / total
    tenth = max(1, len(c) // 10)
    return {"interface_mixing": float(np.mean(frac[len(c) // 2:])),
            "interface_mixing_first": float(np.mean(frac[:tenth])),
            "interface_mixing_last": float(np.mean(frac[-tenth:]))}


def packing(counts, nx: int, mask) -> tuple[float, float]:
    """Mean particles per bin over the lattice's *nx* in the bins of *mask*, with its standard error."""
    if nx < 1:
        return float("nan"), float("nan")
    mean, err = _masked_mean(counts, mask)
    return mean / nx, err / nx
