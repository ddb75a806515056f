"""Running one state point: its viscometer, its point file (atomic), its failure record."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

from multiscale.errors import InputError, InstabilityError, LammpsError, ParameterError
from multiscale.sweep.points import _GEOMETRY, _RUN, STATUSES, Point

__all__ = ["run_point", "read_point", "point_path", "record_crash"]


def _viscometer(point: Point, *, max_wall_time: float | None, workdir: Path | None):
    """Build the Viscometer of *point* (encoding + planning; no LAMMPS yet)."""
    from multiscale.fluid import Fluid
    from multiscale.generic import generic
    from multiscale.viscometer import Viscometer
    from multiscale import registry

    fw = registry.get(point.framework)
    x = dict(point.inputs)
    geom = {k: x.pop(k) for k in _GEOMETRY if k in x}
    runkw = dict(point.run)
    runkw.update({k: x.pop(k) for k in _RUN if k in x})   # a varied run option wins over the global one
    runkw.update({k: x.pop(k) for k in list(x) if k in fw.CELL_OPTIONS})   # cell options (solid_fraction, ...)
    resolution = x.pop("resolution", None)
    if point.route == "fluid":
        nu = x.pop("viscosity")
        fluid = Fluid(name="sweep", density=x.pop("density", 1000.0), kinematic_viscosity=nu)
        if resolution is None and "spacing" in x:
            ratio = geom.get("gap", 1e-3) / x.pop("spacing")
            resolution = int(round(ratio))
            if abs(resolution - ratio) > 1e-6 * ratio:
                raise ParameterError(f"gap / h = {ratio:.6g} is not a whole number of spacings")
        opts = {k: v for k, v in x.items() if k in fw.OPTIONS}
        extra = sorted(set(x) - set(opts))
        if extra:
            raise ParameterError(f"{', '.join(extra)} cannot be set when the viscosity is given (the encoding "
                                 "chooses them); drop viscosity to sweep encoded parameters")
        enc = generic(fluid, framework=point.framework, preset=point.preset,
                      **({"resolution": resolution} if resolution else {}), **geom, **opts)
    else:
        if resolution is not None:
            x["spacing"] = float(f"{geom.get('gap', 1e-3) / resolution:.12g}")
        params = {k: v for k, v in x.items() if k in fw.PARAMS}
        # the framework's options that are not geometry (sph: dimension) shape the cell of encoded parameters too
        opts = {k: v for k, v in x.items() if k in fw.OPTIONS and k not in params}
        extra = sorted(set(x) - set(params) - set(opts))
        if extra:
            raise ParameterError(f"{', '.join(extra)} are not {point.framework} parameters")
        enc = generic(None, framework=point.framework, params=params, **geom, **opts)
    seed = int(runkw.pop("seed", 1))
    return Viscometer(enc, gap=geom.get("gap"), wall_speed=geom.get("wall_speed"), preset=point.preset, seed=seed,
                      max_wall_time=max_wall_time, workdir=workdir, progress=False, **runkw)


_WATCH: dict = {}


def _watch_parent(pid: int | None) -> None:
    """In a worker: exit if the sweep's client process *pid* disappears (SIGKILL of the CLI)."""
    if not pid or _WATCH.get("pid") == pid or pid == os.getpid():
        return
    import threading

    _WATCH["pid"] = pid

    def loop():
        while True:
            time.sleep(1.0)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:
                pass

    threading.Thread(target=loop, name="multiscale-sweep-parent-watch", daemon=True).start()


def _effective(point: Point, visc=None) -> dict:
    """The values that ran (from the encoding and the cell), falling back on the inputs."""
    eff = dict(point.inputs)
    if visc is not None:
        enc, st = visc.encoded, visc.setup
        eff.update({k: v for k, v in enc.params.items() if isinstance(v, (int, float)) and v is not None})
        eff.update({"gap": st.gap, "wall_speed": st.wall_speed})
        if "spacing" in enc.params and enc.params["spacing"]:
            eff["resolution"] = int(round(st.gap / enc.params["spacing"]))
        if enc.nu_target is not None:
            eff["viscosity"] = enc.nu_target
    return eff


def point_path(out: str | os.PathLike, point: Point | str) -> Path:
    key = point if isinstance(point, str) else point.key
    return Path(out) / "points" / f"{key}.h5"


def run_point(point_dict: dict, out: str, max_wall_time: float | None = None, watch_pid: int | None = None) -> dict:
    """Run one state point and write ``OUT/points/<hash>.h5`` (atomically). Never raises for a failed point.

    Parameters
    ----------
    point_dict : dict
        :meth:`Point.as_dict` (plain data, so it pickles to any Dask worker).
    out : str
        Sweep output directory.
    max_wall_time : float, optional
        Refuse points predicted to take longer (s).
    watch_pid : int, optional
        The client's process id: the worker exits if it disappears.

    Returns
    -------
    dict
        ``hash``, ``status``, ``reason``, ``nu_fit``, ``wall_time``, ``path``.
    """
    _watch_parent(watch_pid)
    from multiscale.results import provenance, save_h5

    point = Point.from_dict(point_dict)
    out = Path(out)
    work = out / "work" / point.key
    shutil.rmtree(work, ignore_errors=True)
    t0 = time.perf_counter()
    status, reason, res, visc, partial = "done", "", None, None, {}
    try:
        try:
            visc = _viscometer(point, max_wall_time=max_wall_time, workdir=work)
        except InputError as exc:   # the plan is refused before any LAMMPS step (BudgetError included)
            status, reason = "refused", f"{type(exc).__name__}: {exc}"
        else:
            res = visc.run(out=work / "result", plot=False)
    except InputError as exc:       # raised while running or estimating: a failure, not a refusal
        status, reason = "failed", f"{type(exc).__name__} during the run: {exc}"
    except InstabilityError as exc:
        status, reason = "unstable", f"InstabilityError ({exc.criterion or 'watchdog'}, step {exc.step}): {exc}"
        if exc.partial_output and Path(exc.partial_output).exists():
            from multiscale.results import load_h5

            partial = load_h5(exc.partial_output)
    except LammpsError as exc:
        status, reason = "failed", f"LammpsError: {exc}"
    except Exception as exc:  # a point must never stop the sweep
        status, reason = "failed", f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    elapsed = time.perf_counter() - t0
    reason = " ".join(reason.split())
    data = {"point": {"hash": point.key, "framework": point.framework, "route": point.route, "preset": point.preset,
                      "status": status, "reason": reason, "inputs": point.inputs, "run": point.run,
                      "tags": point.tags, "model": point.model, "canonical": point.canonical_json(),
                      "elapsed": elapsed},
            "effective": _effective(point, visc)}
    if res is not None:
        d = res.as_dict()
        data["result"] = {k: v for k, v in d.items()
                          if k not in ("params", "fluid", "output", "plot") and not isinstance(v, dict)}
        data["params"] = res.params
        data["profiles"] = {"t": res.t, "y_star": res.y_star, "u_star": res.u_star, "density": res.density}
        data["plan"] = res.plan
        data["deck"] = {"text": res.deck}
    elif partial:
        data["result"] = {k: v for k, v in partial.get("result", {}).items() if not isinstance(v, dict)}
        data["profiles"] = {k: v for k, v in partial.get("profiles", {}).items() if k != "u_star_exact"}
    if visc is not None:
        enc = visc.encoded
        data.setdefault("result", {})
        data["result"].update({"nu_predicted": enc.nu_predicted, "eq8_ratio": enc.numerics.get("eq8_ratio"),
                               "predicted_wall_time": visc.setup.plan.predicted_wall_time,
                               "limiting": visc.setup.plan.limiting})
        data["encoding"] = {"relation": enc.relation, "warnings": list(enc.warnings)}
    path = point_path(out, point)
    save_h5(path, data, provenance=provenance(framework=point.framework, hash=point.key, seeds=[point.inputs.get("seed", 1)],
                                              wall_time=elapsed))
    shutil.rmtree(work, ignore_errors=True)
    return {"hash": point.key, "status": status, "reason": reason, "wall_time": elapsed, "path": str(path),
            "nu_fit": (res.nu_fit if res is not None else float("nan"))}


def read_point(path: str | os.PathLike) -> dict | None:
    """The summary of a point file, or None if it is missing, unreadable or incomplete."""
    import h5py

    path = Path(path)
    if not path.is_file():
        return None
    try:
        with h5py.File(path, "r") as f:
            p = dict(f["point"].attrs)
            if p.get("hash") != path.stem or p.get("status") not in STATUSES:
                return None
            out = {"point": p, "effective": dict(f["effective"].attrs) if "effective" in f else {},
                   "result": dict(f["result"].attrs) if "result" in f else {},
                   "encoding": dict(f["encoding"].attrs) if "encoding" in f else {},
                   "provenance": dict(f["provenance"].attrs) if "provenance" in f else {}}
    except (OSError, KeyError):
        return None
    return out



def record_crash(point: Point, out, exc) -> dict:
    from multiscale.results import provenance, save_h5

    reason = f"worker crashed ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
    data = {"point": {"hash": point.key, "framework": point.framework, "route": point.route, "preset": point.preset,
                      "status": "failed", "reason": reason, "inputs": point.inputs, "run": point.run,
                      "tags": point.tags, "model": point.model, "canonical": point.canonical_json(), "elapsed": 0.0},
            "effective": dict(point.inputs)}
    path = point_path(out, point)
    save_h5(path, data, provenance=provenance(framework=point.framework, hash=point.key))
    return {"hash": point.key, "status": "failed", "reason": reason, "wall_time": 0.0, "path": str(path),
            "nu_fit": float("nan")}


