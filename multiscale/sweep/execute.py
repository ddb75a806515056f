"""Executing a sweep: serially or on Dask workers, resumable, then the table and the plot."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from multiscale.errors import InputError, ParameterError
from multiscale.sweep.plot import plot_sweep
from multiscale.sweep.points import Point
from multiscale.sweep.run import _viscometer, point_path, read_point, record_crash, run_point
from multiscale.sweep.table import build_table, write_table

__all__ = ["execute", "SweepSummary"]


@dataclass
class SweepSummary:
    """What a sweep did: counts, failures, paths, wall time (s)."""

    n_points: int
    done: int
    skipped: int
    failed: dict
    table: str
    csv: str
    plot: str | None
    wall_time: float
    ran: list

    @property
    def n_failed(self) -> int:
        return len(self.failed)

    def as_dict(self) -> dict:
        return {"n_points": self.n_points, "done": self.done, "skipped_resume": self.skipped,
                "failed": self.n_failed, "failures": self.failed, "table": self.table, "csv": self.csv,
                "plot": self.plot, "wall_time": self.wall_time, "ran": self.ran}


def _predicted(point: Point, max_wall_time) -> float:
    try:
        return float(_viscometer(point, max_wall_time=None, workdir=None).setup.plan.predicted_wall_time)
    except Exception:
        return 0.0   # refused quickly in the worker


def execute(points: Sequence[Point], out: str | os.PathLike, *, workers: int | None = None,
            scheduler: str | None = None, resume: bool = False, retry_failed: bool = False,
            max_wall_time: float | None = 600.0, plot: bool = True, meta: dict | None = None,
            log: Callable[[str], None] | None = print, force: bool = False,
            progress: bool | None = None) -> SweepSummary:
    """Run *points* (skipping finished ones with *resume*), then rebuild the table and the plot.

    Parameters
    ----------
    points : sequence of Point
    out : path
        Output directory (``points/``, ``sweep.h5``, ``sweep.csv``, ``sweep.png``).
    workers : int, optional
        Worker processes of the LocalCluster (default: CPU cores, at most the
        number of points to run); 0 runs in this process without Dask.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); its
        workers must be able to import multiscale and write to *out*.
    resume : bool
        Skip points whose file exists and is complete (done or failed).
    retry_failed : bool
        With *resume*, run failed points again.
    max_wall_time : float or None
        Refuse points predicted to take longer (s).
    force : bool
        Run every point again into an *out* that holds an earlier sweep, replacing its point files and table
        (default: refuse, :class:`~multiscale.errors.OutputError`, exit 2; *resume* continues it instead).
    progress : bool, optional
        Draw a progress bar on stderr (default: when *log* is given and stderr is a terminal).
    """
    if progress is None:
        progress = log is not None and sys.stderr.isatty()
    log = log or (lambda s: None)
    out = Path(out).resolve()   # workers and in-process runs change directory: no relative path past here
    _check_out(out, resume=resume, force=force)
    t0 = time.perf_counter()
    if points:
        tags = points[0].tags
        meta = {"framework": points[0].framework, "design": tags.get("design", "grid"),
                "varied": list(tags.get("varied") or []), "reference": dict(tags.get("reference") or {}),
                "preset": points[0].preset, **(meta or {})}
    keys = [p.key for p in points]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ParameterError(f"the sweep holds the same state point twice ({', '.join(dup)}); list each value once")
    (out / "points").mkdir(parents=True, exist_ok=True)
    todo, skipped = [], []
    for p in points:
        rec = read_point(point_path(out, p)) if resume else None
        if rec is not None and not (retry_failed and rec["point"]["status"] != "done"):
            skipped.append(p)
        else:
            todo.append(p)
    log(f"sweep: {len(points)} points, {len(skipped)} skipped (resume), {len(todo)} to run -> {out}")
    ran = []
    if todo:
        # longest first (predicted cost) so the workers finish together
        predicted = {p.key: _predicted(p, max_wall_time) for p in todo}
        order = sorted(todo, key=lambda p: -predicted[p.key])
        cores = _cores()
        if workers == 0 and not scheduler:
            n_workers = 1
        elif scheduler:
            n_workers = None
        else:
            asked = workers or cores
            n_workers = max(1, min(asked, cores, len(order)))
            if n_workers < asked:
                log(f"sweep: {asked} workers asked for {len(order)} point(s) on {cores} cores: using {n_workers} "
                    "(more would only share the same cores)")
            workers = n_workers
        total = sum(predicted.values())
        if n_workers:
            log(f"sweep: plan: {len(order)} runs, predicted {total:.0f} s of runs, about {total / n_workers:.0f} s "
                f"on {n_workers} worker(s)")
        runner = _run_serial if (workers == 0 and not scheduler) else _run_dask
        try:
            ran = runner(order, out, workers=workers, scheduler=scheduler, max_wall_time=max_wall_time, log=log,
                         progress=progress)
        except KeyboardInterrupt:
            write_table(build_table(points, out), out, {**(meta or {}), "interrupted": True})
            raise
    with contextlib.suppress(OSError):
        (out / "work").rmdir()   # per-point scratch, removed when empty
    table = build_table(points, out)
    meta = {**(meta or {}), "n_points": len(points), "hashes": keys}
    h5, csvp = write_table(table, out, meta)
    png = None
    if plot and len(points):
        try:
            png = str(plot_sweep(table, meta, out / "sweep.png"))
        except Exception as exc:  # the table is the result; a plot failure is reported, not fatal
            log(f"sweep: plot failed ({type(exc).__name__}: {exc})")
    failed = {table["hash"][i]: f"{table['status'][i]}: {table['reason'][i]}"
              for i in range(len(points)) if table["status"][i] != "done"}
    done_now = sum(1 for r in ran if r["status"] == "done")
    return SweepSummary(n_points=len(points), done=done_now, skipped=len(skipped), failed=failed, table=str(h5),
                        csv=str(csvp), plot=png, wall_time=time.perf_counter() - t0, ran=ran)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _check_out(out: Path, *, resume: bool, force: bool) -> None:
    """Before anything runs: *out* is (or can be made) a writable directory, and an earlier sweep in it is continued
    (*resume*) or replaced (*force*), never silently overwritten."""
    from multiscale.errors import OutputError
    from multiscale.outputs import OutputSet

    OutputSet(out, list(TABLE_NAMES), force=True).check()   # a file, a symlink, a read-only or full file system
    if resume or force:
        return
    earlier = [n for n in TABLE_NAMES if (out / n).exists()]
    n_points = len(list((out / "points").glob("*.h5"))) if (out / "points").is_dir() else 0
    if earlier or n_points:
        what = f"{n_points} point file(s)" if n_points else ", ".join(earlier)
        raise OutputError(f"--out {out} holds an earlier sweep ({what}): --resume continues it, --force runs every "
                          "point again and replaces it, or choose another directory")


#: the table files of a sweep (beside ``points/``)
TABLE_NAMES = ("sweep.h5", "sweep.csv", "sweep.png")


def _bar(n: int, progress: bool):
    from tqdm import tqdm

    return tqdm(total=n, desc="sweep", unit="point", disable=not progress, leave=False, file=sys.stderr)


def _report(log, i, n, point, r):
    extra = f"nu_fit = {r['nu_fit']:.4g}" if r["status"] == "done" else r["reason"][:160]
    log(f"  [{i}/{n}] {point.key} {point.label() or ''} -> {r['status']} ({r['wall_time']:.1f} s) {extra}")


def _run_serial(points, out, *, max_wall_time, log, progress=False, **_):
    ran = []
    with _bar(len(points), progress) as bar:
        for i, p in enumerate(points, 1):
            r = run_point(p.as_dict(), str(out), max_wall_time)
            bar.update(1)
            _report(log, i, len(points), p, r)
            ran.append(r)
    return ran


def _run_dask(points, out, *, workers, scheduler, max_wall_time, log, progress=False):
    import logging

    import dask
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.worker.daemon": True,
                          "distributed.admin.tick.limit": "60s"}):
        if scheduler:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: cannot connect ({exc}); start the scheduler or drop "
                                 "--scheduler to use a local cluster") from None
            watch = None
        else:
            n = workers or min(_cores(), len(points))
            cluster = LocalCluster(n_workers=max(1, n), threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
            watch = os.getpid()
        token = f"{os.getpid()}-{time.time_ns()}"   # fresh keys: a long-lived scheduler must not reuse results
        of = {}
        ran = []
        futures = []
        bar = None
        try:
            for rank, p in enumerate(points):
                fut = client.submit(run_point, p.as_dict(), str(Path(out).resolve()), max_wall_time, watch,
                                    key=f"multiscale-point-{p.key}-{token}", priority=len(points) - rank)
                of[fut.key] = p
                futures.append(fut)
            bar = _bar(len(futures), progress)
            for i, fut in enumerate(as_completed(futures), 1):
                bar.update(1)
                p = of[fut.key]
                try:
                    r = fut.result()
                except Exception as exc:  # the worker died (segfault, OOM): record it, go on
                    r = record_crash(p, out, exc)
                _report(log, i, len(points), p, r)
                ran.append(r)
        finally:
            if bar is not None:
                bar.close()
            for fut in futures:
                fut.cancel()
            client.close()
            if cluster is not None:
                cluster.close()
    return ran


