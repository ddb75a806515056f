"""Random non-overlapping placement of equal disks (2D) or spheres (3D) at a solid fraction.

Random sequential addition (RSA): centres are drawn uniformly in the allowed
region one after another and kept when they clear every earlier body by
``2 R + min_gap`` (periodic along the periodic axes).  Each seed is one
configuration.  Two limits bound what can be asked:

* random close packing -- no random packing of equal bodies is denser:
  2D disks :math:`\\phi_{rcp} \\approx 0.82` (Berryman 1983, Phys. Rev. A 27, 1053)
  to 0.84 (O'Hern, Silbert, Liu, Nagel 2003, Phys. Rev. E 68, 011306);
  3D spheres 0.64 (Scott & Kilgour 1969, J. Phys. D 2, 863; Berryman 1983).
  A fraction at or above it is refused outright;
* the RSA jamming limit -- sequential addition cannot go beyond
  :math:`\\phi_{rsa} = 0.547` for disks (Hinrichsen, Feder, Jossang 1986,
  J. Stat. Phys. 44, 793) and 0.38 for spheres (Cooper 1988, Phys. Rev. A
  38, 522: 0.3841); the gap kept between bodies and the walls lower it
  further.  Past it placement fails after its attempts and says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["LIMITS", "PlacementError", "Packing", "check_fraction", "place"]

#: packing limits of equal bodies by dimension, with sources
LIMITS = {
    2: {"rcp": 0.82, "rcp_range": (0.82, 0.84), "rsa": 0.547, "body": "disks",
        "rcp_source": "Berryman 1983 (0.82); O'Hern et al. 2003 (0.84)",
        "rsa_source": "Hinrichsen, Feder & Jossang 1986 (0.547)"},
    3: {"rcp": 0.64, "rcp_range": (0.634, 0.64), "rsa": 0.38, "body": "spheres",
        "rcp_source": "Scott & Kilgour 1969; Berryman 1983 (0.64)",
        "rsa_source": "Cooper 1988 (0.3841)"},
}


class PlacementError(ParameterError):
    """The bodies cannot be placed without overlap (exit code 2)."""


@dataclass(frozen=True)
class Packing:
    """One configuration.

    Attributes
    ----------
    centres : ndarray, shape (n, dim)
        Body centres (box units, m).
    radius : float
        Body radius (m).
    seed : int
    attempts : int
        Trial centres drawn.
    """

    centres: np.ndarray
    radius: float
    seed: int
    attempts: int


def check_fraction(fraction: float, dimension: int) -> None:
    """Refuse a solid fraction at or above random close packing (PlacementError)."""
    lim = LIMITS[dimension]
    if not (0.0 <= fraction < lim["rcp"]):
        raise PlacementError(
            f"solid fraction {fraction:g} is at or above random close packing of {lim['body']} "
            f"({lim['rcp_range'][0]:g}-{lim['rcp_range'][1]:g}, {lim['rcp_source']}): no random packing exists; "
            f"use --solid-fraction below {lim['rsa']:g} (random sequential addition jams there, {lim['rsa_source']})")


def place(count: int, radius: float, lo, hi, periodic, *, seed: int, min_gap: float = 0.0, snap=None,
          max_attempts: int | None = None, dimension: int | None = None) -> Packing:
    """Place *count* bodies of *radius* with centres in the box [lo, hi] by random sequential addition.

    Parameters
    ----------
    count : int
    radius : float
        Body radius (m).
    lo, hi : sequence of float
        Bounds of the centres (m); along a periodic axis they are the box edges.
    periodic : sequence of bool
        Periodic axes (distances use the minimum image with period ``hi - lo``).
    seed : int
        Configuration seed.
    min_gap : float
        Surface-to-surface clearance kept between bodies (m).
    snap : callable, optional
        ``snap(centre) -> centre`` (a lattice site); the clearance is checked on the snapped centres.
    max_attempts : int, optional
        Trial centres before giving up (default ``2000 * count + 1000``).

    Returns
    -------
    Packing

    Raises
    ------
    PlacementError
        When fewer than *count* fit (the message says how many did and what to change).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    per = np.asarray(periodic, bool)
    dim = len(lo) if dimension is None else dimension
    if np.any(hi < lo):
        raise PlacementError(f"bodies of radius {radius:.3g} m do not fit in the cell: the allowed centre range "
                             "is empty; lower --particle-radius or widen the gap")
    period = hi - lo
    rng = np.random.default_rng(seed)
    need = 2.0 * radius + min_gap
    max_attempts = 2000 * count + 1000 if max_attempts is None else max_attempts
    centres: list[np.ndarray] = []
    attempts = 0
    while len(centres) < count and attempts < max_attempts:
        attempts += 1
        c = lo + rng.random(len(lo)) * period
        if snap is not None:
            c = np.asarray(snap(c), float)
        if centres:
            diff = np.asarray(centres) - c
            diff[:, per] -= period[per] * np.round(diff[:, per] / np.where(period[per] > 0, period[per], 1.0))
            if np.min(np.einsum("ij,ij->i", diff, diff)) < need * need * (1 - 1e-12):
                continue
        centres.append(c)
    if len(centres) < count:
        lim = LIMITS.get(dim, LIMITS[2])
        raise PlacementError(   # kept under the CLI's 300-character line
            f"placed only {len(centres)} of {count} {lim['body']} of radius {radius:.3g} m without overlap "
            f"(random sequential addition jams at {lim['rsa']:g}, {lim['rsa_source']}, lower with the clearance "
            "and walls): lower --solid-fraction or --particle-radius, or enlarge the cell "
            f"(--length-ratio{', --depth-layers' if dim == 3 else ''})")
    return Packing(np.asarray(centres).reshape(count, len(lo)), float(radius), int(seed), attempts)


def nominal_fraction(count: int, radius: float, volume: float, dimension: int) -> float:
    """count * (pi R^2 or 4/3 pi R^3) / volume."""
    v = math.pi * radius ** 2 if dimension == 2 else 4.0 / 3.0 * math.pi * radius ** 3
    return count * v / volume
