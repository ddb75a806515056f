"""The framework contract: everything a particle method contributes, in one place.

A *framework* (``sph``, ``dpd``, a plugin of yours) is one object that owns
its physics and everything the rest of the package needs to know about it,
in the spirit of PySPH's ``Scheme`` (it owns its equations, its time step
and its command-line options) and of HOOMD-blue's validated parameter dicts:

* **schemas** -- :attr:`Framework.PARAMS` (the ``--params`` file),
  :attr:`Framework.OPTIONS` (numerics of :meth:`Framework.encode`) and
  :attr:`Framework.CELL_OPTIONS` (options of its viscometer cell), each a
  mapping of name -> :class:`Spec`; values are validated on assignment by
  :func:`validate` (unknown keys raise, like ``configure(**kw)``);
* **units** -- :attr:`Framework.units`, a :class:`UnitSystem` (labels of
  length, time, viscosity, ...; whether they are SI);
* **encoding** -- :meth:`Framework.encode` (a real fluid -> parameters) and
  :meth:`Framework.from_params` (parameters given directly);
* **the viscometer cell** -- :meth:`Framework.viscometer_setup` returns a
  typed :class:`multiscale.viscometer.Setup` whose exact solution is a
  :class:`multiscale.solutions.CouetteSolution` object;
* **an optional equilibrium route** -- :meth:`Framework.equilibrium_setup`
  (Green--Kubo), announced by :attr:`Framework.has_equilibrium`;
* **the cost model** -- :attr:`Framework.cost`, a :class:`CostModel` whose
  throughput is re-measured on the running machine and cached;
* **sweeps and reports** -- :attr:`Framework.sweep`, a :class:`SweepSpec`
  (reference point, design axes, units of every sweepable name, the
  resolution ladder of ``multiscale report viscometer``);
* **an optional calibrated model** -- :meth:`Framework.model_signature`;
* **viscosity knobs** -- :meth:`Framework.viscosity_knobs` (what
  ``multiscale validate`` may turn, with admissible ranges);
* **CLI options** -- :meth:`Framework.add_user_options` and
  :meth:`Framework.consume_user_options`, generated from
  :attr:`Framework.CELL_OPTIONS` unless overridden.

No code outside :mod:`multiscale.frameworks` compares framework names: it
asks the framework.  A new framework is one module and one entry point in
the group ``multiscale.frameworks`` (see ``docs/frameworks.md``).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from multiscale.errors import ParameterError, shorten

__all__ = ["Spec", "validate", "convert", "UnitSystem", "CostModel", "SweepSpec", "Knob", "Framework",
           "FrameworkBase", "SI", "REDUCED"]


# ---------------------------------------------------------------- converters
@dataclass(frozen=True)
class Spec:
    """Declaration of one parameter: unit, default, bounds, description.

    Parameters
    ----------
    unit : str
        Unit label (``"m/s"``, ``"kT/rc"``, ``"-"``).
    default : object
        Value when not given (None: not set).
    low : float or None
        Lower bound, exclusive unless *low_inclusive* (None: unbounded).
    high : float or None
        Inclusive upper bound (None: unbounded).
    kind : type
        ``float``, ``int``, ``bool`` or ``str``.
    doc : str
        One line for ``--help`` and error messages.
    required : bool
    choices : tuple, optional
        Accepted values (strings).
    low_inclusive : bool
        Accept ``low`` itself (``a = 0``: the ideal DPD fluid).
    infinite : bool
        Accept ``+inf`` (a budget of ``math.inf``: none); NaN and ``-inf`` stay refused.
    """

    unit: str
    default: Any = None
    low: float | None = 0.0
    high: float | None = None
    kind: type = float
    doc: str = ""
    required: bool = False
    choices: tuple | None = None
    low_inclusive: bool = False
    infinite: bool = False

    def describe_range(self) -> str:
        if self.kind is int and self.low is not None and self.high is not None:   # a few integers: name them
            first = math.floor(self.low) + 1 if not self.low_inclusive or self.low != math.floor(self.low) else int(self.low)
            if 0 <= self.high - first <= 2:
                values = [str(v) for v in range(first, math.floor(self.high) + 1)]
                return " or ".join(values) if len(values) <= 2 else f"{', '.join(values[:-1])} or {values[-1]}"
        lo = "" if self.low is None else (f">= {self.low:g}" if self.low_inclusive else f"> {self.low:g}")
        hi = "" if self.high is None else f"<= {self.high:g}"
        return " and ".join(x for x in (lo, hi) if x) or "any value"


def _unit(spec: Spec) -> str:
    """" (m/s)" in a message; nothing for a dimensionless value ("(-)" read as a stray sign)."""
    return f" ({spec.unit})" if spec.unit not in ("-", "") else ""


def convert(name: str, spec: Spec, value: Any) -> Any:
    """*value* converted to ``spec.kind`` and checked against the bounds (ParameterError otherwise)."""

    if spec.kind is bool:
        if isinstance(value, bool):
            return value
        raise ParameterError(f"{name} must be true or false, got {shorten(repr(value))}")
    if spec.kind is str:
        if not isinstance(value, str):
            raise ParameterError(f"{name} must be text, got {shorten(repr(value))}")
        if spec.choices is not None and value not in spec.choices:
            raise ParameterError(f"{name} must be one of {', '.join(spec.choices)}, got {shorten(repr(value))}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, str)) and not hasattr(value, "__float__"):
        # float(True) == 1.0: a TOML/JSON true is not a number; nor is a list or a dict
        raise ParameterError(f"{name} must be a number{_unit(spec)}, got {shorten(repr(value))}")
    try:
        v = spec.kind(float(value)) if spec.kind is int else spec.kind(value)
        if spec.kind is int and float(value) != v:
            raise ValueError
    except OverflowError:
        raise ParameterError(f"{name} must be finite{_unit(spec)}, got a number too large to hold") from None
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be {'an integer' if spec.kind is int else 'a number'}"
                             f"{_unit(spec)}, got {shorten(repr(value))}") from None
    try:
        finite = math.isfinite(float(v))
    except OverflowError:
        finite = False
    if not finite and not (spec.infinite and v == math.inf):
        raise ParameterError(f"{name} must be finite{_unit(spec)}, got {shorten(repr(value))}")
    if spec.low is not None and not (v >= spec.low if spec.low_inclusive else v > spec.low):
        raise ParameterError(f"{name} must be {spec.describe_range()}{_unit(spec)}, got {shorten(repr(value))}")
    if spec.high is not None and v > spec.high:
        raise ParameterError(f"{name} must be {spec.describe_range()}{_unit(spec)}, got {shorten(repr(value))}")
    return v


def validate(values: Mapping[str, Any], schema: Mapping[str, Spec], what: str) -> dict:
    """Check *values* against *schema*; fill defaults; reject unknown keys (ParameterError)."""
    if not isinstance(values, Mapping):
        raise ParameterError(f"{what}s must be a table of name = value pairs, got {type(values).__name__}")
    unknown = sorted(str(k) for k in set(values) - set(schema))
    if unknown:
        raise ParameterError(shorten(f"unknown {what} {', '.join(map(repr, unknown))}", 200)
                             + f"; accepted: {shorten(', '.join(sorted(schema)), 90)}")
    out = {}
    for name, spec in schema.items():
        if name in values and values[name] is not None:
            out[name] = convert(name, spec, values[name])
        elif spec.required:
            raise ParameterError(f"{what} {name!r} ({spec.unit}) is required")
        else:
            out[name] = spec.default
    return out


# ------------------------------------------------------------------ units
@dataclass(frozen=True)
class UnitSystem:
    """The units a framework works in (labels as printed and saved).

    ``si`` is True when the labels are SI, so a viscosity needs no mapping.
    """

    name: str
    length: str
    time: str
    mass: str
    speed: str
    viscosity: str
    density: str
    energy: str
    si: bool

    def as_dict(self) -> dict:
        return {"unit_system": self.name, "length_unit": self.length, "time_unit": self.time,
                "mass_unit": self.mass, "speed_unit": self.speed, "viscosity_unit": self.viscosity,
                "density_unit": self.density, "energy_unit": self.energy}


SI = UnitSystem("si", "m", "s", "kg", "m/s", "m^2/s", "kg/m^3", "J", True)
REDUCED = UnitSystem("reduced (rc = m = kT = 1)", "rc", "tau", "m", "rc/tau", "rc^2/tau", "rc^-3", "kT", False)


# -------------------------------------------------------------- cost model
@dataclass(frozen=True)
class CostModel:
    """Wall time of a run: ``steps * (step_overhead + particles / throughput)`` on one idle core.

    ``throughput`` (particle-steps per second) is the framework's default; a
    value measured on this machine by earlier runs (:mod:`multiscale.throughput`)
    replaces it when there is one.
    """

    throughput: float
    step_overhead: float = 0.0
    key: str = ""

    def rate(self) -> tuple[float, str]:
        """(particle-steps/s on one idle core, where the figure comes from)."""
        from multiscale import throughput

        measured = throughput.measured(self.key) if self.key else None
        if measured is not None:
            return measured, "measured on this machine"
        return self.throughput, "framework default"

    def variant(self, suffix: str, slowdown: float) -> "CostModel":
        """The cost of a heavier cell of the same framework (e.g. its 3D cell): its own cache key.

        *slowdown* divides the default throughput until runs of the variant have been measured;
        the measured figures are kept under ``key-suffix``, apart from the plain cell's.
        """
        if not slowdown > 0:
            raise ValueError(f"slowdown must be positive, got {slowdown!r}")
        return CostModel(throughput=self.throughput / slowdown, step_overhead=self.step_overhead,
                         key=f"{self.key}-{suffix}" if self.key else "")


# ------------------------------------------------------------------ sweeps
@dataclass(frozen=True)
class SweepSpec:
    """What ``multiscale sweep`` and ``multiscale report viscometer`` need of a framework.

    Attributes
    ----------
    reference : dict
        Base point of a sweep over encoded parameters (and geometry).
    design_axes : tuple of str
        Parameters of the control-variables design (report §5.3), empty if none.
    target_route : bool
        Whether ``viscosity`` (a real fluid's target, encoded by the framework) is sweepable.
    units : dict
        Unit of every sweepable name.
    columns : tuple of str
        Preferred column order of the sweep table.
    ladder : tuple of int
        Resolutions of the ``report viscometer`` ladder (empty: no report).
    """

    reference: Mapping[str, Any] = field(default_factory=dict)
    design_axes: tuple = ()
    target_route: bool = False
    units: Mapping[str, str] = field(default_factory=dict)
    columns: tuple = ()
    ladder: tuple = ()


@dataclass(frozen=True)
class Knob:
    """A parameter ``multiscale validate`` may turn to move the viscosity.

    ``exponent`` is :math:`\\partial \\ln\\nu / \\partial \\ln x` of the
    framework's model (1 for SPH's q1 and c0; -1 for DPD's time unit, ...).
    """

    name: str
    low: float
    high: float
    exponent: float = 1.0
    unit: str = "-"
    why_bounded: str = ""


# --------------------------------------------------------------- the base
class Framework(abc.ABC):
    """The framework contract (see the module docstring).

    Subclasses set the class attributes and implement :meth:`encode`,
    :meth:`from_params` and :meth:`viscometer_setup`.
    """

    #: registry name (also the entry-point name)
    name: str = ""
    #: one line for ``multiscale frameworks``
    description: str = ""
    #: (category, style) pairs the installed LAMMPS must have
    STYLES: tuple = ()
    #: the ``--params`` schema (encoded parameters)
    PARAMS: Mapping[str, Spec] = {}
    #: numerics accepted by :meth:`encode`
    OPTIONS: Mapping[str, Spec] = {}
    #: options of the viscometer cell beyond the common ones (gap, wall speed, duration, ...)
    CELL_OPTIONS: Mapping[str, Spec] = {}
    #: options of the region it fills in a composed (layered) scene, ``framework.region(enc, cell, **options)``
    REGION_OPTIONS: Mapping[str, Spec] = {}
    #: its units
    units: UnitSystem = SI
    #: its cost model
    cost: CostModel = CostModel(1e6)
    #: sweep and report declarations
    sweep: SweepSpec = SweepSpec()
    #: relative stderr of nu_fit at which a viscometer run may stop / is called converged
    tolerance: float = 0.02
    #: presets of its viscometer cell
    presets: tuple = ("quick", "reference")

    # ----------------------------------------------------------- validation
    def required_styles(self) -> list[tuple[str, str]]:
        return list(self.STYLES)

    def options(self, **options: Any) -> dict:
        """Encoding options validated against :attr:`OPTIONS`."""
        return validate(options, self.OPTIONS, f"{self.name} option")

    def params(self, params: Mapping[str, Any]) -> dict:
        """Encoded parameters validated against :attr:`PARAMS`."""
        return validate(params, self.PARAMS, f"{self.name} parameter")

    def cell_options(self, **options: Any) -> dict:
        """Viscometer-cell options validated against :attr:`CELL_OPTIONS` (unknown ones raise)."""
        given = {k: v for k, v in options.items() if v is not None}
        out = validate(given, self.CELL_OPTIONS, f"{self.name} viscometer option")
        return {k: v for k, v in out.items() if k in given}

    def region_options(self, **options: Any) -> dict:
        """Options of its region in a composed scene, validated against :attr:`REGION_OPTIONS` (unknown ones raise)."""
        given = {k: v for k, v in options.items() if v is not None}
        out = validate(given, self.REGION_OPTIONS, f"{self.name} region option")
        return {k: v for k, v in out.items() if k in given}

    def ladder(self, **options) -> tuple:
        """Resolutions of the ``report viscometer`` ladder of the cell with these options (default:
        :attr:`sweep` ``.ladder``; a dearer cell, e.g. SPH in 3D, may declare a shorter one)."""
        return tuple(self.sweep.ladder)

    def ladder_fixed(self, fluid, **options) -> dict:
        """Encoded parameters a resolution ladder (``report viscometer``) holds at their default-cell values,
        so that only the discretisation changes from rung to rung (default: none).  *options* are the
        ladder's cell options (``dimension=3``), validated by the caller's sweep points."""
        return {}

    def encoding_for_cell(self, enc, cell: dict, preset: str = "quick"):
        """The encoding the viscometer cell with the validated *cell* options runs: *enc* unless the
        framework refines what the user left to defaults (SPH: a suspension's resolution from its bodies)."""
        return enc

    # ------------------------------------------------------------- physics
    @abc.abstractmethod
    def encode(self, fluid, **options):
        """A real fluid as this framework's particle fluid -> :class:`~multiscale.encoded.EncodedFluid`."""

    @abc.abstractmethod
    def from_params(self, params: dict, fluid=None, **options):
        """Parameters given directly (``--params``), validated -> :class:`~multiscale.encoded.EncodedFluid`."""

    @abc.abstractmethod
    def viscometer_setup(self, enc, **options):
        """The viscometer cell of *enc*: a :class:`multiscale.viscometer.Setup`.

        Receives the common options (``gap``, ``wall_speed``, ``preset``,
        ``seed``, ``duration``, ``dt``, ``np``, ``max_wall_time``) and the
        :attr:`CELL_OPTIONS` already validated.
        """

    @property
    def has_viscometer(self) -> bool:
        return True

    @property
    def has_equilibrium(self) -> bool:
        """Whether :meth:`equilibrium_setup` is available (thermal fluids)."""
        return type(self).equilibrium_setup is not Framework.equilibrium_setup

    def equilibrium_setup(self, enc, **options):
        """An equilibrium box for Green--Kubo (:class:`multiscale.equilibrium.EquilibriumSetup`)."""
        raise ParameterError(f"{self.name} has no equilibrium (Green-Kubo) route: "
                             f"{self.no_equilibrium_reason()}")

    def no_equilibrium_reason(self) -> str:
        return "use the Couette viscometer"

    def nu_si(self, enc, nu: float) -> float | None:
        """*nu* (framework units) in m^2/s, or None when the encoding has no physical map."""
        if self.units.si:
            return nu
        m = enc.mapping if enc is not None else {}
        if "length_unit_m" in m and "time_unit_s" in m:
            return nu * m["length_unit_m"] ** 2 / m["time_unit_s"]
        return None

    def systematic_uncertainty(self, enc, setup) -> dict:
        """Relative systematic uncertainties of a viscometer measurement of *enc* in *setup*, by source.

        What the framework has measured about its own cell (a resolution error,
        a time-step bias); combined in quadrature with the statistical error.
        """
        return {}

    def model_signature(self) -> dict | None:
        """Signature of the calibrated viscosity model the encoding uses (None: none)."""
        return None

    def viscosity_knobs(self, enc) -> list[Knob]:
        """Parameters ``multiscale validate`` may correct, with admissible ranges (empty: none)."""
        return []

    def corrected(self, enc, factor: float, knobs: list[Knob] | None = None):
        """*enc* with its predicted viscosity multiplied by *factor* through :meth:`viscosity_knobs`.

        Returns ``(EncodedFluid, note)``; raises ParameterError naming the bound
        when no knob can move far enough.  The default turns the knobs in
        order, each up to its bound.
        """
        knobs = self.viscosity_knobs(enc) if knobs is None else knobs
        if not knobs:
            raise ParameterError(f"{self.name} declares no viscosity knob: its viscosity cannot be corrected")
        changes, left, notes = {}, float(factor), []
        for k in knobs:
            if abs(math.log(left)) < 1e-12:
                break
            x0 = float(enc.params[k.name])
            want = x0 * left ** (1.0 / k.exponent)
            x = min(max(want, k.low), k.high)
            changes[k.name] = x
            left = left / (x / x0) ** k.exponent
            if x != want:
                notes.append(f"{k.name} at its bound {x:.4g} {k.unit}" + (f" ({k.why_bounded})" if k.why_bounded else ""))
        if abs(math.log(left)) > 1e-9:
            raise ParameterError(f"cannot reach the target: {'; '.join(notes)}; a further factor {left:.3g} is needed "
                                 "(change the resolution or the preset)")
        return enc.with_params(**changes), ", ".join(f"{k} = {v:.6g}" for k, v in changes.items())

    # ----------------------------------------------------------------- CLI
    def add_user_options(self, group) -> None:
        """Add :attr:`CELL_OPTIONS` to an argparse *group* as ``--name-with-dashes`` options.

        Options two frameworks share are added once (the first one's help).
        """
        import argparse

        existing = {a.dest for a in group._group_actions} | {a.dest for a in getattr(group, "_actions", [])}
        for name, spec in self.CELL_OPTIONS.items():
            if name in existing:
                continue
            flag = "--" + name.replace("_", "-")
            kw: dict = {"dest": name, "default": None,
                        "help": f"{spec.doc} ({spec.unit}; {self.name})".replace("%", "%%")}
            if spec.kind is bool:
                kw["action"] = "store_const"
                kw["const"] = True
            else:
                kw["type"] = _cli_converter(flag, spec)
                kw["metavar"] = "|".join(spec.choices) if spec.choices else name.upper()
            try:
                group.add_argument(flag, **kw)
            except argparse.ArgumentError:   # another framework already owns this flag
                pass

    def consume_user_options(self, args, *, known: Mapping[str, Any] | None = None) -> dict:
        """The cell options set on the command line, validated; a flag of another framework raises."""
        from multiscale import registry

        mine = {k: getattr(args, k) for k in self.CELL_OPTIONS if getattr(args, k, None) is not None}
        owners: dict[str, list[str]] = {}
        for other in registry.names():
            for k in getattr(registry.get(other), "CELL_OPTIONS", {}):
                if k not in self.CELL_OPTIONS and getattr(args, k, None) is not None:
                    owners.setdefault(k, []).append(other)
        if owners:
            k, fws = next(iter(owners.items()))
            takes = ", ".join("--" + o.replace("_", "-") for o in self.CELL_OPTIONS)
            raise ParameterError(f"--{k.replace('_', '-')} is an option of {', '.join(fws)}, not of {self.name} "
                                 f"(see 'multiscale viscometer --help'); the {self.name} viscometer takes: "
                                 + (shorten(takes, 160) if takes else "no cell options"))
        return self.cell_options(**mine)

    def __repr__(self) -> str:
        return f"<framework {self.name!r}: {self.description}>"


def _cli_converter(flag: str, spec: Spec):
    import argparse

    def conv(text):
        value: Any = text
        if spec.kind is not str:
            try:   # an integer as typed stays one (its message then reads "got 0", not "got 0.0")
                value = int(text) if spec.kind is int and text.strip().lstrip("+-").isdigit() else float(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{flag} must be a number ({spec.unit}), got {shorten(repr(text))}") from None
        try:
            return convert(flag, spec, value)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    conv.__name__ = spec.kind.__name__
    return conv


#: former name of the base class, kept for plugins written against it
FrameworkBase = Framework
