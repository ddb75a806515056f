"""SPH framework: a real fluid as an SMD updated-Lagrangian SPH fluid (SI units).

The particle fluid is LAMMPS' MACHDYN ``smd/ulsph`` with a Tait equation of
state (exponent 7) and Monaghan's linear artificial viscosity ``Q1``; walls
are rigid particles that touch the fluid through ``smd/hertz`` contacts
(seed report §4.1-4.2).  Viscosity is not an input of this fluid: it
emerges from ``q1``, ``c0`` and the spacing ``h`` (report §3.2, §5.3):

.. math::

    \\hat\\nu = C\\, q_1\\, c_0\\, h

with :math:`C` from the calibrated model in ``data/sph_viscosity_model.json``
(fitted on viscometer sweeps, one entry per dimension: the 2D cell and the
3D cell of :mod:`multiscale.frameworks.sph_viscometer`) or, without it, from Monaghan's relation
:math:`\\nu = \\alpha c_0 h_{ij} / (2(d+2))` halved for a one-sided term.
:func:`encode` inverts the relation for ``q1``.
"""

from __future__ import annotations

import json
import math

from multiscale import viscosity_model as _vm
from multiscale._paths import data_dir
from multiscale.encoded import EncodedFluid
from multiscale.errors import ParameterError
from multiscale.fluid import Fluid
from multiscale.frameworks.base import SI, CostModel, Framework, Knob, Spec, SweepSpec

__all__ = ["SPH", "FRAMEWORK", "viscosity_model"]

TAIT_EXPONENT = 7
MACH_MAX = 0.3       # beyond this the fluid is not weakly compressible: refused
MACH_TARGET = 0.1    # report §3.2 (Morris): c0 >= U0 / 0.1
RE_TARGET = 0.05     # report §5.4: an optimal viscometer has Re << 0.1
Q1_CENTRE = 10.0     # default q1 when the model gives no centre of its calibrated range
WALL_LAYERS_MIN = 12  # report §5.4.1: ~6 density layers near each wall


def viscosity_model(dimension: int = 2) -> dict:
    """The ν̂ = C q1^a c0^b h^c model (exponents 1 unless fitted; :mod:`multiscale.viscosity_model`):
    calibrated if ``data/sph_viscosity_model.json`` exists, else theory."""
    path = data_dir() / "sph_viscosity_model.json"
    if path.exists():
        model = json.loads(path.read_text())
        if str(dimension) in model.get("by_dimension", {}):
            m = dict(model["by_dimension"][str(dimension)])
            m.setdefault("source", str(path.name))
            m["calibrated"] = True
            return m
    # Monaghan (2005) nu = alpha h c /(2(d+2)) with h the kernel support; one-sided (approach only) ~ half
    return {"C": 1.0 / (4.0 * (dimension + 2)), "calibrated": False,
            "relation": f"theory: nu = q1 c0 h / {4 * (dimension + 2)} (Monaghan, one-sided; not calibrated)",
            "valid": {}}


#: sweepable names and their units (SI)
SWEEP_UNITS = {"q1": "-", "c0": "m/s", "spacing": "m", "gap": "m", "wall_speed": "m/s", "density": "kg/m^3",
               "viscosity": "m^2/s", "resolution": "particles across the gap", "seed": "-", "duration": "Fo",
               "tolerance": "-", "kernel_radius": "m", "contact_stiffness": "Pa", "dt": "s",
               "solid_fraction": "-", "particle_radius": "m", "configurations": "-", "length_ratio": "-",
               "dimension": "-"}


class SPH(Framework):
    name = "sph"
    description = "smoothed particle hydrodynamics (SMD updated-Lagrangian ulsph + Hertz walls), SI units"
    STYLES = (("atom", "smd"), ("pair", "smd/ulsph"), ("pair", "smd/hertz"),
              ("fix", "smd/integrate_ulsph"), ("compute", "smd/rho"), ("fix", "ave/chunk"))
    PARAMS = {
        "density": Spec("kg/m^3", required=True),
        "c0": Spec("m/s", required=True, doc="artificial speed of sound"),
        "q1": Spec("-", required=True, doc="linear artificial-viscosity coefficient"),
        "spacing": Spec("m", required=True, doc="initial particle spacing h (l0)"),
        "kernel_radius": Spec("m", default=None, doc="SPH kernel radius of one particle"),
        "viscosity_newtonian": Spec("Pa s", default=None, low=0.0,
                                    doc="physical dynamic viscosity mu (SMD *VISCOSITY_NEWTON with gradient "
                                        "correction); q1 then only stabilises (frameworks/sph_ulsph.py)"),
        "contact_stiffness": Spec("Pa", default=None, doc="Hertz stiffness E of fluid-wall contacts"),
        "dt": Spec("s", default=None),
        "seed": Spec("-", default=None, kind=int, high=900000000),
    }
    OPTIONS = {
        "resolution": Spec("particles across the gap", default=20, kind=int, low=4, high=400),
        "dimension": Spec("-", default=2, kind=int, low=1, high=3),
        "gap": Spec("m", default=1e-3),
        "wall_speed": Spec("m/s", default=1e-3),
        "c0": Spec("m/s", default=None),
        "mach": Spec("-", default=None, high=MACH_MAX),
        "q1": Spec("-", default=None),
        "preset": Spec("-", default="quick", kind=str),
    }
    CELL_OPTIONS = {
        "length_ratio": Spec("-", doc="cell length / gap (periodic along x)"),
        "contact_stiffness": Spec("Pa", doc="Hertz stiffness E of the fluid-wall contacts (overrides the preset)"),
        "precompression": Spec("-", low=0.0, low_inclusive=True, high=0.5,
                               doc="fraction by which the fluid is packed denser than rho0 against the walls"),
        "frames": Spec("-", kind=int, low=4, doc="profiles recorded during the measured stage"),
        "reversal": Spec("-", kind=bool, doc="reverse the wall after the steady state (report §5.1, tagged particles)"),
        "depth_layers": Spec("-", kind=int, low=0, doc="3D: fluid layers along the periodic z (1 = the report's pseudo-3D)"),
        "wall_packing": Spec("-", kind=str, choices=("interlocked", "square"),
                             doc="wall rows offset h/2 (interlocked) or on the fluid columns (square, the report's)"),
        "stop": Spec("-", kind=str, choices=("steady", "transient"),
                     doc="end the measured stage at the steady state or once the transient fit converged"),
        "equilibration": Spec("d/c0", low=0.0, low_inclusive=True, doc="rest stage before the shear, acoustic times"),
        # mixed scenes (multiscale.suspension): rigid disks, salting, a meshed wall
        "solid_fraction": Spec("-", low=0.0, low_inclusive=True, high=1.0,
                               doc="area fraction of suspended rigid disks (refused at random close packing)"),
        "particle_radius": Spec("m", doc="radius of the suspended disks, their no-slip surface (default 2.75 spacings)"),
        "configurations": Spec("-", kind=int, low=1, low_inclusive=True, high=100,
                               doc="random configurations (replicas) per fraction (default 3)"),
        "salt": Spec("-", kind=str, doc="KIND:FRACTION, a second particle kind mixed into the fluid "
                     "(kinds: grain, thin)"),
        "wall_mesh": Spec("-", kind=str, doc="ASCII or binary STL surface back-mapped onto the bottom wall"),
    }
    #: its region in a layered scene (frameworks/sph_region.py; preset defaults in forcefields/coupling/layered.toml)
    REGION_OPTIONS = {
        "precompression": Spec("-", high=0.2, doc="fraction the layer is packed denser than rho0 (sets c0 from the "
                                                  "neighbour's pressure)"),
        "mach": Spec("-", high=0.3, doc="wall-speed limit U0/c0 of the layer"),
        "contact_stiffness": Spec("Pa", doc="Hertz stiffness E of the layer's wall and interface contacts"),
        "viscosity": Spec("-", kind=str, choices=("artificial", "newtonian"),
                          doc="artificial (calibrated q1) or newtonian (physical mu, order-independent; "
                              "frameworks/sph_ulsph.py)"),
    }
    units = SI
    # Particle-steps per second on one idle core (2-core x86_64, LAMMPS 2025.7.22 wheel), measured on the
    # quick cell with 156-2064 particles by CPU time (benchmarks/stability_matrix.py --throughput);
    # replaced by what runs on this machine measure (multiscale.throughput).
    cost = CostModel(throughput=1.9e6, step_overhead=1.6e-5, key="sph")
    #: the quick cell (seed report Table 4 geometry at 20 particles across the gap) and the report's design (§5.3)
    sweep = SweepSpec(
        reference={"q1": 10.0, "c0": 0.2, "spacing": 5e-5, "gap": 1e-3, "wall_speed": 1e-3, "density": 1000.0, "seed": 1},
        design_axes=("wall_speed", "gap", "q1", "c0", "spacing"), target_route=True, units=SWEEP_UNITS,
        columns=("density", "viscosity", "q1", "c0", "spacing", "resolution", "gap", "wall_speed", "seed"),
        ladder=(8, 12, 16, 24, 32, 48, 64))
    tolerance = 0.02
    presets = ("quick", "reference", "seed-table4")
    KERNEL_FACTOR = 1.25   # kernel radius / spacing (pair support 2.5 h)

    def model(self, dimension: int = 2) -> dict:
        """The viscosity model this framework encodes with (:func:`viscosity_model`; a subclass may rescale it)."""
        return viscosity_model(dimension)

    def no_equilibrium_reason(self) -> str:
        return ("SPH here is athermal (kT = 0 in the report's Eq. 1), so equilibrium stress fluctuations vanish; "
                "the second route is the viscometer's steady wall shear stress (nu_stress)")

    def model_signature(self) -> dict:
        """C and exponents of the calibrated 2D model (and the 3D model's, when it is not linear): another
        model turns a target into other q1/c0."""
        def sig(m):
            out = {"C": float(f"{float(m['C']):.12g}"),
                   "exponents": {k: float(f"{v:.12g}") for k, v in _vm.exponents(m).items()}}
            if m.get("form") == "local":
                out["local"] = [float(f"{v:.12g}") for v in m["local"]["g"]]
            return out

        s = sig(self.model(2))
        m3 = self.model(3)
        if m3.get("form") not in (None, "linear"):   # a linear 3D model kept the 2D-only signature (old hashes)
            s["3d"] = sig(m3)
        return s

    def viscosity_knobs(self, enc) -> list[Knob]:
        """q1 within the calibrated range of the model, then c0 between the Mach floor and 3x the grip limit."""
        model = self.model(int(enc.numerics.get("dimension", 2)))
        valid = model.get("valid", {})
        q_lo, q_hi = valid.get("q1", (0.5, 200.0))
        p = enc.params
        ex = _vm.log_slopes(model, float(p["q1"]), float(p["c0"]), float(p["spacing"]), enc.numerics.get("gap"))
        U0 = float(enc.numerics.get("wall_speed", 1e-3))
        c_lo = U0 / MACH_TARGET
        c_hi = max(c_lo, valid.get("c0", (c_lo, 10 * c_lo))[1])
        return [Knob("q1", float(q_lo), float(q_hi), exponent=float(ex.get("q1", 1.0)), unit="-",
                     why_bounded="calibrated range of the viscosity model"),
                Knob("c0", float(c_lo), float(c_hi), exponent=float(ex.get("c0", 1.0)), unit="m/s",
                     why_bounded=f"Mach U0/c0 <= {MACH_TARGET} below, calibrated range above")]

    def corrected(self, enc, factor: float, knobs=None):
        """:meth:`Framework.corrected` with the model's local slopes, repeated until the predicted viscosity
        has moved by *factor* (one pass for a linear or power-law model; a few for the local surface)."""
        target = float(enc.nu_predicted) * float(factor)
        out, note = super().corrected(enc, factor, knobs)
        for _ in range(8):
            left = target / float(out.nu_predicted)
            if abs(math.log(left)) < 1e-13:
                break
            out, _ = super().corrected(out, left, None)
        changed = {k: out.params[k] for k in ("q1", "c0") if out.params[k] != enc.params[k]}
        return out, (", ".join(f"{k} = {v:.6g}" for k, v in changed.items()) or note)

    def systematic_uncertainty(self, enc, setup) -> dict:
        """The calibrated model's RMS residual (what a model-encoded fluid is expected to miss its target by)."""
        model = self.model(int(enc.numerics.get("dimension", 2)))
        rms = (model.get("residuals") or {}).get("rms")
        return {"calibration residual of the viscosity model (RMS)": float(rms)} if rms and enc.fluid else {}

    def encode(self, fluid: Fluid, **options) -> EncodedFluid:
        """Choose spacing, c0 and q1 so the SPH fluid has the fluid's ν (closed-loop encoding).

        The wall speed defaults to the preset's, lowered if needed so that
        :math:`Re = U_0 d/\\nu \\le` ``RE_TARGET`` (report §5.4: Re << 0.1).  Unless
        given, ``q1`` is set to the centre of the viscosity model's calibrated
        range and ``c0`` follows from :math:`\\nu = C q_1 c_0 h`; ``c0`` is kept
        above :math:`U_0/Ma_{target}` (Ma ≈ 0.1, report §3.2), ``q1`` then adapts.
        """
        from multiscale.frameworks.sph_viscometer import preset

        o = self.options(**options)
        given = {k for k, v in options.items() if v is not None}
        asked = {k: options[k] for k in sorted(given) if k != "preset"}   # what the user set (a cell may refine the rest)
        if "dimension" not in given and "dimension" in preset(o["preset"]):
            o["dimension"] = int(preset(o["preset"])["dimension"])   # seed-table4: the report's pseudo-3D cell
        pr = preset(o["preset"], o["dimension"])
        for key in ("resolution", "gap", "q1", "c0"):
            if key not in given and key in pr:
                o[key] = pr[key]
                given.add(key) if key in ("q1", "c0") else None
        if o["resolution"] < 5:
            raise ParameterError(f"resolution {o['resolution']} is too coarse: use at least 5 particles across the gap")
        nu, d = fluid.kinematic_viscosity, o["gap"]
        h = d / o["resolution"]
        model = self.model(o["dimension"])
        if "wall_speed" not in given:
            o["wall_speed"] = min(pr["wall_speed"], RE_TARGET * nu / d)
        U0 = o["wall_speed"]
        c0_floor = U0 / MACH_TARGET
        if o.get("mach"):
            c0 = U0 / o["mach"]
            q1 = o["q1"] if "q1" in given else _vm.invert_q1(model, nu, c0, h, d)
        elif "c0" in given:
            c0 = o["c0"]
            q1 = o["q1"] if "q1" in given else _vm.invert_q1(model, nu, c0, h, d)
        else:
            q1 = o["q1"] if "q1" in given else model.get("q1_centre", Q1_CENTRE)
            c0 = _vm.invert_c0(model, nu, q1, h, d)
            if c0 < c0_floor:
                c0 = c0_floor
                q1 = _vm.invert_q1(model, nu, c0, h, d)
        # a preset that sets another kernel (seed-table4) wins; the built-in default defers to the class's
        # KERNEL_FACTOR, which a subclassed framework (tests/plugin_example) may change
        kf = float(pr.get("kernel_factor", self.KERNEL_FACTOR))
        if kf == SPH.KERNEL_FACTOR:
            kf = self.KERNEL_FACTOR
        params = {"density": fluid.density, "c0": c0, "q1": q1, "spacing": h,
                  "kernel_radius": kf * h, "contact_stiffness": None}
        enc = self._finish(params, fluid, o, model)
        enc.numerics["encode_options"] = asked
        return enc

    #: the 3D ladder: a 3D rung costs ~N^4 (N = 24: 145 s, 32: ~8 min, 48: ~40 min on one core), and the
    #: discretisation error shows at the coarse end (N = 5: -3.2 %, N = 8: -1.0 % against N = 24)
    LADDER_3D = (5, 6, 8, 12, 16, 24)

    def ladder(self, **options) -> tuple:
        """The 2D ladder, or :attr:`LADDER_3D` for ``dimension=3``."""
        return self.LADDER_3D if int(options.get("dimension") or 2) == 3 else tuple(self.sweep.ladder)

    def ladder_fixed(self, fluid: Fluid, **options) -> dict:
        """The default cell's sound speed: along the ladder q1 follows the resolution (ν = C q1 c0 h at
        fixed c0), so the Mach number and the Tait stiffness stay those of the default cell.

        Holding q1 instead and raising c0 with N (the encoding's default) stiffens the fluid as N²:
        the oil ladder then overshoots its steady profile late in the run, +1 % of U0 mid-gap at N = 48,
        and ν̂ drifts up by 2 % from N = 8 to 48 without converging; at fixed c0 it converges with
        order 1.8 ± 0.3 (docs/viscometer.md).
        """
        return {"c0": float(self.encode(fluid, **options).params["c0"])}

    def encoding_for_cell(self, enc: EncodedFluid, cell: dict, preset: str = "quick") -> EncodedFluid:
        """A suspension cell sized from its bodies (:func:`multiscale.suspension.scenes.confined_encoding`)."""
        from multiscale.suspension.scenes import confined_encoding

        return confined_encoding(self, enc, cell, preset)

    def preset_encoding(self, name: str, **options) -> EncodedFluid | None:
        """The encoded fluid of a preset that fixes every parameter (``seed-table4``), else None."""
        from multiscale.frameworks.sph_viscometer import preset

        pr = preset(name)
        if not all(k in pr for k in ("density", "q1", "c0", "resolution", "gap")):
            return None
        dim = int(options.pop("dimension", None) or pr.get("dimension", 2))
        pr = preset(name, dim)
        params = {"density": pr["density"], "q1": pr["q1"], "c0": pr["c0"], "spacing": pr["gap"] / pr["resolution"],
                  "kernel_radius": pr["kernel_factor"] * pr["gap"] / pr["resolution"],
                  "contact_stiffness": pr["contact_stiffness"]}
        return self.from_params(params, None, dimension=dim, gap=pr["gap"], wall_speed=pr["wall_speed"],
                                preset=name)

    def viscometer_setup(self, enc: EncodedFluid, **kw):
        """The Couette cell of this fluid (:mod:`multiscale.frameworks.sph_viscometer`)."""
        from multiscale.frameworks.sph_viscometer import build_setup

        from multiscale.suspension.scenes import extras_for

        kw["extras"] = extras_for(enc, kw)   # pops the mixed-scene options; () for the plain cell
        kw["preset_name"] = kw.pop("preset", "quick")
        return build_setup(enc, cost=self.cost, **kw)

    region_sets_pressure = False  # an athermal region: it balances its neighbour's pressure

    def region(self, enc: EncodedFluid, cell, **options):
        """This fluid as one region of a composed SI scene (:mod:`multiscale.frameworks.sph_region`)."""
        from multiscale.frameworks.sph_region import build_region

        return build_region(enc, cell, **options)

    def from_params(self, params: dict, fluid: Fluid | None = None, **options) -> EncodedFluid:
        p = self.params(params)
        o = self.options(**{k: v for k, v in options.items() if v is not None})
        o["resolution"] = max(5, int(round(o["gap"] / p["spacing"])))
        return self._finish(p, fluid, o, self.model(o["dimension"]))

    def _finish(self, p: dict, fluid, o: dict, model: dict) -> EncodedFluid:
        if o["dimension"] not in (2, 3):
            raise ParameterError(f"the sph viscometer cell is 2D or 3D; --dimension {o['dimension']} is not "
                                 "available: use --dimension 2 or 3")
        h, c0, q1 = p["spacing"], p["c0"], p["q1"]
        if p.get("kernel_radius") is None:
            p["kernel_radius"] = self.KERNEL_FACTOR * h
        nu = _vm.predict(model, q1, c0, h, o.get("gap"))
        mu = p.get("viscosity_newtonian")
        if mu is not None:   # Newtonian route: the physical part is an input, q1 adds its calibrated part
            nu += float(mu) / float(p["density"])
            model = {**model, "relation": f"nu = mu/rho0 + {_vm.describe(model)} (Newtonian SPH, "
                                          "frameworks/sph_ulsph.py)"}
        kf = p["kernel_radius"] / h
        if abs(kf - self.KERNEL_FACTOR) > 1e-9:
            # the model is calibrated at kernel radius 1.25 h.  A shorter support removes the pairs that carry
            # the shear (q1 acts along approaching pairs: on a square lattice the diagonal ones): measured in
            # the pseudo-3D cell at N = 20, q1 = 50, interlocked walls, kernel radius 0.75 h gave
            # nu/(q1 c0 h) = 0.0074 against 0.155 at 1.25 h, i.e. ~ (kf/1.25)^6.  This only sizes the run
            # (the viscometer measures nu); it is flagged as uncalibrated.
            nu *= (kf / self.KERNEL_FACTOR) ** 6
            model = {**model, "valid": {}, "relation": f"{model.get('relation', '')} x (kernel radius/1.25 h)^6 "
                     "(kernel radius outside the calibration: an estimate for sizing the run only)"}
        U0, d = o["wall_speed"], o["gap"]
        mach = U0 / c0
        if mach > MACH_MAX:
            raise ParameterError(f"Mach number U0/c0 = {mach:.3g} exceeds {MACH_MAX}: raise c0 above "
                                 f"{U0 / MACH_MAX:.3g} m/s or lower the wall speed")
        if d / h < 5:
            raise ParameterError(f"only {d / h:.1f} particles across the gap: use a spacing below {d / 5:.3g} m")
        re = U0 * d / nu
        warnings = []
        if re > 0.1:
            warnings.append(f"Re = U0 d/nu = {re:.3g} > 0.1: the report's optimal viscometer needs Re << 0.1 "
                            "(lower --wall-speed or the gap)")
        if mach > MACH_TARGET * 1.001:
            warnings.append(f"Ma = U0/c0 = {mach:.3g} > {MACH_TARGET}: the report recommends Ma ~ 0.1 at most "
                            f"(compressibility errors ~ Ma^2); raise c0 above {U0 / MACH_TARGET:.3g} m/s")
        eq8 = h / (c0 * d * d / nu)
        if eq8 > 0.01:
            warnings.append(f"Eq. 8: h/(c0 d^2/nu) = {eq8:.3g} is not << 1 (h = {h:.3g} m vs c0 d^2/nu = "
                            f"{c0 * d * d / nu:.3g} m): the wall lag h/c0 is not negligible against d^2/nu "
                            "(raise c0 or the resolution)")
        if d / h < WALL_LAYERS_MIN:
            warnings.append(f"only {d / h:.0f} particles across the gap: the near-wall density layers "
                            f"(~6 per wall, report §5.4.1) fill it; use a resolution of {WALL_LAYERS_MIN} or more")
        valid = model.get("valid", {})
        for key, val in (("q1", q1), ("c0", c0), ("spacing", h)):
            lo, hi = valid.get(key, (None, None)) if isinstance(valid.get(key), (list, tuple)) else (None, None)
            if lo is not None and not (lo <= val <= hi):
                warnings.append(f"{key} = {val:.3g} is outside the calibrated range [{lo:.3g}, {hi:.3g}] of the viscosity "
                                f"model {_vm.describe(model).split(' (valid')[0]} ({model.get('source', 'theory')}): "
                                "the predicted nu is an extrapolation; check it with multiscale viscometer")
        units = {"density": "kg/m^3", "c0": "m/s", "q1": "-", "spacing": "m", "kernel_radius": "m",
                 "viscosity_newtonian": "Pa s", "contact_stiffness": "Pa", "dt": "s", "seed": "-"}
        numerics = {"dimension": o["dimension"], "resolution": o["resolution"], "gap": d, "wall_speed": U0,
                    "mach": mach, "reynolds": re, "tait_exponent": TAIT_EXPONENT,
                    "tait_B": p["density"] * c0 ** 2 / TAIT_EXPONENT, "eq8_ratio": eq8}
        return EncodedFluid(framework=self.name, params=p, units=units, fluid=fluid, nu_predicted=nu,
                            relation=model.get("relation") or f"calibrated: {_vm.describe(model)}",
                            numerics=numerics, warnings=tuple(warnings))


FRAMEWORK = SPH()
