"""The ``multiscale`` command line.

Maps errors to the contract's exit codes: 0 success, 2 bad input (one line
on stderr, nothing written), 3 numerical instability (diagnostic on stderr,
partial data kept and named), 1 anything else.  No traceback reaches the
user unless ``MULTISCALE_DEBUG=1`` is set.
"""

from __future__ import annotations

import argparse
import re
import os
import sys
from typing import Sequence

from multiscale.errors import EXIT_FAILURE, EXIT_INPUT, MESSAGE_LIMIT, Error, InputError, shorten

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse reads "-1e-5" as an option (its negative-number pattern has no exponent), so "--viscosity -1e-5"
        # said "expected one argument" instead of "must be positive"; no flag of ours looks like a number
        if hasattr(self, "_negative_number_matcher"):
            self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

    def error(self, message: str):  # noqa: D401 - argparse API
        # "multiscale: error: " is the message's frame: the subcommand is named once, the top level not twice
        sub = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        raise InputError((f"{sub}: " if sub else "") + f"{message} (see '{self.prog} --help')")


from multiscale.jsonio import print_json  # noqa: E402  (the one JSON layer; re-exported for the subcommands)


# ------------------------------------------------------------------ commands

def _cmd_frameworks(args) -> int:
    from multiscale import registry

    rows = [registry.describe(name) for name in registry.names()]
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            flag = "yes" if r["available"] else f"no (missing {', '.join(r['missing'])})"
            print(f"{r['name']:<6} {r['description']}\n       styles: {', '.join(r['styles'])}\n       available: {flag}")
    return 0


def fluid_by_name(name: str):
    """``--fluid NAME``: the named fluid, or exit 2 naming the other way to give one."""
    from multiscale.errors import UnknownNameError
    from multiscale.fluid import load_fluid

    try:
        return load_fluid(name)
    except UnknownNameError as exc:
        raise UnknownNameError(f"{exc} (or give --density and --viscosity)") from None


def _fluid_from_args(args):
    from multiscale.fluid import Fluid

    if getattr(args, "fluid", None):
        given = [f for f, k in (("--density", "density"), ("--viscosity", "viscosity")) if getattr(args, k, None) is not None]
        if given:   # two definitions of the fluid: neither is silently dropped
            raise InputError(f"--fluid {shorten(str(args.fluid), 40)} and {' '.join(given)} both define the fluid; "
                             "give --fluid NAME or --density RHO --viscosity NU")
        return fluid_by_name(args.fluid)
    if getattr(args, "density", None) is not None or getattr(args, "viscosity", None) is not None:
        if args.density is None or args.viscosity is None:
            raise InputError("give both --density RHO (kg/m^3) and --viscosity NU (m^2/s), or --fluid NAME")
        return Fluid(name="custom", density=args.density, kinematic_viscosity=args.viscosity)
    return None


def _encode_options(args) -> dict:
    opts = {}
    for key in ("resolution", "dimension", "gap", "wall_speed"):
        value = getattr(args, key, None)
        if value is not None:
            opts[key] = value
    return opts


def _cmd_encode(args) -> int:
    from multiscale.generic import generic

    fluid = _fluid_from_args(args)
    if fluid is None:
        raise InputError("encode needs --fluid NAME or --density RHO --viscosity NU")
    enc = generic(fluid, framework=args.framework, **_encode_options(args))
    if args.json:
        print_json(enc.as_dict())
    else:
        print(f"{enc.framework} encoding of {fluid.name} (nu = {fluid.kinematic_viscosity:.3g} m^2/s)")
        for k, v in enc.params.items():
            if v is not None:
                print(f"  {k:<20} {v:<14.6g} {enc.units.get(k, '')}")
        print(f"  predicted nu: {enc.nu_predicted:.4g} ({enc.relation})")
        for k, v in enc.mapping.items():
            print(f"  {k:<20} {v}")
        for w in enc.warnings:
            print(f"  warning: {w}")
    return 0


def _add_fluid_args(p, with_params: bool = False) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fluid", metavar="NAME", help="a named fluid from forcefields/fluids.toml")
    if with_params:
        g.add_argument("--params", metavar="FILE", help="TOML/JSON file of already-encoded parameters")
    p.add_argument("--density", type=float, metavar="RHO", help="density in kg/m^3")
    p.add_argument("--viscosity", type=float, metavar="NU", help="kinematic viscosity in m^2/s")
    p.add_argument("--resolution", type=int, metavar="N", help="particles across the gap")
    p.add_argument("--dimension", type=int, choices=(2, 3))


def build_parser() -> argparse.ArgumentParser:
    from multiscale import __version__

    parser = _Parser(prog="multiscale", description="Encode real fluids as particle fluids, validate them in a "
                     "virtual Couette viscometer, analyse Martini trajectories.")
    parser.add_argument("--version", action="version", version=f"multiscale {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("frameworks", help="list registered frameworks and whether LAMMPS has their styles")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_cmd_frameworks)

    p = sub.add_parser("encode", help="encode a real fluid as particle-fluid parameters")
    p.add_argument("framework")
    _add_fluid_args(p)
    p.add_argument("--gap", type=float, help="viscometer gap d in m (SPH)")
    p.add_argument("--wall-speed", dest="wall_speed", type=float, help="moving-wall speed U0 in m/s (SPH)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_cmd_encode)

    for module in ("multiscale.viscometer_cli", "multiscale.validate_cli", "multiscale.sweep", "multiscale.report",
                   "multiscale.analysis.commands", "multiscale.chain.cli"):
        _maybe_add(module, sub)
    return parser


def _maybe_add(module: str, sub) -> None:
    import importlib

    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module:
            return  # that command family is not part of this build
        raise
    mod.add_subcommands(sub)


def _terminate_as_interrupt() -> None:
    """SIGTERM (batch schedulers, ``kill``) stops a run like Ctrl-C: partial data saved, exit 130."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):  # pragma: no cover - embedded interpreters
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; warnings raised on the way are reported once, in words, after a success."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = _main(argv)
    if rc == 0:
        _report_warnings(caught)
    return rc


_QUIET_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def _report_warnings(caught) -> None:
    """One line per distinct warning (at most three), numpy's floating-point ones put in words."""
    counts: dict[str, int] = {}
    for w in caught:
        if issubclass(w.category, _QUIET_WARNINGS):
            continue
        text = str(w.message).splitlines()[0] if str(w.message) else w.category.__name__
        if issubclass(w.category, RuntimeWarning) and "encountered in" in text:
            text = (f"a numerical step produced undefined or infinite values (numpy: {text}); "
                    "the numbers it affects are reported as NaN (null in JSON)")
        counts[text] = counts.get(text, 0) + 1
    for k, (text, n) in enumerate(counts.items()):
        if k == 3:
            print(f"multiscale: warning: and {len(counts) - 3} more kinds of warning", file=sys.stderr)
            break
        line = f"multiscale: warning: {text}" + (f" ({n} times)" if n > 1 else "")
        print(shorten(line, MESSAGE_LIMIT), file=sys.stderr)


def _line(kind: str, text: str) -> str:
    prefix = f"multiscale: {kind}: "
    return prefix + shorten(text, MESSAGE_LIMIT - len(prefix))


def _main(argv: Sequence[str] | None = None) -> int:
    debug = os.environ.get("MULTISCALE_DEBUG") == "1"
    _terminate_as_interrupt()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)
    except Error as exc:
        if debug:
            raise
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        kind = "error" if exc.exit_code != 3 else "instability"
        if hasattr(exc, "line"):   # SaveError: the rescue path is never cut
            print(f"multiscale: {kind}: " + exc.line(MESSAGE_LIMIT - len(f"multiscale: {kind}: ")), file=sys.stderr)
        else:
            print(_line(kind, msg), file=sys.stderr)
        partial = getattr(exc, "partial_output", None)
        if partial:
            print(f"multiscale: partial data kept in {partial}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except KeyboardInterrupt as exc:
        print("multiscale: interrupted", file=sys.stderr)
        partial = getattr(exc, "partial_output", None)
        if partial:
            print(f"multiscale: partial data kept in {partial}", file=sys.stderr)
        return 130
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if isinstance(exc.code, int) else EXIT_INPUT
    except OverflowError as exc:  # a number from the input too large to compute with: bad input
        if debug:
            raise
        print(_line("error", f"a number is too large to compute with ({exc}); check the magnitudes of the inputs"),
              file=sys.stderr)
        return EXIT_INPUT
    except MemoryError:
        if debug:
            raise
        print(_line("error", "not enough memory for what was asked; reduce the sizes (bins, frames, particles)"),
              file=sys.stderr)
        return EXIT_INPUT
    except Exception as exc:  # pragma: no cover - the last resort
        if debug:
            raise
        print(_line("unexpected", f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} "
                    "(rerun with MULTISCALE_DEBUG=1 for the traceback and report it)"), file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
