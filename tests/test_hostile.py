"""Hostile input: no command other than the scene's own reaches LAMMPS, no user file is touched.

Every case is exit 2 (CLI, one line of at most 300 characters on stderr, no
traceback) or a typed :mod:`multiscale.errors` error (Python API).  An
autouse fixture runs each case in a scratch working directory holding a
user's deck, parameter file and notes; after the case no file in it has
changed (SHA-256 before and after) and no ``MARKER`` file exists anywhere
under the test's directory -- the file an injected ``shell touch MARKER``
would create.  :func:`test_the_marker_would_appear_if_shell_reached_lammps`
proves that door is real, so the absence of the marker means something.

Most CLI cases go through ``multiscale.cli.main`` in-process (fast); a few
through a real ``python -m multiscale`` subprocess.  Nothing here runs a
full viscometer: the only LAMMPS runs are a 10-step hostile-titled scene, a
shortened viscometer deck, one tiny relative-path viscometer run and the
ideal-gas pressure check.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import multiscale as ms
from multiscale import deck_lint, engine, errors
from multiscale.cli import main
from multiscale.scene import PairTerm, Part, Scene, Stage
from multiscale.viscometer import Viscometer

ROOT = Path(__file__).resolve().parents[1]
MARK = "MARKER"
GOOD_SPH = {"density": 918, "c0": 0.2, "q1": 30, "spacing": 5e-5}
GOOD_DPD = {"a": 25, "gamma": 4.5, "density": 3}

# strings that would start, continue or substitute a deck command if they reached a deck as text
INJECTIONS = {
    "newline": f"x\nshell touch {MARK}",
    "carriage_return": f"x\rshell touch {MARK}",
    "crlf": f"x\r\nshell touch {MARK}",
    "unicode_line_separator": f"x\u2028shell touch {MARK}",
    "vertical_tab": f"x\x0bshell touch {MARK}",
    "nul": f"x\x00\nshell touch {MARK}",
    "continuation": f"x &\nshell touch {MARK}",
    "triple_quote": f'x """\nshell touch {MARK}\n"""',
    "hash_then_newline": f"# \nshell touch {MARK}",
    "python": "x\npython f here \"\"\"import os; os.system('touch MARKER')\"\"\"",
    "include": "x\ninclude /etc/passwd",
}
PRINTABLE_TRICKS = {
    "substitution": f"${{c}} $(1+1) $x touch {MARK}",
    "ampersand_at_end": "oil &",
    "hash": f"oil # shell touch {MARK}",
    "quotes": f"oil \"\"\" ' \" {MARK}",
    "semicolon": f"oil; shell touch {MARK}",
    "backslash": "oil \\",
}


# ------------------------------------------------------------------------------ fixtures

def _digests(root: Path) -> dict:
    return {p.relative_to(root): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in root.rglob("*") if p.is_file() and not p.is_symlink()}


@pytest.fixture(autouse=True)
def sandbox(tmp_path, monkeypatch):
    """A user's working directory: files that must not change, and no MARKER anywhere afterwards."""
    home = tmp_path / "home"
    home.mkdir()
    (home / "in.lammps").write_text("# my own deck\nunits lj\n")
    (home / "params.toml").write_text("".join(f"{k} = {v}\n" for k, v in GOOD_SPH.items()))
    (home / "notes.txt").write_text("do not touch\n")
    monkeypatch.chdir(home)
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)
    before = _digests(home)
    yield home
    after = _digests(home)
    assert {k: after.get(k) for k in before} == before, "a file in the working directory changed"
    markers = [p for p in tmp_path.rglob(f"*{MARK}*")] + [p for p in ROOT.glob(f"*{MARK}*")]
    assert markers == [], f"an injected command ran: {markers}"


def _one_line(err: str, code_seen: int, code: int = 2) -> str:
    lines = [l for l in err.splitlines() if l.strip()]
    assert code_seen == code, f"exit {code_seen}, stderr {err[:500]!r}"
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}: {err[:500]!r}"
    assert len(lines[0]) <= 300, f"{len(lines[0])} characters: {lines[0][:120]!r}..."
    assert "Traceback" not in err and "unexpected" not in err, err
    assert lines[0].startswith("multiscale: error: ")
    return lines[0]


def _cli(capsys, *argv, code=2) -> str:
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    if code == 0:
        assert rc == 0, cap.err
        return cap.out
    return _one_line(cap.err, rc, code)


def _subprocess(*argv, code=2):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("MULTISCALE_DEBUG", None)
    proc = subprocess.run([sys.executable, "-m", "multiscale", *map(str, argv)], capture_output=True, text=True,
                          timeout=180, env=env)
    return _one_line(proc.stderr, proc.returncode, code), proc


def _typed(exc_info, base=errors.InputError) -> str:
    exc = exc_info.value
    assert isinstance(exc, base), type(exc)
    msg = str(exc)
    assert "\n" not in msg and len(msg) <= 300, msg[:400]
    return msg


def _tiny_scene(title="tiny", extra=()) -> Scene:
    sc = Scene(title=title, units="lj", dimension=3, boundary="p p p", atom_style="atomic")
    sc.setup.append(Part("box", ["lattice fcc 0.8442", "region box block 0 3 0 3 0 3", "create_box 1 box",
                                 "create_atoms 1 box", "mass 1 1.0", "velocity all create 1.0 4928 loop geom"]))
    sc.pair.append(PairTerm("lj/cut", "2.5", [("1", "1", "1.0 1.0 2.5")], origin="LJ"))
    sc.fixes.append(Part("integration", ["fix integrate all nve", *extra]))
    sc.outputs.append(Part("thermo", ["thermo 5"]))
    sc.stages.append(Stage("run", 10))
    return sc


# ------------------------------------------------------------------------ the door is real

def test_the_marker_would_appear_if_shell_reached_lammps(tmp_path):
    """Control: LAMMPS itself runs 'shell touch' (so the lint is what keeps the marker away)."""
    d = tmp_path / "control"
    d.mkdir()
    lmp = engine.mpi.new_instance()
    cwd = os.getcwd()
    try:
        os.chdir(d)
        lmp.command("shell touch control_marker")
    finally:
        os.chdir(cwd)
        lmp.close()
    assert (d / "control_marker").exists()


# ------------------------------------------------------------------------ scene rendering

@pytest.mark.parametrize("text", list(INJECTIONS.values()) + list(PRINTABLE_TRICKS.values()),
                         ids=list(INJECTIONS) + list(PRINTABLE_TRICKS))
def test_free_text_becomes_one_safe_comment(text):
    sc = _tiny_scene(title=text)
    sc.setup[0].origin = text
    sc.stages[0].name = text
    sc.stages[0].origin = text
    deck = sc.render()
    for number, line, joined in deck_lint.logical_lines(deck):
        assert joined == 1
        assert line.split()[0] in sc.commands()
    comments = [l for l in deck.split("\n") if l.startswith("#")]
    assert all(not set(c[1:]) & set('&$#"\'\\') or c.startswith("# ---") for c in comments)
    assert not any(l.lstrip().startswith(("shell", "python", "include")) for l in deck.split("\n"))
    assert deck.split("\n")[0].startswith("# x") or deck.split("\n")[0].startswith("# ") and len(deck.split("\n")[0]) < 210


def test_hostile_title_real_run_creates_no_marker(sandbox):
    sc = _tiny_scene(title=INJECTIONS["newline"])
    res = engine.run_deck(sc.render(), sandbox.parent / "run", files=sc.files)
    assert res.steps == 10 and res.thermo[0]["Step"][-1] == 10


@pytest.mark.parametrize("line", [f"shell touch {MARK}", f"fix a all nve\nshell touch {MARK}",
                                  f"print hello file {MARK}", f"write_data ../{MARK}", "include other.in",
                                  "label again", "jump SELF again", "next v", "plugin load evil.so",
                                  "variable h getenv HOME", "variable p python f",
                                  "fix p all python/invoke 1 end_of_step f", "thermo_style custom step ${c}",
                                  "fix bad all ave/time 1 1 1 c_x file ../../escape.dat",
                                  "variable x equal nan", f"log /tmp/{MARK}", "fix 'q' all nve",
                                  "fix r all nve &"],
                         ids=["shell", "newline", "print_file", "write_data", "include", "label", "jump", "next",
                              "plugin", "getenv", "variable_python", "fix_python", "dollar", "path_escape",
                              "nan", "log", "quoted_id", "continuation"])
def test_unsafe_scene_lines_are_refused_at_render(line):
    with pytest.raises(errors.DeckError) as info:
        _tiny_scene(extra=[line]).render()
    _typed(info)


@pytest.mark.parametrize("deck", [f"units lj\nshell touch {MARK}\n", "units lj\npython f source here\n",
                                  "units lj\ninclude in.other\n", f"units lj\nvariable c string shell\n${{c}} touch {MARK}\n",
                                  f"units lj\nprint 'x' append {MARK}\n", "units lj\nlabel l\njump SELF l\n",
                                  "units lj\ndump 1 all atom 1 /tmp/evil.dump\n",
                                  "units lj\nvelocity all create 1.0 900000001\n",
                                  "units lj\nrun 2147483648\n", "units lj\nrun %s\n" % ("9" * 300),
                                  f"units lj\n# comment &\nshell touch {MARK}\n",
                                  f"units lj # note &\nshell touch {MARK}\n",
                                  f'units lj\nprint """\nshell touch {MARK}\n"""\n',
                                  f"units lj\x0bshell touch {MARK}\n", f"units lj\u2028shell touch {MARK}\n",
                                  f"units lj\rshell touch {MARK}\n", f'print "a # b" \nshell touch {MARK}\n'],
                         ids=["shell", "python", "include", "substituted_command", "print_append", "jump",
                              "dump_path", "seed_range", "run_beyond_lammps", "run_300_digits", "comment_continuation", "inline_comment_continuation",
                              "triple_quotes", "vertical_tab", "line_separator", "carriage_return",
                              "hash_in_quotes"])
def test_hand_written_decks_are_linted_by_run_deck(deck, sandbox):
    with pytest.raises(errors.DeckError) as info:
        engine.run_deck(deck, sandbox.parent / "raw")
    _typed(info)
    assert not (sandbox.parent / "raw").exists(), "the engine wrote before the lint"


def test_data_file_names_cannot_escape_the_run_directory(sandbox):
    sc = _tiny_scene()
    sc.files["../escape.data"] = "x"
    with pytest.raises(errors.DeckError):
        sc.render()
    with pytest.raises(errors.DeckError):
        engine.run_deck("units lj\n", sandbox.parent / "r", files={"../../escape": "x"})


# ------------------------------------------------------------------------ Python API

@pytest.mark.parametrize("name", list(INJECTIONS), ids=list(INJECTIONS))
def test_fluid_names_with_line_breaks_are_refused(name):
    with pytest.raises(errors.ParameterError) as info:
        ms.Fluid(name=INJECTIONS[name], density=900, kinematic_viscosity=5e-5)
    _typed(info)


@pytest.mark.parametrize("framework", ["sph", "dpd"])
def test_printable_tricks_in_fluid_names_never_reach_the_deck_as_commands(framework, sandbox):
    for label, text in PRINTABLE_TRICKS.items():
        fluid = ms.Fluid(name=text, density=900, kinematic_viscosity=5e-5, source=text)
        visc = Viscometer(ms.generic(fluid, framework=framework))
        path = visc.export(sandbox.parent / f"export_{framework}_{label}")
        deck = path.read_text()
        deck_lint.check(deck, visc.setup.scene_for(visc.setup.seeds[0]).commands())
        first = deck.split("\n")[0]
        assert first.startswith("# ") and not set(first[2:]) & set('&$#"\'\\'), first


def test_only_the_scenes_own_commands_reach_lammps(sandbox, monkeypatch):
    """Every command LAMMPS receives during a real (shortened) run is one the scene's parts declared."""
    fluid = ms.Fluid(name=PRINTABLE_TRICKS["substitution"], density=918, kinematic_viscosity=5.2e-5,
                     source=PRINTABLE_TRICKS["quotes"])
    scene = Viscometer(ms.generic(fluid, framework="sph")).setup.scene_for(1)
    for st in scene.stages:
        st.steps = 5
    received = []
    real = engine.runner._new_instance

    def recording(*args, **kw):
        lmp = real(*args, **kw)
        command = lmp.command

        def record(line):
            received.append(line)
            return command(line)

        lmp.command = record
        return lmp

    monkeypatch.setattr(engine.runner, "_new_instance", recording)
    res = engine.run_deck(scene.render(), sandbox.parent / "short", files=scene.files)
    assert res.steps == 10 and len(received) > 30
    assert {line.split()[0] for line in received} <= scene.commands()
    assert not any(c in line for line in received for c in "$&\"'#")


def test_rendered_decks_pickle_with_their_declared_commands():
    import pickle

    deck = _tiny_scene().render()
    back = pickle.loads(pickle.dumps(deck))
    assert back == deck and back.declared == deck.declared and "fix" in back.declared


API_MISUSE = {
    "generic_dict": lambda: ms.generic({"density": 900}, framework="sph"),
    "generic_framework_list": lambda: ms.generic("oil", framework=["sph"]),
    "generic_framework_int": lambda: ms.generic("oil", framework=3),
    "generic_framework_injection": lambda: ms.generic("oil", framework=f"sph\nshell touch {MARK}"),
    "generic_fluid_name_injection": lambda: ms.generic(f"oil\nshell touch {MARK}", framework="sph"),
    "generic_fluid_int": lambda: ms.generic(42, framework="sph"),
    "generic_params_list": lambda: ms.generic(None, framework="dpd", params=[("a", 25)]),
    "generic_params_key_injection": lambda: ms.generic(None, framework="dpd",
                                                        params={**GOOD_DPD, f"a\nshell touch {MARK}": 1}),
    "generic_params_value_injection": lambda: ms.generic(None, framework="dpd",
                                                          params={**GOOD_DPD, "a": f"25\nshell touch {MARK}"}),
    "generic_params_value_substitution": lambda: ms.generic(None, framework="dpd", params={**GOOD_DPD, "a": "${x}"}),
    "generic_params_int_key": lambda: ms.generic(None, framework="dpd", params={**GOOD_DPD, 3: 1}),
    "generic_option_injection": lambda: ms.generic("oil", framework="sph", resolution=f"20\nshell touch {MARK}"),
    "generic_huge_int": lambda: ms.generic(None, framework="sph", params={**GOOD_SPH, "q1": 10 ** 400}),
    "dpd_negative_a": lambda: ms.generic(None, framework="dpd", params={**GOOD_DPD, "a": -1}),
    "dpd_seed_too_large": lambda: ms.generic(None, framework="dpd", params={**GOOD_DPD, "seed": 900000001}),
    "fluid_density_bool": lambda: ms.Fluid(density=True),
    "fluid_density_text": lambda: ms.Fluid(density="dense"),
    "fluid_density_huge_int": lambda: ms.Fluid(density=10 ** 400),
    "fluid_viscosity_nan": lambda: ms.Fluid(kinematic_viscosity="nan"),
    "fluid_name_int": lambda: ms.Fluid(name=5),
    "fluid_name_long": lambda: ms.Fluid(name="x" * 10_000),
    "fluid_name_empty": lambda: ms.Fluid(name=" "),
    "fluid_source_list": lambda: ms.Fluid(source=["a"]),
    "load_fluid_long_name": lambda: ms.generic("w" * 100_000, framework="sph"),
}


@pytest.mark.parametrize("call", list(API_MISUSE.values()), ids=list(API_MISUSE))
def test_python_api_misuse_raises_typed_errors(call):
    with pytest.raises(errors.Error) as info:
        call()
    _typed(info)


@pytest.fixture(scope="module")
def oil():
    return ms.generic("oil", framework="sph")


VISCOMETER_MISUSE = {
    "np_text": {"np": "2"}, "np_bool": {"np": True}, "np_float": {"np": 2.5}, "np_zero": {"np": 0},
    "seed_text": {"seed": "1"}, "seed_zero": {"seed": 0}, "seed_above_lammps": {"seed": 900000001},
    "seed_huge": {"seed": 10 ** 30}, "workdir_int": {"workdir": 3}, "preset_list": {"preset": ["quick"]},
    "tolerance_text": {"tolerance": "0.1"},
}


@pytest.mark.parametrize("kwargs", list(VISCOMETER_MISUSE.values()), ids=list(VISCOMETER_MISUSE))
def test_viscometer_misuse_raises_typed_errors(kwargs, oil):
    with pytest.raises(errors.InputError) as info:
        Viscometer(oil, **kwargs)
    _typed(info)


def test_viscometer_needs_an_encoded_fluid():
    with pytest.raises(errors.ParameterError):
        Viscometer({"framework": "sph"})


def test_derived_dpd_seeds_beyond_lammps_range_are_refused_up_front():
    enc = ms.generic("water", framework="dpd")
    with pytest.raises(errors.DeckError) as info:
        Viscometer(enc, seed=899_999_999)   # replicas use seed + 1000 k and velocity seeds + 7919
    assert "900000000" in _typed(info)


def test_reprs_are_short(oil):
    text = repr(oil)
    assert "\n" not in text and len(text) < 300 and "m^2/s" in text and "c0 = " in text


# ------------------------------------------------------------------------ command line

def _params(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


def test_cli_encode_hostile_fluid_name(capsys):
    line = _cli(capsys, "encode", "sph", "--fluid", f"oil\nshell touch {MARK}")
    assert "unknown fluid" in line


@pytest.mark.parametrize("argv", [
    ["encode", "sph", "--density", "1e400", "--viscosity", "1e-6"],
    ["encode", "sph", "--density", "900", "--viscosity", "nan"],
    ["encode", "sph", "--density", f"900\nshell touch {MARK}", "--viscosity", "1e-6"],
    ["encode", "sph", "--fluid", "oil", "--resolution", "9" * 400],
    ["viscometer", "sph", "--fluid", "oil", "--seed", "900000001", "--export", "x"],
    ["viscometer", "sph", "--fluid", "oil", "--seed", "9" * 40, "--export", "x"],
    ["viscometer", "sph", "--fluid", "oil", "--gap", "1e400", "--export", "x"],
    ["viscometer", "sph", "--fluid", "oil", "--preset", f"quick\nshell touch {MARK}", "--export", "x"],
    ["viscometer", f"sph\nshell touch {MARK}", "--fluid", "oil", "--export", "x"],
    # an option only the Couette cell reads is refused by --method greenkubo, not dropped (it used to run
    # the whole equilibrium job, writing nothing to x)
    ["viscometer", "dpd", "--fluid", "water", "--method", "greenkubo", "--export", "x"],
    ["viscometer", "dpd", "--fluid", "water", "--method", "greenkubo", "--geometry", "walls", "--out", "x"],
    ["viscometer", "layered", "--method", "greenkubo", "--out", "x"],
], ids=["density_overflow", "viscosity_nan", "density_injection", "resolution_400_digits", "seed_above_lammps",
        "seed_40_digits", "gap_overflow", "preset_injection", "framework_injection", "greenkubo_export",
        "greenkubo_cell_option", "greenkubo_layered"])
def test_cli_hostile_flags_exit_2(argv, capsys, sandbox):
    _cli(capsys, *argv)
    assert not (sandbox / "x").exists()


TOML_CASES = {
    "key_injection": '"q1\\nshell touch MARKER" = 1\n',
    "value_injection": 'c0 = "0.2\\nshell touch MARKER"\n',
    "value_substitution": 'c0 = "${c}"\n',
    "value_ampersand": 'c0 = "0.2 &"\n',
    "overflow_float": "c0 = 1e400\n",
    "negative_inf": "c0 = -inf\n",
    "seed_zero": "seed = 0\n",
    "seed_above_lammps": "seed = 900000001\n",
    "array_value": "c0 = [0.2, 0.3]\n",
    "table_value": "[c0]\nx = 1\n",
}


@pytest.mark.parametrize("extra", list(TOML_CASES.values()), ids=list(TOML_CASES))
def test_cli_hostile_params_toml_exit_2(extra, capsys, sandbox):
    base = {k: v for k, v in GOOD_SPH.items() if not extra.startswith(k) and f"\n{k} " not in extra}
    body = "".join(f"{k} = {v}\n" for k, v in base.items())
    body = body + extra if not extra.startswith("[") else body + extra
    f = _params(sandbox.parent / "hostile.toml", body)
    out = sandbox.parent / "out"
    _cli(capsys, "viscometer", "sph", "--params", f, "--out", out, "--export", sandbox.parent / "ex", "--quiet")
    assert not out.exists() and not (sandbox.parent / "ex").exists()


def test_cli_params_json_overflowing_numbers_exit_2(capsys, sandbox):
    for body in ('{"density": 918, "c0": 1e400, "q1": 30, "spacing": 5e-5}',
                 '{"density": 918, "c0": 0.2, "q1": %s, "spacing": 5e-5}' % ("9" * 400)):
        f = _params(sandbox.parent / "big.json", body)
        _cli(capsys, "viscometer", "sph", "--params", f, "--export", sandbox.parent / "ex")
    assert not (sandbox.parent / "ex").exists()


def test_cli_million_unknown_keys_one_short_line(sandbox):
    table = {**GOOD_SPH, **{f"k{i}": i for i in range(1_000_000)}}
    f = _params(sandbox.parent / "million.json", json.dumps(table))
    line, proc = _subprocess("viscometer", "sph", "--params", f, "--export", sandbox.parent / "ex")
    assert "unknown sph parameter" in line and len(proc.stderr) < 400


def test_cli_subprocess_injection_in_params_key(sandbox):
    f = _params(sandbox.parent / "inj.toml", "".join(f"{k} = {v}\n" for k, v in GOOD_DPD.items())
                + '"a\\nshell touch MARKER" = 1\n')
    line, _ = _subprocess("viscometer", "dpd", "--params", f, "--export", sandbox.parent / "ex")
    assert "unknown dpd parameter" in line and "\\n" in line


@pytest.mark.parametrize("argv", [
    ["encode", "sph", "--density", f"900\nshell touch {MARK}", "--viscosity", "1e-6"],
    ["viscometer", "sph", "--density", "900", "--viscosity", "${x}", "--export", "ex"],
    ["viscometer", "dpd", "--fluid", f"water\nshell touch {MARK}", "--export", "ex"],
], ids=["encode_density", "viscometer_viscosity", "viscometer_fluid"])
def test_cli_subprocess_hostile_fluid_arguments(argv, sandbox):
    line, proc = _subprocess(*argv)
    assert proc.stdout == "" and not (sandbox / "ex").exists()


def test_cli_ideal_dpd_fluid_is_accepted_and_exported(capsys, sandbox):
    f = _params(sandbox.parent / "ideal.toml", "a = 0\ngamma = 4.5\ndensity = 3\n")
    # an ideal fluid's sound speed is sqrt(kT/m) = 1: a slower image speed keeps the cell's Mach below 0.3
    _cli(capsys, "viscometer", "dpd", "--params", f, "--wall-speed", "0.5", "--export", sandbox.parent / "ex", code=0)
    deck = (sandbox.parent / "ex" / "in.lammps").read_text()
    assert re.search(r"^pair_coeff 1 1 0 4\.5$", deck, re.M), deck


def test_cli_export_keeps_a_users_deck_unless_forced(capsys, sandbox):
    line = _cli(capsys, "viscometer", "sph", "--fluid", "oil", "--export", sandbox)
    assert "in.lammps" in line and "--force" in line
    # --force replaces it (the sandbox checksum would then fail, so force into a copy)
    other = sandbox.parent / "other"
    other.mkdir()
    (other / "in.lammps").write_text("# mine\n")
    _cli(capsys, "viscometer", "sph", "--fluid", "oil", "--export", other, "--force", code=0)
    assert (other / "in.lammps").read_text().startswith("# SPH Couette viscometer")


def test_cli_export_never_follows_a_symlink(capsys, sandbox):
    ex = sandbox.parent / "ex"
    ex.mkdir()
    (ex / "in.lammps").symlink_to(sandbox / "notes.txt")
    for force in ([], ["--force"]):
        line = _cli(capsys, "viscometer", "sph", "--fluid", "oil", "--export", ex, *force)
        assert "symlink" in line
    assert (ex / "in.lammps").is_symlink()


def test_cli_out_keeps_earlier_results(capsys, sandbox):
    out = sandbox.parent / "res"
    out.mkdir()
    (out / "viscometer.h5").write_text("earlier result")
    line = _cli(capsys, "viscometer", "sph", "--fluid", "oil", "--out", out, "--quiet")
    assert "--force" in line and (out / "viscometer.h5").read_text() == "earlier result"
    assert sorted(p.name for p in out.iterdir()) == ["viscometer.h5"]


def test_cli_out_never_replaces_an_input(capsys, sandbox):
    d = sandbox.parent / "inputs"
    d.mkdir()
    params = _params(d / "viscometer.h5", "".join(f"{k} = {v}\n" for k, v in GOOD_SPH.items()))
    line = _cli(capsys, "viscometer", "sph", "--params", params, "--out", d, "--force", "--quiet")
    assert "input" in line and params.read_text().startswith("density")


def test_cli_numpy_warnings_are_reported_once_in_words(capsys, monkeypatch):
    import multiscale.cli as cli

    def noisy(args):
        for _ in range(5):
            np.log(np.zeros(3))
        return 0

    monkeypatch.setattr(cli, "_cmd_frameworks", noisy)
    rc = main(["frameworks"])
    err = capsys.readouterr().err
    assert rc == 0 and "RuntimeWarning" not in err
    (line,) = err.strip().splitlines()
    assert line.startswith("multiscale: warning: a numerical step produced") and "5 times" in line


# ------------------------------------------------------------------------ relative paths, real runs

def test_relative_workdir_and_out_run_for_real(sandbox):
    enc = ms.generic("oil", framework="sph")
    res = Viscometer(enc, workdir="rel_work", adaptive=False, duration=0.15).run(out="rel_out", plot=False)
    assert Path(res.output) == sandbox / "rel_out" / "viscometer.h5" and Path(res.output).exists()
    assert (sandbox / "rel_work" / "replica_0" / "log.lammps").exists()
    assert len(res.t) > 5 and math.isfinite(res.nu_fit)
    text = repr(res)
    assert "\n" not in text and len(text) < 400 and "nu_fit" in text and res.deck[:40] not in text


def test_run_deck_with_a_relative_workdir(sandbox):
    sc = _tiny_scene()
    res = engine.run_deck(sc.render(), "relative_run")
    assert res.workdir == sandbox / "relative_run" and (sandbox / "relative_run" / "log.lammps").exists()


def test_ideal_dpd_fluid_pressure_is_rho_kT(sandbox):
    """a = 0: LAMMPS' measured pressure is the ideal-gas rho kT (the random and dissipative virials average to 0).

    With a = 25 the same box gives rho kT + 0.101 a rho^2 = 25.7 (Groot-Warren), so this can fail.
    """
    from multiscale.frameworks.dpd_viscometer import build_equilibrium

    enc = ms.generic(None, framework="dpd", params={"a": 0, "gamma": 4.5, "density": 3})
    st = build_equilibrium(enc, duration=200.0, replicas=1, box=5.0)
    scene = st.scene_for(st.seeds[0])
    for part in scene.outputs:   # thermo every 10 steps: ~500 samples, the mean known to ~1 %
        part.lines = [("thermo 10" if line.startswith("thermo ") else line) for line in part.lines]
    res = engine.run_deck(scene.render(), sandbox.parent / "ideal", files=scene.files)
    sample = res.thermo[-1]
    assert len(sample) > 400
    pressure, temperature = float(np.mean(sample["Press"])), float(np.mean(sample["Temp"]))
    # measured P / (rho T) = 0.99-1.00; an a = 25 fluid in the same box gives 7.9
    assert pressure == pytest.approx(3.0 * temperature, rel=0.03)
    # measured 1.03 at the planner's dt = 0.04 tau (the known velocity-Verlet DPD temperature excess)
    assert temperature == pytest.approx(1.0, rel=0.05)
