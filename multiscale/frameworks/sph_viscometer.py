"""The SPH Couette cell (2D and 3D): geometry, deck blocks, time-step criteria, watchdog limits.

Geometry (2D, seed report Fig. 10, periodic along x, fixed along y)::

    y = d + h/2   o   o   o   o   o     top wall row (type 3), moves at U0
    y = d          *   *   *   *   *    fluid rows: x = (i + 1/2) h, y = j h, j = 0..N
      ...          *   *   *   *   *
    y = 0          *   *   *   *   *
    y = -h/2      o   o   o   o   o     bottom wall row (type 2), at rest

Wall particles sit at x = i h, half a spacing off the fluid columns, so every
fluid particle of the first row rests in the pocket between two wall
particles (the "interlocking" the report obtained by equilibrating under a
top pressure).  The fluid is packed ``precompression`` denser than rho0, so
its Tait pressure holds it against both walls; contacts are radial Hertz
forces (``smd/hertz``) only -- the walls take no part in the SPH sums.
Momentum therefore enters through the pockets and the first fluid rows move
with their wall: the effective gap is the distance between the first and
last fluid rows, d.

3D (``dimension = 3``): the same cell extruded along z, periodic, ``depth_layers``
fluid layers deep (simple cubic lattice, z = (k + 1/2) h); each wall is a square
layer at x = i h, z = k h, offset (h/2, h/2) from the fluid columns, so a
first-row fluid particle rests in the pocket of four wall particles at
distance :math:`\\sqrt{3} h/2`.  ``depth_layers = 1`` is the report's
pseudo-3D cell (one particle thick, periodic z: the particle sees its own
images at z +- h).

Wall packing ``square`` (the report's §5.1 initial packing, an ablation
option): wall particles on the fluid columns, one spacing below/above the
first/last fluid row, contact radius h/2; momentum enters only once the
first row has slid into the gaps.

Time-step criteria (framework time unit: s):

* CFL: :math:`\\Delta t \\le 0.25\\, h/(c_0 + U_0)`;
* viscous: :math:`\\Delta t \\le 0.0625\\, h^2/\\nu` (half the usual 0.125, measured);
* artificial viscosity: :math:`\\Delta t \\le 0.2\\, r_k/(0.6 q_1 c_0)` (the viscous part of Monaghan's 1992
  limit, r_k the kernel radius, coefficient measured);
* Hertz contact: :math:`\\Delta t \\le 0.2 \\sqrt{m/k}` with the contact
  stiffness :math:`k = \\tfrac{3}{2} \\cdot \\tfrac{16}{15} E \\sqrt{\\delta r_g}`
  at the equilibrium overlap :math:`\\delta` under the Tait pressure.
"""

from __future__ import annotations

import math
import tomllib

from multiscale._paths import forcefields_dir
from multiscale.errors import ParameterError, UnknownNameError
from multiscale.scene import PairTerm, Part, Scene, Stage
from multiscale.frameworks.sph_ulsph import ulsph_term
from multiscale.timestep import Criterion, plan, repeat
from multiscale.watchdog import Limits

__all__ = ["presets", "preset", "criteria", "contact", "build_setup", "PACKINGS"]

_HERTZ_PREFACTOR = 16.0 / 15.0
# The usual 0.125 h^2/nu (PySPH, Morris 1997) is not enough for smd/ulsph's
# artificial viscosity with a 2.5 h pair support: measured on the quick cell
# with nu = 5.2e-5 m2/s, dt = 0.125 h^2/nu blew up in 100 steps while
# 0.083 h^2/nu ran stably; 0.0625 keeps a margin.
VISCOUS_COEFFICIENT = 0.0625
# The viscous part of Monaghan's (1992) limit dt <= k r_k/(c0 (1 + 0.6 q1)) (the sound part is the CFL
# limit), r_k the kernel radius: dt <= k r_k/(0.6 q1 c0).  k measured (N = 20, q1 = 50, c0 = 0.2 m/s):
# 2D r_k = 1.25 h stable at k = 0.17, unstable at 0.25 (1.5x); pseudo-3D r_k = 0.75 h stable at 0.27,
# unstable at 0.54.  It binds when the support is short (the viscous limit h^2/nu then over-rates the
# step: the measured nu is small but the pair damping is not); elsewhere the viscous limit is lower.
AV_COEFFICIENT = 0.2
# A 3D particle-step costs more than a 2D one (about 65 kernel neighbours against 20): measured by CPU time
# on the quick cells (oil), 8.4e5 particle-steps/s in 2D (552 particles) against 3.1e5 in 3D (2,280), x2.7.
# The planner divides the framework's default throughput by it until 3D runs have been measured.
THREE_D_SLOWDOWN = 2.7
# Wall grip: the Tait pressure P of the packed fluid holds the first rows in the wall pockets.  The
# fluid stick-slips over the wall particles when the wall shear stress tau = rho nu U0/d is a fair
# fraction of P *and* the wall passes the pockets fast compared with the speed sqrt(P/rho) at which
# the pressure re-seats a particle: G = (tau/P) * U0/sqrt(P/rho).  Measured on the quick cell (oil,
# 10 cases, benchmarks/stability_matrix.py and docs/stability.md): G <= 0.055 gave nu_fit/nu =
# 0.88-1.10, G = 0.17 gave 0.65 and G = 0.21 stick-slip (0.15); tau/P or U0 alone do not separate them.
WALL_GRIP_MAX = 0.1
WALL_GRIP_WARN = 0.04


def wall_grip(rho0: float, nu: float, U0: float, d: float, pressure: float) -> float:
    """G = (tau/P) (U0/sqrt(P/rho)) with tau = rho nu U0/d the steady wall shear stress."""
    P = max(pressure, 1e-300)
    return rho0 * nu * U0 / d / P * U0 / math.sqrt(P / rho0)


# watchdog: accepted relative density excursion around rho0 (below) and the packed rho0 (1 + s) (above)
DENSITY_TOLERANCE = 0.1


def presets() -> dict:
    return tomllib.loads((forcefields_dir() / "sph" / "viscometer.toml").read_text())


def preset(name: str, dimension: int | None = None) -> dict:
    """Preset *name* over the defaults; its ``d3`` table (3D overrides) applies when *dimension* is 3."""
    table = presets()
    if name not in table or name == "defaults":
        raise UnknownNameError(f"unknown sph preset {name!r}; use one of: "
                               + ", ".join(k for k in table if k != "defaults"))
    flat = {k: v for k, v in table[name].items() if not isinstance(v, dict)}
    dim = int(dimension or flat.get("dimension", 2))
    out = {k: v for k, v in table["defaults"].items() if not isinstance(v, dict)}
    if dim == 3:
        out.update(table["defaults"].get("d3", {}))
    out.update(flat)
    if dim == 3:
        out.update(table[name].get("d3", {}))
    return out


PACKINGS = ("interlocked", "square")


def _wall_geometry(h: float, dimension: int, packing: str) -> dict:
    """Distance D of a first-row fluid particle to each wall particle it touches, how many, wall-row offset (m)."""
    if packing == "square":
        return {"distance": h, "contacts": 1, "offset": h, "hole": None}
    if dimension == 3:   # square wall layer offset (h/2, h/2): four contacts; the hole centre is h/sqrt(2) away
        return {"distance": h * math.sqrt(3.0) / 2, "contacts": 4, "offset": 0.5 * h, "hole": h * math.sqrt(0.5)}
    return {"distance": h * math.sqrt(0.5), "contacts": 2, "offset": 0.5 * h, "hole": 0.5 * h}


def contact(h: float, rho0: float, c0: float, E: float, precompression: float, dimension: int = 2,
            packing: str = "interlocked") -> dict:
    """Equilibrium Hertz contact of a first-row fluid particle in its wall pocket.

    The Tait pressure P of the packed fluid (Pa) on the particle's share of the
    wall (h in 2D, h^2 in 3D) is carried by its wall contacts (2 in 2D, 4 in 3D,
    1 for the square packing); returns the pressure, contact distance, force
    per contact (N), overlap (m) and the contact stiffness k (N/m).
    """
    B = rho0 * c0 ** 2 / 7.0
    P = B * ((1 + precompression) ** 7 - 1) if precompression > 0 else 0.05 * B
    g = _wall_geometry(h, dimension, packing)
    D = g["distance"]                           # centre distance to each wall particle touched
    cos_angle = g["offset"] / D
    area = h ** (dimension - 1)                 # 2D: per unit depth of one particle
    force = max(P * area, 1e-30) / (g["contacts"] * cos_angle)
    r_geom = 0.25 * D                           # R_i R_j / (R_i + R_j) with equal contact radii D/2
    delta = (force / (_HERTZ_PREFACTOR * E * math.sqrt(r_geom))) ** (2.0 / 3.0)
    k = 1.5 * _HERTZ_PREFACTOR * E * math.sqrt(delta * r_geom)
    return {"tait_B": B, "pressure": P, "distance": D, "force": force, "overlap": delta, "stiffness": k}


def criteria(h: float, rho0: float, c0: float, U0: float, nu: float, E: float, precompression: float,
             dimension: int = 2, accel: float | None = None, packing: str = "interlocked",
             q1: float = 0.0, kernel_radius: float | None = None) -> list[Criterion]:
    """Every time-step limit of the cell; *accel* (m/s^2) adds the body-force limit when there is one.

    The CFL limit uses the fastest particle the cell drives (the wall, U0).  The
    Hertz overlap is the equilibrium one under the Tait pressure (measured
    overlaps of the quick cell agree within 15 % for E = 1e9-1e12 Pa,
    tests/test_stability.py).
    """
    m = rho0 * h ** dimension
    kernel_radius = 1.25 * h if kernel_radius is None else kernel_radius
    ct = contact(h, rho0, c0, E, precompression, dimension, packing)
    out = [
        Criterion("cfl", 0.25 * h / (c0 + U0), f"0.25 h/(c0+U0) = 0.25*{h:.3g}/({c0:.3g}+{U0:.3g})",
                  remedy="lower c0 (Mach U0/c0 up to 0.3) or use a coarser spacing"),
        Criterion("viscous", VISCOUS_COEFFICIENT * h * h / nu,
                  f"{VISCOUS_COEFFICIENT} h^2/nu = {VISCOUS_COEFFICIENT}*{h:.3g}^2/{nu:.3g}",
                  remedy="lower q1 (nu grows with q1 c0 h) or use a coarser spacing (dt ~ h^2/nu)"),
        Criterion("artificial_viscosity", AV_COEFFICIENT * kernel_radius / (0.6 * max(q1, 1e-12) * c0),
                  f"{AV_COEFFICIENT} r_k/(0.6 q1 c0) = {AV_COEFFICIENT}*{kernel_radius:.3g}/(0.6*{q1:.3g}*{c0:.3g})",
                  remedy="lower q1 or c0, or use a coarser spacing"),
        Criterion("hertz_contact", 0.2 * math.sqrt(m / ct["stiffness"]),
                  f"0.2 sqrt(m/k), m = {m:.3g}, k = {ct['stiffness']:.3g} (E = {E:.3g} Pa, overlap {ct['overlap']:.3g} m)",
                  remedy="lower contact_stiffness (dt ~ E^-1/3)"),
    ]
    if accel:
        out.append(Criterion("body_force", 0.25 * math.sqrt(h / abs(accel)),
                             f"0.25 sqrt(h/|a|) = 0.25 sqrt({h:.3g}/{abs(accel):.3g})",
                             remedy="lower the body force or use a coarser spacing"))
    return out


def _f(x: float) -> str:
    return f"{x:.10g}"


def reversal_residual(run) -> dict:
    """Post-run hook of the reversal protocol: mean |x displacement| of the fluid after forward + reverse."""
    last = run.thermo[-1] if run.thermo else None
    if last is None or "c_reversal_residual" not in (last.dtype.names or ()):
        return {}
    return {"reversal_residual": float(last["c_reversal_residual"][-1])}


def _lattice_parts(dim: int, h: float, Lx: float, Lz: float, d: float, wall: dict, n_types: int = 3) -> list:
    """Box, fluid lattice and wall rows/layers (deck lines), 2D or 3D."""
    zlo, zhi = (-0.5 * h, 0.5 * h) if dim == 2 else (0.0, Lz)
    z = f"{_f(zlo)} {_f(zhi)}"
    off = wall["offset"]
    fluid_origin = "0.5 0.0 0.0" if dim == 2 else "0.5 0.0 0.5"
    # interlocked: x (and z) on the lattice nodes, y half a spacing off (rows at y = -h/2, d + h/2);
    # square packing: the fluid lattice itself (rows at y = -h, d + h)
    wall_origin = fluid_origin if wall["packing"] == "square" else "0.0 0.5 0.0"
    lat = "sq" if dim == 2 else "sc"
    what = "square lattice" if dim == 2 else "simple cubic lattice"
    box = Part(f"box: {dim}D channel, periodic along x{' and z' if dim == 3 else ''}, walls along y (viscometer cell)", [
        "newton off  # smd pair styles need half neighbour lists without newton",
        f"region box block 0 {_f(Lx)} {_f(-2 * h)} {_f(d + 2 * h)} {z} units box",
        f"create_box {n_types} box"])
    fluid = Part(f"fluid: {what} of spacing h, rows y = 0..d (sph encoding)", [
        f"lattice {lat} {_f(h)} origin {fluid_origin}",
        f"region fluid_slab block 0 {_f(Lx)} {_f(-0.25 * h)} {_f(d + 0.25 * h)} {z} units box",
        "create_atoms 1 region fluid_slab"])
    offset_text = ("x offset h/2" if dim == 2 else "x and z offset h/2") if wall["packing"] != "square" \
        else "on the fluid columns (square packing)"
    walls = Part(f"walls: one rigid {'row' if dim == 2 else 'square layer'} each side, {offset_text}"
                 f"{' so the fluid interlocks' if wall['packing'] != 'square' else ''} (viscometer cell)", [
        f"lattice {lat} {_f(h)} origin {wall_origin}",
        f"region bottom_row block 0 {_f(Lx)} {_f(-off - 0.25 * h)} {_f(-off + 0.25 * h)} {z} units box",
        f"region top_row block 0 {_f(Lx)} {_f(d + off - 0.25 * h)} {_f(d + off + 0.25 * h)} {z} units box",
        "create_atoms 2 region bottom_row", "create_atoms 3 region top_row",
        "group fluid type 1", "group bottom type 2", "group top type 3", "group walls type 2 3"])
    return [box, fluid, walls]


def build_setup(enc, *, gap=None, wall_speed=None, preset_name="quick", seed=1, duration=None, dt=None,
                np=1, max_wall_time=None, length_ratio=None, contact_stiffness=None, precompression=None,
                frames=None, reversal=False, depth_layers=None, wall_packing=None, stop=None, equilibration=None,
                cost=None, extras=()):
    """The viscometer :class:`~multiscale.viscometer.Setup` of an SPH-encoded fluid (options validated by the framework).

    The dimension is the encoding's (``enc.numerics["dimension"]``, 2 or 3);
    *depth_layers* (3D) is the number of fluid layers along the periodic z
    (default: the preset's), *wall_packing* ``"interlocked"`` (default) or
    ``"square"`` (see the module docstring).  *stop* ``"steady"`` (default:
    run until the steady state, t* >= 0.6) or ``"transient"`` (end the measured
    stage once the fit has converged, :mod:`multiscale.early_stop`).
    *equilibration* is the rest stage before the shear in acoustic times d/c0
    (default: the preset's, 2).  *extras* are scene extras
    (:class:`multiscale.suspension.attach.SceneExtra`: suspended bodies, salt, a
    meshed wall; an extra's ``dimensions`` names the cells it is built for, 2D
    only by default) applied to every replica's scene after the plain cell is
    built; without them the deck is the plain viscometer's, unchanged.
    """
    from multiscale.solutions import WALLS
    from multiscale.viscometer import PostRun, Setup, StressRoute

    dim = int(enc.numerics.get("dimension", 2))
    if dim not in (2, 3):
        raise ParameterError(f"the sph viscometer cell is 2D or 3D, got dimension {dim}")
    pr = preset(preset_name, dim)
    if equilibration is not None:
        if isinstance(equilibration, bool) or not isinstance(equilibration, (int, float)) or not equilibration >= 0:
            raise ParameterError(f"equilibration must be >= 0 acoustic times d/c0, got {equilibration!r}")
        pr["equilibration_acoustic_times"] = float(equilibration)
    packing = str(wall_packing or pr.get("wall_packing", "interlocked"))
    stop = str(stop or pr.get("stop", "steady"))
    if stop not in ("steady", "transient"):
        raise ParameterError(f"stop must be 'steady' or 'transient', got {stop!r}")
    if stop == "transient" and reversal:
        raise ParameterError("stop='transient' ends the shear early: it cannot be combined with reversal")
    if packing not in PACKINGS:
        raise ParameterError(f"wall_packing must be one of {', '.join(PACKINGS)}, got {packing!r}")
    p = enc.params
    h = float(p["spacing"])
    d = float(gap or enc.numerics.get("gap") or pr["gap"])
    U0 = float(wall_speed or enc.numerics.get("wall_speed") or pr["wall_speed"])
    rho0, c0, q1 = float(p["density"]), float(p["c0"]), float(p["q1"])
    kr = float(p.get("kernel_radius") or pr["kernel_factor"] * h)
    E = float(contact_stiffness or p.get("contact_stiffness") or pr["contact_stiffness"])
    s = float(pr["precompression"] if precompression is None else precompression)
    ny = int(round(d / h))
    if abs(ny * h - d) > 1e-6 * d:
        raise ParameterError(f"gap {d:.4g} m is not a whole number of spacings h = {h:.4g} m "
                             f"(use --gap {ny * h:.4g} or a resolution that divides it)")
    if ny < 5:
        raise ParameterError(f"only {ny} spacings across the gap: use at least 5 (lower the spacing or widen the gap)")
    if U0 / c0 > 0.3:
        raise ParameterError(f"Mach number U0/c0 = {U0 / c0:.3g} > 0.3: the SPH fluid is no longer weakly "
                             f"compressible; raise c0 above {U0 / 0.3:.3g} m/s or lower --wall-speed")
    nx = max(4, int(round((length_ratio or pr["length_ratio"]) * ny)))
    nz = 1 if dim == 2 else int(depth_layers or pr.get("depth_layers", 6))
    if dim == 3 and not depth_layers:   # a scene extra may need a deeper cell (spheres: their diameter + a gap)
        nz = max([nz] + [int(ex.min_depth_layers(h)) for ex in extras if hasattr(ex, "min_depth_layers")])
    Lx, Lz = nx * h, nz * h
    nu = float(enc.nu_predicted)
    n_frames = int(frames or pr["frames"])
    fo_plan = float(duration or pr["planned_fourier"])
    crit = criteria(h, rho0, c0, U0, nu, E, s, dimension=dim, packing=packing, q1=q1, kernel_radius=kr)
    n_fluid = nx * (ny + 1) * nz
    n_wall = 2 * nx * nz

    def steps_for(step):
        n_eq = int(math.ceil(pr["equilibration_acoustic_times"] * d / c0 / step))
        nfreq = max(1, int(math.ceil(fo_plan * d * d / nu / step / n_frames)))
        return n_eq + nfreq * n_frames

    if reversal:
        def steps_for(step, _f=steps_for):  # the reverse stage doubles the shear
            return 2 * _f(step) - int(math.ceil(pr["equilibration_acoustic_times"] * d / c0 / step))

    ct = contact(h, rho0, c0, E, s, dim, packing)
    P_hold = ct["pressure"]
    grip = wall_grip(rho0, nu, U0, d, P_hold)
    if grip > WALL_GRIP_MAX:
        raise ParameterError(
            f"wall_grip: G = (tau/P)(U0/sqrt(P/rho)) = {grip:.3g} > {WALL_GRIP_MAX:g} (wall shear stress tau = "
            f"{rho0 * nu * U0 / d:.3g} Pa, Tait pressure P = {P_hold:.3g} Pa holding the fluid in the wall pockets): "
            f"the fluid would stick-slip over the wall particles; raise c0 above "
            f"{c0 * (grip / WALL_GRIP_MAX) ** (1 / 3):.3g} m/s (G ~ c0^-3) or lower --wall-speed below "
            f"{U0 * math.sqrt(WALL_GRIP_MAX / grip):.3g} m/s (G ~ U0^2)")
    if dim == 3 and cost is not None:   # ~65 neighbours instead of ~20: its own default and its own measurements
        cost = cost.variant("3d", THREE_D_SLOWDOWN)
    pl = plan(crit, dt=dt if dt is not None else p.get("dt"), steps_for=steps_for, particles=n_fluid + n_wall,
              cost=cost, np=np, max_wall_time=max_wall_time, time_unit="s")
    if grip > WALL_GRIP_WARN:
        pl.notes.append(f"wall grip G = {grip:.2g} (refused above {WALL_GRIP_MAX:g}): the walls may slip "
                        "(nu biased low); raise c0 or lower the wall speed")
    geo = {**_wall_geometry(h, dim, packing), "packing": packing}
    if geo["hole"] is not None:
        fall_through = geo["distance"] - geo["hole"]   # overlap at which a fluid particle passes the wall row
        overlap = ct["overlap"]
        if overlap > 0.4 * fall_through:   # measured: 0.75 x pushed fluid through the wall (U0 = 1 m/s, c0 = 10 m/s)
            pl.notes.append(f"Hertz overlap {overlap:.3g} m under the Tait pressure is {overlap / fall_through:.0%} of the "
                            f"{fall_through:.3g} m at which fluid passes between wall particles: raise contact_stiffness "
                            f"above {E * (overlap / (0.2 * fall_through)) ** 1.5:.3g} Pa (overlap ~ E^-2/3)")
    step = pl.dt
    n_eq = int(math.ceil(pr["equilibration_acoustic_times"] * d / c0 / step))
    nfreq = max(1, int(math.ceil(fo_plan * d * d / nu / step / n_frames)))
    n_run = nfreq * n_frames
    vol = h ** dim
    r_contact = 0.5 * geo["distance"]   # wall and fluid contact spheres touch at zero overlap
    shape = f"{ny + 1} x {nx}" + (f" x {nz}" if dim == 3 else "")

    if any(dim not in getattr(ex, "dimensions", (2,)) for ex in extras):
        raise ParameterError("salt and meshed walls are built for the 2D cell (suspended bodies for 2D and 3D); "
                             "drop --salt/--wall-mesh or use --dimension 2")
    #: what a scene extra may rely on (box coordinates, SI; multiscale.suspension.attach)
    cell = {"Lx": Lx, "gap": d, "spacing": h, "nx": nx, "ny": ny, "rho0": rho0, "c0": c0, "q1": q1,
            "volume": vol, "precompression": s, "kernel_radius": kr, "contact_radius": r_contact,
            "contact_stiffness": E, "fluid_type": 1, "wall_types": (2, 3), "hertz_style": "smd/hertz",
            "fluid_group": "fluid", "dimension": dim, "wall_speed": U0, "dt": step, "n_equilibrate": n_eq,
            "frame_every": nfreq, "n_shear": n_run, "wall_packing": packing, "Lz": Lz, "nz": nz,
            "resolution_raised_from": enc.numerics.get("resolution_raised_from")}

    def scene_for(seed_value: int) -> Scene:
        sc = Scene(title=f"SPH Couette viscometer ({dim}D): {enc.fluid.name if enc.fluid else 'custom'} fluid, "
                         f"d = {d:.4g} m, U0 = {U0:.4g} m/s, {shape} fluid particles",
                   units="si", dimension=dim, boundary="p f p", atom_style="smd", atom_modify="map array")
        sc.setup.extend(_lattice_parts(dim, h, Lx, Lz, d, geo, 3 + sum(ex.n_types for ex in extras)))
        sc.setup.append(Part(f"particle properties: rho0 = {rho0:g} kg/m3, fluid packed {100 * s:g} % denser "
                             "(sph encoding, viscometer cell)", [
            f"set group all volume {_f(vol)}",
            f"set group all smd/mass/density {_f(rho0)}",
            f"set group fluid volume {_f(vol / (1 + s))}",
            f"set group fluid diameter {_f(2 * kr)}",
            f"set group walls diameter {_f(2 * r_contact)}",
            f"set group all smd/contact/radius {_f(r_contact)}"]))
        mu = p.get("viscosity_newtonian")
        sc.pair.append(ulsph_term("1", rho0, c0, q1, None if mu is None else float(mu), origin=(
            "fluid-fluid SPH, Tait EOS + artificial viscosity q1 (sph encoding)" if mu is None else
            f"fluid-fluid SPH, Tait EOS + Newtonian viscosity mu = {float(mu):.4g} Pa s, stabiliser q1 = {q1:g} "
            "(sph encoding, frameworks/sph_ulsph.py)")))
        sc.pair.append(PairTerm("none", "", [("2*3", "2*3", "")], origin="walls do not interact with each other"))
        sc.pair.append(PairTerm("smd/hertz", "1.0", [("1", "2*3", f"{E:.6g}")],
                                origin=f"fluid-wall Hertz contacts, E = {E:.3g} Pa (viscometer cell)"))
        sc.settings.append(Part("neighbours, communication, time step (planner)", [
            "comm_modify vel yes",
            f"neighbor {_f(0.3 * h)} bin", "neigh_modify every 5 delay 0 check yes",
            f"timestep {step:.6g}  # limited by {pl.limiting}"]))
        sc.computes.append(Part("measurement: density and y-binned chunks, one per fluid row (viscometer)", [
            "compute rho fluid smd/rho",
            "compute rho_mean fluid reduce ave c_rho",
            f"compute layers fluid chunk/atom bin/1d y {_f(-0.5 * h)} {_f(h)} bound y {_f(-0.5 * h)} {_f(d + 0.49 * h)} units box"
            "  # upper bound inside the last bin: no empty extra bin from rounding"],
            styles=[("compute", "smd/rho"), ("compute", "reduce"), ("compute", "chunk/atom")]))
        sc.fixes.append(Part("integration: fluid updated-Lagrangian, walls rigid (viscometer cell)", [
            "fix integrate_fluid fluid smd/integrate_ulsph",
            "fix integrate_top top nve",
            "fix rigid_bottom bottom setforce 0 0 0  # its vector is the force the fluid exerts on the wall",
            "fix rigid_top top setforce 0 0 0",
            "velocity walls set 0 0 0 units box"],
            styles=[("fix", "smd/integrate_ulsph"), ("fix", "nve"), ("fix", "setforce"), ("fix", "ave/time")]))
        sc.outputs.append(Part("thermo output (watchdog reads positions directly)", [
            "variable u_fluid equal vcm(fluid,x)",
            "thermo_style custom step time ke c_rho_mean v_u_fluid",
            "thermo_modify norm no lost error flush yes  # MPI runs: the viscometer polls the log for the step",
            f"thermo {max(1, n_eq // 4)}"]))
        sc.stages.append(Stage("equilibrate", n_eq, origin=f"walls at rest for {pr['equilibration_acoustic_times']:g} d/c0 "
                               "(report §4.3: relax the packing against the walls)"))
        shear_before = ["reset_timestep 0"]
        if reversal:
            shear_before += ["compute travel fluid displace/atom  # reference positions: start of the shear"]
        sc.stages.append(Stage("shear", n_run, before=shear_before + [
            f"velocity top set {U0:.6g} 0 0 units box",
            f"fix profiles fluid ave/chunk 1 1 {nfreq} layers vx density/mass c_rho file profile.dat",
            f"fix wall_force all ave/time 1 {nfreq} {nfreq} f_rigid_bottom[1] f_rigid_top[1] file wall_force.dat"
            "  # wall shear stress: second route to the viscosity",
            f"thermo {max(1, n_run // (400 if stop == 'transient' else 10))}"],  # early stop polls the log (MPI)
            after=["unfix profiles", "unfix wall_force"],
            origin=f"top wall at U0 from rest: start-up Couette, {n_frames} profiles",
            styles=[("fix", "ave/chunk")]))
        if reversal:
            sc.stages.append(Stage("reverse", n_run, before=[
                f"velocity top set {-U0:.6g} 0 0 units box",
                "variable travel_abs atom abs(c_travel[1])",
                "compute reversal_residual fluid reduce ave v_travel_abs",
                "thermo_style custom step time ke c_rho_mean v_u_fluid c_reversal_residual"],
                origin="wall reversed for as long: a Stokes flow retraces its path (report §5.1, tagged particles)",
                styles=[("compute", "displace/atom")]))
        first = 4
        for ex in extras:   # scene extras: parts appended to the plain cell (types 4, 5, ... in order)
            ex.apply(sc, cell, seed_value, first)
            first += ex.n_types
        return sc

    # Watchdog thresholds (issue 7): a stable cell keeps |v| <= U0 and rho within 0.3 % of the packed
    # rho0 (1 + s).  The speed allowance 0.5 c0 covers the start-up acoustic ringing of a weakly damped
    # fluid (q1 = 2 reached 0.19 c0 in its first 50 steps, measured); the kinetic-energy cap and the
    # density band still stop an unstable step (1.5-2x the planner's) before LAMMPS loses atoms.
    m_all = rho0 * vol * (n_fluid + n_wall)
    limits = Limits(fluid_types=(1,), y_range=(-0.5 * h, d + 0.5 * h), v_max=5 * U0 + 0.5 * c0,
                    rho_range=((1 - DENSITY_TOLERANCE) * rho0, (1 + s) * (1 + DENSITY_TOLERANCE) * rho0),
                    rho_compute="rho", ke_max=0.5 * m_all * ((3 * U0) ** 2 + (0.2 * c0) ** 2))
    info = {"preset": preset_name, "dimension": dim, "nx": nx, "ny": ny + 1, "nz": nz, "spacing": h,
            "kernel_radius": kr, "contact_stiffness": E, "precompression": s, "wall_packing": packing,
            "n_equilibrate": n_eq, "early_stop": stop == "transient",
            "frame_every": nfreq, "planned_fourier": fo_plan, "reversal": bool(reversal)}
    # steady wall shear stress tau = (F_bottom - F_top)/2 / A (A = Lx per unit depth in 2D, Lx Lz in 3D), eta = tau/(U0/d)
    stress = StressRoute(file="wall_force.dat", weights=(0.5, -0.5), scale=1.0 / (Lx * (Lz if dim == 3 else 1.0)),
                         # the mass density is rho0: each particle carries rho0 h^dim on an h^dim lattice cell
                         # (smd/mass/density is set before the fluid's volume is shrunk by 1 + s, which only
                         # raises the SPH density variable); dividing by rho0 (1 + s) read nu_stress low by 1 + s
                         mass_density=rho0, shear_rate=U0 / d, what="wall shear stress")

    def residual_over_spacing(run) -> dict:
        r = reversal_residual(run)
        return {"reversal_residual_over_spacing": r["reversal_residual"] / h} if r else {}

    setup = Setup(scene_for=scene_for, plan=pl, gap=d, wall_speed=U0, y_moving=d, solution=WALLS,
                  profile_file="profile.dat", u_column="vx", density_column="c_rho", time_offset=0.0, step0=0,
                  limits=limits, n_particles=n_fluid + n_wall, seeds=[int(seed)], nu_expected=nu,
                  time_unit="s", length_unit="m", viscosity_unit="m^2/s", mach=U0 / c0, tolerance=0.02,
                  stress=stress, post_run=(PostRun("reversal", residual_over_spacing),) if reversal else (),
                  name="sph", info=info)
    for ex in extras:
        ex.finish(setup, cell)
    # extras may run K configurations (one replica each) and the same cell without them (the reference): the plan
    # and its budget count every run, not one
    runs = len(setup.seeds) + (1 if any(getattr(ex, "reference", None) is not None for ex in extras) else 0)
    repeat(pl, runs, max_wall_time)
    return setup
