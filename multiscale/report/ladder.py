"""``report viscometer``: a framework's viscometer over a ladder of resolutions, error against run time."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from multiscale.errors import ParameterError
from multiscale.report.tables import THRESHOLDS, cheapest, markdown_table, richardson, write_csv

__all__ = ["viscometer_report", "VISC_COLUMNS", "ROUTES"]

#: the three routes to nu that every rung measures, judged side by side:
#: (route, value column, stderr column, label, what it is)
ROUTES = (("fit", "nu_fit", "nu_fit_stderr", "ν̂ fit", "ν̂ fit (the whole transient profile, with a fitted start delay)"),
          # the seed report's own estimator (§3.2: nu from t_1/2): no fitted start delay, so the same functional
          # of every rung; the fit's delay is weakly identified (below one frame interval) and moves nu_fit
          ("half", "nu_half", "nu_half_stderr", "ν̂ half", "ν̂ half (the report's own estimator, ν = Fo½ d²/t½, "
                                                          "no fitted start delay)"),
          ("stress", "nu_stress", "nu_stress_stderr", "ν̂ stress", "ν̂ stress (the steady wall stress over ρ U0/d, "
                                                                  "the second route: no transient at all)"))
#: the result's key of each route's convergence law
CONVERGENCE_KEYS = {"fit": "convergence", "half": "convergence_half", "stress": "convergence_stress"}

VISC_COLUMNS = (("resolution", "N across gap", "d"), ("n_particles", "particles", "d"), ("n_steps", "steps", "d"),
                ("particle_steps", "particle-steps", ".3g"), ("wall_time", "wall time (s)", ".1f"),
                ("nu_half", "ν̂ half (m²/s)", ".4g"), ("nu_fit", "ν̂ fit (m²/s)", ".4g"),
                ("err_half", "err half", ".2%"), ("err_fit", "err fit", ".2%"),
                ("err_half_target", "half vs target", ".2%"), ("err_fit_target", "fit vs target", ".2%"),
                ("err_stress_target", "stress vs target", ".2%"),
                ("lag_time", "fit lag (s)", ".3g"), ("profile_rms", "profile RMS", ".3g"),
                ("status", "status", "s"))


def viscometer_report(out: str | Path, *, fluid: str | None = "oil", density: float | None = None,
                      viscosity: float | None = None, resolutions: Sequence[int] | None = None, workers: int = 1,
                      max_wall_time: float | None = 1800.0, resume: bool = True, log=print,
                      framework: str | None = None, dimension: int | None = None) -> dict:
    """Run the resolution ladder and write ``viscometer_report.{csv,md,png}`` in *out*.

    Parameters
    ----------
    out : path
    fluid : str, optional
        A named fluid (``forcefields/fluids.toml``); or give *density* (kg/m³)
        and *viscosity* (m²/s).
    resolutions : sequence of int
        Particles across the 1 mm gap.
    workers : int
        Dask workers (1 keeps the timings clean).
    max_wall_time : float
        Refuse rungs predicted to take longer (s).
    resume : bool
        Reuse finished rungs from an earlier report in *out*.
    framework : str, optional
        Any framework whose sweep declares a ladder (default ``registry.DEFAULT_FRAMEWORK``).
    dimension : int, optional
        The cell's dimension (SPH: 2 or 3; default the framework's), passed to every rung.

    Returns
    -------
    dict
        ``rows``, ``reference``, ``cheapest``, ``paths``.
    """
    from multiscale import registry
    from multiscale.fluid import load_fluid
    from multiscale.sweep import execute, grid

    fw = registry.get(framework or registry.DEFAULT_FRAMEWORK)
    if not fw.sweep.ladder or not fw.sweep.target_route:
        raise ParameterError(f"the {fw.name} framework declares no resolution ladder (its sweep.ladder), "
                             "so there is no viscometer report for it")
    vu = fw.units.viscosity
    out = Path(out).resolve()
    if viscosity is not None or density is not None:
        if viscosity is None or density is None:
            raise ParameterError("give both --density RHO (kg/m^3) and --viscosity NU (m^2/s), or --fluid NAME")
        rho, nu, name = float(density), float(viscosity), "custom"
    else:
        f = load_fluid(fluid or "oil")
        rho, nu, name = f.density, f.kinematic_viscosity, f.name
    cell = {} if dimension is None else {"dimension": int(dimension)}
    if cell and "dimension" not in fw.OPTIONS:
        raise ParameterError(f"the {fw.name} framework has no dimension option; drop --dimension")
    if cell:
        fw.options(**cell)   # the framework's own validation of the value
    resolutions = fw.ladder(**cell) if resolutions is None else resolutions
    resolutions = sorted({int(n) for n in resolutions})
    if not resolutions or resolutions[0] < 5:
        raise ParameterError("--resolutions must be integers >= 5 (particles across the gap)")
    from multiscale.fluid import Fluid

    held = fw.ladder_fixed(Fluid(name=name, density=rho, kinematic_viscosity=nu), **cell)   # only the discretisation changes
    points = grid(fw.name, [("resolution", resolutions)], fixed={"density": rho, "viscosity": nu, **cell, **held})
    meta = {"framework": fw.name, "design": "resolution ladder", "varied": ["resolution"],
            "reference": {"resolution": resolutions[-1]}, "fluid": name, **cell}
    summary = execute(points, out / "viscometer_runs", workers=workers, resume=resume, retry_failed=True,
                      max_wall_time=max_wall_time, plot=False, meta=meta, log=log)
    from multiscale.sweep import load_table

    t = load_table(summary.table)["table"]
    rows = []
    for i in range(len(t["hash"])):
        rows.append({"resolution": int(t["resolution"][i]), "n_particles": _int(t["n_particles"][i]),
                     "n_steps": _int(t["n_steps"][i]), "wall_time": float(t["wall_time"][i]),
                     "particle_steps": float(t["n_particles"][i] * t["n_steps"][i]),
                     "nu_half": float(t["nu_half"][i]), "nu_fit": float(t["nu_fit"][i]),
                     "nu_fit_stderr": float(t["nu_fit_stderr"][i]), "profile_rms": float(t["profile_rms"][i]),
                     # rungs run before the half-time had an error bar read nan (the fit below then weighs by scatter)
                     "nu_half_stderr": float(t["nu_half_stderr"][i]) if "nu_half_stderr" in t else math.nan,
                     "lag_time": float(t["lag_time"][i]),
                     # the second route (steady wall stress): no start delay and no transient at all
                     **{k: float(t[k][i]) if k in t else math.nan for k in ("nu_stress", "nu_stress_stderr")},
                     # the framework's encoded parameters that the table holds (q1 and c0 for sph)
                     **{k: float(t[k][i]) for k in ("q1", "c0") if k in t}, "dt": float(t["dt"][i]),
                     "converged": bool(t["converged"][i]), "status": str(t["status"][i]),
                     "reason": str(t["reason"][i])})
    rows.sort(key=lambda r: r["resolution"])
    done = [r for r in rows if r["status"] == "done"]
    ref = {k: richardson([r["resolution"] for r in done], [r[k] for r in done]) for k in ("nu_half", "nu_fit")}
    from multiscale.report.convergence import discretisation, monotone

    for r in rows:
        r["err_half"] = r["nu_half"] / ref["nu_half"]["value"] - 1.0
        r["err_fit"] = r["nu_fit"] / ref["nu_fit"]["value"] - 1.0
        for route, value, *_ in ROUTES:
            r[f"err_{route}_target"] = r[value] / nu - 1.0
    conv, mono = {}, {}
    for route, value, stderr, *_ in ROUTES:   # each route's law over the rungs that measured it
        have = [r for r in done if math.isfinite(r[value])]
        ns = [r["resolution"] for r in have]
        conv[route] = discretisation(ns, [r[value] for r in have], [r[stderr] for r in have], target=nu, unit=vu)
        mono[route] = monotone(ns, [r[f"err_{route}_target"] for r in have])
    best = {"fit": cheapest(done, "err_fit"), "half": cheapest(done, "err_half"),
            **{f"{route}_vs_target": cheapest(done, f"err_{route}_target") for route, *_ in ROUTES}}
    keys = ["resolution", "n_particles", "n_steps", "particle_steps", "wall_time", "dt",
            *(k for k in ("q1", "c0") if k in t), "nu_half", "nu_half_stderr",
            "nu_fit", "nu_fit_stderr", "lag_time", "nu_stress", "nu_stress_stderr", "err_half", "err_fit",
            "err_half_target", "err_fit_target", "err_stress_target",
            "profile_rms", "converged",
            "status", "reason"]
    csvp = write_csv(out / "viscometer_report.csv", rows, keys)
    dim = f", {cell['dimension']}D" if cell else ""
    md = [f"# Viscometer: error against run time ({fw.name}{dim}, {name}, ν target = {nu:.4g} {vu}, ρ = {rho:g})", "",
          f"Quick {fw.name}{dim} cell, the encoding holds ν fixed while the resolution changes"
          + (" (and " + ", ".join(f"{k} = {v:.4g}" for k, v in held.items()) + ", the default cell's)" if held else "")
          + ". Errors are "
          f"relative to the {ref['nu_fit']['method']} value of ν̂ fit = {ref['nu_fit']['value']:.5g} {vu} "
          f"({_order(ref['nu_fit'], len(done))}) and of ν̂ half = {ref['nu_half']['value']:.5g} {vu} "
          f"({ref['nu_half']['method']}, {_order(ref['nu_half'], len(done))}); 'fit vs target' is against the "
          "viscosity asked for (includes the viscosity-model error).", "",
          markdown_table(rows, VISC_COLUMNS), ""]
    for route, *_, what in ROUTES:
        md += [f"Convergence of {what} over its rungs (weighted fits of ν = ν∞ + A N^-p, "
               f"`multiscale.report.convergence`): {conv[route]['statement']}. Its error against the target "
               f"{mono[route]['statement']}.", ""]
    columns = [("fit", f"ν̂ fit vs {_refname(ref['nu_fit'])}"), ("half", f"ν̂ half vs {_refname(ref['nu_half'])}"),
               *((f"{route}_vs_target", f"{label} vs target") for route, _, _, label, _ in ROUTES)]
    md += ["Cheapest resolution meeting each tolerance (and every finer rung too):", "",
           "| tolerance | " + " | ".join(c for _, c in columns) + " |", "|---:|" + "---:|" * len(columns)]
    for thr in (f"{x:.0%}" for x in THRESHOLDS):
        cells = []
        for k, _ in columns:
            b = best[k][thr]
            is_ref = b is not None and k in ("fit", "half") and ref["nu_" + k]["method"] == "finest" \
                and b["resolution"] == done[-1]["resolution"]
            cells.append("not met" if b is None else
                         f"N = {b['resolution']} ({b['wall_time']:.1f} s)" + (" = the reference itself" if is_ref else ""))
        md.append(f"| {thr} | " + " | ".join(cells) + " |")
    failed = [r for r in rows if r["status"] != "done"]
    if failed:
        md += ["", "Rungs not run:", ""] + [f"- N = {r['resolution']}: {r['status']}: {r['reason']}" for r in failed]
    from multiscale.results import write_text_atomic

    mdp = write_text_atomic(out / "viscometer_report.md", "\n".join(md) + "\n")
    png = _plot_viscometer(done, ref, nu, out / "viscometer_report.png", vu)
    return {"framework": fw.name, **cell, "units": {"nu": vu, "wall_time": "s"}, "held": held, "rows": rows,
            "reference": ref, **{CONVERGENCE_KEYS[route]: conv[route] for route, *_ in ROUTES}, "monotone": mono,
            "cheapest": best, "target": nu,
            "paths": {"csv": str(csvp), "markdown": str(mdp), "plot": str(png), "table": summary.table}}


def _refname(r: dict) -> str:
    return "Richardson" if r["method"] == "richardson" else "finest rung"


def _int(x) -> int:
    return int(x) if np.isfinite(x) else 0


def _plot_viscometer(rows, ref, nu, path, unit) -> Path:
    from multiscale.plotting import pyplot, save_figure

    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.3))
    for key, mk, lab in (("err_fit", "o-", "ν̂ fit"), ("err_half", "s--", "ν̂ half-time"),
                         ("err_fit_target", "^:", "ν̂ fit vs target")):
        pts = [(r["wall_time"], abs(r[key]), r["resolution"]) for r in rows if math.isfinite(r[key]) and r[key] != 0]
        if pts:
            x, y, n = zip(*pts)
            a.loglog(x, y, mk, label=lab, ms=5)
            if key == "err_fit":
                for xi, yi, ni in pts:
                    a.annotate(f"N={ni}", (xi, yi), textcoords="offset points", xytext=(4, 3), fontsize=7)
    for thr in THRESHOLDS:
        a.axhline(thr, color="0.6", lw=0.8, ls=":")
    a.set_xlabel("wall time (s)")
    a.set_ylabel("|relative error|")
    a.set_title("error against run time")
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)
    n = [r["resolution"] for r in rows]
    b.semilogx(n, [r["nu_fit"] for r in rows], "o-", label="ν̂ fit")
    b.semilogx(n, [r["nu_half"] for r in rows], "s--", label="ν̂ half-time")
    b.axhline(ref["nu_fit"]["value"], color="C0", lw=0.8, label=f"ν̂ fit, {ref['nu_fit']['method']}")
    b.axhline(nu, color="k", lw=0.8, ls=":", label="target")
    b.set_xlabel("particles across the gap N")
    b.set_ylabel(f"ν̂ ({unit})")
    b.set_title("convergence with resolution")
    b.grid(True, which="both", alpha=0.3)
    b.legend(fontsize=7)
    return save_figure(fig, path)


def _order(ref: dict, rungs: int) -> str:
    """"order p = 1.93", or why there is none (an order needs three rungs; "nan" said nothing)."""
    p = ref.get("order")
    if p is not None and math.isfinite(p):
        return f"order p = {p:.2f}"
    return f"no order: {rungs} rung{'s' if rungs != 1 else ''} (an order needs 3)" if rungs < 3 else "no order fitted"
