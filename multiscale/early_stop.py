"""When to end the measured stage of a start-up viscometer: the transient early-stop rule.

The viscosity is fixed by the start-up transient, not by the steady state:
the whole-profile fit (:func:`multiscale.couette.fit_profiles`) of the
frames recorded up to a Fourier number :math:`t^* = \\nu t/d^2` of a few
half-times already holds the answer, and the frames after it only confirm
the steady profile.  :func:`decide` is the rule the viscometer applies to the
history of fits it makes while the run goes on:

1. enough transient: the last frame is at :math:`t^* \\ge` ``min_fourier``
   (default one half-time, :math:`Fo_{1/2} = 0.0947`: the mid-plane has
   reached a quarter of :math:`U_0`, so ν half is measurable too);
2. precise: the fit's relative standard error is below ``tolerance``;
3. settled: an earlier fit made with at most ``window`` (default 0.8) of
   the present transient (in :math:`t^*`) agrees with the present one to
   ``drift`` x ``tolerance`` (default a quarter): the last fifth of the
   data no longer moves the answer by more than a quarter of the tolerance.

The settled fit, not an elapsed :math:`t^*`, decides.  Replayed on five
full-length SPH runs (the Table 4 fluid at N = 20 and 50, oil and water in
the 2D quick cell, oil in 3D; docs/viscometer.md, "Early stop"), this rule stops within 1.3 % of the full-length ν̂ (the
rule before it, :math:`t^* \\ge 0.15` and a drift of half the tolerance:
within 1.5 %), earlier where the fit settles early (water: t* = 0.096
against 0.152) and later where it does not (Table 4 fluid at N = 20:
0.28 against 0.20, +0.38 % against +1.19 %).  A floor of one half-time with
the old drift stopped up to +2.2 % off (3D), so both changed together.

Pure functions, no I/O: the viscometer calls :func:`decide` between chunks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from multiscale.couette.solution import FO_HALF
from multiscale.errors import ParameterError

__all__ = ["Estimate", "Decision", "decide", "MIN_FOURIER", "WINDOW", "DRIFT"]

MIN_FOURIER = FO_HALF   # t* reached before any stop: one half-time, u*(t, 1/2) = 1/4
WINDOW = 0.8            # the reference fit used at most this fraction of the present t*
DRIFT = 0.25            # ... and must agree to DRIFT x tolerance (0.5 % at the default 2 %)


@dataclass(frozen=True)
class Estimate:
    """One fit made during the run.

    Attributes
    ----------
    t_star : float
        Fourier number of the last frame used, :math:`\\nu (t - t_{lag})/d^2` (-).
    nu : float
        Fitted kinematic viscosity (framework units, m²/s for SPH).
    nu_stderr : float
        Its standard error (same units).
    step : int
        Time step of the last frame used.
    """

    t_star: float
    nu: float
    nu_stderr: float
    step: int = 0


@dataclass(frozen=True)
class Decision:
    """Whether to stop, and why (``reason`` is one line for the run's notes)."""

    stop: bool
    reason: str
    drift: float = float("nan")


def decide(history: Sequence[Estimate], tolerance: float, *, min_fourier: float = MIN_FOURIER,
           window: float = WINDOW, drift: float = DRIFT) -> Decision:
    """Apply the early-stop rule to the fits made so far (oldest first).

    Parameters
    ----------
    history : sequence of Estimate
        Fits made during the run, in the order they were made.
    tolerance : float
        Requested relative precision of ν (e.g. 0.02).
    min_fourier : float
        Smallest :math:`t^*` of the last frame at which the run may stop.
    window : float
        The reference fit must have used at most this fraction of the present :math:`t^*`.
    drift : float
        Largest accepted relative change between the reference and the present fit, in units of *tolerance*.

    Returns
    -------
    Decision
    """
    if not (0 < tolerance < 1):
        raise ParameterError(f"tolerance must be in (0, 1), got {tolerance!r}")
    if not (0 < window < 1) or not drift > 0 or not min_fourier >= 0:
        raise ParameterError(f"early stop needs 0 < window < 1, drift > 0, min_fourier >= 0; "
                             f"got {window!r}, {drift!r}, {min_fourier!r}")
    good = [e for e in history if math.isfinite(e.nu) and e.nu > 0 and math.isfinite(e.t_star)]
    if not good:
        return Decision(False, "no fit yet")
    now = good[-1]
    if now.t_star < min_fourier:
        return Decision(False, f"t* = {now.t_star:.3f} < {min_fourier:g}")
    rel_err = now.nu_stderr / now.nu if math.isfinite(now.nu_stderr) else math.inf
    if rel_err >= tolerance:
        return Decision(False, f"stderr/nu = {rel_err:.3g} >= {tolerance:g}")
    earlier = [e for e in good[:-1] if e.t_star <= window * now.t_star]
    if not earlier:
        return Decision(False, f"no fit at t* <= {window:g} x {now.t_star:.3f} to compare with")
    ref = earlier[-1]
    change = abs(now.nu / ref.nu - 1.0)
    if change >= drift * tolerance:
        return Decision(False, f"nu moved {change:.2%} since t* = {ref.t_star:.3f} (limit {drift * tolerance:.2%})",
                        change)
    return Decision(True, f"transient converged at t* = {now.t_star:.3f}: nu moved {change:.2%} since "
                          f"t* = {ref.t_star:.3f} (limit {drift * tolerance:.2%}), stderr/nu = {rel_err:.2g}", change)
