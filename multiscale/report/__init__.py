"""``multiscale report``: error-against-run-time tables (CSV + Markdown) and plots (PNG).

``report viscometer``
    A framework's viscometer at a ladder of resolutions (particles across the gap,
    the framework's ``sweep.ladder``: 8, 12, 16, 24, 32, 48, 64 for SPH) for one fluid: the encoding keeps the
    target viscosity fixed, so only the discretisation changes.  For each
    rung: wall time (s), particle-steps, both estimators (ν̂ half-time, ν̂
    fit), their error against the Richardson-extrapolated value (falls back
    on the finest rung when the extrapolation is not monotone) and against
    the target, the profile RMS; then the cheapest resolution meeting 5 %,
    2 % and 1 %.  Runs go through :mod:`multiscale.sweep` (resumable point
    files under ``OUT/viscometer_runs``), one worker by default so that the
    wall times are not perturbed by a concurrent run.

``report kbi``
    Kirkwood–Buff integrals :math:`G^\\infty_{ij}` of the shipped Martini
    mixture (``data/martini_mixture.gro/.xtc``) against the number of frames
    analysed (frames spread evenly over the trajectory, or its first frames
    with ``--sampling prefix``), with their block error, their deviation
    from the all-frames value and the analysis time.

Modules: :mod:`~multiscale.report.tables` (Richardson, cheapest rung, Markdown/CSV),
:mod:`~multiscale.report.convergence` (is a discretisation error resolved, and with which order),
:mod:`~multiscale.report.ladder`, :mod:`~multiscale.report.kbi`, :mod:`~multiscale.report.cli`.
"""

from multiscale.report.cli import add_subcommands
from multiscale.report.convergence import discretisation, monotone
from multiscale.report.kbi import KBI_FRAMES, kbi_report
from multiscale.report.ladder import viscometer_report
from multiscale.report.tables import THRESHOLDS, cheapest, markdown_table, richardson

__all__ = ["viscometer_report", "kbi_report", "richardson", "cheapest", "markdown_table", "add_subcommands",
           "THRESHOLDS", "KBI_FRAMES", "discretisation", "monotone"]
