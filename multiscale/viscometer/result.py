"""The viscometer's answer and the data behind it: :class:`ViscometerResult`."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from multiscale import solutions
from multiscale.results import load_h5, provenance, save_h5

__all__ = ["ViscometerResult"]


@dataclass
class ViscometerResult:
    """The viscometer's answer and the data behind it.

    Contract keys (:meth:`as_dict`): framework, fluid, params, nu_target,
    nu_half, nu_fit, nu_fit_stderr, profile_rms, slip_top, slip_bottom,
    lag_time, t_half, reynolds, mach, n_particles, n_steps, dt, wall_time,
    converged, output; beside them ``units`` (the unit of every dimensional
    quantity: viscosities in the framework's unit, m^2/s for SPH, rc^2/tau
    for DPD, with ``nu_si`` converting through the encoding's map),
    ``nu_stress`` (the stress route), ``error`` against the target,
    ``nu_uncertainty`` (statistical and systematic parts) and ``verdict``.
    """

    framework: str
    fluid: dict | None
    params: dict
    nu_target: float | None
    nu_half: float
    t_half: float
    nu_fit: float
    nu_fit_stderr: float
    lag_time: float
    profile_rms: float
    slip_top: float
    slip_bottom: float
    reynolds: float
    mach: float
    n_particles: int
    n_steps: int
    dt: float
    wall_time: float
    converged: bool
    t: np.ndarray
    y_star: np.ndarray
    u_star: np.ndarray
    density: np.ndarray
    gap: float
    wall_speed: float
    plan: dict
    deck: str
    solution_name: str
    replicas: int
    nu_replicas: list
    output: str | None = None
    plot_path: str | None = None
    status: str = "completed"
    notes: list = field(default_factory=list)
    mapping: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    nu_si: float | None = None    # :attr:`nu` in m^2/s (through the encoding's map for reduced units)

    _CONTRACT = ("framework", "fluid", "params", "nu_target", "nu_half", "nu_fit", "nu_fit_stderr", "profile_rms",
                 "slip_top", "slip_bottom", "lag_time", "t_half", "reynolds", "mach", "n_particles", "n_steps", "dt",
                 "wall_time", "converged", "output")

    @property
    def solution(self) -> solutions.CouetteSolution:
        """The exact solution the cell was held against."""
        return solutions.get(self.solution_name)

    @property
    def primary(self) -> str:
        """The estimator that answers for this cell (``nu_fit`` or ``nu_stress``; the cell decides)."""
        p = self.extra.get("primary_estimator", "nu_fit")
        return p if p == "nu_stress" and self.extra.get("nu_stress") is not None else "nu_fit"

    @property
    def nu(self) -> float:
        """The measured viscosity: the primary estimator's value (framework units)."""
        return float(self.extra["nu_stress"]) if self.primary == "nu_stress" else self.nu_fit

    @property
    def nu_err(self) -> float:
        """Statistical standard error of :attr:`nu`."""
        if self.primary == "nu_stress":
            e = self.extra.get("nu_stress_stderr")
            return float(e) if e is not None else float("nan")
        return self.nu_fit_stderr

    @property
    def error(self) -> float | None:
        """nu / nu_target - 1 with the primary estimator (None without a target)."""
        if self.nu_target is None or not math.isfinite(self.nu) or not self.nu_target:
            return None
        return self.nu / self.nu_target - 1.0

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self._CONTRACT}
        d.update({"plot": self.plot_path, "status": self.status, "replicas": self.replicas,
                  "nu_replicas": list(self.nu_replicas), "nu_si": self.nu_si, "error": self.error,
                  "nu": self.nu, "nu_err": self.nu_err, "primary_estimator": self.primary,
                  "limiting_criterion": self.plan.get("limiting"), "predicted_wall_time": self.plan.get("predicted_wall_time"),
                  "units": dict(self.units), "solution": self.solution_name, "gap": self.gap, "wall_speed": self.wall_speed,
                  "notes": list(self.notes), **self.extra})
        d.setdefault("nu_stress", None)   # a contract key: null when the cell or the run had no steady stress
        return d

    def __repr__(self) -> str:
        u = self.units.get("nu", "")
        err = f", error {100 * self.error:+.2f} %" if self.error is not None else ""
        return (f"<ViscometerResult {self.framework}: {self.primary} = {self.nu:.4g} ± {self.nu_err:.2g} {u}"
                f"{err}, nu_fit = {self.nu_fit:.4g}, nu_half = {self.nu_half:.4g} {u}, {self.n_particles} particles x {self.n_steps} steps, "
                f"{self.status}{', converged' if self.converged else ''}>")

    def analytic(self, nu: float | None = None) -> np.ndarray:
        """Exact u* at the recorded (t, y*) for *nu* (default ``nu_fit``, with the lag)."""
        nu = self.nu_fit if nu is None else nu
        ts = np.clip(self.t - self.lag_time, 0.0, None) * nu / self.gap ** 2
        return self.solution(ts[:, None], self.y_star[None, :])

    # ---------------------------------------------------------------- output
    def to_data(self) -> dict:
        """Everything :meth:`save` writes, as nested plain data."""
        return {
            "result": {k: v for k, v in self.as_dict().items() if k not in ("params", "fluid")},
            "params": self.params,
            "fluid": self.fluid or {},
            "mapping": self.mapping,
            "units": self.units,
            "profiles": {"t": self.t, "y_star": self.y_star, "u_star": self.u_star, "density": self.density,
                         "u_star_exact": self.analytic() if len(self.t) else np.zeros((0, len(self.y_star)))},
            "plan": self.plan,
            "deck": {"text": self.deck},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write profiles, exact profiles, parameters, plan, deck, units and provenance to HDF5 (atomically)."""
        return save_h5(Path(path).resolve(), self.to_data(),
                       provenance=provenance(seeds=self.extra.get("seeds"), framework=self.framework,
                                             wall_time=self.wall_time, deck=self.deck))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ViscometerResult":
        """A result written by :meth:`save`, as a :class:`ViscometerResult` (``load_h5`` gives the raw data)."""
        data = load_h5(path)
        r = dict(data.get("result", {}))
        prof = data.get("profiles", {})
        names = {f.name for f in fields(cls)}
        kw = {k: r[k] for k in names if k in r and k not in ("params", "fluid", "units", "extra", "notes", "plan",
                                                             "deck", "nu_replicas", "solution_name")}
        known = names | {"plot", "limiting_criterion", "predicted_wall_time", "solution", "error", "notes", "nu", "nu_err"}
        kw.update(
            params=dict(data.get("params", {})), fluid=dict(data.get("fluid") or {}) or None,
            t=np.asarray(prof.get("t", np.zeros(0))), y_star=np.asarray(prof.get("y_star", np.zeros(0))),
            u_star=np.asarray(prof.get("u_star", np.zeros((0, 0)))), density=np.asarray(prof.get("density", np.zeros((0, 0)))),
            plan=dict(data.get("plan", {})), deck=str(data.get("deck", {}).get("text", "")),
            solution_name=str(r.get("solution", "walls")), nu_replicas=list(np.atleast_1d(r.get("nu_replicas", []))),
            notes=list(np.atleast_1d(r.get("notes", []))), plot_path=r.get("plot"), mapping=dict(data.get("mapping", {})),
            units=dict(data.get("units", {})), extra={k: v for k, v in r.items() if k not in known})
        for key in ("gap", "wall_speed"):
            kw.setdefault(key, float("nan"))
        kw.setdefault("replicas", 1)
        kw["converged"] = bool(kw.get("converged", False))
        return cls(**kw)

    def plot(self, ax=None, path: str | os.PathLike | None = None):
        """Figs. 12/16 of the report: profiles vs exact at several times; mid-plane u*(t).

        Returns the Axes (two of them when *ax* is None: profiles, mid-plane).
        """
        from multiscale.plotting import save_figure, viscometer_figure

        axes = viscometer_figure(self, ax=ax)
        if path is not None:
            save_figure(axes[0].figure, path)
        return axes
