"""The viscometer's estimators as pure functions of recorded profiles.

:func:`read_segments` and :func:`read_stress` turn a run directory into
frames; :func:`estimate` turns frames into the viscosity, with no LAMMPS and
no state: the same frames always give the same numbers (tests feed it exact
synthetic profiles).

Estimators (:mod:`multiscale.couette`):

* ``nu_half`` -- from the half-time of the mid-plane velocity,
  :math:`\\nu = Fo_{1/2} d^2 / t_{1/2}` with :math:`Fo_{1/2} = 0.0946869595678`;
* ``nu_fit`` -- least squares of every recorded profile against the exact
  solution, with a lag (time-shift) parameter, and its standard error
  (the replicas' spread when there are several);
* ``profile_rms`` -- RMS of :math:`u^* - u^*_{exact}` at ``nu_fit``;
* ``slip_top``/``slip_bottom`` -- from the steady part of the run;
* ``nu_stress`` -- steady shear stress over shear rate and mass density.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from multiscale import couette
from multiscale.errors import ParameterError
from multiscale.lammps_files import read_ave_chunk
from multiscale.viscometer.setup import Setup

__all__ = ["Frames", "Estimate", "read_segments", "read_stress", "estimate", "nu_from_stress", "STEADY_FO"]

STEADY_FO = 0.6          # t* beyond which the wall start-up transient is below 0.3 % (exp(-pi^2 t*))

Frames = dict            # {"t": (n,), "y_star": (m,), "u": (n, m), "rho": (n, m)}: one start-up


@dataclass
class Estimate:
    """What :func:`estimate` finds in the frames (framework units)."""

    t: np.ndarray
    y_star: np.ndarray
    u: np.ndarray
    rho: np.ndarray
    nu_half: float = float("nan")
    t_half: float = float("nan")
    nu_half_stderr: float = float("nan")
    nu_fit: float = float("nan")
    nu_fit_stderr: float = float("nan")
    lag_time: float = float("nan")
    profile_rms: float = float("nan")
    slip_top: float = float("nan")
    slip_bottom: float = float("nan")
    converged: bool = False
    nu_replicas: list = field(default_factory=list)
    notes: list = field(default_factory=list)


def read_segments(rundir: str | Path, setup: Setup) -> list[Frames]:
    """Profiles of one run directory, one frames dict per start-up segment (``Setup.segments``)."""
    st = setup
    raw = read_ave_chunk(Path(rundir) / st.profile_file)
    cols = raw["columns"]
    if not len(raw["steps"]):
        return [{"t": np.zeros(0), "y_star": np.zeros(0), "u": np.zeros((0, 0)), "rho": np.zeros((0, 0))}]
    data = raw["data"]
    y = data[0, :, cols.index("Coord1")] * st.coord_scale
    # bin coordinates are printed with 6 digits: clip the rounding at the walls
    ystar = np.clip(np.abs(y - st.y_moving) / st.gap, 0.0, 1.0)
    if "Ncount" in cols:  # a bin no particle ever visited is not part of the profile
        seen = data[:, :, cols.index("Ncount")].max(axis=0) > 0
        data, ystar = data[:, seen], ystar[seen]
    order = np.argsort(ystar)
    u = data[:, order, cols.index(st.u_column)]
    if st.remove_mean_flow:
        # sliding periodic images (remap v) let the box-mean velocity wander: not part of the shear flow
        counts = data[:, order, cols.index("Ncount")] if "Ncount" in cols else np.ones_like(u)
        u = u - (np.sum(u * counts, axis=1) / np.sum(counts, axis=1))[:, None]
    rho = data[:, order, cols.index(st.density_column)] if st.density_column in cols else np.full_like(u, np.nan)
    segments = st.segments or [(st.step0, 1.0)]
    steady = st.solution.steady(ystar[order]) * st.wall_speed
    out = []
    for k, (start, sign) in enumerate(segments):
        end = segments[k + 1][0] if k + 1 < len(segments) else np.inf
        sel = (raw["steps"] > start) & (raw["steps"] <= end)
        t = (raw["steps"][sel] - start) * st.plan.dt - st.time_offset
        uk = sign * u[sel]
        if k > 0:
            # a reversal starts from the steady profile -S: (u + S)/2 is the start-up from rest
            uk = 0.5 * (uk + steady[None, :])
        keep = t > 0
        out.append({"t": t[keep], "y_star": ystar[order], "u": uk[keep], "rho": rho[sel][keep]})
    return out


def read_stress(rundir: str | Path, setup: Setup) -> list[tuple]:
    """(time since the segment's start, shear stress) per segment, from the cell's stress file."""
    spec = setup.stress
    path = Path(rundir) / spec.file if spec else None
    if not spec or not path.exists():
        return []
    rows = np.loadtxt(path, comments="#", ndmin=2)
    if not len(rows):
        return []
    steps = rows[:, 0]
    value = (rows[:, 1:1 + len(spec.weights)] @ np.asarray(spec.weights, float)) * spec.scale
    out = []
    segments = setup.segments or [(setup.step0, 1.0)]
    for k, (start, sign) in enumerate(segments):
        end = segments[k + 1][0] if k + 1 < len(segments) else np.inf
        sel = (steps > start) & (steps <= end)
        out.append(((steps[sel] - start) * setup.plan.dt, sign * value[sel]))
    return out


def nu_from_stress(stress: list[tuple], setup: Setup, nu_fit: float) -> dict:
    """Second route: steady shear stress / (shear rate x mass density), from each segment's steady part."""
    spec = setup.stress
    t_steady = 0.8 * setup.steady_fourier * setup.gap ** 2 / nu_fit
    per_segment = [float(np.mean(v[t >= t_steady])) for t, v in stress if np.sum(t >= t_steady) >= 3]
    if not per_segment:
        return {"nu_stress": None, "nu_stress_note": "no steady part long enough for the stress route"}
    nu = np.array(per_segment) / spec.shear_rate / spec.mass_density
    err = float(np.std(nu, ddof=1) / math.sqrt(len(nu))) if len(nu) > 1 else None
    return {"nu_stress": float(np.mean(nu)), "nu_stress_stderr": err, "stress_route": spec.what}


def _at(y_star: np.ndarray, u: np.ndarray, y: float) -> np.ndarray:
    """Every frame's velocity at *y* (fraction of the gap): a cubic spline through the rows.

    An odd number of spacings puts the mid-plane between two rows; a straight line between them reads the
    curved start-up profile high at the half-time and biased nu_half by +5.7 % at N = 5, +1.1 % at N = 11
    (exact profiles); the spline's error is below 0.02 % (tests/test_couette.py).  Linear below 4 rows.
    """
    if len(y_star) < 4:
        return np.array([np.interp(y, y_star, row) for row in u])
    from scipy.interpolate import CubicSpline

    return np.asarray(CubicSpline(y_star, u, axis=1)(y), float)


def _half_time_stderr(t: np.ndarray, u_star: np.ndarray, t_half: float, window: float = 0.25) -> float:
    r"""Standard error (s) of the half-time: the mid-plane velocity's scatter over its slope at :math:`t_{1/2}`.

    A cubic in *t* is fitted to the frames within ``window`` :math:`t_{1/2}` of the crossing; its residual
    RMS :math:`s_u` (in U0) over the fitted slope :math:`|\dot u^*(t_{1/2})|` is the time error of a crossing
    read from the recorded frames, :math:`\sigma_{t} = s_u/|\dot u^*|`, so
    :math:`\sigma_\nu/\nu = \sigma_t/t_{1/2}`.  It matches the spread of :math:`\hat\nu_{1/2}` over noise
    realisations at 0.2 % of U0 and overstates it at 1 % (x1.6: the first crossing of a noisy curve is biased
    early and scatters less; tests/test_couette.py).  NaN with fewer than 8 frames in the window.
    """
    near = np.abs(t - t_half) <= window * t_half
    if near.sum() < 8:
        return float("nan")
    x = (t[near] - t_half) / t_half
    c = np.polyfit(x, u_star[near], 3)
    r = u_star[near] - np.polyval(c, x)
    s_u = float(np.sqrt(np.sum(r ** 2) / (near.sum() - 4)))
    slope = abs(float(c[2])) / t_half   # du*/dt at the crossing (1/s)
    return s_u / slope if slope > 0 else float("nan")


def estimate(frames: list[Frames], setup: Setup, *, tolerance: float | None = None,
             status: str = "completed") -> Estimate:
    """Viscosity estimators of the start-ups in *frames* held against ``setup.solution``.

    Parameters
    ----------
    frames : list of dict
        One dict per start-up (replica or segment): ``t`` (n,), ``y_star`` (m,),
        ``u`` (n, m) in framework units, ``rho`` (n, m).
    setup : Setup
        Gap, wall speed and exact solution of the cell.
    tolerance : float, optional
        Relative stderr of ``nu_fit`` required to call the run converged
        (default ``setup.tolerance``).
    status : str
        ``"completed"`` unless the run stopped early (then never converged).

    Returns
    -------
    Estimate

    Examples
    --------
    >>> import numpy as np
    >>> from multiscale import couette
    >>> # exact profiles of nu = 1e-6 m^2/s in a 1 mm gap (see tests/test_viscometer_estimate.py)
    """
    st = setup
    tol = st.tolerance if tolerance is None else float(tolerance)
    nan = float("nan")
    frames = [f for f in frames if len(f["t"])]
    n = min((len(f["t"]) for f in frames), default=0)
    y_star = frames[0]["y_star"] if frames else np.zeros(0)
    if n < 5:
        return Estimate(t=np.zeros(0), y_star=y_star, u=np.zeros((0, len(y_star))), rho=np.zeros((0, len(y_star))),
                        notes=[f"only {n} profiles recorded: nothing to fit"] if status == "completed" else [])
    t = frames[0]["t"][:n]
    u = np.mean([f["u"][:n] for f in frames], axis=0)
    rho = np.mean([f["rho"][:n] for f in frames], axis=0)
    out = Estimate(t=t, y_star=y_star, u=u, rho=rho)
    if len(frames) > 1:
        for f in frames:
            try:
                out.nu_replicas.append(couette.fit_profiles(f["t"][:n], y_star * st.gap, f["u"][:n], st.gap,
                                                            st.wall_speed, lag=True, solution=st.solution).nu)
            except Exception:
                out.nu_replicas.append(nan)
    sol = st.solution
    u_mid = _at(y_star, u, sol.half_point)
    if sol.odd_about_centre:
        # average the mirror point too: half the noise of one point
        u_mid = 0.5 * (u_mid - _at(y_star, u, 1.0 - sol.half_point))
    try:
        out.nu_half, out.t_half = couette.nu_from_half_time(t, u_mid, st.gap, st.wall_speed, solution=sol)
        out.nu_half_stderr = out.nu_half * _half_time_stderr(t, u_mid / st.wall_speed, out.t_half) / out.t_half
    except ParameterError as exc:
        out.notes.append(f"half-time estimator: {exc}")
    try:
        fit = couette.fit_profiles(t, y_star * st.gap, u, st.gap, st.wall_speed, lag=True, solution=sol)
    except ParameterError as exc:
        out.notes.append(f"profile fit: {exc}")
        return out
    out.nu_fit, out.lag_time, out.profile_rms, out.nu_fit_stderr = fit.nu, fit.lag_time, fit.rms, fit.nu_stderr
    reps = out.nu_replicas
    if len(reps) > 1 and np.all(np.isfinite(reps)):
        # replicas are independent: their spread is the honest error bar
        out.nu_fit_stderr = max(out.nu_fit_stderr, float(np.std(reps, ddof=1) / math.sqrt(len(reps))))
    fo = np.clip(t - out.lag_time, 0, None) * out.nu_fit / st.gap ** 2
    steady = fo >= 0.8 * st.steady_fourier
    if steady.sum() >= 3:
        slip = couette.steady_slip(y_star * st.gap, u[steady].mean(axis=0), st.gap, st.wall_speed, solution=sol)
        out.slip_top, out.slip_bottom = slip.slip_top, slip.slip_bottom
    else:
        out.notes.append(f"run ended at t* = {fo[-1]:.2f} < {0.8 * st.steady_fourier:.2g}: no steady part for the slip")
    long_enough = bool(fo[-1] >= st.steady_fourier * 0.95)
    precise = bool(out.nu_fit_stderr < tol * out.nu_fit)
    out.converged = long_enough and precise and status == "completed"
    if not out.converged and status == "completed":
        why = ([] if long_enough else [f"t* reached {fo[-1]:.2f} (need {st.steady_fourier:.3g}): rerun with a "
                                       "longer --duration"])
        why += ([] if precise else [f"stderr/nu = {out.nu_fit_stderr / out.nu_fit:.3g} (tolerance {tol:g}): "
                                    "rerun with more replicas"])
        out.notes.append("not converged: " + "; ".join(why))
    return out
