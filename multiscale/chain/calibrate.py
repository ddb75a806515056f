r"""Correct the DPD repulsions until the DPD fluid's S(0) (and Gamma) match the input.

Each iterate runs a :class:`~multiscale.frameworks.dpd_mixture.DPDBox` and measures its trajectory
with :func:`~multiscale.chain.measure.measure` -- the same KirkwoodBuff and MSD code as
the molecular input.  The unknowns are solved in the variables the theory makes linear
(:mod:`.mapping`):

* :math:`a_{ii}` against :math:`\kappa^{-1} = 1/S(0)` (Groot-Warren slope :math:`2\alpha\rho`),
* :math:`\Delta a = a_{12} - a_{ii}` against :math:`\chi = (1-\Gamma)/(2x_1x_2)`
  (Groot-Warren slope 0.286 at :math:`\rho = 3`).

Each iterate samples its parameters in *segments*: independent boxes (new seed, same
parameters), each analysed on its own and pooled with the earlier segments of the iterate
(:meth:`~multiscale.analysis.KirkwoodBuff.pool`), whose S(0) and Gamma carry jackknife
errors over frame blocks (covariance of the G_ij kept; checked against the seed-to-seed
scatter, docs/chain.md).  After each segment the stopping rule reads the pooled values (``confidence`` *z*):

* both inside their tolerances with margin, :math:`|m| + z\sigma \le` tol -> accepted;
* one outside with margin, :math:`|m| - z\sigma >` tol, with at least ``min_segments``
  boxes pooled -> the iterate fails and the parameters move;
* otherwise one more segment, up to ``max_segments``; then the central values decide
  (all inside: accepted as ``marginal``; else the parameters move).

The move goes to the root estimated from *every* iterate so far, each weighted by its
pooled error (:func:`root_estimate`): a weighted straight-line fit in the theory-linear
variables when its slope is resolved to 15 %, else the weighted mean of the Newton root
estimates with the theory slope.  One 300 tau box's S(0) scatters by about 5 % (the
tolerance) at 1500 beads, so a step from one box alone follows the noise (measured:
a Newton step from the last iterate walked a_ii 48 -> 39 -> 43 -> 47).
A step is limited to a factor 2 in :math:`a_{ii}` and 1.5 kT/rc in :math:`\Delta a`.
The loop ends at the first accepted iterate, after ``max_iterations`` iterates, or when
``max_total_segments`` boxes have run (then the closest iterate is kept and ``converged``
is False).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from multiscale.frameworks.dpd_mixture import DPDBox, run_box
from multiscale.chain.mapping import EOS_ALPHA, chi_slope
from multiscale.chain.measure import measure

__all__ = ["calibrate", "misfit", "verdict", "root_estimate"]

_S0_FLOOR = 1e-4   # a noisy S(0) <= 0 is read as this (very incompressible) for the update


def misfit(m: dict, s0_target: float, gamma_target: float | None) -> dict:
    """Relative errors of an iterate's S(0) and Gamma against the targets."""
    out = {"s0": m["s0"] / s0_target - 1.0}
    if gamma_target is not None:
        out["gamma"] = m["gamma"] / gamma_target - 1.0
    return out


def verdict(mis: dict, err: dict, tol: dict, confidence: float = 1.5) -> str:
    r"""``'pass'``, ``'fail'`` or ``'more'`` (sample more) from relative misfits and their errors.

    Parameters
    ----------
    mis, err, tol : dict
        Relative misfit, its relative standard error and the tolerance per quantity
        (keys ``'s0'`` and optionally ``'gamma'``).
    confidence : float
        Margin *z* in standard errors: a pass needs :math:`|m| + z\sigma \le` tol for every
        quantity, a fail :math:`|m| - z\sigma >` tol for one of them.
    """
    keys = list(mis)
    if all(abs(mis[k]) + confidence * err[k] <= tol[k] for k in keys):
        return "pass"
    if any(abs(mis[k]) - confidence * err[k] > tol[k] for k in keys):
        return "fail"
    return "more"


def root_estimate(hist, target, theory_slope, resolved=0.15, spread=3.0):
    """Where y(x) = target, from every iterate [(x, y, sigma_y), ...] of one variable.

    A weighted (1/sigma²) straight-line fit through all iterates when its slope is resolved
    (relative error below ``resolved``) and within a factor ``spread`` of ``theory_slope``;
    otherwise the weighted mean of the Newton root estimates x_i + (target - y_i)/theory_slope
    (the noise of every iterate averages out instead of steering the next step).

    Returns
    -------
    (float, float)
        The root estimate and the slope used.
    """
    x, y, e = (np.array([h[k] for h in hist], dtype=float) for k in range(3))
    w = 1.0 / np.maximum(e, 1e-12) ** 2
    if len(hist) >= 2 and np.ptp(x) > 0:
        xm, ym = np.average(x, weights=w), np.average(y, weights=w)
        sxx = float(np.sum(w * (x - xm) ** 2))
        slope = float(np.sum(w * (x - xm) * (y - ym)) / sxx)
        slope_err = 1.0 / np.sqrt(sxx)
        if slope != 0 and slope_err < resolved * abs(slope) and 1.0 / spread < slope / theory_slope < spread:
            return float(xm + (target - ym) / slope), slope
    return float(np.average(x + (target - y) / theory_slope, weights=w)), theory_slope


def calibrate(params: dict, box: DPDBox, tol_s0: float = 0.05, tol_gamma: float = 0.10, max_iterations: int = 4,
              workdir=None, progress=None, log=print, kbi_step=None, max_segments: int = 4, confidence: float = 1.5,
              max_total_segments: int = 10, min_segments: int = 2) -> dict:
    """Iterate DPD runs until S(0) and Gamma match.

    Parameters
    ----------
    params : dict
        First guess from :func:`multiscale.chain.mapping.dpd_parameters` (``a_ii``, ``delta_a``,
        ``s0_target``, ``gamma_target``, ``x1`` for a binary, ``density``, ``gamma``).
    box : DPDBox
        Box template of one segment (size, times, seed); its ``a`` and ``seed`` are replaced.
    tol_s0, tol_gamma : float
        Relative tolerances on S(0) and Gamma.
    max_iterations : int
        Parameter sets tried.
    workdir : path, optional
        Parent directory of the segments' run directories (``iterate_k/segment_j``).
    progress : callable, optional
        ``progress(k)`` after each iterate (a stage bar).
    kbi_step : int, optional
        Analyse every ``kbi_step``-th frame in the KB integrals (the MSD uses every frame).
    max_segments : int
        Independent boxes pooled at most per iterate.
    confidence : float
        Margin *z* of the stopping rule (:func:`verdict`), in standard errors.
    max_total_segments : int
        Boxes run at most over all iterates.
    min_segments : int
        Boxes pooled at least before an iterate may fail (a pass may come earlier).

    Returns
    -------
    dict
        ``iterations`` (list of {a_ii, delta_a, a, s0, s0_err, gamma, gamma_err, misfit, verdict,
        n_segments, seeds, t_sampled, wall_time_lammps, ...}), ``best`` (index), ``converged``,
        ``params`` (the accepted a matrix etc.), ``run`` (the accepted iterate's first
        :class:`~multiscale.frameworks.dpd_mixture.BoxRun`) and ``measured`` (its pooled measure dict).
    """
    from pathlib import Path

    rho = float(params["density"])
    s0_t = float(params["s0_target"])
    g_t = params.get("gamma_target")
    binary = g_t is not None
    x1 = float(params.get("x1", 1.0))
    a, da = float(params["a_ii"]), float(params.get("delta_a", 0.0))
    hist_a, hist_da, iters, runs = [], [], [], []
    chi_t = (1.0 - g_t) / (2 * x1 * (1 - x1)) if binary else None
    tol = {"s0": tol_s0, "gamma": tol_gamma}
    converged = False
    total = 0
    for k in range(int(max_iterations)):
        amat = [[a, a + da], [a + da, a]] if binary else [[a]]
        pool, seeds, walls, first_run = [], [], [], None
        for j in range(int(max_segments)):
            seed = int(box.seed) + 17 * k + 1009 * j
            b = replace(box, a=amat, x=list(box.x), seed=seed)
            wd = Path(workdir) / f"iterate_{k}" / f"segment_{j}" if workdir is not None else None
            run = run_box(b, workdir=wd)
            total += 1
            first_run = first_run or run
            seeds.append(seed)
            walls.append(run.wall_time)
            groups = [run.universe.select_atoms(f"type {t + 1}") for t in range(len(b.x))]
            m = measure(groups, names=[f"dpd{t + 1}" for t in range(len(b.x))], by="atoms", diffusion=False,
                        step=kbi_step, pool=pool)
            mis = misfit(m, s0_t, g_t)
            err = {"s0": m["s0_err"] / s0_t}
            if binary:
                err["gamma"] = m["gamma_err"] / g_t
            v = verdict(mis, err, {q: tol[q] for q in mis}, confidence)
            if v == "fail" and len(pool) < min_segments:
                v = "more"       # one outlying box must not move the parameters alone
            if log:
                log(f"  iterate {k}.{j}: a_ii = {a:.4g}, delta_a = {da:.4g}, {len(pool)} box(es) -> "
                    f"S(0) = {m['s0']:.4g} ± {m['s0_err']:.2g} ({100 * mis['s0']:+.1f} %)"
                    + (f", Gamma = {m['gamma']:.4g} ± {m['gamma_err']:.2g} ({100 * mis['gamma']:+.1f} %)"
                       if binary else "") + f": {v}")
            if v != "more" or total >= max_total_segments:
                break
        if v == "more":      # out of boxes: the central values decide
            v = "marginal" if all(abs(mis[q]) <= tol[q] for q in mis) else "fail"
        rec = {"iteration": k, "a_ii": a, "delta_a": da, "a": amat, "s0": m["s0"], "s0_err": m["s0_err"],
               "s0_err_independent": m["s0_err_independent"], "misfit": mis, "misfit_err": err, "verdict": v,
               "n_segments": len(pool), "seeds": seeds, "seed": seeds[0], "t_sampled": len(pool) * float(box.t_sample),
               "n_frames_kbi": m["n_frames"], "wall_time_lammps": float(sum(walls)),
               "temperature": first_run.temperature, "pressure": first_run.pressure, "dt": b.step}
        if binary:
            rec.update(gamma=m["gamma"], gamma_err=m["gamma_err"], gamma_err_independent=m["gamma_err_independent"])
        iters.append(rec)
        runs.append((first_run, m))
        if progress:
            progress(k)
        if v in ("pass", "marginal"):
            converged = True
            break
        if k == max_iterations - 1 or total >= max_total_segments:
            break
        # Newton steps in the theory-linear variables (kappa^-1 = 1/S(0) against a_ii, chi against delta_a)
        s0v = max(m["s0"], _S0_FLOOR)
        hist_a.append((a, 1.0 / s0v, m["s0_err"] / s0v ** 2))
        a_new, _ = root_estimate(hist_a, 1.0 / s0_t, 2.0 * EOS_ALPHA * rho)
        a = min(max(a_new, 0.5 * a), 2.0 * a) if a > 0 else max(a_new, 0.0)
        if binary:
            hist_da.append((da, (1.0 - m["gamma"]) / (2 * x1 * (1 - x1)), m["gamma_err"] / (2 * x1 * (1 - x1))))
            da_new, _ = root_estimate(hist_da, chi_t, chi_slope(rho))
            da = min(max(da_new, da - 1.5), da + 1.5)
    score = [abs(r["misfit"]["s0"]) / tol_s0 + (abs(r["misfit"]["gamma"]) / tol_gamma if binary else 0.0)
             for r in iters]
    best = len(iters) - 1 if converged else int(min(range(len(iters)), key=score.__getitem__))
    run, m = runs[best]
    acc = iters[best]
    return {"iterations": iters, "best": best, "converged": converged, "run": run, "measured": m,
            "params": {"a": acc["a"], "a_ii": acc["a_ii"], "delta_a": acc["delta_a"], "gamma": float(params["gamma"]),
                       "density": rho, "kT": 1.0, "rc": 1.0, "mass": 1.0, "n_m": params.get("n_m"),
                       "chi_target": chi_t, "dt": acc["dt"]},
            "tolerances": {"s0": tol_s0, "gamma": tol_gamma if binary else None},
            "stopping_rule": {"confidence": confidence, "max_segments": max_segments,
                              "max_total_segments": max_total_segments, "segment_t_sample": float(box.t_sample)}}
