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


def test_ideal_fluid_accepted_negative_repulsion_refused():
    from multiscale.errors import ParameterError

    enc = ms.generic(params={"a": 0, "gamma": 4.5, "density": 3.0}, framework="dpd")  # the ideal DPD fluid
    assert enc.params["a"] == 0.0 and enc.mapping["pressure_eos"] == pytest.approx(3.0)
    assert Viscometer(enc).setup.plan.limiting != "conservative"   # no repulsion: another criterion limits dt
    with pytest.raises(ParameterError, match="a must be >= 0"):
        ms.generic(params={"a": -1.0, "gamma": 4.5, "density": 3.0}, framework="dpd")


def test_lees_edwards_cell_contract_and_export(tmp_path):
    visc = Viscometer(gw(), gap=6.0, replicas=1, reversals=2, duration=0.2)
    res = visc.run(out=tmp_path)
    d = res.as_dict()
    assert CONTRACT_KEYS <= set(d)
    assert d["output"] and (tmp_path / "viscometer.h5").exists()
    # one short replica is noisy, but the measured viscosity is a DPD viscosity, not noise
    assert 0.15 < res.nu_fit < 0.5
    assert res.profile_rms < 0.1
    # velocity Verlet heats a little (DPD_VV_HEATING at dt 0.02); the cell's own check, not a bound of the test's:
    # seeds 1-3 of this short 6-gap run read T = 1.020-1.034 (sampling noise of one replica ~2 %)
    noise = res.extra["temperature_noise"]
    assert 0.99 < res.extra["temperature"] < 1 + visc.setup.temperature_tolerance + 3 * noise
    # second route: the steady shear stress -P_xy / shear rate, with its own error bar (spread of the half periods)
    assert abs(res.extra["nu_stress"] - res.nu_fit) / res.nu_fit < 0.25
    assert 0 < res.extra["nu_stress_stderr"] < 0.2 * res.extra["nu_stress"]
    deck = visc.export(tmp_path / "export")
    text = deck.read_text()
    assert f"fix shear all deform 1 xy vel {visc.setup.wall_speed:.10g} remap v" in text and "comm_modify vel yes" in text
    assert "hybrid" not in text and "dump" not in text
    proc = subprocess.run(engine.lmp_command() + ["-in", "in.lammps", "-log", "log.lammps", "-screen", "none"],
                          cwd=deck.parent, env=engine.subprocess_env(), capture_output=True, timeout=300)
    assert proc.returncode == 0 and (deck.parent / "profile.dat").stat().st_size > 0


def test_half_period_bias_of_the_reversal_trick_is_small():
    """Exact square-wave response (superposed start-ups) processed like the viscometer: (u + S)/2 per reversal.

    Half periods shorter than steady leave a residual mode at each reversal; at the preset's t* it must bias
    nu_fit by less than 0.3 % (0.2 % at t* = 0.15, 0.6 % at 0.12, 3 % at 0.08).
    """
    import numpy as np

    from multiscale import couette
    from multiscale.frameworks.dpd_viscometer import preset

    pr = preset("quick")
    fo_h, n_half, n_frames = pr["planned_fourier"], pr["half_periods"], pr["frames"]
    nu, L = 0.5, 8.0
    y = (np.arange(pr["bins"]) + 0.5) / pr["bins"]
    th = fo_h * L * L / nu
    t = (np.arange(n_half * n_frames) + 0.5) * th / n_frames
    u = np.zeros((len(t), len(y)))
    for k in range(n_half):  # +U from 0, then -2U, +2U, ... at each reversal
        ts = np.clip((t - k * th) * nu / L ** 2, 0.0, None)
        u += (1.0 if k == 0 else 2.0 * (-1) ** k) * np.where((t >= k * th)[:, None],
                                                             couette.velocity_lees_edwards(ts[:, None], y[None, :]), 0.0)
    steady = couette.velocity_lees_edwards(np.full(len(y), 1e3), y)
    segs = [(1 if k % 2 == 0 else -1) * u[k * n_frames:(k + 1) * n_frames] for k in range(n_half)]
    segs = [segs[0]] + [0.5 * (s + steady[None, :]) for s in segs[1:]]
    fit = couette.fit_profiles(t[:n_frames], y * L, np.mean(segs, axis=0), L, 1.0, lag=True, nu0=nu,
                               solution=couette.velocity_lees_edwards)
    assert abs(fit.nu / nu - 1) < 3e-3, fit.nu


def test_green_kubo_replicas_are_blocks_of_one_integral():
    """EquilibriumRun hands all replicas to analysis.GreenKubo: OU series with a known integral sigma^2 tau."""
    import types

    import numpy as np

    rng = np.random.default_rng(3)
    tau, sigma, dt = 0.5, 2.0, 0.05
    a = math.exp(-dt / tau)
    series = []
    for n in (40_000, 41_000, 40_500):      # unequal lengths: trimmed to a common one
        x = np.empty((n, 3))
        x[0] = rng.normal(0, sigma, 3)
        noise = rng.normal(0, sigma * math.sqrt(1 - a * a), (n, 3))
        for i in range(1, n):
            x[i] = a * x[i - 1] + noise[i]
        series.append(x + 5.0 * len(series))  # a different mean per replica: each is removed before the ACF
    run = object.__new__(EquilibriumRun)
    run.setup = types.SimpleNamespace(blocks_per_replica=4, max_lag=6 * tau, sample_dt=dt, volume=1.0, kT=1.0,
                                      mass_density=1.0)
    r = run._green_kubo(series).results
    assert r["n_blocks"] == 12
    assert abs(r["value"] - sigma ** 2 * tau) < 4 * r["stderr"] + 0.02 * sigma ** 2 * tau, r["value"]
    assert r["stderr"] < 0.1 * sigma ** 2 * tau


def test_green_kubo_short_run_is_a_dpd_viscosity():
    res = EquilibriumRun(gw(), duration=100, replicas=2, box=6).run()
    assert 0.1 < res.nu < 0.6
    assert 0.2 < res.D < 0.45          # measured D of the GW fluid is ~0.3 (kinetic theory 0.53 overestimates)
    assert abs(res.temperature - 1.0) < 0.02


@pytest.mark.long   # ~10 min on 2 cores (figures in docs/dpd.md): beyond CI's budget
def test_water_viscometer_and_green_kubo_agree():
    # issue 10: the two routes were 12 % apart (GK 0.552 +- 0.026, L = 6 box, private plateau rule); with
    # analysis.GreenKubo's plateau and the L = 8 box they agree within their combined error bars (docs/dpd.md)
    enc = ms.generic("water", framework="dpd")
    v = Viscometer(enc, seed=11).run()
    g = EquilibriumRun(enc, seed=11).run()
    assert g.nu_stderr / g.nu < 0.05 and v.extra["nu_stress_stderr"] / v.extra["nu_stress"] < 0.05
    for nu, err in ((v.extra["nu_stress"], v.extra["nu_stress_stderr"]), (v.nu_fit, v.nu_fit_stderr)):
        assert abs(nu - g.nu) < 3 * math.hypot(err, g.nu_stderr), (nu, err, g.nu, g.nu_stderr)


@pytest.mark.slow
def test_viscosity_rises_with_gamma():
    # kinetic theory (Groot-Warren) predicts nu(gamma = 18) below nu(4.5): its kinetic part ~ 1/gamma is
    # overestimated, so it falls through a minimum near gamma ~ 7; the measured viscosity rises, dominated by
    # the dissipative part ~ gamma: 0.373 / 0.275 = 1.35 (docs/dpd.md), 8 of one replica's ~3 % stress-route
    # errors (combined); the middle point (gamma 9, 1.13) is in the docs' table, not worth 3 minutes of CI here
    from multiscale.frameworks.dpd_theory import kinetic_nu

    nus = [Viscometer(gw(gamma=g), replicas=1).run().extra["nu_stress"] for g in (4.5, 18.0)]
    theory = [kinetic_nu(g, 3.0) for g in (4.5, 18.0)]
    assert theory[1] < theory[0], theory
    assert nus[1] > nus[0], (nus, theory)            # rises, where the theory falls by 12 %


@pytest.mark.slow
def test_halving_dt_changes_little_and_temperature_is_kT():
    # at the jump speed of the old quick preset (1.6): the faster quick preset (2.0) heats by shear, +1.3 % at
    # dt 0.01 measured (viscous heating ~ shear rate^2), which is not what this test is about
    # temperature: velocity Verlet heats more at the larger step; at dt 0.01 what is left is the shear's own
    # heating (continuous Lees-Edwards at this shear rate: T = 1.008-1.013, workflows/dpd_lees_edwards.py)
    from multiscale.frameworks.dpd_viscometer import DPD_VV_HEATING

    a = Viscometer(gw(dt=0.02), replicas=2, wall_speed=1.6).run()
    b = Viscometer(gw(dt=0.01), replicas=2, wall_speed=1.6).run()
    assert abs(a.nu_fit - b.nu_fit) / b.nu_fit < 0.03 + 2 * math.hypot(a.nu_fit_stderr, b.nu_fit_stderr) / b.nu_fit
    assert 1.0 < b.extra["temperature"] < a.extra["temperature"] < 1 + DPD_VV_HEATING, (a.extra, b.extra)


@pytest.mark.slow
def test_water_round_trip_to_si():
    enc = ms.generic("water", framework="dpd")
    assert "viscometer-measured" in enc.relation  # tau comes from a measured nu (data/dpd_viscosity.json)
    res = Viscometer(enc, seed=7, replicas=3).run()  # other seeds than the calibration's (1 + 1000 k)
    # the map is built on the viscometer's own primary estimator (the steady stress route), so an independent
    # run reads the real viscosity within its error bar and the calibration's (3 sigma; ~5 % for 3 replicas)
    cal = res.extra["nu_uncertainty_parts"]["time-map calibration (data/dpd_viscosity.json)"]
    assert res.primary == "nu_stress"
    assert abs(res.nu_si / 8.93e-7 - 1) < 3 * math.hypot(res.nu_err / res.nu, cal), (res.nu_si, res.nu_err, cal)
    # the cross-check's note keeps its sense (it once read "is converged: ... rerun with more replicas")
    assert all("not converged" in n for n in res.notes if n.startswith("the start-up fit")), res.notes


@pytest.mark.slow
def test_temperature_note_flags_the_heating_the_cell_does_not_accept():
    """DPD velocity Verlet heats: the ideal fluid at the thermostat limit dt 0.04 by ~4 % (noted), the
    standard fluid at dt 0.02 by ~1.7 % (accepted, DPD_VV_HEATING); both measured, not assumed."""
    from multiscale.frameworks.dpd_viscometer import DPD_VV_HEATING

    # three replicas: the note waits for 3 sampling sigmas, which one short run of the ideal fluid does not reach
    ideal = ms.Viscometer(ms.generic(params={"a": 0.0, "gamma": 4.5, "density": 3.0}, framework="dpd"), replicas=3).run()
    standard = ms.Viscometer(ms.generic(params={"a": 25.0, "gamma": 4.5, "density": 3.0}, framework="dpd")).run()
    assert ideal.dt == pytest.approx(0.04) and ideal.extra["temperature"] > 1 + DPD_VV_HEATING
    assert any("off kT" in n for n in ideal.notes)
    assert 1.0 < standard.extra["temperature"] < 1 + DPD_VV_HEATING
    assert not any("off kT" in n for n in standard.notes)


# Bindgen, Koos, Weik, Weeber, de Buyl, Phys. Fluids 33, 083615 (2021), the Groot-Warren standard fluid (rho 3,
# a 25, gamma 4.5; nu = eta / rho; their dt 0.005): Green-Kubo 0.2744 +- 0.0023, steady Lees-Edwards 0.2918 +- 0.0018.
# Their two methods differ by 6.3 %, so "within 5 % of both" is a band [0.2772, 0.2881] of width 3.9 %.
PUBLISHED_STANDARD = {"green-kubo": 0.2744, "lees-edwards": 0.2918}


@pytest.mark.slow
def test_standard_fluid_against_published_measurements():
    """Issue 12 item 5, at CI's cost: 4 replicas at the planner's dt (seeds 13 + 1000 k, none of the calibration's)
    within 5 % of each published value, widened by 3 of the run's own standard errors (~4.5 %): a bias beyond
    that fails. One replica cannot decide it (+-3 %; session 5's single run passed, the same seed after the
    re-calibration read -10 % from LE). The 5 % itself is the --long test below (docs/dpd.md)."""
    res = Viscometer(gw(), seed=13, replicas=4).run()
    assert res.primary == "nu_stress" and res.dt == pytest.approx(0.02)
    for name, pub in PUBLISHED_STANDARD.items():
        assert abs(res.nu / pub - 1) < 0.05 + 3 * res.nu_err / pub, (name, res.nu, res.nu_err)


@pytest.mark.long   # ~18 min on one core: beyond CI's budget (figures in docs/dpd.md)
def test_standard_fluid_within_five_percent_of_both_published_values():
    """Issue 12 item 5 as stated: 36 replicas at the planner's dt (seeds 17 + 1000 k), standard error ~0.0015, mean
    within 5 % of both published values. Expected 0.2846 (the shipped calibration, 36 other replicas), 1.2 %
    inside the band's upper edge = 2.3 standard errors: this fails by chance about 1 % of the time."""
    res = Viscometer(gw(), seed=17, replicas=36).run()
    for name, pub in PUBLISHED_STANDARD.items():
        assert abs(res.nu / pub - 1) < 0.05, (name, res.nu, res.nu_err)


@pytest.mark.slow
def test_lees_edwards_ideal_fluid_matches_published():
    """Steady Lees-Edwards shear of LAMMPS' ideal DPD fluid (workflows/dpd_lees_edwards.py) against the
    same method in ESPResSo: Bindgen et al. (2021), rho 3, a 0, gamma 4.5: nu = 0.4508 +- 0.0021."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "workflows" / "dpd_lees_edwards.py"
    spec = importlib.util.spec_from_file_location("dpd_lees_edwards", path)
    le = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(le)
    r = le.measure(a=0.0, rate=0.2, dt=0.01, time=500.0, seed=2)
    assert abs(r["temperature"] - 1.0) < 0.02, r
    assert abs(r["nu"] - 0.4508) < 3 * math.hypot(r["nu_stderr"], 0.0021), r
    assert r["nu_stderr"] < 0.03 * r["nu"], r


@pytest.mark.slow
def test_lees_edwards_2d_reads_the_layered_sets_steady_viscosity():
    """The 2D path of workflows/dpd_lees_edwards.py (new for the twelfth pass, docs/coupling.md) on the layered
    DPD set (a 5, gamma 60, 4 beads per rc^2) against the fourth pass's own 2D Lees-Edwards deck, stored in
    data/dpd_viscosity_2d.json: 1.092 +- 0.009 (10 runs of 1000 tau); this workflow read 1.080, 1.067, 1.097
    (seeds 1-3, 400 tau)."""
    import importlib.util
    from pathlib import Path

    from multiscale.frameworks.dpd_region import calibration_2d

    path = Path(__file__).resolve().parents[1] / "workflows" / "dpd_lees_edwards.py"
    spec = importlib.util.spec_from_file_location("dpd_lees_edwards", path)
    le = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(le)
    ref, ref_err = calibration_2d(5.0, 60.0)["cross_checks"]["lees_edwards_minus_pxy_fourth_pass"]
    r = le.measure(a=5.0, gamma=60.0, density=4.0, rate=0.2, dt=0.004, box=12.0, time=400.0, seed=1, dimension=2)
    assert r["dimension"] == 2 and abs(r["temperature"] - 1.0) < 0.01, r
    assert abs(r["nu"] - ref) < 3 * math.hypot(r["nu_stderr"], ref_err), r


@pytest.mark.slow
def test_calibration_workflow_records_the_viscometers_own_estimator(tmp_path):
    """workflows/calibrate_dpd.py maps time through what the viscometer answers with (the stress route), keeps
    the fit as a check, writes only --out (the shipped table untouched) and refuses a directory as --out."""
    from pathlib import Path

    from multiscale._paths import data_dir

    script = Path(__file__).resolve().parents[1] / "workflows" / "calibrate_dpd.py"
    shipped = (data_dir() / "dpd_viscosity.json").read_bytes()
    out = tmp_path / "cal.json"
    proc = subprocess.run([sys.executable, str(script), "--a", "25", "--replicas", "1", "--seeds", "3,4",
                           "--out", str(out)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (data_dir() / "dpd_viscosity.json").read_bytes() == shipped
    points = json.loads(out.read_text())["points"]
    pt = [p for p in points if p["a"] == 25.0 and p["label"] == "user"][0]
    assert pt["estimator"] == "nu_stress" and pt["nu"] == pt["nu_stress"] and pt["nu_err"] == pt["nu_stress_err"]
    # two batches pooled: their mean, an error no smaller than their combined error bar
    b = pt["batches"]
    assert [x["seed"] for x in b] == [3, 4] and pt["nu"] == pytest.approx((b[0]["nu"] + b[1]["nu"]) / 2)
    assert pt["nu_err"] >= 0.5 * math.hypot(b[0]["nu_err"], b[1]["nu_err"]) * (1 - 1e-12)
    cal = [p for p in json.loads(shipped)["points"] if p["a"] == 25.0][0]
    assert pt["published"] == cal["published"]     # the set's independent checks survive the re-measurement
    # two independent replicas of the standard fluid against the shipped calibration (seeds 1, 5, 9 + 1000 k)
    assert abs(pt["nu"] - cal["nu"]) < 3 * math.hypot(pt["nu_err"], cal["nu_err"]), (pt, cal["nu"])
    assert any(abs(p["a"] - theory.groot_rabone(3.0)["a"]) < 1e-9 for p in points)   # the table stays complete
    bad = subprocess.run([sys.executable, str(script), "--a", "25", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
