"""The dimensionless groups of a Couette cell: Reynolds, Mach, the diffusion time d^2/nu."""

from __future__ import annotations

from ._checks import _check_positive, _check_speed

__all__ = ["reynolds", "mach", "diffusion_time"]

def reynolds(U0, d, nu):
    r"""Reynolds number of the gap, :math:`\mathrm{Re} = |U_0|\,d/\nu`.

    Parameters
    ----------
    U0 : float
        Wall speed (m/s).
    d : float
        Gap (m).
    nu : float
        Kinematic viscosity (m²/s).

    Returns
    -------
    float
        Dimensionless Reynolds number.
    """
    U0 = _check_speed(U0)
    d = _check_positive(d, "d", "m")
    nu = _check_positive(nu, "nu", "m^2/s")
    return abs(U0) * d / nu


def mach(U0, c0):
    r"""Mach number of the wall, :math:`\mathrm{Ma} = |U_0|/c_0`.

    Parameters
    ----------
    U0 : float
        Wall speed (m/s).
    c0 : float
        Speed of sound of the (weakly compressible) fluid (m/s).

    Returns
    -------
    float
        Dimensionless Mach number.
    """
    U0 = _check_speed(U0)
    c0 = _check_positive(c0, "c0", "m/s")
    return abs(U0) / c0


def diffusion_time(d, nu):
    r"""Viscous diffusion time of the gap, :math:`\tau = d^2/\nu`.

    Parameters
    ----------
    d : float
        Gap (m).
    nu : float
        Kinematic viscosity (m²/s).

    Returns
    -------
    float
        :math:`\tau` (s); :math:`t^* = t/\tau`.
    """
    d = _check_positive(d, "d", "m")
    nu = _check_positive(nu, "nu", "m^2/s")
    return d * d / nu
