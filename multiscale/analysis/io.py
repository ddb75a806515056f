"""Input and output of the analysis commands (``kbi``, ``vanhove``, ``profile``).

* loading: :func:`load_universe`, :func:`select` (MDAnalysis errors mapped to
  :mod:`multiscale.errors`);
* argument helpers: :func:`positive_int`, :func:`nonneg_int`, :func:`parse_pair`,
  :func:`parse_floats`, :func:`species_names`;
* outputs: :func:`plan_outputs` checks ``--out``/``--plot`` **before** the run
  (the single place where the shared output layer, ``multiscale.outputs``,
  will plug in), :func:`write_outputs` writes the HDF5 file and the PNG,
  each atomically; :func:`emit` prints JSON or a table;
* running: :func:`run_analysis` (frames, backend, progress bar).

Output rules: ``--out FILE`` is the HDF5 file; the PNG goes to ``--plot`` or
to FILE with the suffix ``.png``.  Refused before the run (exit 2): an
output that is one of the input files, an HDF5 and a PNG path that are the
same file (``--out res.png``), an output that is an existing directory, or
one whose directory cannot be created or written.  An existing result file
is replaced.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ..errors import FileFormatError, InputError, MissingFileError, ParameterError, SelectionError
from ..jsonio import dumps
from ..progress import show_progress

__all__ = ["load_universe", "select", "positive_int", "nonneg_int", "finite_float",
           "positive_float", "parse_pair", "parse_floats",
           "species_names", "OutputPlan", "plan_outputs", "write_outputs", "emit",
           "run_analysis"]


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
        if Path(path).is_dir():
            raise FileFormatError(f"{path} is a directory; give a topology/trajectory file")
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
        raise FileFormatError(f"cannot read {topology} / {trajectory}: {msg[:150]}; "
                              "check the file formats") from None
    except (OSError, EOFError, RuntimeError, TypeError, KeyError, IndexError,
            UnicodeDecodeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise FileFormatError(f"cannot read {topology} / {trajectory} ({msg[:150]}); "
                              "the file may be truncated or of another format") from None
    return u


def select(u, sel, what="--select"):
    """``u.select_atoms(sel)`` that raises :class:`SelectionError` when empty or invalid."""
    from MDAnalysis.exceptions import SelectionError as MDASelectionError

    try:
        ag = u.select_atoms(sel)
    except (MDASelectionError, ValueError, TypeError, KeyError, IndexError,
            AttributeError, NotImplementedError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SelectionError(f"{what} {sel[:80]!r} is not a valid selection ({msg[:100]}); "
                             "see the MDAnalysis selection syntax") from None
    if len(ag) == 0:
        raise SelectionError(f"{what} {sel[:80]!r} matches no atoms; check the atom/residue "
                             "names in the topology (e.g. 'name W' or 'resname SOL')")
    return ag


# ------------------------------------------------------------ argument helpers
def _int_type(minimum, what):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be {what}")
        return value

    return parse


#: argparse type: an integer >= 1 (``--step``, ``--bins``, ``--distinct-every``)
positive_int = _int_type(1, "at least 1")
#: argparse type: an integer >= 0
nonneg_int = _int_type(0, "at least 0")


def finite_float(text):
    """argparse type: a finite number (no nan/inf)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text):
    """argparse type: a finite number > 0."""
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be positive")
    return value


def parse_pair(text, name):
    """``"LO,HI"`` -> two finite floats."""
    from ..lists import parse_list

    vals = parse_list(text, name, low=None, example="LO,HI")
    if len(vals) != 2:
        raise ParameterError(f"{name} {text[:40]!r} must be two numbers LO,HI")
    return vals[0], vals[1]


def parse_floats(text, name):
    """``"a,b,c"`` -> list of finite floats (the package's one list parser)."""
    from ..lists import parse_list

    return parse_list(text, name, low=None, example="1,2,5")


def species_names(args):
    """Names from ``--names`` (one per ``--select``) or the selections themselves."""
    if getattr(args, "names", None):
        names = [s.strip() for s in args.names.split(",")]
        if len(names) != len(args.select):
            raise ParameterError(f"--names gives {len(names)} names for {len(args.select)} "
                                 "--select; give one name per --select")
        return names
    return list(args.select)


def memory_budget(args):
    """``--memory-budget MB`` in bytes (None: the default budget)."""
    mb = getattr(args, "memory_budget", None)
    return None if mb is None else int(mb * 2 ** 20)


# --------------------------------------------------------------------- outputs
@dataclass(frozen=True)
class OutputPlan:
    """Checked output paths of one command (``None``: not written) and their output sets."""

    h5: Path | None
    png: Path | None
    sets: tuple = ()


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def plan_outputs(args, inputs) -> OutputPlan:
    """Check ``--out``/``--plot`` before the run (:class:`multiscale.outputs.OutputSet`); return the paths to write.

    Refused (exit 2) before any frame is read: an output that is an input
    file, the HDF5 and PNG paths colliding, a directory where a file goes, a
    symlink, an unwritable or full file system, and an earlier result without
    ``--force``.
    """
    from ..outputs import OutputSet, check_disjoint

    h5 = Path(args.out).absolute() if getattr(args, "out", None) else None
    plot = getattr(args, "plot", None)
    png = Path(plot).absolute() if plot else (h5.with_suffix(".png") if h5 else None)
    if h5 is not None and png is not None and _same_file(h5, png):
        raise InputError(f"--out {args.out} and the plot {png.name} are the same file; give the "
                         "HDF5 file a .h5 name (the PNG goes beside it) or a separate --plot")
    by_dir: dict = {}
    for path, flag in ((h5, "--out"), (png, "--plot" if plot else "--out (its PNG)")):
        if path is None:
            continue
        if path.is_dir():
            raise InputError(f"{flag} {path} is a directory; give a file name")
        for src in inputs:
            if _same_file(path, Path(src)):
                raise InputError(f"{flag} {path.name} is an input file ({src}); choose another output name")
        by_dir.setdefault(path.parent, (flag, []))[1].append(path.name)
    sets = tuple(OutputSet(d, names, inputs=inputs, force=bool(getattr(args, "force", False)), flag=flag,
                           predicted_bytes=2_000_000 * len(names)).check() for d, (flag, names) in by_dir.items())
    if len(sets) > 1:
        check_disjoint(*sets)
    return OutputPlan(h5, png, sets)


def write_outputs(plan: OutputPlan, args, command, data, summary, plot_fn):
    """Write the HDF5 file and the PNG of ``plan`` (each set committed whole); return ``{"output", "plot"}`` paths.

    ``data`` goes to group ``/command``, the JSON summary to the attribute
    ``summary``, the units to the attributes of ``/command/units`` (and the
    ``length_unit`` attribute of ``/command``).  A save that fails after the
    analysis keeps the result in a rescue directory named by the error.
    """
    from ..results import provenance, save_h5
    from .plots import save_figure

    fig = plot_fn() if plan.png is not None else None

    def writer_for(names):
        def write(place: Path) -> None:
            if plan.h5 is not None and plan.h5.name in names:
                prov = provenance(command=command, topology=str(args.topology), trajectory=str(args.trajectory))
                save_h5(place / plan.h5.name, {"summary": dumps(summary), command: data}, prov)
            if plan.png is not None and plan.png.name in names:
                save_figure(fig, place / plan.png.name)
        return write

    for out_set in plan.sets:
        out_set.save(writer_for(out_set.names), what=f"the {command} results")
    out = {}
    if plan.h5 is not None:   # absolute, as the viscometer's: a path the user can open from anywhere
        out["output"] = os.path.abspath(str(args.out))
    if plan.png is not None:
        out["plot"] = os.path.abspath(str(args.plot) if getattr(args, "plot", None) else str(plan.png))
    return out


def emit(args, summary, table_lines):
    """Print ``summary`` as JSON (``--json``) or the table lines."""
    if args.json:
        print(dumps(summary, indent=2))
    else:
        print("\n".join(table_lines))


# --------------------------------------------------------------------- running


def run_analysis(analysis, args, what):
    """Run with the common frame/backend options and a progress bar (serial backend).

    Read errors during the run become :class:`FileFormatError`.
    """
    kw = {"start": args.start, "stop": args.stop, "step": args.step}
    if args.backend != "serial":
        kw.update(backend=args.backend, n_workers=args.n_workers or os.cpu_count() or 1)
    elif show_progress(args):
        kw.update(verbose=True, progressbar_kwargs={"desc": what, "file": sys.stderr})
    try:
        return analysis.run(**kw)
    except (OSError, EOFError) as exc:
        raise FileFormatError(f"reading the trajectory failed ({str(exc)[:150]}); "
                              "it may be truncated") from None
