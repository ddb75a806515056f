"""Thermodynamic consistency of the KBI route on a simulated LJ fluid (slow, LAMMPS).

1 + rho G_inf (KirkwoodBuff: Ganguly-van der Vegt correction + Krüger
extrapolation) must equal rho kT kappa_T = kT / (dP/drho)_T from an independent
route: the virial pressure of NVT runs at neighbouring densities.
State point: LJ, T* = 2.0, rho* = 0.5 (supercritical fluid), rc = 2.5 (shifted,
no tail correction, so the pressure is that of the simulated potential).
"""

import numpy as np
import pytest

T, RHO = 2.0, 0.5


def lj_deck(n_cells, rho, steps, seed, dump=None, every=100):
    lines = [
        "units lj", "atom_style atomic", "boundary p p p",
        f"lattice fcc {rho}",
        f"region box block 0 {n_cells} 0 {n_cells} 0 {n_cells}",
        "create_box 1 box", "create_atoms 1 box", "mass 1 1.0",
        "pair_style lj/cut 2.5", "pair_modify shift yes", "pair_coeff 1 1 1.0 1.0",
        "neighbor 0.3 bin", "neigh_modify every 1 delay 0 check yes",
        f"velocity all create {T} {seed} mom yes rot yes dist gaussian",
        "timestep 0.005",
        f"fix nvt all nvt temp {T} {T} 0.5",
        "thermo_style custom step temp press", "thermo 50",
        "run 4000",                                   # melt + equilibrate
    ]
    if dump:
        lines += [f"dump d all custom {every} {dump} id x y z", "dump_modify d sort id"]
    lines += [f"run {steps}"]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_one_plus_rho_G_equals_compressibility(tmp_path):
    import MDAnalysis as mda

    from multiscale.analysis import KirkwoodBuff
    from multiscale.engine import run_deck

    # route 1: dP/drho from NVT runs at three densities (N = 2048): the quadratic through them is the
    # central difference, whose curvature error cancels; 25,000 steps give dP/drho to ~1.1 % (five densities
    # x 40,000 steps took 2.4x longer for a tolerance of 10 %)
    rhos = RHO * np.array([0.94, 1.0, 1.06])
    P, Perr = [], []
    for k, rho in enumerate(rhos):
        res = run_deck(lj_deck(8, rho, 25000, 100 + k), tmp_path / f"p{k}")
        p = np.asarray(res.thermo[-1]["Press"])
        P.append(p.mean())
        blocks = np.array_split(p, 10)
        Perr.append(np.std([b.mean() for b in blocks], ddof=1) / np.sqrt(10))
    c = np.polyfit(rhos - RHO, P, 2, w=1 / np.asarray(Perr))
    dPdrho = c[1]
    s0_eos = T / dPdrho

    # route 2: KBI from an NVT trajectory (N = 4000 = 4 * 10^3, L = 20 sigma)
    wd = tmp_path / "kbi"
    run_deck(lj_deck(10, RHO, 30000, 7, dump="traj.lammpstrj", every=100), wd)
    u = mda.Universe(str(wd / "traj.lammpstrj"), format="LAMMPSDUMP", topology_format="LAMMPSDUMP")
    kb = KirkwoodBuff([u.atoms], nbins=400, n_blocks=10).run(start=1)
    G, Gerr = kb.results.G_inf[0, 0], kb.results.G_inf_err[0, 0]
    s0_kbi = 1 + RHO * G
    print(f"S(0): KBI {s0_kbi:.4f} +- {RHO * Gerr:.4f}, EOS {s0_eos:.4f} "
          f"(dP/drho = {dPdrho:.4f}); u2 {1 + RHO * kb.results.G_inf_u2[0, 0]:.4f}, "
          f"running {1 + RHO * kb.results.G_inf_running[0, 0]:.4f}, "
          f"raw running(R=9.5) {1 + RHO * kb.results.running_kbi_raw[0, 0, -5]:.4f}")
    assert s0_kbi == pytest.approx(s0_eos, rel=0.10)
