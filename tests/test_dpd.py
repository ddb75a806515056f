"""DPD: encoding against the Groot-Rabone map, the Lees-Edwards viscometer and Green-Kubo, run for real."""

import json
import math
import subprocess
import sys

import pytest

import multiscale as ms
from multiscale import engine
from multiscale.equilibrium import EquilibriumRun
from multiscale.frameworks import dpd_theory as theory
from multiscale.viscometer import Viscometer

CONTRACT_KEYS = {"framework", "fluid", "params", "nu_target", "nu_half", "nu_fit", "nu_fit_stderr", "profile_rms",
                 "slip_top", "slip_bottom", "lag_time", "t_half", "reynolds", "mach", "n_particles", "n_steps", "dt",
                 "wall_time", "converged", "output"}
GW = dict(a=25.0, gamma=4.5, density=3.0)


def gw(**kw):
    return ms.generic(params={**GW, **kw}, framework="dpd")


def test_kinetic_theory_anchor():
    # ANCHORS §5: rho = 3, gamma = 4.5 -> D = 0.531, nu = 0.319
    assert theory.kinetic_D(4.5, 3.0) == pytest.approx(0.531, abs=5e-4)
    assert theory.kinetic_nu(4.5, 3.0) == pytest.approx(0.319, abs=5e-4)


def test_encode_water_groot_rabone():
    proc = subprocess.run([sys.executable, "-m", "multiscale", "encode", "dpd", "--fluid", "water", "--json"],
                          capture_output=True, text=True, check=True)
    enc = json.loads(proc.stdout)
    m = enc["mapping"]
    assert enc["params"]["a"] == pytest.approx((16 * 3 - 1) / (2 * 0.101 * 3), rel=1e-12)  # 77.56
    assert round(enc["params"]["a"]) == 78
    assert m["rc_angstrom"] == pytest.approx(3.107 * 9 ** (1 / 3), rel=1e-12)         # 6.46 A
    assert m["mass_unit_amu"] == pytest.approx(54.0)
    # time through viscosity: tau = nu_sim rc^2 / nu_real
    assert m["time_unit_s"] == pytest.approx(enc["nu_predicted"] * m["length_unit_m"] ** 2 / 8.93e-7, rel=1e-12)
    assert m["schmidt_kinetic_theory"] == pytest.approx(m["nu_kinetic_theory"] / m["D_kinetic_theory"])
    assert any("Schmidt" in w for w in enc["warnings"])


def test_lees_edwards_cell_contract_and_export(tmp_path):
    visc = Viscometer(gw(), gap=6.0, replicas=1, reversals=2, duration=0.2)
    res = visc.run(out=tmp_path)
    d = res.as_dict()
    assert CONTRACT_KEYS <= set(d)
    assert d["output"] and (tmp_path / "viscometer.h5").exists()
    # one short replica is noisy, but the measured viscosity is a DPD viscosity, not noise
    assert 0.15 < res.nu_fit < 0.5
    assert res.profile_rms < 0.1
    assert abs(res.extra["temperature"] - 1.0) < 0.03
    # second route: the steady shear stress -P_xy / shear rate
    assert abs(res.extra["nu_stress"] - res.nu_fit) / res.nu_fit < 0.25
    deck = visc.export(tmp_path / "export")
    text = deck.read_text()
    assert "fix shear all deform 1 xy vel 1.6 remap v" in text and "comm_modify vel yes" in text
    assert "hybrid" not in text and "dump" not in text
    proc = subprocess.run(engine.lmp_command() + ["-in", "in.lammps", "-log", "log.lammps", "-screen", "none"],
                          cwd=deck.parent, env=engine.subprocess_env(), capture_output=True, timeout=300)
    assert proc.returncode == 0 and (deck.parent / "profile.dat").stat().st_size > 0


def test_green_kubo_short_run_is_a_dpd_viscosity():
    res = EquilibriumRun(gw(), duration=100, replicas=2).run()
    assert 0.1 < res.nu < 0.6
    assert 0.2 < res.D < 0.45          # measured D of the GW fluid is ~0.3 (kinetic theory 0.53 overestimates)
    assert abs(res.temperature - 1.0) < 0.02


@pytest.mark.slow
def test_viscometer_and_green_kubo_agree():
    v = Viscometer(gw()).run()
    g = EquilibriumRun(gw(), duration=400, replicas=6).run()
    assert abs(v.nu_fit - g.nu) / v.nu_fit < 0.10, (v.nu_fit, v.nu_fit_stderr, g.nu, g.nu_stderr)
    assert v.nu_fit_stderr / v.nu_fit < 0.05 and g.nu_stderr / g.nu < 0.10


@pytest.mark.slow
def test_viscosity_rises_with_gamma():
    # kinetic theory predicts a minimum near gamma ~ 7 (its kinetic part ~ 1/gamma is overestimated);
    # the measured viscosity rises monotonically, dominated by the dissipative part ~ gamma
    nus = [Viscometer(gw(gamma=g)).run().nu_fit for g in (4.5, 9.0, 18.0)]
    assert nus[0] < nus[1] < nus[2], nus


@pytest.mark.slow
def test_halving_dt_changes_little_and_temperature_is_kT():
    a = Viscometer(gw(dt=0.02)).run()
    b = Viscometer(gw(dt=0.01)).run()
    assert abs(a.nu_fit - b.nu_fit) / b.nu_fit < 0.03 + 2 * math.hypot(a.nu_fit_stderr, b.nu_fit_stderr) / b.nu_fit
    assert abs(b.extra["temperature"] - 1.0) < 0.01


@pytest.mark.slow
def test_water_round_trip_to_si():
    enc = ms.generic("water", framework="dpd")
    assert "viscometer-measured" in enc.relation  # tau comes from a measured nu (data/dpd_viscosity.json)
    res = Viscometer(enc, seed=7, replicas=3).run()  # other seeds than the calibration's
    assert abs(res.nu_si - 8.93e-7) / 8.93e-7 < 0.10, res.nu_si
