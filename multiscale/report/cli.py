"""``multiscale report``: the command line of the reports."""

from __future__ import annotations

import sys
from pathlib import Path

from multiscale.report.kbi import KBI_FRAMES, kbi_report
from multiscale.report.ladder import viscometer_report

__all__ = ["add_subcommands"]


def _ints(text: str, what: str, low: int = 0) -> list[int]:
    from multiscale.lists import parse_list

    return parse_list(text, what, kind=int, low=low, low_inclusive=True, example="8,16,32")


def _cmd_report(args) -> int:
    from multiscale.cli import print_json

    log = None if (args.quiet or args.json) else (lambda s: print(s, file=sys.stderr, flush=True))
    out = Path(args.out)
    if args.kind == "viscometer":
        if args.fluid:
            from multiscale.cli import fluid_by_name

            fluid_by_name(args.fluid)   # an unknown name: exit 2 naming --density/--viscosity too
        res = viscometer_report(out, fluid=args.fluid, density=args.density, viscosity=args.viscosity,
                                resolutions=_ints(args.resolutions, "--resolutions", 5) if args.resolutions else None,
                                workers=args.workers, max_wall_time=args.max_wall_time, resume=not args.fresh, log=log,
                                framework=args.framework, dimension=args.dimension)
    else:
        kw = {}
        if args.bins:
            kw["nbins"] = args.bins
        res = kbi_report(out, topology=args.topology, trajectory=args.trajectory,
                         selections=args.select or ("name W", "name P1"),
                         frames=_ints(args.frames, "--frames") if args.frames else KBI_FRAMES,
                         sampling=args.sampling, log=log, **kw)
    if args.json:
        print_json(res)
    else:
        print(Path(res["paths"]["markdown"]).read_text())
        print("wrote " + ", ".join(res["paths"].values()))
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("report", help="error-against-run-time tables (CSV + Markdown) and plots (PNG)",
                       description="viscometer: resolution ladder of a framework's viscometer (the default SPH "
                                   "ladder 8..64 takes about 7 minutes on 2 idle cores, longer on a loaded machine; "
                                   "finished rungs are reused); kbi: Kirkwood-Buff integrals against the number of "
                                   "frames analysed (about 1 minute).")
    p.add_argument("kind", nargs="?", choices=("viscometer", "kbi"), default="viscometer")
    p.add_argument("--out", default="report", metavar="DIR", help="output directory (default ./report)")
    p.add_argument("--framework", default=None, help="viscometer: a framework that declares a resolution ladder (default: the registry's default)")
    p.add_argument("--fluid", default=None, help="viscometer: named fluid (default oil)")
    p.add_argument("--dimension", type=int, choices=(2, 3), default=None,
                   help="viscometer: the cell's dimension (sph; default 2)")
    p.add_argument("--density", type=float, help="viscometer: density in kg/m^3 (with --viscosity)")
    p.add_argument("--viscosity", type=float, help="viscometer: kinematic viscosity in m^2/s (with --density)")
    p.add_argument("--resolutions", metavar="N1,N2,...", help="viscometer: particles across the gap "
                   "(default: the framework's ladder, e.g. 8,12,16,24,32,48,64 in 2D, 5,6,8,12,16,24 in 3D; add 100 if you can spend ~1 h)")
    p.add_argument("--workers", type=int, default=1, help="viscometer: Dask workers (1 keeps the timings clean)")
    p.add_argument("--max-wall-time", dest="max_wall_time", type=float, default=1800.0,
                   help="viscometer: refuse rungs predicted to take longer (s)")
    p.add_argument("--fresh", action="store_true", help="viscometer: rerun rungs already in OUT")
    p.add_argument("--topology", help="kbi: topology (default data/martini_mixture.gro)")
    p.add_argument("--trajectory", help="kbi: trajectory (default data/martini_mixture.xtc)")
    p.add_argument("--select", action="append", metavar="SEL", help="kbi: one species selection (repeat)")
    p.add_argument("--frames", metavar="N1,N2,...", help="kbi: frame counts (0 = all; default 5,10,25,50,125,0)")
    p.add_argument("--sampling", choices=("stride", "prefix"), default="stride",
                   help="kbi: frames spread over the trajectory (default) or its first frames")
    p.add_argument("--bins", type=int, help="kbi: histogram bins")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_cmd_report)

