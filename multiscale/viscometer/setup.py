"""What a framework's viscometer cell hands the viscometer: :class:`Setup`.

Every field is typed and documented; nothing is passed through a dict of
magic keys.  Physics-specific steps that the generic protocol must run
after a replica (the SPH wall reversal's residual displacement, say) are
:class:`PostRun` hooks owned by the cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

from multiscale.scene import Scene
from multiscale.solutions import WALLS, CouetteSolution
from multiscale.timestep import Plan
from multiscale.watchdog import Limits

__all__ = ["Setup", "StressRoute", "PostRun"]


@dataclass(frozen=True)
class StressRoute:
    """The second route to the viscosity: a steady shear stress written by the deck.

    The stress of one output row is ``(columns @ weights) * scale``; the
    viscosity is :math:`\\nu = \\langle\\tau\\rangle / (\\dot\\gamma\\, \\rho_m)`.

    Attributes
    ----------
    file : str
        ``fix ave/time`` output (step, columns...), relative to the run directory.
    weights : tuple of float
        Combination of the columns (e.g. the two wall forces, half each).
    scale : float
        Multiplies the combination (1/Lx for a force per length).
    mass_density : float
        :math:`\\rho_m` (framework units).
    shear_rate : float
        :math:`\\dot\\gamma = U_0/d`.
    what : str
        Name of the route in results (``"wall shear stress"``, ``"-P_xy"``).
    """

    file: str
    weights: tuple
    scale: float
    mass_density: float
    shear_rate: float
    what: str


@dataclass(frozen=True)
class PostRun:
    """A cell-specific step after each replica: ``hook(run_result) -> dict`` of numbers.

    The dicts of all replicas are averaged key by key into the result's
    ``extra`` (e.g. the SPH reversal's ``reversal_residual_over_spacing``).
    """

    name: str
    hook: Callable


@dataclass
class Setup:
    """A viscometer cell (framework units throughout).

    Attributes
    ----------
    scene_for : callable
        ``scene_for(seed) -> Scene``: the full deck of one replica.
    plan : Plan
        Time step, limiting criterion, predicted cost.
    gap, wall_speed : float
        :math:`d` and :math:`U_0`.
    y_moving : float
        Box coordinate of the moving-wall plane; :math:`y^* = |y - y_{moving}|/d`.
    solution : CouetteSolution
        The exact start-up solution the cell is held against.
    profile_file : str
        ``fix ave/chunk`` output of the measured stage (relative to the run directory).
    u_column, density_column : str
        Its column names.
    coord_scale : float
        Multiplies the chunk coordinate to give a box coordinate (1; the box
        height for bins in reduced coordinates).
    remove_mean_flow : bool
        Subtract the box-mean velocity frame by frame (sliding images let it wander).
    time_offset : float
        Subtracted from ``step*dt`` to get the time since the start (half an averaging window).
    step0 : int
        Step at which the shear starts.
    segments : list of (int, float), optional
        ``(start_step, sign)`` of each start-up in one run (square-wave reversals).
    limits : Limits
        Watchdog thresholds.
    n_particles : int
    seeds : list of int
        One seed per replica.
    nu_expected : float
        Predicted viscosity that sized the run.
    time_unit, length_unit, viscosity_unit : str
    mach : float
        :math:`U_0/c_0` (nan when the fluid has no sound speed of its own).
    tolerance : float
        Relative stderr of ``nu_fit`` at which the run may stop / is converged.
    stress : StressRoute, optional
    temperature_column : str, optional
        Thermo column of the (profile-unbiased) temperature, for thermal fluids.
    temperature_target : float, optional
        Its target (kT).
    temperature_tolerance : float
        Relative deviation of the measured temperature beyond which the result carries a
        "time step too large" note (the cell's integrator artefact it accepts).
    post_run : sequence of PostRun
    primary : str
        The estimator that answers for this cell: ``"nu_fit"`` (the start-up
        profile fit) or ``"nu_stress"`` (the steady stress route, for thermal
        fluids whose start-up profiles are noisy); the other is a cross-check.
    name : str
        Label of progress bars.
    info : dict
        Metadata saved with the result (geometry, preset); never read by the protocol.
    judged : bool
        The cell measures what its encoding targets, so the result carries a pass/fail verdict against it (False:
        a suspension or salted cell, whose viscosity is its fluid's times its relative viscosity; verdict "none").
    """

    scene_for: Callable[[int], Scene]
    plan: Plan
    gap: float
    wall_speed: float
    y_moving: float
    solution: CouetteSolution = WALLS
    profile_file: str = "profile.dat"
    u_column: str = "vx"
    density_column: str = "density/number"
    coord_scale: float = 1.0
    remove_mean_flow: bool = False
    time_offset: float = 0.0
    step0: int = 0
    segments: list | None = None
    limits: Limits = field(default_factory=Limits)
    n_particles: int = 0
    seeds: list = field(default_factory=lambda: [1])
    nu_expected: float = float("nan")
    time_unit: str = "s"
    length_unit: str = "m"
    viscosity_unit: str = "m^2/s"
    mach: float = float("nan")
    tolerance: float = 0.02
    stress: StressRoute | None = None
    temperature_column: str | None = None
    temperature_target: float | None = None
    temperature_tolerance: float = 0.01
    post_run: Sequence[PostRun] = ()
    primary: str = "nu_fit"
    name: str = "viscometer"
    info: dict = field(default_factory=dict)
    #: the cell measures what its encoding targets (False: a suspension, whose viscosity is not its fluid's)
    judged: bool = True

    def __post_init__(self):
        if not isinstance(self.solution, CouetteSolution):
            raise TypeError("Setup.solution must be a multiscale.solutions.CouetteSolution "
                            f"(got {type(self.solution).__name__}); wrap the function in one")
        if self.primary not in ("nu_fit", "nu_stress") or (self.primary == "nu_stress" and self.stress is None):
            raise ValueError(f"Setup.primary must be nu_fit, or nu_stress with a stress route; got {self.primary!r}")
        if not (self.gap > 0 and math.isfinite(self.gap) and self.wall_speed > 0 and math.isfinite(self.wall_speed)):
            raise ValueError(f"Setup needs a positive gap and wall speed, got {self.gap!r}, {self.wall_speed!r}")

    @property
    def steady_fourier(self) -> float:
        return float(self.solution.steady_fourier)
