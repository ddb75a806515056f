"""Import cost, registry, scene rendering, results files, CLI basics."""

import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
import time

import h5py
import numpy as np
import pytest

import multiscale as ms
from multiscale import registry, results
from multiscale.cli import main
from multiscale.errors import Error, ParameterError, UnknownNameError
from multiscale.scene import PairTerm, Part, Scene, Stage


def test_import_is_light_and_fast():
    code = ("import time; t=time.perf_counter(); import multiscale, sys; dt=time.perf_counter()-t; "
            "print(dt, [m for m in ('MDAnalysis','matplotlib','dask','lammps','h5py') if m in sys.modules])")
    subprocess.run([sys.executable, "-c", code], capture_output=True)  # warm the caches
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split(" ", 1)
    assert float(out[0]) < 1.0
    assert out[1].strip() == "[]"


def test_builtin_frameworks_registered_and_available():
    assert {"sph", "dpd"} <= set(registry.names())
    for name in ("sph", "dpd"):
        assert registry.describe(name)["available"] is True


def test_duplicate_registration_raises_and_plugin_protocol_checked():
    with pytest.raises(ValueError, match="already registered"):
        class Fake(type(registry.get("sph"))):
            pass
        registry.register(Fake())
    with pytest.raises(TypeError):
        registry.register(object())
    with pytest.raises(UnknownNameError, match="known frameworks"):
        registry.get("lbm")


def test_broken_entry_point_warns_not_crashes(monkeypatch):
    monkeypatch.setattr(registry, "_LOADED", False)
    monkeypatch.setattr(registry, "_BUILTIN_TARGETS", {**registry._BUILTIN_TARGETS, "broken": "no_such_module:X"})
    with pytest.warns(RuntimeWarning, match="broken"):
        names = registry.names()
    assert "sph" in names and "broken" not in names


def _scene(with_walls: bool) -> Scene:
    sc = Scene(title="test", units="lj", dimension=3, atom_style="atomic")
    sc.setup.append(Part("box (test)", ["region box block 0 4 0 4 0 4", "create_box 2 box"]))
    sc.pair.append(PairTerm("lj/cut", "2.5", [("1", "1", "1.0 1.0")], origin="fluid"))
    if with_walls:
        sc.pair.append(PairTerm("soft", "1.0", [("1", "2", "10.0")], origin="walls"))
    sc.stages.append(Stage("run", 10))
    return sc


def test_scene_renders_only_what_it_needs():
    one = _scene(False).render()
    assert "hybrid" not in one and "pair_style lj/cut 2.5" in one and "soft" not in one
    assert "dump" not in one
    two = _scene(True).render()
    assert "pair_style hybrid/overlay lj/cut 2.5 soft 1.0" in two
    assert "pair_coeff 1 2 soft 10.0" in two and "pair_coeff 1 1 lj/cut 1.0 1.0" in two
    # every block says where it came from
    assert "# --- interactions: fluid; walls" in two and "# --- box (test)" in two
    assert _scene(True).styles()[:4] == [("atom", "atomic"), ("pair", "hybrid/overlay"), ("pair", "lj/cut"), ("pair", "soft")]


def test_results_roundtrip_with_provenance(tmp_path):
    path = results.save_h5(tmp_path / "r.h5", {"a": np.arange(5.0), "meta": {"x": 1.5, "name": "w", "d": {"k": 1}}},
                           provenance=results.provenance(seed=7))
    back = results.load_h5(path)
    np.testing.assert_array_equal(back["a"], np.arange(5.0))
    assert back["meta"]["x"] == 1.5 and back["meta"]["d"] == {"k": 1}
    assert back["provenance"]["seed"] == 7 and back["provenance"]["multiscale_version"] == ms.__version__
    assert not list(tmp_path.glob("*.part"))


def test_failed_write_leaves_nothing(tmp_path):
    class Boom:
        pass
    with pytest.raises(TypeError):
        results.save_h5(tmp_path / "r.h5", {"bad": Boom()})
    assert list(tmp_path.iterdir()) == []


def test_sigkill_during_write_leaves_no_corrupt_file(tmp_path):
    """A writer killed mid-file leaves either no file or a complete one under the final name."""
    code = textwrap.dedent(f"""
        import numpy as np, time
        from multiscale import results
        big = np.random.default_rng(0).random((4000, 4000))
        print('ready', flush=True)
        results.save_h5({str(tmp_path / 'r.h5')!r}, {{'x': big}})
        print('done', flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    final = tmp_path / "r.h5"
    if final.exists():
        with h5py.File(final, "r") as f:
            assert f["x"].shape == (4000, 4000)


def test_cli_frameworks_json(capsys):
    assert main(["frameworks", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} >= {"sph", "dpd"} and all(r["available"] for r in rows)


@pytest.mark.parametrize("argv", [
    ["encode", "nosuch", "--fluid", "water"],
    ["encode", "sph", "--fluid", "mayonnaise"],
    ["encode", "sph", "--density", "-1", "--viscosity", "1e-5"],
    ["encode", "sph", "--density", "nan", "--viscosity", "1e-5"],
    ["encode", "sph", "--density", "1000"],
    ["encode", "sph", "--fluid", "water", "--resolution", "3"],
    ["frameworks", "--bogus"],
])
def test_cli_bad_input_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("multiscale:") and "Traceback" not in err


def test_errors_have_builtin_mixins():
    assert issubclass(ParameterError, ValueError) and issubclass(ParameterError, Error)
    assert issubclass(UnknownNameError, KeyError)


def test_with_params_re_predicts_viscosity():
    base = ms.generic(params={"density": 1000, "c0": 0.2, "q1": 10, "spacing": 5e-5}, framework="sph")
    five = base.with_params(q1=50)
    assert five.params["q1"] == 50 and five.params["c0"] == 0.2
    # the prediction is the calibrated model's at the new q1 (the planner's viscous limit follows): about five
    # times, the local 2D surface adding its slope in s = q1 h/d
    from multiscale import viscosity_model as vm
    from multiscale.frameworks.sph import viscosity_model

    assert five.nu_predicted == pytest.approx(vm.predict(viscosity_model(2), 50, 0.2, 5e-5), rel=1e-12)
    assert five.nu_predicted / base.nu_predicted == pytest.approx(5, rel=0.05)


def test_every_subpackage_and_data_file_is_installed():
    """A non-editable install ships every package under multiscale/ and every preset and data file (pyproject lists them)."""
    import fnmatch
    import tomllib

    root = Path(__file__).resolve().parents[1]
    cfg = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "multiscale").rglob("__init__.py")}
    assert found <= listed, f"not in pyproject packages: {sorted(found - listed)}"
    for pkg, folder in cfg["package-dir"].items():
        patterns = cfg["package-data"][pkg]
        for f in (root / folder).rglob("*"):
            rel = f.relative_to(root / folder).as_posix()
            if f.is_file() and f.suffix in (".toml", ".json", ".gro", ".xtc", ".stl", ".csv"):
                assert any(fnmatch.fnmatch(rel, pat) and rel.count("/") == pat.count("/") for pat in patterns), \
                    f"{folder}/{rel} is not covered by package-data {patterns}"
