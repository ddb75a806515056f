"""An SPH layer of a composed 2D scene in SI units (``framework.region``).

The layer is the SPH viscometer cell's fluid (``smd/ulsph``, Tait EOS, a Newtonian mu or an
artificial viscosity q1; rigid wall rows touch it through ``smd/hertz``) on
the scene's lattice.  It is athermal and adapts to its neighbour: packed
``precompression`` denser than rho0, its Tait pressure
:math:`P = B((1+s)^7 - 1)`, :math:`B = \\rho_0 c_0^2/7`, must equal the
pressure the scene asks it to hold, which fixes the sound speed

.. math::

    c_0 = \\sqrt{7 P / (\\rho_0 ((1+s)^7 - 1))},

and, on the artificial route, q1 follows from the calibrated viscosity model
(:func:`multiscale.frameworks.sph.viscosity_model`) for the fluid's ν,
corrected for the layer's precompression: the model was calibrated in the
SPH cell at that cell's s (2 %), and the measured ν grows with s
(:data:`PRECOMPRESSION_LADDER`, :func:`precompression_factor`; +11 % at the
layer's 5 %), so ``q1 = q1_model(ν / f(s))``.

With ``viscosity = "newtonian"`` (the default) the layer's viscosity is a physical input
instead (:mod:`multiscale.frameworks.sph_ulsph`): SMD's Newtonian viscous
stress with gradient correction, mu = rho0 (nu - C q1 c0 h) at the stabiliser
q1 = 0.05.  Its viscosity does not depend on the fluid's order (the artificial
route reads 1.34 x when the fluid is disordered by 0.2 h, the Newtonian one
1.02 x), which matters beside a thermal region that agitates it; no
precompression correction is applied (measured 1.003 x by the wall stress at
the layer's s = 0.05, against the artificial route's 1.11).
Mass per particle is rho h^2 (the fluid's mass density on the lattice);
the SPH density variable reads rho (1 + s).
"""

from __future__ import annotations

import math

from multiscale import viscosity_model as _vm
from multiscale.errors import ParameterError
from multiscale.frameworks.sph_ulsph import STABILISER_Q1, newtonian_mu, ulsph_term
from multiscale.scene import PairTerm, Part

__all__ = ["build_region", "DEFAULTS", "PRECOMPRESSION_LADDER", "precompression_factor"]

DEFAULTS = {"precompression": 0.05, "mach": 0.1, "contact_stiffness": 1.0e9, "viscosity": "newtonian"}
TAIT_EXPONENT = 7
KERNEL_FACTOR = 1.25
#: nu_fit / model against the precompression s, measured in the quick SPH cell at the calibration's other
#: numbers (c0 = 0.2 m/s, q1 = 3.039, h = 5e-5 m, E = 1e9 Pa, U0 = 1e-3 m/s; nu model 5.4e-6 m^2/s):
#: ``multiscale viscometer sph --params p.toml --precompression S --json`` (docs/coupling.md, "The SPH layer's
#: viscosity").  Linear in s within 0.4 %; checked on the layer's own numbers (c0 0.0622, E 1e6, s 0.05):
#: 1.09 (water, q1 1.62) and 1.09 (nu 5.4e-6 at U0/2) against the ladder's 1.109.
PRECOMPRESSION_LADDER = ((0.01, 0.9727), (0.02, 1.0143), (0.03, 1.0516), (0.05, 1.1246), (0.08, 1.2324))


def precompression_factor(s: float, calibrated: float | None = None) -> float:
    """Measured nu at precompression *s* over nu at the calibration's *calibrated* s (-).

    Least-squares line through :data:`PRECOMPRESSION_LADDER`; *calibrated* defaults to the SPH
    viscometer cell's precompression (``forcefields/sph/viscometer.toml``), where the viscosity model
    was calibrated.  Outside the ladder's s range the line is extrapolated (the caller notes it).
    """
    from multiscale.frameworks.sph_viscometer import preset

    s_cal = float(preset("quick")["precompression"] if calibrated is None else calibrated)
    xs = [p[0] for p in PRECOMPRESSION_LADDER]
    ys = [p[1] for p in PRECOMPRESSION_LADDER]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return (my + slope * (s - mx)) / (my + slope * (s_cal - mx))


def _f(x: float) -> str:
    return f"{x:.10g}"


def build_region(enc, cell, *, precompression=None, mach=None, contact_stiffness=None, viscosity=None):
    """The SPH :class:`~multiscale.coupling.region.Region` of *enc* filling *cell* (SI units)."""
    from multiscale.coupling.region import Region
    from multiscale.frameworks.sph import viscosity_model
    from multiscale.frameworks.sph_viscometer import criteria as sph_criteria

    if cell.pressure is None or not cell.pressure > 0:
        raise ParameterError("an SPH region adapts to its neighbour's pressure: the scene must give one "
                             "(pair it with a thermal region)")
    s = float(precompression if precompression is not None else DEFAULTS["precompression"])
    ma = float(mach if mach is not None else DEFAULTS["mach"])
    E = float(contact_stiffness or enc.params.get("contact_stiffness") or DEFAULTS["contact_stiffness"])
    route = str(viscosity or DEFAULTS["viscosity"])   # checked against SPH.REGION_OPTIONS by the scene
    if not 0 < s <= 0.2:
        raise ParameterError(f"precompression must be in (0, 0.2], got {s:g}")
    rho = float(enc.params["density"])
    nu = float(enc.fluid.kinematic_viscosity if enc.fluid is not None else enc.nu_predicted)
    h = cell.spacing
    P = float(cell.pressure)
    B = P / ((1.0 + s) ** TAIT_EXPONENT - 1.0)
    c0 = math.sqrt(TAIT_EXPONENT * B / rho)
    # the linear fit, not the local surface: PRECOMPRESSION_LADDER is nu_fit over the *linear* model's nu, so the
    # correction and its base must be the same model (the held surface, G = 0.1853 at the layer's s = 0.073,
    # agrees with the calibration's own trend there -- G = 0.182 at s = 0.1 -- but not with this ladder's base)
    model = _vm.global_form(viscosity_model(2))
    notes = []
    if route == "newtonian":
        q1 = q1_model = STABILISER_Q1
        f_s = 1.0
        mu = newtonian_mu(nu, rho, c0, h, model, q1)
        what = (f"Newtonian viscosity mu = {mu:.4g} Pa s (nu minus the stabiliser q1 = {q1:g}'s calibrated part), "
                "gradient correction")
    else:
        mu = None
        f_s = precompression_factor(s)
        q1_model = _vm.invert_q1(model, nu, c0, h)
        q1 = _vm.invert_q1(model, nu / f_s, c0, h)
        what = (f"artificial viscosity q1 = {q1:.3g} (viscosity model {q1_model:.3g} / {f_s:.3g}, the measured "
                f"precompression factor at s = {s:g})")
    s_lo, s_hi = PRECOMPRESSION_LADDER[0][0], PRECOMPRESSION_LADDER[-1][0]
    if route == "artificial" and not s_lo <= s <= s_hi:
        notes.append(f"SPH precompression {s:g} is outside the measured ladder [{s_lo:g}, {s_hi:g}]: the "
                     f"precompression correction of q1 (x {1 / f_s:.3g}) is an extrapolation")
    lo, hi = (model.get("valid", {}).get("q1") or (None, None))
    if route == "artificial" and lo is not None and not lo <= q1 <= hi:
        notes.append(f"SPH q1 = {q1:.3g} is outside the viscosity model's calibrated range [{lo:g}, {hi:g}]: "
                     "the layer's nu is an extrapolation")
    kr = KERNEL_FACTOR * h
    r_contact = 0.5 * h * math.sqrt(0.5)
    t, g, w = cell.type, cell.group, cell.wall_type
    ylo, yhi = cell.y_range
    Lx = cell.length
    name = enc.fluid.name if enc.fluid is not None else "custom"
    setup = [Part(f"{g}: SPH particles on the lattice, rows {cell.rows[0]}..{cell.rows[1]}, packed {100 * s:g} % "
                  f"denser than rho0 (sph region, {name})", [
        f"lattice sq {_f(h)} origin 0.5 0.0 0.0",
        f"region {g}_rows block 0 {_f(Lx)} {_f(ylo)} {_f(yhi)} {_f(-0.5 * h)} {_f(0.5 * h)} units box",
        f"create_atoms {t} region {g}_rows",
        f"group {g} type {t}",
        f"set group {g} volume {_f(h * h)}",
        f"set group {g} smd/mass/density {_f(rho)}",
        f"set group {g} volume {_f(h * h / (1 + s))}",
        f"set group {g} diameter {_f(2 * kr)}",
        f"set group {g} smd/contact/radius {_f(r_contact)}"])]
    pair = [
        ulsph_term(str(t), rho, c0, q1, mu, origin=f"{g}: SPH, Tait EOS + {what}, c0 = {c0:.3g} m/s"),
        PairTerm("smd/hertz", "1.0", [(str(min(t, w)), str(max(t, w)), f"{E:.6g}  # SPH-wall Hertz contacts")],
                 origin=f"{g}: SPH-wall Hertz contacts, E = {E:.3g} Pa"),
    ]
    fixes = [Part(f"{g}: updated-Lagrangian SPH integration (sph region)",
                  [f"fix integrate_{g} {g} smd/integrate_ulsph"], styles=[("fix", "smd/integrate_ulsph")])]
    U_max = ma * c0
    crit = sph_criteria(h, rho, c0, U_max, nu, E, s, q1=q1, kernel_radius=kr)
    n_part = int(round(Lx / h)) * cell.n_rows
    return Region(
        origin=f"sph region ({name})", type=t, group=g, setup=setup, pair=pair, fixes=fixes, criteria=crit,
        density=rho, nu=nu, sets_pressure=False, pressure=P, kT=None, max_wall_speed=U_max,
        interface={"hertz": {"E": E}},
        info={"c0": c0, "q1": q1, "q1_model": q1_model, "viscosity_route": route, "viscosity_newtonian": mu, "precompression_factor": f_s, "precompression": s,
              "tait_B": B, "contact_stiffness": E, "kernel_radius": kr, "mach_limit": ma},
        n_particles=n_part, speed_limit=5.0 * U_max + 0.5 * c0, notes=notes)
