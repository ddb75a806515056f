"""State points of a sweep: names, ``--vary`` parsing, grids and the control-variables design."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

from multiscale.errors import ParameterError, shorten

__all__ = ["Point", "names", "canonical", "parse_vary", "parse_set", "grid", "control_variables", "reference",
           "LEVELS", "ALIASES", "MAX_POINTS"]

#: largest sweep accepted: a bigger grid is refused before it is built (split the study)
MAX_POINTS = 10_000

#: x / x̄ levels of the control-variables design (report §5.3).
LEVELS = (0.1, 0.2, 0.5, 2.0, 5.0, 10.0)


def _spec(framework: str):
    """The framework's sweep declarations (:class:`multiscale.frameworks.base.SweepSpec`)."""
    from multiscale import registry

    return registry.get(framework).sweep


def reference(framework: str) -> dict:
    """Base point of a sweep of *framework* over encoded parameters (its ``sweep.reference``)."""
    return dict(_spec(framework).reference) or {"seed": 1}
ALIASES = {"U0": "wall_speed", "u0": "wall_speed", "d": "gap", "h": "spacing", "nu": "viscosity",
           "rho": "density", "l0": "spacing"}
_GEOMETRY = ("gap", "wall_speed")
_RUN = ("seed", "duration", "tolerance")
_INTS = ("seed", "resolution", "configurations", "dimension")
RESULT_COLUMNS = ("nu_target", "nu_predicted", "nu_half", "t_half", "nu_fit", "nu_fit_stderr", "lag_time",
                  "profile_rms", "slip_top", "slip_bottom", "reynolds", "mach", "eq8_ratio", "n_particles",
                  "n_steps", "dt", "predicted_wall_time", "wall_time")
#: result columns a framework's cell may add (suspensions, salting); in the table only when some point has them
OPTIONAL_COLUMNS = ("nu_half_stderr", "nu_stress", "nu_stress_stderr", "nu_effective", "nu_effective_err", "nu_effective_fit", "relative_viscosity",
                    "relative_viscosity_err", "relative_viscosity_fit", "solid_fraction", "salt_fraction")
FAILED = ("refused", "unstable", "failed")
STATUSES = ("done",) + FAILED


def names(framework: str) -> list[str]:
    """Sweepable parameter names of *framework* (canonical, without aliases)."""
    from multiscale import registry

    fw = registry.get(framework)
    out = [k for k in fw.PARAMS if k != "seed"] + list(_GEOMETRY) + ["resolution"] + list(_RUN)
    out += [k for k in ("dimension",) if k in fw.OPTIONS and k in fw.sweep.units]   # the cell's, sph: 2 or 3
    out += [k for k, spec in fw.CELL_OPTIONS.items() if k in fw.sweep.units and spec.kind in (int, float)]
    if fw.sweep.target_route:
        out.append("viscosity")
    return list(dict.fromkeys(out))


def canonical(framework: str, name: str) -> str:
    """Canonical spelling of parameter *name* (aliases resolved); ParameterError if unknown."""
    key = ALIASES.get(name, name)
    known = names(framework)
    if key not in known:
        import difflib

        spellings = known + sorted(a for a, k in ALIASES.items() if k in known)
        near = difflib.get_close_matches(str(name), spellings, n=1)   # first: the line is capped, the list is long
        raise ParameterError(f"unknown sweep parameter {shorten(repr(name), 40)} for {framework}"
                             + (f" (did you mean {near[0]}?)" if near else "") + "; use one of: " + ", ".join(spellings))
    return key


def parse_vary(framework: str, spec: str, flag: str = "--vary") -> tuple[str, list]:
    """``"q1=5,10,20"`` -> ``("q1", [5.0, 10.0, 20.0])`` (aliases resolved, values checked)."""
    from multiscale.lists import parse_list

    form, example = ("NAME=VALUE", "q1=10") if flag == "--set" else ("NAME=x1,x2,...", "q1=5,10,20")
    if not isinstance(spec, str):
        raise ParameterError(f"{flag} takes {form} (e.g. {flag} {example})")
    name, sep, values = spec.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        raise ParameterError(f"{flag} {spec[:80]!r}: expected {form} (e.g. {flag} {example})")
    key = canonical(framework, name)
    vals = parse_list(values, f"--vary/--set {key}", kind=int if key in _INTS else float, low=0.0,
                      low_inclusive=key == "seed", unique=True, example="q1=5,10,20")
    _check_cell_values(framework, key, vals)
    return key, [v if key in _INTS else float(f"{v:.12g}") for v in vals]


def _check_cell_values(framework: str, key: str, vals) -> None:
    """A value the framework's own option schema refuses (``dimension=4``) is bad input now, not a refused point
    later: each point's refusal is for what only that point's cell can tell (too few particles, a budget)."""
    from multiscale import registry
    from multiscale.frameworks.base import convert

    fw = registry.get(framework)
    spec = fw.OPTIONS.get(key) or fw.CELL_OPTIONS.get(key)
    if spec is not None:
        for v in vals:
            convert(f"--vary/--set {key}", spec, v)


def parse_set(framework: str, spec: str) -> tuple[str, float]:
    """``"c0=0.4"`` -> ``("c0", 0.4)``: one fixed value of the base point."""
    key, vals = parse_vary(framework, spec, flag="--set")
    if len(vals) != 1:
        raise ParameterError(f"--set {spec!r}: give one value (use --vary for a list)")
    return key, vals[0]


# --------------------------------------------------------------------- points
def _model_signature(framework: str) -> dict | None:
    from multiscale import registry

    return registry.get(framework).model_signature()


@dataclass(frozen=True)
class Point:
    """One state point of a sweep.

    Attributes
    ----------
    framework : str
    inputs : dict
        Canonical parameter name -> value (SI for SPH, reduced for DPD); the
        full base point with this point's varied values.
    preset : str
        Viscometer preset.
    run : dict
        Run options that change the result (``duration``, ``tolerance``, ``dt``).
    tags : dict
        Bookkeeping that does not change the result (design axis, level).
    model : dict or None
        Signature of the viscosity model (SPH).  Part of the hash only for
        ``route == "fluid"`` points, whose q1/c0 it chooses; for encoded
        parameters it only sizes the run (time step, length), so a refit
        does not invalidate finished points.
    """

    framework: str
    inputs: dict
    preset: str = "quick"
    run: dict = field(default_factory=dict)
    tags: dict = field(default_factory=dict)
    model: dict | None = None

    @property
    def route(self) -> str:
        """``"fluid"`` (encode a real fluid of the given viscosity) or ``"params"`` (parameters as given)."""
        return "fluid" if "viscosity" in self.inputs else "params"

    def canonical_json(self) -> str:
        from multiscale import __version__

        key = {"framework": self.framework, "inputs": self.inputs, "preset": self.preset,
               "run": {k: v for k, v in self.run.items() if v is not None}, "version": __version__}
        if self.route == "fluid":
            # the model turns the viscosity into q1/c0: another model is another state point
            key["model"] = self.model
        return json.dumps(key, sort_keys=True, separators=(",", ":"))

    @property
    def key(self) -> str:
        """Stable 16-hex-digit hash of :meth:`canonical_json`."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()[:16]

    def label(self) -> str:
        """Short text naming what is special about this point (its varied values)."""
        if self.tags.get("design") == "control-variables":
            axis = self.tags.get("axis")
            return "reference" if axis is None else f"{axis}={self.inputs[axis]:g} (x{self.tags['level']:g})"
        return " ".join(f"{k}={self.inputs[k]:g}" for k in self.tags.get("varied", ()) if k in self.inputs)

    def as_dict(self) -> dict:
        return {"framework": self.framework, "inputs": self.inputs, "preset": self.preset, "run": self.run,
                "tags": self.tags, "model": self.model, "hash": self.key}

    @classmethod
    def from_dict(cls, d: dict) -> "Point":
        return cls(framework=d["framework"], inputs=dict(d["inputs"]), preset=d.get("preset", "quick"),
                   run=dict(d.get("run") or {}), tags=dict(d.get("tags") or {}), model=d.get("model"))


def _base(framework: str, fixed: dict, varied: Iterable[str]) -> dict:
    given = set(fixed) | set(varied)
    if "viscosity" in given:
        # a real fluid: the encoding chooses q1/c0/U0 unless given
        for k in ("q1", "c0"):
            if k in fixed and k in varied:
                raise ParameterError(f"{k} is both --set and --vary'd")
        base = {"density": 1000.0, "gap": 1e-3, "seed": 1}
        if "spacing" not in given and "resolution" not in given:
            base["resolution"] = 20
    else:
        base = reference(framework)
    if "resolution" in given:
        base.pop("spacing", None)
    if "spacing" in given:
        base.pop("resolution", None)
    if "resolution" in given and "spacing" in given:
        raise ParameterError("give the spacing h or the resolution (particles across the gap), not both")
    base.update(fixed)
    return base


def _run_options(run: dict | None) -> dict:
    return {k: v for k, v in (run or {}).items() if v is not None}


def grid(framework: str, vary: Sequence[tuple[str, list]], *, fixed: dict | None = None, preset: str = "quick",
         run: dict | None = None) -> list[Point]:
    """The cartesian product of *vary* on top of the base point.

    Parameters
    ----------
    framework : str
    vary : sequence of (name, values)
        From :func:`parse_vary`; the first name varies slowest.
    fixed : dict, optional
        Base-point values (``--set``).
    preset : str
    run : dict, optional
        ``duration`` (Fo), ``tolerance``, ``dt`` (s).

    Returns
    -------
    list of Point
    """
    import itertools

    fixed = dict(fixed or {})
    seen = [n for n, _ in vary]
    if len(set(seen)) != len(seen):
        raise ParameterError(f"--vary names a parameter twice ({', '.join(sorted({n for n in seen if seen.count(n) > 1}))}); "
                             "give all its values in one --vary")
    for n in seen:
        if n in fixed:
            raise ParameterError(f"{n} is both --set and --vary'd; drop one")
    if not vary:
        raise ParameterError("a sweep needs at least one --vary NAME=x1,x2,... or --design control-variables")
    size = math.prod(len(v) for _, v in vary)
    if size > MAX_POINTS:
        raise ParameterError(f"the grid has {size:,} state points, more than {MAX_POINTS:,}: split the study into "
                             "several sweeps or vary fewer values")
    base = _base(framework, fixed, seen)
    model = _model_signature(framework)
    points = []
    for combo in itertools.product(*[v for _, v in vary]):
        inputs = {**base, **dict(zip(seen, combo))}
        if "resolution" in seen:
            inputs.pop("spacing", None)
        points.append(Point(framework, inputs, preset, _run_options(run),
                            {"design": "grid", "varied": seen, "reference": {n: base.get(n) for n in seen}}, model))
    return points


def control_variables(framework: str, *, params: Sequence[str] | None = None,
                      levels: Sequence[float] = LEVELS, fixed: dict | None = None, preset: str = "quick",
                      run: dict | None = None) -> list[Point]:
    """The report's control-variables design (§5.3): one parameter at a time at x/x̄ = *levels*.

    Returns the reference point first, then each parameter's levels
    (``5 × 6 + 1 = 31`` points with the defaults).
    """
    axes = _spec(framework).design_axes
    if not axes and params is None:
        raise ParameterError(f"no control-variables design for {framework}; give --design-params NAME,NAME,...")
    params = [canonical(framework, p) for p in (params or axes)]
    ref = {**reference(framework), **(fixed or {})}
    missing = [p for p in params if p not in ref]
    if missing:
        raise ParameterError(f"the control-variables design needs a reference value of {', '.join(missing)}: "
                             "give it with --set NAME=VALUE")
    levels = [float(x) for x in levels]
    if any(not (x > 0 and math.isfinite(x)) for x in levels):
        raise ParameterError("--levels must be positive numbers (x/x̄), e.g. 0.1,0.2,0.5,2,5,10")
    model = _model_signature(framework)
    tags = {"design": "control-variables", "varied": params, "reference": {p: ref[p] for p in params}}
    points = [Point(framework, dict(ref), preset, _run_options(run), {**tags, "axis": None, "level": 1.0}, model)]
    for p in params:
        for lv in levels:
            if lv == 1.0:
                continue
            value = ref[p] * lv
            value = int(round(value)) if p in _INTS else float(f"{value:.12g}")
            points.append(Point(framework, {**ref, p: value}, preset, _run_options(run),
                                {**tags, "axis": p, "level": lv}, model))
    return points


