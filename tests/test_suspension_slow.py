"""Physics of the mixed scenes (issue 15), measured: run with ``pytest --slow -m slow tests/test_suspension_slow.py``.

Numbers of the full acceptance runs are in ``docs/suspensions.md``
(``benchmarks/suspension_runs.py``); these are the shorter checks that guard them.
"""

from __future__ import annotations

import numpy as np
import pytest

import multiscale as ms
from multiscale._paths import data_dir
from multiscale.suspension import rheology
from multiscale.viscometer import Viscometer

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def enc():
    """Oil in the 20-spacing cell (resolution given: the suspension cell is not resized)."""
    return ms.generic("oil", framework="sph", resolution=20)


def test_a_disk_moves_as_a_free_disk_in_shear(enc):
    """Free disk in simple shear: spin -gamma_dot/2, speed of the local fluid (measured 0.86-0.90 and 0.98-1.01)."""
    r = Viscometer(enc, solid_fraction=0.049, configurations=2, adaptive=False).run(plot=False)
    assert abs(r.extra["speed_ratio"] - 1) < 0.05
    assert abs(r.extra["spin_ratio"] - 1) < 0.2


def test_dilute_disks_raise_the_viscosity_with_an_einstein_like_slope(enc):
    """Two fractions, two configurations, 48 x 20 cell: [eta] within 25 % of 2 (full series: 2.35 +- 0.05)."""
    phi, eta, err = [], [], []
    for f in (0.0245, 0.049):
        r = Viscometer(enc, solid_fraction=f, configurations=2, length_ratio=2.4, adaptive=False).run(plot=False)
        phi.append(r.extra["solid_fraction"])
        eta.append(r.extra["relative_viscosity"])
        err.append(r.extra["relative_viscosity_err"])
    fit = rheology.intrinsic_viscosity(phi, eta, err)
    assert abs(fit["slope"] / rheology.intrinsic(2) - 1) < 0.25, fit


def test_a_flat_stl_wall_gives_the_flat_wall_viscosity(enc):
    plain = Viscometer(enc, adaptive=False).run(plot=False)
    for name in ("flat.stl", "flat_binary.stl"):
        r = Viscometer(enc, adaptive=False, wall_mesh=str(data_dir() / "meshes" / name)).run(plot=False)
        assert abs(r.nu_fit / plain.nu_fit - 1) < 0.02
        assert abs(r.extra["nu_stress"] / plain.extra["nu_stress"] - 1) < 0.02


def test_a_corrugated_stl_wall_runs_and_slows_the_fluid_near_it(enc):
    r = Viscometer(enc, adaptive=False, wall_mesh=str(data_dir() / "meshes" / "corrugated.stl")).run(plot=False)
    assert r.status == "completed" and np.isfinite(r.nu_fit)
    late = r.u_star[int(0.7 * len(r.u_star)):].mean(axis=0)
    assert np.all(np.diff(late[np.argsort(r.y_star)]) < 0.02)   # still a monotone shear profile


def test_the_suspension_is_newtonian_over_a_fourfold_shear_rate(enc):
    rates, stress = [], []
    for U0 in (5e-4, 2e-3):
        e = ms.generic("oil", framework="sph", wall_speed=U0, resolution=20)
        r = Viscometer(e, wall_speed=U0, solid_fraction=0.098, configurations=2, adaptive=False).run(plot=False)
        rates.append(U0 / 1e-3)
        stress.append(r.extra["nu_effective"] * U0 / 1e-3)
    pl = rheology.power_law(rates, stress)
    assert abs(pl["n"] - 1) < 0.03, pl["verdict"]


def test_a_sphere_in_the_3d_cell_turns_moves_and_thickens_as_einstein_says():
    """One sphere (57 particles, R_h = 2.74 h) in the 3D series' cell (h = d/16, 16 x 17 x 14), one configuration.

    Independent references: a free sphere in simple shear spins at -gamma_dot/2 about the vorticity axis
    and moves with the local fluid, U0 y/d (Jeffery 1922); a dilute suspension's eta_r - 1 = 2.5 phi
    (Einstein 1906/1911).  Measured in this cell over three configurations (docs/suspensions.md): spin
    0.937 +- 0.011, speed 0.990, (eta_r - 1)/phi = 2.36; asserted: spin within 0.8-1.05 (the walls,
    d/R_h = 5.85, slow it), speed within 5 %, (eta_r - 1)/phi within 25 % of 2.5.
    """
    e3 = ms.generic("oil", framework="sph", dimension=3, resolution=16)
    r = Viscometer(e3, solid_fraction=0.025, configurations=1, length_ratio=1.0, depth_layers=14,
                   adaptive=False).run(plot=False)
    x = r.extra
    assert x["n_bodies"] == 1 and x["solid_fraction"] == pytest.approx(0.02394, rel=1e-3)
    assert abs(x["speed_ratio"] - 1) < 0.05, x["speed_ratio"]
    assert 0.8 < x["spin_ratio"] < 1.05, x["spin_ratio"]
    slope = (x["relative_viscosity"] - 1) / x["solid_fraction"]
    assert abs(slope / rheology.intrinsic(3) - 1) < 0.25, slope
