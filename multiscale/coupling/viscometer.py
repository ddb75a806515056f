"""The layered viscometer: the viscometer protocol on a two-region cell, held against the exact two-layer flow.

:class:`LayeredViscometer` runs the :class:`~multiscale.viscometer.Setup`
of :func:`multiscale.coupling.layered.build_setup` through the ordinary
viscometer protocol (:class:`~multiscale.viscometer.Viscometer`: deck,
watchdog, profiles, ``nu_fit`` / ``nu_half`` against the exact solution --
here the two-layer series, with its time scaled by one factor, so for one
fluid in both layers ``nu_fit`` is the one viscosity of the whole
profile), then adds what only a layered cell has
(:mod:`multiscale.coupling.estimate`): interface velocity and slip, the
slope ratio, wall slips from each layer's own line, per-layer temperatures
and the heat flow from the thermal into the athermal region.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from multiscale.coupling.estimate import (interface_fit, interface_mixing_profile, layer_temperature,
                                         layer_viscosities, packing, transient_rms, wall_stress)
from multiscale.coupling.readers import read_vector, read_windows, replica_mean
from multiscale.coupling.region import suggested_room
from multiscale.coupling.result import LAYERED_KEYS, LayeredResult
from multiscale.encoded import EncodedFluid
from multiscale.errors import InstabilityError, ParameterError
from multiscale.frameworks.dpd_theory import KB
from multiscale.frameworks.base import SI
from multiscale.two_layer import TwoLayerCouette
from multiscale.viscometer import ACCEPT, Viscometer, ViscometerResult

__all__ = ["LayeredViscometer", "LayeredResult", "LAYERED_KEYS"]


STEADY_WINDOWS = 10   # force windows past the exact steady time a wall-stress estimate needs (per start-up)
#: a layer's bulk packing during the start-up this far from its lattice's is noted (and, with a room option, given
#: room): a DPD layer's viscosity goes as its packing to the power ~2.1 (Lees-Edwards; the dissipative part alone
#: n^2), so 1 % of packing is 2 % of viscosity; the same-fluid reference cell's DPD bulk sits at 1.036 during the
#: start-up from rest and its start-up read that layer at 1.10 x (docs/coupling.md, "Twelfth pass"; 0.03 until
#: then, judged on the second half of the shear, 1.02, so that cell got no room)
PACKING_TOLERANCE = 0.01
#: the same, noted only, for a layer with no room option (an SPH layer's particles carry their own density)
PACKING_NOTE = 0.03
#: lower-layer fraction above the interface at the end of the shear beyond which a note warns: the same-fluid
#: reference cell (Newtonian SPH layer) goes from ~0.02 to ~0.06 over its 2.5 steady times and to 0.27 over 9.6;
#: its blow-ups under long shear came with 0.11-0.21 mixed in (docs/coupling.md, "Seventh pass")
MIXING_NOTE = 0.10


class _Scene:
    """What the viscometer protocol asks of "the framework" of a composed scene (SI throughout)."""

    name = "layered"
    units = SI

    @staticmethod
    def nu_si(enc, nu):
        return nu

    @staticmethod
    def systematic_uncertainty(enc, setup):
        return {}


class LayeredViscometer(Viscometer):
    """Virtual Couette viscometer of a cell holding two methods: one fluid below, one above.

    Parameters
    ----------
    lower, upper : EncodedFluid
        Each layer's fluid, encoded by the framework that owns the region (e.g. ``generic("water", framework=registry.DEFAULT_THERMAL_FRAMEWORK)``).
    split : float
        Lower-layer thickness over the gap (rounded to the lattice rows).
    preset : str
        ``forcefields/coupling/layered.toml`` table.
    coupling : dict, optional
        Interface cross terms (``cross_a``, ``cross_gamma``, ``hertz``), overriding the preset.
    region_options : dict, optional
        ``{"lower": {...}, "upper": {...}}`` options of each framework's ``region``.
    replicas : int, optional
        Independent start-ups (seeds ``seed``, ``seed + 1``, ...), each re-thermalised and re-sheared; the
        profiles, steady estimators, temperatures and heat flow are averaged over them and their spread is the
        error bar (default: the preset's ``replicas``).
    reversals : int, optional
        Half periods of a square wave per replica (+U0, -U0, ...), each ``duration`` long (default the preset's
        ``half_periods``, 1): every reversal starts from the steady state of the half period before, a start-up
        of twice the amplitude at the cost of one ``duration`` and no new thermalisation, so a replica holds the
        transient information of about 4 K - 3 start-ups from rest.  The steady estimators average every half
        period's steady part (sign-corrected).  It reads the cell about its sheared state, which need not be its
        rest state, and a long shear mixes the interface (docs/coupling.md, "Seventh pass").
    room_probe : bool, optional
        Before the replicas, run one start-up (seed ``seed + 7919``) to measure each layer's bulk packing during
        the start-up from rest, and give a layer whose framework offers a room option (``Region.room_option``) and
        which is packed more than ``PACKING_TOLERANCE`` (1 %) above its lattice the room that brings it back
        (:func:`~multiscale.coupling.region.suggested_room`), unless that option is set; default the preset's ``room_probe`` (on in ``reference``).
        The depletion zones depend on the neighbour under shear (docs/coupling.md, sixth pass), so the room is
        measured, not predicted.
    accept : float
        Relative error of ``nu_fit`` against the scene's SI target (the exact two-layer solution's lower-layer
        viscosity) accepted as a pass (default 0.05), as for :class:`~multiscale.viscometer.Viscometer`.
    seed, np, duration, dt, max_wall_time, workdir, progress, frames
        As for :class:`~multiscale.viscometer.Viscometer`; ``duration`` is in steady times of the exact solution.
    """

    def __init__(self, lower: EncodedFluid, upper: EncodedFluid, *, split: float = 0.5, preset: str = "quick",
                 seed: int = 1, np: int = 1, duration: float | None = None, dt: float | None = None,
                 max_wall_time: float | None = None, workdir=None, progress: bool = False, coupling: dict | None = None,
                 region_options: dict | None = None, frames: int | None = None, replicas: int | None = None,
                 room_probe: bool | None = None, reversals: int | None = None, accept: float = ACCEPT):
        from multiscale.coupling.layered import preset as layered_preset
        from multiscale.frameworks.base import Spec, convert
        from multiscale.viscometer.runner import _COMMON

        for name, enc in (("lower", lower), ("upper", upper)):
            if not isinstance(enc, EncodedFluid):
                raise ParameterError(f"{name} must be an EncodedFluid: use multiscale.generic(fluid, framework=...)")
        if np < 1:
            raise ParameterError(f"--np must be >= 1, got {np}")
        # the single-method cells' converters (one validation layer; a budget of math.inf is none), with the
        # scene's units: its duration counts steady times of the exact two-layer flow, its time step is SI
        specs = {**_COMMON, "duration": Spec("steady times"), "dt": Spec("s")}
        duration, dt, max_wall_time = (None if v is None else convert(k, specs[k], v)
                                       for k, v in (("duration", duration), ("dt", dt), ("max_wall_time", max_wall_time)))
        self.encoded, self.lower, self.upper = lower, lower, upper   # the protocol reads .encoded (the lower layer)
        self.framework = _Scene()
        self.accept = float(convert("accept", _COMMON["accept"], ACCEPT if accept is None else accept))
        self.np = int(np)
        self.adaptive = False          # the interface estimators need the steady part: run the planned stage
        self.progress = progress
        self.workdir = Path(workdir) if workdir else None
        self._reversal, self._temperatures, self._stress = [], [], []
        # the cell as asked (the room probe rebuilds it with other region options, and runs a copy of it)
        self._cell = dict(split=split, preset=preset, seed=seed, duration=duration, dt=dt,
                          max_wall_time=max_wall_time, frames=frames, coupling=coupling, replicas=replicas,
                          reversals=reversals)
        self.region_options = {k: dict(v) for k, v in (region_options or {}).items()}
        self.setup = self._build_setup()
        if room_probe is None:
            room_probe = layered_preset(preset).get("room_probe", False)
        if not isinstance(room_probe, bool):
            raise ParameterError(f"room_probe must be true or false, got {room_probe!r}")
        self.room_probe = room_probe
        self.room_probed: dict = {}
        self.tolerance = float(self.setup.info.get("tolerance", 0.05))

    def run(self, out: str | os.PathLike | None = None, plot: bool = True, force: bool = True) -> LayeredResult:
        """Run the cell, estimate, and (with *out*) write ``viscometer.h5`` + ``viscometer.png`` as one output set."""
        from multiscale import checks

        out = checks.path_or_none("out", out)
        if out is not None:
            self.output_set(out, force=force, plot=plot).check()   # before the run, not after it
        keep = self.workdir
        base = keep or Path(tempfile.mkdtemp(prefix="multiscale-layered-"))
        self.workdir = base
        error = None
        try:
            if self.room_probe and not self.room_probed:
                self._probe_room(base / "room_probe")
            try:
                res = super().run(out=None, plot=False)
            except (InstabilityError, KeyboardInterrupt) as exc:
                # a replica stopped: the ones before it are whole; estimate and save them, then re-raise
                res, error = getattr(exc, "partial_result", None), exc
            rundirs = [base / f"replica_{k}" for k in range(len(self.setup.seeds)) if (base / f"replica_{k}").exists()]
            if error is not None:
                rundirs = rundirs[:-1]                     # the replica that was running when it stopped
                if res is None or not rundirs:
                    raise error
            result = self._layered(res, rundirs)
        finally:
            self.workdir = keep
            if keep is None:
                shutil.rmtree(base, ignore_errors=True)
        if error is not None:
            result.notes.append(f"{len(rundirs)} of {len(self.setup.seeds)} replicas completed before the run stopped; "
                                "the steady estimators are theirs")
        if out is not None:
            self._save(result, out, plot=plot, force=force, status=result.status)
        if error is not None:
            error.partial_output, error.partial_result = result.output, result
            raise error
        return result

    def export(self, directory, *, force: bool = False) -> Path:
        """Write the deck that :meth:`run` would run: with ``room_probe`` the probe runs first (one start-up)."""
        if self.room_probe and not self.room_probed:
            scratch = Path(tempfile.mkdtemp(prefix="multiscale-room-probe-"))
            try:
                self._probe_room(scratch)
            finally:
                shutil.rmtree(scratch, ignore_errors=True)
        return super().export(directory, force=force)

    def _build_setup(self):
        from multiscale.coupling.layered import build_setup

        cell = {k: v for k, v in self._cell.items() if k != "preset"}
        return build_setup(self.lower, self.upper, preset_name=self._cell["preset"], np=self.np,
                           region_options=self.region_options, **cell)

    def _probe_room(self, workdir: Path) -> None:
        """One start-up measures each layer's packing; a squeezed layer with a room option gets its room."""
        regions = self.setup.info["regions"]
        open_rooms = [k for k, r in regions.items()
                      if r.get("room_option") and r["room_option"] not in self.region_options.get(k, {})]
        if not open_rooms:
            return
        probe = LayeredViscometer(self.lower, self.upper, **{**self._cell, "replicas": 1, "reversals": 1,
                                                             "seed": int(self._cell["seed"]) + 7919},
                                  np=self.np, region_options=self.region_options, room_probe=False, workdir=workdir,
                                  progress=self.progress)
        L = probe.run(plot=False).layered
        changed = {}
        for k in open_rooms:
            room = L.get(f"room_{k}_suggested")
            self.room_probed[k] = {"packing": L.get(f"packing_{k}_start_up"), "room": int(room or 0)}
            if room:
                changed[k] = {**self.region_options.get(k, {}), regions[k]["room_option"]: int(room)}
        if changed:
            self.region_options.update(changed)
            self.setup = self._build_setup()

    # ------------------------------------------------------------ estimates
    def _window_profiles(self, rundir: Path, n_frames: int, rows: np.ndarray, h: float) -> list[np.ndarray] | None:
        """The every-step-averaged profile of each half period (frames x bins, in the order of *rows*, sign-corrected
        so that every half period shears forward), or None."""
        from multiscale.lammps_files import read_ave_chunk

        win = rundir / "profile_window.dat"
        if not win.exists():
            return None
        segments = self.setup.segments or [(0, 1.0)]
        raw = read_ave_chunk(win)
        if len(raw["steps"]) < n_frames * len(segments):
            return None
        cols = raw["columns"]
        rows_w = np.rint(raw["data"][0, :, cols.index("Coord1")] / h).astype(int)
        order = [int(np.flatnonzero(rows_w == r)[0]) for r in rows]
        u = raw["data"][:, :, cols.index("vx")][:, order]
        return [sign * u[k * n_frames:(k + 1) * n_frames] for k, (_, sign) in enumerate(segments)]

    def _wall_forces(self, rundir: Path) -> list[np.ndarray]:
        """(step since the half period's start, F_bottom, F_top) of each half period, sign-corrected."""
        f = read_windows(rundir / "wall_force.dat")
        if f.ndim != 2 or f.shape[1] < 3:
            return [f]
        segments = self.setup.segments or [(0, 1.0)]
        out = []
        for k, (start, sign) in enumerate(segments):
            end = segments[k + 1][0] if k + 1 < len(segments) else np.inf
            part = f[(f[:, 0] > start) & (f[:, 0] <= end)].copy()
            part[:, 0] -= start
            part[:, 1:3] *= sign
            out.append(part)
        return out

    @staticmethod
    def _composition(rundir: Path, h: float, length: float):
        """Lower-region particles per bin, frame by frame over the shear (frames x bins), or None."""
        from multiscale.lammps_files import read_ave_chunk

        comp = rundir / "composition.dat"
        if not comp.exists():
            return None
        raw = read_ave_chunk(comp)
        if not len(raw["steps"]):
            return None
        return raw["data"][:, :, raw["columns"].index("density/number")] * h * length   # 2D density x bin area

    def _fit_by_protocol(self, out: dict, notes: list, res: ViscometerResult, segs: list, n: int) -> None:
        """With reversals: the start-up fit of the half periods from rest and of the reversals apart.

        The two read the cell from different states (at rest, sheared); in the same-fluid reference cell they
        differ by 2.4 sigma (0.905 and 1.007 x target; docs/coupling.md, "Seventh pass").
        """
        from multiscale import couette

        st = self.setup

        def fit(u):
            return couette.fit_profiles(res.t[:n], res.y_star * st.gap, u, st.gap, st.wall_speed, lag=True,
                                        solution=st.solution)

        for key, pick in (("from_rest", lambda k: k == 0), ("reversals", lambda k: k > 0)):
            sel = [fr for k, fr in segs if pick(k)]
            if not sel:
                continue
            try:
                f = fit(np.mean([fr["u"][:n] for fr in sel], axis=0))
            except ParameterError as exc:
                notes.append(f"start-up fit of the {key.replace('_', ' ')} half periods: {exc}")
                continue
            # each start-up's own fit, from its own profiles (not paired with the base's per-replica list by order)
            per = []
            for fr in sel:
                try:
                    one = fit(fr["u"][:n]).nu
                except ParameterError:
                    continue
                if math.isfinite(one):
                    per.append(one)
            err = float(np.std(per, ddof=1) / math.sqrt(len(per))) if len(per) > 1 else float("nan")
            # the start-ups' spread when there are several (the honest error), never below the fit's own
            out[f"nu_fit_{key}"] = f.nu
            out[f"nu_fit_{key}_stderr"] = max(err, f.nu_stderr) if math.isfinite(err) else f.nu_stderr
            out[f"nu_fit_{key}_start_ups"] = len(sel)
            out["units"][f"nu_fit_{key}"] = "m^2/s (the lower layer's, as nu_fit)"
        a, b = out.get("nu_fit_from_rest"), out.get("nu_fit_reversals")
        ea, eb = out.get("nu_fit_from_rest_stderr"), out.get("nu_fit_reversals_stderr")
        if a and b and ea and eb and math.isfinite(ea) and math.isfinite(eb) and abs(a - b) > 2 * math.hypot(ea, eb):
            notes.append(f"the start-ups from rest fit nu = {a / res.nu_target:.3g} x target, the reversals "
                         f"{b / res.nu_target:.3g} x: the cell answers differently from rest and about its sheared "
                         "state (nu_fit mixes both)")

    def _steady_stress(self, out: dict, notes: list, model: TwoLayerCouette, rundirs: list[Path]) -> None:
        """Steady wall stress against the exact two-layer stress, and each layer's viscosity by stress / slope."""
        st = self.setup
        forces = [f for r in rundirs for f in self._wall_forces(r)]
        first = model.steady_time / st.plan.dt
        n_steady = min((int(np.sum(f[:, 0] > first)) for f in forces if f.ndim == 2 and f.shape[1] >= 3), default=0)
        if n_steady < STEADY_WINDOWS:
            notes.append(f"no steady wall stress: {n_steady} force windows after the exact steady time "
                         f"{model.steady_time:.3g} s (need {STEADY_WINDOWS}; --preset reference or a longer --duration)")
            return
        ws = wall_stress(forces, st.info["length"], first)
        if not ws.samples or not math.isfinite(ws.value):
            return
        ratio, err = ws.value / model.tau, ws.stderr / model.tau
        out.update(wall_stress=ws.value, wall_stress_stderr=ws.stderr, wall_stress_exact=model.tau,
                   wall_stress_bottom=ws.bottom, wall_stress_bottom_stderr=ws.bottom_stderr,
                   wall_stress_top=ws.top, wall_stress_top_stderr=ws.top_stderr,
                   wall_stress_ratio=ratio, wall_stress_ratio_stderr=err)
        out["units"].update(wall_stress="Pa", wall_stress_exact="Pa", wall_stress_ratio="fraction of the exact",
                            eta_lower_ratio="fraction of the lower fluid's target",
                            eta_upper_ratio="fraction of the upper fluid's target")
        per_layer = []
        for k in ("lower", "upper"):
            slope, exact = out.get(f"slope_{k}"), out.get(f"slope_{k}_exact")
            if slope and exact and math.isfinite(slope) and slope > 0:
                eta = ratio * exact / slope
                se = out.get(f"slope_{k}_stderr")
                rel = math.hypot(err / ratio, (se or 0.0) / slope) if ratio and math.isfinite(err) else float("nan")
                out[f"eta_{k}_ratio"], out[f"eta_{k}_ratio_stderr"] = eta, abs(eta) * rel
                per_layer.append(f"{k} {eta:.3g} +- {abs(eta) * rel:.2g}")
        if ws.samples < 2:
            notes.append("one start-up: no error bar on the steady wall stress (its thermal noise is correlated "
                         "over the whole steady part); use --replicas")
        elif abs(ratio - 1.0) > 0.05 + 3.0 * err:
            notes.append(f"steady wall stress {ratio:.3g} +- {err:.2g} x the exact two-layer stress (bottom wall "
                         f"{ws.bottom / model.tau:.3g}, top {ws.top / model.tau:.3g}): the layers' steady viscosities "
                         f"by stress / slope are " + (", ".join(per_layer) or "unknown") + " x their targets")

    def _packing(self, out: dict, notes: list, rundirs: list[Path], steady_time: float) -> None:
        """Each layer's bulk particles per bin over the lattice's: during the start-up from rest (the frames of the
        first half period before the exact steady time, what the transient estimators read) and in the second
        half of the shear (the steady estimators'); the note and the room follow the start-up's (docs/coupling.md,
        "Twelfth pass": the layers' packing drifts under shear as the interface mixes)."""
        from multiscale.lammps_files import read_ave_chunk

        info = self.setup.info
        J, N, nx = info["interface_row"], info["rows"] - 1, info["nx"]
        dt = self.setup.plan.dt
        late, early = [], []
        for r in rundirs:
            path = r / "profile.dat"
            if not path.exists():
                continue
            raw = read_ave_chunk(path)
            if len(raw["steps"]) < 2 or "Ncount" not in raw["columns"]:
                continue
            cols = raw["columns"]
            row_of = np.rint(raw["data"][0, :, cols.index("Coord1")] / info["spacing"]).astype(int)
            counts = raw["data"][:, :, cols.index("Ncount")]
            steps = np.asarray(raw["steps"], float)
            first = np.flatnonzero(np.diff(steps) < 0)          # a later half period restarts the step count
            n_first = int(first[0]) + 1 if len(first) else len(steps)
            start_up = np.flatnonzero(steps[:n_first] * dt <= steady_time)
            start_up = start_up if len(start_up) else np.arange(n_first)
            late.append((row_of, counts[len(steps) // 2:].mean(axis=0)))
            early.append(counts[start_up].mean(axis=0))
        if not late:
            return
        row_of = late[0][0]
        windows = {"": np.mean([c for _, c in late], axis=0), "_start_up": np.mean(early, axis=0)}
        # bulk: more than 3 rows from the interface plane (J - 1/2) and 2 from the layer's own wall row
        bulk = {"lower": (row_of >= 2) & (row_of <= J - 4), "upper": (row_of >= J + 3) & (row_of <= N - 2)}
        out["particles_per_bin"] = windows[""]
        for k, mask in bulk.items():
            if mask.sum() < 2:
                continue
            for tag, counts in windows.items():
                p, e = packing(counts, nx, mask)
                out[f"packing_{k}{tag}"], out[f"packing_{k}{tag}_stderr"] = p, e
            out["units"][f"packing_{k}"] = "bulk particles per bin over the lattice's nx, second half of the shear"
            out["units"][f"packing_{k}_start_up"] = ("bulk particles per bin over the lattice's nx, the start-up from "
                                                     "rest (before the exact steady time)")
            p = out[f"packing_{k}_start_up"]
            reg = info["regions"][k]
            opt = reg.get("room_option")
            if abs(p - 1.0) > (PACKING_TOLERANCE if opt else PACKING_NOTE):
                fix = ""
                if opt and p > 1.0:
                    room = suggested_room(reg["n_particles"], p, int(reg.get("options", {}).get(opt) or 0))
                    out[f"room_{k}_suggested"] = room
                    out["units"][f"room_{k}_suggested"] = f"particles left out (region option {opt})"
                    fix = f"; rerun with --{k}-options {opt}={room} to give them room"
                notes.append(f"the {k} layer's bulk is packed {p:.3g} x its lattice during the start-up (interface "
                             f"and wall depletion zones squeeze it): its calibrated viscosity is for the lattice's "
                             f"packing{fix}")

    @staticmethod
    def _layer_viscosities(out: dict, notes: list, res: ViscometerResult, y: np.ndarray, model) -> None:
        """Each layer's viscosity from the same profiles as ``nu_fit``, one free factor per layer.

        A one-nu fit of a cell whose layers differ reads neither layer, and not their mean: in the same-fluid
        reference cell the start-ups from rest fit the DPD layer at 1.10 x and the SPH layer at 0.99 x while one
        nu reads 0.935 x (423 start-ups, docs/coupling.md, "Eleventh pass"); that DPD layer was packed 1.036 x
        its lattice during the start-up, which the exact solution turns into a one-nu reading of 0.946 ("Twelfth
        pass").
        """
        try:
            lv = layer_viscosities(res.t, y, res.u_star, model)
        except ParameterError as exc:
            notes.append(f"two-viscosity fit: {exc}")
            return
        out.update(nu_fit_lower_ratio=lv.lower, nu_fit_lower_ratio_stderr=lv.lower_stderr,
                   nu_fit_upper_ratio=lv.upper, nu_fit_upper_ratio_stderr=lv.upper_stderr,
                   nu_fit_layers_lag=lv.lag_time)
        out["units"].update(nu_fit_lower_ratio="fraction of the lower layer's target (whole profile, one factor per "
                                               "layer)", nu_fit_upper_ratio="fraction of the upper layer's target",
                            nu_fit_layers_lag="s")

    def _layered(self, res: ViscometerResult, rundirs: list[Path]) -> LayeredResult:
        st = self.setup
        info = st.info
        model = TwoLayerCouette.from_metadata(info["exact"])
        d, U0, h = st.gap, st.wall_speed, info["spacing"]
        yi, J = info["y_interface"], info["interface_row"]
        y = d * (1.0 - res.y_star)
        rows = np.rint(y / h).astype(int)
        out: dict = {"units": {"heat_flow": "W per metre of depth (2D)", "heat_flow_per_length": "W/m^2",
                               "temperature_lower": "fraction of the thermal region's kT",
                               "temperature_upper": "fraction of the thermal region's kT",
                               "interface_velocity": "fraction of U0", "interface_slip": "fraction of U0",
                               "transient_rms": "U0 (the mean deviation of every start-up and reversal from its exact "
                                                "curve; a reversal's velocity deviation, not its half)"}}
        notes = list(res.notes)
        out["interface_velocity_exact"] = model.u_interface_steady / U0
        out["slope_ratio_exact"] = model.slope_ratio
        out["slope_lower_exact"] = model.tau * d / (model.eta1 * U0)
        out["slope_upper_exact"] = model.tau * d / (model.eta2 * U0)
        out["d1"], out["d2"], out["y_interface"] = model.d1, model.d2, yi
        if len(res.t) >= 5:
            u_exact = np.array([model.velocity(t, y) for t in res.t]) / U0
            out["transient_rms"] = transient_rms(res.u_star, u_exact)
            self._layer_viscosities(out, notes, res, y, model)
            steady = res.t > model.steady_time
            if steady.sum() < 3:
                steady = res.t >= res.t[int(0.8 * len(res.t))]
                notes.append(f"the run ended at {res.t[-1]:.3g} s before the exact steady time "
                             f"{model.steady_time:.3g} s: interface estimates from the last 20 % of the profiles")
            u_s = res.u_star[steady].mean(axis=0) * U0
            # the same frames averaged over every step (less thermal noise in the steady part), per replica
            per_run = [self._window_profiles(r, len(res.t), rows, h) for r in rundirs]
            windows = [w for ws in per_run if ws is not None for w in ws]
            if all(ws is not None for ws in per_run):
                u_s = np.mean([w[steady].mean(axis=0) for w in windows], axis=0)
            lower_bins = (rows >= 1) & (rows <= J - 2)
            upper_bins = (rows >= J + 1) & (rows <= info["rows"] - 2)
            try:
                f = interface_fit(y, u_s, yi, d, U0, lower_bins=lower_bins, upper_bins=upper_bins)
                out.update(interface_velocity=f.interface_velocity, interface_slip=f.interface_slip,
                           slope_ratio=f.slope_ratio, slope_ratio_stderr=f.slope_ratio_stderr,
                           slope_lower=f.lower.slope * d, slope_upper=f.upper.slope * d,
                           slope_lower_stderr=f.lower.slope_stderr * d, slope_upper_stderr=f.upper.slope_stderr * d)
                # wall slips from each layer's own line (the base estimator assumes one line across the gap)
                res.slip_bottom = f.lower.value + f.lower.slope * (0.0 - yi)
                res.slip_top = 1.0 - (f.upper.value + f.upper.slope * (d - yi))
                if len(windows) > 1:   # independent start-ups (replicas, half periods): their spread is the error bar
                    per = [interface_fit(y, w[steady].mean(axis=0), yi, d, U0, lower_bins=lower_bins,
                                         upper_bins=upper_bins) for w in windows]
                    for key, vals in (("interface_velocity", [p.interface_velocity for p in per]),
                                      ("interface_slip", [p.interface_slip for p in per]),
                                      ("slope_lower", [p.lower.slope * d for p in per]),
                                      ("slope_upper", [p.upper.slope * d for p in per])):
                        out[f"{key}_replicas"] = [float(v) for v in vals]
                        out[f"{key}_stderr"] = float(np.std(vals, ddof=1) / math.sqrt(len(vals)))
            except ParameterError as exc:
                notes.append(f"interface fit: {exc}")
            out["u_steady"] = u_s / U0
            if len(rundirs) > 1 or st.segments:   # each start-up alone against the exact curves: the noise averaged out
                from multiscale.viscometer.estimate import read_segments

                n = len(res.t)
                # deviation of the measured velocity from the exact curve, in U0: a reversal's frames are
                # (u + S) / 2 (a start-up of amplitude 2 U0 read as one of U0), so its deviation is twice theirs
                segs = [(k, fr) for r in rundirs for k, fr in enumerate(read_segments(r, st)) if len(fr["t"]) >= n]
                devs = [(fr["u"][:n] / U0 - u_exact) * (1.0 if k == 0 else 2.0) for k, fr in segs]
                out["transient_rms_replicas"] = [float(np.sqrt(np.mean(dv ** 2))) for dv in devs]
                if st.segments and devs:
                    out["transient_rms"] = float(np.sqrt(np.mean(np.mean(devs, axis=0) ** 2)))
                    out["transient_rms_start_ups"] = len(devs)
                    self._fit_by_protocol(out, notes, res, segs, n)
            self._steady_stress(out, notes, model, rundirs)
        self._packing(out, notes, rundirs, model.steady_time)
        comps = [self._composition(r, h, info["length"]) for r in rundirs]
        comps = [c for c in comps if c is not None and len(c) >= 2]
        if comps:
            n = min(len(c) for c in comps)
            series = np.mean([c[:n] for c in comps], axis=0)          # frames x bins, replica mean
            per_bin = series[n // 2:].mean(axis=0)                    # the second half of the shear
            out["lower_particles_per_bin"] = per_bin
            out.update(interface_mixing_profile(series, J))
            out["units"].update(interface_mixing="fraction of the lower layer's particles above the interface plane "
                                                 "(second half of the shear)",
                                interface_mixing_first="the same, first tenth of the shear",
                                interface_mixing_last="the same, last tenth of the shear")
            if out["interface_mixing_last"] > MIXING_NOTE:
                notes.append(f"the interface mixes under shear: {out['interface_mixing_first']:.3g} of the lower "
                             f"layer's particles were above the interface plane at the start of the shear, "
                             f"{out['interface_mixing_last']:.3g} at its end; the two-layer solution assumes a sharp "
                             "interface, and a long-sheared, mixed one blows up more often (docs/coupling.md, "
                             "'Seventh pass'): prefer more replicas to a longer shear or more --reversals")
        kT = info.get("kT")
        rc = info.get("rc")
        if kT:
            T_ref = kT / KB
            y_bins = np.arange(info["rows"]) * h   # chunk k is row k (bins in y order, unsorted)
            far = np.abs(y_bins - yi) > 3.0 * rc
            lower_rows = np.arange(info["rows"]) < J
            prof_rest = replica_mean([read_vector(r / "temperature_rest.dat") for r in rundirs], 2, info["rows"]) / T_ref
            prof_shear = replica_mean([read_vector(r / "temperature_shear.dat") for r in rundirs], 10, info["rows"]) / T_ref
            out["temperature_profile_rest"] = np.asarray(prof_rest[:info["rows"]], float)
            out["temperature_profile_shear"] = np.asarray(prof_shear[:info["rows"]], float)
            out["temperature_y"] = y_bins
            # distance to the layer's own wall row (y = -h/2 below, d + h/2 above)
            off_wall = np.where(lower_rows, y_bins - (-0.5 * h), (d + 0.5 * h) - y_bins) > rc
            for k, mask in (("lower", lower_rows), ("upper", ~lower_rows)):
                out[f"temperature_{k}_bulk"] = layer_temperature(y_bins, prof_shear[:info["rows"]],
                                                                 mask & far & off_wall)[0]
                m, e = layer_temperature(y_bins, prof_shear[:info["rows"]], mask & far)
                mr, er = layer_temperature(y_bins, prof_rest[:info["rows"]], mask & far)
                out[f"temperature_{k}"], out[f"temperature_{k}_stderr"] = m, e
                out[f"temperature_{k}_rest"] = mr
                out[f"temperature_{k}_near_interface"] = layer_temperature(y_bins, prof_shear[:info["rows"]],
                                                                           mask & ~far)[0]
            out["temperature_reference_K"] = T_ref
            out["temperature_far_from_interface_rc"] = 3.0
            heat_rest = [read_windows(r / "heat_rest.dat") for r in rundirs]
            heat_shear = [read_windows(r / "heat_shear.dat") for r in rundirs]
            q = np.concatenate([hr[len(hr) // 2:, 3] for hr in heat_rest if hr.shape[1] >= 4 and len(hr)] or [[]])
            if len(q):
                out["heat_flow"] = float(np.mean(q))
                out["heat_flow_stderr"] = float(np.std(q, ddof=1) / math.sqrt(len(q))) if len(q) > 1 else float("nan")
                out["heat_flow_per_length"] = out["heat_flow"] / info["length"]
                tau = info["regions"][info["thermal"]]["scales"]["time_unit_s"]
                n_face = info["nx"]
                out["heat_flow_per_interface_bead_kT_per_tau"] = out["heat_flow"] / (n_face * kT / tau)
            qs = np.concatenate([hs[len(hs) // 10:, 3] for hs in heat_shear if hs.shape[1] >= 4 and len(hs)] or [[]])
            if len(qs):
                out["heat_flow_shear_total"] = float(np.mean(qs))
        for k, probed in self.room_probed.items():
            out[f"room_{k}"], out[f"room_{k}_probe_packing"] = probed["room"], probed["packing"]
            out["units"][f"room_{k}"] = "particles left out of the lattice fill, set by the room probe"
            out["units"][f"room_{k}_probe_packing"] = ("bulk particles per bin over the lattice's nx, one start-up "
                                                      "from rest (before the exact steady time)")
            notes.append(f"room probe: one start-up read the {k} layer's bulk at {probed['packing']:.3g} x its lattice; "
                         + (f"{probed['room']} particles left out" if probed["room"] else "no room needed"))
        fields = {f.name: getattr(res, f.name) for f in dataclasses.fields(ViscometerResult)}
        fields.update(framework="layered",
                      fluid={"lower": self.lower.fluid.as_dict() if self.lower.fluid else None,
                             "upper": self.upper.fluid.as_dict() if self.upper.fluid else None},
                      params={"lower": {k: v for k, v in self.lower.params.items() if v is not None},
                              "upper": {k: v for k, v in self.upper.params.items() if v is not None}},
                      nu_target=model.nu1, mapping={}, notes=notes)
        fields["extra"] = {**res.extra, "lower": f"{self.lower.framework}:{self.lower.fluid.name if self.lower.fluid else 'custom'}",
                           "upper": f"{self.upper.framework}:{self.upper.fluid.name if self.upper.fluid else 'custom'}",
                           "nu_fit_meaning": "lower-layer viscosity with both layers' times scaled by one factor "
                                             "(one fluid: the viscosity of the whole profile)"}
        if math.isfinite(out.get("wall_stress_ratio", math.nan)):
            # the steady route to the same one factor: both layers' viscosities scaled by f scale the exact
            # two-layer stress by f, so nu1 x (stress / exact) is nu_fit's steady counterpart; the judge then
            # counts half their difference as the estimator part of the uncertainty
            fields["extra"].update(nu_stress=model.nu1 * out["wall_stress_ratio"],
                                   nu_stress_stderr=model.nu1 * out["wall_stress_ratio_stderr"],
                                   stress_route="steady wall stress over the exact two-layer stress, x the lower "
                                                "layer's target")
        result = LayeredResult(**fields, layered=out, two_layer=model)
        # the base judged against the lower layer's own target, which a DPD layer states in reduced units; the
        # verdict is the scene's, against the SI target of the exact two-layer solution
        self._judge(result)
        return result
