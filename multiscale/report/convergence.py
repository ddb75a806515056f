"""Is a discretisation error resolved by a resolution ladder?  Weighted fits of :math:`v(N) = v_\\infty + A N^{-p}`.

:func:`multiscale.report.tables.richardson` extrapolates from the three finest
rungs and needs them monotone.  When the discretisation error is smaller than
the run-to-run scatter it is not, and its answer is only "no order".
:func:`discretisation` uses every rung and its error bar and says, in numbers,
either the order or why there is none:

.. math::

    v_k = v_\\infty + A N_k^{-p} + \\epsilon_k, \\qquad
    \\epsilon_k \\sim \\mathcal{N}(0, s^2 \\sigma_k^2)

is fitted by weighted least squares for fixed orders (1 and 2 by default);
the scale :math:`s^2 = \\max(1, \\chi^2/\\nu_{dof})` widens the rungs' stated
errors to their observed scatter.  The discretisation term is *resolved* when
:math:`|A| \\ge 2\\sigma_A` for some order; the order is then fitted freely.
Otherwise the term at the coarsest rung is bounded,
:math:`|A N_{min}^{-p}| + 2\\sigma_A N_{min}^{-p}`, and the statement names the
scatter that hides it.

Examples
--------
>>> import numpy as np
>>> n = np.array([8, 12, 16, 24, 32, 48])
>>> v = 1.0 + 0.5 * n ** -2.0
>>> c = discretisation(n, v, np.full(6, 1e-5))
>>> c["resolved"], round(c["order"], 2), round(c["value"], 6)
(True, 2.0, 1.0)
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["discretisation", "monotone"]


def _wls(n: np.ndarray, v: np.ndarray, s: np.ndarray, p: float) -> dict:
    x = n ** -p
    w = 1.0 / s ** 2
    X = np.column_stack([np.ones_like(x), x])
    XtW = X.T * w
    cov = np.linalg.inv(XtW @ X)
    beta = cov @ (XtW @ v)
    r = v - X @ beta
    dof = len(v) - 2
    chi2 = float(np.sum(w * r ** 2))
    scale = max(1.0, chi2 / dof) if dof > 0 else 1.0
    cov = cov * scale
    return {"order": float(p), "value": float(beta[0]), "value_err": float(math.sqrt(cov[0, 0])),
            "A": float(beta[1]), "A_err": float(math.sqrt(cov[1, 1])), "chi2_red": chi2 / dof if dof > 0 else math.nan,
            "resolved": bool(abs(beta[1]) >= 2.0 * math.sqrt(cov[1, 1]))}


def discretisation(n: Sequence[float], v: Sequence[float], stderr: Sequence[float], *,
                   orders: Sequence[float] = (1.0, 2.0), target: float | None = None, unit: str = "") -> dict:
    """Fit the ladder *v(n)* and say whether, and with which order, it converges.

    Parameters
    ----------
    n : sequence of float
        Resolutions (particles across the gap).
    v : sequence of float
        Measured values (e.g. ν̂ fit, m²/s).
    stderr : sequence of float
        Their standard errors (same unit); non-positive or missing ones take the median of the others.
    orders : sequence of float
        Fixed orders tried by the linear fits.
    target : float, optional
        The value asked for: the statement then gives the extrapolated value's offset from it.
    unit : str
        Unit of *v*, for the statement.

    Returns
    -------
    dict
        ``resolved`` (bool: a discretisation term is seen), ``converging`` (bool: it decays as a power
        law; a resolved trend that does not is described, not extrapolated), ``order`` and ``order_err`` (nan when not resolved), ``value`` and
        ``value_err`` (the extrapolated :math:`v_\\infty`), ``bound`` (relative size of the
        discretisation term at the coarsest rung: the fitted one when resolved, its 2σ upper bound
        otherwise), ``scatter`` (RMS relative residual about the best fixed-order fit), ``stderr``
        (median relative stated error), ``fits`` (one per fixed order), ``statement`` (one line).
    """
    n = np.asarray(n, float)
    v = np.asarray(v, float)
    s = np.asarray(stderr, float) if stderr is not None else np.full_like(v, np.nan)
    ok = np.isfinite(n) & np.isfinite(v) & (n > 0)
    n, v, s = n[ok], v[ok], s[ok]
    nan = float("nan")
    empty = {"resolved": False, "order": nan, "order_err": nan, "value": nan, "value_err": nan, "bound": nan,
             "scatter": nan, "stderr": nan, "fits": [], "n_rungs": int(len(n)), "converging": False}
    if len(n) < 3:
        return {**empty, "statement": f"{len(n)} finished rung(s): at least 3 are needed to fit a convergence law"}
    good = np.isfinite(s) & (s > 0)
    fill = float(np.median(s[good])) if good.any() else float(np.std(v)) or abs(float(v.mean())) * 1e-3
    s = np.where(good, s, fill)
    fits = [_wls(n, v, s, p) for p in orders]
    best = min(fits, key=lambda f: f["chi2_red"] if math.isfinite(f["chi2_red"]) else math.inf)
    nmin = float(n.min())
    scatter = float(np.sqrt(np.mean(((v - best["value"] - best["A"] * n ** -best["order"]) / best["value"]) ** 2)))
    rel_err = float(np.median(s / np.abs(v)))
    out = {**empty, "fits": fits, "scatter": scatter, "stderr": rel_err}
    resolved = [f for f in fits if f["resolved"]]
    u = f" {unit}" if unit else ""
    off = ""
    if resolved:
        f0 = min(resolved, key=lambda f: f["chi2_red"])
        from scipy.optimize import curve_fit

        try:
            popt, pcov = curve_fit(lambda x, vi, a, p: vi + a * x ** -p, n, v, p0=[f0["value"], f0["A"], f0["order"]],
                                   sigma=s, absolute_sigma=False, maxfev=20000)
            perr = np.sqrt(np.diag(pcov))
            free = {"value": float(popt[0]), "value_err": float(perr[0]), "A": float(popt[1]),
                    "order": float(popt[2]), "order_err": float(perr[2])}
        except (RuntimeError, ValueError):
            free = None
        if free is None or not (0.2 <= free["order"] <= 6.0) or not math.isfinite(free["order_err"]):
            # a trend, but not a decaying power law: say how v moves instead of extrapolating it
            order_ = np.argsort(n)
            ns, vs = n[order_], v[order_]
            total, last = vs[-1] / vs[0] - 1.0, vs[-1] / vs[-2] - 1.0
            before = vs[-2] / vs[-3] - 1.0
            grows = abs(last) > abs(before) and np.sign(last) == np.sign(total)
            if target:
                off = f"; the finest rung is {vs[-1] / target - 1:+.2%} from the target"
            out.update(resolved=True, converging=False, value=float(vs[-1]), value_err=float(s[order_][-1]),
                       bound=abs(total),
                       statement=(f"v moves with N but does not converge within the ladder (no order in [0.2, 6] fits "
                                  f"v_inf + A N^-p): {total:+.2%} from N = {ns[0]:g} to {ns[-1]:g}, {last:+.2%} over the "
                                  f"last interval ({ns[-2]:g} to {ns[-1]:g}) against {before:+.2%} over the one before"
                                  + (" (the steps grow: a drift, not a convergence)" if grows else "") + off))
            return out
        term = free["A"] * nmin ** -free["order"] / free["value"]
        if target:
            off = f"; {free['value'] / target - 1:+.2%} from the target"
        order_txt = f"{free['order']:.2f} ± {free['order_err']:.2f}"
        out.update(resolved=True, converging=True, order=free["order"], order_err=free["order_err"], value=free["value"],
                   value_err=free["value_err"], bound=abs(term),
                   statement=(f"converges with order p = {order_txt}: v_inf = {free['value']:.5g} ± "
                              f"{free['value_err']:.2g}{u}{off}; the discretisation term is {term:+.2%} at N = {nmin:g}"))
        return out
    p1 = fits[0]
    x = nmin ** -p1["order"]
    bound = (abs(p1["A"]) + 2.0 * p1["A_err"]) * x / abs(p1["value"])
    if target:
        dev, dev_err = p1["value"] / target - 1, p1["value_err"] / target
        off = (f"; v_inf is {dev:+.2%} ± {dev_err:.2%} from the target"
               + (" (an offset that does not shrink with N: the model's, not the discretisation's)"
                  if abs(dev) > 2 * dev_err else " (consistent with it)"))
    why = (f"the rungs scatter by {scatter:.2%} about the fit, more than their stated errors of {rel_err:.2%}"
           if scatter > rel_err else f"the rungs' stated errors ({rel_err:.2%}) are as large as the term")
    out.update(value=p1["value"], value_err=p1["value_err"], bound=bound,
               statement=(f"no discretisation error resolved over N = {nmin:g}-{float(n.max()):g}: "
                          f"v = v_inf + A N^-{p1['order']:g} gives A N^-{p1['order']:g} = "
                          f"{p1['A'] * x / p1['value']:+.2%} ± {p1['A_err'] * x / abs(p1['value']):.2%} at N = {nmin:g} "
                          f"(2σ bound {bound:.2%}); {why}, so no order can be measured{off}"))
    return out


def monotone(n: Sequence[float], err: Sequence[float]) -> dict:
    """Does ``|err|`` fall with every step of *n*?  The rungs where it does not, in numbers.

    Parameters
    ----------
    n : sequence of float
        Resolutions, any order (sorted here).
    err : sequence of float
        Relative errors against the target at those resolutions.

    Returns
    -------
    dict
        ``monotone`` (bool), ``rises`` (list of ``(n_before, n_after, rise)``: each step where ``|err|``
        grew, *rise* in points of relative error), ``statement`` (one clause: "falls monotonically
        from N = 8 to 64" or where it rises).

    Examples
    --------
    >>> monotone([8, 16, 32], [-0.03, -0.01, -0.004])["statement"]
    'falls monotonically from N = 8 to 32 (|error| 3.00% -> 0.40%)'
    >>> monotone([8, 16, 32], [-0.03, -0.01, -0.012])["rises"]
    [(16.0, 32.0, 0.002)]
    """
    pairs = sorted((float(a), float(b)) for a, b in zip(n, err) if math.isfinite(a) and math.isfinite(b))
    if len(pairs) < 2:
        return {"monotone": False, "rises": [], "statement": f"is on {len(pairs)} rung(s): no trend to judge"}
    rises = [(a[0], b[0], round(abs(b[1]) - abs(a[1]), 12)) for a, b in zip(pairs, pairs[1:]) if abs(b[1]) >= abs(a[1])]
    span = f"from N = {pairs[0][0]:g} to {pairs[-1][0]:g} (|error| {abs(pairs[0][1]):.2%} -> {abs(pairs[-1][1]):.2%})"
    if not rises:
        return {"monotone": True, "rises": [], "statement": f"falls monotonically {span}"}
    where = ", ".join(f"N = {a:g} -> {b:g} by {r:.2%}" for a, b, r in rises)
    return {"monotone": False, "rises": rises, "statement": f"does not fall at every rung {span}: it rises at {where}"}
