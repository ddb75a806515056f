"""The time-step planner: every stability criterion, the limiting one, the predicted cost.

A framework lists the criteria that apply to its scene as :class:`Criterion`
entries (a limit on dt with the formula that produced it); :func:`plan`
takes the smallest, applies the safety factor and predicts the run's cost
from the measured throughput of this machine (particle-steps per second).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from multiscale.errors import BudgetError, ParameterError

__all__ = ["Criterion", "Plan", "plan", "THROUGHPUT"]

# measured particle-steps per second per core on this project's CI machine
# class (2-core x86_64, LAMMPS 2025.7.22 wheel); see benchmarks/engine_overhead.py
THROUGHPUT = {"sph": 1.2e6, "dpd": 1.0e6}


@dataclass(frozen=True)
class Criterion:
    """One upper bound on the time step.

    Parameters
    ----------
    name : str
        e.g. ``"cfl"``, ``"viscous"``, ``"hertz_contact"``, ``"dpd_thermostat"``.
    dt_max : float
        Largest stable step by this criterion (framework time unit).
    formula : str
        How *dt_max* was computed, with the numbers.
    """

    name: str
    dt_max: float
    formula: str


@dataclass
class Plan:
    """A chosen time step and the run's predicted cost."""

    dt: float
    limiting: str
    criteria: list[Criterion]
    steps: int = 0
    particles: int = 0
    predicted_wall_time: float = float("nan")
    forced: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def particle_steps(self) -> float:
        return float(self.steps) * float(self.particles)

    def as_dict(self) -> dict:
        return {
            "dt": self.dt, "limiting": self.limiting, "forced": self.forced,
            "criteria": {c.name: {"dt_max": c.dt_max, "formula": c.formula} for c in self.criteria},
            "steps": self.steps, "particles": self.particles, "particle_steps": self.particle_steps,
            "predicted_wall_time": self.predicted_wall_time, "notes": list(self.notes),
        }

    def summary(self) -> str:
        return (f"dt = {self.dt:.3g} (limited by {self.limiting}), {self.steps} steps x {self.particles} particles, "
                f"predicted {self.predicted_wall_time:.1f} s")


def plan(criteria: list[Criterion], *, safety: float = 1.0, dt: float | None = None,
         steps_for=None, particles: int = 0, framework: str = "sph", np: int = 1,
         max_wall_time: float | None = None) -> Plan:
    """Pick the time step from *criteria* and predict the cost.

    Parameters
    ----------
    criteria : list of Criterion
    safety : float
        Multiplies the smallest limit.
    dt : float, optional
        Forced step (``--dt``); kept even if above the limit, with a note.
    steps_for : callable, optional
        ``steps_for(dt) -> int``, the number of steps the protocol needs at that dt.
    particles : int
    max_wall_time : float, optional
        Refuse (BudgetError) runs predicted to take longer, in seconds.
    """
    bad = [c for c in criteria if not (c.dt_max > 0 and math.isfinite(c.dt_max))]
    if bad:
        raise ParameterError(f"time-step criterion {bad[0].name} gives no positive step ({bad[0].formula}); "
                             "check the parameters it uses")
    limit = min(criteria, key=lambda c: c.dt_max)
    chosen = safety * limit.dt_max
    p = Plan(dt=chosen, limiting=limit.name, criteria=list(criteria), particles=particles)
    if dt is not None:
        p.dt, p.forced = float(dt), True
        if dt > chosen:
            p.notes.append(f"forced dt {dt:.3g} exceeds the planner's {chosen:.3g} ({limit.name}) "
                           f"by x{dt / chosen:.2g}: expect instability")
    if steps_for is not None:
        p.steps = int(steps_for(p.dt))
    rate = THROUGHPUT.get(framework, 1e6) * (0.85 * np if np > 1 else 1.0)
    p.predicted_wall_time = p.particle_steps / rate + 0.5
    if max_wall_time is not None and p.predicted_wall_time > max_wall_time:
        raise BudgetError(
            f"predicted run time {p.predicted_wall_time:.0f} s exceeds --max-wall-time {max_wall_time:g} s "
            f"({p.steps} steps of dt = {p.dt:.3g} limited by {limit.name}, {particles} particles): "
            f"lower the resolution or relax {limit.name} ({limit.formula})")
    return p
