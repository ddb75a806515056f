"""Numerical stability: the time-step planner, the watchdog and the stability matrix (issue 7).

* The planner evaluates every criterion that applies, names the limiting
  one, predicts the cost before starting and refuses (``BudgetError``) runs
  predicted to exceed ``max_wall_time``; its prediction is checked against a
  measured run, its Hertz overlap against the overlap LAMMPS settles to.
* The watchdog stops a run whose forced time step is 10x (and 1.5x) the
  planner's, with exit code 3, naming the step, the criterion and particles,
  and the partial file opens.
* The stability matrix (``benchmarks/stability_matrix.py``): each case
  completes with bounded results or is refused up front naming a criterion.
  The long cases are marked slow (``pytest --slow``).
"""

from __future__ import annotations

import importlib.util
import math
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import multiscale as ms
from multiscale import timestep
from multiscale.cli import main
from multiscale.errors import BudgetError, InstabilityError, ParameterError
from multiscale.frameworks import sph_viscometer as sv
from multiscale.viscometer import Viscometer

ROOT = Path(__file__).resolve().parents[1]


def _matrix():
    spec = importlib.util.spec_from_file_location("stability_matrix", ROOT / "benchmarks" / "stability_matrix.py")
    mod = importlib.util.module_from_spec(spec)
    import sys

    sys.modules["stability_matrix"] = mod   # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


SM = _matrix()


def _enc(**kw):
    return ms.generic("oil", framework="sph", **{"c0": 0.2, **kw})


# ------------------------------------------------------------------ the planner

def test_planner_evaluates_every_criterion_and_picks_the_smallest():
    visc = Viscometer(_enc())
    p = visc.setup.plan
    names = [c.name for c in p.criteria]
    assert {"cfl", "viscous", "hertz_contact", "artificial_viscosity"} <= set(names)
    smallest = min(p.criteria, key=lambda c: c.dt_max)
    assert p.limiting == smallest.name and p.dt == pytest.approx(smallest.dt_max)
    for c in p.criteria:
        assert c.dt_max > 0 and math.isfinite(c.dt_max) and "=" in c.formula and c.remedy
    # CFL uses c0 and the fastest particle (the wall at U0)
    h, c0, U0 = visc.setup.info["spacing"], 0.2, visc.setup.wall_speed
    assert p.criteria[0].dt_max == pytest.approx(0.25 * h / (c0 + U0))
    # the cost is predicted before anything runs
    assert p.steps > 0 and p.particles == visc.setup.n_particles
    assert p.predicted_wall_time == pytest.approx(p.predict(p.steps))
    text = p.describe()
    for word in ("limited by viscous", "cfl", "hertz_contact", "particle-steps", "predicted"):
        assert word in text


@pytest.mark.parametrize("change,limiting", [
    ({"viscometer": {"contact_stiffness": 1e12}}, "hertz_contact"),
    ({"encode": {"q1": 500.0}}, "viscous"),
    ({"encode": {"c0": 20.0}}, "cfl"),
    ({"encode": {"resolution": 5}}, "hertz_contact"),
])
def test_limiting_criterion_follows_the_stiff_parameter(change, limiting):
    visc = Viscometer(_enc(**change.get("encode", {})), **change.get("viscometer", {}))
    assert visc.setup.plan.limiting == limiting


def test_criteria_scale_as_their_formulas():
    base = {c.name: c.dt_max for c in sv.criteria(5e-5, 918, 0.2, 1e-3, 5.2e-5, 1e9, 0.02)}
    c0x10 = {c.name: c.dt_max for c in sv.criteria(5e-5, 918, 2.0, 1e-3, 5.2e-5, 1e9, 0.02)}
    stiff = {c.name: c.dt_max for c in sv.criteria(5e-5, 918, 0.2, 1e-3, 5.2e-5, 1e12, 0.02)}
    assert c0x10["cfl"] == pytest.approx(base["cfl"] * 0.2010 / 2.001, rel=1e-6)
    assert stiff["hertz_contact"] == pytest.approx(base["hertz_contact"] * 1e-1, rel=1e-6)   # dt ~ E^-1/3
    with_g = sv.criteria(5e-5, 918, 0.2, 1e-3, 5.2e-5, 1e9, 0.02, accel=9.81)
    assert with_g[-1].name == "body_force" and with_g[-1].dt_max == pytest.approx(0.25 * math.sqrt(5e-5 / 9.81))


def test_max_wall_time_refuses_with_the_numbers_and_the_parameter_to_change():
    with pytest.raises(BudgetError) as info:
        Viscometer(_enc(), contact_stiffness=1e12, max_wall_time=1.0)
    msg = str(info.value)
    for word in ("predicted run time", "exceeds --max-wall-time 1 s", "steps of dt", "hertz_contact",
                 "particles", "lower contact_stiffness"):
        assert word in msg, (word, msg)
    # generous enough: accepted, and the plan is unchanged by the limit
    assert Viscometer(_enc(), max_wall_time=1e4).setup.plan.limiting == "viscous"


def test_forced_dt_is_kept_and_flagged():
    p0 = Viscometer(_enc()).setup.plan
    p = Viscometer(_enc(), dt=10 * p0.dt).setup.plan
    assert p.forced and p.dt == pytest.approx(10 * p0.dt)
    assert any("expect instability" in n for n in p.notes) and "forced" in p.describe()


def test_wall_grip_refuses_a_wall_too_fast_for_its_contact_pressure():
    with pytest.raises(ParameterError) as info:
        Viscometer(_enc(wall_speed=1e-2))
    msg = str(info.value)
    assert msg.startswith("wall_grip") and "raise c0 above" in msg and "--wall-speed" in msg
    c0_needed = float(msg.split("raise c0 above ")[1].split()[0])
    Viscometer(_enc(wall_speed=1e-2, c0=1.05 * c0_needed))   # the remedy it names is accepted
    Viscometer(_enc(wall_speed=1e-2), precompression=0.06)     # so is a higher contact pressure
    # the default encodings are far from the limit
    for fluid in ("water", "oil", "saliva"):
        enc = ms.generic(fluid, framework="sph")
        p = enc.params
        P = sv.contact(p["spacing"], p["density"], p["c0"], 1e9, 0.02)["pressure"]
        assert sv.wall_grip(p["density"], enc.nu_predicted, enc.numerics["wall_speed"], enc.numerics["gap"], P) < 0.01


def test_soft_contacts_are_flagged_in_the_plan():
    notes = " ".join(Viscometer(_enc(), contact_stiffness=1e6).setup.plan.notes)
    assert "raise contact_stiffness" in notes
    assert not any("contact_stiffness" in n for n in Viscometer(_enc()).setup.plan.notes)


def test_predicted_cost_is_honest(tmp_path):
    """The plan's CPU-time model against a measured run (wall time depends on the other users)."""
    visc = Viscometer(_enc(), adaptive=False, duration=0.15, workdir=tmp_path)
    p = visc.setup.plan
    cpu0 = time.process_time()
    res = visc.run(plot=False)
    cpu = time.process_time() - cpu0
    assert res.n_steps == p.steps                       # not adaptive: the planned length exactly
    idle = timestep.START_UP + (p.predict(p.steps) - timestep.START_UP) / p.load_factor
    assert 0.3 < cpu / idle < 3.0, (cpu, idle)
    # the run measured this machine's throughput and the next plan uses it (multiscale.throughput)
    from multiscale import throughput

    rate = throughput.measured("sph")
    assert rate == pytest.approx(res.n_steps * res.n_particles / cpu, rel=0.3)
    again = Viscometer(_enc(), adaptive=False, duration=0.15).setup.plan
    assert again.rate_source == "measured on this machine" and again.rate == pytest.approx(rate)


class _Stop(Exception):
    pass


@pytest.mark.parametrize("E", [1e9, 1e12])
def test_planned_hertz_overlap_matches_the_measured_one(E, tmp_path):
    """The hertz_contact criterion's overlap (Tait pressure, masses, geometry) is the one LAMMPS settles to."""
    from multiscale import engine

    visc = Viscometer(_enc(), contact_stiffness=E)
    st = visc.setup
    h = st.info["spacing"]
    ct = sv.contact(h, 918.0, 0.2, E, st.info["precompression"])
    rc = 0.5 * h * math.sqrt(0.5)
    Lx = st.info["nx"] * h
    seen = []

    def probe(lmp, step):
        n = int(lmp.extract_global("nlocal"))
        x = np.array(lmp.numpy.extract_atom("x")[:n])
        t = np.array(lmp.numpy.extract_atom("type")[:n])
        f, w = x[t == 1], x[t != 1]
        dx = f[:, None, 0] - w[None, :, 0]
        dx -= Lx * np.round(dx / Lx)
        ov = 2 * rc - np.hypot(dx, f[:, None, 1] - w[None, :, 1])
        seen.append(ov[ov > 0].mean())
        if step >= 2000:
            raise _Stop

    scene = st.scene_for(1)
    with pytest.raises(_Stop):
        engine.run_deck(scene.render(), tmp_path, chunk=500, on_chunk=probe, files=scene.files)
    assert seen[-1] == pytest.approx(ct["overlap"], rel=0.25), (seen, ct["overlap"])


# ----------------------------------------------------------------- the watchdog

def test_unstable_run_is_stopped_with_exit_3_and_a_partial_file(tmp_path, capsys):
    dt0 = Viscometer(_enc()).setup.plan.dt
    out = tmp_path / "out"
    rc = main(["viscometer", "sph", "--fluid", "oil", "--dt", f"{10 * dt0:.6g}", "--quiet", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 3, cap.err
    assert "Traceback" not in cap.err
    assert "instability" in cap.err and "step" in cap.err and "particles" in cap.err
    assert f"partial data kept in {out / 'viscometer.unstable.h5'}" in cap.err
    assert not (out / "viscometer.h5").exists()
    with h5py.File(out / "viscometer.unstable.h5", "r") as f:
        assert f["result"].attrs["status"] == "unstable"
        assert "profiles/u_star" in f and "plan" in f
        steps = int(f["result"].attrs["n_steps"])
        assert 0 < steps <= 300            # stopped within a few hundred steps of the start of the blow-up
        assert "stopped:" in f["result"].attrs["notes"]


def test_watchdog_catches_a_slow_blow_up_before_lammps_loses_atoms(tmp_path):
    """dt 1.5x the planner's: the watchdog fires (criterion named) well before LAMMPS' lost-atoms error.

    A slow blow-up needs the viscous limit alone exceeded: with E = 1e9 Pa walls the Hertz limit (9.7 us) is
    far above 1.5 x the viscous one (4.5 us); at the 2D default 1e10 Pa (Hertz 4.5 us) the contacts blow up
    within 350 steps as well, too fast for any poll."""
    from multiscale import engine

    dt0 = Viscometer(_enc(), contact_stiffness=1e9).setup.plan.dt
    visc = Viscometer(_enc(), dt=1.5 * dt0, contact_stiffness=1e9, workdir=tmp_path / "w")
    with pytest.raises(InstabilityError) as info:
        visc.run(out=tmp_path / "out", plot=False)
    stopped = info.value
    assert stopped.criterion in ("velocity_blowup", "kinetic_energy", "density_excursion", "wall_penetration")
    assert stopped.particles and f"step {stopped.step}" in str(stopped)
    # the same deck without the watchdog: LAMMPS itself notices only later
    scene = visc.setup.scene_for(1)
    with pytest.raises(InstabilityError) as lost:
        engine.run_deck(scene.render(), tmp_path / "bare", chunk=10, files=scene.files)
    assert lost.value.criterion == "lost_particles"
    assert stopped.step < lost.value.step, (stopped.step, lost.value.step)
    with h5py.File(tmp_path / "out" / "viscometer.unstable.h5", "r") as f:
        assert f["result"].attrs["status"] == "unstable"


def test_stable_runs_do_not_trip_the_watchdog_thresholds():
    lim = Viscometer(_enc()).setup.limits
    assert lim.v_max >= 5 * 1e-3 and lim.ke_max > 0
    lo, hi = lim.rho_range
    assert lo < 918 < 918 * 1.02 < hi   # the packed density sits inside


# --------------------------------------------------------------------- matrix

def _outcome_ok(row):
    if row["outcome"] == "refused":
        named = ("wall_grip", "cfl", "viscous", "hertz_contact", "Mach", "max-wall-time", "spacings", "resolution")
        assert any(n in row["reason"] for n in named), row["reason"]
        return
    assert row["outcome"] == "completed", row
    for key in ("nu_fit", "profile_rms", "slip_top", "slip_bottom"):
        assert math.isfinite(row[key]), (key, row)
    assert 0.3 < row["nu_ratio"] < 3.0, row


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name, marks=[pytest.mark.slow] if c.slow else [])
                                  for c in SM.CASES])
def test_stability_matrix_case(case):
    row = SM.run_case(case)
    _outcome_ok(row)
    if row["outcome"] == "completed":
        assert row["actual_steps"] <= row["predicted_steps"]
        assert row["limiting"] in row["criteria"]


def test_matrix_expected_outcomes_up_front():
    """Without running: which cases the plan refuses and why, and what limits the others."""
    rows = {c.name: SM.run_case(c, plan_only=True) for c in SM.CASES}
    assert rows["U0x10"]["outcome"] == "refused" and "wall_grip" in rows["U0x10"]["reason"]
    assert rows["E=1e12"]["limiting"] == "hertz_contact"
    assert rows["q1=500"]["limiting"] == "viscous"
    assert rows["E=1e12"]["dt"] < rows["E=1e9"]["dt"]
    for name, row in rows.items():
        if row["outcome"] != "refused":
            assert row["outcome"] == "planned" and row["limiting"] in row["criteria"], name
    refused = SM.run_case(SM.case("q1=500"), max_wall_time=5.0)
    assert refused["outcome"] == "refused" and "viscous" in refused["reason"] and "max-wall-time" in refused["reason"]
