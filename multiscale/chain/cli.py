"""``multiscale chain``: trajectory -> DPD fluid checked on its own trajectory -> SPH fluid in the viscometer."""

from __future__ import annotations

import json
import sys

__all__ = ["add_subcommands"]


def add_subcommands(sub) -> None:
    p = sub.add_parser("chain", help="Martini (any MD) trajectory -> DPD parameters checked on a DPD run -> "
                                     "SPH fluid validated in the viscometer")
    p.add_argument("topology")
    p.add_argument("trajectory")
    p.add_argument("--select", action="append", required=True, metavar="SEL",
                   help="MDAnalysis selection of a species (once for a fluid, twice for a binary)")
    p.add_argument("--names", default=None, help="comma-separated species names")
    p.add_argument("--by", choices=("atoms", "residues"), default="residues",
                   help="KB particles: atoms or residue centres (default residues)")
    p.add_argument("--n-m", dest="n_m", type=float, default=1.0,
                   help="input particles per DPD bead (coarse-graining level, default 1)")
    p.add_argument("--map-time", dest="map_time", choices=("diffusion", "viscosity"), default="diffusion")
    p.add_argument("--nu-real", dest="nu_real", type=float, default=1.0e-6,
                   help="real kinematic viscosity (m^2/s) of the viscosity time map (default water, 1e-6)")
    p.add_argument("--mixture", action="store_true", help="require a binary (Gamma): refuse one species")
    p.add_argument("--friction", type=float, default=4.5, help="DPD gamma (m/tau, default 4.5)")
    p.add_argument("--dpd-beads", dest="n_beads", type=int, default=1500, help="beads in the DPD box (default 1500)")
    p.add_argument("--dpd-time", dest="t_sample", type=float, default=300.0,
                   help="sampled time per DPD box (a segment of an iterate; tau, default 300)")
    p.add_argument("--dpd-segments", dest="max_segments", type=int, default=4,
                   help="independent boxes pooled at most per iterate until S(0) and Gamma are decided (default 4)")
    p.add_argument("--confidence", type=float, default=1.5,
                   help="margin of the stopping rule in standard errors: accept when |misfit| + z sigma <= tol "
                        "(default 1.5)")
    p.add_argument("--dpd-frame", dest="t_frame", type=float, default=1.0,
                   help="time between DPD frames (tau; the KB integrals use one frame per 2 tau)")
    p.add_argument("--max-iterations", dest="max_iterations", type=int, default=4)
    p.add_argument("--particle-mass", dest="particle_mass_amu", type=float, default=72.0,
                   help="mass of one input particle in amu (default a Martini bead, 72) for the SPH density")
    p.add_argument("--sph-framework", dest="sph_framework", default=None,
                   help="framework of the continuum stage (default: the registry's default)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", metavar="DIR", default=None, help="directory for the stage files")
    p.add_argument("--force", action="store_true", help="replace an earlier chain result in --out")
    p.set_defaults(handler=_cmd_chain)


def _cmd_chain(args) -> int:
    from multiscale.chain.files import public
    from multiscale.chain.pipeline import ChainOptions, run_chain
    from multiscale.errors import ParameterError
    from multiscale.progress import show_progress

    if len(args.select) > 2:
        raise ParameterError(f"give one or two --select, not {len(args.select)}")
    if args.mixture and len(args.select) != 2:
        raise ParameterError("--mixture asks for Gamma, which needs two species: add a second --select")
    names = args.names.split(",") if args.names else None
    if names is not None and len(names) != len(args.select):
        raise ParameterError("--names needs one name per --select")
    o = ChainOptions(n_m=args.n_m, map_time=args.map_time, by=args.by, friction=args.friction,
                     n_beads=args.n_beads, t_sample=args.t_sample, t_frame=args.t_frame, max_iterations=args.max_iterations,
                     nu_real=args.nu_real, particle_mass_amu=args.particle_mass_amu,
                     sph_framework=args.sph_framework, mixture=args.mixture, seed=args.seed,
                     max_segments=args.max_segments, confidence=args.confidence)
    log = (lambda s: print(s, file=sys.stderr)) if args.json else print
    res = run_chain(args.topology, args.trajectory, args.select, names=names, options=o, out=args.out,
                    progress=show_progress(args), log=log, force=args.force)
    pub = public(res)
    if args.json:
        print(json.dumps(pub, indent=1))
    else:
        print(_summary(pub))
    return 0


def _summary(r: dict) -> str:
    lines = [f"S(0): input {r['s0_input']:.4g} ± {r['s0_input_err']:.2g}, target {r['s0_target']:.4g}, "
             f"DPD {r['s0_dpd']:.4g} ± {r['s0_dpd_err']:.2g}"]
    if "gamma_input" in r:
        lines.append(f"Gamma: input {r['gamma_input']:.4g} ± {r['gamma_input_err']:.2g}, DPD {r['gamma_dpd']:.4g} "
                     f"± {r['gamma_dpd_err']:.2g}")
    lines += [f"D_Fick (m^2/s): input {r['D_fick_input']:.3e}, DPD {r['D_fick_dpd']:.3e} (time map: "
              f"{r['time_map_relation']}; tau = {r['tau_s']:.3e} s, rc = {r['rc_m']:.3e} m)",
              f"DPD params: {r['dpd_params']}", f"iterations: {len(r['iterations'])}, converged {r['converged']}",
              f"nu: DPD {r['nu_dpd_reduced']:.4g} rc^2/tau = {r['nu_dpd_si']:.4e} m^2/s; SPH reads back "
              f"{r['nu_sph']:.4e} ({100 * r['nu_sph_error']:+.1f} %)",
              f"wall time: {r['wall_time']}"]
    return "\n".join(lines)
