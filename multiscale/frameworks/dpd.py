"""DPD framework: a real fluid as a Groot--Warren dissipative particle fluid.

Reduced units (``rc = m = kT = 1``); :attr:`EncodedFluid.mapping` gives the
physical length, mass, energy and time units.  Time is mapped through
viscosity (ANCHORS §5): :math:`\\tau = \\nu_{sim} r_c^2 / \\nu_{real}`, so a
viscosity measured in reduced units converts back to the real target.
"""

from __future__ import annotations

import json
import math

from multiscale._paths import data_dir
from multiscale.encoded import EncodedFluid
from multiscale.errors import ParameterError
from multiscale.fluid import Fluid
from multiscale.frameworks import dpd_theory as theory
from multiscale.frameworks.base import REDUCED, CostModel, Framework, Knob, Spec, SweepSpec

__all__ = ["DPD", "FRAMEWORK"]


def _calibration() -> list[dict]:
    path = data_dir() / "dpd_viscosity.json"
    if not path.exists():
        return []
    return json.loads(path.read_text()).get("points", [])


def measured_nu(a: float, gamma: float, rho: float, kT: float = 1.0, rtol: float = 1e-6):
    """Viscometer-measured reduced ν for this parameter set, if calibrated (else None)."""
    for pt in _calibration():
        if all(math.isclose(pt[k], v, rel_tol=1e-3) for k, v in (("a", a), ("gamma", gamma), ("density", rho), ("kT", kT))):
            return pt
    return None


class DPD(Framework):
    name = "dpd"
    description = "dissipative particle dynamics (Groot-Warren pair dpd), reduced units with a physical map"
    STYLES = (("atom", "atomic"), ("pair", "dpd"), ("fix", "nve"), ("fix", "deform"),
              ("compute", "chunk/atom"), ("fix", "ave/chunk"))
    PARAMS = {
        "a": Spec("kT/rc", required=True, low_inclusive=True, doc="conservative repulsion (0: the ideal DPD fluid)"),
        "gamma": Spec("m/tau", required=True, doc="dissipative friction"),
        "density": Spec("rc^-3", required=True, doc="bead number density"),
        "kT": Spec("energy unit", default=1.0),
        "rc": Spec("length unit", default=1.0),
        "mass": Spec("mass unit", default=1.0),
        "dt": Spec("tau", default=None, high=0.1),
        "seed": Spec("-", default=None, kind=int, high=900000000),
        "coarse_graining": Spec("water molecules per bead", default=None, high=50.0,
                                doc="N_m of the Groot-Rabone map to physical units (none: reduced units only)"),
        "nu_map": Spec("rc^2/tau", default=None, doc="reduced viscosity the time map is built on, tau = nu_map rc^2 / "
                       "nu_real (default: the calibrated value, else kinetic theory)"),
    }
    OPTIONS = {
        "coarse_graining": Spec("water molecules per bead", default=3.0, high=50.0),
        "density": Spec("rc^-3", default=3.0, high=20.0),
        "gamma": Spec("m/tau", default=4.5, high=500.0),
        "dt": Spec("tau", default=None, high=0.1),
        "resolution": Spec("beads across the box height (rc)", default=None, kind=int, low=3, high=1000),
        "dimension": Spec("-", default=3, kind=int, low=2, high=3),
        "gap": Spec("rc", default=None),
        "wall_speed": Spec("rc/tau", default=None),
        "preset": Spec("-", default="quick", kind=str),
    }

    CELL_OPTIONS = {
        "replicas": Spec("-", kind=int, low=1, low_inclusive=True, high=256, doc="independent replicas (seeds) to average"),
        "geometry": Spec("-", kind=str, choices=("lees-edwards", "walls"), doc="shear cell (only lees-edwards: sliding periodic images)"),
        "frames": Spec("-", kind=int, low=4, doc="profiles recorded per start-up"),
        "reversals": Spec("-", kind=int, low=1, low_inclusive=True, high=64, doc="start-ups (half periods) per replica"),
        "equilibration": Spec("tau", doc="time at rest before the first start-up (default: the preset's)"),
    }
    #: its region in a layered scene (frameworks/dpd_region.py; preset defaults in forcefields/coupling/layered.toml)
    REGION_OPTIONS = {
        "a": Spec("kT/rc", doc="DPD repulsion of the layer (a measured 2D set: data/dpd_viscosity_2d.json)"),
        "gamma": Spec("m/tau", doc="DPD friction of the layer (a measured 2D set)"),
        "wall_repulsion": Spec("-", doc="DPD-wall a over the layer's a"),
        "wall_friction": Spec("-", doc="DPD-wall gamma over the layer's gamma"),
        "max_speed_over_sound": Spec("-", high=1.0, doc="wall-speed limit of the layer over its sound speed"),
        "room": Spec("beads", kind=int, low=0, low_inclusive=True,
                     doc="beads left out of the lattice fill (room for the interface and wall depletion zones; "
                         "the packing note suggests it)"),
    }
    units = REDUCED
    # not re-measured on a DPD cell when written; replaced by what runs on this machine measure
    cost = CostModel(throughput=1.0e6, step_overhead=0.0, key="dpd")
    sweep = SweepSpec(reference={"a": 25.0, "gamma": 4.5, "density": 3.0, "kT": 1.0, "seed": 1},
                      design_axes=(), target_route=False,
                      units={"a": "kT/rc", "gamma": "m/tau", "density": "rc^-3", "kT": "energy unit", "rc": "length unit",
                             "mass": "mass unit", "dt": "tau", "seed": "-", "gap": "rc",
                             "coarse_graining": "water molecules per bead", "nu_map": "rc^2/tau", "wall_speed": "rc/tau",
                             "resolution": "rc", "duration": "Fo", "tolerance": "-"},
                      columns=("a", "gamma", "density", "kT", "seed", "gap", "wall_speed", "resolution"))
    tolerance = 0.05

    def systematic_uncertainty(self, enc, setup) -> dict:
        """The time map's calibration error (nu_si is only as good as the measured nu it was built on)."""
        cal = measured_nu(enc.params["a"], enc.params["gamma"], enc.params["density"], enc.params.get("kT", 1.0))
        if cal and cal.get("nu_err") and enc.fluid is not None and enc.params.get("nu_map") in (None, cal["nu"]):
            return {"time-map calibration (data/dpd_viscosity.json)": float(cal["nu_err"]) / float(cal["nu"])}
        return {}

    # ------------------------------------------------------------ encoding
    def encode(self, fluid: Fluid, **options) -> EncodedFluid:
        o = self.options(**options)
        if o["dimension"] != 3:
            raise ParameterError("the dpd framework is 3D only: pass --dimension 3 (DPD's kinetic theory and "
                                 "Groot-Rabone mapping are 3D)")
        n_m, rho, gamma = o["coarse_graining"], o["density"], o["gamma"]
        gr = theory.groot_rabone(n_m, rho)
        params = {"a": gr["a"], "gamma": gamma, "density": rho, "kT": 1.0, "rc": 1.0, "mass": 1.0, "coarse_graining": n_m}
        if o["dt"] is not None:
            params["dt"] = o["dt"]
        return self._finish(params, fluid, n_m=n_m, rc_m=gr["rc_m"], mass_kg=gr["mass_kg"])

    def viscometer_setup(self, enc: EncodedFluid, **kw):
        """The Lees-Edwards shear cell (:mod:`multiscale.frameworks.dpd_viscometer`)."""
        from multiscale.frameworks.dpd_viscometer import build_setup

        kw["preset_name"] = kw.pop("preset", "quick")
        return build_setup(enc, cost=self.cost, **kw)

    region_sets_pressure = True   # a thermal region: its pressure follows from its viscosity-mapped kT

    def region(self, enc: EncodedFluid, cell, **options):
        """This fluid as one region of a composed SI scene (:mod:`multiscale.frameworks.dpd_region`)."""
        from multiscale.frameworks.dpd_region import build_region

        return build_region(enc, cell, **options)

    def equilibrium_setup(self, enc: EncodedFluid, **kw):
        """Equilibrium box for Green-Kubo (:func:`multiscale.frameworks.dpd_viscometer.build_equilibrium`)."""
        from multiscale.frameworks.dpd_viscometer import build_equilibrium

        return build_equilibrium(enc, cost=self.cost, **kw)

    def from_params(self, params: dict, fluid: Fluid | None = None, **options) -> EncodedFluid:
        p = self.params(params)
        n_m = p.get("coarse_graining")
        gr = theory.groot_rabone(n_m, p["density"]) if n_m else {}
        return self._finish(p, fluid, n_m=n_m, rc_m=gr.get("rc_m"), mass_kg=gr.get("mass_kg"))

    def viscosity_knobs(self, enc) -> list[Knob]:
        """The time map: ``nu_map`` (tau = nu_map rc^2 / nu_real), within a factor 2 of the calibrated or kinetic value.

        The particle fluid does not change; the measured reduced viscosity is
        fixed and the reduced target follows ``nu_map``, so
        :math:`\\partial\\ln(\\nu_{meas}/\\nu_{target})/\\partial\\ln \\nu_{map} = -1`.
        """
        if "time_unit_s" not in enc.mapping:
            return []
        p = enc.params
        cal = measured_nu(p["a"], p["gamma"], p["density"], p.get("kT", 1.0))
        ref = float(cal["nu"]) if cal else float(enc.mapping["nu_kinetic_theory"])
        return [Knob("nu_map", 0.5 * ref, 2.0 * ref, exponent=-1.0, unit="rc^2/tau",
                     why_bounded="the time map within a factor 2 of the " + ("calibrated" if cal else "kinetic-theory")
                     + f" viscosity {ref:.4g}: beyond, the fluid (a, gamma, density), not its time unit, is wrong")]

    def _finish(self, p: dict, fluid, *, n_m, rc_m, mass_kg) -> EncodedFluid:
        a, gamma, rho, kT = p["a"], p["gamma"], p["density"], p["kT"]
        rc, m = p["rc"], p["mass"]
        if a < 0:
            raise ParameterError(f"a must be >= 0 (kT/rc; 0 is the ideal DPD fluid), got {a!r}: a negative "
                                 "repulsion collapses the fluid")
        nu_kin = theory.kinetic_nu(gamma, rho, kT, rc, m)
        D_kin = theory.kinetic_D(gamma, rho, kT, rc)
        cal = measured_nu(a, gamma, rho, kT)
        if p.get("nu_map") is not None:
            nu_sim, relation = p["nu_map"], (f"time map on nu_map = {p['nu_map']:.6g} rc^2/tau (given: a measured value "
                                             "when written by multiscale validate)")
        elif cal:
            nu_sim, relation = cal["nu"], (f"viscometer-measured nu = {cal['nu']:.4g} ± {cal.get('nu_err', float('nan')):.2g} "
                                           f"(data/dpd_viscosity.json: {cal.get('source', '')})")
        else:
            nu_sim, relation = nu_kin, "Groot-Warren kinetic theory (g(r)=1): nu = D/2 + 2 pi gamma rho rc^5/(1575 m); not calibrated"
        sigma = math.sqrt(2.0 * gamma * kT)
        params = {**p, "sigma": sigma}
        units = {"a": "kT/rc", "gamma": "m/tau", "density": "rc^-3", "kT": "energy unit", "rc": "length unit",
                 "mass": "mass unit", "dt": "tau", "sigma": "sqrt(2 gamma kT)", "seed": "-"}
        mapping: dict = {"nu_kinetic_theory": nu_kin, "D_kinetic_theory": D_kin,
                         "schmidt_kinetic_theory": nu_kin / D_kin,
                         "pressure_eos": rho * kT + theory.EOS_ALPHA * a * rho ** 2}
        warnings = []
        if fluid is not None and rc_m is not None:
            params["nu_map"] = nu_sim
            energy = theory.KB * fluid.temperature
            tau_natural = rc_m * math.sqrt(mass_kg / energy)
            tau = nu_sim * rc_m ** 2 / fluid.kinematic_viscosity
            mapping.update({
                "coarse_graining": n_m, "length_unit_m": rc_m, "rc_angstrom": rc_m / theory.ANGSTROM,
                "mass_unit_kg": mass_kg, "mass_unit_amu": mass_kg / theory.AMU,
                "energy_unit_J": energy, "time_unit_s": tau, "time_unit_natural_s": tau_natural,
                "time_mapping": "through viscosity: tau = nu_sim rc^2 / nu_real",
                "nu_reduced_target": nu_sim, "nu_real": fluid.kinematic_viscosity,
                "D_real_m2_s": D_kin * rc_m ** 2 / tau,
            })
            sc_real = 400.0 if "water" in fluid.name else None
            if sc_real and nu_kin / D_kin < 0.1 * sc_real:
                warnings.append(
                    f"Schmidt number {nu_kin / D_kin:.2g} vs ~{sc_real:.0f} for real water: viscosity-mapped time makes "
                    "diffusion too fast; to raise Sc increase gamma or rc, use a softer weight (pair dpd/ext), "
                    "or smoothed DPD (pair sdpd/taitwater/isothermal)")
        return EncodedFluid(framework=self.name, params=params, units=units, fluid=fluid, nu_predicted=nu_sim,
                            relation=relation, numerics={"dimension": 3, "dt": p.get("dt")}, mapping=mapping,
                            warnings=tuple(warnings))


FRAMEWORK = DPD()
