#!/usr/bin/env python
"""Measure the reduced viscosity of DPD parameter sets and store it in data/dpd_viscosity.json.

DPD's kinetic theory misses the measured viscosity by tens of percent
(g(r) is not 1), so the physical time unit of an encoding,
tau = nu_sim rc^2 / nu_real, must use a *measured* nu_sim: this script runs
the Lees-Edwards viscometer on each set and records nu with its error bar
and provenance.  `multiscale encode dpd` then reports "viscometer-measured".

    python workflows/calibrate_dpd.py                      # the water (N_m = 3) and Groot-Warren sets
    python workflows/calibrate_dpd.py --a 25 --gamma 9     # one more set
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys

import multiscale as ms
from multiscale._paths import data_dir
from multiscale.frameworks.dpd_theory import groot_rabone
from multiscale.results import write_text_atomic
from multiscale.viscometer import Viscometer

DEFAULT_SETS = [
    {"a": groot_rabone(3.0)["a"], "gamma": 4.5, "density": 3.0, "label": "water, N_m = 3 (Groot-Rabone)"},
    {"a": 25.0, "gamma": 4.5, "density": 3.0, "label": "Groot-Warren standard fluid"},
]


def measure(a: float, gamma: float, density: float, seed: int = 1, replicas: int = 3) -> dict:
    enc = ms.generic(params={"a": a, "gamma": gamma, "density": density}, framework="dpd")
    res = Viscometer(enc, seed=seed, replicas=replicas).run()
    return {"a": a, "gamma": gamma, "density": density, "kT": 1.0, "nu": res.nu_fit, "nu_err": res.nu_fit_stderr,
            "nu_half": res.nu_half, "profile_rms": res.profile_rms, "temperature": res.extra.get("temperature"),
            "dt": res.dt, "replicas": replicas, "half_periods": res.extra.get("half_periods"), "seed": seed,
            "wall_time": res.wall_time, "date": dt.date.today().isoformat(), "version": ms.__version__,
            "source": f"Lees-Edwards viscometer, {res.replicas} start-ups, quick preset"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", type=float)
    ap.add_argument("--gamma", type=float, default=4.5)
    ap.add_argument("--density", type=float, default=3.0)
    ap.add_argument("--replicas", type=int, default=3)
    args = ap.parse_args(argv)
    sets = [{"a": args.a, "gamma": args.gamma, "density": args.density, "label": "user"}] if args.a else DEFAULT_SETS
    path = data_dir() / "dpd_viscosity.json"
    table = json.loads(path.read_text()) if path.exists() else {"points": []}
    for s in sets:
        pt = measure(s["a"], s["gamma"], s["density"], replicas=args.replicas)
        pt["label"] = s["label"]
        table["points"] = [p for p in table["points"] if not (abs(p["a"] - pt["a"]) < 1e-9 and p["gamma"] == pt["gamma"]
                                                              and p["density"] == pt["density"])] + [pt]
        print(f"{s['label']}: nu = {pt['nu']:.4g} ± {pt['nu_err']:.2g} ({pt['wall_time']:.0f} s)")
    write_text_atomic(path, json.dumps(table, indent=1) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
