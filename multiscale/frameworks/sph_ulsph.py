"""The SMD ``smd/ulsph`` fluid pair term of the ``sph`` framework: artificial or Newtonian viscosity.

Two viscosity routes share one pair style (Tait EOS, density continuity):

* **artificial** (the default of the ``sph`` encoding): Monaghan's linear term q1 alone,
  without gradient correction; the viscosity emerges as :math:`\\nu = C q_1 c_0 h` and is
  calibrated (``data/sph_viscosity_model.json``).  It is calibrated on fluids that stay near
  their square lattice: a fluid displaced at random by 0.2 h reads 1.34 x the model in the
  SPH cell (docs/coupling.md, "Fifth pass"), so anything that disorders the fluid (a thermal
  neighbour, suspended bodies) moves its viscosity.
* **Newtonian** (``viscosity_newtonian = MU``): SMD's ``*VISCOSITY_NEWTON mu`` with
  ``*GRADIENT_CORRECTION``, a physical viscous stress from the corrected velocity gradient,
  plus a small q1 that only stabilises (ANCHORS §9: without it alternate rows drift apart).
  Its viscosity is

  .. math::

      \\nu = \\mu / \\rho_0 + C q_1 c_0 h,

  the second term the calibrated artificial part.  Measured in the quick SPH cell at a
  layered water layer's numbers (c0 = 0.0622 m/s, h = 5e-5 m, s = 0.05, E = 1e6 Pa;
  docs/coupling.md, "Sixth pass"): nu_fit / (mu/rho0) = 1.023, 1.057, 1.124 at q1 = 0.05,
  0.1, 0.2 (slope C = 0.192, intercept 0.990); for nu = 5.4e-6 m^2/s 1.007 and 1.025 at
  q1 = 0.05, 0.2; by the wall stress the fluid displaced at random by 0.1 / 0.2 h at the
  start reads 1.014 / 1.019 x against 1.003 ordered (the artificial route: 1.041 / 1.339
  against 0.981).
"""

from __future__ import annotations

from multiscale import viscosity_model as _vm
from multiscale.errors import ParameterError
from multiscale.scene import PairTerm

__all__ = ["STABILISER_Q1", "ulsph_term", "newtonian_mu"]

#: q1 that stabilises the Newtonian route (its artificial part is ~3.5 % of water's nu in a layered cell)
STABILISER_Q1 = 0.05


def _f(x: float) -> str:
    return f"{x:.10g}"


def newtonian_mu(nu: float, rho0: float, c0: float, h: float, model: dict, q1: float = STABILISER_Q1) -> float:
    """Dynamic viscosity mu (Pa s) that gives kinematic viscosity *nu* (m^2/s) with the stabiliser *q1*.

    Raises ParameterError when the stabiliser alone is already as viscous as *nu*.
    """
    nu_art = _vm.predict(model, q1, c0, h)
    if not nu > nu_art:
        raise ParameterError(f"nu = {nu:.3g} m^2/s is below the stabilising artificial viscosity of the Newtonian "
                             f"SPH route ({nu_art:.3g} m^2/s at q1 = {q1:g}, c0 = {c0:.3g} m/s, h = {h:.3g} m): "
                             "lower c0 or the spacing")
    return rho0 * (nu - nu_art)


def ulsph_term(types: str, rho0: float, c0: float, q1: float, mu: float | None = None, *, origin: str) -> PairTerm:
    """The fluid-fluid ``smd/ulsph`` pair term: artificial viscosity q1, or Newtonian mu (Pa s) + q1."""
    if mu is None:
        return PairTerm("smd/ulsph", "*DENSITY_CONTINUITY *VELOCITY_GRADIENT *NO_GRADIENT_CORRECTION",
                        [(types, types, f"*COMMON {_f(rho0)} {_f(c0)} {_f(q1)} 1.0 0.0 *EOS_TAIT 7 *END")],
                        origin=origin)
    if not mu > 0:
        raise ParameterError(f"the Newtonian viscosity mu must be positive, got {mu:g} Pa s")
    return PairTerm("smd/ulsph", "*DENSITY_CONTINUITY *VELOCITY_GRADIENT *GRADIENT_CORRECTION",
                    [(types, types, f"*COMMON {_f(rho0)} {_f(c0)} {_f(q1)} 1.0 0.0 *EOS_TAIT 7 "
                                    f"*VISCOSITY_NEWTON {_f(mu)} *END")],
                    origin=origin)
