"""What a framework hands a composed scene: one region of particles (a layer) and its needs.

A layered scene (:mod:`multiscale.coupling.layered`) is built from regions,
each owned by a framework through ``framework.region(enc, cell)``, plus the
cross-interactions between them.  :class:`Cell` is what the scene tells the
framework (lattice, the rows it owns, the wall it touches, the pressure to
hold, the wall speed); :class:`Region` is what the framework answers (deck
blocks, its own pair terms, integration, time-step criteria, its material
properties and what its particles can offer at an interface).

Units: SI throughout (one unit system per scene; a reduced-unit method maps
itself into it and states its scales in ``Region.scales``).
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

from multiscale.scene import PairTerm, Part
from multiscale.timestep import Criterion

__all__ = ["Cell", "Region"]


@dataclass
class Cell:
    """The part of a 2D wall-bounded cell a region fills (SI units).

    Attributes
    ----------
    spacing : float
        Lattice spacing h (m) shared by every region: rows at y = j h.
    length : float
        Periodic length Lx (m).
    gap : float
        Distance d (m) between the first and last fluid rows.
    rows : (int, int)
        First and last row (inclusive) of this region.
    y_range : (float, float)
        Box coordinates bounding this region's rows (m).
    type : int
        LAMMPS atom type of this region's particles.
    group : str
        LAMMPS group name of this region.
    wall_type : int
        Type of the wall row this region touches.
    wall_moves : bool
        Whether that wall is the moving one.
    pressure : float or None
        Pressure (Pa) the region must hold to balance its neighbour (None: the region sets it).
    wall_speed : float or None
        U0 (m/s) once the scene has chosen it.
    seed : int
    options : dict
        Region options from the layered preset or the caller (framework-specific).
    """

    spacing: float
    length: float
    gap: float
    rows: tuple
    y_range: tuple
    type: int
    group: str
    wall_type: int
    wall_moves: bool
    pressure: float | None = None
    wall_speed: float | None = None
    seed: int = 1
    options: dict = field(default_factory=dict)

    @property
    def n_rows(self) -> int:
        return int(self.rows[1] - self.rows[0] + 1)


@dataclass
class Region:
    """One framework's layer of a composed scene.

    Attributes
    ----------
    origin : str
        Who built it (framework and fluid), used in deck comments.
    type, group : int, str
        As in the :class:`Cell`.
    setup : list of Part
        Particle creation and per-particle properties.
    pair : list of PairTerm
        The region's own interactions and its wall contacts.
    fixes : list of Part
        Integration of the region's particles.
    criteria : list of Criterion
        Time-step limits of the region (s).
    density : float
        Mass density of the particles as placed (kg/m^3, mass per lattice area per unit depth).
    nu : float
        Predicted kinematic viscosity (m^2/s).
    sets_pressure : bool
        True when the region's pressure follows from its own parameters (a thermal fluid).
    pressure : float
        Pressure (Pa) the region holds.
    kT : float or None
        Thermal energy (J) of a thermal region (None: athermal).
    max_wall_speed : float
        Largest U0 (m/s) the region accepts (Mach or signal-to-noise limit).
    interface : dict
        What its particles offer a neighbour: ``{"dissipative": {...}}`` (a dissipative pair style with its
        global arguments and coefficients), ``{"hertz": {...}}`` (contact stiffness).
    scales : dict
        Length, mass, energy and time scales (SI) a reduced-unit method mapped itself onto.
    info : dict
        Encoded parameters in SI, notes.
    n_particles : int
        Particles the region holds.
    speed_limit : float
        Largest plausible particle speed (m/s), for the watchdog.
    room_option : str or None
        Name of its region option that leaves that many particles out of the lattice fill (the room a
        depletion zone takes; the packing note suggests a value), None if it has none.
    """

    origin: str
    type: int
    group: str
    setup: list[Part] = field(default_factory=list)
    pair: list[PairTerm] = field(default_factory=list)
    fixes: list[Part] = field(default_factory=list)
    criteria: list[Criterion] = field(default_factory=list)
    density: float = float("nan")
    nu: float = float("nan")
    sets_pressure: bool = False
    pressure: float = float("nan")
    kT: float | None = None
    max_wall_speed: float = float("inf")
    interface: dict = field(default_factory=dict)
    scales: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    n_particles: int = 0
    speed_limit: float = float("inf")
    notes: list = field(default_factory=list)
    room_option: str | None = None


def suggested_room(n_particles: int, packing: float, room: int = 0) -> int:
    """Particles to leave out so that a layer of *n_particles* (after *room* were left out) packed *packing* x
    its lattice in the bulk comes back to 1 x: the layer keeps its volume, so its bulk density scales with
    its count, ``n_particles / packing`` particles fill it at the lattice's density."""
    if not (packing > 0 and math.isfinite(packing)):
        raise ValueError(f"packing must be a positive number, got {packing!r}")
    return max(0, int(room) + int(round(n_particles * (1.0 - 1.0 / packing))))
