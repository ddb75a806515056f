"""The layered Couette cell: two regions owned by two frameworks, their cross terms, one SI scene.

Geometry (2D, periodic along x, rows at y = j h, j = 0..N, d = N h)::

    y = d + h/2   o   o   o   o     top wall row (type 4), moves at U0
    y = d          *   *   *   *    upper region (type 2): rows J..N
      ...
    y = (J-1/2) h  - - - - - - -    interface plane
      ...          +   +   +   +    lower region (type 1): rows 0..J-1
    y = 0          +   +   +   +
    y = -h/2      o   o   o   o     bottom wall row (type 3), at rest

Each region comes from its framework (``framework.region(enc, cell)``,
:mod:`multiscale.coupling.region`); this module only places them, picks the
scene-wide numbers (the pressure the thermal region sets and the athermal one
balances, the wall speed both accept, the smallest time step of all) and adds
the cross terms between the two kinds of particles, chosen by measurement
(docs/coupling.md): a dissipative DPD pair force between the kinds (friction
factor ``cross_gamma``, repulsion factor ``cross_a``) and, optionally, Hertz
contacts.  Pair terms of one style and arguments are merged into one
sub-style, every cross coefficient carries a comment, and pairs of types that
never meet are ``none`` (first, so they clear nothing).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

import numpy as np

from multiscale import registry, solutions
from multiscale._paths import forcefields_dir
from multiscale.coupling.region import Cell, Region
from multiscale.errors import ParameterError, UnknownNameError
from multiscale.scene import PairTerm, Part, Scene, Stage
from multiscale.solutions import CouetteSolution
from multiscale.timestep import plan
from multiscale.two_layer import TwoLayerCouette
from multiscale.watchdog import Limits

#: square-wave half periods per replica at most (each costs one ``duration``)
MAX_HALF_PERIODS = 64

__all__ = ["preset", "build_setup", "Layout", "two_layer_solution", "LOWER", "UPPER", "BOTTOM", "TOP"]

LOWER, UPPER, BOTTOM, TOP = 1, 2, 3, 4


def preset(name: str) -> dict:
    table = tomllib.loads((forcefields_dir() / "coupling" / "layered.toml").read_text())
    if name not in table or name == "defaults":
        raise UnknownNameError(f"unknown layered preset {name!r}; use one of: "
                               + ", ".join(k for k in table if k != "defaults"))
    out = {**table["defaults"], **table[name]}
    for key in {k for t in (table["defaults"], table[name]) for k, v in t.items() if isinstance(v, dict)}:
        # sub-tables (the interface, one per region's framework) merge key by key
        out[key] = {**table["defaults"].get(key, {}), **table[name].get(key, {})}
    return out


@dataclass(frozen=True)
class Layout:
    """Rows and planes of the cell (SI)."""

    spacing: float
    rows: int          # N: fluid rows 0..N
    interface_row: int  # J: first row of the upper region
    nx: int

    @property
    def gap(self) -> float:
        return self.rows * self.spacing

    @property
    def length(self) -> float:
        return self.nx * self.spacing

    @property
    def y_interface(self) -> float:
        return (self.interface_row - 0.5) * self.spacing

    @property
    def d1(self) -> float:
        return self.y_interface

    @property
    def d2(self) -> float:
        return self.gap - self.y_interface


def layout(gap: float, resolution: int, split: float, length_ratio: float) -> Layout:
    if not (isinstance(split, (int, float)) and not isinstance(split, bool) and 0 < split < 1):
        raise ParameterError(f"--split must be a fraction in (0, 1) (lower layer / gap), got {split!r}")
    N = int(resolution)
    J = int(math.floor(split * N + 1.0))
    if J < 5 or N + 1 - J < 5:
        raise ParameterError(f"split {split:g} leaves {J} rows below and {N + 1 - J} above the interface: each layer "
                             f"needs at least 5 of the {N + 1} rows (choose a split nearer 0.5)")
    return Layout(spacing=gap / N, rows=N, interface_row=J, nx=max(4, int(round(length_ratio * N))))


def two_layer_solution(model: TwoLayerCouette, nu_ref: float) -> CouetteSolution:
    """The exact two-layer start-up flow as a :class:`~multiscale.solutions.CouetteSolution`.

    ``t* = nu_ref t / d^2`` (nu_ref: the lower layer's viscosity) and ``y*`` from the moving wall, as the
    viscometer estimators expect; registered under a name unique to the cell so results find it again.
    """
    d = model.d

    def velocity(t_star, y_star):
        t = np.asarray(t_star, float) * d * d / nu_ref
        y = d * (1.0 - np.clip(np.asarray(y_star, float), 0.0, 1.0))
        return np.asarray(model.velocity(t, y)) / model.U0

    key = "two_layer:" + ",".join(f"{v:.6g}" for v in (model.d1, model.d2, model.rho1, model.nu1, model.rho2,
                                                        model.nu2, model.U0, nu_ref))
    sol = CouetteSolution(key, velocity, half_point=model.d2 / d, steady_fourier=model.steady_time * nu_ref / d ** 2,
                          y_label="y* (from the moving wall)",
                          description="start-up Couette flow of two layers (multiscale.two_layer), top wall at U0")
    return solutions.register(sol)


def _merge(terms: list[PairTerm]) -> list[PairTerm]:
    """One sub-style per (style, arguments); coefficients kept in order, origins joined."""
    out: dict[tuple, PairTerm] = {}
    for t in terms:
        key = (t.style, t.args)
        if key in out:
            out[key].coeffs.extend(t.coeffs)
            if t.origin and t.origin not in out[key].origin:
                out[key].origin += "; " + t.origin
        else:
            out[key] = PairTerm(t.style, t.args, list(t.coeffs), t.origin)
    styles = [k[0] for k in out]
    dup = {s for s in styles if styles.count(s) > 1}
    if dup:
        raise ParameterError(f"two regions need pair style {sorted(dup)[0]} with different global arguments; "
                             "one scene can hold only one instance of it")
    return list(out.values())


def _covered(terms: list[PairTerm]) -> set:
    pairs = set()
    for t in terms:
        for i, j, _ in t.coeffs:
            for a in _expand(i):
                for b in _expand(j):
                    pairs.add((min(a, b), max(a, b)))
    return pairs


def _expand(spec: str) -> list[int]:
    if "*" in spec:
        lo, hi = spec.split("*")
        return list(range(int(lo or 1), int(hi or TOP) + 1))
    return [int(spec)]


def cross_terms(lower: Region, upper: Region, coupling: dict) -> list[PairTerm]:
    """The interactions between the two kinds of particles (commented coefficients)."""
    fa, fg = float(coupling.get("cross_a", 1.0)), float(coupling.get("cross_gamma", 1.0))
    hertz = bool(coupling.get("hertz", False))
    terms = []
    thermal = [r for r in (lower, upper) if "dissipative" in r.interface]
    if thermal:
        th = thermal[0]
        other = upper if th is lower else lower
        p = th.interface["dissipative"]
        terms.append(PairTerm(p["style"], p["args"], [(
            str(min(lower.type, upper.type)), str(max(lower.type, upper.type)),
            f"{fa * p['a']:.10g} {fg * p['gamma']:.10g}  # cross term {th.group}-{other.group}: dissipative + random "
            f"pair force (gamma x {fg:g}: friction that carries momentum across; a x {fa:g}: repulsion that keeps "
            "the kinds apart; the random part heats the athermal side)")],
            origin=f"interface: DPD cross term a x {fa:g}, gamma x {fg:g}"))
    if hertz:
        offer = [r for r in (lower, upper) if "hertz" in r.interface]
        if not offer:
            raise ParameterError("coupling hertz = true needs a region with Hertz contacts (an SPH region)")
        E = offer[0].interface["hertz"]["E"]
        terms.append(PairTerm("smd/hertz", "1.0", [(
            str(min(lower.type, upper.type)), str(max(lower.type, upper.type)),
            f"{E:.6g}  # cross term: Hertz contacts, a hard core that stops particles crossing the interface")],
            origin=f"interface: Hertz contacts E = {E:.3g} Pa"))
    if not terms:
        raise ParameterError("no cross term between the two regions: neither offers a pair force the other can take")
    return terms


def _region(enc, cell: Cell, options: dict) -> Region:
    fw = registry.get(enc.framework)
    if not hasattr(fw, "region"):
        raise ParameterError(f"framework {enc.framework!r} cannot fill a region of a layered scene "
                             "(it has no region() method)")
    return fw.region(enc, cell, **fw.region_options(**options))


def build_setup(lower, upper, *, split=0.5, preset_name="quick", seed=1, duration=None, dt=None, np=1,
                max_wall_time=None, frames=None, coupling=None, region_options=None, replicas=None, reversals=None):
    """The viscometer :class:`~multiscale.viscometer.Setup` of a two-region layered cell (SI units).

    Parameters
    ----------
    lower, upper : EncodedFluid
        The fluid of each layer, encoded by the framework that owns its region.
    split : float
        Lower-layer thickness over the gap (rounded to the lattice).
    coupling : dict, optional
        Cross-term choices (``cross_a``, ``cross_gamma``, ``hertz``), overriding the preset.
    region_options : dict, optional
        ``{"lower": {...}, "upper": {...}}`` passed to each framework's ``region``.
    replicas : int, optional
        Independent start-ups (seeds ``seed``, ``seed + 1``, ...: re-thermalised, re-sheared) whose profiles are
        averaged; default the preset's ``replicas``.
    reversals : int, optional
        Half periods of a square wave per replica (+U0, -U0, ...), each one ``duration`` long: the first
        starts from rest, each later one from the steady state of the one before, a start-up of twice the
        amplitude with no new thermalisation (the DPD viscometer's protocol); default the preset's
        ``half_periods``.
    """
    from multiscale.viscometer import Setup

    pr = preset(preset_name)
    n_rep = replicas if replicas is not None else pr.get("replicas", 1)
    if not (isinstance(n_rep, int) and not isinstance(n_rep, bool) and n_rep >= 1):
        raise ParameterError(f"--replicas must be a positive integer, got {n_rep!r}")
    n_half = reversals if reversals is not None else pr.get("half_periods", 1)
    if not (isinstance(n_half, int) and not isinstance(n_half, bool) and 1 <= n_half <= MAX_HALF_PERIODS):
        raise ParameterError(f"--reversals must be an integer in 1..{MAX_HALF_PERIODS}, got {n_half!r}")
    coup = {**pr["coupling"], **(coupling or {})}
    lay = layout(float(pr["gap"]), int(pr["resolution"]), split, float(pr["length_ratio"]))
    h, N, J, Lx, d = lay.spacing, lay.rows, lay.interface_row, lay.length, lay.gap
    encs = {"lower": lower, "upper": upper}
    geo = {"lower": dict(rows=(0, J - 1), y_range=(-0.25 * h, lay.y_interface), type=LOWER, group="lower",
                         wall_type=BOTTOM, wall_moves=False),
           "upper": dict(rows=(J, N), y_range=(lay.y_interface, d + 0.25 * h), type=UPPER, group="upper",
                         wall_type=TOP, wall_moves=True)}
    opts = {k: dict((region_options or {}).get(k, {})) for k in encs}
    for k, enc in encs.items():  # preset options of the framework that owns the region
        opts[k] = {**pr.get(enc.framework, {}), **opts[k]}
    order = sorted(encs, key=lambda k: not getattr(registry.get(encs[k].framework), "region_sets_pressure", False))
    setters = [k for k in encs if getattr(registry.get(encs[k].framework), "region_sets_pressure", False)]
    if len(setters) != 1:   # one region sets the pressure, the other balances it (two of either kind cannot)
        raise ParameterError("a layered scene needs a thermal region that sets the pressure (e.g. dpd) beside an "
                             f"athermal one (e.g. sph); got {lower.framework} below and {upper.framework} above")
    regions: dict[str, Region] = {}
    pressure = None
    for k in order:
        cell = Cell(spacing=h, length=Lx, gap=d, pressure=pressure, seed=seed, options=opts[k], **geo[k])
        reg = _region(encs[k], cell, opts[k])
        if reg.sets_pressure:
            if pressure is not None and abs(reg.pressure / pressure - 1) > 0.05:
                raise ParameterError(f"both regions set their pressure ({pressure:.3g} and {reg.pressure:.3g} Pa): "
                                     "the interface would move; pair a thermal region with an athermal one")
            pressure = reg.pressure if pressure is None else pressure
        regions[k] = reg
    lo, up = regions["lower"], regions["upper"]
    U0 = float(pr.get("wall_speed_fraction", 1.0)) * min(lo.max_wall_speed, up.max_wall_speed)
    model = TwoLayerCouette(lay.d1, lay.d2, lo.density, lo.nu, up.density, up.nu, U0)
    solution = two_layer_solution(model, lo.nu)
    crit = lo.criteria + up.criteria
    n_frames = int(frames or pr["frames"])
    run_time = float(duration or pr["duration_steady_times"]) * model.steady_time
    thermal = next((r for r in (lo, up) if r.kT is not None), None)
    athermal = next((r for r in (lo, up) if r.kT is None), None)
    t_eq = float(pr["equilibration_tau"]) * (thermal.scales["time_unit_s"] if thermal else 0.0)
    c_sound = max(r.info.get("c0", 0.0) for r in (lo, up)) or 1.0
    t_eq = max(t_eq, float(pr["equilibration_acoustic_times"]) * d / c_sound)

    def counts(step):   # (equilibration steps, steps per frame, steps per half period) as the deck runs them
        n_eq = 100 * max(1, int(math.ceil(int(math.ceil(t_eq / step)) / 100)))
        nfreq = max(10, int(math.ceil(run_time / step / n_frames)))
        nfreq = 10 * int(math.ceil(nfreq / 10))
        return n_eq, nfreq, nfreq * n_frames

    def steps_for(step):   # every replica thermalises and shears again
        n_eq, _, n_run = counts(step)
        return n_rep * (n_eq + n_half * n_run)

    n_particles = lo.n_particles + up.n_particles + 2 * lay.nx
    # the scene runs at the pace of its slower method (per particle-step)
    cost = min((registry.get(e.framework).cost for e in encs.values()), key=lambda c: c.rate()[0])
    pl = plan(crit, dt=dt, steps_for=steps_for, particles=n_particles, cost=cost, np=np,
              max_wall_time=max_wall_time)
    step = pl.dt
    n_eq, nfreq, n_run = counts(step)
    nwin = max(1, nfreq // 10)   # profile window: a window as long as a frame would smear the early start-up
    for r in (lo, up):
        pl.notes.extend(r.notes)
    if n_half > 1 and run_time < model.steady_time:
        pl.notes.append(f"each half period lasts {run_time / model.steady_time:.2g} steady times: a reversal is read as a "
                        "start-up from the steady state, which it reaches only after one (--duration 1.25 or more)")
    if thermal is not None and athermal is not None and pl.limiting in {c.name for c in thermal.criteria}:
        pl.notes.append(f"time step limited by the DPD region ({pl.limiting})")
    cross = cross_terms(lo, up, coup)
    r_contact = 0.5 * h * math.sqrt(0.5)

    def scene_for(seed_value: int) -> Scene:
        if seed_value != seed:  # regions carry their seeds (the DPD random stream): rebuild for another one
            return build_setup(lower, upper, split=split, preset_name=preset_name, seed=seed_value, duration=duration,
                               dt=dt, np=np, frames=frames, coupling=coupling,
                               region_options=region_options, reversals=n_half).scene_for(seed_value)
        sc = Scene(title=f"layered Couette viscometer: {lo.origin} below, {up.origin} above, d = {d:.4g} m "
                         f"(d1 = {lay.d1:.4g}, d2 = {lay.d2:.4g}), U0 = {U0:.4g} m/s",
                   units="si", dimension=2, boundary="p f p", atom_style="smd", atom_modify="map array")
        sc.setup.append(Part("box: 2D channel, periodic along x, walls along y (layered cell)", [
            "newton off  # smd pair styles need half neighbour lists without newton (DPD then warns: the walls "
            "absorb the momentum it does not conserve)",
            f"region box block 0 {lay.length:.10g} {-2 * h:.10g} {d + 2 * h:.10g} {-0.5 * h:.10g} {0.5 * h:.10g} units box",
            "create_box 4 box"]))
        for r in (lo, up):
            sc.setup.extend(r.setup)
        sc.setup.append(Part("walls: one rigid row each side, x offset h/2 so the fluid interlocks (layered cell)", [
            f"lattice sq {h:.10g} origin 0.0 0.5 0.0",
            f"region bottom_row block 0 {Lx:.10g} {-0.75 * h:.10g} {-0.25 * h:.10g} {-0.5 * h:.10g} {0.5 * h:.10g} units box",
            f"region top_row block 0 {Lx:.10g} {d + 0.25 * h:.10g} {d + 0.75 * h:.10g} {-0.5 * h:.10g} {0.5 * h:.10g} units box",
            f"create_atoms {BOTTOM} region bottom_row", f"create_atoms {TOP} region top_row",
            f"group bottom type {BOTTOM}", f"group top type {TOP}", f"group walls type {BOTTOM} {TOP}",
            f"group fluid type {LOWER} {UPPER}",
            f"set group walls volume {h * h:.10g}",
            f"set group bottom smd/mass/density {lo.density:.10g}",
            f"set group top smd/mass/density {up.density:.10g}",
            f"set group walls diameter {2 * r_contact:.10g}",
            f"set group walls smd/contact/radius {r_contact:.10g}"]))
        terms = _merge(lo.pair + up.pair + cross)
        covered = _covered(terms)
        never = [(i, j) for i in range(1, TOP + 1) for j in range(i, TOP + 1) if (i, j) not in covered]
        sc.pair.append(PairTerm("none", "", [(str(i), str(j), "") for i, j in never],
                                origin="pairs that never interact (walls with walls, far wall with a region)"))
        sc.pair.extend(terms)
        sc.settings.append(Part("neighbours, communication, time step (planner over both regions)", [
            "comm_modify vel yes  # dpd needs ghost velocities",
            f"neighbor {0.3 * h:.10g} bin", "neigh_modify every 5 delay 0 check yes",
            f"timestep {step:.6g}  # limited by {pl.limiting}"]))
        sc.computes.append(Part("measurement: one y bin per row, profile-unbiased temperature per bin (layered cell)", [
            f"compute layers fluid chunk/atom bin/1d y {-0.5 * h:.10g} {h:.10g} bound y {-0.5 * h:.10g} "
            f"{d + 0.49 * h:.10g} units box",
            f"compute layers_t fluid chunk/atom bin/1d y {-0.5 * h:.10g} {h:.10g} bound y {-0.5 * h:.10g} "
            f"{d + 0.49 * h:.10g} units box  # the same bins, sampled at another rate",
            "compute t_bins fluid temp/chunk layers_t temp com yes  # each bin's own centre-of-mass velocity removed",
            f"compute layers_c fluid chunk/atom bin/1d y {-0.5 * h:.10g} {h:.10g} bound y {-0.5 * h:.10g} "
            f"{d + 0.49 * h:.10g} units box  # the same bins, for the composition",
            f"compute layers_w fluid chunk/atom bin/1d y {-0.5 * h:.10g} {h:.10g} bound y {-0.5 * h:.10g} "
            f"{d + 0.49 * h:.10g} units box  # the same bins, for the steady (window-averaged) profile",
            "compute t_lower lower temp", "compute t_upper upper temp"],
            styles=[("compute", "chunk/atom"), ("compute", "temp/chunk")]))
        if thermal is not None and athermal is not None:
            sc.computes.append(Part(f"heat flow: power of the {thermal.group} particles' pair forces on the "
                                    f"{athermal.group} particles (layered cell)", [
                f"compute cross_force {athermal.group} force/tally {thermal.group}",
                "variable cross_power atom c_cross_force[1]*vx+c_cross_force[2]*vy",
                f"compute heat_flow {athermal.group} reduce sum v_cross_power  # W per metre of depth (2D)"],
                styles=[("compute", "force/tally"), ("compute", "reduce")]))
        for r in (lo, up):
            sc.fixes.extend(r.fixes)
        sc.fixes.append(Part("walls: rigid rows, the top one moves once the shear starts (layered cell)", [
            "fix integrate_top top nve",
            "fix rigid_bottom bottom setforce 0 0 0  # its vector is the force the fluid exerts on the wall",
            "fix rigid_top top setforce 0 0 0",
            "fix planar all enforce2d",
            "velocity walls set 0 0 0 units box"], styles=[("fix", "setforce"), ("fix", "enforce2d")]))
        heat = " c_heat_flow" if thermal is not None and athermal is not None else ""
        sc.outputs.append(Part("thermo output", [
            f"thermo_style custom step time c_t_lower c_t_upper{heat}",
            "thermo_modify norm no lost error",
            f"thermo {max(1, n_eq // 4)}"]))
        win = n_eq // 10   # ten windows at rest: the estimators use the last five
        sc.stages.append(Stage("equilibrate", n_eq, before=[
            f"fix rest_temperature all ave/time 10 {win // 10} {win} c_t_bins[1] mode vector file temperature_rest.dat",
            f"fix rest_heat all ave/time 10 {win // 10} {win} c_t_lower c_t_upper{heat} file heat_rest.dat"],
            after=["unfix rest_temperature", "unfix rest_heat"],
            origin=f"walls at rest: the thermal region thermalises, the pressures settle ({n_eq} steps)",
            styles=[("fix", "ave/time")]))
        fixes = ["profiles", "profiles_window", "shear_temperature", "shear_heat", "wall_force", "composition"]
        sc.stages.append(Stage("shear" if n_half == 1 else f"shear 1/{n_half}", n_run, before=[
            "reset_timestep 0",
            f"velocity top set {U0:.8g} 0 0 units box",
            f"fix profiles fluid ave/chunk 1 {nwin} {nfreq} layers vx density/mass file profile.dat"
            f"  # the last {nwin} steps of every {nfreq}: short enough to follow the start-up",
            f"fix profiles_window fluid ave/chunk 1 {nfreq} {nfreq} layers_w vx file profile_window.dat"
            "  # every step averaged: the steady estimators (thermal noise)",
            f"fix shear_temperature all ave/time 10 {nfreq // 10} {nfreq} c_t_bins[1] mode vector file temperature_shear.dat",
            f"fix shear_heat all ave/time 10 {nfreq // 10} {nfreq} c_t_lower c_t_upper{heat} file heat_shear.dat",
            f"fix wall_force all ave/time 1 {nfreq} {nfreq} f_rigid_bottom[1] f_rigid_top[1] file wall_force.dat",
            f"fix composition lower ave/chunk 10 {nfreq // 10} {nfreq} layers_c density/number file composition.dat"
            "  # lower-region particles per bin: does the interface stay sharp",
            f"thermo {max(1, n_run // 10)}"],
            after=[f"unfix {f}" for f in fixes] if n_half == 1 else [],
            origin=f"top wall at U0 from rest: two-layer start-up Couette, {n_frames} profiles",
            styles=[("fix", "ave/chunk")]))
        for k in range(1, n_half):
            sign = -1 if k % 2 else 1
            sc.stages.append(Stage(f"shear {k + 1}/{n_half}", n_run, before=[
                f"velocity top set {sign * U0:.8g} 0 0 units box"],
                after=[f"unfix {f}" for f in fixes] if k == n_half - 1 else [],
                origin=f"the top wall reversed to {sign:+d} U0 from the steady state: a start-up of amplitude 2 U0 "
                       f"(square wave, half period {k + 1} of {n_half}), {n_frames} profiles"))
        return sc

    limits = Limits(fluid_types=(LOWER, UPPER), y_range=(-1.2 * h, d + 1.2 * h),
                    v_max=max(lo.speed_limit, up.speed_limit) + 5 * U0)
    info = {"name": "layered", "mach": U0 / c_sound, "preset": preset_name, "tolerance": 0.05,
            "spacing": h, "nx": lay.nx, "rows": N + 1, "interface_row": J, "y_interface": lay.y_interface,
            "d1": lay.d1, "d2": lay.d2, "length": Lx, "n_equilibrate": n_eq, "frame_every": nfreq,
            "pressure": pressure, "coupling": coup, "split": split, "replicas": n_rep, "half_periods": n_half,
            "n_shear": n_run,
            "regions": {k: {"framework": encs[k].framework, "origin": r.origin, "density": r.density, "nu": r.nu,
                            "pressure": r.pressure, "kT": r.kT, "scales": r.scales, "params_si": r.info,
                            "rows": list(geo[k]["rows"]), "type": r.type, "n_particles": r.n_particles,
                            "room_option": r.room_option, "options": opts[k]}
                        for k, r in regions.items()},
            "exact": {k: v for k, v in model.metadata().items() if k != "units"},
            "thermal": next((k for k, r in regions.items() if r.kT is not None), None),
            "kT": thermal.kT if thermal else None, "rc": thermal.interface["dissipative"]["rc"] if thermal else None}
    return Setup(scene_for=scene_for, plan=pl, gap=d, wall_speed=U0, y_moving=d, solution=solution,
                 profile_file="profile.dat", u_column="vx", density_column="density/mass",
                 time_offset=0.5 * (nwin - 1) * step, step0=0, limits=limits, n_particles=n_particles,
                 segments=[(k * n_run, 1.0 if k % 2 == 0 else -1.0) for k in range(n_half)] if n_half > 1 else None,
                 seeds=[int(seed) + k for k in range(n_rep)],
                 nu_expected=lo.nu, time_unit="s", length_unit="m", viscosity_unit="m^2/s", mach=U0 / c_sound,
                 tolerance=0.05, name="layered", info=info)
