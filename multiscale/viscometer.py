"""The virtual Couette viscometer: protocol, estimators, result.

The protocol (seed report §4.3) is the same for every framework: build the
cell (walls or sliding periodic images), equilibrate, optionally pre-shear
and quench, then start the moving wall and record ensemble-averaged
velocity and density profiles across the gap at a few hundred times.  The
framework supplies everything physics-specific through
``framework.viscometer_setup(...)`` -> :class:`Setup` (the scene, the time
step plan, the analytic solution that applies, the watchdog limits); this
module never branches on the framework's name.

Estimators (:mod:`multiscale.couette`):

* ``nu_half`` -- from the half-time of the mid-plane velocity,
  :math:`\\nu = Fo_{1/2} d^2 / t_{1/2}` with :math:`Fo_{1/2} = 0.0946869595678`;
* ``nu_fit`` -- least squares of every recorded profile against the exact
  solution, with a lag (time-shift) parameter, and its standard error;
* ``profile_rms`` -- RMS of :math:`u^* - u^*_{exact}` at ``nu_fit``;
* ``slip_top``/``slip_bottom`` -- from the steady part of the run.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from multiscale import couette, engine, registry
from multiscale.encoded import EncodedFluid
from multiscale.errors import InstabilityError, ParameterError
from multiscale.lammps_files import read_ave_chunk
from multiscale.results import load_h5, provenance, save_h5
from multiscale.scene import Scene
from multiscale.timestep import Plan
from multiscale.watchdog import Limits, Watchdog

__all__ = ["Setup", "Viscometer", "ViscometerResult", "STEADY_FO"]

STEADY_FO = 0.6          # t* beyond which the start-up transient is below 0.3 % (exp(-pi^2 t*))
CHECK_EVERY = 50         # steps between watchdog checks (in-process runs); ~2 % overhead on the quick cell
_HALF_FACTOR = 3.0       # also require t > 3 t_half (issue guidance)


@dataclass
class Setup:
    """What a framework hands the viscometer (framework units throughout).

    Attributes
    ----------
    scene_for : callable
        ``scene_for(seed) -> Scene``, the full deck of one replica.
    plan : Plan
        Time step, limiting criterion, predicted cost.
    gap, wall_speed : float
        :math:`d` and :math:`U_0`.
    y_moving : float
        Box coordinate of the moving-wall plane; :math:`y^* = |y - y_{moving}|/d`.
    solution : callable
        ``solution(t_star, y_star)``: :func:`couette.velocity` for walls,
        :func:`couette.velocity_lees_edwards` for sliding images.
    profile_file : str
        ``fix ave/chunk`` output of the measured stage (relative to the run dir).
    u_column, density_column : str
        Column names in *profile_file*.
    time_offset : float
        Subtracted from ``step*dt`` to get the time since the wall started
        (includes half of the averaging window of each frame).
    step0 : int
        Step number at which the wall started.
    limits : Limits
        Watchdog thresholds.
    n_particles : int
    seeds : list of int
        One seed per replica.
    nu_expected : float
        Predicted viscosity used to size the run.
    time_unit, length_unit : str
    info : dict
        Anything else worth saving (geometry, presets).
    """

    scene_for: Callable[[int], Scene]
    plan: Plan
    gap: float
    wall_speed: float
    y_moving: float
    solution: Callable = couette.velocity
    profile_file: str = "profile.dat"
    u_column: str = "vx"
    density_column: str = "density/number"
    time_offset: float = 0.0
    step0: int = 0
    limits: Limits = field(default_factory=Limits)
    n_particles: int = 0
    seeds: list = field(default_factory=lambda: [1])
    nu_expected: float = float("nan")
    time_unit: str = "s"
    length_unit: str = "m"
    info: dict = field(default_factory=dict)
    segments: list | None = None   # [(start_step, sign), ...]: wall reversals, each a new start-up


def _steady_fo(solution) -> float:
    """Fourier number beyond which *solution* is steady to 0.3 % (walls: 0.6)."""
    return float(getattr(solution, "steady_fourier", STEADY_FO))


class _StopRun(Exception):
    """Raised from the adaptive check to end the measured stage early."""


@dataclass
class ViscometerResult:
    """The viscometer's answer and the data behind it.

    Contract keys (``as_dict``): framework, fluid, params, nu_target, nu_half,
    nu_fit, nu_fit_stderr, profile_rms, slip_top, slip_bottom, lag_time,
    t_half, reynolds, mach, n_particles, n_steps, dt, wall_time, converged,
    output.  Viscosities in m²/s (SPH) or reduced units (DPD; ``nu_si``
    converts through the encoding's time unit).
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

    _CONTRACT = ("framework", "fluid", "params", "nu_target", "nu_half", "nu_fit", "nu_fit_stderr", "profile_rms",
                 "slip_top", "slip_bottom", "lag_time", "t_half", "reynolds", "mach", "n_particles", "n_steps", "dt",
                 "wall_time", "converged", "output")

    @property
    def solution(self):
        return getattr(couette, self.solution_name)

    @property
    def nu_si(self) -> float | None:
        """nu_fit in m²/s (DPD: through the viscosity-mapped time unit)."""
        if "length_unit_m" in self.mapping and "time_unit_s" in self.mapping:
            return self.nu_fit * self.mapping["length_unit_m"] ** 2 / self.mapping["time_unit_s"]
        return self.nu_fit if not self.mapping else None

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self._CONTRACT}
        d.update({"plot": self.plot_path, "status": self.status, "replicas": self.replicas,
                  "nu_replicas": list(self.nu_replicas), "nu_si": self.nu_si,
                  "limiting_criterion": self.plan.get("limiting"), "predicted_wall_time": self.plan.get("predicted_wall_time"),
                  "notes": list(self.notes), **self.extra})
        return d

    def analytic(self, nu: float | None = None) -> np.ndarray:
        """Exact u* at the recorded (t, y*) for *nu* (default ``nu_fit``, with the lag)."""
        nu = self.nu_fit if nu is None else nu
        ts = np.clip(self.t - self.lag_time, 0.0, None) * nu / self.gap ** 2
        return self.solution(ts[:, None], self.y_star[None, :])

    # ---------------------------------------------------------------- output
    def save(self, path: str | os.PathLike) -> Path:
        """Write profiles, exact profiles, parameters, plan, deck and provenance to HDF5 (atomically)."""
        data = {
            "result": {k: v for k, v in self.as_dict().items() if k not in ("params", "fluid")},
            "params": self.params,
            "fluid": self.fluid or {},
            "mapping": self.mapping,
            "profiles": {"t": self.t, "y_star": self.y_star, "u_star": self.u_star, "density": self.density,
                         "u_star_exact": self.analytic() if len(self.t) else np.zeros((0, len(self.y_star)))},
            "plan": self.plan,
            "deck": {"text": self.deck},
        }
        return save_h5(path, data, provenance=provenance(seeds=self.extra.get("seeds"), framework=self.framework,
                                                        wall_time=self.wall_time, deck=self.deck))

    @classmethod
    def load(cls, path) -> dict:
        return load_h5(path)

    def plot(self, ax=None, path: str | os.PathLike | None = None):
        """Figs. 12/16 of the report: profiles vs exact at several times; mid-plane u*(t).

        Returns the Axes (two of them when *ax* is None: profiles, mid-plane).
        """
        from multiscale.plotting import viscometer_figure

        axes = viscometer_figure(self, ax=ax)
        if path is not None:
            axes[0].figure.savefig(path, dpi=120, bbox_inches="tight")
        return axes


class Viscometer:
    """Virtual Couette viscometer for any registered framework.

    Parameters
    ----------
    encoded : EncodedFluid
        From :func:`multiscale.generic` (or ``--params``).
    gap : float, optional
        Wall distance :math:`d` (m for SPH; rc for DPD). Default: the preset's.
    wall_speed : float, optional
        :math:`U_0` (m/s; rc/τ). Default: the preset's.
    preset : {"quick", "reference"}
    seed : int
    np : int
        MPI ranks per run (``mpiexec -n``); 1 runs in-process.
    tolerance : float
        Relative standard error of ``nu_fit`` at which the run may stop.
    duration : float, optional
        Length of the measured stage in Fourier numbers (default: until steady).
    dt : float, optional
        Force the time step (the planner's choice is reported beside it).
    max_wall_time : float, optional
        Refuse runs predicted to take longer (seconds).
    workdir : path, optional
        Where LAMMPS runs; a temporary directory by default.
    progress : bool
        Show tqdm bars.
    options : dict
        Framework-specific cell options (e.g. ``replicas`` for DPD, ``geometry``).
    """

    def __init__(self, encoded: EncodedFluid, gap: float | None = None, wall_speed: float | None = None, *,
                 preset: str = "quick", seed: int = 1, np: int = 1, tolerance: float | None = None,
                 duration: float | None = None, dt: float | None = None, max_wall_time: float | None = None,
                 workdir: str | os.PathLike | None = None, progress: bool = False, adaptive: bool = True,
                 **options):
        if not isinstance(encoded, EncodedFluid):
            raise ParameterError("Viscometer needs an EncodedFluid: use multiscale.generic(fluid, framework=...)")
        if np < 1:
            raise ParameterError(f"--np must be >= 1, got {np}")
        if tolerance is not None and not (0 < tolerance < 1):
            raise ParameterError(f"tolerance must be in (0, 1), got {tolerance}")
        self.encoded = encoded
        self.framework = registry.get(encoded.framework)
        self.np = int(np)
        self.tolerance = tolerance
        self.adaptive = adaptive and self.np == 1
        self.progress = progress
        self.workdir = Path(workdir) if workdir else None
        self._reversal: list[float] = []
        self._temperatures: list[float] = []
        self._stress: list[tuple] = []
        if options.get("reversal"):
            self.adaptive = False  # the reverse stage must follow a full forward stage
        for key, value in (("gap", gap), ("wall_speed", wall_speed), ("duration", duration), ("dt", dt),
                           ("max_wall_time", max_wall_time)):
            if value is not None and not (isinstance(value, (int, float)) and not isinstance(value, bool)
                                          and math.isfinite(value) and value > 0):
                raise ParameterError(f"{key} must be a positive finite number, got {value!r}")
        try:
            self.setup: Setup = self.framework.viscometer_setup(
                encoded, gap=gap, wall_speed=wall_speed, preset=preset, seed=seed, duration=duration, dt=dt,
                np=self.np, max_wall_time=max_wall_time, **options)
        except TypeError as exc:  # an option this framework's cell does not take
            if "unexpected keyword argument" not in str(exc):
                raise
            import re

            bad = re.findall(r"argument '(\w+)'", str(exc))
            raise ParameterError(f"unknown {encoded.framework} viscometer option {bad[0] if bad else str(exc)!r}; "
                                 "check the spelling against the framework's cell options") from None
        if self.tolerance is None:  # the framework knows how noisy its fluid is (DPD: thermal noise)
            self.tolerance = float(self.setup.info.get("tolerance", 0.02))

    # ----------------------------------------------------------------- export
    def export(self, directory: str | os.PathLike) -> Path:
        """Write ``in.lammps`` (+ data files) runnable with plain ``lmp -in in.lammps``."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        scene = self.setup.scene_for(self.setup.seeds[0])
        for name, text in scene.files.items():
            (directory / name).write_text(text)
        (directory / "in.lammps").write_text(scene.render())
        return directory / "in.lammps"

    # -------------------------------------------------------------------- run
    def run(self, out: str | os.PathLike | None = None, plot: bool = True) -> ViscometerResult:
        """Run every replica, estimate ν, and (with *out*) write ``viscometer.h5`` + ``viscometer.png``."""
        import tempfile

        st = self.setup
        t_start = time.perf_counter()
        base = self.workdir or Path(tempfile.mkdtemp(prefix="multiscale-visc-"))
        frames: list[dict] = []
        decks: list[str] = []
        steps_done = 0
        status, error = "completed", None
        done_replicas = 0
        try:
            for k, seed in enumerate(st.seeds):
                scene = st.scene_for(seed)
                deck = scene.render()
                decks.append(deck)
                rundir = base / f"replica_{k}"
                watchdog = Watchdog(st.limits)
                single = len(st.seeds) == 1 and len(st.segments or [0]) == 1  # one start-up: may stop early
                check = self._adaptive_check(rundir, watchdog) if (self.adaptive and single) else watchdog
                try:
                    res = engine.run_deck(deck, rundir, self.np, progress=self.progress, on_chunk=check, chunk=CHECK_EVERY,
                                          files=scene.files, desc=f"{st.info.get('name', 'viscometer')} {k + 1}/{len(st.seeds)}")
                    steps_done += res.steps
                    tcol = st.info.get("temperature_column")
                    if tcol:
                        self._temperatures += [float(np.mean(b[tcol])) for b in res.thermo[1:] if tcol in (b.dtype.names or ())]
                    last = res.thermo[-1] if res.thermo else None
                    if last is not None and "c_reversal_residual" in (last.dtype.names or ()):
                        self._reversal.append(float(last["c_reversal_residual"][-1]))
                except _StopRun as stop:  # steps of every stage (the step number restarts at the shear)
                    steps_done += int(getattr(stop, "steps_done", stop.args[0] if stop.args else 0))
                frames.extend(self._read_segments(rundir))
                self._stress.extend(self._read_stress(rundir))
                done_replicas += 1
        except InstabilityError as exc:
            status, error = "unstable", exc
            steps_done += int(getattr(exc, "steps_done", 0))
        except KeyboardInterrupt as exc:
            status, error = "interrupted", exc
            steps_done += int(getattr(exc, "steps_done", 0))
        try:
            if status != "completed" and error is not None:
                # the replica that was running when the run stopped holds the partial profiles
                part = base / f"replica_{done_replicas}"
                if (part / st.profile_file).exists():
                    frames.extend(self._read_segments(part))
                frames = [f for f in frames if len(f["t"])]
            result = self._estimate(frames, decks, steps_done, time.perf_counter() - t_start, status)
            if isinstance(error, InstabilityError):  # the diagnostic travels with the partial data
                result.notes.append(f"stopped: {str(error).splitlines()[0]}; the profiles are partial")
                result.extra["instability"] = {"criterion": error.criterion, "step": error.step,
                                               "particles": list(error.particles), "message": str(error)}
            elif status == "interrupted":
                result.notes.append(f"interrupted after {steps_done} steps; the profiles are partial")
            if self._temperatures:
                result.extra["temperature"] = float(np.mean(self._temperatures))
                target = st.info.get("temperature_target")
                if target and abs(result.extra["temperature"] / target - 1) > 0.01:
                    result.notes.append(f"measured temperature {result.extra['temperature']:.4f} is "
                                        f"{100 * (result.extra['temperature'] / target - 1):+.1f} % off kT = {target:g}: "
                                        "the time step is too large for the thermostat (halve --dt)")
            if self._stress and math.isfinite(result.nu_fit):
                result.extra.update(self._nu_from_stress(result.nu_fit))
            if self._reversal:
                h = st.info.get("spacing", st.gap)
                result.extra["reversal_residual_over_spacing"] = float(np.mean(self._reversal)) / h
        finally:
            if self.workdir is None:
                shutil.rmtree(base, ignore_errors=True)
        if out is not None:
            out = Path(out)
            name = "viscometer.h5" if status == "completed" else f"viscometer.{status}.h5"
            result.output = str(out / name)
            if plot and len(result.t) > 2:
                from multiscale.results import atomic_path

                result.plot_path = str(out / name.replace(".h5", ".png"))
                out.mkdir(parents=True, exist_ok=True)
                with atomic_path(result.plot_path, suffix=".png") as tmp:
                    result.plot(path=tmp)
            result.save(result.output)
        if error is not None:
            error.partial_output = result.output   # named by the CLI (exit 3 or 130)
            error.partial_result = result
            raise error
        return result

    def _adaptive_check(self, rundir: Path, watchdog: Watchdog):
        st = self.setup
        state = {"next": 0}

        def check(lmp, step):
            watchdog(lmp, step)
            if lmp is None or step <= st.step0:
                return
            # look at the profiles every ~5 % of the planned stage
            if step < state["next"]:
                return
            state["next"] = step + max(1, st.plan.steps // 20)
            try:
                fr = self._read_profiles(rundir)
            except Exception:
                return
            if len(fr["t"]) < 20:
                return
            try:
                fit = couette.fit_profiles(fr["t"], fr["y_star"] * st.gap, fr["u"], st.gap, st.wall_speed,
                                           lag=True, solution=st.solution)
            except Exception:
                return
            fo_end = fit.nu * (fr["t"][-1] - fit.lag_time) / st.gap ** 2
            t_half = couette.half_time_constant(st.solution) * st.gap ** 2 / fit.nu
            if fo_end >= _steady_fo(st.solution) and fr["t"][-1] > _HALF_FACTOR * t_half and fit.nu_stderr < self.tolerance * fit.nu:
                raise _StopRun(step)

        return check

    def _read_segments(self, rundir: Path) -> list[dict]:
        """Profiles of one run, one dict per start-up segment (``Setup.segments``)."""
        st = self.setup
        raw = read_ave_chunk(rundir / st.profile_file)
        cols = raw["columns"]
        if not len(raw["steps"]):
            return [{"t": np.zeros(0), "y_star": np.zeros(0), "u": np.zeros((0, 0)), "rho": np.zeros((0, 0))}]
        data = raw["data"]
        y = data[0, :, cols.index("Coord1")] * st.info.get("coord_scale", 1.0)
        # bin coordinates are printed with 6 digits: clip the rounding at the walls
        ystar = np.clip(np.abs(y - st.y_moving) / st.gap, 0.0, 1.0)
        if "Ncount" in cols:  # a bin no particle ever visited is not part of the profile
            seen = data[:, :, cols.index("Ncount")].max(axis=0) > 0
            data, ystar = data[:, seen], ystar[seen]
        order = np.argsort(ystar)
        u = data[:, order, cols.index(st.u_column)]
        if st.info.get("remove_mean_flow"):
            # sliding periodic images (remap v) let the box-mean velocity wander: not part of the shear flow
            counts = data[:, order, cols.index("Ncount")] if "Ncount" in cols else np.ones_like(u)
            u = u - (np.sum(u * counts, axis=1) / np.sum(counts, axis=1))[:, None]
        rho = data[:, order, cols.index(st.density_column)] if st.density_column in cols else np.full_like(u, np.nan)
        segments = st.segments or [(st.step0, 1.0)]
        steady = st.solution(np.full(len(order), 1e3), ystar[order]) * st.wall_speed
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

    def _read_stress(self, rundir: Path) -> list[tuple]:
        """(t since the segment's start, shear stress) per segment, from the stress file if the cell writes one."""
        spec = self.setup.info.get("stress")
        path = rundir / spec["file"] if spec else None
        if not spec or not path.exists():
            return []
        rows = np.loadtxt(path, comments="#", ndmin=2)
        if not len(rows):
            return []
        steps = rows[:, 0]
        value = (rows[:, 1:1 + len(spec["weights"])] @ np.asarray(spec["weights"])) * spec["scale"]
        out = []
        segments = self.setup.segments or [(self.setup.step0, 1.0)]
        for k, (start, sign) in enumerate(segments):
            end = segments[k + 1][0] if k + 1 < len(segments) else np.inf
            sel = (steps > start) & (steps <= end)
            out.append(((steps[sel] - start) * self.setup.plan.dt, sign * value[sel]))
        return out

    def _nu_from_stress(self, nu_fit: float) -> dict:
        """Second route: steady shear stress / (shear rate x mass density), from each segment's steady part."""
        st = self.setup
        spec = st.info["stress"]
        t_steady = 0.8 * _steady_fo(st.solution) * st.gap ** 2 / nu_fit
        per_segment = [float(np.mean(v[t >= t_steady])) for t, v in self._stress if np.sum(t >= t_steady) >= 3]
        if not per_segment:
            return {"nu_stress": None, "nu_stress_note": "no steady part long enough for the stress route"}
        eta = np.array(per_segment) / spec["shear_rate"]
        nu = eta / spec["mass_density"]
        err = float(np.std(nu, ddof=1) / math.sqrt(len(nu))) if len(nu) > 1 else None
        return {"nu_stress": float(np.mean(nu)), "nu_stress_stderr": err, "stress_route": spec["what"]}

    def _read_profiles(self, rundir: Path) -> dict:
        """The first start-up segment of a run (what the adaptive check looks at)."""
        return self._read_segments(rundir)[0]

    def _estimate(self, frames: list[dict], decks: list[str], steps: int, wall: float, status: str) -> ViscometerResult:
        st = self.setup
        enc = self.encoded
        nan = float("nan")
        n = min((len(f["t"]) for f in frames), default=0)
        notes: list[str] = list(st.plan.notes)
        nu_reps = []
        if n >= 5:
            t = frames[0]["t"][:n]
            y_star = frames[0]["y_star"]
            u = np.mean([f["u"][:n] for f in frames], axis=0)
            rho = np.mean([f["rho"][:n] for f in frames], axis=0)
            for f in frames if len(frames) > 1 else []:
                try:
                    nu_reps.append(couette.fit_profiles(f["t"][:n], y_star * st.gap, f["u"][:n], st.gap, st.wall_speed,
                                                        lag=True, solution=st.solution).nu)
                except Exception:
                    nu_reps.append(nan)
        else:
            t, y_star = np.zeros(0), (frames[0]["y_star"] if frames else np.zeros(0))
            u = rho = np.zeros((0, len(y_star)))
        nu_half = t_half = nu_fit = nu_err = lag = rms = slip_t = slip_b = nan
        converged = False
        if n >= 5:
            half_y = getattr(st.solution, "half_point", 0.5)
            u_mid = np.array([np.interp(half_y, y_star, row) for row in u])
            if getattr(st.solution, "odd_about_centre", False):
                # average the mirror point too: half the noise of one point
                u_mid = 0.5 * (u_mid - np.array([np.interp(1.0 - half_y, y_star, row) for row in u]))
            try:
                nu_half, t_half = couette.nu_from_half_time(t, u_mid, st.gap, st.wall_speed, solution=st.solution)
            except ParameterError as exc:
                notes.append(f"half-time estimator: {exc}")
            try:
                fit = couette.fit_profiles(t, y_star * st.gap, u, st.gap, st.wall_speed, lag=True, solution=st.solution)
                nu_fit, lag, rms = fit.nu, fit.lag_time, fit.rms
                nu_err = fit.nu_stderr
                if len(nu_reps) > 1 and np.all(np.isfinite(nu_reps)):
                    # replicas are independent: their spread is the honest error bar
                    nu_err = max(nu_err, float(np.std(nu_reps, ddof=1) / math.sqrt(len(nu_reps))))
                fo = np.clip(t - lag, 0, None) * nu_fit / st.gap ** 2
                steady_fo = _steady_fo(st.solution)
                steady = fo >= 0.8 * steady_fo
                if steady.sum() >= 3:
                    slip = couette.steady_slip(y_star * st.gap, u[steady].mean(axis=0), st.gap, st.wall_speed,
                                               solution=st.solution)
                    slip_t, slip_b = slip.slip_top, slip.slip_bottom
                else:
                    notes.append(f"run ended at t* = {fo[-1]:.2f} < {0.8 * steady_fo:.2g}: no steady part for the slip")
                converged = bool(fo[-1] >= steady_fo * 0.95 and nu_err < self.tolerance * nu_fit and status == "completed")
                if not converged and status == "completed":
                    notes.append(f"not converged: t* reached {fo[-1]:.2f} (need {steady_fo}), "
                                 f"stderr/nu = {nu_err / nu_fit:.3g} (tolerance {self.tolerance}); "
                                 "rerun with a longer --duration or more replicas")
            except ParameterError as exc:
                notes.append(f"profile fit: {exc}")
        nu_ref = nu_fit if math.isfinite(nu_fit) else st.nu_expected
        params = {k: v for k, v in enc.params.items() if v is not None}
        return ViscometerResult(
            framework=enc.framework, fluid=enc.fluid.as_dict() if enc.fluid else None, params=params,
            nu_target=enc.nu_target, nu_half=nu_half, t_half=t_half, nu_fit=nu_fit, nu_fit_stderr=nu_err,
            lag_time=lag, profile_rms=rms, slip_top=slip_t, slip_bottom=slip_b,
            reynolds=st.wall_speed * st.gap / nu_ref if nu_ref and math.isfinite(nu_ref) else nan,
            mach=st.info.get("mach", nan), n_particles=st.n_particles, n_steps=int(steps), dt=st.plan.dt,
            wall_time=wall, converged=converged, t=t, y_star=y_star, u_star=u / st.wall_speed, density=rho,
            gap=st.gap, wall_speed=st.wall_speed, plan=st.plan.as_dict(), deck=decks[0] if decks else "",
            solution_name=st.solution.__name__, replicas=len(frames), nu_replicas=nu_reps, status=status,
            notes=notes, mapping=dict(enc.mapping),
            extra={"seeds": list(st.seeds[:max(1, len(frames))]), "time_unit": st.time_unit,
                   "length_unit": st.length_unit, **st.info})
