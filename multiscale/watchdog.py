"""Detect numerical blow-ups while a run is going, and stop it with a diagnosis.

Called between chunks of an in-process run (``engine.run_deck(on_chunk=...)``)
it reads positions and velocities straight from LAMMPS and checks, in order:

* ``nan``: a non-finite position or velocity;
* ``lost_particles``: fewer atoms than at the start;
* ``wall_penetration``: a fluid particle beyond a wall plane;
* ``velocity_blowup``: a speed above ``v_max`` (a multiple of the fastest
  physical speed of the scene);
* ``kinetic_energy``: the total kinetic energy above ``ke_max`` (energy
  pumped in by an unstable integrator before any one particle is fast);
* ``density_excursion``: a per-atom density outside ``rho_range``.

Each raises :class:`~multiscale.errors.InstabilityError` naming the step,
the criterion and up to five particle ids involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multiscale.errors import InstabilityError

__all__ = ["Limits", "Watchdog"]


@dataclass
class Limits:
    """Thresholds for one scene (framework units).

    Parameters
    ----------
    fluid_types : tuple of int
        Atom types checked for penetration and density.
    y_range : (float, float) or None
        Fluid particles must stay inside (the wall planes).
    v_max : float or None
        Largest plausible particle speed.
    rho_range : (float, float) or None
        Accepted per-atom density (needs *rho_compute*).
    rho_compute : str or None
        ID of a per-atom compute holding density (e.g. ``smd/rho``).
    ke_max : float or None
        Largest plausible total kinetic energy (LAMMPS thermo ``ke``, energy units).
    """

    fluid_types: tuple = (1,)
    y_range: tuple | None = None
    v_max: float | None = None
    rho_range: tuple | None = None
    rho_compute: str | None = None
    ke_max: float | None = None


class Watchdog:
    """Callable for ``engine.run_deck(on_chunk=...)``."""

    def __init__(self, limits: Limits, stage: str = ""):
        self.limits = limits
        self.stage = stage
        self.natoms0: int | None = None
        self.ids0: np.ndarray | None = None
        self.checks = 0

    def _fail(self, step, criterion, what, ids):
        ids = [int(i) for i in np.asarray(ids).ravel()[:5]]
        where = f" (particles {', '.join(map(str, ids))})" if ids else ""
        raise InstabilityError(f"watchdog stopped the run at step {step}: {criterion}: {what}{where}",
                               step=step, criterion=criterion, particles=ids)

    def __call__(self, lmp, step: int) -> None:
        if lmp is None:  # subprocess run: nothing to read in memory
            return
        self.checks += 1
        lim = self.limits
        natoms = int(lmp.get_natoms())
        if self.natoms0 is None:
            self.natoms0 = natoms
            self.ids0 = np.sort(np.array(lmp.numpy.extract_atom("id")[:int(lmp.extract_global("nlocal"))]))
        nlocal = int(lmp.extract_global("nlocal"))
        x = np.array(lmp.numpy.extract_atom("x")[:nlocal])
        v = np.array(lmp.numpy.extract_atom("v")[:nlocal])
        ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
        types = np.array(lmp.numpy.extract_atom("type")[:nlocal])
        bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
        if bad.any():
            self._fail(step, "nan", f"{int(bad.sum())} particles have non-finite position or velocity", ids[bad])
        if natoms < self.natoms0 or len(ids) < len(self.ids0):
            lost = np.setdiff1d(self.ids0, ids)
            self._fail(step, "lost_particles", f"{max(self.natoms0 - natoms, len(lost))} of {self.natoms0} "
                       "particles left the box", lost)
        fluid = np.isin(types, lim.fluid_types)
        if lim.y_range is not None:
            lo, hi = lim.y_range
            out = fluid & ((x[:, 1] < lo) | (x[:, 1] > hi))
            if out.any():
                self._fail(step, "wall_penetration",
                           f"{int(out.sum())} fluid particles crossed a wall plane (y outside [{lo:.4g}, {hi:.4g}])", ids[out])
        if lim.v_max is not None:
            speed = np.linalg.norm(v, axis=1)
            fast = speed > lim.v_max
            if fast.any():
                order = np.argsort(-speed[fast])
                self._fail(step, "velocity_blowup",
                           f"max speed {speed.max():.3g} exceeds {lim.v_max:.3g}", ids[fast][order])
        if lim.ke_max is not None:
            ke = float(lmp.get_thermo("ke"))
            if not (ke <= lim.ke_max):
                speed = np.linalg.norm(v, axis=1)
                self._fail(step, "kinetic_energy", f"total kinetic energy {ke:.3g} exceeds {lim.ke_max:.3g} "
                           f"(x{ke / lim.ke_max:.3g}); fastest", ids[np.argsort(-speed)])
        if lim.rho_range is not None and lim.rho_compute:
            from lammps import LMP_STYLE_ATOM, LMP_TYPE_VECTOR

            rho = np.array(lmp.numpy.extract_compute(lim.rho_compute, LMP_STYLE_ATOM, LMP_TYPE_VECTOR)[:nlocal])
            lo, hi = lim.rho_range
            off = fluid & ((rho < lo) | (rho > hi) | ~np.isfinite(rho))
            if off.any():
                self._fail(step, "density_excursion",
                           f"{int(off.sum())} fluid particles have density outside [{lo:.4g}, {hi:.4g}] "
                           f"(extremes {np.nanmin(rho[fluid]):.4g}, {np.nanmax(rho[fluid]):.4g})", ids[off])
