"""Wall confinement of a suspension cell: the gap over the body radius, and the default resolution it sets.

Between two walls a suspension's intrinsic viscosity is larger than the
unbounded value (Einstein's 2 for disks, 2.5 for spheres): the walls add the
disturbance flow's images.  Measured in the 2D cell (docs/suspensions.md,
disks of R_h = 2.74 h, three configurations at each of four fractions
<= 0.1, ``benchmarks/suspension_runs.py fractions|confinement``):

=============  ============  ===================  ==================
d / R_h        cell          [eta] (wall stress)  against Einstein 2
=============  ============  ===================  ==================
7.31           48 x 20       2.352 +- 0.051       +17.6 %
10.96          36 x 30       2.117 +- 0.051       +5.8 %
=============  ============  ===================  ==================

and in the 3D cell (spheres of R_h = 2.74 h, ``benchmarks/suspension_runs.py
spheres|spheres_confinement``):

=============  ============  ===================  ==================
d / R_h        cell          [eta] (wall stress)  against Einstein 2.5
=============  ============  ===================  ==================
5.85           16 x 17 x 14  2.330 +- 0.050       -6.8 %
7.31           16 x 21 x 11  2.400 +- 0.080       -4.0 % (2 fractions)
=============  ============  ===================  ==================

(in 3D the deviation is not a wall effect alone, and the two ratios agree
within their errors).  The stated bound: the default cell of a suspension
keeps ``d / R_h >=`` :data:`CONFINEMENT_MIN` of its dimension, the ratio at
which the measured [eta] is within 7 % of Einstein's (2D 10.96: +5.8 %; 3D
5.85: -6.8 %).  With the default radius, given in spacings, the gap is
resolved by more spacings (:func:`default_resolution`); a radius given in
metres or a resolution given by the user is kept, and the result's note
names the ratio and the deviation to expect (:func:`note`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CONFINEMENT_MIN", "MEASURED", "expected_excess", "default_resolution", "note"]

#: the default cell keeps the gap at least this many body radii, per dimension (the measured cells:
#: 2D 30 h / 2.74 h, 3D 16 h / 2.74 h; [eta] within 7 % of Einstein's there)
CONFINEMENT_MIN = {2: 10.9, 3: 5.8}
#: (d/R_h, excess of the intrinsic viscosity over Einstein's, its standard error), measured per dimension
MEASURED = {2: ((7.31, 0.176, 0.026), (10.96, 0.058, 0.026)),
            3: ((5.85, -0.068, 0.020), (7.31, -0.040, 0.032))}


def expected_excess(ratio: float, dimension: int = 2) -> float | None:
    """Excess of [eta] over Einstein's at gap/radius *ratio*, from the measured points (None: not measured).

    Where every measured excess of the dimension is positive (2D), a power law ``a (R_h/d)^p`` through
    the first and last points (p = 2.7 in 2D), an extrapolation outside them; otherwise (3D, where the
    excess is not a wall effect alone) linear between the points and the nearest point outside.
    """
    pts = MEASURED.get(int(dimension))
    if not pts or ratio <= 0:
        return None
    (r1, e1, _), (r2, e2, _) = pts[0], pts[-1]
    if len(pts) > 1 and all(e > 0 for _, e, _ in pts):
        p = math.log(e1 / e2) / math.log(r2 / r1)
        return float(e1 * (r1 / ratio) ** p)
    return float(np.interp(ratio, [r for r, _, _ in pts], [e for _, e, _ in pts]))


def default_resolution(radius_spacings: float, current: int, dimension: int = 2) -> int:
    """Spacings across the gap so that d / R_h >= :data:`CONFINEMENT_MIN` for a body of *radius_spacings* h.

    Never below *current* (the preset's resolution).
    """
    return max(int(current), int(math.ceil(CONFINEMENT_MIN[int(dimension)] * radius_spacings - 1e-9)))


def note(ratio: float, dimension: int = 2, *, raised_from: int | None = None, resolution: int | None = None) -> str:
    """One line for the result: the confinement ratio and what it does to the measured viscosity."""
    dim = int(dimension)
    einstein = 2.0 if dim == 2 else 2.5
    ex = expected_excess(ratio, dim)
    pts = MEASURED.get(dim, ())
    measured = "; ".join(f"{100 * e:+.1f} ± {100 * s:.1f} % at d/R_h = {r:.2f}" for r, e, s in pts)
    head = f"confinement d/R_h = {ratio:.2f}"
    if raised_from is not None and resolution is not None:
        head += (f" (resolution raised from {raised_from} to {resolution} spacings across the gap so that "
                 f"d/R_h >= {CONFINEMENT_MIN[dim]:g}; --resolution N keeps another)")
    if ex is None:
        return (f"{head}: the walls raise the intrinsic viscosity above Einstein's {einstein:g} by an amount not "
                f"measured in {dim}D (2D: {'; '.join(f'+{100 * e:.1f} % at {r:.2f}' for r, e, _ in MEASURED[2])})")
    lo, hi = pts[0][0] - 0.005, pts[-1][0] + 0.005
    model = all(e > 0 for _, e, _ in pts) and len(pts) > 1
    where = ("interpolated" if lo <= ratio <= hi else "extrapolated") if model else \
        ("interpolated" if lo <= ratio <= hi else "nearest measured point")
    advice = "" if ratio >= CONFINEMENT_MIN[dim] else (f"; widen the gap or lower the radius to d/R_h >= {CONFINEMENT_MIN[dim]:g} "
                                                   "for a smaller wall effect")
    return (f"{head}: expect the intrinsic viscosity {100 * ex:+.0f} % against Einstein's {einstein:g} "
            f"({where}; measured {measured}){advice}")
