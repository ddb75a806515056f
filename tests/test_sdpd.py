"""sdpd: smoothed DPD with viscosity and temperature as inputs, run for real in LAMMPS."""

import json
import math
import tempfile
import subprocess
import sys

import pytest

import multiscale as ms
from multiscale import registry
from multiscale.errors import ParameterError
from multiscale.frameworks.sdpd import KB, thermal_speed
from multiscale.frameworks.sdpd_thermal import at_rest

from _deck_helpers import assert_export_reproduces_run
from multiscale.viscometer import Viscometer

OIL_NU, OIL_T = 5.2e-5, 298.15


def _cli(*args, timeout=900):
    proc = subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_registered_and_available():
    info = registry.describe("sdpd")
    assert info["available"], info["missing"]
    assert "pair:sdpd/taitwater/isothermal" in info["styles"]


def test_encoding_carries_viscosity_and_temperature():
    enc = ms.generic("oil", framework="sdpd")
    p = enc.params
    assert p["viscosity"] == OIL_NU and p["temperature"] == OIL_T and enc.nu_predicted == OIL_NU
    m = 918 * 5e-5 ** 2
    assert enc.numerics["particle_mass"] == pytest.approx(m)
    assert enc.numerics["thermal_speed"] == pytest.approx(math.sqrt(KB * OIL_T / m))
    assert thermal_speed(OIL_T, m) == pytest.approx(4.235e-8, rel=1e-3)  # ANCHORS §9: ~4e-8 m/s at these scales


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="2D"):
        ms.generic("oil", framework="sdpd", dimension=3)
    with pytest.raises(ParameterError, match="temperature"):  # required: the noise needs it
        ms.generic(params={"density": 918, "viscosity": 5e-5, "c0": 0.5, "spacing": 5e-5}, framework="sdpd")
    with pytest.raises(ParameterError, match="differs"):
        ms.generic("oil", framework="sdpd", params={"density": 918, "viscosity": 5e-5, "c0": 0.5,
                                                     "spacing": 5e-5, "temperature": 350.0})
    with pytest.raises(ParameterError, match="(?i)mach"):
        ms.generic("oil", framework="sdpd", mach=0.5)


def test_deck_is_thermal_2d_and_seeded_per_replica():
    visc = Viscometer(ms.generic("oil", framework="sdpd"))
    a, b = visc.setup.scene_for(1).render(), visc.setup.scene_for(2).render()
    mu = 918 * OIL_NU
    assert f"pair_style sdpd/taitwater/isothermal 298.15 {mu:.10g} 1" in a
    assert f"pair_style sdpd/taitwater/isothermal 298.15 {mu:.10g} 2" in b
    assert "fix plane all enforce2d" in a and "compute t_profile all temp/profile 1 0 0 y 20" in a
    assert Viscometer(ms.generic("oil", framework="sdpd"), replicas=3).setup.seeds == [1, 1001, 2001]
    assert "c_t_profile" in a  # profile-unbiased temperature in thermo (plain temp counts the flow)
    # dt from the thermal criterion: the temperature bias 1.3 dt nu/h^2 stays below 1 %
    assert visc.setup.plan.limiting == "thermal"
    assert 1.3 * visc.setup.plan.dt * OIL_NU / 5e-5 ** 2 < 0.01


def _within_2_percent(res):
    """|T - T0| < 2 % of T0, allowing 2.5 standard errors of the sample mean (120-480 particles: ~1 %)."""
    return abs(res["temperature"] - OIL_T) < 0.02 * OIL_T + 2.5 * res["temperature_stderr"]


def test_temperature_at_rest_and_thermal_speed(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))   # where its scratch run would be left
    res = at_rest(ms.generic("oil", framework="sdpd", resolution=10))
    assert not list(tmp_path.iterdir()), "at_rest left its scratch directory behind"
    assert res["temperature_stderr"] < 0.02 * OIL_T, res
    assert _within_2_percent(res), res
    for key in ("v_rms_x", "v_rms_y"):
        assert abs(res[key] / res["thermal_speed"] - 1) < 0.05, res


def test_velocity_fluctuations_scale_as_sqrt_kT_over_m():
    """Halving the particle size quarters the mass (2D): the thermal speed doubles.

    The two cells are dimensionless copies (L = 8 h, c0 ~ nu/L), so with one
    seed the random forces must scale exactly as sqrt(kT/m) for the runs to be
    copies too (over a short sample: over ~10^4 steps chaos amplifies the
    rounding differences of the two scales, ratio 2.0065 after 16667 steps);
    the absolute value is checked against sqrt(kT/m) as well.
    """
    out = []
    for h in (1.25e-4, 6.25e-5):
        enc = ms.generic("oil", framework="sdpd", resolution=8, gap=8 * h)
        out.append(at_rest(enc, steps=3000))
    m = [918 * h ** 2 for h in (1.25e-4, 6.25e-5)]
    assert out[1]["v_rms_x"] / out[0]["v_rms_x"] == pytest.approx(math.sqrt(m[0] / m[1]), rel=1e-4)
    assert out[1]["v_rms_y"] / out[0]["v_rms_y"] == pytest.approx(2.0, rel=1e-4)
    for r in out:  # 80 particles: a few % of sampling noise
        assert abs(r["temperature"] / OIL_T - 1) < 0.05
        assert abs(math.hypot(r["v_rms_x"], r["v_rms_y"]) / (math.sqrt(2) * r["thermal_speed"]) - 1) < 0.05


def test_exported_deck_runs_with_plain_lmp(tmp_path):
    enc = ms.generic("oil", framework="sdpd", resolution=8)
    visc = Viscometer(enc, duration=0.02, frames=10, adaptive=False, workdir=tmp_path / "inproc")
    assert_export_reproduces_run(visc, tmp_path / "export")


@pytest.mark.slow
def test_quick_oil_matches_input_viscosity_at_the_right_temperature():
    # adaptive=False: a run stopped early by the adaptive check does not collect its thermo (temperature)
    res = Viscometer(ms.generic("oil", framework="sdpd"), adaptive=False).run()
    assert res.converged
    assert abs(res.nu_fit / OIL_NU - 1) < 0.05, res.nu_fit
    assert abs(res.nu_half / res.nu_fit - 1) < 0.02
    # profile-unbiased temperature under shear
    assert abs(res.extra["temperature"] / OIL_T - 1) < 0.02, res.extra["temperature"]


@pytest.mark.slow
@pytest.mark.parametrize("nu", [5.2e-5, 5e-6, 5e-7])
def test_cli_viscosity_ladder_two_decades(nu):
    res = json.loads(_cli("viscometer", "sdpd", "--density", "918", "--viscosity", f"{nu}",
                          "--preset", "quick", "--json", "--quiet").stdout)
    assert res["converged"]
    assert abs(res["nu_fit"] / nu - 1) < 0.05, res["nu_fit"]


@pytest.mark.slow
def test_thermal_speed_two_sizes_at_quick_resolution():
    """The same check on the quick cell's particles (h = 5e-5 m) and twice as coarse ones, independent seeds."""
    res = [at_rest(ms.generic("oil", framework="sdpd", resolution=n), seed=s) for n, s in ((10, 3), (20, 5))]
    ratio = res[1]["v_rms_x"] / res[0]["v_rms_x"]
    assert ratio == pytest.approx(2.0, rel=0.04)
    for r in res:
        assert _within_2_percent(r), r
