"""Seed-to-seed scatter of one chain DPD box against its error bars.

Runs the chain's DPD mixture box (:class:`multiscale.frameworks.dpd_mixture.DPDBox`) at fixed
parameters for each seed and measures it with :func:`multiscale.chain.measure.measure` (the
chain's own analysis: KirkwoodBuff every 2 tau, s0_from_kbi); prints one JSON line per seed
(S(0), Gamma, their jackknife and independent-G errors, LAMMPS and analysis wall times) and a
summary line (scatter vs mean errors).

Usage::

    python benchmarks/chain_seed_scatter.py --seeds 1 11 12 13          # ~1 min per seed
    python benchmarks/chain_seed_scatter.py --a 48.2 --a12 49.95 --n-beads 1500 --t-sample 300

Units: reduced DPD (rc, tau, kT); S(0) and Gamma dimensionless; times in s.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np


def one(seed, a, a12, n_beads, t_sample, step, workdir):
    from multiscale.chain.measure import measure
    from multiscale.frameworks.dpd_mixture import DPDBox, run_box

    t0 = time.perf_counter()
    run = run_box(DPDBox(a=[[a, a12], [a12, a]], x=[0.8, 0.2], n_beads=n_beads, t_sample=t_sample, seed=seed),
                  workdir=workdir)
    t1 = time.perf_counter()
    g = [run.universe.select_atoms(f"type {t}") for t in (1, 2)]
    m = measure(g, names=["a", "b"], diffusion=False, step=step)
    return {"seed": seed, "n_beads": n_beads, "t_sample": t_sample, "lammps_s": run.wall_time, "run_box_s": t1 - t0,
            "measure_s": time.perf_counter() - t1, "frames": m["n_frames"], "s0": m["s0"], "s0_err": m["s0_err"],
            "s0_err_independent": m["s0_err_independent"], "gamma": m["gamma"], "gamma_err": m["gamma_err"],
            "gamma_err_independent": m["gamma_err_independent"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 11, 12, 13])
    p.add_argument("--a", type=float, default=48.2, help="a_11 = a_22 (kT/rc)")
    p.add_argument("--a12", type=float, default=49.95, help="a_12 (kT/rc)")
    p.add_argument("--n-beads", type=int, default=1500)
    p.add_argument("--t-sample", type=float, default=300.0, help="tau")
    p.add_argument("--step", type=int, default=2, help="KB integrals on every step-th frame (1 tau apart)")
    a = p.parse_args(argv)
    rows = []
    for s in a.seeds:
        with tempfile.TemporaryDirectory(prefix="chain-scatter-") as d:
            rows.append(one(s, a.a, a.a12, a.n_beads, a.t_sample, a.step, d))
        print(json.dumps(rows[-1]), flush=True)
    if len(rows) >= 2:
        summ = {}
        for k in ("s0", "gamma"):
            v = np.array([r[k] for r in rows])
            summ[k] = {"mean": float(v.mean()), "scatter": float(v.std(ddof=1)),
                       "mean_err_jackknife": float(np.mean([r[k + "_err"] for r in rows])),
                       "mean_err_independent": float(np.mean([r[k + "_err_independent"] for r in rows]))}
        print(json.dumps({"summary": summ}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
