"""The SPH viscometer's resolution ladder with the transient early stop (a cheap `report viscometer`).

For one fluid (default oil, ν = 5.2e-5 m²/s) the encoding holds ν fixed while
the resolution N (particles across the 1 mm gap) changes; each rung runs the
quick cell with ``stop="transient"`` and a 0.25 d/c0 rest stage (the early
stop reads ν̂ fit within ~0.3 % of the full-length run, docs/viscometer.md),
so the ladder costs ~1/3 of ``multiscale report viscometer``.  Prints ν̂ fit,
its error against the target, q1, c0, the Richardson extrapolation and order
(:func:`multiscale.report.richardson`), and writes ``OUT/ladder_D{dim}.json``.

Usage::

    python benchmarks/sph_resolution_ladder.py --resolutions 8,12,16,24,32,48,64 --out out/ladder
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import multiscale as ms  # noqa: E402
from multiscale.fluid import load_fluid  # noqa: E402
from multiscale.report import richardson  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="8,12,16,24,32,48,64")
    ap.add_argument("--fluid", default="oil")
    ap.add_argument("--dimension", type=int, default=2)
    ap.add_argument("--stop", choices=("steady", "transient"), default="transient")
    ap.add_argument("--out", default="out/ladder")
    ap.add_argument("--tag", default="", help="suffix of the result file (e.g. the model version)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / f"ladder_D{args.dimension}_{args.stop}{args.tag}.json"
    done = json.loads(store.read_text()) if store.exists() else {}
    fluid = load_fluid(args.fluid)
    for n in [int(x) for x in args.resolutions.split(",")]:
        if str(n) in done:
            continue
        enc = ms.generic(fluid, framework="sph", resolution=n, dimension=args.dimension)
        t0 = time.perf_counter()
        opts = {"stop": "transient", "equilibration": 0.25} if args.stop == "transient" else {}
        res = ms.Viscometer(enc, **opts).run()
        done[str(n)] = {"resolution": n, "q1": enc.params["q1"], "c0": enc.params["c0"], "nu_fit": res.nu_fit,
                        "nu_half": res.nu_half, "nu_fit_stderr": res.nu_fit_stderr, "profile_rms": res.profile_rms,
                        "err_target": res.nu_fit / fluid.kinematic_viscosity - 1, "n_particles": res.n_particles,
                        "n_steps": res.n_steps, "wall_time": time.perf_counter() - t0, "converged": res.converged}
        store.write_text(json.dumps(done, indent=1))
        print(json.dumps(done[str(n)]), flush=True)
    rows = sorted(done.values(), key=lambda r: r["resolution"])
    rich = richardson([r["resolution"] for r in rows], [r["nu_fit"] for r in rows])
    print("| N | q1 | c0 (m/s) | ν̂ fit (m²/s) | error vs target | particles × steps | wall (s) |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['resolution']} | {r['q1']:.3g} | {r['c0']:.3g} | {r['nu_fit']:.4g} | {100 * r['err_target']:+.2f} % | "
              f"{r['n_particles']} × {r['n_steps']} | {r['wall_time']:.0f} |")
    print(f"Richardson (three finest): {rich}")
    errs = [abs(r["err_target"]) for r in rows]
    print("monotone |error| decrease:", all(b <= a for a, b in zip(errs, errs[1:])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
