"""Trajectory analyses for mutual diffusion (MDAnalysis ``AnalysisBase`` classes).

* :class:`KirkwoodBuff` -- Kirkwood–Buff integrals with finite-size corrections,
* :class:`VanHove` -- self and distinct van Hove functions, MSD, α₂,
* :class:`ConcentrationProfile` -- per-species profiles along an axis or radially,
* :class:`GreenKubo` -- transport coefficients from time correlations.

Importing this package does not import MDAnalysis: the classes load on
first access.  Thermodynamic relations live in :mod:`.thermo` (NumPy only).
"""

from __future__ import annotations

import importlib

_LAZY = {
    "KirkwoodBuff": ".kirkwood_buff",
    "VanHove": ".van_hove",
    "ConcentrationProfile": ".profiles",
    "GreenKubo": ".green_kubo",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'multiscale.analysis' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
