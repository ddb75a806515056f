#!/usr/bin/env python
"""Fluid validation before production: encode a real fluid, prove its viscosity, keep the evidence.

Copy this script next to your production deck and edit the FLUID block.
It encodes the fluid with ``multiscale.generic``, runs the virtual Couette
viscometer, and accepts the encoding only when the measured viscosity is
within TOLERANCE of the target, the profiles follow the exact start-up
solution and the walls do not slip.  On success it writes the accepted
parameters (``accepted_params.toml``, usable as ``--params``), the HDF5
evidence and the figure; on failure it exits 1 saying which check failed.

Usage::

    python workflows/validate_fluid.py --fluid saliva --out validation/
    python workflows/validate_fluid.py --density 1000 --viscosity 2e-5 --framework sph
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import multiscale as ms
from multiscale.results import write_text_atomic

TOLERANCE = 0.10       # |nu_fit - nu_target| / nu_target
MAX_PROFILE_RMS = 0.05
MAX_SLIP = 0.05


def validate(fluid: ms.Fluid, framework: str = "sph", out: Path = Path("validation"), **options) -> dict:
    enc = ms.generic(fluid, framework=framework, **options)
    for w in enc.warnings:
        print(f"warning: {w}")
    res = ms.Viscometer(enc).run(out=out)
    target = enc.nu_target
    checks = {
        "viscosity": abs(res.nu_fit - target) / target <= TOLERANCE,
        "estimators agree": abs(res.nu_half - res.nu_fit) / res.nu_fit <= TOLERANCE,
        "profiles follow Couette": res.profile_rms <= MAX_PROFILE_RMS,
        "no wall slip": max(abs(res.slip_top), abs(res.slip_bottom)) <= MAX_SLIP,
        "converged": res.converged,
    }
    report = {"fluid": fluid.as_dict(), "framework": framework, "nu_target": target, "nu_fit": res.nu_fit,
              "nu_fit_stderr": res.nu_fit_stderr, "nu_half": res.nu_half, "profile_rms": res.profile_rms,
              "slip_top": res.slip_top, "slip_bottom": res.slip_bottom, "checks": checks,
              "accepted": all(checks.values()), "evidence": res.output, "figure": res.plot_path}
    if report["accepted"]:
        lines = [f"# accepted by workflows/validate_fluid.py: nu_fit = {res.nu_fit:.4g} (target {target:.4g})"]
        lines += [f"{k} = {v!r}" for k, v in enc.params.items() if v is not None and k in ms.registry.get(framework).PARAMS]
        write_text_atomic(out / "accepted_params.toml", "\n".join(lines) + "\n")
    write_text_atomic(out / "validation.json", json.dumps(report, indent=2, default=str))
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fluid", default="saliva")
    ap.add_argument("--density", type=float)
    ap.add_argument("--viscosity", type=float)
    ap.add_argument("--framework", default="sph")
    ap.add_argument("--resolution", type=int)
    ap.add_argument("--out", type=Path, default=Path("validation"))
    a = ap.parse_args(argv)
    if a.density is not None and a.viscosity is not None:
        fluid = ms.Fluid(name="custom", density=a.density, kinematic_viscosity=a.viscosity)
    else:
        from multiscale.fluid import load_fluid

        fluid = load_fluid(a.fluid)
    opts = {"resolution": a.resolution} if a.resolution else {}
    rep = validate(fluid, a.framework, a.out, **opts)
    for name, ok in rep["checks"].items():
        print(f"{'PASS' if ok else 'FAIL'}  {name}")
    print(f"nu_fit = {rep['nu_fit']:.4g} ± {rep['nu_fit_stderr']:.2g} (target {rep['nu_target']:.4g}); "
          f"{'accepted' if rep['accepted'] else 'REJECTED'}; evidence in {rep['evidence']}")
    return 0 if rep["accepted"] else 1


if __name__ == "__main__":
    sys.exit(main())
