"""Faults lose nothing: SIGINT/SIGTERM/SIGKILL mid-run, reproducibility, files parsed as data, argv launchers.

* SIGINT (and SIGTERM) sent to ``python -m multiscale viscometer ... --out DIR``
  mid-run: the run stops cleanly, exits non-zero without a traceback, says
  where the partial data went, and ``viscometer.interrupted.h5`` opens with
  the profiles recorded so far; the temporary LAMMPS directory is removed.
* SIGKILL mid-run or at the end: no HDF5 file under a final name is ever
  truncated (atomic writes); only hidden ``.part`` files may stay behind.
* The same seed gives bit-identical serial profiles.
* Parameter files are data: a code-like string is rejected as a bad value
  and never evaluated.
* Launchers are argv lists, never shell strings.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import multiscale as ms
from multiscale import engine
from multiscale.cli import main
from multiscale.viscometer import Viscometer

ROOT = Path(__file__).resolve().parents[1]

# ~10 s of LAMMPS: the adaptive stop is disabled by an unreachable tolerance
LONG_RUN = ["viscometer", "sph", "--fluid", "oil", "--duration", "3", "--tolerance", "1e-9", "--quiet"]


def _start(argv, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(scratch), PYTHONUNBUFFERED="1")
    env.pop("MULTISCALE_DEBUG", None)
    # The CLI keeps an inherited "SIGINT ignored", as POSIX programs do (nohup; a script's `cmd &` without job
    # control ignores SIGINT in cmd), and Python then installs no Ctrl-C handler.  A suite started that way
    # passed that to the child, which ran to the end after the signal (SIGTERM unaffected).  The child is
    # given the handler an interactive shell gives, then runs the CLI as `python -m multiscale` would.
    launcher = ("import signal, runpy, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "sys.argv = ['multiscale', *sys.argv[1:]]; runpy.run_module('multiscale', run_name='__main__')")
    proc = subprocess.Popen([sys.executable, "-c", launcher, *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()      # the plan is printed before LAMMPS starts
    assert line.startswith("plan: "), (line, proc.stderr.read() if proc.poll() is not None else "")
    return proc, scratch


def _final_h5(out: Path):
    return sorted(p for p in out.glob("*.h5") if not p.name.startswith(".")) if out.exists() else []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_mid_run_saves_the_partial_profiles(sig, tmp_path):
    out = tmp_path / "out"
    proc, scratch = _start([*LONG_RUN, "--out", str(out)], tmp_path)
    # signal once the shear stage has written profiles (not after a fixed sleep: a child that is still
    # importing or thermalising is a different test), then a little later so a few frames exist
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and proc.poll() is None and not any(
            p.stat().st_size > 0 for p in scratch.glob("*/replica_0/profile.dat")):
        time.sleep(0.05)
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before the signal: make LONG_RUN longer"
    t_signal = time.monotonic() - t0
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)   # the process ends by itself (TimeoutExpired otherwise)
    assert proc.returncode == 130, (proc.returncode, stderr, f"signal at {t_signal:.1f} s, ended at "
                                    f"{time.monotonic() - t0:.1f} s", stdout[-500:])
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert lines[0] == "multiscale: interrupted"
    partial = out / "viscometer.interrupted.h5"
    assert lines[1] == f"multiscale: partial data kept in {partial}"
    assert not (out / "viscometer.h5").exists()
    with h5py.File(partial, "r") as f:
        res = f["result"].attrs
        assert res["status"] == "interrupted" and not res["converged"]
        assert 0 < int(res["n_steps"]) < int(f["plan"].attrs["steps"]), "the signal did not stop the run early"
        u = f["profiles/u_star"][()]
        assert u.ndim == 2 and u.shape[0] >= 5 and np.isfinite(u).all()
        assert len(f["profiles/t"][()]) == u.shape[0]
        assert "interrupted after" in res["notes"]
    assert list(scratch.iterdir()) == [], "the temporary LAMMPS directory was left behind"


@pytest.mark.parametrize("when", ["mid_run", "at_the_end"])
def test_sigkill_never_leaves_a_corrupt_hdf5(when, tmp_path):
    out = tmp_path / "out"
    if when == "mid_run":
        proc, _ = _start([*LONG_RUN, "--out", str(out)], tmp_path)
        time.sleep(2.5)
    else:   # a short run, killed around the moment it writes its results
        proc, _ = _start(["viscometer", "sph", "--fluid", "oil", "--quiet", "--out", str(out)], tmp_path)
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not any(out.glob(".viscometer*")) \
                and not _final_h5(out):
            time.sleep(0.005)
    proc.kill()
    proc.wait(timeout=30)
    proc.stdout.close()
    proc.stderr.close()
    for path in _final_h5(out):        # whatever carries a final name is complete
        with h5py.File(path, "r") as f:
            assert f["result"].attrs["status"] in ("completed", "interrupted", "unstable")
            assert f["profiles/u_star"].shape[0] > 0
            assert "provenance" in f
    if when == "mid_run":
        assert _final_h5(out) == []


def test_same_seed_gives_bit_identical_serial_profiles(tmp_path):
    enc = ms.generic("oil", framework="sph")
    runs = []
    for k in range(2):
        res = Viscometer(enc, seed=7, adaptive=False, duration=0.15).run(out=tmp_path / f"run{k}", plot=False)
        with h5py.File(res.output, "r") as f:
            runs.append({key: f[f"profiles/{key}"][()] for key in ("t", "y_star", "u_star", "density")})
    for key in runs[0]:
        a, b = runs[0][key], runs[1][key]
        assert a.shape == b.shape and a.shape[0] > 0
        assert a.tobytes() == b.tobytes(), f"{key} differs between two runs with the same seed"


def test_parameter_files_are_data_never_code(tmp_path, capsys):
    marker = tmp_path / "pwned"
    code = f"__import__('os').system('touch {marker}')"
    toml = tmp_path / "evil.toml"
    toml.write_text(f'density = 918\nc0 = "{code}"\nq1 = 30\nspacing = 5e-5\n')
    json_file = tmp_path / "evil.json"
    json_file.write_text('{"density": 918, "c0": 0.2, "q1": "%s", "spacing": 5e-5}' % code.replace("'", "\\u0027"))
    key_file = tmp_path / "evil_key.toml"
    key_file.write_text(f'density = 918\nc0 = 0.2\nq1 = 30\nspacing = 5e-5\n"{code}" = 1\n')
    for f, what in ((toml, "c0"), (json_file, "q1"), (key_file, "unknown sph parameter")):
        out = tmp_path / "out"
        rc = main(["viscometer", "sph", "--params", str(f), "--out", str(out), "--quiet"])
        err = capsys.readouterr().err
        assert rc == 2, err
        assert what in err and "__import__" in err          # rejected as a bad value, quoted back
        assert len(err.strip().splitlines()) == 1
        assert not out.exists()
    assert not marker.exists(), "a parameter file was evaluated"


def test_launchers_are_argv_lists(monkeypatch, tmp_path):
    mpi = engine.mpiexec_command(3)
    assert isinstance(mpi, list) and all(isinstance(a, str) for a in mpi) and mpi[-2:] == ["-n", "3"]
    lmp = engine.lmp_command()
    assert isinstance(lmp, list) and all(isinstance(a, str) for a in lmp) and Path(lmp[0]).exists()
    with pytest.raises((TypeError, ValueError)):
        engine.mpiexec_command("2; touch /tmp/x")       # never pasted into a shell line

    seen = {}

    class FakeProc:
        returncode = 0

        def poll(self):
            return 0

        def kill(self):
            pass

        def wait(self):
            return 0

    def fake_popen(argv, **kw):
        seen["argv"], seen["kw"] = argv, kw
        return FakeProc()

    monkeypatch.setattr(engine.runner.subprocess, "Popen", fake_popen)
    engine.run_deck("units lj\n", tmp_path, np=2, check=False)
    argv = seen["argv"]
    assert isinstance(argv, list) and all(isinstance(a, str) for a in argv)
    assert argv[:3] == engine.mpiexec_command(2) and "-in" in argv
    assert not seen["kw"].get("shell", False)


def test_interrupt_in_process_keeps_partial_data(tmp_path, monkeypatch):
    """The API path: a KeyboardInterrupt mid-run carries the partial result and its file."""
    from multiscale.viscometer import runner as vmod

    calls = {"n": 0}
    real = vmod.Watchdog.__call__

    def interrupting(self, lmp, step):
        real(self, lmp, step)
        calls["n"] += 1
        if calls["n"] == 120:          # after ~6000 steps: in the shear stage
            raise KeyboardInterrupt

    monkeypatch.setattr(vmod.Watchdog, "__call__", interrupting)
    visc = Viscometer(ms.generic("oil", framework="sph"), adaptive=False, duration=2)
    with pytest.raises(KeyboardInterrupt) as info:
        visc.run(out=tmp_path / "out", plot=False)
    part = info.value.partial_result
    assert part.status == "interrupted" and part.n_steps >= 119 * 50 and len(part.t) > 0
    assert info.value.partial_output == str(tmp_path / "out" / "viscometer.interrupted.h5")
    back = ms.ViscometerResult.load(info.value.partial_output)    # a result object, the same numbers
    assert back.status == "interrupted" and back.n_steps == part.n_steps
    assert np.array_equal(back.u_star, part.u_star) and back.solution is part.solution
