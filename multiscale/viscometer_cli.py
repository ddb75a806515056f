"""``multiscale viscometer``: the command-line face of :class:`multiscale.viscometer.Viscometer`."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from multiscale.errors import FileFormatError, InputError, MissingFileError, shorten
from multiscale.progress import show_progress
from multiscale.viscometer.summary import export_budget, export_deck, print_notes_and_outputs

__all__ = ["add_subcommands", "read_params_file", "RUN_TABLE"]

#: table of a ``--params`` file with the options of the run (written by ``multiscale validate``);
#: each applies unless given on the command line
RUN_TABLE = "viscometer"
_RUN_TABLE_KEYS = ("preset", "seed", "gap", "wall_speed", "dimension", "tolerance", "duration", "dt", "accept")


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS


def read_params_file(path: str) -> dict:
    """Parse a TOML or JSON parameter file as data (never evaluated)."""
    p = Path(path)
    if not p.is_file():
        raise MissingFileError(f"--params {path}: no such file; give a TOML or JSON file of encoded parameters")
    try:
        text = p.read_text()
    except (UnicodeDecodeError, OSError) as exc:
        raise FileFormatError(f"--params {path}: cannot be read as text ({type(exc).__name__}); "
                              "give a UTF-8 TOML or JSON file") from None
    try:
        if p.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise FileFormatError(f"--params {path}: not valid {'JSON' if p.suffix.lower() == '.json' else 'TOML'} "
                              f"({str(exc).splitlines()[0]}); fix the file") from None
    if not isinstance(data, dict):
        raise FileFormatError(f"--params {path}: expected a table of key = value pairs")
    return data


def _positive(name):
    # argparse swallows ValueError (InputError is one) from a type= converter and prints
    # "invalid conv value"; ArgumentTypeError keeps this message.
    import argparse

    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not v > 0 or v != v or v == float("inf"):
            raise argparse.ArgumentTypeError(f"{name} must be positive and finite, got {text!r}")
        return v
    conv.__name__ = "positive number"
    return conv


def _positive_int(name):
    import argparse

    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {text!r}")
        return v
    conv.__name__ = "positive integer"
    return conv


def _encoded_from_args(args):
    from multiscale.cli import _encode_options, _fluid_from_args
    from multiscale.generic import generic

    fluid = _fluid_from_args(args)
    if args.params:
        params = read_params_file(args.params)
        params.pop(RUN_TABLE, None)   # run options: applied by _apply_run_table
        return generic(fluid, framework=args.framework, params=params,
                       **{k: v for k, v in _encode_options(args).items() if k != "resolution"})
    from multiscale import registry as _registry

    fw_preset = getattr(_registry.get(args.framework), "preset_encoding", None)   # a preset that is a whole cell
    if fluid is None and fw_preset is not None and fw_preset(args.preset, **_encode_options(args)) is not None:
        return fw_preset(args.preset, **_encode_options(args))
    if fluid is None:
        raise InputError("viscometer needs --fluid NAME, --density RHO --viscosity NU, or --params FILE")
    opts = _encode_options(args)
    return generic(fluid, framework=args.framework, preset=args.preset, **opts)


def _apply_run_table(args, fw) -> None:
    """Options of the ``[viscometer]`` table of the ``--params`` file, for those not given on the command line."""
    table = read_params_file(args.params).get(RUN_TABLE) if getattr(args, "params", None) else None
    if table is None:
        return
    if not isinstance(table, dict):
        raise FileFormatError(f"--params {args.params}: [{RUN_TABLE}] must be a table of option = value pairs")
    allowed = list(_RUN_TABLE_KEYS) + [k for k in fw.CELL_OPTIONS if k not in _RUN_TABLE_KEYS]
    unknown = sorted(str(k) for k in set(table) - set(allowed))
    if unknown:
        import difflib

        # the closest accepted name first: the whole line is capped at 300 characters (long paths eat the list)
        near = difflib.get_close_matches(unknown[0], allowed, n=1)
        raise InputError(f"unknown [{RUN_TABLE}] option {shorten(', '.join(unknown), 60)}"
                         + (f" (did you mean {near[0]}?)" if near else "")
                         + f" in --params {shorten(Path(args.params).name, 40)}; accepted: {shorten(', '.join(allowed), 120)}")
    for key, value in table.items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)


def _cmd_greenkubo(args) -> int:
    from multiscale.cli import print_json
    from multiscale.equilibrium import EquilibriumRun

    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out} is an existing file, not a directory; give a directory path")
    enc = _encoded_from_args(args)
    run = EquilibriumRun(enc, duration=getattr(args, "duration_time", None), replicas=args.replicas, seed=args.seed,
                         np=args.np, box=getattr(args, "box", None), dt=args.dt, max_wall_time=args.max_wall_time,
                         progress=show_progress(args))
    res = run.run(out=args.out or None)
    if args.json:
        print_json(res.as_dict())
    else:
        print(f"{res.framework} Green-Kubo: {res.replicas} replicas x {res.n_particles} particles, {res.n_steps} steps, "
              f"{res.wall_time:.1f} s")
        print(f"  nu = {res.nu:.4g} ± {res.nu_stderr:.2g} (plateau from lag {res.t_plateau:.3g}), "
              f"D = {res.D:.4g} ± {res.D_stderr:.2g}, Sc = {res.nu / res.D:.3g}, T = {res.temperature:.4f}")
        if res.nu_si is not None:
            print(f"  nu (SI) = {res.nu_si:.4g} m^2/s")
        if res.output:
            print(f"  wrote {res.output}")
    return 0


def _print_result(res, visc) -> None:
    """The human summary of a viscometer run: estimators, error against the target, verdict, notes."""
    u = res.units.get("nu", "")
    st = visc.setup
    print(f"{res.framework} viscometer: {res.n_particles} particles, {res.n_steps} steps of dt = {res.dt:.3g} "
          f"{st.time_unit} ({res.plan['limiting']}), {res.wall_time:.1f} s "
          f"(the plan predicted {st.plan.predict(res.n_steps):.1f} s for these steps)")
    if res.nu_target is not None:
        print(f"  nu_target   = {res.nu_target:.4g} {u}")
    print(f"  nu_half     = {res.nu_half:.4g} {u}  (t_half = {res.t_half:.4g} {st.time_unit})")
    print(f"  nu_fit      = {res.nu_fit:.4g} ± {res.nu_fit_stderr:.2g} {u}  (statistical; lag {res.lag_time:.3g} {st.time_unit})")
    if res.extra.get("nu_stress") is not None:
        err = res.extra.get("nu_stress_stderr")
        print(f"  nu_stress   = {res.extra['nu_stress']:.4g}" + (f" ± {err:.2g}" if err else "") +
              f" {u}  ({res.extra.get('stress_route', 'stress route')})")
    if res.extra.get("nu_effective") is not None:   # suspensions / salting (multiscale.suspension)
        x = res.extra
        frac = (f"solid fraction {x['solid_fraction']:.4g}" if "solid_fraction" in x else
                f"salt fraction {x.get('salt_fraction', float('nan')):.4g}")
        print(f"  nu_effective = {x['nu_effective']:.4g} ± {x.get('nu_effective_err', float('nan')):.2g} {u} "
              f"(wall stress, {frac}, {x.get('configurations', 1):.0f} configurations); relative viscosity "
              f"{x.get('relative_viscosity', float('nan')):.4g} ± {x.get('relative_viscosity_err', float('nan')):.2g}")
    unc = res.extra.get("nu_uncertainty")
    if unc is not None:
        parts = ", ".join(f"{k} {100 * v:.2g} %" for k, v in res.extra.get("nu_uncertainty_parts", {}).items())
        print(f"  uncertainty = ± {unc:.2g} {u} ({100 * unc / res.nu:.2g} %: {parts})")
    if res.nu_si is not None and not visc.framework.units.si:
        print(f"  nu (SI)     = {res.nu_si:.4g} m^2/s")
    print(f"  nu          = {res.nu:.4g} ± {res.nu_err:.2g} {u}  (the cell's primary estimator: {res.primary})")
    if res.error is not None:
        print(f"  error       = {100 * res.error:+.2f} % against the target; verdict: {res.extra.get('verdict')} "
              f"(tolerance {100 * res.extra.get('accept', 0.05):g} %)")
    print(f"  profile_rms = {res.profile_rms:.3g}, slip top/bottom = {res.slip_top:.3g}/{res.slip_bottom:.3g}, "
          f"Re = {res.reynolds:.3g}, Ma = {res.mach:.3g}, converged = {res.converged}")
    print_notes_and_outputs(res)


#: options of the Couette cell that an equilibrium (Green-Kubo) run has no use for
_COUETTE_ONLY = (("--export", "export"), ("--accept", "accept"), ("--tolerance", "tolerance"),
                 ("--duration", "duration"), ("--gap", "gap"), ("--wall-speed", "wall_speed"))


def _refuse_couette_options(args, fw) -> None:
    """``--method greenkubo`` runs no Couette cell: an option only that cell reads is refused, not dropped."""
    if fw is None:
        raise InputError("--method greenkubo needs one framework (dpd, sph, ...), not a layered scene")
    given = [flag for flag, dest in _COUETTE_ONLY if getattr(args, dest, None) is not None]
    given += ["--" + k.replace("_", "-") for k in fw.consume_user_options(args)]
    if given:
        raise InputError(f"{', '.join(given)} {'belongs' if len(given) == 1 else 'belong'} to the Couette viscometer; "
                         "--method greenkubo runs equilibrium "
                         "replicas and has no such option (see 'multiscale greenkubo --help')")


def _cmd_viscometer(args) -> int:
    from multiscale import registry
    from multiscale.cli import print_json
    from multiscale.viscometer import Viscometer

    from multiscale import timestep

    timestep.set_memory_budget(args.max_memory * 1e9 if getattr(args, "max_memory", None) else None)
    layered = args.framework == "layered"
    fw = None if layered else registry.get(args.framework)
    if fw is not None:
        _apply_run_table(args, fw)
    args.seed = 1 if args.seed is None else args.seed
    args.preset = "quick" if args.preset is None else args.preset
    if getattr(args, "method", "couette") == "greenkubo":
        _refuse_couette_options(args, fw)
        return _cmd_greenkubo(args)
    if layered:  # a scene of two regions, not one framework (multiscale.coupling)
        from multiscale.coupling.cli import run_layered

        return run_layered(args)
    if any(getattr(args, k, None) for k in ("lower", "upper", "lower_options", "upper_options")):
        raise InputError("--lower/--upper (and their --*-options) belong to 'multiscale viscometer layered'; a "
                         "single-framework cell takes --fluid")
    for flag, target in (("--out", args.out), ("--export", args.export)):
        if target and Path(target).exists() and not Path(target).is_dir():
            raise InputError(f"{flag} {target} is an existing file, not a directory; give a directory path")
    cell = fw.consume_user_options(args)
    enc = _encoded_from_args(args)
    visc = Viscometer(enc, gap=args.gap, wall_speed=args.wall_speed, preset=args.preset, seed=args.seed,
                      np=args.np, tolerance=args.tolerance, duration=args.duration, dt=args.dt,
                      max_wall_time=export_budget(args), progress=show_progress(args),
                      **({"accept": args.accept} if args.accept is not None else {}), **cell)
    # --- outputs checked before anything runs or is written (multiscale.outputs; --force replaces)
    if args.out:
        visc.output_set(args.out, force=args.force, inputs=[args.params] if args.params else []).check()
    # ---
    if export_deck(visc, args):
        return 0
    if not args.json:  # the plan, before starting: every criterion, the limiting one, the predicted cost
        print(f"plan: {visc.setup.plan.describe()}", flush=True)
        for w in enc.warnings:
            print(f"  warning: {w}", flush=True)
    res = visc.run(out=args.out or None, force=args.force)
    if args.json:
        print_json(res.as_dict())
    else:
        _print_result(res, visc)
    return 0


def _add_framework_options(p) -> None:
    """Every registered framework's cell options (its ``add_user_options``), in one group per framework; an option
    several frameworks take is listed once, in its own group, naming each of them with its unit."""
    from multiscale import registry
    from multiscale.frameworks.base import _cli_converter

    owners: dict[str, list] = {}
    for name in registry.names():
        for key, spec in registry.get(name).CELL_OPTIONS.items():
            owners.setdefault(key, []).append((name, spec))
    shared = {k: v for k, v in owners.items() if len(v) > 1}
    if shared:
        g = p.add_argument_group("cell options of several frameworks (each checks its own bounds)")
        for key, specs in shared.items():
            first = specs[0][1]
            flag = "--" + key.replace("_", "-")
            names = [n for n, _ in specs]
            units = (f"{first.unit}; {', '.join(names)}" if len({s.unit for _, s in specs}) == 1
                     else "; ".join(f"{n}: {s.unit}" for n, s in specs))
            kw: dict = {"dest": key, "default": None, "help": f"{first.doc} ({units})".replace("%", "%%")}
            if first.kind is bool:
                kw.update(action="store_const", const=True)
            else:
                same = all((s.kind, s.low, s.high, s.choices) == (first.kind, first.low, first.high, first.choices)
                           for _, s in specs)
                kw.update(type=_cli_converter(flag, first) if same else _number(flag), metavar=key.upper())
            g.add_argument(flag, **kw)
    for name in registry.names():
        fw = registry.get(name)
        if any(k not in shared for k in fw.CELL_OPTIONS):
            fw.add_user_options(p.add_argument_group(f"{name} cell options"))


def _number(flag: str):
    """A number as typed (the framework that runs checks its bounds: consume_user_options)."""
    import argparse

    def conv(text):
        try:
            return int(text) if text.strip().lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be a number, got {text[:40]!r}") from None

    return conv


def add_subcommands(sub) -> None:
    from multiscale.cli import _add_fluid_args

    p = sub.add_parser("viscometer", help="run the virtual Couette viscometer on an encoded fluid")
    p.add_argument("framework")
    _add_fluid_args(p, with_params=True)
    p.add_argument("--preset", default=None, help="preset of the framework's cell (quick, reference, ...; default quick)")
    p.add_argument("--gap", type=_positive("--gap"), help="wall distance d (m for sph, rc for dpd)")
    p.add_argument("--wall-speed", dest="wall_speed", type=_positive("--wall-speed"), help="U0 (m/s; rc/tau for dpd)")
    p.add_argument("--np", type=_positive_int("--np"), default=1, help="MPI ranks per run (mpiexec -n N)")
    p.add_argument("--seed", type=_positive_int("--seed"), default=None, help="default 1")
    p.add_argument("--accept", type=_positive("--accept"), help="relative error against the target accepted as a pass "
                   "(default 0.05)")
    p.add_argument("--tolerance", type=_positive("--tolerance"), default=None,
                   help="relative stderr of nu_fit to stop at / call converged (sph 0.02, dpd 0.05)")
    p.add_argument("--duration", type=_positive("--duration"), help="measured stage length in Fourier numbers")
    p.add_argument("--dt", type=_positive("--dt"), help="force the time step (the planner's is reported)")
    p.add_argument("--max-wall-time", dest="max_wall_time", type=_positive("--max-wall-time"),
                   help="refuse runs predicted to take longer (s)")
    p.add_argument("--out", metavar="DIR", help="write viscometer.h5 and viscometer.png here")
    p.add_argument("--export", metavar="DIR", help="write in.lammps (+ data) for plain lmp -in; with --out the run follows, without it nothing runs")
    p.add_argument("--force", action="store_true",
                   help="replace results (--out) or a deck (--export) already in the directory (default: keep them)")
    p.add_argument("--max-memory", dest="max_memory", type=_positive("--max-memory"), metavar="GB",
                   help="refuse runs predicted to need more memory (default: half of this machine's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--method", choices=("couette", "greenkubo"), default="couette",
                   help="couette (start-up flow, default) or greenkubo (equilibrium stress autocorrelation)")
    p.add_argument("--json", action="store_true")
    _add_framework_options(p)
    from multiscale.coupling.cli import add_arguments as _layered_arguments

    _layered_arguments(p)
    p.set_defaults(handler=_cmd_viscometer)

    g = sub.add_parser("greenkubo", help="Green-Kubo viscosity and self-diffusion from equilibrium replicas")
    g.add_argument("framework")
    _add_fluid_args(g, with_params=True)
    g.add_argument("--preset", choices=("quick", "reference"), default="quick")
    g.add_argument("--sample-time", "--duration", dest="duration_time", type=_positive("--sample-time"),
                   help="sampled time per replica, in the framework's time unit (tau for dpd); --duration is the "
                        "old spelling (in the viscometer, --duration is a Fourier number)")
    g.add_argument("--replicas", type=_positive_int("--replicas"))
    g.add_argument("--box", type=_positive("--box"), help="cubic box edge (framework length unit)")
    g.add_argument("--dt", type=_positive("--dt"))
    g.add_argument("--np", type=_positive_int("--np"), default=1)
    g.add_argument("--seed", type=_positive_int("--seed"), default=1)
    g.add_argument("--max-wall-time", dest="max_wall_time", type=_positive("--max-wall-time"))
    g.add_argument("--gap", type=_positive("--gap"), help=argparse_suppress())
    g.add_argument("--wall-speed", dest="wall_speed", type=_positive("--wall-speed"), help=argparse_suppress())
    g.add_argument("--out", metavar="DIR")
    g.add_argument("--quiet", action="store_true")
    g.add_argument("--json", action="store_true")
    g.set_defaults(handler=_cmd_greenkubo)
