"""Shared machinery of frameworks: validated parameter sets and options.

Like a PySPH scheme's ``configure(**kw)``, everything a user passes is
checked against a declared schema on assignment: unknown keys and
non-positive or non-finite numbers raise :class:`ParameterError` naming the
key, its unit and the accepted range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from multiscale.errors import ParameterError

__all__ = ["Spec", "validate", "FrameworkBase"]


@dataclass(frozen=True)
class Spec:
    """Declaration of one parameter: unit, default, bounds, description."""

    unit: str
    default: Any = None
    low: float | None = 0.0        # exclusive lower bound (None: unbounded)
    high: float | None = None      # inclusive upper bound
    kind: type = float
    doc: str = ""
    required: bool = False


def _check(name: str, spec: Spec, value: Any) -> Any:
    if spec.kind is bool:
        if isinstance(value, bool):
            return value
        raise ParameterError(f"{name} must be true or false, got {value!r}")
    if spec.kind is str:
        return str(value)
    if isinstance(value, bool):  # float(True) == 1.0: a TOML/JSON true is not a number
        raise ParameterError(f"{name} must be a number ({spec.unit}), got {str(value).lower()}")
    try:
        v = spec.kind(value)
        if spec.kind is int and float(value) != v:
            raise ValueError
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be {'an integer' if spec.kind is int else 'a number'}"
                             f" ({spec.unit}), got {value!r}") from None
    if not math.isfinite(float(v)):
        raise ParameterError(f"{name} must be finite ({spec.unit}), got {value!r}")
    if spec.low is not None and not v > spec.low:
        raise ParameterError(f"{name} must be > {spec.low:g} ({spec.unit}), got {value!r}")
    if spec.high is not None and v > spec.high:
        raise ParameterError(f"{name} must be <= {spec.high:g} ({spec.unit}), got {value!r}")
    return v


def validate(values: Mapping[str, Any], schema: Mapping[str, Spec], what: str) -> dict:
    """Check *values* against *schema*; fill defaults; reject unknown keys."""
    unknown = sorted(set(values) - set(schema))
    if unknown:
        raise ParameterError(f"unknown {what} {', '.join(map(repr, unknown))}; accepted: {', '.join(sorted(schema))}")
    out = {}
    for name, spec in schema.items():
        if name in values and values[name] is not None:
            out[name] = _check(name, spec, values[name])
        elif spec.required:
            raise ParameterError(f"{what} {name!r} ({spec.unit}) is required")
        else:
            out[name] = spec.default
    return out


class FrameworkBase:
    """Common behaviour: option/parameter validation and the styles list.

    Subclasses set ``name``, ``description``, ``STYLES``, ``PARAMS`` (the
    ``--params`` schema) and ``OPTIONS`` (numerics accepted by ``encode``).
    """

    name = ""
    description = ""
    STYLES: tuple = ()
    PARAMS: Mapping[str, Spec] = {}
    OPTIONS: Mapping[str, Spec] = {}

    def required_styles(self) -> list[tuple[str, str]]:
        return list(self.STYLES)

    def options(self, **options: Any) -> dict:
        return validate(options, self.OPTIONS, f"{self.name} option")

    def params(self, params: Mapping[str, Any]) -> dict:
        return validate(params, self.PARAMS, f"{self.name} parameter")

    def __repr__(self) -> str:
        return f"<framework {self.name!r}: {self.description}>"
