"""The LAMMPS adapter, run for real on small decks."""

import os
import subprocess
import sys

import numpy as np
import pytest

from multiscale import engine
from multiscale.errors import LammpsError, StyleMissingError

LJ_DECK = """
units lj
atom_style atomic
lattice fcc 0.8442
region box block 0 5 0 5 0 5
create_box 1 box
create_atoms 1 box
mass 1 1.0
velocity all create 1.0 87287 loop geom
pair_style lj/cut 2.5
pair_coeff 1 1 1.0 1.0 2.5
fix 1 all nve
thermo 50
run 300
"""


def test_mpi_library_found_without_env():
    libdir = engine.mpi_library_dir()
    assert libdir is not None and (libdir / "libmpi.so.12").exists()
    # a fresh interpreter with no loader path set by hand starts the engine
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    code = "from multiscale import engine; print(engine.lammps_info()['version'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 20250722


def test_lammps_info_lists_needed_packages():
    info = engine.lammps_info()
    assert info["version"] >= 20250722
    for pkg in ("MACHDYN", "DPD-BASIC", "EXTRA-PAIR"):
        assert pkg in info["packages"]


def test_inprocess_run_parses_thermo_and_conserves_energy(tmp_path):
    res = engine.run_deck(LJ_DECK, tmp_path / "a")
    (th,) = res.thermo
    assert list(th.Step) == [0, 50, 100, 150, 200, 250, 300]
    # NVE with dt=0.005: total energy drift tiny compared with its kinetic part
    assert abs(th.TotEng[-1] - th.TotEng[0]) < 2e-3 * abs(th.TotEng[0])
    # an LJ fcc crystal at rho=0.8442 starts at the known lattice energy
    assert th.E_pair[0] == pytest.approx(-6.7733681, abs=1e-6)


def test_chunked_run_equals_one_run(tmp_path):
    a = engine.run_deck(LJ_DECK, tmp_path / "a")
    b = engine.run_deck(LJ_DECK, tmp_path / "b", chunk=70, on_chunk=lambda lmp, step: None)
    assert len(b.thermo) == 1
    np.testing.assert_allclose(a.thermo[0].TotEng, b.thermo[0].TotEng, rtol=1e-10)


def test_mpi_two_ranks_same_thermo(tmp_path):
    a = engine.run_deck(LJ_DECK, tmp_path / "a")
    b = engine.run_deck(LJ_DECK, tmp_path / "b", np=2)
    assert "2 MPI tasks" in b.log or "with 2 MPI" in b.log
    # domain decomposition changes summation order only: chaotic growth stays small over 300 steps
    np.testing.assert_allclose(a.thermo[0].E_pair, b.thermo[0].E_pair, rtol=1e-5)


def test_unknown_style_refused_before_running(tmp_path):
    deck = LJ_DECK.replace("pair_style lj/cut 2.5", "pair_style lj/nosuchstyle 2.5")
    with pytest.raises(StyleMissingError, match="lj/nosuchstyle"):
        engine.run_deck(deck, tmp_path)
    assert not (tmp_path / "log.lammps").exists()


def test_lammps_error_names_the_command(tmp_path):
    deck = LJ_DECK.replace("fix 1 all nve", "fix 1 all nve extra_bogus_arg")
    with pytest.raises(LammpsError) as info:
        engine.run_deck(deck, tmp_path, check=False)
    assert info.value.command == "fix 1 all nve extra_bogus_arg"
    assert "ERROR" in info.value.lammps_message


def test_styles_in_deck_sees_hybrid_substyles():
    deck = "atom_style smd\npair_style hybrid/overlay smd/ulsph *DENSITY_CONTINUITY smd/hertz 1.0\nfix 1 all nve\n"
    assert engine.styles_in_deck(deck) == [("atom", "smd"), ("pair", "hybrid/overlay"), ("pair", "smd/ulsph"),
                                          ("pair", "smd/hertz"), ("fix", "nve")]


def test_plain_lmp_runs_exported_deck_outside_repo(tmp_path):
    (tmp_path / "in.lammps").write_text(LJ_DECK)
    argv = engine.lmp_command() + ["-in", "in.lammps", "-log", "log.lammps", "-screen", "none"]
    proc = subprocess.run(argv, cwd=tmp_path, env=engine.subprocess_env(), capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    th = engine.parse_thermo((tmp_path / "log.lammps").read_text())[0]
    assert th.Step[-1] == 300
