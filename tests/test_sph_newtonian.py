"""sph-newtonian: Morris SPH with the viscosity as an input, run for real in LAMMPS (Lees-Edwards cell)."""

import json
import subprocess
import sys

import numpy as np
import pytest

import multiscale as ms
from multiscale import couette, registry
from multiscale.errors import ParameterError

from _deck_helpers import assert_export_reproduces_run
from multiscale.viscometer import Viscometer

OIL_NU = 5.2e-5


def _cli(*args, timeout=600):
    proc = subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_registered_and_available():
    assert "sph-newtonian" in registry.names()
    info = registry.describe("sph-newtonian")
    assert info["available"], info["missing"]
    assert "pair:sph/taitwater/morris" in info["styles"]


def test_encoding_takes_the_viscosity_as_input():
    enc = ms.generic("oil", framework="sph-newtonian")
    p = enc.params
    assert p["viscosity"] == OIL_NU and enc.nu_predicted == OIL_NU
    assert enc.relation.startswith("input")
    # c0 = 10 nu/L (acoustic time a tenth of the viscous time), h = L/20, Lucy cutoff 2 h
    assert p["c0"] == pytest.approx(10 * OIL_NU / 1e-3)
    assert p["spacing"] == pytest.approx(5e-5) and p["cutoff"] == pytest.approx(1e-4)
    assert enc.numerics["wall_speed"] == pytest.approx(1e-3) and enc.numerics["reynolds"] < 0.1
    # a ten times less viscous fluid: everything scales, the Reynolds number is capped
    low = ms.generic(ms.Fluid(name="w", density=918, kinematic_viscosity=5e-7), framework="sph-newtonian")
    assert low.params["c0"] == pytest.approx(p["c0"] / 104)
    assert low.numerics["reynolds"] == pytest.approx(0.1)


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="2D"):
        ms.generic("oil", framework="sph-newtonian", dimension=3)
    with pytest.raises(ParameterError, match="Mach"):
        ms.generic("oil", framework="sph-newtonian", c0=1e-3)
    with pytest.raises(ParameterError, match="resolution"):
        ms.generic("oil", framework="sph-newtonian", resolution=4)
    with pytest.raises(ParameterError, match="viscosity"):
        ms.generic(params={"density": 918, "viscosity": -1, "c0": 0.5, "spacing": 5e-5}, framework="sph-newtonian")
    with pytest.raises(ParameterError, match="unknown"):
        ms.generic(params={"density": 918, "viscosity": 5e-5, "c0": 0.5, "spacing": 5e-5, "q1": 1},
                   framework="sph-newtonian")
    with pytest.raises(ParameterError, match="whole number"):
        Viscometer(ms.generic("oil", framework="sph-newtonian"), gap=1.01e-3)
    with pytest.raises(ParameterError, match="replicas"):  # a deterministic fluid repeats itself: no such option
        Viscometer(ms.generic("oil", framework="sph-newtonian"), replicas=2)
    with pytest.raises(ParameterError, match="unknown sph-newtonian viscometer option"):
        Viscometer(ms.generic("oil", framework="sph-newtonian"), contact_stiffness=1e9)


@pytest.mark.parametrize("name", ["sph-newtonian", "sdpd"])
def test_contract_members(name):
    """Units, knobs, uncertainty, sweep reference: what the rest of the package asks the framework."""
    fw = registry.get(name)
    assert fw.units.si and fw.units.viscosity == "m^2/s" and not fw.has_equilibrium
    enc = ms.generic("oil", framework=name)
    (knob,) = fw.viscosity_knobs(enc)
    assert knob.name == "viscosity" and knob.exponent == 1.0 and knob.low < OIL_NU < knob.high
    corrected, note = fw.corrected(enc, 1.1)   # validate's correction moves the input viscosity itself
    assert corrected.params["viscosity"] == pytest.approx(1.1 * OIL_NU) and "viscosity" in note
    visc = Viscometer(enc)
    (bias,) = fw.systematic_uncertainty(enc, visc.setup).values()
    assert 0 < bias < 0.01
    assert fw.systematic_uncertainty(ms.generic("oil", framework=name, resolution=10), visc.setup) == {}
    ref = dict(fw.sweep.reference)
    geom = {k: ref.pop(k) for k in ("gap", "wall_speed")}
    ref.pop("seed")
    enc_ref = ms.generic(params=ref, framework=name, **geom)
    assert Viscometer(enc_ref).setup.n_particles == 480
    assert set(fw.sweep.units) >= set(fw.PARAMS) | {"gap", "wall_speed", "resolution", "viscosity"}


def test_deck_passes_mu_and_slides_images_in_box_units():
    enc = ms.generic("oil", framework="sph-newtonian")
    visc = Viscometer(enc)
    deck = visc.setup.scene_for(1).render()
    mu = 918 * OIL_NU
    assert f"pair_coeff * * 918 0.52 {mu:.10g} 0.0001" in deck
    assert "atom_style sph" in deck and "fix integrate all sph" in deck
    assert "remap v flip yes units box" in deck  # lattice units would slide the images h times slower
    assert visc.setup.plan.limiting == "viscous"
    assert visc.setup.plan.dt == pytest.approx(0.2 * 5e-5 ** 2 / OIL_NU)


def test_quick_oil_matches_input_viscosity():
    res = Viscometer(ms.generic("oil", framework="sph-newtonian")).run()
    assert res.converged
    assert abs(res.nu_fit / OIL_NU - 1) < 0.05, res.nu_fit
    # second estimator on the same run: half-time of the quarter point
    assert abs(res.nu_half / res.nu_fit - 1) < 0.02
    assert res.profile_rms < 0.01
    # the run reproduces the exact Lees-Edwards start-up at the input nu, not only at the fitted one
    exact = couette.velocity_lees_edwards(np.clip(res.t - res.lag_time, 0, None)[:, None] * OIL_NU / res.gap ** 2,
                                          res.y_star[None, :])
    assert np.sqrt(np.mean((res.u_star - exact) ** 2)) < 0.01


def test_viscosity_follows_the_input():
    """Doubling the input viscosity doubles the measured one (the input, not a side effect, sets nu)."""
    fl = [ms.Fluid(name="t", density=1000, kinematic_viscosity=nu) for nu in (2e-5, 4e-5)]
    # same c0 and wall speed for both: only mu in the deck differs
    nus = [Viscometer(ms.generic(f, framework="sph-newtonian", c0=0.5, wall_speed=1e-3)).run().nu_fit for f in fl]
    assert nus[1] / nus[0] == pytest.approx(2.0, rel=0.03)


def test_exported_deck_runs_with_plain_lmp(tmp_path):
    enc = ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=3e-5), framework="sph-newtonian",
                     resolution=10)
    visc = Viscometer(enc, duration=0.1, adaptive=False, workdir=tmp_path / "inproc")
    assert_export_reproduces_run(visc, tmp_path / "export")


@pytest.mark.slow
@pytest.mark.parametrize("nu", [5.2e-5, 5e-6, 5e-7])
def test_cli_viscosity_ladder_two_decades(nu):
    res = json.loads(_cli("viscometer", "sph-newtonian", "--density", "918", "--viscosity", f"{nu}",
                          "--preset", "quick", "--json", "--quiet").stdout)
    assert res["converged"]
    assert abs(res["nu_fit"] / nu - 1) < 0.05, res["nu_fit"]


def test_resolution_report_uses_the_framework(tmp_path):
    """The generic resolution report (a sweep over the encoding's resolution) runs it unchanged."""
    _cli("report", "viscometer", "--framework", "sph-newtonian", "--resolutions", "10,14", "--out", str(tmp_path))
    text = (tmp_path / "viscometer_report.md").read_text()
    assert "sph-newtonian" in text and "| 14 |" in text and "| 10 |" in text
