"""The three-scale chain (multiscale.chain): parameter relations, bad input, a tiny DPD check, the full chain.

Independent references: Groot and Rabone's water repulsion (dpd_theory.groot_rabone), the
Flory-Huggins free energy differentiated numerically, the exact S(0) = 1 and Gamma = 1 of
the ideal (a = 0) DPD gas, and the input trajectory's own numbers for the full chain.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from multiscale.chain import mapping
from multiscale.errors import ParameterError
from multiscale.frameworks.dpd_theory import EOS_ALPHA, groot_rabone

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
GRO, XTC = ROOT / "data" / "martini_mixture.gro", ROOT / "data" / "martini_mixture.xtc"


# ------------------------------------------------------------------ relations
@pytest.mark.parametrize("n_m", [1.0, 3.0, 5.0])
def test_a_from_compressibility_is_groot_rabone_for_water(n_m):
    # water: kappa^-1 = 16 per molecule, i.e. S(0) = 1/16 (Groot & Rabone 2001)
    assert mapping.a_from_s0(1.0 / 16.0, n_m) == pytest.approx(groot_rabone(n_m)["a"], rel=1e-12)


def test_s0_of_a_inverts_a_of_s0_and_matches_groot_warren_standard_fluid():
    # Groot-Warren a = 25 at rho = 3: kappa^-1 = 1 + 2 * 0.101 * 25 * 3 = 16.15
    assert 1.0 / mapping.s0_from_a(25.0) == pytest.approx(1 + 2 * EOS_ALPHA * 75.0)
    for s0 in (0.03, 0.28, 0.9):
        assert mapping.s0_from_a(mapping.a_from_s0(s0)) == pytest.approx(s0, rel=1e-12)
    # at N_m the DPD target is S(0) / N_m
    assert mapping.s0_from_a(mapping.a_from_s0(0.1, n_m=2.0)) == pytest.approx(0.05)


@pytest.mark.parametrize("chi,x1", [(0.5, 0.8), (1.2, 0.5), (-0.3, 0.3)])
def test_gamma_of_chi_is_the_flory_huggins_second_derivative(chi, x1):
    # Gamma = x1 x2 d^2(f/kT)/dx1^2 for f/kT = x ln x + (1-x) ln(1-x) + chi x (1-x), by finite differences
    f = lambda x: x * math.log(x) + (1 - x) * math.log(1 - x) + chi * x * (1 - x)
    h = 1e-4
    f2 = (f(x1 + h) - 2 * f(x1) + f(x1 - h)) / h ** 2
    assert mapping.gamma_from_chi(chi, x1) == pytest.approx(x1 * (1 - x1) * f2, rel=1e-6)
    assert mapping.chi_from_gamma(mapping.gamma_from_chi(chi, x1), x1) == pytest.approx(chi, rel=1e-12)


def test_martini_mixture_first_guess():
    # Gamma = 0.84 at x1 = 0.8: chi = 0.16 / 0.32 = 0.5; Groot-Warren 0.286 per kT/rc at rho = 3
    p = mapping.dpd_parameters(0.0331, 0.84, 0.8)
    assert p["chi"] == pytest.approx(0.5)
    assert p["delta_a"] == pytest.approx(0.5 / 0.286)
    assert p["a"][0][1] - p["a"][0][0] == pytest.approx(p["delta_a"])
    assert mapping.delta_a_from_chi(0.689, rho=5.0) == pytest.approx(1.0)


def test_scales():
    # rc^3 = rho N_m / n; the diffusion map returns the input D; the viscosity map the real nu
    assert mapping.length_unit(8.29, 1.0, 3.0) ** 3 == pytest.approx(3.0 / 8.29)
    rc = 7e-10
    tau = mapping.time_unit("diffusion", rc, D_dpd=0.2, D_md_si=2e-9)
    assert 0.2 * rc ** 2 / tau == pytest.approx(2e-9)
    tau = mapping.time_unit("viscosity", rc, nu_dpd=0.3, nu_real=1e-6)
    assert 0.3 * rc ** 2 / tau == pytest.approx(1e-6)


@pytest.mark.parametrize("call", [
    lambda: mapping.a_from_s0(1.2),              # softer than the ideal DPD gas at N_m = 1
    lambda: mapping.a_from_s0(-0.01),
    lambda: mapping.chi_from_gamma(0.8, 1.0),
    lambda: mapping.chi_slope(8.0),
    lambda: mapping.time_unit("both", 1e-9, D_dpd=1, D_md_si=1),
])
def test_relations_refuse_bad_numbers(call):
    with pytest.raises(ParameterError):
        call()


# ------------------------------------------------------------------ bad input (CLI, exit 2)
def _cli(argv, capsys):
    from multiscale.cli import main

    rc = main(argv)
    return rc, capsys.readouterr().err


def test_cli_mixture_flag_with_one_species(capsys, tmp_path):
    rc, err = _cli(["chain", str(GRO), str(XTC), "--select", "name W", "--mixture", "--out", str(tmp_path / "o")],
                   capsys)
    assert rc == 2 and "second --select" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("flag,value", [("--dpd-segments", "0"), ("--confidence", "-1"), ("--confidence", "nan")])
def test_cli_bad_stopping_rule(capsys, flag, value):
    rc, err = _cli(["chain", str(GRO), str(XTC), "--select", "name W", flag, value], capsys)
    assert rc == 2 and flag in err and len(err.strip().splitlines()) == 1


def _first_frames(path, n):
    """The shipped mixture's first *n* frames written to *path* (the format follows its suffix)."""
    import MDAnalysis as mda

    u = mda.Universe(str(GRO), str(XTC))
    with mda.Writer(str(path), u.atoms.n_atoms) as w:
        for _ in u.trajectory[:n]:
            w.write(u.atoms)
    return path


def test_cli_no_box(capsys, tmp_path):
    xyz = _first_frames(tmp_path / "nobox.xyz", 3)   # xyz carries no box
    rc, err = _cli(["chain", str(GRO), str(xyz), "--select", "name W"], capsys)
    assert rc == 2 and "periodic box" in err


def test_cli_too_short_for_diffusion(capsys, tmp_path):
    short = _first_frames(tmp_path / "short.xtc", 4)
    rc, err = _cli(["chain", str(GRO), str(short), "--select", "name W", "--select", "name P1"], capsys)
    assert rc == 2 and "too short" in err


def test_cli_three_species(capsys):
    rc, err = _cli(["chain", str(GRO), str(XTC), "--select", "name W", "--select", "name P1",
                    "--select", "name X"], capsys)
    assert rc == 2 and "one or two --select" in err


# ------------------------------------------------------------------ a tiny DPD check (LAMMPS)
def test_ideal_dpd_mixture_has_s0_and_gamma_one(tmp_path):
    """a_ij = 0 is the ideal gas: S(0) = 1 and Gamma = 1 exactly; the same classes must find them."""
    from multiscale.frameworks.dpd_mixture import DPDBox, run_box
    from multiscale.chain.measure import measure

    run = run_box(DPDBox(a=[[0, 0], [0, 0]], x=[0.5, 0.5], n_beads=600, t_equilibrate=2.0, t_sample=40.0,
                         t_frame=0.5), workdir=tmp_path)
    assert len(run.universe.trajectory) == 81     # t = 0 and every 0.5 tau to 40 tau
    assert run.temperature == pytest.approx(1.0, abs=0.03)
    groups = [run.universe.select_atoms(f"type {k}") for k in (1, 2)]
    m = measure(groups, diffusion=True)
    assert abs(m["s0"] - 1.0) < max(3 * m["s0_err"], 0.05), m["s0"]
    assert abs(m["gamma"] - 1.0) < max(3 * m["gamma_err"], 0.05), m["gamma"]
    # the two species are the same particles: the same D within the error bars
    d1, d2 = m["D_self"]
    assert abs(d1 - d2) < 3 * math.hypot(*m["D_self_err"]) + 0.03 * d1
    # Groot-Warren kinetic theory D = 45/(2 pi gamma rho) is an order-of-magnitude guide (measured here: +29 %)
    assert 0.7 < d1 / (45 / (2 * math.pi * 4.5 * 3.0)) < 1.5


def test_repulsive_dpd_fluid_s0_near_groot_warren(tmp_path):
    """One species at a = 25: S(0) near the Groot-Warren EOS value 1/16.15 (the EOS fit is good to ~10 %)."""
    from multiscale.frameworks.dpd_mixture import DPDBox, run_box
    from multiscale.chain.measure import measure

    run = run_box(DPDBox(a=[[25.0]], x=[1.0], n_beads=1000, t_equilibrate=5.0, t_sample=40.0, t_frame=0.5),
                  workdir=tmp_path)
    m = measure([run.universe.atoms], diffusion=False)
    assert m["s0"] == pytest.approx(mapping.s0_from_a(25.0), abs=max(3 * m["s0_err"], 0.01))


# ------------------------------------------------------------------ the full chain
@pytest.mark.long   # ~5-15 min on 2 shared cores (docs/chain.md): not a CI test
def test_full_chain_on_the_martini_mixture(tmp_path, capsys):
    from multiscale.cli import main

    out = tmp_path / "chain"
    assert main(["chain", str(GRO), str(XTC), "--select", "name W", "--select", "name P1", "--names", "W,P1",
                 "--mixture", "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert abs(r["gamma_dpd"] / r["gamma_input"] - 1) <= 0.10
    assert abs(r["s0_dpd"] / r["s0_input"] - 1) <= 0.05
    assert abs(r["nu_sph"] / r["nu_dpd_si"] - 1) <= 0.05
    # diffusion time map: DPD's Darken diffusivity equals the input's, so D_Fick differs only by Gamma
    assert r["D_fick_dpd"] / r["D_fick_input"] == pytest.approx(r["gamma_dpd"] / r["gamma_input"], rel=1e-6)
    from multiscale.chain.pipeline import sha256
    from multiscale.results import load_h5

    for child, parent in (("dpd_calibration.h5", "md_input.h5"), ("dpd_viscometer.h5", "dpd_calibration.h5"),
                          ("sph_viscometer.h5", "dpd_viscometer.h5")):
        assert load_h5(out / child)["provenance"]["parent_sha256"] == sha256(out / parent)
    for png in ("structure.png", "msd.png", "viscometer_profiles.png"):
        assert (out / png).stat().st_size > 1000


def test_stopping_rule():
    from multiscale.chain.calibrate import verdict

    tol = {"s0": 0.05, "gamma": 0.10}
    # inside by more than 1.5 sigma: pass
    assert verdict({"s0": 0.02, "gamma": -0.03}, {"s0": 0.015, "gamma": 0.04}, tol) == "pass"
    # inside but within 1.5 sigma of the edge, or outside by less than 1.5 sigma: sample more
    assert verdict({"s0": 0.02, "gamma": -0.03}, {"s0": 0.025, "gamma": 0.04}, tol) == "more"
    assert verdict({"s0": 0.06, "gamma": 0.0}, {"s0": 0.02, "gamma": 0.01}, tol) == "more"
    # outside by more than 1.5 sigma: fail
    assert verdict({"s0": 0.09, "gamma": 0.0}, {"s0": 0.02, "gamma": 0.01}, tol) == "fail"
    assert verdict({"s0": -0.04}, {"s0": 0.001}, {"s0": 0.05}) == "pass"


def test_root_estimate_fits_resolved_iterates_and_averages_noisy_ones():
    from multiscale.chain.calibrate import root_estimate

    y = lambda x: 2.0 + 0.5 * x          # true slope 0.5; the "theory" says 0.606
    # one point: the theory slope's Newton root, which misses by the slope error
    x1, s1 = root_estimate([(40.0, y(40.0), 0.1)], y(48.0), 0.606)
    assert s1 == 0.606 and x1 == pytest.approx(40.0 + 4.0 / 0.606)
    # points resolved by their errors: the fit lands on the root of a linear response
    x2, s2 = root_estimate([(40.0, y(40.0), 0.1), (x1, y(x1), 0.1), (50.0, y(50.0), 0.2)], y(48.0), 0.606)
    assert s2 == pytest.approx(0.5) and x2 == pytest.approx(48.0)
    # points closer than their noise: the weighted mean of the Newton estimates (theory slope),
    # which beats the last point's estimate alone on average over noise realisations
    rng = np.random.default_rng(3)
    xs = (48.0, 45.0, 50.0, 47.0, 49.0, 46.0)
    mean_err, last_err = [], []
    for _ in range(200):
        hist = [(x, y(x) + rng.normal(0, 3.0), 3.0) for x in xs]
        r, s = root_estimate(hist, y(48.0), 0.5)
        assert s == 0.5
        mean_err.append(abs(r - 48.0))
        last_err.append(abs(hist[-1][0] + (y(48.0) - hist[-1][1]) / 0.5 - 48.0))
    assert np.mean(mean_err) < 0.6 * np.mean(last_err)
    # a fitted slope of the wrong sign (noise) is never used
    _, s4 = root_estimate([(40.0, 30.0, 0.01), (44.0, 20.0, 0.01)], 25.0, 0.606)
    assert s4 == 0.606


def test_calibration_pools_segments_until_decided(tmp_path):
    """A tiny one-species box whose target is its own Groot-Warren S(0): segments pool, the rule decides."""
    from multiscale.chain.calibrate import calibrate
    from multiscale.frameworks.dpd_mixture import DPDBox

    box = DPDBox(a=[[25.0]], x=[1.0], n_beads=600, t_equilibrate=5.0, t_sample=30.0, t_frame=1.0)
    p = {"a_ii": 25.0, "s0_target": mapping.s0_from_a(25.0), "density": 3.0, "gamma": 4.5}
    r = calibrate(p, box, workdir=tmp_path, kbi_step=1, max_iterations=2, max_segments=3, confidence=1.5,
                  log=None)
    it = r["iterations"][0]
    assert it["n_segments"] == len(it["seeds"]) == len(set(it["seeds"])) >= 1
    assert it["n_frames_kbi"] == 31 * it["n_segments"]
    assert it["verdict"] in ("pass", "fail", "marginal")
    if it["verdict"] == "pass":
        assert abs(it["misfit"]["s0"]) + 1.5 * it["misfit_err"]["s0"] <= 0.05
    assert it["s0_err"] > 0


@pytest.mark.long   # ~5-10 min
def test_one_species_chain_on_the_martini_water(tmp_path, capsys):
    """Acceptance 2 on a real one-species Martini fluid (data/martini_water): DPD S(0) within 5 %."""
    from multiscale.cli import main

    gro, xtc = ROOT / "data" / "martini_water.gro", ROOT / "data" / "martini_water.xtc"
    assert main(["chain", str(gro), str(xtc), "--select", "name W", "--json", "--out", str(tmp_path / "w")]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["converged"]
    assert abs(r["s0_dpd"] / r["s0_input"] - 1) <= 0.05
    # the input's S(0) against its own NPT volume fluctuations (second method, data/martini_water.json)
    info = json.loads((ROOT / "data" / "martini_water.json").read_text())
    assert abs(r["s0_input"] / info["rho_kT_kappa_T"] - 1) < 0.25
    assert abs(r["nu_sph"] / r["nu_dpd_si"] - 1) <= 0.05
