"""Argument checks shared by the analyses: typed errors, memory budget.

Every public analysis checks its arguments here so that misuse raises the
package's typed errors (:mod:`multiscale.errors`) with one line saying what
to do, instead of an ``AttributeError`` deep inside MDAnalysis.

Memory budget: an analysis predicts the memory its histograms and results
will take before it starts and refuses (:class:`~multiscale.errors.BudgetError`)
above :data:`MEMORY_BUDGET` bytes (1 GiB).  Raise it per analysis with
``memory_budget=BYTES`` or on the command line with ``--memory-budget MB``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from MDAnalysis.analysis.backends import BackendMultiprocessing

from ..errors import BudgetError, ParameterError, SelectionError

__all__ = ["MEMORY_BUDGET", "atom_groups", "atom_group", "integer", "real", "check_memory"]

#: Default memory budget of one analysis' histograms and results (bytes).
MEMORY_BUDGET = 1 << 30


def atom_group(g, what="selection"):
    """An MDAnalysis AtomGroup from ``g`` (AtomGroup, or anything with ``.atoms``)."""
    from MDAnalysis.core.groups import AtomGroup

    if isinstance(g, AtomGroup):
        return g
    if isinstance(g, str):
        raise SelectionError(f"{what} is the string {g[:60]!r}, not an AtomGroup; "
                             f"pass u.select_atoms({g[:60]!r})")
    atoms = getattr(g, "atoms", None)
    if isinstance(atoms, AtomGroup):
        return atoms
    raise SelectionError(f"{what} is a {type(g).__name__}, not an AtomGroup; "
                         "pass u.select_atoms(...) of an MDAnalysis Universe")


def atom_groups(groups, what="species"):
    """A non-empty list of non-empty AtomGroups of one Universe."""
    if isinstance(groups, str) or not hasattr(groups, "__iter__"):
        raise SelectionError(f"give a list of AtomGroups (one per {what}), not "
                             f"{type(groups).__name__}; e.g. [u.select_atoms('name W')]")
    out = [atom_group(g, f"{what} {k}") for k, g in enumerate(groups)]
    if not out:
        raise SelectionError(f"give at least one {what} selection")
    u = out[0].universe
    for k, g in enumerate(out):
        if len(g) == 0:
            raise SelectionError(f"{what} {k} selection matches no atoms; check --select")
        if g.universe is not u:
            raise SelectionError(f"all {what} selections must come from the same Universe")
    return out


def integer(value, name, minimum=None, maximum=None):
    """``value`` as an int within bounds (bools and non-integral numbers refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)) \
                and math.isfinite(value) and float(value).is_integer():
            value = int(value)
        else:
            raise ParameterError(f"{name}={value!r} must be an integer")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ParameterError(f"{name}={value} must be at least {minimum}")
    if maximum is not None and value > maximum:
        raise ParameterError(f"{name}={value} must be at most {maximum}")
    return value


def real(value, name, positive=False, nonnegative=False):
    """``value`` as a finite float (optionally > 0 or >= 0)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name}={value!r} must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{name}={value} must be finite")
    if positive and not value > 0:
        raise ParameterError(f"{name}={value:g} must be positive")
    if nonnegative and value < 0:
        raise ParameterError(f"{name}={value:g} must be >= 0")
    return value


def check_memory(predicted_bytes, budget, what):
    """Refuse a run whose predicted memory exceeds ``budget`` bytes.

    Raises
    ------
    BudgetError
        With the predicted figure and how to raise the budget.
    """
    budget = MEMORY_BUDGET if budget is None else budget
    if predicted_bytes > budget:
        raise BudgetError(
            f"{what} would need about {predicted_bytes / 2 ** 20:.4g} MB of memory, above the "
            f"budget of {budget / 2 ** 20:.4g} MB; use fewer bins or frames, or raise it with "
            "--memory-budget MB (memory_budget=BYTES in Python)")
    return predicted_bytes


class _ForkserverMultiprocessing(BackendMultiprocessing):
    """MDAnalysis' multiprocessing backend with workers started by a fork server.

    The builtin backend forks the calling process, threads and all: a lock
    that another thread (a progress bar's monitor, an I/O thread) held at the
    fork stays held in the child, which then waits forever (seen in the test
    suite: a forked worker blocked on a futex with its parent in ``Pool.map``).
    Fork-server workers are forked from a clean single-threaded server.
    """

    def apply(self, func, computations):
        import multiprocessing

        with multiprocessing.get_context("forkserver").Pool(processes=self.n_workers) as pool:
            return pool.map(func, computations)


class CheckedFrames:
    """Mixin for ``AnalysisBase`` subclasses: typed errors for bad ``start/stop/step``.

    MDAnalysis raises a bare ``ValueError`` for ``step=0`` or non-integers;
    this turns them into :class:`~multiscale.errors.ParameterError` before
    any frame is read, and refuses a selection that holds no frame.
    ``backend="multiprocessing"`` runs its workers from a fork server
    (:class:`_ForkserverMultiprocessing`).
    """

    def _configure_backend(self, backend, n_workers, unsupported_backend=False):
        chosen = super()._configure_backend(backend, n_workers, unsupported_backend)
        if type(chosen) is BackendMultiprocessing:
            return _ForkserverMultiprocessing(n_workers=chosen.n_workers)
        return chosen

    def _define_run_frames(self, trajectory, start=None, stop=None, step=None, frames=None):
        for name, v in (("start", start), ("stop", stop)):
            if v is not None:
                integer(v, name)
        if step is not None:
            integer(step, "step", minimum=1)
        try:
            slicer = super()._define_run_frames(trajectory, start, stop, step, frames)
        except (ValueError, TypeError, IndexError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ParameterError(f"bad frame selection ({msg}); check --start/--stop/--step") from None
        if len(np.arange(len(trajectory))[slicer]) == 0:
            raise ParameterError(f"no frames to analyse in start={start}, stop={stop}, step={step} "
                                 f"of {len(trajectory)} frames; check --start/--stop/--step")
        return slicer
