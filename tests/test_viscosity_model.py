"""The calibrated SPH viscosity model: fits recover known surfaces, inversions invert, the shipped file is its fit."""

import json
import math

import numpy as np
import pytest

from multiscale import viscosity_model as vm
from multiscale._paths import data_dir
from multiscale.errors import ParameterError

D = 1e-3


def _design(n=16):
    """The 3D calibration's shape: q1 and c0 one at a time around (10, 0.2), two h levels, q1 at a second c0."""
    pts = [(10, 0.2, D / n), (5, 0.2, D / n), (20, 0.2, D / n), (10, 0.1, D / n), (10, 0.4, D / n),
           (10, 0.8, D / n), (10, 0.2, D / 12), (10, 0.2, D / 20), (5, 0.545, D / n), (20, 0.545, D / n)]
    return [{"q1": float(q), "c0": float(c), "spacing": float(h)} for q, c, h in pts]


def _surface(g, c_ref=0.25, s_ref=0.6):
    def nu(q1, c0, h, gap=D):
        x, z = math.log(c0 / c_ref), math.log(q1 * h / gap / s_ref)
        return q1 * c0 * h * math.exp(g[0] + g[1] * x + g[2] * x * x + g[3] * z + g[4] * z * z)
    return nu


def test_linear_data_choose_the_linear_model_and_recover_C():
    rows = [{**r, "nu": 0.1527 * r["q1"] * r["c0"] * r["spacing"]} for r in _design()]
    m = vm.fit(rows, dimension=3)
    assert m["form"] == "linear" and m["C"] == pytest.approx(0.1527, rel=1e-12)
    assert m["residuals"]["rms"] < 1e-12


def test_local_fit_recovers_a_known_surface_and_inverts_it():
    g = [math.log(0.153), 0.009, 0.008, 0.055, -0.022]
    truth = _surface(g)
    rows = [{**r, "nu": truth(r["q1"], r["c0"], r["spacing"])} for r in _design()]
    m = vm.fit(rows, dimension=3, force="local")
    assert m["form"] == "local" and m["residuals"]["rms"] < 1e-10
    # the surface is re-expressed about the design's own centre: compare predictions, not coefficients
    for q1, c0, h in ((7.0, 0.3, D / 16), (12.0, 0.5, D / 14), (15.0, 0.15, D / 18)):
        assert vm.predict(m, q1, c0, h) == pytest.approx(truth(q1, c0, h), rel=1e-9)
        nu = truth(q1, c0, h)
        assert vm.invert_q1(m, nu, c0, h) == pytest.approx(q1, rel=1e-9)
        assert vm.invert_c0(m, nu, q1, h) == pytest.approx(c0, rel=1e-9)
    # the knobs' slopes (multiscale validate) are the surface's log-derivatives: against central differences
    q1, c0, h, e = 8.0, 0.3, D / 16, 1e-6
    sl = vm.log_slopes(m, q1, c0, h)
    fd_q = (math.log(vm.predict(m, q1 * (1 + e), c0, h)) - math.log(vm.predict(m, q1 * (1 - e), c0, h))) / (2 * e)
    fd_c = (math.log(vm.predict(m, q1, c0 * (1 + e), h)) - math.log(vm.predict(m, q1, c0 * (1 - e), h))) / (2 * e)
    assert sl["q1"] == pytest.approx(fd_q, abs=1e-6) and sl["c0"] == pytest.approx(fd_c, abs=1e-6)
    assert abs(sl["q1"] - 1) > 0.01                      # this surface is not linear in q1
    # only s = q1 h / d enters: twice the gap at twice the spacing is the same fluid state
    assert vm.predict(m, 10.0, 0.3, 2 * D / 16, gap=2 * D) == pytest.approx(2 * vm.predict(m, 10.0, 0.3, D / 16),
                                                                             rel=1e-12)
    # the linear model's prediction ignores the gap; the local one reads it
    assert vm.predict(m, 10.0, 0.3, D / 16, gap=2 * D) != pytest.approx(vm.predict(m, 10.0, 0.3, D / 16), rel=1e-3)


def test_local_surface_is_held_at_its_edge_outside_the_calibrated_range():
    g = [math.log(0.153), 0.0, 0.05, 0.05, 0.1]     # a quadratic that would run away if extrapolated
    truth = _surface(g)
    m = vm.fit([{**r, "nu": truth(r["q1"], r["c0"], r["spacing"])} for r in _design()], force="local")
    z_hi = m["local"]["z_range"][1]
    q_edge = m["local"]["s_ref"] * math.exp(z_hi) * 16        # s at the edge, h = d/16
    G_edge = vm.predict(m, q_edge, 0.2, D / 16) / (q_edge * 0.2 * D / 16)
    far = 8 * q_edge
    assert vm.predict(m, far, 0.2, D / 16) / (far * 0.2 * D / 16) == pytest.approx(G_edge, rel=1e-12)


def test_local_fit_needs_three_levels_of_c0_and_of_s():
    rows = [{"q1": q, "c0": 0.2, "spacing": D / 16, "nu": 0.15 * q * 0.2 * D / 16} for q in (5.0, 10.0, 20.0, 40.0)]
    rows += [{"q1": 10.0, "c0": c, "spacing": D / 16, "nu": 0.15 * 10 * c * D / 16} for c in (0.1, 0.4)]
    with pytest.raises(ParameterError, match="3 levels"):
        vm.fit(rows[:4] + rows[4:5], force="local")


@pytest.mark.parametrize("dimension", ["2", "3"])
def test_the_shipped_model_is_the_fit_of_its_own_points(dimension):
    """Refitting the points stored in data/sph_viscosity_model.json with the stored form gives the stored
    model: the file cannot drift from the measurements it cites."""
    entry = json.loads((data_dir() / "sph_viscosity_model.json").read_text())["by_dimension"][dimension]
    rows = [{k: p[k] for k in ("q1", "c0", "spacing", "nu") if k in p} | ({"gap": p["gap"]} if "gap" in p else {})
            for p in entry["points"]]
    again = vm.fit(rows, dimension=int(dimension), force=entry.get("form", "linear"))
    assert again["C"] == pytest.approx(entry["C"], rel=1e-9)
    for p in entry["points"]:
        assert vm.predict(entry, p["q1"], p["c0"], p["spacing"], p.get("gap")) == pytest.approx(p["predicted"],
                                                                                               rel=1e-9)
    assert entry["residuals"]["rms"] == pytest.approx(
        float(np.sqrt(np.mean([p["relative_residual"] ** 2 for p in entry["points"]]))), rel=1e-9)


def test_global_form_is_the_linear_fit_of_a_local_surface():
    """A local surface is held at its edge outside its box; global_form gives the linear fit of the same points
    (what the layered SPH layer, far below the 2D box, encodes with); a linear model passes through."""
    from multiscale.frameworks.sph import viscosity_model

    local = viscosity_model(2)
    assert local["form"] == "local"
    g = vm.global_form(local)
    assert g["form"] == "linear" and "local" not in g
    C = local["alternatives"]["linear"]["C"]
    assert vm.predict(g, 1.5, 0.0622, 5e-5) == pytest.approx(C * 1.5 * 0.0622 * 5e-5, rel=1e-12)
    # inside the box the two agree to the linear fit's residual; far below it they part
    assert vm.predict(g, 10, 0.2, 5e-5) / vm.predict(local, 10, 0.2, 5e-5) == pytest.approx(1, abs=0.03)
    assert vm.global_form(g) is g
