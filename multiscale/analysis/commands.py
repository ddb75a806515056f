"""Command-line front ends: ``multiscale kbi``, ``vanhove`` and ``profile``.

:func:`add_subcommands` registers the three parsers on the main command's
subparsers; each handler takes the parsed ``args``, returns an exit code,
prints JSON (``--json``) or a short table, writes ``--out FILE`` (HDF5,
atomically) with a PNG beside it, and raises :mod:`multiscale.errors` on bad
input.  MDAnalysis and matplotlib are imported inside the handlers only.

Units on the command line and in the output are the trajectory's own
(nm and ps for GROMACS files, Å and ps for others MDAnalysis reads in Å);
internally MDAnalysis works in Å and ps.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from ..errors import FileFormatError, MissingFileError, ParameterError, SelectionError

__all__ = ["add_subcommands", "load_universe", "select", "cmd_kbi", "cmd_vanhove", "cmd_profile"]


# --------------------------------------------------------------------- parsers
def _common(p, multi_select=True):
    p.add_argument("topology", help="topology file (e.g. .gro, .tpr, .pdb, LAMMPS data)")
    p.add_argument("trajectory", help="trajectory file (e.g. .xtc, .trr, .dcd)")
    if multi_select:
        p.add_argument("--select", action="append", required=True, metavar="SEL",
                       help="MDAnalysis selection of one species (repeat per species)")
        p.add_argument("--names", help="comma-separated species names (default: the selections)")
    else:
        p.add_argument("--select", required=True, metavar="SEL", help="MDAnalysis selection")
    p.add_argument("--start", type=int, default=None)
    p.add_argument("--stop", type=int, default=None)
    p.add_argument("--step", type=int, default=None)
    p.add_argument("--backend", choices=("serial", "multiprocessing", "dask"), default="serial")
    p.add_argument("--n-workers", dest="n_workers", type=int, default=None)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--out", metavar="FILE", help="write the results to this HDF5 file (+ PNG beside it)")
    p.add_argument("--plot", metavar="FILE", help="PNG path (default: --out with .png)")


def add_subcommands(subparsers):
    """Add the ``kbi``, ``vanhove`` and ``profile`` parsers to ``subparsers``."""
    p = subparsers.add_parser("kbi", help="Kirkwood-Buff integrals between selected species")
    _common(p)
    p.add_argument("--by", choices=("atoms", "residues"), default="atoms",
                   help="particles are atoms or residue (molecule) centres of mass")
    p.add_argument("--rmax", type=float, help="largest distance (trajectory length unit; "
                   "default 0.49 x the box)")
    p.add_argument("--bins", type=int, default=200)
    p.add_argument("--method", choices=("extrapolation", "u2", "running"), default="extrapolation")
    p.add_argument("--correction", choices=("ganguly", "none"), default="ganguly")
    p.add_argument("--normalisation", choices=("N_iN_j/V", "N_i(N_j-1)/V"), default="N_iN_j/V")
    p.add_argument("--fit-range", dest="fit_range", metavar="LO,HI",
                   help="range of L (or R) for G_inf, trajectory length unit (default rmax/2,rmax)")
    p.add_argument("--blocks", type=int, default=10, help="frame blocks for the error bars")
    p.set_defaults(handler=cmd_kbi)

    p = subparsers.add_parser("vanhove", help="van Hove functions at given lag times")
    _common(p, multi_select=False)
    p.add_argument("--lags", required=True, metavar="T1,T2,...",
                   help="lag times in the trajectory time unit (ps for GROMACS)")
    p.add_argument("--part", choices=("self", "distinct", "both"), default="self")
    p.add_argument("--bin-width", dest="bin_width", type=float,
                   help="self-part bin width (trajectory length unit)")
    p.add_argument("--rmax", type=float, help="distinct-part range (default half the box)")
    p.add_argument("--bins", type=int, default=200, help="distinct-part bins")
    p.add_argument("--distinct-every", dest="distinct_every", type=int,
                   help="use every k-th time origin for the distinct part")
    p.set_defaults(handler=cmd_vanhove)

    p = subparsers.add_parser("profile", help="concentration profiles along an axis or radially")
    _common(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--axis", choices=("x", "y", "z"))
    g.add_argument("--center", metavar="SEL", help="radial profile around this group's centre of mass")
    p.add_argument("--binsize", type=float, help="bin width (trajectory length unit)")
    p.add_argument("--bins", type=int, help="number of bins (default 100; overrides --binsize)")
    p.add_argument("--rmax", type=float, help="radial range (default half the box)")
    p.add_argument("--grouping", choices=("atoms", "residues"), default="atoms")
    p.set_defaults(handler=cmd_profile)
    return subparsers


# --------------------------------------------------------------------- loading
def load_universe(topology, trajectory):
    """MDAnalysis Universe with load errors mapped to multiscale errors.

    Raises
    ------
    MissingFileError
        A file does not exist.
    FileFormatError
        Unreadable or unknown format, atom count mismatch, truncated file.
    """
    import warnings

    import MDAnalysis as mda

    for path in (topology, trajectory):
        if not Path(path).exists():
            raise MissingFileError(f"{path}: no such file; check the path")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            u = mda.Universe(str(topology), str(trajectory))
            n = len(u.trajectory)
            u.trajectory[n - 1]  # touch the last frame: truncated files fail here
            u.trajectory[0]
    except ValueError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "number of atoms" in msg.lower() or "same number" in msg.lower():
            raise FileFormatError(
                f"{trajectory} does not match {topology}: the atom counts differ; "
                "use the trajectory written with this topology") from None
        raise FileFormatError(f"cannot read {topology} / {trajectory}: {msg}; "
                              "check the file formats") from None
    except (OSError, EOFError, RuntimeError, TypeError, KeyError, IndexError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise FileFormatError(f"cannot read {topology} / {trajectory} ({msg}); "
                              "the file may be truncated or of another format") from None
    return u


def select(u, sel, what="--select"):
    """``u.select_atoms(sel)`` that raises :class:`SelectionError` when empty or invalid."""
    from MDAnalysis.exceptions import SelectionError as MDASelectionError

    try:
        ag = u.select_atoms(sel)
    except (MDASelectionError, ValueError, TypeError, KeyError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SelectionError(f"{what} {sel!r} is not a valid selection ({msg}); "
                             "see the MDAnalysis selection syntax") from None
    if len(ag) == 0:
        raise SelectionError(f"{what} {sel!r} matches no atoms; check the atom/residue "
                             "names in the topology (e.g. 'name W' or 'resname SOL')")
    return ag


def _units(u):
    """(length unit, Å -> native factor, time unit, ps -> native factor)."""
    from MDAnalysis import units

    native = getattr(u.trajectory, "units", {}) or {}
    lu = native.get("length") or "A"
    tu = native.get("time") or "ps"
    try:
        lf = units.get_conversion_factor("length", "A", lu)
    except (KeyError, ValueError):
        lu, lf = "A", 1.0
    try:
        tf = units.get_conversion_factor("time", "ps", tu)
    except (KeyError, ValueError):
        tu, tf = "ps", 1.0
    return lu, lf, tu, tf


def _pair(text, name):
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ParameterError(f"{name} {text!r} must be two numbers LO,HI") from None
    return lo, hi


def _floats(text, name):
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ParameterError(f"{name} {text!r} must be comma-separated numbers") from None
    if not vals:
        raise ParameterError(f"{name} is empty; give comma-separated numbers")
    return vals


def _names(args):
    if getattr(args, "names", None):
        names = [s.strip() for s in args.names.split(",")]
        if len(names) != len(args.select):
            raise ParameterError("--names needs one name per --select")
        return names
    return list(args.select)


def _run(analysis, args):
    """Run with the common frame/backend options; map read errors during the run."""
    kw = {"start": args.start, "stop": args.stop, "step": args.step}
    if args.backend != "serial":
        kw.update(backend=args.backend, n_workers=args.n_workers or os.cpu_count() or 1)
    try:
        return analysis.run(**kw)
    except (OSError, EOFError) as exc:
        raise FileFormatError(f"reading the trajectory failed ({exc}); it may be truncated") from None


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _emit(args, summary, table_lines):
    if args.json:
        print(json.dumps(_jsonable(summary), indent=2))
    else:
        print("\n".join(table_lines))


def _write(args, command, data, summary, plot_fn):
    """Write HDF5 (+ PNG) atomically when --out/--plot are given; return paths."""
    out = {}
    if args.out:
        from ..results import provenance, save_h5

        prov = provenance(command=command, topology=str(args.topology),
                          trajectory=str(args.trajectory))
        save_h5(args.out, {"summary": json.dumps(_jsonable(summary)), command: data}, prov)
        out["output"] = str(args.out)
    png = args.plot or (str(Path(args.out).with_suffix(".png")) if args.out else None)
    if png:
        from .plots import save_figure

        save_figure(plot_fn(), png)
        out["plot"] = png
    return out


# ----------------------------------------------------------------------- kbi
def cmd_kbi(args) -> int:
    """Handler of ``multiscale kbi``."""
    import numpy as np

    from .kirkwood_buff import KirkwoodBuff
    from .thermo import binary

    if args.bins is not None and args.bins < 2:
        raise ParameterError(f"--bins {args.bins} is too small; use at least 2")
    u = load_universe(args.topology, args.trajectory)
    groups = [select(u, s) for s in args.select]
    names = _names(args)
    lu, lf, _, _ = _units(u)
    kw = dict(names=names, by=args.by, nbins=args.bins, method=args.method,
              correction=args.correction, normalisation=args.normalisation, n_blocks=args.blocks)
    if args.rmax is not None:
        kw["rmax"] = args.rmax / lf
    if args.fit_range:
        lo, hi = _pair(args.fit_range, "--fit-range")
        kw["fit_range"] = (lo / lf, hi / lf)
    kb = _run(KirkwoodBuff(groups, **kw), args)
    r = kb.results
    v3 = lf ** 3
    summary = {
        "species": names,
        "counts": [int(c) for c in r.counts],
        "volume": r.volume * v3,
        "G_inf": r.G_inf * v3,
        "G_inf_err": r.G_inf_err * v3,
        "method": r.method,
        "rdf_normalisation": r.rdf_normalisation,
        "correction": r.correction,
        "G_inf_extrapolation": r.G_inf_extrapolation * v3,
        "G_inf_u2": r.G_inf_u2 * v3,
        "G_inf_running": r.G_inf_running * v3,
        "rmax": float(kb.rmax * lf),
        "fit_range": [float(x * lf) for x in r.fit_range],
        "n_frames": int(kb.n_frames),
        "n_blocks": int(r.n_blocks),
        "length_unit": lu,
        "by": args.by,
    }
    if len(groups) == 2:
        G = r.G_inf * v3
        c = r.densities / v3
        th = binary(G[0, 0], G[1, 1], G[0, 1], c[0], c[1])
        summary["thermo"] = {"gamma": th["gamma"],
                             "partial_molar_volumes": th["partial_molar_volumes"],
                             "kT_kappa_T": th["kT_kappa_T"]}
    data = {"species": ",".join(names), "R": r.R * lf, "r": r.r * lf, "rdf_raw": r.rdf_raw,
            "rdf": r.rdf, "running_kbi": r.running_kbi * v3,
            "running_kbi_raw": r.running_kbi_raw * v3, "fv_kbi": r.fv_kbi * v3,
            "u2": r.u2 * v3, "G_inf": r.G_inf * v3, "G_inf_err": r.G_inf_err * v3,
            "counts": np.asarray(r.counts), "volume": r.volume * v3, "length_unit": lu}

    def fig():
        from .plots import plot_kbi

        scaled = _Results(**{**dict(r), "R": r.R * lf, "running_kbi": r.running_kbi * v3,
                                    "running_kbi_raw": r.running_kbi_raw * v3,
                                    "fv_kbi": r.fv_kbi * v3, "u2": r.u2 * v3,
                                    "G_inf": r.G_inf * v3, "G_inf_err": r.G_inf_err * v3,
                                    "fit_range": r.fit_range * lf})
        pair = (0, 1) if len(groups) > 1 else (0, 0)
        return plot_kbi(scaled, pair=pair, length_unit=lu)

    summary.update(_write(args, "kbi", data, summary, fig))
    lines = [f"Kirkwood-Buff integrals ({r.method}, {r.correction} correction), "
             f"{kb.n_frames} frames, G in {lu}^3:"]
    for i in range(len(names)):
        for j in range(i, len(names)):
            lines.append(f"  G[{names[i]},{names[j]}] = {summary['G_inf'][i][j]:.6g} "
                         f"+- {summary['G_inf_err'][i][j]:.2g}")
    if "thermo" in summary:
        t = summary["thermo"]
        lines.append(f"  Gamma = {t['gamma']:.4g}, kT kappa_T = {t['kT_kappa_T']:.4g} {lu}^3")
    if "output" in summary:
        lines.append(f"  wrote {summary['output']}")
    _emit(args, summary, lines)
    return 0


# ------------------------------------------------------------------- vanhove
def cmd_vanhove(args) -> int:
    """Handler of ``multiscale vanhove``."""
    import numpy as np

    from .van_hove import VanHove

    u = load_universe(args.topology, args.trajectory)
    ag = select(u, args.select)
    lu, lf, tu, tf = _units(u)
    lags = np.array(_floats(args.lags, "--lags")) / tf
    kw = dict(part=args.part, nbins=args.bins, distinct_every=args.distinct_every)
    if args.bin_width is not None:
        kw["bin_width"] = args.bin_width / lf
    if args.rmax is not None:
        kw["rmax"] = args.rmax / lf
    vh = _run(VanHove(ag, lags, **kw), args)
    r = vh.results
    summary = {"lags": r.lags * tf, "length_unit": lu, "time_unit": tu,
               "n_atoms": int(r.n_atoms), "n_frames": int(vh.n_frames)}
    data = {"lags": r.lags * tf, "length_unit": lu, "time_unit": tu}
    if "G_self" in r:
        summary.update({"r": r.r * lf, "G_self": r.G_self / lf ** 3, "msd": r.msd * lf ** 2,
                        "alpha2": r.alpha2, "n_origins": r.n_origins})
        data.update({"r": r.r * lf, "edges": r.edges * lf, "G_self": r.G_self / lf ** 3,
                     "msd": r.msd * lf ** 2, "alpha2": r.alpha2})
    if "G_distinct_over_rho" in r:
        summary.update({"r_distinct": r.r_distinct * lf,
                        "G_distinct_over_rho": r.G_distinct_over_rho})
        data.update({"r_distinct": r.r_distinct * lf,
                     "G_distinct_over_rho": r.G_distinct_over_rho})

    def fig():
        from .plots import plot_van_hove

        d = dict(r)
        d["lags"] = r.lags * tf
        if "G_self" in r:
            d.update(r=r.r * lf, G_self=r.G_self / lf ** 3)
        if "r_distinct" in r:
            d["r_distinct"] = r.r_distinct * lf
        return plot_van_hove(_Results(d), length_unit=lu, time_unit=tu)

    summary.update(_write(args, "vanhove", data, summary, fig))
    lines = [f"van Hove ({args.part}) of {r.n_atoms} atoms, lags in {tu}:"]
    for k, lag in enumerate(summary["lags"]):
        line = f"  t = {lag:g}"
        if "msd" in summary:
            line += f"  MSD = {summary['msd'][k]:.5g} {lu}^2  alpha2 = {summary['alpha2'][k]:.3g}"
        lines.append(line)
    if "output" in summary:
        lines.append(f"  wrote {summary['output']}")
    _emit(args, summary, lines)
    return 0


class _Results(dict):
    """dict with attribute access (what the plot helpers expect)."""

    __getattr__ = dict.__getitem__


# ------------------------------------------------------------------- profile
def cmd_profile(args) -> int:
    """Handler of ``multiscale profile``."""
    from .profiles import ConcentrationProfile

    u = load_universe(args.topology, args.trajectory)
    groups = [select(u, s) for s in args.select]
    names = _names(args)
    lu, lf, _, _ = _units(u)
    kw = dict(names=names, grouping=args.grouping)
    if args.axis:
        kw["axis"] = args.axis
    else:
        kw["center"] = select(u, args.center, "--center")
        if args.rmax is not None:
            kw["range"] = (0.0, args.rmax / lf)
    if args.binsize is not None:
        kw["binsize"] = args.binsize / lf
    if args.bins is not None:
        kw["bins"] = args.bins
    elif args.binsize is None:
        kw["bins"] = 100
    cp = _run(ConcentrationProfile(groups, **kw), args)
    r = cp.results
    summary = {"species": names, "mode": r.mode, "axis": r.axis,
               "center": args.center, "length_unit": lu,
               "centers": r.centers * lf, "edges": r.edges * lf,
               "number_density": r.number_density / lf ** 3,
               "mass_density": r.mass_density, "mass_density_unit": "g/cm^3",
               "n_frames": int(cp.n_frames)}
    data = {k: summary[k] for k in ("centers", "edges", "number_density", "mass_density")}
    data.update(species=",".join(names), length_unit=lu, mode=r.mode)

    def fig():
        from .plots import plot_profiles

        d = dict(r)
        d.update(centers=r.centers * lf, number_density=r.number_density / lf ** 3)
        return plot_profiles(_Results(d), length_unit=lu)

    summary.update(_write(args, "profile", data, summary, fig))
    lines = [f"concentration profiles ({r.mode}{' ' + r.axis if r.axis else ''}), "
             f"{len(r.centers)} bins of {(r.edges[1] - r.edges[0]) * lf:.4g} {lu}:"]
    for name, prof in zip(names, r.number_density / lf ** 3):
        lines.append(f"  {name}: mean {prof.mean():.4g} /{lu}^3, max {prof.max():.4g} /{lu}^3")
    if "output" in summary:
        lines.append(f"  wrote {summary['output']}")
    _emit(args, summary, lines)
    return 0
