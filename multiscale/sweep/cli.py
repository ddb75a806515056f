"""``multiscale sweep``: the command line of sweeps."""

from __future__ import annotations

import sys
from typing import Sequence

from multiscale.errors import InputError, ParameterError
from multiscale.sweep.execute import execute
from multiscale.sweep.points import LEVELS, Point, control_variables, grid, parse_set, parse_vary
from multiscale.sweep.run import _viscometer, point_path, read_point

__all__ = ["add_subcommands", "points_from_args"]


def _levels(text: str) -> list[float]:
    from multiscale.lists import parse_list

    return parse_list(text, "--levels", low=0.0, unique=True, example="0.1,0.2,0.5,2,5,10")


def points_from_args(args) -> tuple[list[Point], dict]:
    """Points and table metadata from parsed ``multiscale sweep`` arguments (validates everything first)."""
    from multiscale import registry

    fw = args.framework
    if not registry.get(fw).has_viscometer:
        raise InputError(f"framework {fw!r} has no viscometer cell in this build, so there is nothing to sweep; "
                         "use a framework listed with a viscometer (e.g. sph)")
    fixed = dict(parse_set(fw, s) for s in (args.set or []))
    run = {"duration": args.duration, "tolerance": args.tolerance}
    if args.design:
        if args.vary:
            raise ParameterError("--design control-variables builds its own points: drop --vary "
                                 "(set the reference with --set NAME=VALUE)")
        params = [p.strip() for p in args.design_params.split(",")] if args.design_params else None
        pts = control_variables(fw, params=params, levels=_levels(args.levels) if args.levels else LEVELS,
                                fixed=fixed, preset=args.preset, run=run)
    else:
        vary = [parse_vary(fw, v) for v in (args.vary or [])]
        pts = grid(fw, vary, fixed=fixed, preset=args.preset, run=run)
    t = pts[0].tags
    meta = {"framework": fw, "design": t["design"], "varied": t["varied"], "reference": t["reference"],
            "preset": args.preset, "argv": sys.argv[1:], "run": {k: v for k, v in run.items() if v is not None},
            "max_wall_time": args.max_wall_time}
    return pts, meta


def _cmd_sweep(args) -> int:
    from multiscale.cli import print_json
    from multiscale.progress import show_progress

    if args.resume and args.force:
        raise ParameterError("--resume continues the sweep in --out, --force replaces it: give one of them")
    if args.workers is not None and args.workers < 0:
        raise ParameterError(f"--workers must be >= 0 (0 runs in this process), got {args.workers}")
    points, meta = points_from_args(args)
    if args.dry_run:
        return _dry_run(points, args)
    quiet = args.quiet or args.json
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if not quiet else None
    summary = execute(points, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                      retry_failed=args.retry_failed, max_wall_time=args.max_wall_time, plot=not args.no_plot,
                      meta=meta, log=log, force=args.force, progress=show_progress(args))
    if args.json:
        print_json(summary.as_dict())
        return 0
    print(f"sweep {meta['framework']} ({meta['design']}): {summary.n_points} points in {summary.wall_time:.1f} s -- "
          f"{summary.done} done, {summary.skipped} skipped by resume, {summary.n_failed} failed or refused "
          f"({summary.n_points - summary.n_failed} of {summary.n_points} done in the table)")
    for key, why in summary.failed.items():
        print(f"  {key}: {why[:300]}")
    print(f"  wrote {summary.table}, {summary.csv}" + (f", {summary.plot}" if summary.plot else ""))
    return 0


def _dry_run(points: Sequence[Point], args) -> int:
    """List the points, their hashes, whether --resume would skip them and the planner's prediction."""
    from multiscale.cli import print_json

    rows = []
    for p in points:
        rec = read_point(point_path(args.out, p))
        try:
            pl = _viscometer(p, max_wall_time=args.max_wall_time, workdir=None).setup.plan
            plan, why = f"{pl.predicted_wall_time:.0f} s ({pl.steps} steps, dt {pl.dt:.3g} {pl.limiting})", ""
        except InputError as exc:
            plan, why = "refused", str(exc).splitlines()[0]
        rows.append({"hash": p.key, "label": p.label(), "inputs": p.inputs, "plan": plan, "reason": why,
                     "on_disk": rec["point"]["status"] if rec else None})
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            disk = f" [on disk: {r['on_disk']}]" if r["on_disk"] else ""
            print(f"{r['hash']}  {r['label']:<28} {r['plan']}{disk}" + (f"  {r['reason'][:150]}" if r["reason"] else ""))
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("sweep", help="resumable viscometer parameter study on Dask (one HDF5 table)",
                       description="Run the viscometer over a grid of state points (cartesian product of --vary) "
                                   "or the report's control-variables design; resumable; results in OUT/sweep.h5.")
    p.add_argument("framework")
    p.add_argument("--vary", action="append", metavar="NAME=x1,x2,...",
                   help="values of one parameter (q1, c0, h|spacing, d|gap, U0|wall_speed, resolution, density, "
                        "viscosity, seed, duration, ...; dpd: a, gamma, ...); repeat for a grid")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed value of the base point")
    p.add_argument("--design", choices=("control-variables",),
                   help="the report's design: each parameter at x/x̄ = --levels of the reference, + the reference")
    p.add_argument("--design-params", dest="design_params", metavar="A,B,...",
                   help="parameters of the design (default U0,d,q1,c0,h)")
    p.add_argument("--levels", metavar="L1,L2,...", help="x/x̄ levels of the design (default 0.1,0.2,0.5,2,5,10)")
    p.add_argument("--preset", choices=("quick", "reference"), default="quick")
    p.add_argument("--duration", type=float, help="measured stage length in Fourier numbers (shorter = faster)")
    p.add_argument("--tolerance", type=float, help="relative stderr of nu_fit at which a run may stop")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local Dask worker processes (default: CPU cores; 0 = no Dask)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="address of a running Dask scheduler")
    p.add_argument("--out", default="sweep", metavar="DIR", help="output directory (default ./sweep)")
    p.add_argument("--resume", action="store_true", help="skip points whose file exists and is complete")
    p.add_argument("--force", action="store_true",
                   help="run every point again into an --out that holds an earlier sweep, replacing it")
    p.add_argument("--retry-failed", dest="retry_failed", action="store_true",
                   help="with --resume, rerun the failed and refused points")
    p.add_argument("--max-wall-time", dest="max_wall_time", type=float, default=600.0,
                   help="refuse points predicted to take longer than this many seconds (default 600)")
    p.add_argument("--no-plot", dest="no_plot", action="store_true")
    p.add_argument("--dry-run", dest="dry_run", action="store_true",
                   help="list the points, their hashes and predicted run times; run nothing")
    p.add_argument("--quiet", action="store_true", help="no per-point progress lines")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(handler=_cmd_sweep)

