"""The SPH viscometer, run for real in LAMMPS, checked against the exact start-up Couette solution."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

import multiscale as ms
from multiscale import couette

from _deck_helpers import assert_export_reproduces_run
from multiscale.viscometer import Viscometer

CONTRACT_KEYS = {"framework", "fluid", "params", "nu_target", "nu_half", "nu_fit", "nu_fit_stderr", "profile_rms",
                 "slip_top", "slip_bottom", "lag_time", "t_half", "reynolds", "mach", "n_particles", "n_steps", "dt",
                 "wall_time", "converged", "output"}


def _cli(*args, timeout=300):
    proc = subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def quick_oil(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    proc = _cli("viscometer", "sph", "--fluid", "oil", "--preset", "quick", "--json", "--out", str(out))
    return json.loads(proc.stdout), out


def test_quick_preset_meets_acceptance(quick_oil):
    res, out = quick_oil
    assert CONTRACT_KEYS <= set(res)
    assert res["converged"] is True
    # the run lasted long enough to measure (timing targets live in benchmarks/, not in tests)
    assert res["n_steps"] * res["dt"] > 3 * res["t_half"]
    # the two estimators are independent views of the same run
    assert abs(res["nu_half"] - res["nu_fit"]) / res["nu_fit"] < 0.10
    assert res["profile_rms"] < 0.05
    assert abs(res["slip_top"]) < 0.05 and abs(res["slip_bottom"]) < 0.05
    assert res["mach"] == pytest.approx(1e-3 / res["params"]["c0"], rel=1e-9) and res["mach"] <= 0.1
    assert res["reynolds"] == pytest.approx(res["params"]["c0"] * res["mach"] * 1e-3 / res["nu_fit"], rel=1e-9)
    # a second, independent route: steady wall shear stress / shear rate
    assert abs(res["nu_stress"] - res["nu_fit"]) / res["nu_fit"] < 0.05


def test_quick_outputs_open_and_hold_profiles(quick_oil):
    res, out = quick_oil
    assert (out / "viscometer.png").stat().st_size > 10_000
    with h5py.File(res["output"], "r") as f:
        t, ys, us = f["profiles/t"][()], f["profiles/y_star"][()], f["profiles/u_star"][()]
        assert us.shape == (len(t), len(ys)) and len(t) >= 200
        assert "in.lammps" not in f["deck"].attrs["text"] and "smd/ulsph" in f["deck"].attrs["text"]
        assert f["provenance"].attrs["multiscale_version"] == ms.__version__
        # the stored exact profile is the analytic solution at the fitted nu (an independent re-evaluation)
        nu, lag = f["result"].attrs["nu_fit"], f["result"].attrs["lag_time"]
        exact = couette.velocity(np.clip(t - lag, 0, None)[:, None] * nu / 1e-3 ** 2, ys[None, :])
        np.testing.assert_allclose(f["profiles/u_star_exact"][()], exact, atol=1e-12)
        assert np.sqrt(np.mean((us - exact) ** 2)) == pytest.approx(res["profile_rms"], rel=1e-6)


@pytest.mark.parametrize("nu", [1e-5, 5e-5])
def test_closed_loop_target_viscosity(nu):
    proc = _cli("viscometer", "sph", "--density", "1000", "--viscosity", f"{nu}", "--json")
    res = json.loads(proc.stdout)
    assert res["converged"]
    assert abs(res["nu_fit"] - nu) / nu < 0.10, res["nu_fit"]


def test_viscosity_independent_of_wall_speed():
    enc = ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=2e-5), framework="sph")
    nus = {u: Viscometer(enc, wall_speed=u).run().nu_fit for u in (0.5e-3, 2e-3)}
    assert abs(nus[0.5e-3] - nus[2e-3]) / nus[2e-3] < 0.10


def test_exported_deck_reproduces_inprocess_profiles(tmp_path):
    enc = ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=3e-5), framework="sph", resolution=10)
    visc = Viscometer(enc, duration=0.3, adaptive=False, workdir=tmp_path / "inproc")
    assert_export_reproduces_run(visc, tmp_path / "export")


@pytest.mark.slow
def test_viscosity_linear_in_q1():
    base = ms.generic(params={"density": 1000, "c0": 0.2, "q1": 10, "spacing": 5e-5}, framework="sph")
    q1s = np.array([2.0, 5.0, 10.0, 20.0, 50.0])
    nus = np.array([Viscometer(base.with_params(q1=q)).run().nu_fit for q in q1s])
    slope, icpt = np.polyfit(q1s, nus, 1)
    r2 = 1 - np.sum((nus - (slope * q1s + icpt)) ** 2) / np.sum((nus - nus.mean()) ** 2)
    assert r2 >= 0.98, (nus, r2)


def test_reversing_the_wall_brings_particles_back():
    """Stokes flow is reversible: shear forward, reverse for as long, particles return (report §5.1)."""
    enc = ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=2e-5), framework="sph")
    res = Viscometer(enc, reversal=True, duration=0.8).run()
    travel_top = res.wall_speed * res.t[-1] / enc.params["spacing"]  # how far the top row went, in spacings
    residual = res.extra["reversal_residual_over_spacing"]
    assert travel_top > 0.5
    assert residual < 0.1 * travel_top, (residual, travel_top)
