"""The framework contract: schemas, units, cost model, CLI options, statelessness, plugins.

The slow test installs ``tests/plugin_example`` (a framework in its own
package, found through the ``multiscale.frameworks`` entry point) into a
temporary venv and drives every command that takes a framework with it.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import multiscale as ms
from multiscale import couette, registry, solutions, throughput
from multiscale.errors import ParameterError
from multiscale.frameworks.base import Framework, Spec, convert, validate
from multiscale.viscometer import Setup, estimate
from multiscale.timestep import Criterion, plan

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ converters
@pytest.mark.parametrize("value,spec,expect", [
    (3, Spec("m"), 3.0), ("2.5", Spec("m"), 2.5), (0, Spec("kT/rc", low_inclusive=True), 0.0),
    (7.0, Spec("-", kind=int), 7), ("quick", Spec("-", kind=str, choices=("quick",)), "quick"),
    (True, Spec("-", kind=bool), True), (float("inf"), Spec("s", infinite=True), float("inf")),
    ("inf", Spec("s", infinite=True), float("inf")),
])
def test_spec_accepts(value, spec, expect):
    got = convert("x", spec, value)
    assert got == expect and type(got) is type(expect)


@pytest.mark.parametrize("value,spec,word", [
    (0, Spec("m"), "> 0"), (-1, Spec("kT/rc", low_inclusive=True), ">= 0"), (True, Spec("m"), "number"),
    ([1], Spec("m"), "number"), ("1e400", Spec("m"), "finite"), (float("nan"), Spec("m"), "finite"),
    (7.5, Spec("-", kind=int), "integer"), (11, Spec("-", high=10), "<= 10"),
    ("slow", Spec("-", kind=str, choices=("quick",)), "one of"), (10 ** 400, Spec("m"), "finite"),
    (float("inf"), Spec("m"), "finite"), (float("-inf"), Spec("s", infinite=True), "finite"),
    (float("nan"), Spec("s", infinite=True), "finite"),
])
def test_spec_refuses_with_the_rule(value, spec, word):
    with pytest.raises(ParameterError, match=re.escape(word)):
        convert("x", spec, value)


def test_validate_keeps_messages_short_for_a_million_unknown_keys():
    with pytest.raises(ParameterError) as info:
        validate({f"k{i}": 1 for i in range(10 ** 6)}, {"a": Spec("m")}, "sph parameter")
    assert len(str(info.value)) < 320 and "\n" not in str(info.value)


# ------------------------------------------------------------ the contract
def test_builtin_frameworks_fill_the_contract():
    for name in registry.names():
        fw = registry.get(name)
        assert isinstance(fw, Framework) and fw.name == name
        d = registry.describe(name)
        assert d["units"] == fw.units.name and set(d["cell_options"]) == set(fw.CELL_OPTIONS)
        for spec in (*fw.PARAMS.values(), *fw.OPTIONS.values(), *fw.CELL_OPTIONS.values()):
            assert isinstance(spec, Spec) and spec.unit


def test_unknown_cell_option_is_named():
    enc = ms.generic("oil", framework="sph")
    with pytest.raises(ParameterError, match="unknown sph viscometer option 'replicas'"):
        ms.Viscometer(enc, replicas=3)
    with pytest.raises(ParameterError, match="precompression"):
        ms.Viscometer(enc, precompression=0.9)


def test_cli_option_of_another_framework_is_refused(capsys):
    from multiscale.cli import main

    rc = main(["viscometer", "sph", "--fluid", "oil", "--replicas", "2", "--export", "unused"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--replicas is an option of dpd" in err and len(err.splitlines()) == 1


def test_unit_labels_come_from_the_framework():
    assert registry.get("sph").units.viscosity == "m^2/s" and registry.get("dpd").units.viscosity == "rc^2/tau"
    st = ms.Viscometer(ms.generic("water", framework="dpd")).setup
    assert (st.viscosity_unit, st.time_unit, st.solution) == ("rc^2/tau", "tau", solutions.LEES_EDWARDS)


def test_a_registered_framework_is_used_without_any_edit(tmp_path):
    """A framework made in a test (SPH with another cost key) encodes and plans through the registry."""
    from multiscale.frameworks.base import CostModel
    from multiscale.frameworks.sph import SPH

    class Probe(SPH):
        name = "probe-sph"
        cost = CostModel(1.0e5, 0.0, key="probe-sph")

    registry.register(Probe())
    try:
        enc = ms.generic("oil", framework="probe-sph")
        visc = ms.Viscometer(enc)
        assert enc.framework == "probe-sph" and visc.setup.plan.rate == pytest.approx(1.0e5)
        assert visc.setup.plan.predicted_wall_time > ms.Viscometer(ms.generic("oil")).setup.plan.predicted_wall_time
    finally:
        registry.unregister("probe-sph")


# ----------------------------------------------------------------- estimate
def test_estimate_is_a_pure_function_of_the_frames():
    """Exact profiles of nu = 1e-6 m^2/s (1 mm gap, lag 1 ms) give nu and the lag back."""
    from multiscale.watchdog import Limits

    d, U0, nu, lag = 1e-3, 1e-3, 1e-6, 1e-3
    pl = plan([Criterion("x", 1e-3, "test")], steps_for=lambda dt: 1, particles=1)
    st = Setup(scene_for=lambda seed: None, plan=pl, gap=d, wall_speed=U0, y_moving=d, limits=Limits())
    t = np.linspace(0.02, 1.0, 200) * d * d / nu + lag
    y = np.linspace(0, 1, 21)
    u = U0 * couette.velocity(np.clip(t - lag, 0, None)[:, None] * nu / d ** 2, y[None, :])
    frames = [{"t": t, "y_star": y, "u": u, "rho": np.ones_like(u)}]
    a, b = estimate(frames, st), estimate(frames, st)
    assert a.nu_fit == pytest.approx(nu, rel=1e-8) and a.lag_time == pytest.approx(lag, rel=1e-6)
    # the half-time knows no lag: it reads Fo_1/2 d^2 / (t_1/2 + lag)
    assert a.nu_half == pytest.approx(nu * couette.FO_HALF / (couette.FO_HALF + lag * nu / d ** 2), rel=2e-3)
    assert a.converged
    assert (a.nu_fit, a.nu_half) == (b.nu_fit, b.nu_half)


def test_the_not_converged_note_names_only_the_condition_that_failed():
    """A run long enough but imprecise is told to add replicas, not to run longer (the layered reference
    cell read "t* reached 1.57 (need 0.54)" beside its real reason), and a short precise one the opposite."""
    from multiscale.watchdog import Limits

    d, U0, nu = 1e-3, 1e-3, 1e-6
    pl = plan([Criterion("x", 1e-3, "test")], steps_for=lambda dt: 1, particles=1)
    y = np.linspace(0, 1, 21)

    def run(t_end, tolerance):
        st = Setup(scene_for=lambda seed: None, plan=pl, gap=d, wall_speed=U0, y_moving=d, limits=Limits())
        t = np.linspace(0.01, t_end, 200) * d * d / nu
        u = U0 * couette.velocity(t[:, None] * nu / d ** 2, y[None, :])
        u = u + np.random.default_rng(1).normal(0.0, 0.02 * U0, u.shape)
        return estimate([{"t": t, "y_star": y, "u": u, "rho": np.ones_like(u)}], st, tolerance=tolerance)

    imprecise = run(1.0, tolerance=1e-6)
    [note] = [n for n in imprecise.notes if n.startswith("not converged")]
    assert "more replicas" in note and "t* reached" not in note
    short = run(0.1, tolerance=0.5)
    [note] = [n for n in short.notes if n.startswith("not converged")]
    assert "t* reached" in note and "replicas" not in note
    assert run(1.0, tolerance=0.5).converged


def test_a_second_run_gives_the_same_numbers(tmp_path):
    visc = ms.Viscometer(ms.generic("oil", framework="sph"), duration=0.3, adaptive=False)
    r1, r2 = visc.run(), visc.run()
    assert r1.n_steps == r2.n_steps and r1.replicas == r2.replicas == 1
    assert (r1.nu_fit, r1.nu_half, r1.extra.get("nu_stress")) == (r2.nu_fit, r2.nu_half, r2.extra.get("nu_stress"))
    assert np.array_equal(r1.u_star, r2.u_star)


# ---------------------------------------------------------------- throughput
def test_throughput_cache_records_and_ignores_short_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("MULTISCALE_CACHE", str(tmp_path))
    assert throughput.measured("x") is None
    assert throughput.record("x", 1e3, 1.0) is None            # start-up dominated: not a measurement
    for rate in (1e6, 3e6, 2e6):
        throughput.record("x", 1e7, 1e7 / rate)
    assert throughput.measured("x") == pytest.approx(2e6)
    (tmp_path / "throughput.json").write_text("not json")
    assert throughput.measured("x") is None                     # a broken cache is ignored


@pytest.mark.slow
def test_3d_runs_measure_their_own_throughput(tmp_path, monkeypatch):
    """A 3D particle-step costs more than a 2D one: each cell records under its own key, and the planner
    of the 3D cell predicts from the 3D figure (not the 2D one)."""
    monkeypatch.setenv("MULTISCALE_CACHE", str(tmp_path))
    for dim in (2, 3):
        enc = ms.generic("oil", framework="sph", dimension=dim)
        visc = ms.Viscometer(enc, preset="quick", **({"duration": 0.3, "adaptive": False} if dim == 3 else {}))
        assert visc.setup.plan.cost_key == ("sph" if dim == 2 else "sph-3d")
        res = visc.run()
        assert res.n_particles * res.n_steps > throughput.MIN_PARTICLE_STEPS   # long enough to be recorded
    rate2, rate3 = throughput.measured("sph"), throughput.measured("sph-3d")
    assert rate2 is not None and rate3 is not None
    assert rate3 < rate2 / 1.5            # measured: x2.7 in CPU time (THREE_D_SLOWDOWN)
    enc3 = ms.generic("oil", framework="sph", dimension=3)
    assert ms.Viscometer(enc3, preset="quick").setup.plan.rate == pytest.approx(rate3)


# --------------------------------------------------------------- the plugin
def _venv_with_plugin(tmp_path: Path) -> Path:
    """A fresh venv that sees this environment's packages (multiscale included) and has the plugin installed."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    outer = [p for p in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]} if p]
    import multiscale

    outer.append(str(Path(multiscale.__file__).resolve().parents[1]))   # an editable checkout too
    Path(site, "outer_env.pth").write_text("\n".join(outer) + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(ROOT / "tests" / "plugin_example")],
                   check=True)
    return py


@pytest.mark.slow
def test_out_of_tree_plugin_works_in_every_command(tmp_path):
    py = _venv_with_plugin(tmp_path)

    def ms_cli(*args, **kw):
        return subprocess.run([str(py), "-m", "multiscale", *args], capture_output=True, text=True, cwd=tmp_path,
                              timeout=1800, **kw)

    fw = json.loads(ms_cli("frameworks", "--json").stdout)
    assert {"sph-wide": True}.items() <= {r["name"]: r["available"] for r in fw}.items()
    enc = json.loads(ms_cli("encode", "sph-wide", "--fluid", "oil", "--json").stdout)
    assert enc["framework"] == "sph-wide" and enc["params"]["kernel_radius"] == pytest.approx(1.5 * enc["params"]["spacing"])
    r = ms_cli("viscometer", "sph-wide", "--fluid", "oil", "--json", "--out", "v")
    assert r.returncode == 0, r.stderr
    v = json.loads(r.stdout)
    assert v["framework"] == "sph-wide" and v["units"]["nu"] == "m^2/s"
    # the plugin's model (x 2.26/1.73 measured) must make the wide kernel read its target within 5 %
    assert abs(v["error"]) < 0.05, v["error"]
    r = ms_cli("sweep", "sph-wide", "--vary", "q1=5,10", "--workers", "0", "--out", "s", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["failed"] == 0
    r = ms_cli("report", "viscometer", "--framework", "sph-wide", "--resolutions", "8,12", "--out", "rep", "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["framework"] == "sph-wide" and [row["status"] for row in rep["rows"]] == ["done", "done"]


def test_a_budget_of_inf_is_none_in_both_viscometers():
    """``max_wall_time=math.inf`` plans the Table 4 cell (69 h predicted) that the default budget refuses;
    the layered cell takes the same converter (one validation layer)."""
    import math

    import multiscale as ms
    from multiscale.coupling import LayeredViscometer
    from multiscale.errors import BudgetError

    enc = ms.registry.get("sph").preset_encoding("seed-table4")
    with pytest.raises(BudgetError):
        ms.Viscometer(enc, preset="seed-table4")
    st = ms.Viscometer(enc, preset="seed-table4", max_wall_time=math.inf).setup
    assert st.plan.predicted_wall_time > 3600
    lower, upper = ms.generic("water", framework="dpd"), ms.generic("water", framework="sph")
    LayeredViscometer(lower, upper, preset="quick", max_wall_time=math.inf)
    with pytest.raises(ParameterError, match="finite"):
        LayeredViscometer(lower, upper, preset="quick", max_wall_time=float("nan"))
