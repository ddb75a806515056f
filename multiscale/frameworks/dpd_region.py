"""A DPD layer of a composed 2D scene in SI units (``framework.region``).

The DPD fluid of a layered scene is a thermal mesoscale parcel of the real
fluid, not its molecular coarse-graining: beads sit on the scene's lattice
(spacing h, so rc = 2h holds 4 beads per rc^2, mass m = rho h^2 per bead and
unit depth, the same mass density as the fluid), and the time unit is
mapped through viscosity so the layer has the fluid's kinematic viscosity:

.. math::

    v_{th} = \\frac{\\nu}{\\hat\\nu\\, r_c}, \\quad kT = m v_{th}^2, \\quad
    \\tau = r_c / v_{th}, \\quad P = \\hat p\\, kT / r_c^2,

with :math:`\\hat\\nu, \\hat p` the reduced 2D viscosity and pressure of
(a, gamma, n = 4) *measured* in this LAMMPS (``data/dpd_viscosity_2d.json``).
The pressure the layer holds then follows from the fluid alone; its
neighbour must balance it.  The default (a, gamma) of a layer is soft and
viscous (a = 5, gamma = 60): the pressure a thermal DPD fluid holds is
~3.4 rho v_th^2, and an SPH neighbour balancing it with a Tait fluid at
Ma = 0.1 has an artificial-viscosity q1 = 1.46 nu_hat, which needs
nu_hat >~ 1.4 to stay in the SPH model's calibrated q1 range (>= 2); the
Groot-Rabone a of the molecular encoding (77.6 for water, N_m = 3) would
give q1 ~ 0.07 there.
"""

from __future__ import annotations

import json
import math

from multiscale._paths import data_dir
from multiscale.errors import ParameterError
from multiscale.frameworks.dpd_theory import KB
from multiscale.scene import PairTerm, Part
from multiscale.timestep import Criterion

__all__ = ["calibration_2d", "build_region", "DEFAULTS", "BEADS_PER_RC2"]

BEADS_PER_RC2 = 4.0       # rc = 2 h on a square lattice of spacing h
DEFAULTS = {"a": 5.0, "gamma": 60.0, "wall_repulsion": 1.0, "wall_friction": 5.0, "max_speed_over_sound": 0.35}


def calibration_2d(a: float, gamma: float, density: float = BEADS_PER_RC2) -> dict:
    """Measured reduced 2D viscosity and pressure of a DPD parameter set (ParameterError if none)."""
    path = data_dir() / "dpd_viscosity_2d.json"
    points = json.loads(path.read_text())["points"] if path.exists() else []
    for pt in points:
        if all(math.isclose(pt[k], v, rel_tol=1e-3) for k, v in (("a", a), ("gamma", gamma), ("density", density))):
            return pt
    have = ", ".join(f"(a={p['a']:g}, gamma={p['gamma']:g})" for p in points) or "none"
    raise ParameterError(f"no measured 2D DPD viscosity for a = {a:g}, gamma = {gamma:g}, density = {density:g}/rc^2 "
                         f"(measured sets: {have}); a layered DPD region maps time through it: use a measured set")


def _f(x: float) -> str:
    return f"{x:.10g}"


def build_region(enc, cell, *, a=None, gamma=None, wall_repulsion=None, wall_friction=None, max_speed_over_sound=None,
                 room=None):
    """The DPD :class:`~multiscale.coupling.region.Region` of *enc* filling *cell* (SI units)."""
    from multiscale.coupling.region import Region

    if enc.fluid is None:
        raise ParameterError("a DPD region needs the real fluid (density, viscosity) to map itself into SI: "
                             "give --fluid NAME")
    a = float(a if a is not None else DEFAULTS["a"])
    gamma = float(gamma if gamma is not None else DEFAULTS["gamma"])
    aw = float(wall_repulsion if wall_repulsion is not None else DEFAULTS["wall_repulsion"])
    gw = float(wall_friction if wall_friction is not None else DEFAULTS["wall_friction"])
    ms = float(max_speed_over_sound if max_speed_over_sound is not None else DEFAULTS["max_speed_over_sound"])
    cal = calibration_2d(a, gamma)
    nu_hat, p_hat = float(cal["nu"]), float(cal["pressure"])
    n = BEADS_PER_RC2
    h = cell.spacing
    rc = 2.0 * h
    rho, nu = float(enc.fluid.density), float(enc.fluid.kinematic_viscosity)
    m = rho * h * h
    v_th = nu / (nu_hat * rc)
    kT = m * v_th ** 2
    tau = rc / v_th
    T = kT / KB
    a_si, g_si = a * kT / rc, gamma * m / tau
    P = p_hat * kT / rc ** 2
    c_hat = math.sqrt(max(2.0 * p_hat / n - 1.0, 1e-12))     # dp/dn of p = n + alpha a n^2
    seed = int(cell.seed) * 7919 % 900000 + 1
    t, g, w = cell.type, cell.group, cell.wall_type
    ylo, yhi = cell.y_range
    Lx = cell.length
    r_contact = 0.5 * h * math.sqrt(0.5)
    n_lattice = int(round(Lx / h)) * cell.n_rows
    room = int(room or 0)
    if not 0 <= room <= n_lattice // 4:
        raise ParameterError(f"DPD region room must be 0..{n_lattice // 4} beads (a quarter of its {n_lattice}), got {room}")
    leave_out = ([f"delete_atoms random count {room} no {g} NULL {seed + 3} compress yes  # room for the depletion "
                  f"zones: {room} of {n_lattice} beads left out at random (region option room)"] if room else [])
    setup = [Part(f"{g}: DPD beads on the lattice, rows {cell.rows[0]}..{cell.rows[1]}, m = rho h^2 "
                  f"(dpd region, {enc.fluid.name})", [
        f"lattice sq {_f(h)} origin 0.5 0.0 0.0",
        f"region {g}_rows block 0 {_f(Lx)} {_f(ylo)} {_f(yhi)} {_f(-0.5 * h)} {_f(0.5 * h)} units box",
        f"create_atoms {t} region {g}_rows",
        f"group {g} type {t}",
        *leave_out,
        f"set group {g} volume {_f(h * h)}",
        f"set group {g} smd/mass/density {_f(rho)}  # mass rho h^2: the fluid's mass density",
        f"set group {g} diameter {_f(h)}",
        f"set group {g} smd/contact/radius {_f(r_contact)}"])]
    style_args = f"{T:.10g} {_f(rc)} {seed}"
    pair = [PairTerm("dpd", style_args, [
        (str(t), str(t), f"{a_si:.10g} {g_si:.10g}  # DPD-DPD: a = {a:g} kT/rc, gamma = {gamma:g} m/tau"),
        (str(min(t, w)), str(max(t, w)), f"{aw * a_si:.10g} {gw * g_si:.10g}  # DPD-wall: a x {aw:g}, gamma x {gw:g}: "
                                         "a single wall row grips the beads only with extra friction")],
        origin=f"{g}: DPD (kT = {kT:.4g} J, i.e. T = {T:.4g} K, rc = {rc:.4g} m)")]
    fixes = [Part(f"{g}: velocity Verlet, the dpd pair style is the thermostat (dpd region)", [
        f"velocity {g} create {T:.10g} {seed + 11} dist gaussian mom yes",
        f"fix integrate_{g} {g} nve",
        f"fix {g}_wall {g} wall/reflect {'yhi' if cell.wall_moves else 'ylo'} "
        f"{_f(cell.gap + 0.5 * h if cell.wall_moves else -0.5 * h)} units box  # soft beads would slip between "
        "the wall particles"], styles=[("fix", "nve"), ("fix", "wall/reflect")])]
    rate = g_si * (2.0 * math.pi / 3.0) / m          # gamma sum_j w^2 / m, sum w^2 = n pi rc^2/6 = 2 pi/3
    criteria = [
        Criterion("dpd_thermostat", 0.04 * tau, f"0.04 tau, tau = rc/v_th = {tau:.3g} s"),
        Criterion("dpd_conservative", 0.1 * math.sqrt(m * rc / a_si), f"0.1 sqrt(m rc/a), a = {a_si:.3g} N"),
        Criterion("dpd_dissipative", 0.5 / rate, f"0.5 m/(gamma 2pi/3) = 0.5/{rate:.3g} s^-1",
                  remedy="lower gamma (the layer's DPD friction)"),
    ]
    n_part = n_lattice - room
    return Region(
        origin=f"dpd region ({enc.fluid.name})", type=t, group=g, setup=setup, pair=pair, fixes=fixes,
        criteria=criteria, density=rho, nu=nu, sets_pressure=True, pressure=P, kT=kT,
        max_wall_speed=ms * c_hat * v_th,
        interface={"dissipative": {"style": "dpd", "args": style_args, "a": a_si, "gamma": g_si, "rc": rc}},
        scales={"length_unit_m": rc, "mass_unit_kg": m, "energy_unit_J": kT, "time_unit_s": tau,
                "temperature_K": T, "thermal_speed_m_s": v_th, "sound_speed_m_s": c_hat * v_th,
                "why": "rc = 2h so the beads share the SPH lattice (4 per rc^2, the fluid's mass density); "
                       "tau mapped through viscosity (nu = nu_hat rc^2/tau); kT = m (rc/tau)^2 then fixes the "
                       "pressure the layer holds, P = p_hat kT/rc^2"},
        info={"a": a, "gamma": gamma, "density_reduced": n, "nu_reduced": nu_hat, "pressure_reduced": p_hat,
              "calibration": cal.get("source", ""), "a_SI": a_si, "gamma_SI": g_si, "wall_repulsion": aw,
              "wall_friction": gw,
              "rc": rc, "kT": kT, "T": T, "tau": tau, "room": room},
        n_particles=n_part, speed_limit=12.0 * v_th, room_option="room")
