#!/usr/bin/env python
"""MPI scaling of one viscometer run: the same deck serial and on N ranks (mpiexec), alternating.

The deck is the SPH cell at the report's reference size (Table 4: h = 1e-5 m,
100 particles across the 1 mm gap, q1 = 50, c0 = 0.2 m/s), cut to a fixed
number of steps so the comparison takes a minute; the thermo of the two
runs is compared too (domain decomposition only reorders sums).

    python benchmarks/mpi_scaling.py [--np 2] [--steps 1500] [--repeats 3] [--resolution 100]
"""

from __future__ import annotations

import argparse
import re
import statistics
import tempfile
from pathlib import Path

import numpy as np

import multiscale as ms
from multiscale import engine
from multiscale.viscometer import Viscometer


def _cut(deck: str, steps: int) -> str:
    """Keep the deck, but run only *steps* steps in the shear stage (and a short equilibration)."""
    runs = [m for m in re.finditer(r"^run (\d+)$", deck, flags=re.M)]
    out, last = [], 0
    for k, m in enumerate(runs):
        out.append(deck[last:m.start()])
        out.append(f"run {min(int(m.group(1)), steps if k else 200)}")
        last = m.end()
    out.append(deck[last:])
    return "".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--resolution", type=int, default=100)
    a = ap.parse_args(argv)
    enc = ms.generic(params={"density": 1000.0, "c0": 0.2, "q1": 50.0, "spacing": 1e-3 / a.resolution}, framework="sph")
    visc = Viscometer(enc, preset="reference" if a.resolution == 100 else "quick", adaptive=False)
    deck = _cut(visc.setup.scene_for(1).render(), a.steps)
    root = Path(tempfile.mkdtemp(prefix="ms-mpi-"))
    t1, tn, th1, thn = [], [], None, None
    for k in range(a.repeats):
        r1 = engine.run_deck(deck, root / f"serial{k}", 1, check=k == 0)
        rn = engine.run_deck(deck, root / f"mpi{k}", a.np, check=False)
        t1.append(r1.wall_time)
        tn.append(rn.wall_time)
        th1, thn = r1.thermo[-1], rn.thermo[-1]
    m1, mn = statistics.median(t1), statistics.median(tn)
    n = visc.setup.n_particles
    steps = a.steps + 200
    print(f"deck: {n} particles, {steps} steps (reference-size SPH cell)")
    print(f"serial    : median {m1:.2f} s  ({n * steps / m1:.3g} particle-steps/s)  {['%.2f' % x for x in t1]}")
    print(f"{a.np} ranks   : median {mn:.2f} s  {['%.2f' % x for x in tn]}")
    print(f"speed-up = {m1 / mn:.2f}x on {a.np} ranks (target >= 1.6 on 2)")
    ke1, ken = np.asarray(th1["KinEng"]), np.asarray(thn["KinEng"])
    print(f"thermo: max relative difference of the kinetic energy = {np.max(np.abs(ke1 - ken) / np.maximum(np.abs(ke1), 1e-300)):.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
