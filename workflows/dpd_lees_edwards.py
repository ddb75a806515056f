#!/usr/bin/env python
"""Continuous Lees-Edwards shear of a 3D DPD fluid in LAMMPS: a second method for the DPD viscometer.

The viscometer (``multiscale viscometer dpd``) reads the viscosity from the
steady part of square-wave start-ups of sliding periodic images.  This script
shears the same fluid steadily instead, the method of the published
steady-shear values (Bindgen et al., Phys. Fluids 33, 083615, 2021), and
reads

.. math::

    \\eta = -\\langle P_{xy} \\rangle / \\dot\\gamma, \\qquad \\nu = \\eta / \\rho

with the kinetic part of :math:`P_{xy}` taken about the imposed linear profile
(``compute temp/deform``).  Reduced units: rc = m = kT = 1, time in tau.
The error bar is the spread of 20 equal blocks of the sampled run.

    python workflows/dpd_lees_edwards.py --a 25 --rate 0.2 --time 1000        # one JSON line
    python workflows/dpd_lees_edwards.py --a 0 --rate 0.2 --dt 0.005 --seed 3
    python workflows/dpd_lees_edwards.py --a 25 --time 200 --seed 31 --bins 16   # + the bin-mean kinetic part
    python workflows/dpd_lees_edwards.py --dimension 2 --a 5 --gamma 60 --density 4 --box 12 --dt 0.004 --time 400
        # the layered cell's 2D set (docs/coupling.md, twelfth pass: density is then beads per rc^2)

The figures of docs/dpd.md ("A second method in the same engine") were
measured with it; a run of 1000 tau at L = 8 takes ~5 min on one core.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from multiscale import checks
from multiscale.engine.mpi import new_instance
from multiscale.errors import ParameterError
from multiscale.frameworks.base import Spec, convert

N_BLOCKS = 20
#: the run's numbers, validated by the package's one converter (multiscale.frameworks.base.convert)
SPECS = {"a": Spec("kT/rc", low=0.0, low_inclusive=True), "gamma": Spec("-"), "density": Spec("rc^-3", high=10.0),
         "rate": Spec("1/tau", high=2.0), "dt": Spec("tau", high=0.05),
         "box": Spec("rc", low=4.0, low_inclusive=True, high=20.0),
         "time": Spec("tau", low=10.0, low_inclusive=True, high=20000.0)}


def deck(a: float, gamma: float, density: float, rate: float, dt: float, box: float, seed: int,
         equilibrate: float, sheared: float, steps: int, out: str, bins: int = 0, dimension: int = 3) -> list[str]:
    """LAMMPS commands of one run (validated numbers only); *bins* > 0 adds the bin-mean kinetic part.

    In 2D (*dimension* 2) the box is a square of edge *box* one rc thick, *density* counts beads per rc^2, the
    beads stay in the plane (``fix enforce2d``) and the pressure is a force per length, so eta = -P_xy / rate
    as in 3D."""
    paired = ([f"compute tbins all temp/profile 1 0 0 y {bins}",   # about the instantaneous bin means
               "compute pbins all pressure tbins"] if bins else [])
    flat = dimension == 2
    n = int(round(density * box ** dimension))
    z = "-0.5 0.5" if flat else f"0 {box:g}"
    return [
        "units lj", *(["dimension 2"] if flat else []), "atom_style atomic",
        "comm_modify vel yes",                       # ghosts carry the image velocity offset (remap v)
        f"region box prism 0 {box:g} 0 {box:g} {z} 0 0 0 units box", "create_box 1 box",
        f"create_atoms 1 random {n} {seed} NULL overlap 0.3 maxtry 200", "mass 1 1.0",
        f"pair_style dpd 1.0 1.0 {seed + 17}", f"pair_coeff 1 1 {a:.10g} {gamma:.10g}",
        "neighbor 0.3 bin", "neigh_modify every 1 delay 0 check yes", f"timestep {dt:.10g}",
        f"velocity all create 1.0 {seed + 3} dist gaussian mom yes",
        "minimize 0 0 200 2000", "reset_timestep 0",
        "fix integrate all nve",                     # the pair style is the thermostat
        *(["fix planar all enforce2d"] if flat else []),
        f"run {int(math.ceil(equilibrate / dt))}",
        f"velocity all ramp vx 0 {rate * box:.10g} y 0 {box:g} sum yes units box",
        f"fix shear all deform 1 xy erate {rate:.10g} remap v flip yes",
        "compute tdef all temp/deform",              # kinetic part about the imposed linear profile
        "compute pdef all pressure tdef",
        "thermo_modify temp tdef",
        f"run {int(math.ceil(sheared / dt))}",       # the flow settles
        *paired,
        f"fix sample all ave/time 10 1 10 c_pdef[4] c_tdef{' c_pbins[4]' if bins else ''} file {out}",
        f"run {steps}",
    ]


def measure(a: float, gamma: float = 4.5, density: float = 3.0, rate: float = 0.2, dt: float = 0.01,
            box: float = 8.0, time: float = 1000.0, seed: int = 1, bins: int = 0, dimension: int = 3) -> dict:
    """Run one steady Lees-Edwards shear and return eta, nu, their errors and the temperature.

    With ``bins`` > 0 the same trajectory is also read with the kinetic part
    about the instantaneous mean velocity of *bins* y slabs (``compute
    temp/profile``), and ``eta_bins_minus_eta`` is the paired difference.
    """
    a, gamma, density, rate, dt, box, time = (float(convert(f"--{k}", SPECS[k], v)) for k, v in
                                              (("a", a), ("gamma", gamma), ("density", density), ("rate", rate),
                                               ("dt", dt), ("box", box), ("time", time)))
    seed = checks.whole_number("--seed", seed, 1, checks.SEED_MAX - 100)   # the deck adds up to 17 to it
    bins = checks.whole_number("--bins", bins, 0, 64)
    dimension = checks.whole_number("--dimension", dimension, 2, 3)
    if bins == 1:
        raise ParameterError("--bins must be 0 or in 2..64, got 1")
    steps = int(math.ceil(time / dt))
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "pxy.dat")
        lmp = new_instance()
        try:
            for line in deck(a, gamma, density, rate, dt, box, seed, 20.0, 20.0, steps, out, bins, dimension):
                lmp.command(line)
        finally:
            lmp.close()
        rows = np.loadtxt(out)
    pxy, temp = rows[:, 1], rows[:, 2]
    blocks = pxy[: len(pxy) // N_BLOCKS * N_BLOCKS].reshape(N_BLOCKS, -1).mean(axis=1)
    eta = float(-blocks.mean() / rate)
    eta_err = float(blocks.std(ddof=1) / math.sqrt(N_BLOCKS) / rate)
    extra = {}
    if bins:
        diff = (rows[:, 3] - pxy)[: len(pxy) // N_BLOCKS * N_BLOCKS].reshape(N_BLOCKS, -1).mean(axis=1)
        extra = {"bins": bins, "eta_bins_minus_eta": float(-diff.mean() / rate),
                 "eta_bins_minus_eta_stderr": float(diff.std(ddof=1) / math.sqrt(N_BLOCKS) / rate)}
    return {"a": a, "gamma": gamma, "density": density, "rate": rate, "dt": dt, "box": box, "seed": seed,
            "dimension": dimension,
            "time": time, "eta": eta, "eta_stderr": eta_err, "nu": eta / density, "nu_stderr": eta_err / density,
            "temperature": float(temp.mean()),
            "units": "reduced DPD: rc = m = kT = 1, time tau, nu rc^2/tau" + (", density per rc^2" if dimension == 2 else ""),
            **extra}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--a", type=float, default=25.0, help="conservative repulsion (kT/rc), >= 0")
    p.add_argument("--gamma", type=float, default=4.5, help="DPD friction, > 0")
    p.add_argument("--density", type=float, default=3.0, help="beads per rc^3 (per rc^2 in 2D), in (0, 10]")
    p.add_argument("--rate", type=float, default=0.2, help="shear rate (1/tau), in (0, 2]")
    p.add_argument("--dt", type=float, default=0.01, help="time step (tau), in (0, 0.05]")
    p.add_argument("--box", type=float, default=8.0, help="cubic box edge (rc), in [4, 20]")
    p.add_argument("--time", type=float, default=1000.0, help="sampled time (tau), in [10, 20000]")
    p.add_argument("--seed", type=int, default=1, help="random seed, >= 1")
    p.add_argument("--dimension", type=int, default=3, help="3, or 2 for the layered cell's 2D sets")
    p.add_argument("--bins", type=int, default=0,
                   help="also read the kinetic part about the means of this many y bins (paired), 0 or 2-64")
    args = p.parse_args(argv)
    try:
        result = measure(args.a, args.gamma, args.density, args.rate, args.dt, args.box, args.time, args.seed,
                         args.bins, args.dimension)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
