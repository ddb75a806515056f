"""Acceptance runs of issue 15 (suspensions, salting, meshed walls), one simulation at a time.

Usage: ``python benchmarks/suspension_runs.py NAME OUT.json`` with NAME one of
``fractions``, ``confinement``, ``spheres``,
``spheres_confinement``, ``salting``, ``walls``; each point is appended to OUT.json as it finishes
(a rerun skips points already there).  Plots and tables: ``benchmarks/suspension_report.py``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import multiscale as ms
from multiscale.viscometer import Viscometer

KEYS = ("nu_fit", "nu_fit_stderr", "nu_stress", "nu_effective", "nu_effective_err", "nu_effective_fit",
        "nu_effective_fit_err", "nu_reference", "nu_reference_fit", "relative_viscosity", "relative_viscosity_err",
        "relative_viscosity_fit", "relative_viscosity_fit_err", "solid_fraction", "solid_fraction_requested",
        "salt_fraction", "n_bodies", "spin_ratio", "spin_ratio_err", "speed_ratio", "speed_ratio_err",
        "n_particles", "wall_time", "profile_rms", "slip_top", "slip_bottom", "confinement_ratio")

CELL = {"length_ratio": 2.4}


def points(name: str):
    if name == "fractions":
        for phi in (0.0245, 0.049, 0.0735, 0.098, 0.2, 0.27, 0.3):   # 1-4 disks of R_h = 2.74 h, then 8, 11, 12
            yield f"phi={phi}", {"solid_fraction": phi, "configurations": 3, **CELL}
    elif name == "salting":   # the quick cell (552 particles), two configurations per point
        for f in (0.05, 0.1, 0.2, 0.3):
            yield f"grain:{f}", {"salt": f"grain:{f}", "configurations": 2}
        for f in (0.1, 0.3):
            yield f"thin:{f}", {"salt": f"thin:{f}", "configurations": 2}
        for U0 in (5e-4, 1e-3, 2e-3):
            yield f"plain U0={U0}", {"wall_speed": U0}
            yield f"grain:0.2 U0={U0}", {"salt": "grain:0.2", "configurations": 2, "wall_speed": U0}
            yield f"phi=0.098 U0={U0}", {"solid_fraction": 0.098, "configurations": 2, "wall_speed": U0}
    elif name == "confinement":   # 30 spacings across the gap (d/R_h = 11 instead of 7.3), 36 x 30 cell, 1-4 disks
        for phi in (0.0218, 0.0435, 0.0653, 0.087):
            yield f"res30 phi={phi}", {"solid_fraction": phi, "configurations": 3, "resolution": 30}
    elif name == "spheres":   # 3D, 16 spacings across the gap (d/R_h = 5.85), 16 x 17 x 14 fluid, 1-4 spheres (57 particles)
        for phi in (0.025, 0.05, 0.075, 0.1):
            yield f"3d res16 phi={phi}", {"solid_fraction": phi, "configurations": 3, "length_ratio": 1.0,
                                          "depth_layers": 14, "dimension": 3, "resolution": 16}
    elif name == "spheres_confinement":   # 3D, 20 spacings (d/R_h = 7.31, the 2D series' first ratio), 16 x 21 x 11, 2 and 4 spheres
        for phi in (0.05, 0.1):
            yield f"3d res20 phi={phi}", {"solid_fraction": phi, "configurations": 3, "length_ratio": 0.8,
                                          "depth_layers": 11, "dimension": 3, "resolution": 20}
    elif name == "walls":
        here = Path(__file__).resolve().parent.parent / "data" / "meshes"
        yield "flat plain", {}
        yield "flat mesh", {"wall_mesh": str(here / "flat.stl")}
        yield "flat mesh (binary)", {"wall_mesh": str(here / "flat_binary.stl")}
        yield "corrugated mesh", {"wall_mesh": str(here / "corrugated.stl")}


def main(name: str, out: str) -> None:
    path = Path(out)
    done = json.loads(path.read_text()) if path.exists() else {}
    enc = ms.generic("oil", framework="sph")
    for label, kw in points(name):
        if label in done and "error" not in done[label]:   # failed points are retried
            continue
        t0 = time.perf_counter()
        asked = {k: kw.pop(k) for k in ("wall_speed", "resolution", "dimension") if k in kw}
        wall_speed = asked.get("wall_speed")
        e = ms.generic("oil", framework="sph", **asked) if asked else enc
        try:
            v = Viscometer(e, wall_speed=wall_speed, adaptive=False, **kw)
        except Exception as exc:
            done[label] = {"options": kw, "error": f"{type(exc).__name__}: {exc}"}
            print(label, "refused:", exc, flush=True)
            continue
        work = Path("/tmp") / f"susp_{name}" / label.replace(" ", "_").replace(":", "_")
        try:
            r = v.run(out=work, plot=True)
        except Exception as exc:   # record and go on: one failed point must not stop the set
            done[label] = {"options": kw, "error": f"{type(exc).__name__}: {exc}"}
            path.write_text(json.dumps(done, indent=1, default=float))
            print(label, "failed:", exc, flush=True)
            continue
        d = r.as_dict()
        done[label] = {"options": kw, "wall_speed": r.wall_speed, **{k: d.get(k) for k in KEYS if k in d},
                       "output": d.get("output"), "seconds": time.perf_counter() - t0}
        path.write_text(json.dumps(done, indent=1, default=float))
        print(label, {k: done[label].get(k) for k in ("relative_viscosity", "relative_viscosity_err", "nu_fit",
                                                      "nu_stress")}, flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
