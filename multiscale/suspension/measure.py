"""The effective viscosity of a suspension across its K configurations, relative to the fluid alone.

Per configuration (replica) the hook reads the replica's own files:

* ``nu_stress`` -- steady wall shear stress / (shear rate x fluid mass density)
  (:func:`multiscale.viscometer.estimate.nu_from_stress` on that replica, its
  steady window set by the viscosity it gives: :func:`steady_stress_viscosity`);
* ``nu_fit`` -- least squares of that replica's start-up profiles against the
  exact Couette solution (:func:`multiscale.viscometer.estimate.estimate`);
* the disks' steady spin and speed (``bodies.dat``), against the free-body
  values in simple shear: spin :math:`-\\dot\\gamma/2`, speed :math:`U_0 y/d`.

After the last configuration it returns (into the result's ``extra``):
``nu_effective`` (mean ``nu_stress``), ``nu_effective_err`` (its standard
error across configurations), ``nu_effective_fit`` (+ ``_err``), the
reference cell's ``nu_reference`` / ``nu_reference_fit`` (the same cell
without bodies, run once and cached per process), ``relative_viscosity``
(+ ``_err``, ``_fit``), ``solid_fraction``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from multiscale.viscometer import PostRun

__all__ = ["SuspensionMeasurement", "read_bodies", "steady_mean", "mean_err"]

_REFERENCE_CACHE: dict = {}


def read_bodies(path) -> tuple[np.ndarray, np.ndarray]:
    """``fix ave/time mode vector`` output -> (steps (n,), values (n, rows, cols))."""
    steps, blocks, rows = [], [], []
    with open(path) as fh:
        lines = [ln.split() for ln in fh if ln.strip() and not ln.startswith("#")]
    i = 0
    while i < len(lines):
        step, nrow = int(lines[i][0]), int(lines[i][1])
        rows = [[float(x) for x in lines[i + 1 + r][1:]] for r in range(nrow)]
        steps.append(step)
        blocks.append(rows)
        i += 1 + nrow
    return np.array(steps), np.array(blocks)


def steady_mean(t: np.ndarray, v: np.ndarray, t_steady: float):
    """Mean of *v* over ``t >= t_steady`` (along the first axis)."""
    sel = t >= t_steady
    return np.mean(v[sel], axis=0) if np.any(sel) else np.full(v.shape[1:], np.nan)


def mean_err(values) -> tuple[float, float]:
    """(mean, standard error of the mean; nan for one value)."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if not len(x):
        return float("nan"), float("nan")
    return float(np.mean(x)), float(np.std(x, ddof=1) / math.sqrt(len(x))) if len(x) > 1 else float("nan")


def steady_stress_viscosity(stress, setup, start: float | None = None, iterations: int = 6):
    """nu from one replica's steady wall stress, its steady window set self-consistently.

    The window starts at 0.8 x the steady Fourier number of the viscosity it
    gives, iterated from the larger of the planned viscosity and *start* (the
    replica's start-up fit): a too-low guess would push the window past the
    end of the run (measured: one grain-salted configuration, and a
    single-configuration sweep point that stopped early, lost their value
    that way).  The last value whose window held steady points is returned.
    """
    from multiscale.viscometer.estimate import nu_from_stress

    guesses = [g for g in (setup.nu_expected, start) if g is not None and math.isfinite(g) and g > 0]
    nu = max(guesses)
    out = None
    for _ in range(iterations):
        got = nu_from_stress(stress, setup, nu).get("nu_stress")
        if got is None:
            break
        done = abs(got - nu) < 1e-3 * nu
        out = nu = got
        if done:
            break
    return out


class SuspensionMeasurement:
    """Per-configuration values, collected replica by replica (reset at replica 0)."""

    def __init__(self, setup, extra, layout, fraction_key="solid_fraction"):
        self.setup, self.extra, self.layout, self.fraction_key = setup, extra, layout, fraction_key
        self.values: dict[int, dict] = {}

    @classmethod
    def hook(cls, setup, extra, layout, fraction_key="solid_fraction") -> PostRun:
        return PostRun("suspension", cls(setup, extra, layout, fraction_key))

    def __call__(self, run) -> dict:
        from multiscale.viscometer.estimate import estimate, read_segments, read_stress

        st = self.setup
        rundir = Path(run.workdir)
        k = int(rundir.name.rsplit("_", 1)[-1]) if rundir.name.startswith("replica_") else len(self.values)
        if k == 0:
            self.values = {}
        est = estimate(read_segments(rundir, st), st)
        nu_fit = est.nu_fit
        nu_stress = steady_stress_viscosity(read_stress(rundir, st), st, start=nu_fit)
        vals = {"nu_stress": nu_stress, "nu_fit": nu_fit}
        path = rundir / "bodies.dat"
        if path.exists():
            steps, blocks = read_bodies(path)
            t = steps * st.plan.dt
            t_steady = 0.8 * st.steady_fourier * st.gap ** 2 / (nu_stress or st.nu_expected)
            mean = steady_mean(t, blocks, t_steady)   # (bodies, [y, vx, omega_z])
            rate = st.wall_speed / st.gap
            vals["spin_ratio"] = float(np.mean(mean[:, 2]) / (-0.5 * rate))
            vals["speed_ratio"] = float(np.mean(mean[:, 1] / (rate * mean[:, 0])))
        self.values[k] = vals
        if len(self.values) < len(st.seeds):
            return {}
        return self.summary()

    def summary(self) -> dict:
        vals = [self.values[k] for k in sorted(self.values)]
        nu, nu_err = mean_err([v["nu_stress"] for v in vals])
        fit, fit_err = mean_err([v["nu_fit"] for v in vals])
        out = {"nu_effective": nu, "nu_effective_err": nu_err, "nu_effective_fit": fit,
               "nu_effective_fit_err": fit_err, self.fraction_key: self.layout["fraction"],
               self.fraction_key + "_requested": self.extra.fraction,
               ("n_bodies" if self.fraction_key == "solid_fraction" else "n_salt"): float(self.layout["count"]),
               "configurations": float(len(vals))}
        if "confinement" in self.layout:   # gap over the no-slip radius (multiscale.suspension.confinement)
            out["confinement_ratio"] = float(self.layout["confinement"])
        for key in ("spin_ratio", "speed_ratio"):
            if all(key in v for v in vals):
                out[key], out[key + "_err"] = mean_err([v[key] for v in vals])
        ref = self.extra.reference() if getattr(self.extra, "reference", None) else None
        if ref:
            out.update(ref)
            out["relative_viscosity"] = nu / ref["nu_reference"]
            out["relative_viscosity_err"] = nu_err / ref["nu_reference"]
            out["relative_viscosity_fit"] = fit / ref["nu_reference_fit"]
            out["relative_viscosity_fit_err"] = fit_err / ref["nu_reference_fit"]
        return {k: v for k, v in out.items() if v is not None}


def reference(key, run) -> dict:
    """``run()`` -> ViscometerResult of the cell without bodies, cached under *key* for this process."""
    if key not in _REFERENCE_CACHE:
        res = run()
        _REFERENCE_CACHE[key] = {"nu_reference": float(res.extra.get("nu_stress") or float("nan")),
                                 "nu_reference_fit": float(res.nu_fit)}
    return dict(_REFERENCE_CACHE[key])
