"""``multiscale viscometer layered --lower FRAMEWORK:FLUID --upper FRAMEWORK:FLUID``: the layered cell from the shell.

``FLUID`` is a name from ``forcefields/fluids.toml`` or an inline
``density=RHO,viscosity=NU`` (kg/m^3, m^2/s).  The viscometer's usual
``--preset``, ``--seed``, ``--replicas``, ``--np``, ``--dt``, ``--duration``,
``--max-wall-time``, ``--reversals``, ``--out``, ``--export`` and ``--json`` apply; ``--lower-options`` /
``--upper-options KEY=VALUE,...`` set a region's options, which its framework declares and checks
(``Framework.REGION_OPTIONS``: ``viscosity=newtonian`` for an SPH layer, ``a=...,gamma=...`` for DPD).
"""

from __future__ import annotations

from pathlib import Path

from multiscale.errors import InputError, shorten

__all__ = ["add_arguments", "parse_layer", "run_layered"]


def add_arguments(parser) -> None:
    """The layered cell's flags on the ``viscometer`` parser (used with FRAMEWORK = layered)."""
    p = parser.add_argument_group(
        "layered cell (multiscale viscometer layered)",
        "a DPD layer and an SPH layer in one Couette cell; it also takes --preset, --replicas, --reversals, --accept, "
        "--duration, --dt, --np, --seed, --max-wall-time, --out, --export, --json (docs/coupling.md)")
    p.add_argument("--lower", metavar="FRAMEWORK:FLUID", help="layered: the layer on the wall at rest (e.g. dpd:water)")
    p.add_argument("--upper", metavar="FRAMEWORK:FLUID", help="layered: the layer under the moving wall (e.g. sph:water)")
    p.add_argument("--split", type=float, default=0.5, help="layered: lower-layer thickness / gap (default 0.5)")
    p.add_argument("--lower-options", metavar="KEY=VALUE,...", default=None,
                   help="layered: options of the lower region, checked by its framework (e.g. a=5,gamma=60 for dpd)")
    p.add_argument("--upper-options", metavar="KEY=VALUE,...", default=None,
                   help="layered: options of the upper region, checked by its framework (e.g. viscosity=newtonian "
                        "for sph)")


def parse_layer(text: str | None, flag: str):
    """``FRAMEWORK:FLUID`` -> EncodedFluid (InputError naming the flag on bad input)."""
    from multiscale import registry
    from multiscale.errors import Error
    from multiscale.fluid import Fluid, load_fluid
    from multiscale.generic import generic
    from multiscale.lists import parse_pairs

    example = "dpd:water" if flag == "--lower" else "sph:water or sph:density=997,viscosity=5e-6"
    if not text:
        raise InputError(f"viscometer layered needs {flag} FRAMEWORK:FLUID (e.g. {flag} {example})")
    if ":" not in text:
        raise InputError(f"{flag} needs FRAMEWORK:FLUID (e.g. {flag} {example}), got {shorten(repr(text), 60)}")
    fw, fluid_spec = text.split(":", 1)
    if fw not in registry.names():
        raise InputError(f"{flag} {text}: unknown framework {fw!r}; use one of: {', '.join(registry.names())}")
    kv = None
    if "=" in fluid_spec:
        try:
            kv = parse_pairs(fluid_spec, f"{flag} {fw}:", example="density=RHO,viscosity=NU")
        except Error as exc:
            raise InputError(str(exc).splitlines()[0]) from None
        if set(kv) - {"density", "viscosity", "name"} or not {"density", "viscosity"} <= set(kv):
            raise InputError(f"{flag} {text}: an inline fluid is density=RHO,viscosity=NU (kg/m^3, m^2/s)")
    if kv is not None:
        try:
            rho, nu = float(kv["density"]), float(kv["viscosity"])
        except ValueError:
            raise InputError(f"{flag} {text}: density and viscosity must be numbers") from None
    try:
        if kv is not None:
            fluid = Fluid(name=kv.get("name", "custom"), density=rho, kinematic_viscosity=nu)
        else:
            fluid = load_fluid(fluid_spec)
        return generic(fluid, framework=fw)
    except Error as exc:   # an unknown fluid, a negative viscosity, ...: the checker's own words, for this flag
        why = str(exc).splitlines()[0]
        raise InputError(f"{flag} {shorten(text, 60)}: {why}") from None


#: viscometer flags a layered cell sets itself (its preset and regions): refused, not dropped
_CELL_SET = (("--gap", "gap"), ("--wall-speed", "wall_speed"), ("--tolerance", "tolerance"))
#: single-framework cell options the layered cell reads too
_SHARED = ("reversals", "replicas")


def refuse_single_cell_options(args) -> None:
    """A flag of a single-framework cell that the layered cell does not read is an error, never ignored."""
    from multiscale import registry

    given = [flag for flag, dest in _CELL_SET if getattr(args, dest, None) is not None]
    for name in registry.names():
        given += ["--" + k.replace("_", "-") for k in getattr(registry.get(name), "CELL_OPTIONS", {})
                  if k not in _SHARED and getattr(args, k, None) not in (None, False)]
    if given:
        given = list(dict.fromkeys(given))
        raise InputError(f"{', '.join(given)} {'is an option' if len(given) == 1 else 'are options'} of a "
                         "single-framework cell; the layered cell takes its regions' options as "
                         "--lower-options / --upper-options KEY=VALUE,...")


def region_options_from(args) -> dict:
    """``--lower-options`` / ``--upper-options`` as ``{"lower": {...}, "upper": {...}}`` (text values: each
    region's framework converts and checks them, ``Framework.region_options``)."""
    from multiscale.lists import parse_pairs

    out = {}
    for key in ("lower", "upper"):
        text = getattr(args, f"{key}_options", None)
        if text is not None:
            out[key] = parse_pairs(text, f"--{key}-options", example="viscosity=newtonian")
    return out


def run_layered(args) -> int:
    """Handler of ``multiscale viscometer layered``."""
    from multiscale.cli import print_json
    from multiscale.coupling.viscometer import LayeredViscometer
    from multiscale.progress import show_progress
    from multiscale.viscometer.summary import export_budget, export_deck, print_notes_and_outputs

    for flag, target in (("--out", args.out), ("--export", args.export)):
        if target and Path(target).exists() and not Path(target).is_dir():
            raise InputError(f"{flag} {target} is an existing file, not a directory; give a directory path")
    if getattr(args, "fluid", None) or getattr(args, "params", None):
        raise InputError("viscometer layered takes --lower FRAMEWORK:FLUID --upper FRAMEWORK:FLUID, not --fluid/--params")
    refuse_single_cell_options(args)
    lower, upper = parse_layer(args.lower, "--lower"), parse_layer(args.upper, "--upper")
    region_options = region_options_from(args)
    visc = LayeredViscometer(lower, upper, split=args.split, region_options=region_options, preset=args.preset,
                             seed=args.seed, np=args.np, duration=args.duration, dt=args.dt, max_wall_time=export_budget(args),
                             replicas=getattr(args, "replicas", None), reversals=getattr(args, "reversals", None),
                             accept=getattr(args, "accept", None), progress=show_progress(args))
    if export_deck(visc, args):
        return 0
    if not args.json:
        print(f"plan: {visc.setup.plan.describe()}", flush=True)
    res = visc.run(out=args.out or None, force=getattr(args, "force", False))
    if args.json:
        print_json(res.as_dict())
        return 0
    L = res.layered
    halves = visc.setup.info.get("half_periods", 1)
    print(f"layered viscometer: {res.extra['lower']} below, {res.extra['upper']} above; {len(visc.setup.seeds)} replica(s)"
          + (f" x {halves} half periods" if halves > 1 else "") + f" x {res.n_particles} particles, "
          f"{res.n_steps} steps of dt = {res.dt:.3g} s ({res.plan['limiting']}), {res.wall_time:.1f} s")
    print(f"  nu_fit = {res.nu_fit:.4g} ± {res.nu_fit_stderr:.2g} m^2/s (lower target {res.nu_target:.4g}), "
          f"nu_half = {res.nu_half:.4g}, transient RMS vs exact = {L.get('transient_rms', float('nan')):.3g} U0")
    nan = float("nan")
    print(f"  each layer's own fit (one factor per layer): lower {L.get('nu_fit_lower_ratio', nan):.3f} "
          f"± {L.get('nu_fit_lower_ratio_stderr', nan):.2g}, upper {L.get('nu_fit_upper_ratio', nan):.3f} "
          f"± {L.get('nu_fit_upper_ratio_stderr', nan):.2g} x its target")
    print(f"  interface u = {L.get('interface_velocity', float('nan')):.4g} U0 "
          f"(exact {L['interface_velocity_exact']:.4g}), slip = {L.get('interface_slip', float('nan')):.3g} U0, "
          f"slope ratio = {L.get('slope_ratio', float('nan')):.4g} (exact {L['slope_ratio_exact']:.4g})")
    print(f"  temperatures beyond 3 rc of the interface (/ kT of the thermal layer): lower "
          f"{L.get('temperature_lower', float('nan')):.4f}, upper {L.get('temperature_upper', float('nan')):.4f}; "
          f"interface mixing {L.get('interface_mixing', float('nan')):.3g} "
          f"({L.get('interface_mixing_first', float('nan')):.3g} at the start of the shear, "
          f"{L.get('interface_mixing_last', float('nan')):.3g} at its end)")
    print(f"  heat flow into the athermal layer (at rest): {L.get('heat_flow', float('nan')):.3g} "
          f"± {L.get('heat_flow_stderr', float('nan')):.2g} W per metre of depth")
    print_notes_and_outputs(res)
    return 0
