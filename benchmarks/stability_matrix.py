"""Stability matrix of the SPH Couette viscometer (issue 7).

Stiff cases (Hertz contact stiffness E = 1e6, 1e9, 1e12 Pa; c0 x10; q1 = 500)
and extreme ones (U0 x10; gap d x0.1; 5 particles across the gap;
Ma = 0.001; Re = 1e-4) around the quick cell of the oil fluid at the report's
c0 = 0.2 m/s.  Each case is planned (every time-step criterion, the limiting
one, the predicted cost), then run unless the plan is refused up front
(``ParameterError`` / ``BudgetError`` naming the violated criterion, e.g.
through ``--max-wall-time``).  A run either completes with bounded results
(finite profiles, |u*| <= 3 and, once developed (t* >= 0.3), within
[-0.5, 1.5], a positive finite nu_fit, profile RMS < 0.2, |slip| < 1); how
accurate it is (nu_fit / nu_predicted, RMS, slips) is reported beside it or is stopped by the watchdog (exit code 3 on the command line);
it must never end with silent NaNs.

Usage::

    python benchmarks/stability_matrix.py                  # every case, ~3-4 min on one idle core
    python benchmarks/stability_matrix.py --plan-only      # the plans and predicted costs only (s)
    python benchmarks/stability_matrix.py --cases E=1e12,q1=500 --max-wall-time 60 --json
    python benchmarks/stability_matrix.py --throughput     # re-measure particle-steps/s (timestep.THROUGHPUT)

The table columns: case, dt, limiting criterion, predicted steps and wall
time, actual steps and wall time (with the prediction for the steps actually
run: the adaptive stop ends most runs before the planned length), outcome,
nu_fit / nu_predicted, profile RMS, slips.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

FLUID = "oil"                     # nu = 5.2e-5 m^2/s, rho = 918 kg/m^3
BASE = {"c0": 0.2}                # the report's quick-trial speed of sound (ANCHORS §2)
GAP, U0 = 1.0e-3, 1.0e-3          # quick preset
NU_OIL = 5.2e-5


@dataclass
class Case:
    name: str
    group: str                    # "stiff" | "extreme" | "reference"
    what: str
    encode: dict = field(default_factory=dict)     # options of multiscale.generic (on top of BASE)
    viscometer: dict = field(default_factory=dict)  # options of Viscometer (framework cell options)
    slow: bool = False            # slow-marked in the tests (keeps the fast test set under ~90 s)


CASES = [
    Case("E=1e6", "stiff", "soft Hertz walls", viscometer={"contact_stiffness": 1e6}),
    Case("E=1e9", "stiff", "default Hertz walls (the baseline: oil, quick cell, c0 = 0.2 m/s)",
         viscometer={"contact_stiffness": 1e9}),
    Case("E=1e12", "stiff", "the report's Hertz stiffness", viscometer={"contact_stiffness": 1e12}, slow=True),
    Case("c0x10", "stiff", "c0 = 2 m/s (q1 from the model)", encode={"c0": 2.0}, slow=True),
    Case("q1=500", "stiff", "q1 = 500 at c0 = 0.2 m/s (nu ~ 17x oil)", encode={"q1": 500.0}, slow=True),
    Case("U0x10", "extreme", "U0 = 1e-2 m/s (Re ~ 0.2, Ma 0.05)", encode={"wall_speed": 10 * U0}),
    Case("U0x10+c0x3", "extreme", "U0 = 1e-2 m/s with c0 = 0.6 m/s (the wall_grip remedy)",
         encode={"wall_speed": 10 * U0, "c0": 0.6}, slow=True),
    Case("d/10", "extreme", "gap 0.1 mm, 20 particles across", encode={"gap": 0.1 * GAP}, slow=True),
    Case("5 across", "extreme", "5 particles across the gap", encode={"resolution": 5}),
    Case("Ma=0.001", "extreme", "c0 = U0/0.001 = 1 m/s", encode={"mach": 0.001}, slow=True),
    Case("Re=1e-4", "extreme", "U0 = 1e-4 nu/d = 5.2e-6 m/s", encode={"wall_speed": 1e-4 * NU_OIL / GAP}),
]


def case(name: str) -> Case:
    for c in CASES:
        if c.name == name:
            return c
    raise KeyError(f"unknown case {name!r}; cases: {', '.join(c.name for c in CASES)}")


def viscometer(c: Case, max_wall_time: float | None = None, **extra):
    """The Viscometer of case *c* (raises ParameterError/BudgetError when refused up front)."""
    import multiscale as ms
    from multiscale.viscometer import Viscometer

    enc = ms.generic(FLUID, framework="sph", **{**BASE, **c.encode})
    return Viscometer(enc, max_wall_time=max_wall_time, **{**c.viscometer, **extra})


def bounded(res) -> tuple[bool, str]:
    """Whether a completed result is bounded and physical (and why not)."""
    import numpy as np

    u = np.asarray(res.u_star)
    fo = np.asarray(res.t) * (res.nu_fit if math.isfinite(res.nu_fit) else 0.0) / res.gap ** 2
    late = u[fo >= 0.3] if u.size else u
    checks = [
        (u.size > 0 and np.isfinite(u).all(), "profiles finite"),
        # the first row overshoots to ~1.5 U0 when the wall starts impulsively: bounded, not a blow-up
        (u.size > 0 and float(np.abs(u).max()) <= 3.0, "|u*| <= 3"),
        # soft walls (E = 1e6 Pa) overshoot U0 by ~25 % (ANCHORS §2): degraded, reported, but bounded
        (late.size > 0 and float(late.min()) >= -0.5 and float(late.max()) <= 1.5, "developed u* in [-0.5, 1.5]"),
        (math.isfinite(res.nu_fit) and res.nu_fit > 0, "nu_fit positive and finite"),
        (math.isfinite(res.profile_rms) and res.profile_rms < 0.2, "profile RMS < 0.2"),
        (all(math.isfinite(s) and abs(s) < 1.0 for s in (res.slip_top, res.slip_bottom)), "|slip| < 1"),
        (np.isfinite(np.asarray(res.density)).all(), "densities finite"),
    ]
    failed = [what for ok, what in checks if not ok]
    return (not failed, "; ".join(failed) if failed else "bounded")


def run_case(c: Case, *, max_wall_time: float | None = None, plan_only: bool = False, out=None) -> dict:
    """Plan and (unless refused or *plan_only*) run one case; a row of the table."""
    from multiscale.errors import InputError, InstabilityError

    row = {"case": c.name, "group": c.group, "what": c.what}
    t0 = time.perf_counter()
    try:
        visc = viscometer(c, max_wall_time=max_wall_time)
    except InputError as exc:   # ParameterError, BudgetError: refused before starting
        row.update(outcome="refused", error=type(exc).__name__, reason=str(exc).splitlines()[0])
        return row
    p = visc.setup.plan
    enc = visc.encoded
    row.update(dt=p.dt, limiting=p.limiting, criteria={k.name: k.dt_max for k in p.criteria},
               predicted_steps=p.steps, particles=p.particles, predicted_wall_time=p.predicted_wall_time,
               load_factor=p.load_factor, nu_predicted=enc.nu_predicted, c0=enc.params["c0"], q1=enc.params["q1"],
               warnings=list(enc.warnings), plan_notes=list(p.notes))
    if plan_only:
        row["outcome"] = "planned"
        return row
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    try:
        res = visc.run(out=out, plot=False)
    except InstabilityError as exc:
        part = getattr(exc, "partial_result", None)
        row.update(outcome="unstable", criterion=exc.criterion, step=exc.step, reason=str(exc).splitlines()[0],
                   partial_output=exc.partial_output, actual_steps=part.n_steps if part else None,
                   actual_wall_time=time.perf_counter() - t0)
        return row
    wall = time.perf_counter() - t0
    ok, why = bounded(res)
    row.update(outcome="completed" if ok else "unbounded", bounded=why, actual_steps=res.n_steps,
               actual_wall_time=wall, cpu_time=time.process_time() - cpu0,
               predicted_for_actual_steps=p.predict(res.n_steps),
               predicted_cpu_for_actual_steps=p.predict(res.n_steps, loaded=False), nu_fit=res.nu_fit,
               nu_ratio=res.nu_fit / enc.nu_predicted if enc.nu_predicted else float("nan"),
               nu_fit_stderr=res.nu_fit_stderr, profile_rms=res.profile_rms, slip_top=res.slip_top,
               slip_bottom=res.slip_bottom, converged=res.converged, reynolds=res.reynolds, mach=res.mach,
               notes=list(res.notes))
    return row


def _g(x, fmt=".3g"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def table(rows: list[dict]) -> str:
    """Markdown table: plan (dt, limiting criterion, predicted cost) against the run (actual cost, outcome)."""
    head = ("| case | dt (s) | limiting | predicted steps | predicted wall s (load) | actual steps | actual wall s "
            "| actual CPU s [idle-core prediction] | outcome | nu_fit/nu_pred | rms | slip top/bottom |")
    lines = [head, "|---" * 12 + "|"]
    for r in rows:
        if r["outcome"] == "refused":
            lines.append(f"| {r['case']} | - | - | - | - | - | - | - | refused: {r['reason']} | - | - | - |")
            continue
        pred = f"{_g(r['predicted_wall_time'], '.1f')} (x{_g(r.get('load_factor'), '.2g')})"
        outcome = r["outcome"]
        if outcome == "unstable":
            outcome = f"unstable ({r['criterion']} at step {r['step']})"
        elif outcome == "unbounded":
            outcome = f"UNBOUNDED: {r['bounded']}"
        cpu = (f"{_g(r.get('cpu_time'), '.1f')} [{_g(r.get('predicted_cpu_for_actual_steps'), '.1f')}]"
               if "cpu_time" in r else "-")
        slips = f"{_g(r.get('slip_top'))}/{_g(r.get('slip_bottom'))}" if "slip_top" in r else "-"
        lines.append(f"| {r['case']} | {_g(r['dt'])} | {r['limiting']} | {r['predicted_steps']} | {pred} | "
                     f"{r.get('actual_steps', '-')} | {_g(r.get('actual_wall_time'), '.1f')} | {cpu} | {outcome} | "
                     f"{_g(r.get('nu_ratio'))} | {_g(r.get('profile_rms'))} | {slips} |")
    return "\n".join(lines)


def throughput(resolutions=(10, 20, 30, 40)) -> list[dict]:
    """Measured particle-steps per second (CPU and wall) of the quick cell at a few sizes."""
    import multiscale as ms
    from multiscale import engine
    from multiscale.viscometer import Viscometer
    from multiscale.watchdog import Watchdog

    rows = []
    for n in resolutions:
        visc = Viscometer(ms.generic(FLUID, framework="sph", resolution=n, **BASE), adaptive=False, duration=0.1)
        scene = visc.setup.scene_for(1)
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            c0, t0 = time.process_time(), time.perf_counter()
            r = engine.run_deck(scene.render(), tmp, chunk=50, on_chunk=Watchdog(visc.setup.limits), files=scene.files)
            cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        ps = r.steps * visc.setup.n_particles
        rows.append({"resolution": n, "particles": visc.setup.n_particles, "steps": r.steps, "cpu": cpu, "wall": wall,
                     "rate_cpu": ps / cpu, "rate_wall": ps / wall, "predicted": visc.setup.plan.predict(r.steps)})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--max-wall-time", type=float, default=None,
                    help="refuse cases predicted to take longer (s), as multiscale viscometer --max-wall-time")
    ap.add_argument("--plan-only", action="store_true", help="plan every case, run none")
    ap.add_argument("--throughput", action="store_true", help="measure particle-steps/s instead")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.throughput:
        rows = throughput()
        for r in rows:
            print(f"{r['particles']:6d} particles {r['steps']:6d} steps: cpu {r['cpu']:.2f} s wall {r['wall']:.2f} s "
                  f"(predicted {r['predicted']:.2f} s) -> {r['rate_cpu']:.3g} (cpu) {r['rate_wall']:.3g} (wall) particle-steps/s")
        return 0
    chosen = [case(n.strip()) for n in args.cases.split(",")] if args.cases else CASES
    rows = []
    for c in chosen:
        rows.append(run_case(c, max_wall_time=args.max_wall_time, plan_only=args.plan_only))
        if not args.json:
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    if args.json:
        print(json.dumps(rows, indent=2, default=float))
    else:
        print()
        print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
