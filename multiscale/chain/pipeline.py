"""The three-scale chain: molecular trajectory -> DPD fluid (checked on its own trajectory) -> SPH fluid.

Stages (each one HDF5 file whose provenance holds the sha256 of the file of the stage it came
from, so the chain can be followed back to the input trajectory):

1. ``md_input.h5`` -- S(0), Gamma, partial molar volumes, D_self, Darken, D_Fick of the
   trajectory (:func:`.measure.measure`); parent: the topology and trajectory files.
2. ``dpd_calibration.h5`` -- first-guess DPD parameters (:mod:`.mapping`), the iterates
   (:func:`.calibrate.calibrate`), the accepted fluid's S(0), Gamma and D measured with the
   same classes, and the time map; parent: ``md_input.h5``.
3. ``dpd_viscometer.h5`` -- the DPD fluid in the DPD viscometer (public API: ``generic(...,
   framework=registry.DEFAULT_THERMAL_FRAMEWORK)`` + :class:`~multiscale.viscometer.Viscometer`), nu in rc²/tau and in m²/s
   through the time map; parent: ``dpd_calibration.h5``.
4. ``sph_viscometer.h5`` -- an SPH encoding of that viscosity read back in the SPH viscometer;
   parent: ``dpd_viscometer.h5``.

A binary DPD mixture enters the (one-species) DPD viscometer as its one-fluid equivalent,
:math:`a = \\sum_{ij} x_ix_ja_{ij}` (the mean-field repulsion of the mixture, the same
Groot-Warren pressure); with :math:`\\Delta a` of a few kT/rc its viscosity differs from the
mixture's by the small change of a.

Units: the input trajectory's (nm, ps for GROMACS), DPD reduced (rc, tau, kT), SPH SI;
``units`` in the result names each.
"""

from __future__ import annotations

import hashlib
import math
import time
from pathlib import Path

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["ChainOptions", "plan_text", "run_chain", "OUTPUT_NAMES", "sha256"]

OUTPUT_NAMES = ("md_input.h5", "dpd_calibration.h5", "dpd_viscometer.h5", "sph_viscometer.h5", "chain.json",
                "structure.png", "msd.png", "viscometer_profiles.png")


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class ChainOptions:
    """Options of the chain (see ``multiscale chain --help``); validated on construction."""

    def __init__(self, n_m=1.0, map_time="diffusion", by="residues", density=3.0, friction=4.5, n_beads=1500,
                 t_sample=300.0, t_frame=1.0, tol_s0=0.05, tol_gamma=0.10, max_iterations=4, nu_real=1.0e-6,
                 particle_mass_amu=72.0, temperature=300.0, sph_framework=None, mixture=False, seed=1,
                 dpd_replicas=1, max_segments=4, confidence=1.5, max_total_segments=10):
        if map_time not in ("diffusion", "viscosity"):
            raise ParameterError(f"--map-time {map_time!r}: use diffusion or viscosity")
        if by not in ("atoms", "residues"):
            raise ParameterError(f"--by {by!r}: use atoms or residues")
        for name, v in (("--n-m", n_m), ("--nu-real", nu_real), ("--particle-mass", particle_mass_amu),
                        ("--temperature", temperature), ("--dpd-time", t_sample), ("--friction", friction),
                        ("--dpd-frame", t_frame)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be a positive number, got {v!r}")
        for name, v in (("--dpd-segments", max_segments), ("--max-iterations", max_iterations)):
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise ParameterError(f"{name} must be a positive integer, got {v!r}")
        if not (isinstance(confidence, (int, float)) and math.isfinite(confidence) and confidence >= 0):
            raise ParameterError(f"--confidence must be a number >= 0, got {confidence!r}")
        if int(n_beads) < 500:
            raise ParameterError(f"--dpd-beads {n_beads}: use at least 500 beads (half-box KB integrals)")
        self.__dict__.update(n_m=float(n_m), map_time=map_time, by=by, density=float(density),
                             friction=float(friction), n_beads=int(n_beads), t_sample=float(t_sample),
                             t_frame=float(t_frame),
                             tol_s0=float(tol_s0), tol_gamma=float(tol_gamma), max_iterations=int(max_iterations),
                             nu_real=float(nu_real), particle_mass_amu=float(particle_mass_amu),
                             temperature=float(temperature), sph_framework=sph_framework or _default_framework(), mixture=bool(mixture),
                             seed=int(seed), dpd_replicas=int(dpd_replicas), max_segments=int(max_segments),
                             confidence=float(confidence), max_total_segments=int(max_total_segments))

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def plan_text(topology, trajectory, selections, o: ChainOptions) -> str:
    """What the chain will do, printed before it starts."""
    two = len(selections) == 2
    lines = [f"chain plan: {topology} + {trajectory}, species {', '.join(selections)} (by {o.by})",
             f"  1 input: KirkwoodBuff -> S(0){', Gamma, partial molar volumes' if two else ''}; MSD -> D_self"
             f"{'; Darken x Gamma -> D_Fick' if two else ''}",
             f"  2 DPD: a_ii from S(0) at N_m = {o.n_m:g}{', a_12 from chi(Gamma)' if two else ''}; "
             f"{o.n_beads} beads, rho = {o.density:g}, boxes of {o.t_sample:g} tau sampled every {o.t_frame:g} tau, "
             f"up to {o.max_segments} pooled per iterate and {o.max_iterations} iterates until S(0) within "
             f"{100 * o.tol_s0:g} %{f' and Gamma within {100 * o.tol_gamma:g} %' if two else ''} "
             f"by {o.confidence:g} standard errors; time map by {o.map_time}",
             f"  3 DPD viscometer (Lees-Edwards, {o.dpd_replicas} replica) -> nu in rc^2/tau and m^2/s",
             f"  4 SPH ({o.sph_framework}) encoding of that nu, read back in the SPH viscometer"]
    return "\n".join(lines)


def _stage_bar(total, desc, enabled):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, leave=True, dynamic_ncols=True)


def run_chain(topology, trajectory, selections, names=None, options: ChainOptions | None = None, out=None,
              progress=False, log=print, workdir=None, force=False) -> dict:
    """Run the whole chain; with *out*, write the stage files (checked before the run).

    Returns
    -------
    dict
        The JSON result (keys in ``docs/chain.md``), plus ``_figures`` data (not serialised).
    """
    import tempfile

    from multiscale.analysis.io import load_universe, select
    from multiscale.analysis.units import resolve_units, si_factors
    from multiscale.chain import mapping
    from multiscale.frameworks.dpd_mixture import DPDBox
    from multiscale.chain.measure import add_diffusion, measure

    o = options or ChainOptions()
    selections = list(selections or [])
    if len(selections) not in (1, 2):
        raise ParameterError(f"give one or two --select (got {len(selections)})")
    if o.mixture and len(selections) != 2:
        raise ParameterError("--mixture asks for Gamma, which needs two species: give a second --select "
                             "(or drop --mixture for a one-species fluid)")
    outs = None
    if out is not None:
        from multiscale.outputs import OutputSet

        outs = OutputSet(out, OUTPUT_NAMES, inputs=[topology, trajectory], force=force).check()
    t0 = time.perf_counter()
    walls = {}
    u = load_universe(topology, trajectory)
    groups = [select(u, s) for s in selections]
    names = list(names) if names else list(selections)
    if log:
        log(plan_text(topology, trajectory, selections, o))
    # ---- stage 1: the molecular input
    t = time.perf_counter()
    md = measure(groups, names=names, by=o.by, diffusion=False, verbose=progress,
                 kbi_options={"center": "geometry"} if o.by == "residues" else None)
    add_diffusion(md, groups, verbose=progress)
    walls["input"] = time.perf_counter() - t
    un = resolve_units(u)
    m_per, s_per = si_factors(un)
    two = len(groups) == 2
    if log:
        log(f"stage 1 input: S(0) = {md['s0']:.4g} ± {md['s0_err']:.2g}"
            + (f", Gamma = {md['gamma']:.4g} ± {md['gamma_err']:.2g}" if two else "")
            + f", D_self = {', '.join(f'{v:.3g}' for v in md['D_self_si'])} m^2/s ({walls['input']:.0f} s)")
    # ---- stage 2: DPD parameters and their check
    t = time.perf_counter()
    first = mapping.dpd_parameters(md["s0"], md.get("gamma"), md["x"][0] if two else None, n_m=o.n_m,
                                   rho=o.density, friction=o.friction)
    rc_user = mapping.length_unit(md["density"], o.n_m, o.density)          # trajectory length unit
    rc_m = rc_user * m_per
    box = DPDBox(a=first["a"], x=md["x"], gamma=o.friction, n_beads=o.n_beads, rho=o.density,
                 t_sample=o.t_sample, t_frame=o.t_frame, seed=o.seed)
    base = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="multiscale-chain-"))
    try:
        return _dpd_and_sph(md, groups, names, o, first, box, base, rc_user, rc_m, m_per, s_per, un, two, walls, t0,
                            outs, topology, trajectory, progress, log)
    finally:
        if workdir is None:
            import shutil

            shutil.rmtree(base, ignore_errors=True)


def _dpd_and_sph(md, groups, names, o, first, box, base, rc_user, rc_m, m_per, s_per, un, two, walls, t0, outs,
                 topology, trajectory, progress, log) -> dict:
    """Stages 2-4 of :func:`run_chain` (DPD iterates, DPD viscometer, SPH) and the result."""
    from multiscale.chain import mapping
    from multiscale.chain.calibrate import calibrate
    from multiscale.chain.measure import add_diffusion

    t = time.perf_counter()
    bar = _stage_bar(o.max_iterations, "DPD iterates", progress)
    cal = calibrate(first, box, tol_s0=o.tol_s0, tol_gamma=o.tol_gamma, max_iterations=o.max_iterations,
                    workdir=base, progress=(lambda k: bar.update(1)) if bar else None, log=log,
                    kbi_step=max(1, int(round(2.0 / o.t_frame))), max_segments=o.max_segments,
                    confidence=o.confidence, max_total_segments=o.max_total_segments)
    if bar:
        bar.close()
    run = cal["run"]
    dgroups = [run.universe.select_atoms(f"type {k + 1}") for k in range(len(groups))]
    dm = cal["measured"]
    add_diffusion(dm, dgroups, verbose=progress)
    walls["dpd_calibration"] = time.perf_counter() - t
    # ---- stage 3: DPD viscometer
    t = time.perf_counter()
    import multiscale as ms
    from multiscale.viscometer import Viscometer

    p = cal["params"]
    x = np.asarray(md["x"])
    a_eff = float(x @ np.asarray(p["a"]) @ x)
    from multiscale import registry

    enc_dpd = ms.generic(params={"a": a_eff, "gamma": p["gamma"], "density": p["density"]},
                         framework=registry.DEFAULT_THERMAL_FRAMEWORK)
    vkw = dict(seed=o.seed, replicas=o.dpd_replicas, progress=progress, workdir=base / "dpd_viscometer")
    try:
        visc = Viscometer(enc_dpd, **vkw)
    except ParameterError as exc:
        if "Mach" not in str(exc):
            raise
        # a soft fluid (small a): the preset's velocity jump is too fast for its sound speed
        # c^2 = kT/m + 2 alpha a rho (Groot-Warren EOS); shear at Mach 0.25 instead
        c_sound = math.sqrt(1.0 + 2.0 * mapping.EOS_ALPHA * a_eff * p["density"])
        visc = Viscometer(enc_dpd, wall_speed=0.5 * c_sound, **vkw)
    vres_dpd = visc.run()
    nu_red = float(vres_dpd.nu_fit)
    nu_red_err = float(vres_dpd.nu_fit_stderr)
    walls["dpd_viscometer"] = time.perf_counter() - t
    # time map
    if o.map_time == "diffusion":
        tau = mapping.time_unit("diffusion", rc_m, D_dpd=dm["D_MS"], D_md_si=md["D_MS_si"])
        time_map = "diffusion: tau = D_MS,dpd rc^2 / D_MS,input (Darken D_MS; D_self for one species)"
    else:
        tau = mapping.time_unit("viscosity", rc_m, nu_dpd=nu_red, nu_real=o.nu_real)
        time_map = f"viscosity: tau = nu_dpd rc^2 / nu_real, nu_real = {o.nu_real:g} m^2/s"
    to_si = rc_m ** 2 / tau
    nu_dpd_si = nu_red * to_si
    # ---- stage 4: SPH
    t = time.perf_counter()
    from multiscale.chain.handoff import sph_readback

    n_md_si = md["density"] / m_per ** 3
    mass_density = n_md_si * o.particle_mass_amu * 1.66053906660e-27
    sph = sph_readback(nu_dpd_si, mass_density, framework=o.sph_framework, seed=o.seed, progress=progress,
                       workdir=base / "sph_viscometer")
    walls["sph_viscometer"] = time.perf_counter() - t
    walls["total"] = time.perf_counter() - t0
    D_dpd_si = [v * to_si for v in dm["D_self"]]
    res = {
        "s0_input": md["s0"], "s0_input_err": md["s0_err"], "s0_target": first["s0_target"],
        "s0_dpd": dm["s0"], "s0_dpd_err": dm["s0_err"],
        "D_self_input": md["D_self_si"], "D_self_input_err": [v * m_per ** 2 / s_per for v in md["D_self_err"]],
        "D_self_dpd": D_dpd_si, "D_self_dpd_err": [v * to_si for v in dm["D_self_err"]],
        "D_self_dpd_reduced": dm["D_self"],
        "D_fick_input": md["D_fick_si"], "D_fick_input_err": md["D_fick_err_si"],
        "D_fick_dpd": dm["D_fick"] * to_si, "D_fick_dpd_err": dm["D_fick_err"] * to_si,
        "dpd_params": {**p, "a_viscometer": a_eff}, "dpd_first_guess": {k: v for k, v in first.items()},
        "iterations": cal["iterations"], "converged": cal["converged"], "accepted_iteration": cal["best"],
        "time_map": o.map_time, "time_map_relation": time_map, "tau_s": tau, "rc_m": rc_m,
        "rc_input_unit": rc_user, "nu_dpd_reduced": nu_red, "nu_dpd_reduced_err": nu_red_err,
        "nu_dpd_si": nu_dpd_si, "nu_dpd_si_err": nu_red_err * to_si,
        "nu_sph": sph["nu"], "nu_sph_err": sph["nu_err"], "nu_sph_error": sph["nu"] / nu_dpd_si - 1.0,
        "sph_params": sph["params"], "sph_framework": o.sph_framework, "sph_cell": sph["cell"],
        "mass_density": mass_density,
        "natural_gamma": mapping.natural_gamma(md["D_MS_si"], rc_m, o.n_m * o.particle_mass_amu * 1.66053906660e-27,
                                               o.temperature, o.density),
        "species": names, "counts_input": md["counts"], "x": md["x"],
        "partial_molar_volumes_input": md.get("partial_molar_volumes"),
        "wall_time": walls, "options": o.as_dict(),
        "units": {"s0_input": "1", "s0_dpd": "1", "gamma_input": "1", "gamma_dpd": "1",
                  "D_self_input": "m^2/s", "D_self_dpd": "m^2/s", "D_fick_input": "m^2/s", "D_fick_dpd": "m^2/s",
                  "D_self_dpd_reduced": "rc^2/tau", "dpd_params": "reduced (a: kT/rc, gamma: m/tau, density: rc^-3)",
                  "tau_s": "s", "rc_m": "m", "rc_input_unit": un.length, "nu_dpd_reduced": "rc^2/tau",
                  "nu_dpd_si": "m^2/s", "nu_sph": "m^2/s", "sph_params": "SI", "mass_density": "kg/m^3",
                  "natural_gamma": "m/tau", "partial_molar_volumes_input": f"{un.length}^3", "wall_time": "s"},
    }
    if two:
        res.update(gamma_input=md["gamma"], gamma_input_err=md["gamma_err"], gamma_dpd=dm["gamma"],
                   gamma_dpd_err=dm["gamma_err"], chi=first["chi"])
    res["_stages"] = {"md": md, "meso": dm, "meso_viscometer": vres_dpd, "continuum_viscometer": sph["result"],
                      "cal": cal, "rc_user": rc_user, "tau": tau, "to_si": to_si, "m_per": m_per, "s_per": s_per,
                      "topology": str(topology), "trajectory": str(trajectory)}
    if outs is not None:
        from multiscale.chain.files import write_stages

        res["outputs"] = [str(pth) for pth in outs.save(lambda d: write_stages(d, res), what="the chain result",
                                                        result=res)]
    return res


def _default_framework() -> str:
    from multiscale import registry

    return registry.DEFAULT_FRAMEWORK
