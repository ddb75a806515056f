"""The calibrated SPH viscosity model: fit from viscometer sweeps, predict, invert.

The seed report (§5.2, §3.1 Eq. 2) expects the measured viscosity of the
SPH fluid to follow the invariances :math:`\\hat\\nu/q_1`, :math:`\\hat\\nu/c_0`
and :math:`\\hat\\nu/h` constant at fixed others, i.e.

.. math::

    \\hat\\nu = C\\, q_1\\, c_0\\, h \\qquad (m^2/s)

and this module fits that *linear* model and a *power law*
:math:`\\hat\\nu = C\\, q_1^a\\, c_0^b\\, h^c` (least squares on
:math:`\\log\\hat\\nu`) to the completed points of a sweep table, keeps the
linear one unless the data demand the power law (an exponent more than 3
standard errors and 0.03 away from 1 *and* a linear-model RMS residual above
3 %), and records residuals and the range of every parameter the fit saw.

The model file ``data/sph_viscosity_model.json`` holds, per dimension::

    {"C": ..., "exponents": {"q1": a, "c0": b, "spacing": c},
     "relation": "...", "valid": {"q1": [lo, hi], "c0": [...], "spacing": [...]},
     "source": ..., "residuals": {...}, "points": [...], "provenance": {...}}

``exponents`` may be absent (old files): all 1.  :func:`predict` and
:func:`invert_q1` are what :mod:`multiscale.frameworks.sph` uses.

A third form, ``"local"``, is a response surface around the calibration's
centre for data whose residual is structured (``fit(..., force="local")``):

.. math::

    \\ln\\frac{\\hat\\nu}{q_1 c_0 h} = g_0 + g_1 x + g_2 x^2 + g_3 z + g_4 z^2,
    \\qquad x = \\ln\\frac{c_0}{c_{ref}}, \\quad z = \\ln\\frac{s}{s_{ref}},
    \\quad s = \\frac{q_1 h}{d}

with *d* the Couette gap (m).  ``s`` is, up to the constant C, the ratio
:math:`\\hat\\nu/(c_0 d)` of the sound crossing time :math:`d/c_0` to the
viscous time :math:`d^2/\\hat\\nu`; it is what the 3D residual follows (a
(q1, N) grid at fixed c0 reads :math:`\\hat\\nu/(q_1 c_0 h)` = 0.146, 0.154,
0.159 for s = 0.31, 0.62, 1.25 at N = 16, and 0.149 … 0.154 along N = 5 … 24
at fixed s: ``docs/viscometer.md``).  A resolution ladder at fixed c0 and
target holds both x and z, so it sees only the discretisation.  The local
form stores ``"local": {"g": [...], "c_ref": ..., "s_ref": ...}``; outside
the calibrated range of x and z the surface is held at its edge (never
extrapolated as a quadratic).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["exponents", "log_slopes", "predict", "invert_q1", "invert_c0", "describe", "fit", "write_model", "MODEL_KEYS",
           "REFERENCE_GAP"]

MODEL_KEYS = ("q1", "c0", "spacing")
REFERENCE_GAP = 1e-3     # m: the calibration cells' gap, assumed where a caller or a point gives none
_DEMAND_SIGMA = 3.0      # an exponent must be this many standard errors from 1 ...
_DEMAND_ABS = 0.03       # ... and this far from 1 in absolute terms ...
_DEMAND_RMS = 0.03       # ... and the linear model's RMS relative residual above this, for the power law


def exponents(model: Mapping) -> dict:
    """Exponents ``{"q1": a, "c0": b, "spacing": c}`` of *model* (1 where absent)."""
    e = model.get("exponents") or {}
    return {k: float(e.get(k, 1.0)) for k in MODEL_KEYS}


def _local_coords(loc: Mapping, q1: float, c0: float, spacing: float, gap: float | None) -> tuple[float, float]:
    """(x, z) = (ln c0/c_ref, ln s/s_ref) of the local surface, s = q1 h/d."""
    return (math.log(c0 / float(loc["c_ref"])),
            math.log(q1 * spacing / float(gap or REFERENCE_GAP) / float(loc["s_ref"])))


def _local_factor(model: Mapping, q1: float, c0: float, spacing: float, gap: float | None) -> float:
    """exp of the local surface (see the module docstring): nu / (q1 c0 h) of the ``local`` form."""
    loc = model["local"]
    g = [float(v) for v in loc["g"]]
    x, z = _local_coords(loc, q1, c0, spacing, gap)
    x = min(max(x, loc["x_range"][0]), loc["x_range"][1])   # held at the calibrated edge
    z = min(max(z, loc["z_range"][0]), loc["z_range"][1])
    # C is G at the surface's centre (exp g0 as fitted); scaling C scales the surface (a plugin's rescaled model)
    return float(model.get("C", math.exp(g[0]))) * math.exp(g[1] * x + g[2] * x * x + g[3] * z + g[4] * z * z)


def global_form(model: Mapping) -> Mapping:
    """The model's global (linear) fit when *model* is a local surface that carries one, else *model*.

    For a caller whose own corrections were measured against the linear model: the layered cell's SPH layer
    (q1 ~ 1.5, s ~ 0.07, just below the 2D box) applies a precompression correction measured as nu_fit over
    the linear model's nu.  With the local surface as its base (held at its edge, G = 0.1853 there, which
    follows the calibration's rise toward small s: 0.182 at s = 0.1) that water layer alone read nu_fit
    0.940 x; with the linear fit it is within its test's 3 % (0.980 x at the earlier C = 0.1777;
    docs/coupling.md).  The held edge stays right for the calibration cell itself: no extrapolation of the
    surface (held, tangent, quadratic: G = 0.1853, 0.1884, 0.1886) gives the layer's 0.1766."""
    if not _is_local(model):
        return model
    lin = (model.get("alternatives") or {}).get("linear")
    if not lin:
        return model
    return {**{k: v for k, v in model.items() if k not in ("local", "form")}, "C": lin["C"],
            "exponents": dict(lin.get("exponents") or {k: 1.0 for k in MODEL_KEYS}), "form": "linear"}


def _is_local(model: Mapping) -> bool:
    return model.get("form") == "local" and "local" in model


def predict(model: Mapping, q1: float, c0: float, spacing: float, gap: float | None = None) -> float:
    """Predicted kinematic viscosity (m²/s) of an SPH fluid with *q1* (-), *c0* (m/s), *spacing* (m).

    *gap* (m, default :data:`REFERENCE_GAP`) is read by the ``local`` form only.
    """
    if _is_local(model):
        return q1 * c0 * spacing * _local_factor(model, q1, c0, spacing, gap)
    e = exponents(model)
    return float(model["C"]) * q1 ** e["q1"] * c0 ** e["c0"] * spacing ** e["spacing"]


def log_slopes(model: Mapping, q1: float, c0: float, spacing: float, gap: float | None = None) -> dict:
    """:math:`\\partial\\ln\\hat\\nu/\\partial\\ln x` for x = q1, c0 at this state (the exponents of a
    linear or power-law model; the local surface's slopes, 1 where it is held at its edge)."""
    if not _is_local(model):
        e = exponents(model)
        return {"q1": e["q1"], "c0": e["c0"]}
    loc = model["local"]
    g = [float(v) for v in loc["g"]]
    x, z = _local_coords(loc, q1, c0, spacing, gap)
    inside = (lambda v, r: r[0] <= v <= r[1])
    return {"q1": 1.0 + ((g[3] + 2 * g[4] * z) if inside(z, loc["z_range"]) else 0.0),
            "c0": 1.0 + ((g[1] + 2 * g[2] * x) if inside(x, loc["x_range"]) else 0.0)}


def _check_nu(nu: float) -> None:
    if not (nu > 0 and math.isfinite(nu)):
        raise ParameterError(f"kinematic viscosity must be positive and finite, got {nu!r} m^2/s")


def _solve(f, guess: float) -> float:
    """Root of the increasing function *f* of ln(x) near *guess* (the local form; the bracket grows by a factor
    2 each side until it holds the root)."""
    from scipy.optimize import brentq

    lo, hi = math.log(guess) - 0.7, math.log(guess) + 0.7
    for _ in range(40):
        if f(lo) < 0 < f(hi):
            return math.exp(brentq(f, lo, hi, xtol=1e-13))
        lo, hi = lo - 0.7, hi + 0.7
    raise ParameterError("the local viscosity model cannot be inverted here (not monotone over the range)")


def invert_q1(model: Mapping, nu: float, c0: float, spacing: float, gap: float | None = None) -> float:
    """The ``q1`` (-) that gives kinematic viscosity *nu* (m²/s) at *c0* (m/s), *spacing* (m) [and *gap* (m)]."""
    _check_nu(nu)
    if _is_local(model):
        guess = nu / (float(model["C"]) * c0 * spacing)
        return _solve(lambda lq: math.log(predict(model, math.exp(lq), c0, spacing, gap) / nu), guess)
    e = exponents(model)
    return (nu / (float(model["C"]) * c0 ** e["c0"] * spacing ** e["spacing"])) ** (1.0 / e["q1"])


def invert_c0(model: Mapping, nu: float, q1: float, spacing: float, gap: float | None = None) -> float:
    """The ``c0`` (m/s) that gives kinematic viscosity *nu* (m²/s) at *q1* (-), *spacing* (m) [and *gap* (m)]."""
    _check_nu(nu)
    if _is_local(model):
        guess = nu / (float(model["C"]) * q1 * spacing)
        return _solve(lambda lc: math.log(predict(model, q1, math.exp(lc), spacing, gap) / nu), guess)
    e = exponents(model)
    return (nu / (float(model["C"]) * q1 ** e["q1"] * spacing ** e["spacing"])) ** (1.0 / e["c0"])


def describe(model: Mapping) -> str:
    """One-line formula of *model* with its validity ranges (for ``relation`` strings)."""
    e = exponents(model)
    if _is_local(model):
        loc = model["local"]
        formula = (f"nu = q1 c0 h G(c0, s = q1 h/d), G = {float(model['C']):.4g} at c0 = {loc['c_ref']:.3g} m/s, "
                   f"s = {loc['s_ref']:.3g} (local quadratic in ln c0, ln s)")
    elif all(abs(v - 1.0) < 1e-12 for v in e.values()):
        formula = f"nu = {float(model['C']):.4g} q1 c0 h"
    else:
        formula = (f"nu = {float(model['C']):.4g} q1^{e['q1']:.3f} c0^{e['c0']:.3f} h^{e['spacing']:.3f}")
    valid = model.get("valid") or {}
    ranges = ", ".join(f"{k} in [{v[0]:.3g}, {v[1]:.3g}]" for k, v in valid.items()
                       if isinstance(v, (list, tuple)) and len(v) == 2)
    return formula + (f" (valid {ranges})" if ranges else "")


def _design(rows: Sequence[Mapping], free: bool):
    X = np.log(np.array([[r[k] for k in MODEL_KEYS] for r in rows], dtype=float))
    y = np.log(np.array([r["nu"] for r in rows], dtype=float))
    if free:
        A = np.column_stack([np.ones(len(rows)), X])
        return A, y
    return np.ones((len(rows), 1)), y - X.sum(axis=1)


def _lstsq(A, y):
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(1, len(y) - A.shape[1])
    s2 = float(res @ res) / dof
    try:
        cov = s2 * np.linalg.inv(A.T @ A)
    except np.linalg.LinAlgError:
        cov = np.full((A.shape[1], A.shape[1]), np.nan)
    return coef, np.sqrt(np.clip(np.diag(cov), 0, None)), res


def fit(rows: Sequence[Mapping], *, estimator: str = "nu_fit", dimension: int = 2,
        source: str = "multiscale sweep", force: str | None = None) -> dict:
    """Fit the viscosity model to sweep rows.

    Parameters
    ----------
    rows : sequence of mapping
        Each with ``q1`` (-), ``c0`` (m/s), ``spacing`` (m) and ``nu`` (m²/s,
        the measured viscosity); extra keys (``hash``, ``nu_fit_stderr``) are
        kept in the residual table.
    estimator : str
        Name of the measured viscosity used (recorded only).
    dimension : int
    source : str
        Where the data came from (recorded).
    force : {"linear", "power"}, optional
        Skip the choice.

    Returns
    -------
    dict
        One ``by_dimension`` entry of the model file (see module docstring).
    """
    rows = [dict(r) for r in rows if all(np.isfinite(float(r.get(k, np.nan))) and float(r[k]) > 0
                                         for k in (*MODEL_KEYS, "nu"))]
    if len(rows) < 2:
        raise ParameterError(f"the viscosity fit needs at least 2 completed points, got {len(rows)}; "
                             "run a sweep over q1, c0 and h first")
    A, y = _design(rows, free=False)
    (lc,), (lc_err,), res_lin = _lstsq(A, y)
    linear = {"C": math.exp(lc), "C_rel_stderr": float(lc_err),
              "exponents": {k: 1.0 for k in MODEL_KEYS}}
    varied = [k for k in MODEL_KEYS if len({round(math.log(r[k]), 9) for r in rows}) > 1]
    power = None
    if varied and len(rows) > len(varied) + 1:
        cols = [0] + [1 + MODEL_KEYS.index(k) for k in varied]
        Af, yf = _design(rows, free=True)
        # parameters held constant keep exponent 1 (their effect cannot be seen)
        fixed = sum(np.log([r[k] for r in rows]) for k in MODEL_KEYS if k not in varied) \
            if len(varied) < len(MODEL_KEYS) else 0.0
        coef, err, res_pow = _lstsq(Af[:, cols], yf - fixed)
        ex = {k: 1.0 for k in MODEL_KEYS}
        ex_err = {k: 0.0 for k in MODEL_KEYS}
        for i, k in enumerate(varied):
            ex[k], ex_err[k] = float(coef[1 + i]), float(err[1 + i])
        power = {"C": math.exp(coef[0]), "C_rel_stderr": float(err[0]), "exponents": ex, "exponent_stderr": ex_err}

    local = _fit_local(rows)

    def rel(r_log):
        return np.expm1(-np.asarray(r_log))  # predicted/measured - 1 ... sign: (pred - meas)/meas

    rms_lin = float(np.sqrt(np.mean(rel(res_lin) ** 2)))
    demanded = False
    if power is not None:
        rms_pow = float(np.sqrt(np.mean(rel(res_pow) ** 2)))
        demanded = rms_lin > _DEMAND_RMS and any(
            abs(power["exponents"][k] - 1) > max(_DEMAND_SIGMA * power["exponent_stderr"][k], _DEMAND_ABS)
            for k in varied)
    choice = force or ("power" if demanded else "linear")
    if choice == "power" and power is None:
        raise ParameterError("a power-law fit needs more points than varied parameters + 1; "
                             "use --force linear or add points")
    if choice == "local" and local is None:
        raise ParameterError("a local fit needs at least 3 levels of c0 and of q1 h/d and more than 5 points; "
                             "use --force linear or add points")
    chosen = {"power": power, "local": local}.get(choice) or linear
    model = {"C": chosen["C"], "exponents": chosen["exponents"], "form": choice}
    if choice == "local":
        model["local"] = chosen["local"]
    valid = {k: [float(min(r[k] for r in rows)), float(max(r[k] for r in rows))] for k in MODEL_KEYS}
    model["valid"] = valid
    pts = []
    for r in rows:
        pred = predict(model, r["q1"], r["c0"], r["spacing"], r.get("gap"))
        pts.append({**{k: r[k] for k in r if k in (*MODEL_KEYS, "hash", "nu_fit_stderr", "gap", "wall_speed")},
                    "nu": r["nu"], "predicted": pred, "relative_residual": pred / r["nu"] - 1.0})
    resid = np.array([p["relative_residual"] for p in pts])
    out = {
        "C": chosen["C"],
        "exponents": chosen["exponents"],
        "form": choice,
        "relation": "",
        "valid": valid,
        "estimator": estimator,
        "source": source,
        "residuals": {"rms": float(np.sqrt(np.mean(resid ** 2))), "max_abs": float(np.max(np.abs(resid))),
                      "n_points": len(pts)},
        "alternatives": {
            "linear": {**linear, "rms_relative_residual": rms_lin},
            **({"power": {**power, "rms_relative_residual": rms_pow}} if power is not None else {}),
            **({"local": local} if local is not None else {}),
        },
        "choice_rule": (f"power law only if an exponent is > {_DEMAND_SIGMA:g} stderr and > {_DEMAND_ABS:g} "
                        f"from 1 and the linear RMS residual exceeds {_DEMAND_RMS:.0%}; the local surface only "
                        "when forced"),
        "points": pts,
        "dimension": dimension,
    }
    if choice == "local":
        out["local"] = chosen["local"]
    out["relation"] = f"calibrated ({choice}, {len(pts)} viscometer points, {estimator}): " + describe(out)
    return out


def _fit_local(rows: Sequence[Mapping]) -> dict | None:
    """The ``local`` response surface (module docstring) fitted by least squares, or None if the points
    do not hold 3 levels of both c0 and s = q1 h/d."""
    c0 = np.array([float(r["c0"]) for r in rows])
    s = np.array([float(r["q1"]) * float(r["spacing"]) / float(r.get("gap") or REFERENCE_GAP) for r in rows])
    y = np.log(np.array([float(r["nu"]) / (float(r["q1"]) * float(r["c0"]) * float(r["spacing"]))
                         for r in rows]))
    if len(rows) <= 5 or len(np.unique(np.round(np.log(c0), 6))) < 3 or len(np.unique(np.round(np.log(s), 6))) < 3:
        return None
    c_ref, s_ref = float(np.exp(np.mean(np.log(c0)))), float(np.exp(np.mean(np.log(s))))
    x, z = np.log(c0 / c_ref), np.log(s / s_ref)
    A = np.column_stack([np.ones_like(x), x, x * x, z, z * z])
    g, g_err, res = _lstsq(A, y)
    loc = {"g": [float(v) for v in g], "g_stderr": [float(v) for v in g_err], "c_ref": c_ref, "s_ref": s_ref,
           "x_range": [float(x.min()), float(x.max())], "z_range": [float(z.min()), float(z.max())]}
    rms = float(np.sqrt(np.mean(np.expm1(-res) ** 2)))
    return {"C": float(math.exp(g[0])), "exponents": {k: 1.0 for k in MODEL_KEYS}, "local": loc,
            "rms_relative_residual": rms}


def write_model(path: str | Path, entry: Mapping, *, dimension: int = 2, provenance: Mapping | None = None) -> Path:
    """Write (or update the *dimension* entry of) a model file atomically."""
    from multiscale.results import write_text_atomic

    path = Path(path)
    data = json.loads(path.read_text()) if path.exists() else {}
    e = exponents(entry)
    data["model"] = "nu = C q1^a c0^b h^c (exponents per dimension; a = b = c = 1 is the report's linear model)"
    data.setdefault("by_dimension", {})[str(dimension)] = {**entry, **({"provenance": dict(provenance)} if provenance else {})}
    data["by_dimension"][str(dimension)]["exponents"] = e
    return write_text_atomic(path, json.dumps(data, indent=2, default=float) + "\n")
