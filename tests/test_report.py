"""multiscale report: Richardson extrapolation, cheapest-resolution logic, real viscometer ladder, KBI table."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from multiscale import report
from multiscale._paths import data_dir

ROOT = Path(__file__).resolve().parents[1]
HAVE_MIXTURE = (data_dir() / "martini_mixture.gro").exists() and (data_dir() / "martini_mixture.xtc").exists()


def _cli(*args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


# ------------------------------------------------------------------ pure logic
def test_richardson_recovers_a_power_law_limit():
    n = np.array([8, 16, 24, 32, 48])
    v = 3.0e-5 * (1 + 2.0 * n ** -1.5)
    r = report.richardson(n, v)
    assert r["method"] == "richardson"
    assert r["value"] == pytest.approx(3.0e-5, rel=1e-9)
    assert r["order"] == pytest.approx(1.5, rel=1e-6)


def test_richardson_falls_back_on_the_finest_value_when_not_monotone():
    r = report.richardson([8, 16, 32], [1.0, 1.2, 1.1])
    assert r == {"value": 1.1, "order": r["order"], "method": "finest"}
    assert report.richardson([8, 16], [1.0, 1.1])["method"] == "finest"


def test_cheapest_needs_every_finer_rung_within_tolerance():
    rows = [{"resolution": 8, "err": 0.015, "wall_time": 1.0, "particle_steps": 1},
            {"resolution": 16, "err": 0.03, "wall_time": 4.0, "particle_steps": 4},
            {"resolution": 32, "err": 0.008, "wall_time": 16.0, "particle_steps": 16},
            {"resolution": 64, "err": 0.001, "wall_time": 64.0, "particle_steps": 64}]
    best = report.cheapest(rows, "err")
    assert best["5%"]["resolution"] == 8
    assert best["2%"]["resolution"] == 32     # 8 is within 2 % but 16 is not: not a reliable choice
    assert best["1%"]["resolution"] == 32
    assert report.cheapest(rows, "err", thresholds=(0.0001,))["0%"] is None


def test_markdown_table_formats_missing_values():
    md = report.markdown_table([{"a": 1.23456, "b": float("nan")}], [("a", "A", ".2f"), ("b", "B", ".1%")])
    assert md.splitlines()[2] == "| 1.23 | — |"


# ------------------------------------------------------------------ real runs
# ------------------------------------------------------- convergence of a ladder
LADDER = np.array([8, 12, 16, 24, 32, 48])


@pytest.mark.parametrize("order", [1.0, 2.0])
def test_convergence_recovers_a_known_order_through_noise(order):
    rng = np.random.default_rng(7)
    sigma = 2e-4
    v = 5.0e-5 * (1 + 0.4 * LADDER ** -order + rng.normal(0, sigma, LADDER.size))
    c = report.discretisation(LADDER, v, np.full(LADDER.size, 5.0e-5 * sigma), target=5.0e-5)
    assert c["resolved"]
    assert abs(c["order"] - order) < 3 * c["order_err"] + 0.05
    assert abs(c["value"] / 5.0e-5 - 1) < 3 * c["value_err"] / 5.0e-5 + 1e-4
    assert c["bound"] == pytest.approx(0.4 * 8.0 ** -order, rel=0.3)   # the term at the coarsest rung
    assert c["statement"].startswith("converges with order") and c["converging"]


def test_convergence_of_a_flat_ladder_states_why_there_is_no_order():
    """The documented oil ladder (docs/viscometer.md): flat at about -1 %, scattered beyond its stated errors."""
    v = np.array([5.140e-5, 5.132e-5, 5.151e-5, 5.170e-5, 5.160e-5, 5.149e-5])
    c = report.discretisation(LADDER, v, np.full(6, 1.5e-8), target=5.2e-5, unit="m^2/s")
    assert not c["resolved"] and np.isnan(c["order"])
    assert c["scatter"] > 3 * c["stderr"]          # the rungs scatter far more than their fit errors say
    fit1 = c["fits"][0]
    assert abs(fit1["A"]) < 2 * fit1["A_err"]      # the error bars were widened to the scatter (chi2 scale)
    assert c["bound"] > abs(fit1["A"]) * 8.0 ** -1 / fit1["value"]
    assert "no discretisation error resolved" in c["statement"] and "from the target" in c["statement"]


def test_convergence_names_a_drift_that_does_not_converge():
    """The full-length oil ladder of docs/viscometer.md: ν̂ fit grows with N and faster at the fine end."""
    n = np.array([8, 12, 16, 24, 32, 48])
    v = np.array([5.140e-5, 5.132e-5, 5.143e-5, 5.166e-5, 5.181e-5, 5.241e-5])
    err = np.array([5.4e-7, 2.5e-7, 1.4e-7, 6.7e-8, 4.3e-8, 3.1e-8])
    c = report.discretisation(n, v, err, target=5.2e-5)
    assert c["resolved"] and not c["converging"] and np.isnan(c["order"])
    assert c["bound"] == pytest.approx(5.241 / 5.140 - 1, rel=1e-9)
    assert "a drift, not a convergence" in c["statement"]


def test_convergence_false_alarm_rate_is_the_two_sigma_rate():
    """On ladders with no h term, pure noise, 'resolved' comes out about as often as a 2-sigma test should."""
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(400):
        v = 1.0 + rng.normal(0, 1e-3, LADDER.size)
        hits += report.discretisation(LADDER, v, np.full(LADDER.size, 1e-3), orders=(1.0,))["resolved"]
    assert 0.01 < hits / 400 < 0.15   # ~5 % for a Gaussian; wider for a t-distributed estimate on 4 dof


def test_convergence_needs_three_rungs():
    c = report.discretisation([8, 16], [1.0, 1.1], [0.01, 0.01])
    assert not c["resolved"] and "at least 3" in c["statement"]


def test_viscometer_report_on_a_small_ladder(tmp_path):
    res = report.viscometer_report(tmp_path, fluid="oil", resolutions=(8, 10), workers=1, log=None)
    rows = res["rows"]
    assert [r["resolution"] for r in rows] == [8, 10]
    assert all(r["status"] == "done" for r in rows), [r["reason"] for r in rows]
    for r in rows:
        assert r["wall_time"] > 0 and r["particle_steps"] == r["n_particles"] * r["n_steps"] > 0
        assert abs(r["err_fit_target"]) < 0.10     # the encoding holds the oil's viscosity
    assert rows[1]["n_particles"] > rows[0]["n_particles"]
    # the SPH ladder holds the default cell's c0 (Mach number, Tait stiffness); q1 follows N (nu = C q1 c0 h)
    assert rows[0]["c0"] == rows[1]["c0"] == pytest.approx(res["held"]["c0"])
    assert rows[1]["q1"] / rows[0]["q1"] == pytest.approx(10 / 8, rel=1e-9)
    assert res["reference"]["nu_fit"]["method"] == "finest"
    assert rows[1]["err_fit"] == 0.0
    with open(res["paths"]["csv"]) as fh:
        table = list(csv.DictReader(fh))
    assert [int(t["resolution"]) for t in table] == [8, 10]
    md = Path(res["paths"]["markdown"]).read_text()
    assert "| N across gap |" in md and "Cheapest resolution" in md
    assert "at least 3" in res["convergence"]["statement"] and res["convergence"]["statement"] in md
    assert "nan" not in md.split("| N across gap |")[0] and "no order: 2 rungs" in md   # it read "order p = nan"
    # three routes side by side: the fit (with its start delay), the half-time (none), the steady wall stress
    for k in ("half", "stress"):
        assert res[f"convergence_{k}"]["statement"] in md and res["monotone"][k]["statement"] in md
    for r in rows:
        assert 0 < r["nu_half_stderr"] < 0.05 * r["nu_half"] and np.isfinite(r["lag_time"])
        assert r["err_half_target"] == pytest.approx(r["nu_half"] / res["target"] - 1)
        assert abs(r["err_stress_target"]) < 0.10
    assert Path(res["paths"]["plot"]).stat().st_size > 10_000
    # a second report reuses the finished rungs (resumable through the sweep's point files)
    again = report.viscometer_report(tmp_path, fluid="oil", resolutions=(8, 10), workers=1, log=None)
    assert [r["wall_time"] for r in again["rows"]] == [r["wall_time"] for r in rows]


def test_viscometer_report_in_3d_runs_the_3d_cell(tmp_path):
    """--dimension 3: every rung is the 3D cell at the 3D default cell's c0 (its own calibrated model)."""
    import multiscale as ms
    from multiscale.fluid import load_fluid

    res = report.viscometer_report(tmp_path, fluid="oil", resolutions=(8, 10), workers=1, log=None, dimension=3)
    assert res["dimension"] == 3 and all(r["status"] == "done" for r in res["rows"]), res["rows"]
    oil = load_fluid("oil")
    c0_3d = ms.generic(oil, framework="sph", dimension=3).params["c0"]
    c0_2d = ms.generic(oil, framework="sph").params["c0"]
    assert res["held"]["c0"] == pytest.approx(c0_3d) and abs(c0_3d / c0_2d - 1) > 0.05   # another model
    for r in res["rows"]:
        enc = ms.generic(oil, framework="sph", dimension=3, resolution=r["resolution"], c0=c0_3d)
        setup = ms.Viscometer(enc).setup
        assert r["n_particles"] == setup.n_particles and r["q1"] == pytest.approx(enc.params["q1"])
        assert abs(r["err_fit_target"]) < 0.05
    assert "3D" in Path(res["paths"]["markdown"]).read_text().splitlines()[0]
    bad = _cli("report", "viscometer", "--dimension", "4", "--out", str(tmp_path / "no"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "no").exists()


@pytest.mark.slow
def test_3d_ladder_error_against_the_target_falls_monotonically(tmp_path):
    """Issue 12 item 3 in 3D, on the coarse half of the ladder (N = 5-12, ~20 s): the error against the
    target shrinks rung by rung and stays on one side.  The linear 3D model failed exactly here (-2.54,
    -1.38, -0.29, +0.55 %: its limit sat +0.76 % above the target); the local model reads -3.40, -2.24,
    -1.16, -0.32 % (docs/viscometer.md).  The steps between rungs (~1 %) are 3x the rungs' fit errors.
    The order needs the fine rungs (N = 16, 24: 3.4 min more); it is measured in the docs' full ladder."""
    res = report.viscometer_report(tmp_path, fluid="oil", resolutions=(5, 6, 8, 12), workers=1, log=None,
                                   dimension=3)
    rows = sorted(res["rows"], key=lambda r: r["resolution"])
    assert all(r["status"] == "done" for r in rows), rows
    err = [r["err_fit_target"] for r in rows]
    assert all(e < 0 for e in err), err                                  # approached from one side
    assert all(abs(b) < abs(a) for a, b in zip(err, err[1:])), err        # monotone
    assert abs(err[-1]) < 0.01, err                                       # the 1 % rung exists by N = 12


@pytest.mark.slow
def test_2d_ladder_half_time_error_falls_monotonically_and_the_wall_does_not_ring(tmp_path):
    """Issue 12 item 3 in 2D on the coarse half of the default ladder (N = 8-24, ~20 s).  With E = 1e9 Pa
    walls the first fluid row rang (~0.2 ms) and the profile fit's start delay took 15-28 us, non-monotone
    in N; at the 2D default 1e10 Pa it stays below 10 us.  The half-time estimator (the seed report's) reads
    -1.15, -0.75, -0.54, -0.31 % against the target on the full run of this ladder (docs/viscometer.md):
    the steps (0.2-0.4 points) are 5-10x the rungs' stated errors."""
    res = report.viscometer_report(tmp_path, fluid="oil", resolutions=(8, 12, 16, 24), workers=1, log=None)
    rows = sorted(res["rows"], key=lambda r: r["resolution"])
    assert all(r["status"] == "done" for r in rows), rows
    assert all(abs(r["lag_time"]) < 1e-5 for r in rows), [r["lag_time"] for r in rows]
    err = [r["err_half_target"] for r in rows]
    assert all(e < 0 for e in err), err                                   # approached from below
    assert res["monotone"]["half"]["monotone"], res["monotone"]["half"]["statement"]
    assert abs(err[1]) < 0.01 and abs(err[-1]) < 0.005, err              # the 1 % rung by N = 12
    conv = res["convergence_half"]
    assert conv["converging"] and 0.3 < conv["order"] < 3, conv["statement"]


@pytest.mark.skipif(not HAVE_MIXTURE, reason="data/martini_mixture.gro/.xtc not shipped yet")
def test_kbi_report_on_the_shipped_mixture(tmp_path):
    res = report.kbi_report(tmp_path, frames=(2, 4), log=None, nbins=60)
    rows = res["rows"]
    assert [r["frames"] for r in rows] == [2, 2, 2, 4, 4, 4]
    assert [r["pair"] for r in rows[:3]] == ["W-W", "W-P1", "P1-P1"]
    for r in rows[3:]:
        assert r["deviation"] == 0.0          # the largest frame count is the reference
    for r in rows:
        assert np.isfinite(r["G_inf"]) and r["time"] > 0
        assert -5.0 < r["G_inf"] < 5.0        # nm^3: a liquid's KBIs are a few bead volumes
    md = Path(res["paths"]["markdown"]).read_text()
    assert "G∞" in md and "W-P1" in md
    assert Path(res["paths"]["plot"]).stat().st_size > 10_000


@pytest.mark.skipif(not HAVE_MIXTURE, reason="data/martini_mixture.gro/.xtc not shipped yet")
def test_cli_report_kbi_and_bad_input(tmp_path):
    proc = _cli("report", "kbi", "--frames", "2,3", "--bins", "40", "--out", str(tmp_path), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "| frames |" in proc.stdout
    assert (tmp_path / "kbi_report.csv").exists() and (tmp_path / "kbi_report.png").exists()
    bad = _cli("report", "viscometer", "--resolutions", "8,x", "--out", str(tmp_path / "no"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "no").exists()


# ------------------------------------------- monotonicity of the error against the target
@pytest.mark.parametrize("n, err, mono, rises", [
    ([8, 16, 32, 64], [-0.03, -0.012, -0.006, -0.002], True, []),
    ([64, 8, 32, 16], [-0.002, -0.03, -0.006, -0.012], True, []),           # any order: sorted by N
    ([8, 16, 32], [-0.03, -0.01, 0.012], False, [(16.0, 32.0, 0.002)]),     # crossed the target and grew
    ([8, 16, 32], [0.02, -0.01, -0.01], False, [(16.0, 32.0, 0.0)]),        # a flat step is not a fall
])
def test_monotone_names_every_rung_where_the_error_grows(n, err, mono, rises):
    m = report.monotone(n, err)
    assert m["monotone"] is mono
    assert [(a, b, pytest.approx(r, abs=1e-12)) for a, b, r in m["rises"]] == rises
    assert ("falls monotonically" in m["statement"]) is mono
    for a, b, _ in rises:
        assert f"N = {a:g} -> {b:g}" in m["statement"]


def test_monotone_needs_two_finite_rungs():
    assert not report.monotone([8], [0.01])["monotone"]
    assert not report.monotone([8, 16], [0.01, float("nan")])["monotone"]
