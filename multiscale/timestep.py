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

__all__ = ["Criterion", "Plan", "plan", "contention", "cap_ranks", "DEFAULT_MAX_WALL_TIME", "BYTES_PER_PARTICLE",
           "default_max_memory", "set_memory_budget", "check_budget", "repeat"]

#: runs predicted to take longer than this on an idle core (s) are refused unless --max-wall-time raises it
DEFAULT_MAX_WALL_TIME = 7200.0
#: LAMMPS memory per particle, generous (per-atom arrays of smd/dpd ~0.4 kB, neighbour lists, ghosts, chunk bins)
BYTES_PER_PARTICLE = 4096


_MEMORY_BUDGET: list = []


def set_memory_budget(max_bytes: float | None) -> None:
    """Raise (or restore, with None) the memory budget of every later plan in this process (``--max-memory``)."""
    _MEMORY_BUDGET[:] = [] if max_bytes is None else [float(max_bytes)]


def default_max_memory() -> float:
    """The memory budget (bytes): half the physical memory unless :func:`set_memory_budget` changed it."""
    import os

    if _MEMORY_BUDGET:
        return _MEMORY_BUDGET[0]
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):   # pragma: no cover - no sysconf
        return 8e9

# The throughput (particle-steps per second on one idle core) is the framework's
# (multiscale.frameworks.base.CostModel): a default measured when the framework was
# written, replaced by what runs on this machine measured (multiscale.throughput).
START_UP = 0.5   # s: LAMMPS instance, deck set-up, profile fit


def contention() -> float:
    """Slow-down expected from other processes on a shared machine, from the 1-minute load average.

    Empirical: (load / cores)^0.75 when above 1.  On the 2-core project machine with load averages
    of 1.9-3 the measured wall/CPU ratio of viscometer runs was 1.4-2.2 (benchmarks/stability_matrix.py);
    the plain ratio over-predicted by up to 1.5x, the 0.75 power is within about 25 %.
    """
    import os

    try:
        load = os.getloadavg()[0]
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    except (OSError, AttributeError):
        return 1.0
    return max(1.0, load / max(1, cores)) ** 0.75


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
    remedy: str = ""   # what to change to relax this limit (named in refusals)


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
    rate: float = float("nan")          # particle-steps per second assumed (idle core x ranks)
    step_overhead: float = 0.0          # seconds per step independent of the particle count
    load_factor: float = 1.0            # contention slow-down included in the prediction
    time_unit: str = "s"                # unit of dt (the framework's time unit)
    rate_source: str = ""               # where the throughput figure comes from
    cost_key: str = ""                  # the throughput cache's key a finished run records under

    @property
    def particle_steps(self) -> float:
        return float(self.steps) * float(self.particles)

    def as_dict(self) -> dict:
        return {
            "dt": self.dt, "limiting": self.limiting, "forced": self.forced,
            "criteria": {c.name: {"dt_max": c.dt_max, "formula": c.formula} for c in self.criteria},
            "steps": self.steps, "particles": self.particles, "particle_steps": self.particle_steps,
            "predicted_wall_time": self.predicted_wall_time, "notes": list(self.notes),
            "throughput": self.rate, "throughput_source": self.rate_source, "step_overhead": self.step_overhead, "load_factor": self.load_factor,
        }

    def predict(self, steps: int, particles: int | None = None, loaded: bool = True) -> float:
        """Predicted wall time (s) of *steps* steps with this plan's cost model.

        ``loaded=False`` leaves out the machine-load factor: the time on an idle
        core, which is also the CPU time the run needs.
        """
        n = self.particles if particles is None else particles
        return START_UP + steps * (self.step_overhead + n / self.rate) * (self.load_factor if loaded else 1.0)

    def describe(self) -> str:
        """One line: the step, the limiting criterion with its formula, the other limits, the cost."""
        lim = next((c for c in self.criteria if c.name == self.limiting), None)
        u = self.time_unit
        head = (f"dt = {self.dt:.3g} {u} forced (planner: {lim.dt_max:.3g} {u}, {self.limiting})" if self.forced and lim
                else f"dt = {self.dt:.3g} {u} limited by {self.limiting}" + (f" ({lim.formula})" if lim else ""))
        others = ", ".join(f"{c.name} {c.dt_max:.3g} {u}" for c in self.criteria if c.name != self.limiting)
        load = f", machine load x{self.load_factor:.2g}" if self.load_factor > 1.0 else ""
        return (f"{head}; other limits: {others or 'none'}; {self.steps} steps x {self.particles} particles = "
                f"{self.particle_steps:.3g} particle-steps, predicted {self.predicted_wall_time:.1f} s "
                f"({self.rate:.3g} particle-steps/s{load})" + "".join(f"; {n}" for n in self.notes))

    def summary(self) -> str:
        return (f"dt = {self.dt:.3g} (limited by {self.limiting}), {self.steps} steps x {self.particles} particles, "
                f"predicted {self.predicted_wall_time:.1f} s")


def cap_ranks(np: int) -> tuple[int, str | None]:
    """MPI ranks that can really run at once here, and a note when *np* asks for more (oversubscription)."""
    import os

    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    if np > cores:
        return cores, (f"--np {np} on {cores} cores: oversubscribed, planned as {cores} ranks' worth of speed-up "
                       f"(use --np {cores} or fewer)")
    return np, None


def plan(criteria: list[Criterion], *, safety: float = 1.0, dt: float | None = None,
         steps_for=None, particles: int = 0, framework: str | None = None, np: int = 1,
         max_wall_time: float | None = None, cost=None, time_unit: str = "s", max_memory: float | None = None) -> Plan:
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
        Refuse (BudgetError) runs predicted to take longer, in seconds.  Without it, runs predicted
        above :data:`DEFAULT_MAX_WALL_TIME` on an idle core are refused (``math.inf`` lifts the budget).
    max_memory : float, optional
        Refuse runs predicted to need more memory (bytes; default :func:`default_max_memory`).
    cost : CostModel, optional
        The framework's cost model (:attr:`Framework.cost`); *framework*
        (a registry name) looks it up instead.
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
    if cost is None:
        from multiscale import registry
        from multiscale.frameworks.base import CostModel

        cost = registry.get(framework).cost if framework else CostModel(1e6)
    p.time_unit = time_unit
    ranks, note = cap_ranks(int(np))
    if note:
        p.notes.append(note)
    speedup = 0.85 * ranks if ranks > 1 else 1.0
    rate, source = cost.rate()
    p.cost_key = cost.key
    p.rate = rate * speedup
    p.step_overhead = cost.step_overhead / speedup
    p.rate_source = source
    p.load_factor = contention()
    p.predicted_wall_time = p.predict(p.steps)
    memory = float(particles) * BYTES_PER_PARTICLE
    limit_mem = default_max_memory() if max_memory is None else float(max_memory)
    if memory > limit_mem:
        raise BudgetError(f"the run needs {particles:.3g} particles, about {memory / 1e9:.3g} GB of memory, more than "
                          f"the {limit_mem / 1e9:.3g} GB allowed (half this machine's memory unless --max-memory GB "
                          "raises it): use a smaller cell (gap, length, resolution)")
    check_budget(p, max_wall_time)
    return p


def check_budget(p: Plan, max_wall_time: float | None = None) -> None:
    """Refuse (BudgetError) a plan predicted to take longer than *max_wall_time* (s), or, without it, longer than
    :data:`DEFAULT_MAX_WALL_TIME` on an idle core; the message names the step, its limit and the remedy."""
    limit = next(c for c in p.criteria if c.name == p.limiting)
    particles, time_unit = p.particles, p.time_unit
    if max_wall_time is None and p.predict(p.steps, loaded=False) > DEFAULT_MAX_WALL_TIME:
        idle = p.predict(p.steps, loaded=False)
        raise BudgetError(
            f"predicted run time {idle:.3g} s on an idle core exceeds the default budget of {DEFAULT_MAX_WALL_TIME:g} s: "
            f"{p.steps:.3g} steps of dt = {p.dt:.3g} {time_unit} (limited by {limit.name}) x {particles} particles; "
            f"lower the resolution or pass --max-wall-time {10 ** math.ceil(math.log10(idle)):g} to run it anyway")
    if max_wall_time is not None and p.predicted_wall_time > max_wall_time:
        remedy = limit.remedy or f"relax {limit.name}"
        # the advice first: a long formula must not push it past the one line's cap
        raise BudgetError(
            f"predicted run time {p.predicted_wall_time:.3g} s exceeds --max-wall-time {max_wall_time:g} s; to fit, "
            f"raise --max-wall-time, lower the resolution or {remedy}: {p.steps} steps of dt = {p.dt:.3g} {time_unit} "
            f"x {particles} particles (limited by {limit.name}: {limit.formula}) at {p.rate:.3g} particle-steps/s"
            + (f" x{p.load_factor:.2g} machine load" if p.load_factor > 1 else ""))


def repeat(p: Plan, runs: int, max_wall_time: float | None = None) -> Plan:
    """*p* as *runs* runs of its steps one after the other (configurations, a reference run): steps and predicted
    time multiplied, the budget checked again on the whole."""
    if runs > 1:
        p.steps = int(p.steps) * int(runs)
        p.predicted_wall_time = p.predict(p.steps)
        check_budget(p, max_wall_time)
    return p
