"""multiscale validate: encode, measure, correct, repeat -- run for real on the SPH quick cell.

The measured numbers are checked against the exact start-up Couette
solution (a refit of the stored profiles), against a rerun of the written
``--params`` file, and the decision logic against hand-computed cases.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import multiscale as ms
from multiscale import couette, registry
from multiscale.errors import ParameterError
from multiscale.validation import decide as dec
from multiscale.validation.record import sha256
from multiscale.viscometer import ViscometerResult

CONTRACT = {"nu_target", "nu_measured", "nu_measured_err", "error", "tolerance", "iterations", "accepted", "params",
            "params_file", "evidence"}
TARGET = 3.1e-5       # m^2/s: between the calibration points, fast in the quick cell (few steps per d^2/nu)
RESOLUTION = "12"     # the quick cell at 12 particles across the gap (~2 s a run); 20 in the slow acceptance test


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def sph_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("validate")
    proc = _cli("validate", "sph", "--density", "1000", "--viscosity", repr(TARGET), "--resolution", RESOLUTION,
                "--json", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), out


def test_sph_quick_reaches_one_percent(sph_run):
    res, out = sph_run
    assert CONTRACT <= set(res)
    assert res["accepted"] is True and res["limit"] == "tolerance"
    assert 1 <= res["iterations"] <= 3 and len(res["evidence"]) == res["iterations"]
    assert abs(res["error"]) <= 0.01 and res["tolerance"] == 0.01
    assert res["nu_target"] == TARGET and res["units"]["nu"] == "m^2/s"
    assert res["nu_measured"] == pytest.approx(TARGET * (1 + res["error"]), rel=1e-12)
    # the run's own error bar is below the tolerance: the 1 % is a measured statement
    assert res["nu_measured_err"] < 0.01 * res["nu_measured"]


def test_evidence_chain_is_the_files_on_disk(sph_run):
    res, out = sph_run
    for k, (path, it) in enumerate(zip(res["evidence"], res["history"]), start=1):
        assert path == str(out / f"iteration_{k}" / "viscometer.h5") and it["output"] == path
        assert sha256(path) == it["sha256"]
        stored = ViscometerResult.load(path)
        assert stored.nu_fit == it["nu_measured"] and stored.nu_target == TARGET
        assert stored.params["q1"] == it["params"]["q1"] and stored.params["c0"] == it["params"]["c0"]
    assert json.loads((out / "validation.json").read_text())["evidence"] == res["evidence"]


def test_final_profiles_refit_independently_meet_the_target(sph_run):
    """Refit the stored profiles of the accepted run against the exact solution (the same estimator, recomputed)."""
    res, out = sph_run
    r = ViscometerResult.load(res["evidence"][-1])
    fit = couette.fit_profiles(r.t, r.y_star * r.gap, r.u_star * r.wall_speed, r.gap, r.wall_speed, lag=True,
                               solution=r.solution)
    assert fit.nu == pytest.approx(res["nu_measured"], rel=1e-9)
    assert abs(fit.nu / TARGET - 1) <= 0.01
    # the half-time estimator (no fit) on the same run is an independent view: within 2 %
    assert abs(r.nu_half / TARGET - 1) < 0.02


def test_corrections_follow_the_secant(sph_run):
    """Each run after the first used the factor the previous errors called for (slope 1, then the secant)."""
    res, out = sph_run
    h = res["history"]
    if len(h) < 2:
        pytest.skip("accepted on the first run: no correction to check")
    ratio = h[1]["params"]["q1"] * h[1]["params"]["c0"] / (h[0]["params"]["q1"] * h[0]["params"]["c0"])
    assert ratio == pytest.approx(1.0 / (1.0 + h[0]["error"]), rel=1e-9)
    assert abs(h[1]["error"]) < abs(h[0]["error"])


def test_accepted_params_rerun_reproduces_the_final_measurement(sph_run, tmp_path):
    res, out = sph_run
    proc = _cli("viscometer", "sph", "--params", res["params_file"], "--density", "1000", "--viscosity", repr(TARGET),
                "--json", "--quiet", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    again = json.loads(proc.stdout)
    last = res["history"][-1]
    assert again["nu_fit"] == last["nu_measured"] and again["n_steps"] == last["n_steps"]
    assert again["error"] == pytest.approx(res["error"], abs=1e-15)
    assert again["verdict"].startswith("pass") and again["accept"] == 0.01
    assert again["wall_speed"] == res["run"]["wall_speed"] and again["gap"] == res["run"]["gap"]


def test_unreachable_target_exits_2_naming_the_bound(tmp_path):
    proc = _cli("validate", "sph", "--density", "1000", "--viscosity", "5e-3", "--out", str(tmp_path / "v"))
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "out of reach" in err
    from multiscale.frameworks.sph import viscosity_model

    q1_max = viscosity_model(2)["valid"]["q1"][1]      # the calibrated range's upper end
    assert f"q1 at its bound {q1_max:g}" in err and "c0" in err and "resolution" in err
    assert not (tmp_path / "v").exists()      # refused before any run


def test_unknown_run_table_key_is_refused(tmp_path):
    enc = ms.generic(ms.Fluid(density=1000, kinematic_viscosity=TARGET), framework="sph")
    p = tmp_path / "p.toml"
    p.write_text("".join(f"{k} = {v!r}\n" for k, v in enc.params.items() if v is not None) + "[viscometer]\nwall_spede = 1e-3\n")
    proc = _cli("viscometer", "sph", "--params", str(p))
    assert proc.returncode == 2 and "wall_spede" in proc.stderr and "wall_speed" in proc.stderr


# ------------------------------------------------------------- decisions
def test_secant_is_exact_on_a_power_law():
    """nu_meas/nu_target = A f^s: slope 1 first, then the secant lands on the target in one step."""
    A, s = 0.9, 0.7
    ratio = lambda x: A * math.exp(s * x)   # x = ln(cumulative factor)
    x, y = [0.0], [math.log(ratio(0.0))]
    f1, how1 = dec.next_factor(x, y)
    assert f1 == pytest.approx(1 / A) and how1 == "model slope 1"
    x.append(math.log(f1))
    y.append(math.log(ratio(x[-1])))
    f2, how2 = dec.next_factor(x, y)
    assert how2.startswith("secant slope 0.7")
    assert ratio(x[-1] + math.log(f2)) == pytest.approx(1.0, rel=1e-12)


def test_secant_refuses_a_slope_the_noise_made():
    f, how = dec.next_factor([0.0, 0.1], [math.log(0.95), math.log(0.951)])   # slope 0.01
    assert "model slope 1" in how and f == pytest.approx(1 / 0.951)


def test_noise_scale_is_the_inverse_square_law():
    n = dec.noise(0.03, 1.0, 0.01)
    assert n.limits and n.relative == pytest.approx(0.03) and n.scale == pytest.approx(9.0)
    assert dec.noise(0.004, 1.0, 0.01) == dec.Noise(0.004, False, 1.0)


@pytest.mark.parametrize("error, sigma, k, expect", [
    (0.004, 0.001, 1, "tolerance"),
    (0.015, 0.001, 1, "correct"),
    (0.015, 0.001, 3, "iterations"),
    (0.015, 0.025, 1, "noise"),        # DPD-like: within 2 error bars, the 1 % below the noise
    (0.004, 0.025, 1, "noise"),        # inside 1 % by luck: still not demonstrated
    (0.080, 0.025, 1, "correct"),      # beyond 2 error bars: a real discrepancy, correct it
    (0.004, float("nan"), 1, "correct"),   # no error bar: never accepted on it
])
def test_decide(error, sigma, k, expect):
    assert dec.decide(error, dec.noise(sigma, 1.0, 0.01), 0.01, k, 3) == expect


def test_noise_verdict_names_the_run_length():
    text = dec.noise_verdict(0.012, dec.noise(0.025, 1.0, 0.01), 0.01, starts=16, seeds=2, replicas_option=True,
                             wall_time=300.0)
    assert "NOT demonstrated" in text and "± 2.5 %" in text and "16 independent" in text
    assert "--replicas 13 (now 2)" in text and "6.25 x the run length" in text and "about 1875 s" in text
    text = dec.noise_verdict(0.012, dec.noise(0.02, 1.0, 0.01), 0.01, starts=1, seeds=1, replicas_option=False,
                             wall_time=10.0)
    assert "--duration 4 x" in text


# ------------------------------------------------------------ DPD's knob
def test_dpd_time_map_is_its_knob():
    fw = registry.get("dpd")
    enc = ms.generic("water", framework="dpd")
    (knob,) = fw.viscosity_knobs(enc)
    assert knob.name == "nu_map" and knob.exponent == -1.0 and knob.low < enc.params["nu_map"] < knob.high
    measured = 1.03 * enc.nu_target                       # a run 3 % above the target
    fixed, note = fw.corrected(enc, enc.nu_target / measured)
    assert fixed.nu_target == pytest.approx(measured, rel=1e-12)      # the map is built on the measured value
    assert fixed.mapping["time_unit_s"] / enc.mapping["time_unit_s"] == pytest.approx(1.03, rel=1e-12)
    assert {k: fixed.params[k] for k in ("a", "gamma", "density")} == {k: enc.params[k] for k in ("a", "gamma", "density")}
    # the measured reduced nu, mapped through the corrected time unit, is the real water viscosity
    nu_si = fw.nu_si(fixed, measured)
    assert nu_si == pytest.approx(ms.generic("water", framework="dpd").fluid.kinematic_viscosity, rel=1e-12)
    # the params file route keeps the map
    again = fw.from_params({k: v for k, v in fixed.params.items() if k in fw.PARAMS}, fluid=fixed.fluid)
    assert again.mapping["time_unit_s"] == fixed.mapping["time_unit_s"]
    with pytest.raises(ParameterError, match="nu_map at its bound"):
        fw.corrected(enc, 1 / 3.0)


@pytest.mark.slow
@pytest.mark.parametrize("nu", [1.3e-6, 4.7e-6, 1.7e-5, 3.9e-5, 8.6e-5])
def test_sph_quick_five_targets_reach_one_percent_and_rerun(nu, tmp_path):
    """Issue 16 acceptance: the quick cell (20 across the gap), targets that are not calibration points."""
    proc = _cli("validate", "sph", "--density", "1000", "--viscosity", repr(nu), "--json", "--out", str(tmp_path / "v"))
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["accepted"] and res["iterations"] <= 3 and abs(res["error"]) <= 0.01
    again = _cli("viscometer", "sph", "--params", res["params_file"], "--density", "1000", "--viscosity", repr(nu),
                 "--json", "--quiet", "--out", str(tmp_path / "r"))
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["nu_fit"] == res["history"][-1]["nu_measured"]


def test_validate_takes_the_frameworks_cell_options_the_verdict_names():
    """The noise verdict names --replicas R: validate parses it through the framework (one validation layer)."""
    import re

    from multiscale.cli import build_parser

    text = dec.noise_verdict(0.02, dec.noise(0.03, 1.0, 0.01), 0.01, starts=4, seeds=1, replicas_option=True,
                             wall_time=30.0)
    flag, value = re.search(r"(--replicas) (\d+)", text).groups()
    args = build_parser().parse_args(["validate", "dpd", "--fluid", "water", flag, value])
    assert registry.get("dpd").consume_user_options(args) == {"replicas": int(value)}
    for argv, needle in ((["dpd", "--fluid", "water", "--replicas", "0"], "--replicas must be >= 1"),
                         (["sph", "--fluid", "water", "--replicas", "3"], "--replicas is an option of dpd")):
        proc = _cli("validate", *argv)
        assert proc.returncode == 2 and needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.slow
def test_dpd_water_accepted_within_its_error_bar(tmp_path):
    proc = _cli("validate", "dpd", "--fluid", "water", "--json", "--out", str(tmp_path), timeout=3600)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    it = res["history"][-1]
    assert res["accepted"] is True and res["limit"] == "noise"
    assert it["statistical"] > 0.01 and abs(res["error"]) <= 2 * it["statistical"]
    assert "NOT demonstrated" in res["verdict"] and "--replicas" in res["verdict"]
    assert res["units"]["nu"] == "m^2/s"
    assert np.isclose(res["nu_target"], 8.93e-7)


def test_an_earlier_validation_is_kept_without_force(sph_run):
    res, out = sph_run
    before = (out / "validation.json").read_bytes()
    proc = _cli("validate", "sph", "--density", "1000", "--viscosity", repr(TARGET), "--resolution", RESOLUTION,
                "--out", str(out))
    assert proc.returncode == 2 and "--force" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert (out / "validation.json").read_bytes() == before


def test_force_clears_an_earlier_chain_but_nothing_else(tmp_path):
    from multiscale.validation.loop import _check_out

    (tmp_path / "iteration_3").mkdir()
    (tmp_path / "iteration_3" / "viscometer.h5").write_bytes(b"old")
    (tmp_path / "accepted_params.toml").write_text("q1 = 1.0\n")
    (tmp_path / "iteration_9").mkdir()
    (tmp_path / "iteration_9" / "notes.txt").write_text("the user's")   # not ours: kept
    with pytest.raises(ms.errors.InputError, match="--force"):
        _check_out(tmp_path, force=False)
    assert (tmp_path / "accepted_params.toml").exists()
    _check_out(tmp_path, force=True)
    assert not (tmp_path / "iteration_3").exists() and not (tmp_path / "accepted_params.toml").exists()
    assert (tmp_path / "iteration_9" / "notes.txt").read_text() == "the user's"


def test_a_corrected_3d_fluid_stays_3d():
    """with_params (the base of every correction) keeps the dimension: iteration 2 of a 3D validation is 3D."""
    fw = registry.get("sph")
    enc = ms.generic(ms.Fluid(density=1000, kinematic_viscosity=TARGET), framework="sph", dimension=3)
    fixed, note = fw.corrected(enc, 1.1)
    assert fixed.numerics["dimension"] == 3 and fixed.nu_predicted == pytest.approx(1.1 * enc.nu_predicted, rel=1e-12)
    assert fw.model(3)["C"] != fw.model(2)["C"]          # the 3D model, not the 2D one, predicted it
