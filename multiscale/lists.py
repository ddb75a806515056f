"""The one parser of comma-separated lists on the command line (``--levels``, ``--frames``, ``--lags``, ...),
and of comma-separated ``KEY=VALUE`` pairs (an inline fluid, a layer's region options)."""

from __future__ import annotations

import math
from typing import Callable

from multiscale.errors import ParameterError, shorten

__all__ = ["parse_list", "parse_pairs", "MAX_ITEMS"]

#: longest list accepted (a million-point grid is refused before anything is planned)
MAX_ITEMS = 10_000


def parse_list(text: str, what: str, *, kind: Callable = float, low: float | None = None,
               low_inclusive: bool = False, high: float | None = None, unique: bool = False,
               example: str = "1,2,5") -> list:
    """``"1,2,5"`` -> ``[1.0, 2.0, 5.0]``, every item checked; ParameterError naming *what* otherwise.

    Parameters
    ----------
    text : str
    what : str
        The flag, for messages (``"--levels"``).
    kind : type
        ``float`` or ``int``.
    low, high : float, optional
        Bounds (``low`` exclusive unless *low_inclusive*; ``high`` inclusive).
    unique : bool
        Refuse repeated values.
    example : str
        Shown in messages.
    """
    if not isinstance(text, str):
        raise ParameterError(f"{what} must be text like {example}")
    items = [x.strip() for x in text.split(",")]
    if not text.strip() or any(not x for x in items):
        raise ParameterError(f"{what} {shorten(repr(text), 60)}: empty item; write comma-separated values like {example}")
    if len(items) > MAX_ITEMS:
        raise ParameterError(f"{what}: {len(items)} values is more than {MAX_ITEMS}; split the study")
    out = []
    for x in items:
        try:
            v = float(x)
            if kind is int:
                if not math.isfinite(v) or v != int(v):
                    raise ValueError
                v = int(v)
        except (ValueError, OverflowError):
            name = "an integer" if kind is int else "a number"
            raise ParameterError(f"{what}: {shorten(repr(x), 40)} is not {name}; write values like {example}") from None
        if not math.isfinite(v):
            raise ParameterError(f"{what}: {shorten(repr(x), 40)} must be finite")
        if low is not None and not (v >= low if low_inclusive else v > low):
            raise ParameterError(f"{what}: {shorten(repr(x), 40)} must be {'>=' if low_inclusive else '>'} {low:g}")
        if high is not None and v > high:
            raise ParameterError(f"{what}: {shorten(repr(x), 40)} must be <= {high:g}")
        out.append(v)
    if unique and len(set(out)) != len(out):
        raise ParameterError(f"{what} {shorten(repr(text), 60)}: repeated value; list each value once")
    return out


def parse_pairs(text: str, what: str, *, example: str = "key=value,key=value") -> dict[str, str]:
    """``"a=1,b=x"`` -> ``{"a": "1", "b": "x"}`` (values stay text: the caller's schema converts them).

    ParameterError naming *what* on an item without ``=``, an empty key or a repeated key.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f"{what} must be text like {example}")
    items = [x.strip() for x in text.split(",")]
    if len(items) > MAX_ITEMS:
        raise ParameterError(f"{what}: {len(items)} items, more than {MAX_ITEMS}")
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise ParameterError(f"{what} {shorten(repr(text), 60)}: {shorten(repr(item), 30)} is not KEY=VALUE; "
                                 f"write {example}")
        if key in out:
            raise ParameterError(f"{what}: {shorten(repr(key), 30)} is given twice")
        out[key] = value
    return out
