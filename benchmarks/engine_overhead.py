#!/usr/bin/env python
"""Engine overhead: the same exported deck through plain ``lmp -in`` and through the package in-process.

Runs alternate (lmp, package, lmp, package, ...) so machine load hits both
alike; the median of each is compared.  Target: package / lmp <= 1.05.

    python benchmarks/engine_overhead.py [--repeats 5] [--resolution 20]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import multiscale as ms
from multiscale import engine
from multiscale.viscometer import Viscometer


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--resolution", type=int, default=20)
    ap.add_argument("--duration", type=float, default=0.6, help="measured stage, Fourier numbers")
    a = ap.parse_args(argv)
    enc = ms.generic(ms.Fluid(name="bench", density=1000, kinematic_viscosity=2e-5), framework="sph",
                     resolution=a.resolution)
    visc = Viscometer(enc, duration=a.duration, adaptive=False)
    root = Path(tempfile.mkdtemp(prefix="ms-bench-"))
    deck_path = visc.export(root / "deck")
    deck = deck_path.read_text()
    argv_lmp = engine.lmp_command() + ["-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"]
    env = engine.subprocess_env()
    engine.lammps_info()  # load the library once, outside the timings
    t_lmp, t_pkg = [], []
    for k in range(a.repeats):
        t0 = time.perf_counter()
        subprocess.run(argv_lmp, cwd=deck_path.parent, env=env, check=True, capture_output=True)
        t_lmp.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        engine.run_deck(deck, root / f"pkg{k}", check=False)
        t_pkg.append(time.perf_counter() - t0)
    m_lmp, m_pkg = statistics.median(t_lmp), statistics.median(t_pkg)
    print(f"deck: {visc.setup.n_particles} particles, {visc.setup.plan.steps} steps")
    print(f"plain lmp -in : median {m_lmp:.3f} s  {['%.3f' % x for x in t_lmp]}")
    print(f"in-process    : median {m_pkg:.3f} s  {['%.3f' % x for x in t_pkg]}")
    print(f"overhead ratio (package / lmp) = {m_pkg / m_lmp:.3f}  (target <= 1.05)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
