"""The virtual Couette viscometer: :class:`Viscometer`.

The protocol (seed report §4.3) is the same for every framework: build the
cell (walls or sliding periodic images), equilibrate, then start the
shear and record ensemble-averaged velocity and density profiles across
the gap at a few hundred times.  The framework supplies everything
physics-specific through ``framework.viscometer_setup(...)`` ->
:class:`~multiscale.viscometer.setup.Setup`; this module never branches on
the framework's name.  A run keeps no state between calls: ``run()`` twice
gives the same numbers twice.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from multiscale import checks, couette, engine, registry
from multiscale.encoded import EncodedFluid
from multiscale.errors import InstabilityError, ParameterError, UnknownNameError
from multiscale.frameworks.base import Spec, convert
from multiscale.viscometer.estimate import estimate, nu_from_stress, read_segments, read_stress
from multiscale.viscometer.result import ViscometerResult
from multiscale.viscometer.setup import Setup
from multiscale.watchdog import Watchdog

__all__ = ["Viscometer", "CHECK_EVERY", "ACCEPT"]

CHECK_EVERY = 50         # steps between watchdog checks (in-process runs); ~2 % overhead on the quick cell
_HALF_FACTOR = 3.0       # the adaptive stop also requires t > 3 t_half

CHECK_FOURIER = 0.01          # transient rule: spacing of the checks near the stop (t*)
_FAR_FOURIER = 0.03           # ... and before it, while t* < _NEAR x early_stop.MIN_FOURIER
_NEAR = 0.7


def _steps_to_next_check(st, nu: float, fo: float) -> int:
    """Transient rule: steps from a check at t* = *fo* (fitted *nu*) to the next one.

    One check lands just past ``early_stop.MIN_FOURIER``, the earliest t* the rule may stop at.
    """
    from multiscale import early_stop

    if not (math.isfinite(nu) and nu > 0 and math.isfinite(fo) and st.plan.dt > 0):
        return max(1, st.plan.steps // 50)      # no usable fit: the planned stage's 2 %
    per_fourier = st.gap ** 2 / (nu * st.plan.dt)
    lo = early_stop.MIN_FOURIER
    spacing = CHECK_FOURIER if fo >= _NEAR * lo else _FAR_FOURIER
    target = fo + spacing
    if fo < lo < target:
        target = lo * 1.005
    return max(1, int(math.ceil((target - fo) * per_fourier)))


def _check_interval(st, step: int, transient: bool) -> int:
    """Steps to the next look at the profiles (at least one), before a fit has said where the run is."""
    if not transient:
        return max(1, st.plan.steps // 20)
    nu = st.nu_expected                                   # the expected nu places the run in t*
    fo = (step - st.step0) * nu * st.plan.dt / st.gap ** 2 if math.isfinite(nu) else float("nan")
    return _steps_to_next_check(st, nu, fo)


#: default acceptance: |nu_fit / nu_target - 1| within this fraction is a pass
ACCEPT = 0.05

_POSITIVE = Spec("-", low=0.0)
_COMMON = {"gap": Spec("framework length unit"), "wall_speed": Spec("framework speed unit"),
           "duration": Spec("Fourier number"), "dt": Spec("framework time unit"), "max_wall_time": Spec("s", infinite=True),
           "accept": Spec("-", high=1.0)}


class _StopRun(Exception):
    """Raised from the adaptive check to end the measured stage early."""


class Viscometer:
    """Virtual Couette viscometer for any registered framework.

    Parameters
    ----------
    encoded : EncodedFluid
        From :func:`multiscale.generic` (or ``--params``).
    gap : float, optional
        Wall distance :math:`d` (framework length unit: m for SPH, rc for DPD). Default: the preset's.
    wall_speed : float, optional
        :math:`U_0` (framework speed unit). Default: the preset's.
    preset : str
        A preset of the framework's cell (``framework.presets``).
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
        Where LAMMPS runs (kept); a temporary directory by default.  Relative
        paths are resolved against the current directory when the viscometer is made.
    progress : bool
        Show tqdm bars.
    accept : float
        Relative error against the target accepted as a pass (default 0.05).
    **options
        The framework's cell options (``framework.CELL_OPTIONS``); unknown ones raise.

    Examples
    --------
    >>> import multiscale as ms
    >>> enc = ms.generic("oil")                                   # doctest: +SKIP
    >>> res = ms.Viscometer(enc).run()                            # doctest: +SKIP
    >>> res.nu_fit, res.error, res.verdict                        # doctest: +SKIP
    """

    def __init__(self, encoded: EncodedFluid, gap: float | None = None, wall_speed: float | None = None, *,
                 preset: str = "quick", seed: int = 1, np: int = 1, tolerance: float | None = None,
                 duration: float | None = None, dt: float | None = None, max_wall_time: float | None = None,
                 workdir: str | os.PathLike | None = None, progress: bool = False, adaptive: bool = True,
                 accept: float = ACCEPT, **options):
        if not isinstance(encoded, EncodedFluid):
            raise ParameterError("Viscometer needs an EncodedFluid: use multiscale.generic(fluid, framework=...)")
        checks.whole_number("np (MPI ranks)", np, 1)   # an int, not "2" or True (typed error)
        checks.seed(seed)
        self.np = int(convert("np", Spec("MPI ranks", kind=int, low=1, low_inclusive=True, high=4096), np))
        seed = int(convert("seed", Spec("-", kind=int, low=1, low_inclusive=True, high=900_000_000), seed))
        if tolerance is not None and not (isinstance(tolerance, (int, float)) and 0 < tolerance < 1):
            raise ParameterError(f"tolerance must be in (0, 1), got {tolerance!r}")
        common = {k: v for k, v in (("gap", gap), ("wall_speed", wall_speed), ("duration", duration), ("dt", dt),
                                    ("max_wall_time", max_wall_time), ("accept", accept)) if v is not None}
        common = {k: convert(k, _COMMON[k], v) for k, v in common.items()}
        self.encoded = encoded
        self.framework = registry.get(encoded.framework)
        if not isinstance(preset, str) or preset not in self.framework.presets:
            raise UnknownNameError(f"unknown {self.framework.name} preset {str(preset)[:40]!r}; use one of: "
                                 f"{', '.join(self.framework.presets)}")
        self.tolerance = tolerance
        self.accept = float(common.pop("accept", ACCEPT))
        # in-process runs are checked between chunks, MPI runs while their log is polled (issue 12)
        self.adaptive = adaptive
        self._early_stop = None   # the early-stop decision, when the transient rule ended the run
        self.progress = bool(progress)
        self.workdir = checks.path_or_none("workdir", workdir)   # absolute: in-process runs change directory
        cell = self.framework.cell_options(**options)
        self.encoded = encoded = self.framework.encoding_for_cell(encoded, cell, preset)   # e.g. a suspension's resolution
        if cell.get("reversal"):
            self.adaptive = False  # the reverse stage must follow a full forward stage
        self.setup: Setup = self.framework.viscometer_setup(
            encoded, gap=common.get("gap"), wall_speed=common.get("wall_speed"), preset=preset, seed=seed,
            duration=common.get("duration"), dt=common.get("dt"), np=self.np,
            max_wall_time=common.get("max_wall_time"), **cell)
        if self.tolerance is None:  # the framework knows how noisy its fluid is (DPD: thermal noise)
            self.tolerance = float(self.setup.tolerance)
        for replica_seed in self.setup.seeds:   # deck lint before anything runs: bad seeds, unsafe text
            self.setup.scene_for(replica_seed).render()

    def __repr__(self) -> str:
        st = self.setup
        return (f"<Viscometer {self.framework.name}: d = {st.gap:.4g} {st.length_unit}, U0 = {st.wall_speed:.4g}, "
                f"{st.n_particles} particles, {len(st.seeds)} replica(s); {st.plan.summary()}>")

    # ----------------------------------------------------------------- export
    def export(self, directory: str | os.PathLike, *, force: bool = False) -> Path:
        """Write ``in.lammps`` (+ data files) runnable with plain ``lmp -in in.lammps``.

        The deck passes the deck lint; an existing ``in.lammps`` (a user's own deck) is kept unless
        *force*, and a symlink is never followed (:class:`~multiscale.outputs.OutputSet`).
        """
        from multiscale.outputs import OutputSet

        scene = self.setup.scene_for(self.setup.seeds[0])
        deck = scene.render()
        files = {**scene.files, "in.lammps": str(deck)}
        outputs = OutputSet(directory, list(files), force=force, flag="--export",
                            predicted_bytes=sum(4 * len(t) for t in files.values())).check()

        def write(d: Path) -> None:
            for name, text in files.items():
                (d / name).write_text(text)

        outputs.save(write, what="the deck")
        return outputs.directory / "in.lammps"

    # ----------------------------------------------------------------- saving (multiscale.outputs)
    _STEMS = ("viscometer", "viscometer.unstable", "viscometer.interrupted")

    def predicted_output_bytes(self) -> int:
        """Upper estimate of ``viscometer.h5`` + ``.png`` (profiles, exact profiles, deck, figure)."""
        st = self.setup
        bins = int(st.info.get("ny") or st.info.get("bins") or 200)
        frames = int(st.plan.steps // max(1, int(st.info.get("frame_every") or 1))) + 1
        return 4 * 8 * bins * min(frames, 10 ** 7) + 8 * frames + 100_000 * len(st.seeds) + 1_000_000

    def output_set(self, out, *, force: bool = True, inputs=(), status: str = "completed", plot: bool = True):
        """The :class:`~multiscale.outputs.OutputSet` a run writes into *out* (check it before the run)."""
        from multiscale.outputs import OutputSet

        stem = "viscometer" if status == "completed" else f"viscometer.{status}"
        names = [f"{stem}.h5"] + ([f"{stem}.png"] if plot else [])
        return OutputSet(out, names, inputs=inputs, force=force, predicted_bytes=self.predicted_output_bytes(),
                         also=[f"{s}.{ext}" for s in self._STEMS for ext in ("h5", "png")])

    # -------------------------------------------------------------------- run
    def run(self, out: str | os.PathLike | None = None, plot: bool = True, force: bool = True) -> ViscometerResult:
        """Run every replica, estimate ν, and (with *out*) write ``viscometer.h5`` + ``viscometer.png``.

        The outputs are checked before the run (:meth:`output_set`) and written as one set.  *force*
        (default True for Python callers; the command line's default is to keep results unless
        ``--force``) replaces an earlier set in *out*.  If saving fails after the run, the set is
        kept in a rescue directory and :class:`~multiscale.errors.SaveError` names it.
        """
        st = self.setup
        self._early_stop = None   # per run: a second run() starts with no decision of the first
        out = checks.path_or_none("out", out)
        if out is not None:
            self.output_set(out, force=force, plot=plot).check()   # before the run, not after it
        t_start, cpu_start = time.perf_counter(), time.process_time()
        base = self.workdir or Path(tempfile.mkdtemp(prefix="multiscale-visc-"))
        frames: list[dict] = []
        stress: list[tuple] = []
        temperatures: list[float] = []
        hooks: dict[str, list[float]] = {}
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
                if rundir.exists() and not (rundir / "in.lammps").exists() and any(rundir.iterdir()):
                    raise ParameterError(f"workdir {base}: {rundir.name} exists and is not an earlier run of multiscale; "
                                         "give an empty or new workdir")
                shutil.rmtree(rundir, ignore_errors=True)
                watchdog = Watchdog(st.limits)
                single = len(st.seeds) == 1 and len(st.segments or [0]) == 1  # one start-up: may stop early
                check = self._adaptive_check(rundir, watchdog) if (self.adaptive and single) else watchdog
                try:
                    res = engine.run_deck(deck, rundir, self.np, progress=self.progress, on_chunk=check, chunk=CHECK_EVERY,
                                          files=scene.files, desc=f"{st.name} {k + 1}/{len(st.seeds)}")
                    steps_done += res.steps
                except _StopRun as stop:  # steps of every stage (the step number restarts at the shear)
                    steps_done += int(getattr(stop, "steps_done", stop.args[0] if stop.args else 0))
                    res = getattr(stop, "partial_run", None)   # the thermo until the stop
                if res is not None:
                    if st.temperature_column:
                        temperatures += [float(np.mean(b[st.temperature_column])) for b in res.thermo[1:]
                                         if st.temperature_column in (b.dtype.names or ())]
                    for hook in st.post_run:
                        for key, value in (hook.hook(res) or {}).items():
                            hooks.setdefault(key, []).append(float(value))
                frames.extend(read_segments(rundir, st))
                stress.extend(read_stress(rundir, st))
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
                    frames.extend(read_segments(part, st))
            result = self._result(frames, decks, steps_done, time.perf_counter() - t_start, status)
            if isinstance(error, InstabilityError):  # the diagnostic travels with the partial data
                result.notes.append(f"stopped: {str(error).splitlines()[0]}; the profiles are partial")
                result.extra["instability"] = {"criterion": error.criterion, "step": error.step,
                                               "particles": list(error.particles), "message": str(error)}
            elif status == "interrupted":
                result.notes.append(f"interrupted after {steps_done} steps; the profiles are partial")
            if temperatures:
                result.extra["temperature"] = float(np.mean(temperatures))
                target = st.temperature_target
                dev = abs(result.extra["temperature"] / target - 1) if target else 0.0
                # sampling noise of a kinetic temperature of N particles (2D: 1/sqrt(N) per sample), thermo blocks
                noise = 1.0 / math.sqrt(max(1, st.n_particles) * max(1, len(temperatures)))
                result.extra["temperature_noise"] = noise
                if target and dev > st.temperature_tolerance and dev > 3 * noise:
                    result.notes.append(f"measured temperature {result.extra['temperature']:.4f} is "
                                        f"{100 * (result.extra['temperature'] / target - 1):+.1f} % off kT = {target:g} "
                                        f"(this cell accepts {st.temperature_tolerance:.1%}): the time step is too large "
                                        "for the thermostat (halve --dt)")
            if stress and math.isfinite(result.nu_fit):
                result.extra.update(nu_from_stress(stress, st, result.nu_fit))
            for key, values in hooks.items():
                result.extra[key] = float(np.mean(values))
            self._judge(result)
        finally:
            if self.workdir is None:
                shutil.rmtree(base, ignore_errors=True)
        if status == "completed" and self.np == 1:
            from multiscale import throughput

            throughput.record(st.plan.cost_key or self.framework.name, float(steps_done) * st.n_particles, time.process_time() - cpu_start)
        if out is not None:
            self._save(result, out, plot=plot, force=force, status=status)
        if error is not None:
            error.partial_output = result.output   # named by the CLI (exit 3 or 130)
            error.partial_result = result
            raise error
        return result

    def _save(self, result: ViscometerResult, out, *, plot: bool, force: bool, status: str) -> None:
        """Write the result set atomically; on failure keep it in a rescue directory (SaveError names it)."""
        from multiscale.errors import OutputError, SaveError
        from multiscale.plotting import save_figure

        outputs = self.output_set(out, force=force, status=status, plot=plot and len(result.t) > 2)
        h5, png = (outputs.names + [None])[:2]
        d = outputs.directory
        result.output, result.plot_path = str(d / h5), (str(d / png) if png else None)

        def write(place: Path) -> None:
            if png:
                save_figure(result.plot()[0], place / png)
            result.save(place / h5)

        try:
            try:
                outputs.check()     # again: the disk may have filled or gone read-only during the run
            except OutputError as refused:
                raise SaveError(str(refused), kept=outputs.rescue(write), result=result) from None
            outputs.save(write, result=result)
        except SaveError as exc:
            if exc.kept:
                result.output = str(Path(exc.kept) / h5)
                result.plot_path = str(Path(exc.kept) / png) if png else None
            else:
                result.output = result.plot_path = None
            if status == "completed":
                raise
            result.notes.append(str(exc))

    # ------------------------------------------------------------- internals
    def _adaptive_check(self, rundir: Path, watchdog: Watchdog):
        st = self.setup
        state = {"next": 0}

        transient = bool(st.info.get("early_stop"))   # --- early stop (multiscale.early_stop), issue 12
        history: list = []

        def check(lmp, step):
            watchdog(lmp, step)
            if step <= st.step0:   # MPI runs (lmp None) too: the profiles file is read either way
                return
            # look at the profiles every ~5 % of the planned stage; under the transient rule every
            # CHECK_FOURIER of the expected t* once the stop is near, so the run ends within ~0.01 t*
            # of the rule being met (checking every 2 % of the stage overshot it by up to 0.03 t*)
            if step < state["next"]:
                return
            state["next"] = step + _check_interval(st, step, transient)
            try:
                fr = read_segments(rundir, st)[0]
            except Exception:
                return
            if len(fr["t"]) < 20:
                return
            # start from the last check's nu (or the expected one): the 31-point grid search is
            # most of a check's cost, and the checks run beside the MPI ranks on the same cores
            start = state.get("nu", st.nu_expected)
            start = start if math.isfinite(start) and start > 0 else None
            try:
                fit = couette.fit_profiles(fr["t"], fr["y_star"] * st.gap, fr["u"], st.gap, st.wall_speed,
                                           lag=True, solution=st.solution, nu0=start)
            except Exception:
                return
            if math.isfinite(fit.nu) and fit.nu > 0:
                state["nu"] = fit.nu
            fo_end = fit.nu * (fr["t"][-1] - fit.lag_time) / st.gap ** 2
            n_rest = int(st.info.get("n_equilibrate", 0))   # MPI runs: steps counted from the stop point
            if transient:
                from multiscale import early_stop

                shear_steps = int(round((fr["t"][-1] + st.time_offset) / st.plan.dt))
                history.append(early_stop.Estimate(fo_end, fit.nu, fit.nu_stderr, shear_steps))
                decision = early_stop.decide(history, self.tolerance)
                if decision.stop:
                    self._early_stop = decision
                    raise _StopRun(n_rest + shear_steps)
                state["next"] = step + _steps_to_next_check(st, fit.nu, fo_end)
                return
            t_half = st.solution.half_time_constant() * st.gap ** 2 / fit.nu
            if fo_end >= st.steady_fourier and fr["t"][-1] > _HALF_FACTOR * t_half and fit.nu_stderr < self.tolerance * fit.nu:
                raise _StopRun(n_rest + step)

        return check

    def _result(self, frames, decks, steps, wall, status) -> ViscometerResult:
        st, enc, fw = self.setup, self.encoded, self.framework
        est = estimate(frames, st, tolerance=self.tolerance, status=status)
        if getattr(self, "_early_stop", None) is not None:   # --- the transient rule ended the run (issue 12): no steady part needed
            est.notes = [n for n in est.notes if not n.startswith("not converged")] + [f"early stop: {self._early_stop.reason}"]
            est.converged = bool(status == "completed" and est.nu_fit_stderr < self.tolerance * est.nu_fit)
        nan = float("nan")
        nu_ref = est.nu_fit if math.isfinite(est.nu_fit) else st.nu_expected
        params = {k: v for k, v in enc.params.items() if v is not None}
        units = {"nu": st.viscosity_unit, "time": st.time_unit, "length": st.length_unit,
                 "speed": fw.units.speed, "density": fw.units.density, "dt": st.time_unit, "wall_time": "s",
                 **fw.units.as_dict()}
        return ViscometerResult(
            framework=enc.framework, fluid=enc.fluid.as_dict() if enc.fluid else None, params=params,
            nu_target=enc.nu_target, nu_half=est.nu_half, t_half=est.t_half, nu_fit=est.nu_fit,
            nu_fit_stderr=est.nu_fit_stderr, lag_time=est.lag_time, profile_rms=est.profile_rms,
            slip_top=est.slip_top, slip_bottom=est.slip_bottom,
            reynolds=st.wall_speed * st.gap / nu_ref if nu_ref and math.isfinite(nu_ref) else nan,
            mach=st.mach, n_particles=st.n_particles, n_steps=int(steps), dt=st.plan.dt,
            wall_time=wall, converged=est.converged, t=est.t, y_star=est.y_star, u_star=est.u / st.wall_speed,
            density=est.rho, gap=st.gap, wall_speed=st.wall_speed, plan=st.plan.as_dict(), deck=decks[0] if decks else "",
            solution_name=st.solution.name, replicas=len([f for f in frames if len(f["t"])]), nu_replicas=est.nu_replicas,
            status=status, notes=list(st.plan.notes) + est.notes + [f"encoding: {w}" for w in enc.warnings],
            mapping=dict(enc.mapping), units=units,
            nu_si=fw.nu_si(enc, est.nu_fit) if math.isfinite(est.nu_fit) else None,
            extra={"seeds": list(st.seeds[:max(1, len(frames))]), "time_unit": st.time_unit,
                   "nu_half_stderr": est.nu_half_stderr,
                   "length_unit": st.length_unit, "preset": st.info.get("preset"), "cell": dict(st.info)})

    def _judge(self, result: ViscometerResult) -> None:
        """The primary estimator; error against the target, an uncertainty with its systematic part, a verdict."""
        result.extra["primary_estimator"] = self.setup.primary
        if result.primary != self.setup.primary:
            result.notes.append(f"the cell's primary estimator {self.setup.primary} has no value: nu_fit answers instead")
        nu, err_stat = result.nu, result.nu_err
        if result.primary == "nu_stress" and result.status == "completed":
            # the stress route answers: converged when its own error bar is within the tolerance
            result.converged = bool(math.isfinite(err_stat) and err_stat < self.tolerance * nu)
            result.notes = [("the start-up fit (a cross-check here) is " + n) if n.startswith("not converged")
                            else n for n in result.notes]
        if not math.isfinite(nu):
            return
        result.nu_si = self.framework.nu_si(self.encoded, nu)   # the answer in m^2/s: the primary estimator's
        other = result.extra.get("nu_stress") if result.primary == "nu_fit" else result.nu_fit
        parts = {f"statistical ({result.primary})": abs(err_stat) / nu if math.isfinite(err_stat) else 0.0}
        if other and math.isfinite(other):
            # two independent routes: half their difference is a floor on what either knows
            parts["estimator (fit vs stress route)"] = 0.5 * abs(nu - other) / nu
        for name, rel in self.framework.systematic_uncertainty(self.encoded, self.setup).items():
            parts[name] = float(rel)
        total = math.sqrt(sum(v * v for v in parts.values()))
        result.extra["nu_uncertainty"] = total * nu
        result.extra["nu_uncertainty_parts"] = parts
        err = result.error
        if err is None:
            return
        result.extra["accept"] = self.accept
        if not self.setup.judged:
            result.extra["verdict"] = ("none: the fluid's target is not this cell's answer (a suspension's viscosity "
                                       "is its fluid's x relative_viscosity)")
            return
        within = abs(err) <= self.accept
        consistent = abs(err) <= 2 * total
        result.extra["verdict"] = ("pass" if within else "fail") + (
            "" if consistent else " (the target is outside 2 sigma of the measurement)")
