"""Shared check of the exported decks: plain ``lmp`` on the exported deck reproduces the in-process run."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from multiscale import engine
from multiscale.lammps_files import read_ave_chunk


def run_plain_lmp(deck: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run *deck* with the plain ``lmp`` executable in its own folder (no Python, no multiscale)."""
    argv = engine.lmp_command() + ["-in", deck.name, "-log", "log.lammps", "-screen", "none"]
    return subprocess.run(argv, cwd=deck.parent, env=engine.subprocess_env(), capture_output=True, timeout=timeout)


def assert_export_reproduces_run(visc, export_dir: Path) -> None:
    """Run *visc* in process (it must have a ``workdir``), export its deck to *export_dir*, run that with
    plain ``lmp``: the same binary, deck and seed, serial, must give the same profiles (the chunked
    in-process run, and the random forces of thermal fluids, repeat)."""
    assert visc.workdir is not None, "give the Viscometer a workdir: its profiles are compared"
    visc.run()
    deck = visc.export(export_dir)
    proc = run_plain_lmp(deck)
    assert proc.returncode == 0, proc.stderr
    a = read_ave_chunk(Path(visc.workdir) / "replica_0" / "profile.dat")
    b = read_ave_chunk(deck.parent / "profile.dat")
    np.testing.assert_array_equal(a["steps"], b["steps"])
    np.testing.assert_allclose(a["data"], b["data"], rtol=1e-9, atol=1e-15)
