#!/usr/bin/env python
"""Three scales in one chain: a Martini trajectory parameterises a DPD fluid, the DPD fluid hands its
viscosity to SPH (:func:`multiscale.chain.pipeline.run_chain`, the same as ``multiscale chain``).

Usage::

    python workflows/three_scales.py                      # the shipped mixture (W + P1), diffusion time map
    python workflows/three_scales.py --one-species        # the one-species Martini water (data/martini_water)
    python workflows/three_scales.py --map-time viscosity --out /tmp/three_scales

Writes the stage files (``md_input.h5`` -> ``dpd_calibration.h5`` -> ``dpd_viscometer.h5`` ->
``sph_viscometer.h5``, each naming its parent's sha256), ``chain.json``, three PNGs and ``report.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def report_markdown(r: dict) -> str:
    pct = lambda a, b: f"{100 * (a / b - 1):+.1f} %"
    lines = ["# Three scales: Martini -> DPD -> SPH", "",
             "| quantity | input | DPD / SPH | difference |", "|---|---|---|---|",
             f"| S(0) (target S/N_m = {r['s0_target']:.4g}) | {r['s0_input']:.4g} ± {r['s0_input_err']:.2g} | "
             f"{r['s0_dpd']:.4g} ± {r['s0_dpd_err']:.2g} | {pct(r['s0_dpd'], r['s0_target'])} |"]
    if "gamma_input" in r:
        lines.append(f"| Gamma | {r['gamma_input']:.4g} ± {r['gamma_input_err']:.2g} | {r['gamma_dpd']:.4g} ± "
                     f"{r['gamma_dpd_err']:.2g} | {pct(r['gamma_dpd'], r['gamma_input'])} |")
    for k, (a, b) in enumerate(zip(r["D_self_input"], r["D_self_dpd"])):
        lines.append(f"| D_self {r['species'][k]} (m²/s) | {a:.3e} | {b:.3e} | {pct(b, a)} |")
    lines += [f"| D_Fick (m²/s) | {r['D_fick_input']:.3e} | {r['D_fick_dpd']:.3e} | "
              f"{pct(r['D_fick_dpd'], r['D_fick_input'])} |",
              f"| nu (m²/s): DPD viscometer -> SPH viscometer | {r['nu_dpd_si']:.4e} | {r['nu_sph']:.4e} | "
              f"{pct(r['nu_sph'], r['nu_dpd_si'])} |", "",
              f"Time map: {r['time_map_relation']}; tau = {r['tau_s']:.4g} s, rc = {r['rc_m']:.4g} m.",
              f"DPD parameters: {r['dpd_params']}.", f"Iterations: {len(r['iterations'])} "
              f"(converged: {r['converged']}).", f"SPH encoding: {r['sph_params']}.",
              f"Wall times (s): {r['wall_time']}."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("topology", nargs="?", default=None,
                    help="default data/martini_mixture.gro (data/martini_water.gro with --one-species)")
    ap.add_argument("trajectory", nargs="?", default=None)
    ap.add_argument("--one-species", action="store_true",
                    help="a one-species fluid: the W beads of the trajectory (default the Martini water)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n-m", type=float, default=1.0)
    ap.add_argument("--map-time", choices=("diffusion", "viscosity"), default="diffusion")
    ap.add_argument("--out", default="three_scales_out")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from multiscale.chain.files import public
    from multiscale.chain.pipeline import ChainOptions, run_chain
    from multiscale.results import write_text_atomic

    stem = "martini_water" if a.one_species else "martini_mixture"
    top = a.topology or str(ROOT / "data" / f"{stem}.gro")
    traj = a.trajectory or str(ROOT / "data" / f"{stem}.xtc")
    sel, names = (["name W"], ["W"]) if a.one_species else (["name W", "name P1"], ["W", "P1"])
    res = run_chain(top, traj, sel, names=names,
                    options=ChainOptions(n_m=a.n_m, map_time=a.map_time, seed=a.seed, mixture=not a.one_species),
                    out=a.out, progress=sys.stderr.isatty(), force=a.force)
    text = report_markdown(public(res))
    write_text_atomic(Path(a.out) / "report.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
