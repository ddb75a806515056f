r"""Start-up Couette flow: exact solutions and viscosity estimators.

The virtual viscometer shears a particle fluid that starts at rest and
measures how fast momentum diffuses across the gap.  This module holds the
continuum answer the measurement is compared with, and the estimators that
turn recorded velocity profiles into a kinematic viscosity.

Reduced variables
-----------------
For a gap of width :math:`d` (m), a wall speed :math:`U_0` (m/s) and a
kinematic viscosity :math:`\nu` (m²/s),

.. math::

    t^* = \frac{\nu t}{d^2}, \qquad y^* = \frac{y}{d}, \qquad
    u^* = \frac{u}{U_0},

where :math:`t^*` is the Fourier number and, for the wall-bounded problem,
:math:`y` is the distance from the **moving** wall.

Two geometries are covered:

* :func:`velocity` -- plane Couette flow between a wall moving at
  :math:`U_0` (at :math:`y^* = 0`) and a wall at rest (at :math:`y^* = 1`).
* :func:`velocity_lees_edwards` -- a :math:`y`-periodic box of height
  :math:`L` whose periodic images slide at :math:`U` relative to each other
  (Lees--Edwards boundaries).  Here "gap" means :math:`L` and :math:`y` is
  measured from the bottom of the box.

Every estimator (:func:`nu_from_half_time`, :func:`fit_profiles`,
:func:`steady_slip`) takes the solution as a ``solution`` callable
``solution(t_star, y_star) -> u_star`` so the same code serves both
geometries (and any user-supplied solution with the same signature).
A solution may carry a ``half_point`` attribute (the :math:`y^*` of its
natural half-time reference point); :func:`velocity` uses 1/2 and
:func:`velocity_lees_edwards` uses 3/4.

Only :mod:`numpy` and :mod:`scipy` are imported.

One concept per module: :mod:`.solution` (the exact solutions and their half-time
constants), :mod:`.dimensionless` (Re, Ma, d²/ν), and the estimators :mod:`.half_time`,
:mod:`.fit` and :mod:`.slip`.
"""

from .dimensionless import diffusion_time, mach, reynolds
from .fit import CouetteFit, fit_profiles
from .half_time import nu_from_half_time
from .slip import SlipFit, steady_slip
from .solution import FO_HALF, FO_HALF_LEES_EDWARDS, half_time_constant, velocity, velocity_lees_edwards

__all__ = [
    "FO_HALF",
    "FO_HALF_LEES_EDWARDS",
    "CouetteFit",
    "SlipFit",
    "velocity",
    "velocity_lees_edwards",
    "half_time_constant",
    "nu_from_half_time",
    "fit_profiles",
    "steady_slip",
    "reynolds",
    "mach",
    "diffusion_time",
]
