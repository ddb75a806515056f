"""Calibrate the SPH viscosity model from the report's control-variables sweep.

1. Runs (or resumes) ``multiscale sweep sph --design control-variables``:
   U0, d, q1, c0, h each at x/x̄ = 0.1, 0.2, 0.5, 2, 5, 10 around the quick
   cell (q1 = 10, c0 = 0.2 m/s, h = 5e-5 m, d = 1 mm, U0 = 1 mm/s), 31 points.
2. Fits ν̂ = C q1 c0 h (or the power law C q1^a c0^b h^c if the data demand it,
   :func:`multiscale.viscosity_model.fit`) to the converged points of the q1,
   c0 and h axes (the U0 and d axes test invariances the model does not have
   parameters for: their residuals are reported, not fitted).  Points whose
   residual exceeds ``--tolerance`` are dropped one at a time from the ends of
   their axis, which narrows the validity range instead of bending the fit.
3. Writes ``data/sph_viscosity_model.json`` (``--model``) and a Markdown
   summary ``OUT/calibration.md``.
4. With ``--check NU1,NU2,...``: the closed loop -- runs the quick viscometer
   on a fluid of each viscosity encoded with the new model and prints the
   error of ν̂ fit.

With ``--dimension 3``: a small control-variables design in the 3D cell (the
3D quick cell is ~30x dearer per point than the 2D one): the reference
q1 = 10, c0 = 0.2 m/s, h = d/16, then q1 x0.5/x2, c0 x0.5/x2 and h = d/12,
d/20 (7 points, run one at a time through :class:`multiscale.Viscometer`,
resumable from ``OUT/points3d.json``), fitted and written the same way.

Usage::

    python workflows/calibrate_sph.py --out out/calibrate_sph --workers 2 --force local   # the shipped 2D model
    python workflows/calibrate_sph.py --out out/calibrate_sph --check 7e-6,2.5e-5,6e-5
    python workflows/calibrate_sph.py --dimension 3 --out out/calibrate_sph3d --check 1.2e-5,3e-5,5e-5

About 5-10 minutes on 2 cores (8 of the 31 points are refused up front:
2 or 4 particles across the gap, or predicted longer than --max-wall-time).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from multiscale import sweep, viscosity_model as vm  # noqa: E402
from multiscale.results import provenance, write_text_atomic  # noqa: E402

FIT_AXES = (None, "q1", "c0", "spacing")
#: the 3D design: (axis, level, q1, c0 (m/s), particles across the 1 mm gap)
DESIGN_3D = ((None, 1.0, 10.0, 0.2, 16), ("q1", 0.5, 5.0, 0.2, 16), ("q1", 2.0, 20.0, 0.2, 16),
             ("c0", 0.5, 10.0, 0.1, 16), ("c0", 2.0, 10.0, 0.4, 16), ("spacing", 16 / 12, 10.0, 0.2, 12),
             ("spacing", 16 / 20, 10.0, 0.2, 20),
             # the c0 of a 3D oil (nu = 5.2e-5 at q1 = 10, h = d/16: c0 = 0.55 m/s) lay outside [0.1, 0.4]
             ("c0", 3.0, 10.0, 0.6, 16), ("c0", 4.0, 10.0, 0.8, 16),
             # q1 at the 3D oil's c0: the residual follows s = q1 h/d (the ratio of the sound crossing time to
             # the viscous time), which a resolution ladder at fixed c0 holds; these three pin it there
             ("s", 0.5, 5.0, 0.545, 16), ("s", 1.0, 10.0, 0.545, 16), ("s", 2.0, 20.0, 0.545, 16))


def sweep_3d(out: Path, log=print) -> list[dict]:
    """Run (or reuse) the 3D design points; rows for :func:`multiscale.viscosity_model.fit`."""
    import json
    import time

    import multiscale as ms

    out.mkdir(parents=True, exist_ok=True)
    store = out / "points3d.json"
    done = json.loads(store.read_text()) if store.exists() else {}
    rows = []
    for axis, level, q1, c0, n in DESIGN_3D:
        key = f"q1={q1:g},c0={c0:g},N={n}"
        if key not in done:
            enc = ms.generic(params={"density": 1000.0, "q1": q1, "c0": c0, "spacing": 1e-3 / n}, framework="sph",
                             dimension=3, preset="quick")
            t0 = time.perf_counter()
            res = ms.Viscometer(enc).run()
            done[key] = {"hash": key, "axis": axis, "level": level, "q1": q1, "c0": c0, "spacing": 1e-3 / n,
                         "gap": 1e-3, "wall_speed": res.wall_speed, "nu": res.nu_fit, "nu_half": res.nu_half,
                         "nu_stress": res.extra.get("nu_stress"), "nu_fit_stderr": res.nu_fit_stderr,
                         "profile_rms": res.profile_rms, "converged": res.converged, "reynolds": res.reynolds,
                         "mach": res.mach, "n_particles": res.n_particles, "n_steps": res.n_steps,
                         "wall_time": time.perf_counter() - t0}
            write_text_atomic(store, json.dumps(done, indent=1))
            log(f"3D {key}: nu_fit = {res.nu_fit:.4g} m^2/s, converged = {res.converged}, {done[key]['wall_time']:.0f} s")
        rows.append(done[key])
    return rows


def fit_rows(table: dict, estimator: str = "nu_fit") -> tuple[list[dict], list[dict]]:
    """(rows for the fit: q1/c0/h axes + reference, converged; rows of the invariance axes U0/d)."""
    fit, inv = [], []
    for i in range(len(table["hash"])):
        if table["status"][i] != "done":
            continue
        r = {"hash": str(table["hash"][i]), "axis": str(table["axis"][i]) or None, "level": float(table["level"][i]),
             "q1": float(table["q1"][i]), "c0": float(table["c0"][i]), "spacing": float(table["spacing"][i]),
             "gap": float(table["gap"][i]), "wall_speed": float(table["wall_speed"][i]),
             "nu": float(table[estimator][i]), "nu_fit_stderr": float(table["nu_fit_stderr"][i]),
             "converged": bool(table["converged"][i]), "reynolds": float(table["reynolds"][i]),
             "mach": float(table["mach"][i])}
        if not (r["nu"] > 0 and math.isfinite(r["nu"])):
            continue
        (fit if r["axis"] in FIT_AXES and r["converged"] else inv).append(r)
    return fit, inv


def trim(rows: list[dict], tolerance: float, estimator: str, force: str | None):
    """Fit; while the worst residual exceeds *tolerance*, drop the worst end-of-axis point and refit."""
    dropped = []
    while True:
        entry = vm.fit(rows, estimator=estimator, force=force)
        worst = max(entry["points"], key=lambda p: abs(p["relative_residual"]))
        if abs(worst["relative_residual"]) <= tolerance or len(rows) <= 4:
            return entry, dropped
        # only the outermost level of an axis may go (the validity range shrinks from its ends)
        ends = []
        for axis in ("q1", "c0", "spacing"):
            on = sorted((r for r in rows if r["axis"] == axis), key=lambda r: r["level"])
            ends += [on[0], on[-1]] if on else []
        cand = [r for r in ends if r["hash"] == worst["hash"]]
        if not cand:
            return entry, dropped
        rows = [r for r in rows if r["hash"] != worst["hash"]]
        dropped.append({**cand[0], "relative_residual": worst["relative_residual"]})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/calibrate_sph", help="sweep directory")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-wall-time", type=float, default=600.0, help="refuse points predicted longer (s)")
    ap.add_argument("--estimator", choices=("nu_fit", "nu_half"), default="nu_fit")
    ap.add_argument("--tolerance", type=float, default=0.05, help="largest accepted relative residual")
    ap.add_argument("--force", choices=("linear", "power", "local"),
                    help="skip the linear/power-law choice (local: the response surface in ln c0 and ln q1 h/d)")
    ap.add_argument("--model", default=str(ROOT / "data" / "sph_viscosity_model.json"))
    ap.add_argument("--no-write", action="store_true", help="fit and report, leave the model file alone")
    ap.add_argument("--check", help="closed-loop targets NU1,NU2,... (m^2/s) to verify after the refit")
    ap.add_argument("--dimension", type=int, choices=(2, 3), default=2)
    args = ap.parse_args(argv)

    out = Path(args.out)
    if args.dimension == 3:
        return main_3d(args, out)
    points = sweep.control_variables("sph")
    from multiscale import registry

    spec = registry.get("sph").sweep   # the framework owns its design axes and reference point
    meta = {"framework": "sph", "design": "control-variables", "varied": list(spec.design_axes),
            "reference": {k: spec.reference[k] for k in spec.design_axes}, "preset": "quick"}
    summary = sweep.execute(points, out, workers=args.workers, resume=True, max_wall_time=args.max_wall_time,
                            meta=meta, log=lambda s: print(s, file=sys.stderr, flush=True))
    print(f"sweep: {summary.n_points} points, {summary.done} run now, {summary.skipped} reused, "
          f"{summary.n_failed} failed/refused, {summary.wall_time:.0f} s")
    for key, why in summary.failed.items():
        print(f"  {key}: {why[:200]}")
    table = sweep.load_table(out)["table"]
    rows, inv = fit_rows(table, args.estimator)
    entry, dropped = trim(rows, args.tolerance, args.estimator, args.force)
    entry["source"] = (f"multiscale sweep --design control-variables (quick cell, {entry['residuals']['n_points']} "
                       f"points, {args.estimator}); workflows/calibrate_sph.py")
    # the encoding's default q1: the design's reference point (the cell the control variables are built
    # around), not the middle of whatever range the trimmed fit happens to keep
    entry["q1_centre"] = float(spec.reference["q1"])
    entry["dropped"] = dropped
    entry["invariance_checks"] = [{**{k: r[k] for k in ("hash", "axis", "level", "gap", "wall_speed", "nu",
                                                         "reynolds", "mach", "converged")},
                                   "relative_residual": vm.predict(entry, r["q1"], r["c0"], r["spacing"]) / r["nu"] - 1}
                                  for r in inv]
    entry["relation"] = (f"calibrated ({entry['form']}, {entry['residuals']['n_points']} viscometer points, "
                         f"{args.estimator}, RMS residual {entry['residuals']['rms']:.1%}): " + vm.describe(entry))
    lines = ["# SPH viscosity model calibration", "", entry["relation"], "",
             f"linear C = {entry['alternatives']['linear']['C']:.5g} (RMS residual "
             f"{entry['alternatives']['linear']['rms_relative_residual']:.2%})"]
    if "power" in entry["alternatives"]:
        pw = entry["alternatives"]["power"]
        lines.append(f"power law C = {pw['C']:.5g}, exponents " + ", ".join(
            f"{k} {pw['exponents'][k]:.3f} ± {pw['exponent_stderr'][k]:.3f}" for k in vm.MODEL_KEYS)
            + f" (RMS residual {pw['rms_relative_residual']:.2%})")
    lines += ["", f"choice: {entry['form']} ({entry['choice_rule']})", "",
              "| axis | x/x̄ | q1 | c0 (m/s) | h (m) | ν̂ (m²/s) | model (m²/s) | residual |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    axis_of = {r["hash"]: (r["axis"], r["level"]) for r in rows + inv}
    for p in entry["points"]:
        ax, lv = axis_of.get(p["hash"], ("?", float("nan")))
        lines.append(f"| {ax or 'reference'} | {lv:g} | {p['q1']:g} | {p['c0']:g} | {p['spacing']:g} | {p['nu']:.4g} | "
                     f"{p['predicted']:.4g} | {p['relative_residual']:+.2%} |")
    if dropped:
        lines += ["", "Dropped from the fit (residual above tolerance; outside the validity range):", ""]
        lines += [f"- {d['axis']} x{d['level']:g} (q1 = {d['q1']:g}, c0 = {d['c0']:g}, h = {d['spacing']:g}): "
                  f"{d['relative_residual']:+.1%}" for d in dropped]
    lines += ["", "Not fitted: the U0 and d axes (invariance checks) and unconverged points", "",
              "| axis | x/x̄ | ν̂ (m²/s) | Re | Ma | converged | model residual |", "|---|---:|---:|---:|---:|---|---:|"]
    lines += [f"| {c['axis']} | {c['level']:g} | {c['nu']:.4g} | {c['reynolds']:.3g} | {c['mach']:.3g} | "
              f"{c['converged']} | {c['relative_residual']:+.2%} |" for c in entry["invariance_checks"]]
    lines += ["", "Validity range: " + ", ".join(f"{k} in [{v[0]:.3g}, {v[1]:.3g}]" for k, v in entry["valid"].items())]
    report = "\n".join(lines) + "\n"
    write_text_atomic(out / "calibration.md", report)
    print(report)
    if not args.no_write:
        vm.write_model(args.model, entry, provenance={k: v for k, v in provenance(sweep=str(out)).items()
                                                      if k not in ("argv",)})
        print(f"wrote {args.model}")
    if args.check:
        return closed_loop([float(x) for x in args.check.split(",")])
    return 0


def main_3d(args, out: Path) -> int:
    """The 3D calibration: small design, fit, model entry ``by_dimension["3"]``, optional closed loop."""
    rows = [r for r in sweep_3d(out, log=lambda m: print(m, file=sys.stderr, flush=True)) if r["converged"]]
    entry, dropped = trim(rows, args.tolerance, args.estimator, args.force)
    entry["dimension"] = 3
    entry["source"] = (f"workflows/calibrate_sph.py --dimension 3 (3D quick cell, {entry['residuals']['n_points']} "
                       f"points, {args.estimator})")
    entry["q1_centre"] = 10.0
    entry["dropped"] = dropped
    entry["relation"] = (f"calibrated 3D ({entry['form']}, {entry['residuals']['n_points']} viscometer points, "
                         f"{args.estimator}, RMS residual {entry['residuals']['rms']:.1%}): " + vm.describe(entry))
    lines = ["# SPH viscosity model calibration, 3D cell", "", entry["relation"], ""]
    if "power" in entry["alternatives"]:
        pw = entry["alternatives"]["power"]
        lines.append(f"power law C = {pw['C']:.5g}, exponents " + ", ".join(
            f"{k} {pw['exponents'][k]:.3f} ± {pw['exponent_stderr'][k]:.3f}" for k in vm.MODEL_KEYS)
            + f" (RMS residual {pw['rms_relative_residual']:.2%})")
    lines += ["", "| axis | q1 | c0 (m/s) | h (m) | ν̂ fit (m²/s) | ν̂ half | ν̂ stress | model | residual |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    by = {r["hash"]: r for r in rows}
    for pt in entry["points"]:
        r = by[pt["hash"]]
        lines.append(f"| {r['axis'] or 'reference'} | {r['q1']:g} | {r['c0']:g} | {r['spacing']:.4g} | {r['nu']:.4g} | "
                     f"{r['nu_half']:.4g} | {(r['nu_stress'] or float('nan')):.4g} | {pt['predicted']:.4g} | "
                     f"{pt['relative_residual']:+.2%} |")
    report = "\n".join(lines) + "\n"
    write_text_atomic(out / "calibration.md", report)
    print(report)
    if not args.no_write:
        vm.write_model(args.model, entry, dimension=3, provenance={k: v for k, v in provenance(sweep=str(out)).items()
                                                                   if k not in ("argv",)})
        print(f"wrote {args.model}")
    if args.check:
        return closed_loop([float(x) for x in args.check.split(",")], dimension=3)
    return 0


def closed_loop(targets, dimension: int = 2) -> int:
    """Quick viscometer on fluids of the target viscosities encoded with the (new) model; error of ν̂ fit."""
    import importlib

    import multiscale as ms
    from multiscale.frameworks import sph

    importlib.reload(sph)   # pick up the model file just written
    worst = 0.0
    for nu in targets:
        enc = ms.generic(ms.Fluid(name="check", density=1000.0, kinematic_viscosity=nu), framework="sph",
                         dimension=dimension)
        res = ms.Viscometer(enc).run()
        err = res.nu_fit / nu - 1
        worst = max(worst, abs(err))
        print(f"closed loop: nu = {nu:.4g} m^2/s -> q1 = {enc.params['q1']:.4g}, c0 = {enc.params['c0']:.4g} m/s, "
              f"nu_fit = {res.nu_fit:.4g} ({err:+.2%}), converged = {res.converged}, {res.wall_time:.1f} s")
    print(f"closed loop: worst error {worst:.2%}")
    return 0 if worst <= 0.05 else 1


if __name__ == "__main__":
    sys.exit(main())
