"""Dissipative particle dynamics: kinetic theory and the coarse-graining map.

Reduced units throughout (``rc = m = kT = 1`` unless stated).  Groot and
Warren (1997) kinetic theory for the standard weight :math:`w = 1 - r/r_c`
(radial distribution taken as 1):

.. math::

    D = \\frac{45\\,k_BT}{2\\pi\\gamma\\rho r_c^3}, \\qquad
    \\nu = \\frac{D}{2} + \\frac{2\\pi\\gamma\\rho r_c^5}{1575\\,m}, \\qquad
    Sc = \\nu / D .

Groot and Rabone (2001) map :math:`N_m` water molecules to one bead:

.. math::

    a = \\frac{(16 N_m - 1)\\,k_BT}{2 \\cdot 0.101\\,\\rho}, \\quad
    r_c = 3.107\\,(\\rho N_m)^{1/3}\\ \\text{Å}, \\quad m = 18 N_m\\ \\text{amu}.

Theory is an order-of-magnitude guide: measured viscosities differ
(g(r) is not 1), which is why multiscale measures them in the viscometer.
"""

from __future__ import annotations

import math

__all__ = ["kinetic_D", "kinetic_nu", "schmidt", "groot_rabone", "AMU", "KB", "ANGSTROM", "EOS_ALPHA"]

AMU = 1.66053906660e-27   # kg
KB = 1.380649e-23         # J/K
ANGSTROM = 1e-10          # m
EOS_ALPHA = 0.101         # Groot-Warren EOS p = rho kT + alpha a rho^2 (rho >~ 2)


def kinetic_D(gamma: float, rho: float, kT: float = 1.0, rc: float = 1.0) -> float:
    """Self-diffusion coefficient, reduced units (rc²/τ)."""
    return 45.0 * kT / (2.0 * math.pi * gamma * rho * rc ** 3)


def kinetic_nu(gamma: float, rho: float, kT: float = 1.0, rc: float = 1.0, m: float = 1.0) -> float:
    """Kinematic viscosity, reduced units (rc²/τ): kinetic + dissipative parts."""
    return 0.5 * kinetic_D(gamma, rho, kT, rc) + 2.0 * math.pi * gamma * rho * rc ** 5 / (1575.0 * m)


def schmidt(gamma: float, rho: float, kT: float = 1.0, rc: float = 1.0, m: float = 1.0) -> float:
    return kinetic_nu(gamma, rho, kT, rc, m) / kinetic_D(gamma, rho, kT, rc)


def groot_rabone(n_m: float, rho: float = 3.0, kT: float = 1.0) -> dict:
    """Conservative repulsion and physical scales for N_m molecules of water per bead."""
    return {
        "a": (16.0 * n_m - 1.0) * kT / (2.0 * EOS_ALPHA * rho),
        "rc_m": 3.107 * (rho * n_m) ** (1.0 / 3.0) * ANGSTROM,
        "mass_kg": 18.0 * n_m * AMU,
        "mass_amu": 18.0 * n_m,
    }
