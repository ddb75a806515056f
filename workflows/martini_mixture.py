"""Build and run a small miscible binary Martini 2 mixture with LAMMPS.

The mixture is P4 water (residue ``W``, bead ``W``) and a P1 polar bead
(residue ``ALC``, bead ``P1``; a propanol-like one-bead molecule).  Both
self interactions and the cross interaction come from
``forcefields/martini/martini_v2.toml`` (Martini 2.0 levels: P4-P4 I,
P1-P1 II, P4-P1 II), so the pair is miscible.  The run uses GROMACS-style
shifted Lennard-Jones (``pair_style lj/gromacs 9 12`` in LAMMPS *real*
units: Å, kcal/mol, fs), equilibrates under NPT at 1 atm, then records an
NVT (Nosé-Hoover) production run as ``martini_mixture.xtc`` (wrapped
coordinates, nm, ps) plus a matching ``martini_mixture.gro`` topology.

Usage::

    python workflows/martini_mixture.py --out data            # the shipped data
    python workflows/martini_mixture.py --n-beads 1000 --frames 20 --out /tmp/mix

The default settings take about five minutes on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FORCEFIELD = ROOT / "forcefields" / "martini" / "martini_v2.toml"
KJ_PER_KCAL = 4.184
AVOGADRO = 6.02214076e23


def load_martini(path=FORCEFIELD):
    """Read the Martini data file and return ``(meta, beads, pair_fn)``.

    ``pair_fn(a, b)`` returns ``(epsilon [kJ/mol], sigma [nm])``.
    """
    with open(path, "rb") as fh:
        ff = tomllib.load(fh)
    levels, pairs = ff["levels"], ff["pairs"]
    overrides = ff.get("pairs_override", {})

    def pair(a, b):
        for key in (f"{a}-{b}", f"{b}-{a}"):
            if key in overrides:
                return overrides[key]["epsilon"], overrides[key]["sigma"]
            if key in pairs:
                lv = levels[pairs[key]]
                return lv["epsilon"], lv["sigma"]
        raise KeyError(f"no Martini level for pair {a}-{b} in {path}")

    return ff["meta"], ff["beads"], pair


def build_deck(n_beads, x_solute, temperature, box_A, seed, equil_steps,
               prod_steps, every, xtc_name, bead_types=("P4", "P1")):
    """Return the LAMMPS deck text for the mixture run (real units)."""
    meta, beads, pair = load_martini()
    r_in = 10.0 * meta["r_inner"]
    r_cut = 10.0 * meta["r_cut"]
    dt_fs = 20.0
    n2 = int(round(x_solute * n_beads))
    n1 = n_beads - n2
    lines = [
        "units real",
        "atom_style atomic",
        "boundary p p p",
        f"region box block 0 {box_A:.6f} 0 {box_A:.6f} 0 {box_A:.6f}",
        "create_box 2 box",
        f"create_atoms 1 random {n1} {seed} NULL overlap 3.0 maxtry 200",
        f"create_atoms 2 random {n2} {seed + 1} NULL overlap 3.0 maxtry 200",
    ]
    for i, b in enumerate(bead_types, start=1):
        lines.append(f"mass {i} {beads[b]['mass']}")
    lines.append(f"pair_style lj/gromacs {r_in} {r_cut}")
    for i, a in enumerate(bead_types, start=1):
        for j, b in enumerate(bead_types, start=1):
            if j < i:
                continue
            eps, sig = pair(a, b)
            lines.append(f"pair_coeff {i} {j} {eps / KJ_PER_KCAL:.6f} {10 * sig:.4f}")
    lines += [
        "neighbor 2.0 bin",
        "neigh_modify every 1 delay 0 check yes",
        "minimize 1.0e-4 1.0e-6 1000 10000",
        "reset_timestep 0",
        f"velocity all create {temperature} {seed + 2} mom yes rot yes dist gaussian",
        f"timestep {dt_fs}",
        "thermo 1000",
        "thermo_style custom step temp press vol density pe",
        f"fix eq all npt temp {temperature} {temperature} 1000.0 iso 1.0 1.0 10000.0",
        f"run {equil_steps}",
        "unfix eq",
        f"fix prod all nvt temp {temperature} {temperature} 1000.0",
        f"run {max(1000, equil_steps // 5)}",
        "reset_timestep 0",
        # LAMMPS' own `dump xtc` (this wheel) loses its last buffered frames
        # (the file is not flushed on undump), so write text and convert.
        f"dump traj all custom {every} {Path(xtc_name).with_suffix('.lammpstrj').name} id x y z",
        "dump_modify traj sort id format float %.4f",
        f"run {prod_steps}",
        "undump traj",
    ]
    return "\n".join(lines) + "\n", (n1, n2)


def _run_lammps(deck, workdir):
    """Run the deck with the project's engine; return the production thermo block."""
    from multiscale.engine import run_deck

    res = run_deck(deck, workdir, np=1)
    return res


def _topology(types, names=("W", "P1"), resnames=("W", "ALC")):
    """Empty Universe with one residue per bead, named by bead type."""
    import MDAnalysis as mda

    n = len(types)
    u = mda.Universe.empty(n, n_residues=n, atom_resindex=np.arange(n), trajectory=True)
    t = np.asarray(types) - 1
    u.add_TopologyAttr("names", np.array(names, dtype=object)[t])
    u.add_TopologyAttr("types", np.array(names, dtype=object)[t])
    u.add_TopologyAttr("resnames", np.array(resnames, dtype=object)[t])
    u.add_TopologyAttr("resids", np.arange(1, n + 1))
    return u


def convert_dump(dump_path, xtc_path, gro_path, types, frame_dt_ps):
    """Convert the LAMMPS text dump (real units, Å) to .xtc (nm, ps) and a .gro.

    The .gro holds the first frame; MDAnalysis converts Å to nm on writing.
    """
    import MDAnalysis as mda
    from MDAnalysis.coordinates.LAMMPS import DumpReader

    u = _topology(types)
    reader = DumpReader(str(dump_path), dt=frame_dt_ps)
    with mda.Writer(str(xtc_path), n_atoms=len(types)) as w:
        for k, ts in enumerate(reader):
            u.atoms.positions = ts.positions
            u.dimensions = ts.dimensions
            u.trajectory.ts.time = k * frame_dt_ps
            if k == 0:
                u.atoms.write(str(gro_path))
            w.write(u.atoms)
    reader.close()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-beads", type=int, default=3000)
    p.add_argument("--x-solute", type=float, default=0.2, help="mole fraction of P1 beads")
    p.add_argument("--temperature", type=float, default=300.0, help="K")
    p.add_argument("--density", type=float, default=8.0, help="initial beads per nm^3")
    p.add_argument("--equil-steps", type=int, default=10000)
    p.add_argument("--frames", type=int, default=150)
    p.add_argument("--every", type=int, default=250, help="steps between frames (20 fs step)")
    p.add_argument("--seed", type=int, default=4928)
    p.add_argument("--out", default=str(ROOT / "data"))
    p.add_argument("--name", default="martini_mixture")
    a = p.parse_args(argv)
    if str(ROOT) not in sys.path:  # run from a checkout without installing
        sys.path.insert(0, str(ROOT))

    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    box_A = 10.0 * (a.n_beads / a.density) ** (1.0 / 3.0)
    xtc = out / f"{a.name}.xtc"
    deck, (n1, n2) = build_deck(a.n_beads, a.x_solute, a.temperature, box_A, a.seed,
                                a.equil_steps, a.frames * a.every, a.every, str(xtc))
    (out / f"{a.name}.in.lammps").write_text(deck)
    t0 = time.perf_counter()
    res = _run_lammps(deck, out)
    wall = time.perf_counter() - t0
    # create_atoms numbers atoms consecutively: ids 1..n1 are P4, the rest P1
    types = np.r_[np.ones(n1, dtype=int), np.full(n2, 2)]
    dump = xtc.with_suffix(".lammpstrj")
    convert_dump(dump, xtc, out / f"{a.name}.gro", types, a.every * 0.02)
    dump.unlink()
    prod = res.thermo[-1]
    box = np.full(3, np.cbrt(float(np.mean(prod["Volume"]))))
    info = {"n_beads": a.n_beads, "n_P4": n1, "n_P1": n2, "temperature_K": a.temperature,
            "box_nm": (box / 10).tolist(), "frames": a.frames + 1,
            "density_g_cm3": float(np.mean(prod["Density"])),
            "temperature_mean_K": float(np.mean(prod["Temp"])),
            "frame_interval_ps": a.every * 0.02, "wall_time_s": round(wall, 1),
            "xtc_bytes": xtc.stat().st_size}
    print(json.dumps(info, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
