"""Argument checks shared by the Couette solutions and estimators (typed ParameterError, never a bare
ValueError)."""

from __future__ import annotations

import numpy as np

from multiscale.errors import ParameterError


def _as_float_array(value, name):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"{name} must be a number or an array of numbers; got {value!r}"
        ) from exc
    return arr


def _check_times(t_star, name="t_star"):
    t_star = _as_float_array(t_star, name)
    if not np.all(np.isfinite(t_star)):
        raise ParameterError(
            f"{name} contains non-finite values (NaN or inf); pass finite times"
        )
    if np.any(t_star < 0.0):
        raise ParameterError(
            f"{name} contains negative values (min {t_star.min():g}); "
            "times are measured from the start of the shear and must be >= 0"
        )
    return t_star


def _check_unit_interval(y_star, name="y_star"):
    y_star = _as_float_array(y_star, name)
    if not np.all(np.isfinite(y_star)):
        raise ParameterError(f"{name} contains non-finite values; pass finite positions")
    if np.any((y_star < 0.0) | (y_star > 1.0)):
        raise ParameterError(
            f"{name} must lie in [0, 1] (got min {y_star.min():g}, max {y_star.max():g}); "
            "divide positions by the gap and measure them from the reference wall"
        )
    return y_star


def _check_positive(value, name, unit):
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a positive number in {unit}; got {value!r}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{name} must be a positive finite number in {unit}; got {value!r}")
    return v


def _check_speed(value, name="U0"):
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a non-zero speed in m/s; got {value!r}") from exc
    if not np.isfinite(v) or v == 0.0:
        raise ParameterError(
            f"{name} must be a finite, non-zero speed (m/s or consistent units); got {value!r}"
        )
    return v


def _check_positions(y, d, name="y"):
    """Return y/d as an array in [0, 1], tolerating round-off at the ends."""
    y = _as_float_array(y, name)
    if y.ndim != 1 or y.size == 0:
        raise ParameterError(f"{name} must be a non-empty 1-D array of positions; got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ParameterError(f"{name} contains non-finite positions; pass finite layer positions")
    y_star = y / d
    tol = 1e-9
    if np.any((y_star < -tol) | (y_star > 1.0 + tol)):
        raise ParameterError(
            f"{name}/d must lie in [0, 1] (got {y_star.min():g} .. {y_star.max():g}); "
            "measure positions from the moving wall (from the box bottom for "
            "Lees-Edwards) in the same length unit as d"
        )
    return np.clip(y_star, 0.0, 1.0)


def _scalar_or_array(out):
    return out[()] if out.ndim == 0 else out
