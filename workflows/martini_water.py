"""Build and run a small one-species Martini 2 water (P4 beads) with LAMMPS.

Each bead is a Martini 2.0 P4 water bead (four water molecules, 72 amu) and every pair
interacts at level I (epsilon = 5.0 kJ/mol, sigma = 0.47 nm; Marrink et al. 2007, read
from ``forcefields/martini/martini_v2.toml``) with the GROMACS shifted Lennard-Jones of
Martini 2 (shift from 0.9 to 1.2 nm: LAMMPS ``pair_style lj/gromacs 9 12`` in *real* units).
No antifreeze beads.

Protocol (Nose-Hoover thermostat and MTK barostat, 20 fs step): random insertion,
minimisation, NPT equilibration at 1 bar and 300 K, an NPT production run whose volume
fluctuations give the isothermal compressibility kappa_T = <dV^2>/(kB T <V>) and whose
mean volume gives the density, then NVT at the NPT mean volume (box rescaled), and the NVT
production run written as ``martini_water.xtc`` (wrapped, nm, ps) with a matching
``martini_water.gro`` (first frame).  ``martini_water.json`` holds the measured density,
compressibility (with block errors) and the run's settings.

Usage::

    python workflows/martini_water.py --out data          # the shipped data (~1500 beads)
    python workflows/martini_water.py --n-beads 500 --frames 20 --npt-steps 2000 --out /tmp/w

Units: LAMMPS real (Å, kcal/mol, fs, atm) inside the run; nm, ps, kg/m^3, 1/bar outside.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "workflows") not in sys.path:
    sys.path.insert(0, str(ROOT / "workflows"))

from martini_mixture import KJ_PER_KCAL, convert_dump, load_martini  # noqa: E402  (the shared Martini reader)

AMU_KG = 1.66053906660e-27
KB = 1.380649e-23           # J/K
ATM_PER_BAR = 1.0 / 1.01325
THERMO_EVERY = 50           # steps between thermo samples of the NPT production (1 ps)


def build_deck(n_beads, temperature, box_A, seed, equil_steps, npt_steps, nvt_equil_steps, prod_steps, every,
               dump_name, pressure_bar=1.0):
    """The LAMMPS deck text (real units) of the water run."""
    meta, beads, pair = load_martini()
    eps, sig = pair("P4", "P4")
    dt_fs = 1000.0 * meta["time_step"]
    p_atm = pressure_bar * ATM_PER_BAR
    lines = [
        "units real", "atom_style atomic", "boundary p p p",
        f"region box block 0 {box_A:.6f} 0 {box_A:.6f} 0 {box_A:.6f}",
        "create_box 1 box",
        f"create_atoms 1 random {n_beads} {seed} NULL overlap 3.0 maxtry 200",
        f"mass 1 {beads['P4']['mass']}",
        f"pair_style lj/gromacs {10.0 * meta['r_inner']} {10.0 * meta['r_cut']}",
        f"pair_coeff 1 1 {eps / KJ_PER_KCAL:.6f} {10 * sig:.4f}",
        "neighbor 2.0 bin", "neigh_modify every 1 delay 0 check yes",
        "minimize 1.0e-4 1.0e-6 1000 10000",
        "reset_timestep 0",
        f"velocity all create {temperature} {seed + 2} mom yes rot yes dist gaussian",
        f"timestep {dt_fs:g}",
        "thermo 1000", "thermo_style custom step temp press vol density pe",
        f"fix eq all npt temp {temperature} {temperature} 1000.0 iso {p_atm:.6f} {p_atm:.6f} 10000.0",
        f"run {equil_steps}",
        f"thermo {THERMO_EVERY}",
        "variable vnow equal vol",
        "fix vave all ave/time 10 1 10 v_vnow ave running",
        f"run {npt_steps}",
        "variable Lmean equal f_vave^(1.0/3.0)",
        "variable Lset equal ${Lmean}",
        "unfix eq",
        "unfix vave",
        "change_box all x final 0 ${Lset} y final 0 ${Lset} z final 0 ${Lset} remap units box",
        "thermo 1000",
        f"fix vnvt all nvt temp {temperature} {temperature} 1000.0",
        f"run {nvt_equil_steps}",
        "reset_timestep 0",
        f"dump traj all custom {every} {dump_name} id x y z",
        "dump_modify traj sort id format float %.4f",
        f"run {prod_steps}",
        "undump traj",
    ]
    return "\n".join(lines) + "\n"


def block_error(x, n_blocks=10):
    """Standard error of the mean of a correlated series from ``n_blocks`` contiguous blocks."""
    b = np.array([v.mean() for v in np.array_split(np.asarray(x, dtype=float), n_blocks)])
    return float(b.std(ddof=1) / np.sqrt(len(b)))


def compressibility(volume_A3, temperature):
    """kappa_T = <dV^2> / (kB T <V>) in 1/bar, with a block error (variance per block)."""
    v = np.asarray(volume_A3, dtype=float) * 1e-30
    kap = lambda s: float(np.var(s, ddof=1) / (KB * temperature * np.mean(s)) * 1e5)  # noqa: E731
    blocks = [kap(s) for s in np.array_split(v, 10)]
    return kap(v), float(np.std(blocks, ddof=1) / np.sqrt(len(blocks)))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-beads", type=int, default=1500)
    p.add_argument("--temperature", type=float, default=300.0, help="K")
    p.add_argument("--density", type=float, default=8.0, help="initial beads per nm^3")
    p.add_argument("--equil-steps", type=int, default=20000, help="NPT equilibration (20 fs steps)")
    p.add_argument("--npt-steps", type=int, default=40000, help="NPT production for density and kappa_T")
    p.add_argument("--nvt-equil-steps", type=int, default=4000)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--every", type=int, default=250, help="steps between frames (20 fs step)")
    p.add_argument("--seed", type=int, default=7411)
    p.add_argument("--out", default=str(ROOT / "data"))
    p.add_argument("--name", default="martini_water")
    a = p.parse_args(argv)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from multiscale.engine import run_deck

    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    box_A = 10.0 * (a.n_beads / a.density) ** (1.0 / 3.0)
    dump = out / f"{a.name}.lammpstrj"
    deck = build_deck(a.n_beads, a.temperature, box_A, a.seed, a.equil_steps, a.npt_steps, a.nvt_equil_steps,
                      a.frames * a.every, a.every, dump.name)
    deck_path = out / f"{a.name}.in.lammps"
    deck_path.write_text(deck)
    t0 = time.perf_counter()
    res = run_deck(deck, out, np=1)
    wall = time.perf_counter() - t0
    frame_ps = a.every * load_martini()[0]["time_step"]
    # one residue W per bead named W: the mixture's converter with every bead of its type 1 (W)
    convert_dump(dump, out / f"{a.name}.xtc", out / f"{a.name}.gro", np.ones(a.n_beads, dtype=int), frame_ps)
    dump.unlink()
    # thermo blocks: minimize, NPT equilibration, NPT production, NVT equilibration, NVT production
    npt = res.thermo[2]
    vol = np.asarray(npt["Volume"], dtype=float)[1:]
    rho = a.n_beads * 72.0 * AMU_KG / (vol * 1e-30)
    kap, kap_err = compressibility(vol, a.temperature)
    nvt = res.thermo[-1]
    info = {"n_beads": a.n_beads, "temperature_K": a.temperature, "pressure_bar": 1.0,
            "npt_samples": int(len(vol)), "npt_time_ps": a.npt_steps * 0.02,
            "density_kg_m3": float(rho.mean()), "density_err_kg_m3": block_error(rho),
            "kappa_T_per_bar": kap, "kappa_T_err_per_bar": kap_err,
            "rho_kT_kappa_T": float(a.n_beads / (vol.mean() * 1e-30) * KB * a.temperature * kap * 1e-5),
            "nvt_box_nm": float(np.cbrt(np.mean(np.asarray(nvt["Volume"], dtype=float))) / 10.0),
            "nvt_temperature_mean_K": float(np.mean(nvt["Temp"])),
            "frames": a.frames + 1, "frame_interval_ps": frame_ps, "wall_time_s": round(wall, 1),
            "xtc_bytes": (out / f"{a.name}.xtc").stat().st_size,
            "command": "python workflows/martini_water.py " + " ".join(argv if argv is not None else sys.argv[1:])}
    (out / f"{a.name}.json").write_text(json.dumps(info, indent=1) + "\n")
    print(json.dumps(info, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
