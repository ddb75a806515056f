"""Bad input never runs a simulation: exit 2 (CLI) or a typed error (API).

Every CLI case checks the contract of INTERFACE.md: exit code 2, exactly one
line on stderr saying what is wrong (and, for most, what to do), no
traceback, and nothing left behind in ``--out``.  A few go through a real
``python -m multiscale`` subprocess, the rest through ``multiscale.cli.main``.
No case starts LAMMPS (they fail while parsing, encoding or planning), so the
whole file runs in a few seconds.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import multiscale as ms
from multiscale import errors
from multiscale.cli import main

ROOT = Path(__file__).resolve().parents[1]
GRO = ROOT / "data" / "martini_mixture.gro"
XTC = ROOT / "data" / "martini_mixture.xtc"

GOOD_SPH = {"density": 918, "c0": 0.2, "q1": 30, "spacing": 5e-5}


@pytest.fixture
def files(tmp_path):
    """Parameter files, good and broken, in a scratch directory."""
    d = tmp_path / "inputs"
    d.mkdir()

    def toml(name, table, extra=""):
        body = "".join(f"{k} = {json.dumps(v)}\n" for k, v in table.items()) + extra
        (d / name).write_text(body)
        return str(d / name)

    out = {
        "unknown_key": toml("unknown.toml", {**GOOD_SPH, "bogus": 1}),
        "string_value": toml("string.toml", {**GOOD_SPH, "c0": "fast"}),
        "negative": toml("negative.toml", {**GOOD_SPH, "q1": -30}),
        "zero": toml("zero.toml", {**GOOD_SPH, "spacing": 0}),
        "bool_value": toml("bool.toml", {**GOOD_SPH, "c0": True}),
        "missing_required": toml("missing.toml", {k: v for k, v in GOOD_SPH.items() if k != "q1"}),
        "not_a_multiple": toml("mismatch.toml", {**GOOD_SPH, "spacing": 3e-5}),
        "dpd_keys_for_sph": toml("dpd.toml", {"a": 25, "gamma": 4.5, "density": 3, "kT": 1, "rc": 1}),
        "good": toml("good.toml", GOOD_SPH),
    }
    (d / "malformed.toml").write_text("density = 918\nc0 = [0.2\n")
    out["malformed_toml"] = str(d / "malformed.toml")
    (d / "malformed.json").write_text('{"density": 918, "c0": 0.2,')
    out["malformed_json"] = str(d / "malformed.json")
    (d / "list.json").write_text("[918, 0.2, 30]")
    out["list_json"] = str(d / "list.json")
    (d / "nan.json").write_text('{"density": 918, "c0": NaN, "q1": 30, "spacing": 5e-5}')
    out["nan_json"] = str(d / "nan.json")
    (d / "binary.toml").write_bytes(b"\xff\xfe\x00garbage\x9c")
    out["binary"] = str(d / "binary.toml")
    (d / "a_file").write_text("not a directory")
    out["a_file"] = str(d / "a_file")
    out["missing"] = str(d / "does_not_exist.toml")
    return out


def _check(rc, err, out_dir, code=2):
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == code, f"exit {rc}, stderr: {err!r}"
    assert len(lines) == 1, f"expected one line on stderr, got {lines!r}"
    assert "Traceback" not in err and "unexpected" not in err, err
    assert lines[0].startswith("multiscale: error: "), lines[0]
    assert len(lines[0]) > 40, "the message must say what is wrong"
    if out_dir is not None:
        p = Path(out_dir)
        assert not p.exists() or not any(p.iterdir()), f"left behind: {list(p.iterdir())}"
    return lines[0]


# (id, argv with {OUT} and {f:key} placeholders, words the message must contain)
VISCOMETER_CASES = [
    ("negative_gap", ["--fluid", "oil", "--gap", "-1"], ["--gap", "positive"]),
    # a negative number in exponent form is a value, not an option ("expected one argument" before)
    ("negative_exponent_speed", ["--fluid", "oil", "--wall-speed", "-2e-3"], ["--wall-speed", "positive"]),
    # two definitions of the fluid: the second was silently dropped (the run was oil's)
    ("fluid_and_density", ["--fluid", "oil", "--density", "1000", "--viscosity", "1e-5"], ["--fluid", "--density", "both"]),
    ("non_numeric_gap", ["--fluid", "oil", "--gap", "abc"], ["--gap", "number"]),
    ("zero_dt", ["--fluid", "oil", "--dt", "0"], ["--dt", "positive"]),
    ("nan_dt", ["--fluid", "oil", "--dt", "nan"], ["--dt", "finite"]),
    ("inf_wall_speed", ["--fluid", "oil", "--wall-speed", "inf"], ["--wall-speed", "finite"]),
    ("negative_duration", ["--fluid", "oil", "--duration", "-1"], ["--duration"]),
    ("zero_np", ["--fluid", "oil", "--np", "0"], ["--np"]),
    ("negative_seed", ["--fluid", "oil", "--seed", "-1"], ["--seed"]),
    ("tolerance_above_one", ["--fluid", "oil", "--tolerance", "2"], ["tolerance"]),
    ("unknown_fluid", ["--fluid", "nosuchfluid"], ["unknown fluid", "known fluids"]),
    ("unknown_preset", ["--fluid", "oil", "--preset", "nosuch"], ["preset", "quick, reference"]),
    ("negative_density", ["--density", "-5", "--viscosity", "1e-6"], ["density", "positive"]),
    ("density_without_viscosity", ["--density", "900"], ["--viscosity"]),
    ("no_fluid", [], ["--fluid", "--params"]),
    ("resolution_too_low", ["--fluid", "oil", "--resolution", "3"], ["resolution"]),
    ("mach_too_high", ["--params", "{f:good}", "--wall-speed", "0.1"], ["Mach", "c0"]),
    ("budget", ["--fluid", "oil", "--max-wall-time", "0.01"], ["--max-wall-time", "limited by", "to fit"]),
    ("params_missing_file", ["--params", "{f:missing}"], ["no such file"]),
    ("params_malformed_toml", ["--params", "{f:malformed_toml}"], ["not valid TOML"]),
    ("params_malformed_json", ["--params", "{f:malformed_json}"], ["not valid JSON"]),
    ("params_not_a_table", ["--params", "{f:list_json}"], ["table"]),
    ("params_binary", ["--params", "{f:binary}"], ["UTF-8"]),
    ("params_unknown_key", ["--params", "{f:unknown_key}"], ["unknown sph parameter 'bogus'", "accepted"]),
    ("params_string_value", ["--params", "{f:string_value}"], ["c0", "number"]),
    ("params_bool_value", ["--params", "{f:bool_value}"], ["c0", "number", "true"]),
    ("params_negative", ["--params", "{f:negative}"], ["q1", "> 0"]),
    ("params_zero_spacing", ["--params", "{f:zero}"], ["spacing"]),
    ("params_nan", ["--params", "{f:nan_json}"], ["c0", "finite"]),
    ("params_missing_required", ["--params", "{f:missing_required}"], ["q1", "required"]),
    ("params_wrong_framework", ["--params", "{f:dpd_keys_for_sph}"], ["unknown sph parameter"]),
    ("params_gap_not_multiple", ["--params", "{f:not_a_multiple}"], ["whole number of spacings", "--gap"]),
    ("out_is_a_file", ["--fluid", "oil", "--out", "{f:a_file}"], ["--out", "not a directory"]),
    ("export_is_a_file", ["--fluid", "oil", "--export", "{f:a_file}"], ["--export", "not a directory"]),
]


def _expand(argv, files, out):
    res = []
    for a in argv:
        if a.startswith("{f:"):
            a = files[a[3:-1]]
        res.append(a)
    if "--out" not in res and "--export" not in res:
        res += ["--out", str(out)]
    return res


@pytest.mark.parametrize("argv,words", [c[1:] for c in VISCOMETER_CASES], ids=[c[0] for c in VISCOMETER_CASES])
def test_viscometer_bad_input_exit_2(argv, words, files, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["viscometer", "sph", *_expand(argv, files, out), "--quiet"])
    cap = capsys.readouterr()
    line = _check(rc, cap.err, out)
    for w in words:
        assert w.lower() in line.lower(), f"{w!r} not in {line!r}"
    assert cap.out == "", "bad input must not print a plan or results"




OTHER_CLI_CASES = [
    ("unknown_framework", ["viscometer", "nosuch", "--fluid", "oil"], ["unknown framework", "multiscale frameworks"]),
    ("unknown_command", ["nosuchcommand"], ["invalid choice"]),
    ("encode_zero_gap", ["encode", "sph", "--fluid", "oil", "--gap", "0"], ["gap", "> 0"]),
    # the top level names itself once ("multiscale: error: multiscale: ..." before), a --set its own form
    ("unrecognized_once", ["validate", "sph", "--fluid", "oil", "--export", "x"], ["error: unrecognized arguments"]),
    ("set_without_value", ["sweep", "sph", "--set", "q1"], ["--set 'q1'", "NAME=VALUE"]),
    ("sweep_near_name", ["sweep", "sph", "--vary", "q=1,2"], ["did you mean q1?"]),
    ("encode_fluid_and_viscosity", ["encode", "sph", "--fluid", "oil", "--viscosity", "1e-5"], ["--viscosity", "both"]),
    ("encode_coarse", ["encode", "sph", "--fluid", "oil", "--resolution", "2"], ["resolution"]),
    ("encode_unknown_framework", ["encode", "nosuch", "--fluid", "oil"], ["unknown framework"]),
]


@pytest.mark.parametrize("argv,words", [c[1:] for c in OTHER_CLI_CASES], ids=[c[0] for c in OTHER_CLI_CASES])
def test_other_commands_bad_input_exit_2(argv, words, capsys):
    rc = main(argv)
    line = _check(rc, capsys.readouterr().err, None)
    for w in words:
        assert w.lower() in line.lower(), f"{w!r} not in {line!r}"


# ------------------------------------------------------------------ subprocesses

def _subprocess(argv, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("MULTISCALE_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "multiscale", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("key,words", [("unknown_key", ["bogus"]), ("malformed_toml", ["TOML"])])
def test_subprocess_params_file_exit_2(key, words, files, tmp_path):
    out = tmp_path / "out"
    p = _subprocess(["viscometer", "sph", "--params", files[key], "--out", str(out), "--quiet"], tmp_path)
    line = _check(p.returncode, p.stderr, out)
    assert all(w in line for w in words)
    assert p.stdout == ""


def test_subprocess_non_numeric_value_exit_2(tmp_path):
    out = tmp_path / "out"
    p = _subprocess(["viscometer", "sph", "--fluid", "oil", "--wall-speed", "fast", "--out", str(out)], tmp_path)
    _check(p.returncode, p.stderr, out)


def test_subprocess_budget_refusal_names_the_numbers(tmp_path):
    out = tmp_path / "out"
    p = _subprocess(["viscometer", "sph", "--fluid", "oil", "--max-wall-time", "0.5", "--out", str(out)], tmp_path)
    line = _check(p.returncode, p.stderr, out)
    # the prediction, the limit, the step count, dt, the limiting criterion and what to change
    for w in ("predicted run time", "exceeds --max-wall-time 0.5 s", "steps of dt", "limited by viscous",
              "particles", "to fit", "lower q1"):
        assert w in line, (w, line)


# ----------------------------------------------------------------- trajectories

needs_data = pytest.mark.skipif(not (GRO.exists() and XTC.exists()), reason="data/martini_mixture.* missing")

ANALYSIS_CASES = [
    ("kbi_empty_selection", ["kbi", "{gro}", "{xtc}", "--select", "name W", "--select", "name NOPE"],
     ["matches no atoms"]),
    ("kbi_rmax_beyond_half_box", ["kbi", "{gro}", "{xtc}", "--select", "name W", "--select", "name P1", "--rmax", "100"],
     ["half the box"]),
    ("kbi_zero_bins", ["kbi", "{gro}", "{xtc}", "--select", "name W", "--select", "name P1", "--bins", "0"], ["bins"]),
    ("kbi_missing_topology", ["kbi", "{tmp}/none.gro", "{xtc}", "--select", "name W", "--select", "name P1"],
     ["no such file"]),
    ("kbi_invalid_selection", ["kbi", "{gro}", "{xtc}", "--select", "((name W", "--select", "name P1"],
     ["not a valid selection"]),
    ("vanhove_non_numeric_lags", ["vanhove", "{gro}", "{xtc}", "--select", "name W", "--lags", "abc"], ["--lags"]),
    ("vanhove_negative_lag", ["vanhove", "{gro}", "{xtc}", "--select", "name W", "--lags", "-5"], ["negative"]),
    ("vanhove_lag_too_long", ["vanhove", "{gro}", "{xtc}", "--select", "name W", "--lags", "1e9"], ["longer than"]),
    ("vanhove_rmax_beyond_half_box", ["vanhove", "{gro}", "{xtc}", "--select", "name W", "--lags", "5",
                                      "--part", "distinct", "--rmax", "100"], ["half the box"]),
    ("profile_empty_selection", ["profile", "{gro}", "{xtc}", "--select", "name NOPE", "--axis", "z"],
     ["matches no atoms"]),
    ("profile_empty_center", ["profile", "{gro}", "{xtc}", "--select", "name W", "--center", "name NOPE"],
     ["--center", "matches no atoms"]),
]


@needs_data
@pytest.mark.parametrize("argv,words", [c[1:] for c in ANALYSIS_CASES], ids=[c[0] for c in ANALYSIS_CASES])
def test_analysis_bad_input_exit_2(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [a.format(gro=GRO, xtc=XTC, tmp=tmp_path) for a in argv] + ["--out", str(out / "result.h5")]
    rc = main(argv)
    line = _check(rc, capsys.readouterr().err, out)
    for w in words:
        assert w.lower() in line.lower(), f"{w!r} not in {line!r}"


# -------------------------------------------------------------------------- API

def _enc():
    return ms.generic("oil", framework="sph", c0=0.2)


def _viscometer(**kw):
    from multiscale.viscometer import Viscometer

    return Viscometer(_enc(), **kw)


API_CASES = [
    ("fluid_zero_density", lambda: ms.Fluid(density=0.0), errors.ParameterError, "density"),
    ("fluid_text_viscosity", lambda: ms.Fluid(kinematic_viscosity="thick"), errors.ParameterError, "viscosity"),
    ("fluid_nan_viscosity", lambda: ms.Fluid(kinematic_viscosity=math.nan), errors.ParameterError, "viscosity"),
    ("unknown_framework", lambda: ms.generic("oil", framework="nope"), errors.UnknownNameError, "framework"),
    ("unknown_fluid", lambda: ms.generic("nosuchfluid", framework="sph"), errors.UnknownNameError, "fluid"),
    ("unknown_encode_option", lambda: ms.generic("oil", framework="sph", bogus=1), errors.ParameterError, "bogus"),
    ("no_fluid", lambda: ms.generic(None, framework="sph"), errors.ParameterError, "fluid"),
    ("params_unknown_key", lambda: ms.generic(None, framework="sph", params={**GOOD_SPH, "x": 1}),
     errors.ParameterError, "'x'"),
    ("params_bool", lambda: ms.generic(None, framework="sph", params={**GOOD_SPH, "q1": True}),
     errors.ParameterError, "q1"),
    ("viscometer_not_encoded", lambda: __import__("multiscale.viscometer").viscometer.Viscometer("oil"),
     errors.ParameterError, "EncodedFluid"),
    ("viscometer_np_zero", lambda: _viscometer(np=0), errors.ParameterError, "np"),
    ("viscometer_negative_gap", lambda: _viscometer(gap=-1e-3), errors.ParameterError, "gap"),
    ("viscometer_nan_dt", lambda: _viscometer(dt=math.nan), errors.ParameterError, "dt"),
    ("viscometer_negative_stiffness", lambda: _viscometer(contact_stiffness=-1.0), errors.ParameterError,
     "contact_stiffness"),
    ("viscometer_zero_stiffness", lambda: _viscometer(contact_stiffness=0), errors.ParameterError, "contact_stiffness"),
    ("viscometer_text_stiffness", lambda: _viscometer(contact_stiffness="hard"), errors.ParameterError,
     "contact_stiffness"),
    ("viscometer_negative_precompression", lambda: _viscometer(precompression=-0.5), errors.ParameterError,
     "precompression"),
    ("viscometer_zero_frames", lambda: _viscometer(frames=0), errors.ParameterError, "frames"),
    ("viscometer_unknown_option", lambda: _viscometer(contact_stifness=1e9), errors.ParameterError,
     "contact_stifness"),
    ("viscometer_unknown_preset", lambda: _viscometer(preset="nosuch"), errors.UnknownNameError, "preset"),
    ("viscometer_budget", lambda: _viscometer(max_wall_time=0.01), errors.BudgetError, "limited by"),
    ("viscometer_high_mach", lambda: _viscometer(wall_speed=0.1), errors.ParameterError, "Mach"),
    ("load_missing_h5", lambda: ms.results.load_h5("/nonexistent/x.h5") if hasattr(ms, "results")
     else __import__("multiscale.results").results.load_h5("/nonexistent/x.h5"), errors.MissingFileError, "no such"),
]


@pytest.mark.parametrize("make,exc,word", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_typed_errors(make, exc, word):
    with pytest.raises(exc) as info:
        make()
    msg = str(info.value)
    assert isinstance(info.value, errors.InputError)   # exit code 2 on the command line
    assert "\n" not in msg.strip() and word.lower() in msg.lower(), msg


def test_api_garbage_h5_is_a_file_format_error(tmp_path):
    from multiscale.results import load_h5

    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 100)   # a truncated HDF5 signature
    with pytest.raises(errors.FileFormatError):
        load_h5(bad)
