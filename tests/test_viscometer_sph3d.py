"""The 3D SPH Couette cell and the seed-table4 cell: geometry built by LAMMPS, presets, refusals, runs."""

import json
import subprocess
import sys

import numpy as np
import pytest

import multiscale as ms
from multiscale.engine.mpi import new_instance
from multiscale.errors import ParameterError
from multiscale.frameworks import sph_viscometer as sv
from multiscale.viscometer import Viscometer


def _positions(setup):
    """Build the cell in LAMMPS (no time step) and return positions and types."""
    deck = setup.scene_for(1).render()
    head = deck.split("\nrun ")[0].split("\nreset_timestep")[0]
    lmp = new_instance()
    try:
        for line in head.splitlines():
            if line.strip() and not line.lstrip().startswith("#") and not line.startswith("run"):
                lmp.command(line)
        n = lmp.get_natoms()
        x = np.array(lmp.numpy.extract_atom("x")[:n])
        t = np.array(lmp.numpy.extract_atom("type")[:n])
        box = lmp.extract_box()
    finally:
        lmp.close()
    return x, t, box


def _enc3d(nu=2e-5, **kw):
    return ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=nu), framework="sph", dimension=3, **kw)


def test_3d_cell_geometry_interlocks_four_wall_particles(tmp_path):
    enc = _enc3d(resolution=8)
    st = Viscometer(enc, workdir=tmp_path).setup
    x, t, box = _positions(st)
    h = enc.params["spacing"]
    nx, ny, nz = st.info["nx"], st.info["ny"], st.info["nz"]
    assert nz == 6 and st.n_particles == nx * ny * nz + 2 * nx * nz
    assert (t == 1).sum() == nx * ny * nz and (t == 2).sum() == nx * nz and (t == 3).sum() == nx * nz
    fluid, bottom = x[t == 1], x[t == 2]
    first = fluid[np.isclose(fluid[:, 1], 0.0, atol=1e-3 * h)]
    assert len(first) == nx * nz
    # every first-row particle touches exactly four wall particles at sqrt(3)/2 h (periodic x and z)
    L = np.array([box[1][0] - box[0][0], 0.0, box[1][2] - box[0][2]])
    d = first[:, None, :] - bottom[None, :, :]
    d -= np.round(d / np.where(L > 0, L, 1.0)) * L
    r = np.linalg.norm(d, axis=2)
    near = np.isclose(r, np.sqrt(3) / 2 * h, rtol=1e-6)
    assert np.all(near.sum(axis=1) == 4)
    assert r.min() == pytest.approx(np.sqrt(3) / 2 * h, rel=1e-6)
    # the equilibrium contact uses that geometry: 4 contacts, cos = 1/sqrt(3)
    ct = sv.contact(h, 1000.0, 0.2, 1e5, 0.02, dimension=3)
    assert ct["distance"] == pytest.approx(np.sqrt(3) / 2 * h)
    assert ct["force"] == pytest.approx(ct["pressure"] * h * h / (4 / np.sqrt(3)))


def test_seed_table4_cell_is_the_reports_cell():
    enc = ms.registry.get("sph").preset_encoding("seed-table4")
    assert enc.numerics["dimension"] == 3 and enc.params["q1"] == 50 and enc.params["c0"] == 0.2
    h = enc.params["spacing"]
    assert h == pytest.approx(1e-5) and enc.params["kernel_radius"] == pytest.approx(0.75e-5)
    st = Viscometer(enc, preset="seed-table4", max_wall_time=1e6).setup   # a cell of ~15 h: built, not run
    assert st.info["nz"] == 1 and st.info["wall_packing"] == "square"
    assert st.n_particles == 101 * 100 + 2 * 100
    deck = st.scene_for(1).render()
    assert "dimension 3" in deck and "set group fluid diameter 1.5e-05" in deck   # pair support 1.5 h
    # the short support makes the artificial-viscosity limit bind, not the viscous one
    assert st.plan.limiting == "artificial_viscosity"


def test_3d_presets_and_refusals():
    assert sv.preset("quick", 3)["resolution"] == 16 and sv.preset("quick", 3)["depth_layers"] == 6
    assert sv.preset("quick")["resolution"] == 20 and "depth_layers" not in sv.preset("quick")
    enc = _enc3d(resolution=8)
    for bad in ({"wall_packing": "hexagonal"}, {"stop": "never"}, {"depth_layers": 0}, {"equilibration": -1.0}):
        with pytest.raises(ParameterError):
            Viscometer(enc, **bad)


@pytest.mark.slow
def test_3d_quick_closed_loop_and_mpi():
    """3D quick cell: nu_fit within 5 % of the target, and 2 MPI ranks give the serial answer to 1 %."""
    nu = 3e-5
    proc = subprocess.run([sys.executable, "-m", "multiscale", "viscometer", "sph", "--dimension", "3", "--density",
                           "1000", "--viscosity", f"{nu}", "--preset", "quick", "--json"],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    serial = json.loads(proc.stdout)
    assert serial["converged"] and abs(serial["nu_fit"] / nu - 1) < 0.05, serial["nu_fit"]
    mpi = Viscometer(_enc3d(nu), np=2).run()
    assert abs(mpi.nu_fit / serial["nu_fit"] - 1) < 0.01, (mpi.nu_fit, serial["nu_fit"])


def test_cli_seed_table4_needs_no_fluid_and_exports_the_pseudo3d_deck(tmp_path):
    # running it here is refused up front (~69 h predicted at the report's resolution), nothing written
    refused = subprocess.run([sys.executable, "-m", "multiscale", "viscometer", "sph", "--preset", "seed-table4",
                              "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "--max-wall-time" in refused.stderr and not (tmp_path / "run").exists()
    # writing its deck for a cluster costs nothing here: not refused for the time the deck would take, and the
    # plan it prints still predicts it; an explicit --max-wall-time still holds
    proc = subprocess.run([sys.executable, "-m", "multiscale", "viscometer", "sph", "--preset", "seed-table4",
                           "--export", str(tmp_path / "deck")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.split("predicted ")[1].split(" s")[0]) > 7200, proc.stdout
    held = subprocess.run([sys.executable, "-m", "multiscale", "viscometer", "sph", "--preset", "seed-table4",
                           "--max-wall-time", "100", "--export", str(tmp_path / "d3")], capture_output=True, text=True,
                          timeout=300)
    assert held.returncode == 2 and "--max-wall-time 100" in held.stderr and not (tmp_path / "d3").exists()
    deck = (tmp_path / "deck" / "in.lammps").read_text()
    assert "dimension 3" in deck and "lattice sc 1e-05" in deck and "artificial_viscosity" in deck
    bad = subprocess.run([sys.executable, "-m", "multiscale", "viscometer", "sph", "--preset", "seed-table4",
                          "--stop", "never", "--export", str(tmp_path / "d2")], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "--stop" in bad.stderr
