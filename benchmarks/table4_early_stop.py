"""The Table 4 reference case stopped when its transient has converged, beside the full-length run.

Two runs of the ``reference`` preset (2D, q1 = 50, c0 = 0.2 m/s, h = d/N,
U0 = 1 mm/s, d = 1 mm; N = 100 is the report's Table 4), one after the other
on the same machine and the same number of MPI ranks:

* full length: today's protocol -- rest for 2 d/c0, shear until the steady
  state (t* >= 0.6, t > 3 t_half, stderr below the tolerance);
* early stop: rest for ``--equilibration`` d/c0 (default 0.05), shear until
  :func:`multiscale.early_stop.decide` says the transient fit has converged.

Prints and writes (``OUT/table4_early_stop.json``) ν̂ fit of both, their
relative difference (target: within 2 %), the particle-steps and wall times
and their ratios (targets: at most 1/4 of the particle-steps; the issue's
wall-time target is < 120 s on 2 cores at N = 100), the step counts and the
machine's load average (other processes on the cores lengthen both runs).

Usage::

    python benchmarks/table4_early_stop.py --resolution 100 --np 2 --out out/table4_early_stop
    python benchmarks/table4_early_stop.py --resolution 50 --np 2      # 1/8 of the cost
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import multiscale as ms  # noqa: E402


def _run(enc, np: int, **options) -> dict:
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    visc = ms.Viscometer(enc, preset="reference", np=np, **options)
    res = visc.run()
    wall = time.perf_counter() - t0
    return {"nu_fit": res.nu_fit, "nu_fit_stderr": res.nu_fit_stderr, "nu_half": res.nu_half,
            "nu_stress": res.extra.get("nu_stress"), "profile_rms": res.profile_rms, "lag_time": res.lag_time,
            "t_star_end": float(res.nu_fit * (res.t[-1] - res.lag_time) / res.gap ** 2) if len(res.t) else None,
            "n_particles": res.n_particles, "n_steps": res.n_steps, "n_equilibrate": visc.setup.info["n_equilibrate"],
            "particle_steps": float(res.n_particles) * res.n_steps, "dt": res.dt, "limiting": visc.setup.plan.limiting,
            "wall_time": wall, "converged": res.converged, "notes": [n for n in res.notes if "early stop" in n],
            "load_average_start": load, "load_average_end": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=100, help="particles across the gap (Table 4: 100)")
    ap.add_argument("--np", type=int, default=2, help="MPI ranks of each run")
    ap.add_argument("--equilibration", type=float, default=0.05, help="rest stage of the early run (d/c0; 0.05 measured equal to 0.25 within 0.1 %%)")
    ap.add_argument("--out", default="out/table4_early_stop")
    ap.add_argument("--skip-full", action="store_true", help="reuse the full-length run stored in OUT")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / f"table4_early_stop_N{args.resolution}_np{args.np}.json"
    prev = json.loads(store.read_text()) if store.exists() else {}
    enc = ms.generic(params={"density": 1000.0, "q1": 50.0, "c0": 0.2, "spacing": 1e-3 / args.resolution},
                     framework="sph", gap=1e-3, wall_speed=1e-3)
    full = prev["full"] if (args.skip_full and "full" in prev) else _run(enc, args.np)
    store.write_text(json.dumps({"full": full}, indent=1))
    early = _run(enc, args.np, stop="transient", equilibration=args.equilibration)
    summary = {"resolution": args.resolution, "np": args.np, "equilibration_early": args.equilibration,
               "full": full, "early": early,
               "nu_relative_difference": early["nu_fit"] / full["nu_fit"] - 1.0,
               "particle_steps_ratio": early["particle_steps"] / full["particle_steps"],
               "wall_time_ratio": early["wall_time"] / full["wall_time"]}
    store.write_text(json.dumps(summary, indent=1))
    print(f"N = {args.resolution}, np = {args.np}:")
    for k in ("full", "early"):
        r = summary[k]
        print(f"  {k:5s}: nu_fit = {r['nu_fit']:.5g} m^2/s, t*_end = {r['t_star_end']:.3f}, {r['n_steps']} steps "
              f"({r['n_equilibrate']} at rest) x {r['n_particles']} = {r['particle_steps']:.3g} particle-steps, "
              f"dt = {r['dt']:.3g} s ({r['limiting']}), {r['wall_time']:.1f} s wall, load {r['load_average_start']:.1f}")
    print(f"  early/full: nu {100 * summary['nu_relative_difference']:+.2f} %, particle-steps x"
          f"{summary['particle_steps_ratio']:.3f}, wall x{summary['wall_time_ratio']:.3f}")
    print(f"  wrote {store}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
