"""The layered (SPH + DPD) Couette cell: deck composition, estimators, CLI, and real runs.

Fast: single-method decks render byte for byte as before the coupling
package existed (golden decks rendered from commit 539fb1f); the layered
deck's structure (hybrid/overlay only here, every cross term commented,
``none`` first); estimators on synthetic profiles with known answers; bad
CLI input exits 2; the exported deck runs under plain ``lmp``.
Slow: the acceptance runs of issue 13 against the exact two-layer solution.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import multiscale as ms
from multiscale.cli import main
from multiscale.coupling.cli import parse_layer
from multiscale.coupling.estimate import (fit_layer, interface_fit, interface_mixing_profile, packing, transient_rms,
                                         wall_stress)
from multiscale.coupling.layered import build_setup
from multiscale.coupling.viscometer import LAYERED_KEYS, LayeredViscometer
from multiscale.errors import InputError, ParameterError
from multiscale.two_layer import TwoLayerCouette
from multiscale.viscometer import Viscometer

DECKS = Path(__file__).parent / "data" / "decks"


def _layers(lower="dpd:water", upper="sph:water"):
    return parse_layer(lower, "--lower"), parse_layer(upper, "--upper")


# ------------------------------------------------------------------ decks
@pytest.mark.parametrize("framework, fluid", [("sph", "oil"), ("dpd", "water")])
def test_single_method_decks_render_exactly_as_before(framework, fluid):
    enc = ms.generic(fluid, framework=framework)
    v = Viscometer(enc, preset="quick", seed=1)
    deck = v.setup.scene_for(v.setup.seeds[0]).render()
    assert deck == (DECKS / f"{framework}_quick.lammps").read_text()
    if framework == "dpd":
        assert "hybrid" not in deck


def test_layered_deck_holds_both_methods_with_commented_cross_terms():
    lo, up = _layers()
    st = build_setup(lo, up)
    deck = st.scene_for(st.seeds[0]).render()
    assert "units si" in deck and "atom_style smd" in deck and "newton off" in deck
    assert "comm_modify vel yes" in deck
    style = next(line for line in deck.splitlines() if line.startswith("pair_style"))
    assert style.startswith("pair_style hybrid/overlay ")
    for sub in ("dpd ", "smd/ulsph", "smd/hertz"):
        assert sub in style
    assert style.count(" dpd ") == 1                      # one dpd instance holds every dpd pair
    coeffs = [line for line in deck.splitlines() if line.startswith("pair_coeff")]
    cross = [c for c in coeffs if re.match(r"pair_coeff 1 2 ", c)]
    assert cross and all("#" in c and "cross term" in c for c in cross)
    nones = [i for i, c in enumerate(coeffs) if c.rstrip().endswith("none")]
    assert nones == list(range(len(nones)))                # 'none' first: it would clear a pair set before it
    covered = {tuple(sorted(map(int, c.split()[1:3]))) for c in coeffs}
    assert covered == {(i, j) for i in range(1, 5) for j in range(i, 5)}
    # the SI scales: the DPD region's pressure equals the SPH region's Tait pressure
    lower_p = st.info["regions"]["lower"]["pressure"]
    sph = st.info["regions"]["upper"]["params_si"]
    tait = sph["tait_B"] * ((1 + sph["precompression"]) ** 7 - 1)
    assert tait == pytest.approx(lower_p, rel=1e-12)


def test_hertz_cross_term_option_and_refusals():
    lo, up = _layers()
    st = build_setup(lo, up, coupling={"hertz": True, "cross_gamma": 2.0})
    deck = st.scene_for(1).render()
    assert re.search(r"^pair_coeff 1 2 smd/hertz .*# cross term", deck, re.M)
    assert re.search(r"^pair_coeff 1 2 dpd \S+ \S+  # cross term .*gamma x 2", deck, re.M)
    sph_lo, sph_up = _layers("sph:water", "sph:oil")
    with pytest.raises(ParameterError, match="thermal region"):
        build_setup(sph_lo, sph_up)
    with pytest.raises(ParameterError, match="split"):
        build_setup(lo, up, split=0.1)


# ---------------------------------------------------- the SPH layer's q1
def test_sph_layer_q1_is_the_model_corrected_by_the_measured_precompression_factor():
    from multiscale import viscosity_model as vm
    from multiscale.frameworks.sph import viscosity_model
    from multiscale.frameworks.sph_region import PRECOMPRESSION_LADDER, precompression_factor
    from multiscale.frameworks.sph_viscometer import preset

    # the line through the ladder holds every measured point (docs/coupling.md: within 0.4 %)
    s_cal = preset("quick")["precompression"]
    at_cal = dict(PRECOMPRESSION_LADDER)[s_cal]
    for s, ratio in PRECOMPRESSION_LADDER:
        assert precompression_factor(s) == pytest.approx(ratio / at_cal, rel=0.01)
    assert precompression_factor(s_cal) == pytest.approx(1.0, rel=1e-12)
    for upper in ("sph:water", "sph:density=997.05,viscosity=5.4e-6"):
        lo, up = _layers("dpd:water", upper)
        sph = build_setup(lo, up, preset_name="reference", region_options={"upper": {"viscosity": "artificial"}}
                          ).info["regions"]["upper"]["params_si"]
        nu, s = up.fluid.kinematic_viscosity, sph["precompression"]
        model = vm.global_form(viscosity_model(2))    # the layer's region uses the global (linear) fit
        # the q1 that the calibrated model gives for nu / f(s), at the layer's own c0 and h
        assert sph["q1"] == pytest.approx(vm.invert_q1(model, nu / precompression_factor(s), sph["c0"], 5e-5),
                                          rel=1e-12)
        assert sph["q1"] * sph["precompression_factor"] == pytest.approx(sph["q1_model"], rel=1e-12)
    # an independent measurement: the uncorrected water layer alone in the SPH cell read 1.089 x the model
    # (c0 0.0622, q1 1.616, s 0.05, E 1e6, U0 6.22e-3; docs/coupling.md), the ladder predicts f(0.05)
    assert precompression_factor(0.05) == pytest.approx(1.089, rel=0.03)


def test_newtonian_sph_layer_renders_mu_from_nu_less_the_stabiliser():
    """viscosity = newtonian (the preset's default): gradient correction, q1 = the stabiliser, mu / rho0 + the
    stabiliser's calibrated part = the fluid's nu; viscosity = artificial has neither."""
    from multiscale import viscosity_model as vm
    from multiscale.frameworks.sph import viscosity_model
    from multiscale.frameworks.sph_ulsph import STABILISER_Q1, newtonian_mu

    for upper in ("sph:water", "sph:density=997.05,viscosity=5.4e-6"):
        lo, up = _layers("dpd:water", upper)
        artificial = build_setup(lo, up, region_options={"upper": {"viscosity": "artificial"}}).scene_for(1).render()
        assert "*VISCOSITY_NEWTON" not in artificial and "*GRADIENT_CORRECTION" not in artificial
        st = build_setup(lo, up)
        assert st.info["regions"]["upper"]["params_si"]["viscosity_route"] == "newtonian"
        deck = st.scene_for(1).render()
        sph = st.info["regions"]["upper"]["params_si"]
        line = next(x for x in deck.splitlines() if x.startswith("pair_coeff 2 2 smd/ulsph"))
        words = line.split()
        mu = float(words[words.index("*VISCOSITY_NEWTON") + 1])
        q1 = float(words[words.index("*COMMON") + 3])
        assert q1 == STABILISER_Q1 and "*GRADIENT_CORRECTION" in deck
        art = vm.predict(vm.global_form(viscosity_model(2)), q1, sph["c0"], st.info["spacing"])
        assert mu / up.params["density"] + art == pytest.approx(up.fluid.kinematic_viscosity, rel=1e-9)
        assert 0.02 < art / up.fluid.kinematic_viscosity < 0.05 or upper != "sph:water"  # the stabiliser is small
    with pytest.raises(ParameterError, match="stabilising"):
        newtonian_mu(1e-9, 997.0, 0.0622, 5e-5, viscosity_model(2))
    with pytest.raises(ParameterError, match="unknown sph region option"):
        build_setup(lo, up, region_options={"upper": {"kernel": 2.0}})


def test_dpd_room_leaves_beads_out_and_the_packing_note_suggests_it():
    """room = K: K beads of the DPD layer's lattice fill deleted at random (the region's particle count follows);
    the suggestion brings a bulk packed p x back to 1 x at fixed volume (16 replicas, docs/coupling.md sixth pass:
    packing 1.066 of 528 beads -> 33, which read 1.005 when run)."""
    from multiscale.coupling.region import suggested_room

    lo, up = _layers("dpd:water", "sph:density=997.05,viscosity=5.4e-6")
    base = build_setup(lo, up, preset_name="reference")
    roomy = build_setup(lo, up, preset_name="reference", region_options={"lower": {"room": 33}})
    n0 = base.info["regions"]["lower"]["n_particles"]
    assert roomy.info["regions"]["lower"]["n_particles"] == n0 - 33 and roomy.n_particles == base.n_particles - 33
    lines = [x for x in roomy.scene_for(1).render().splitlines() if x.startswith("delete_atoms")]
    assert len(lines) == 1 and lines[0].startswith("delete_atoms random count 33 no lower NULL ")
    assert not any(x.startswith("delete_atoms") for x in base.scene_for(1).render().splitlines())
    assert suggested_room(n0, 1.066) == 33
    assert suggested_room(n0 - 33, 1.0, 33) == 33 and suggested_room(n0, 0.99) == 0
    # at fixed volume the bulk density scales with the count: the suggested count at packing p is n / p
    for p in (1.02, 1.07, 1.15):
        assert (n0 - suggested_room(n0, p)) * p == pytest.approx(n0, abs=p)
    for bad in (-1, n0):
        with pytest.raises(ParameterError, match="room"):
            build_setup(lo, up, region_options={"lower": {"room": bad}})


def test_sph_encoding_with_a_newtonian_viscosity_predicts_mu_over_rho_plus_its_q1_part():
    from multiscale import viscosity_model as vm
    from multiscale.frameworks.sph import viscosity_model

    p = {"density": 1000.0, "c0": 0.1, "q1": 0.05, "spacing": 5e-5}
    plain = ms.generic("water", framework="sph", params=p)
    newt = ms.generic("water", framework="sph", params={**p, "viscosity_newtonian": 1e-3})
    assert plain.nu_predicted == pytest.approx(vm.predict(viscosity_model(2), 0.05, 0.1, 5e-5), rel=1e-12)
    assert newt.nu_predicted - plain.nu_predicted == pytest.approx(1e-6, rel=1e-12)
    deck = Viscometer(newt, preset="quick").setup.scene_for(1).render()
    assert "*VISCOSITY_NEWTON 0.001 *END" in deck and "*GRADIENT_CORRECTION" in deck
    with pytest.raises(ParameterError, match="viscosity_newtonian"):
        ms.generic("water", framework="sph", params={**p, "viscosity_newtonian": -1.0})


@pytest.mark.slow
@pytest.mark.parametrize("route", ["artificial", "newtonian"])
@pytest.mark.parametrize("upper, speed", [("sph:water", 1.0), ("sph:density=997.05,viscosity=5.4e-6", 0.5)])
def test_sph_layer_parameters_read_their_viscosity_alone_in_the_sph_cell(upper, speed, route):
    """The layer's (c0, q1, h, E, s, and mu for the Newtonian route) in the ordinary SPH cell: nu_fit within 3 %
    of the fluid's nu.

    The viscous layer runs at half the layered U0: at the full U0 (tau/P = 0.15 at the layer's 0.22 Pa)
    the SPH cell's own walls let go of the artificial-viscosity fluid during the start-up (its first row fell
    to 0.39 U0, nu_fit 0.68-0.73 x, measured), which the layered cell's SPH rows do not (first row >= U0,
    16 replicas); the Newtonian one read 1.072 x there.  The Newtonian route is held to 5 % by both the
    profile fit and the wall stress: measured nu_fit / nu_stress 0.993 / 0.973 (water), 1.039 / 0.970 (the
    viscous layer at U0/2), against the artificial route's 0.980 / 0.981 and 0.982 / 0.961.
    """
    lo, up = _layers("dpd:water", upper)
    st = build_setup(lo, up, preset_name="reference", region_options={"upper": {"viscosity": route}})
    sph = st.info["regions"]["upper"]["params_si"]
    params = {"density": up.params["density"], "c0": sph["c0"], "q1": sph["q1"], "spacing": st.info["spacing"],
              "kernel_radius": sph["kernel_radius"], "contact_stiffness": sph["contact_stiffness"]}
    if route == "newtonian":
        params["viscosity_newtonian"] = sph["viscosity_newtonian"]
    enc = ms.generic(up.fluid, framework="sph", params=params)
    res = Viscometer(enc, wall_speed=speed * st.wall_speed, precompression=sph["precompression"]).run()
    nu = up.fluid.kinematic_viscosity
    if route == "artificial":
        assert res.nu_fit / nu == pytest.approx(1.0, abs=0.03)
    else:
        assert res.nu_fit / nu == pytest.approx(1.0, abs=0.05)
        assert res.as_dict()["nu_stress"] / nu == pytest.approx(1.0, abs=0.05)


# ------------------------------------------------------------ estimators
def test_interface_fit_recovers_a_known_piecewise_profile():
    m = TwoLayerCouette(0.5e-3, 0.5e-3, 1000.0, 1e-6, 1000.0, 6e-6, 0.01)
    y = np.linspace(0, 1e-3, 21)
    u = m.steady(y)
    lower = (y > 0.05e-3) & (y < 0.45e-3)
    upper = (y > 0.55e-3) & (y < 0.95e-3)
    f = interface_fit(y, u, 0.5e-3, 1e-3, 0.01, lower_bins=lower, upper_bins=upper)
    assert f.interface_velocity == pytest.approx(m.u_interface_steady / 0.01, rel=1e-10)
    assert f.slope_ratio == pytest.approx(6.0, rel=1e-10)
    assert abs(f.interface_slip) < 1e-12
    jump = u + np.where(y > 0.5e-3, 0.02 * 0.01, 0.0)         # a slip of 0.02 U0 at the interface
    assert interface_fit(y, jump, 0.5e-3, 1e-3, 0.01, lower_bins=lower,
                         upper_bins=upper).interface_slip == pytest.approx(0.02, rel=1e-9)
    with pytest.raises(ParameterError):
        fit_layer(y[:2], u[:2], 0.0)
    assert transient_rms(np.ones((2, 3)), np.zeros((2, 3))) == pytest.approx(1.0)


def test_wall_stress_reads_the_steady_force_per_length_of_both_walls():
    """Windows of a known stress tau with noise: the steady mean per wall, the replica spread as its error,
    the start-up windows left out, the sign convention (the fluid drags the fixed wall forward, the moving one back)."""
    rng = np.random.default_rng(3)
    tau, L = 0.0055, 1.2e-3
    steps = np.arange(1, 101) * 210.0
    runs = []
    for _ in range(8):
        start = np.where(steps < 5000, 3.0, 1.0)                # a start-up transient the estimator must skip
        fb = tau * L * start + rng.normal(0, 0.2 * tau * L, steps.size)
        ft = -tau * L * start + rng.normal(0, 0.05 * tau * L, steps.size)
        runs.append(np.column_stack([steps, fb, ft]))
    ws = wall_stress(runs, L, 5000)
    assert ws.samples == 8
    assert ws.bottom == pytest.approx(tau, abs=4 * ws.bottom_stderr) and ws.top == pytest.approx(tau, abs=4 * ws.top_stderr)
    # the replica-mean error of 77 windows x 8 runs of 20 % / 5 % noise
    assert ws.bottom_stderr == pytest.approx(0.2 * tau / np.sqrt(8 * 77), rel=0.5)
    assert ws.top_stderr < ws.bottom_stderr and abs(ws.value - ws.top) < abs(ws.value - ws.bottom) + 1e-15
    assert np.isnan(wall_stress(runs[:1], L, 5000).top_stderr)     # one run: no honest error bar
    assert wall_stress(runs, L, 0).top > 1.2 * tau                  # the transient, if not skipped, biases it
    with pytest.raises(ParameterError):
        wall_stress(runs, 0.0, 5000)


def test_interface_mixing_reads_the_fraction_above_the_plane_and_its_growth():
    """20 frames of 10 rows, 100 lower particles: rows 0-4 lower; k particles above the plane in frame k."""
    frames = []
    for k in range(20):
        c = np.zeros(10)
        c[:5] = (100 - k) / 5
        c[5] = k
        frames.append(c)
    m = interface_mixing_profile(np.array(frames), 5)
    assert m["interface_mixing_first"] == pytest.approx(0.005)           # frames 0, 1: 0 and 1 of 100
    assert m["interface_mixing_last"] == pytest.approx(0.185)            # frames 18, 19
    assert m["interface_mixing"] == pytest.approx(np.mean(np.arange(10, 20)) / 100)
    assert interface_mixing_profile(np.array(frames), 10)["interface_mixing_last"] == 0.0
    with pytest.raises(ParameterError):
        interface_mixing_profile(np.ones(5), 2)


def test_packing_is_bulk_particles_per_bin_over_the_lattice():
    counts = np.array([37, 54, 53, 53, 52, 44, 38, 50, 51, 50, 48], float)
    mask = np.zeros(11, bool)
    mask[1:5] = True
    p, e = packing(counts, 48, mask)
    assert p == pytest.approx(53.0 / 48) and e == pytest.approx(np.std(counts[1:5], ddof=1) / 2 / 48)
    assert np.isnan(packing(counts, 48, np.zeros(11, bool))[0])


def test_packing_of_the_start_up_and_of_the_second_half_are_read_apart(tmp_path):
    """The layers' packing drifts under shear (the interface mixes): the room and its note follow the start-up
    from rest (frames before the exact steady time), the second half is reported beside it. A profile.dat whose
    lower bulk holds 1.05 x the lattice until the steady time and 0.98 x after it reads exactly those."""
    from multiscale.coupling.viscometer import PACKING_TOLERANCE
    from multiscale.two_layer import TwoLayerCouette

    v = LayeredViscometer(*_layers(), preset="quick")
    info, dt = v.setup.info, v.setup.plan.dt
    steady = TwoLayerCouette.from_metadata(info["exact"]).steady_time
    nx, h, n_bins = info["nx"], info["spacing"], info["rows"] + 1
    steps = np.arange(1, 41) * int(round(0.1 * steady / dt))          # 40 frames over 4 steady times
    lines = ["# Chunk-averaged data for fix profiles and group fluid", "# Timestep Number-of-chunks Total-count",
             "# Chunk Coord1 Ncount vx density/mass"]
    for step in steps:
        lines.append(f"{step} {n_bins} {nx * n_bins}")
        fill = 1.05 if step * dt <= steady else 0.98
        lines += [f"{j + 1} {j * h:.8g} {fill * nx:.8g} 0 1000" for j in range(n_bins)]
    (tmp_path / "profile.dat").write_text("\n".join(lines) + "\n")
    out, notes = {"units": {}}, []
    v._packing(out, notes, [tmp_path], steady)
    assert out["packing_lower_start_up"] == pytest.approx(1.05) and out["packing_lower"] == pytest.approx(0.98)
    n = info["regions"]["lower"]["n_particles"]
    assert 1.05 - 1 > PACKING_TOLERANCE and out["room_lower_suggested"] == round(n * (1 - 1 / 1.05))
    assert any("1.05 x its lattice during the start-up" in m and "room=" in m for m in notes)


# --------------------------------------------------------------------- CLI
@pytest.mark.parametrize("argv, words", [
    (["--lower", "dpd:water"], "--upper"),
    (["--lower", "nope:water", "--upper", "sph:water"], "unknown framework"),
    (["--lower", "dpd:nowater", "--upper", "sph:water"], "--lower dpd:nowater: unknown fluid"),
    (["--lower", "dpd:water", "--upper", "sph:density=997,viscosity=-5e-6"], "must be positive"),
    (["--lower", "dpd:water", "--upper", "dpd:water"], "beside an athermal one"),
    (["--lower", "dpd:water", "--upper", "sph:density=abc,viscosity=1e-6"], "numbers"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--split", "0.05"], "split"),
    (["--lower", "sph:water", "--upper", "sph:oil"], "thermal"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--replicas", "0"], "--replicas"),
    (["--lower", "dpd:x=1", "--upper", "sph:water"], "inline fluid"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--upper-options", "viscosity=bogus"], "artificial, newtonian"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--upper-options", "stiff=1"], "unknown sph region option"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--upper-options", "viscosity"], "KEY=VALUE"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--lower-options", "a=5,a=6"], "twice"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--lower-options", "gamma=x"], "number"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--lower-options", "gamma=61"], "measured"),
    # a single-framework cell's flag is refused, not dropped; --reversals is the layered cell's too
    (["--lower", "dpd:water", "--upper", "sph:water", "--gap", "2e-3"], "single-framework"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--precompression", "0.1"], "--precompression"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--reversal"], "--reversal is an option"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--reversals", "0"], "--reversals"),
    # --accept is the layered cell's too (its verdict is against the scene's SI target), within (0, 1]
    (["--lower", "dpd:water", "--upper", "sph:water", "--accept", "-0.1"], "--accept"),
    (["--lower", "dpd:water", "--upper", "sph:water", "--accept", "1.5"], "accept"),
])
def test_cli_bad_input_exits_2(argv, words, capsys, tmp_path):
    rc = main(["viscometer", "layered", *argv, "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and words in err
    assert not (tmp_path / "out").exists()


def test_cli_replicas_and_reversals_are_the_layered_cells_too(capsys, tmp_path):
    """--replicas (documented for layered) was refused as a single-framework option; the plan counts it."""
    one = main(["viscometer", "layered", "--lower", "dpd:water", "--upper", "sph:water", "--export", str(tmp_path / "a"),
                "--json"])
    a = json.loads(capsys.readouterr().out)
    two = main(["viscometer", "layered", "--lower", "dpd:water", "--upper", "sph:water", "--replicas", "2",
                "--reversals", "2", "--export", str(tmp_path / "b"), "--json"])
    b = json.loads(capsys.readouterr().out)
    assert one == two == 0
    assert b["plan"]["steps"] > 2 * a["plan"]["steps"]     # two replicas, each of two half periods


def test_layer_spec_inline_fluid():
    enc = parse_layer("sph:density=997.05,viscosity=5e-6", "--upper")
    assert enc.fluid.kinematic_viscosity == 5e-6 and enc.framework == "sph"
    with pytest.raises(InputError):
        parse_layer("sph", "--upper")


# ------------------------------------------------------------- replicas
def test_replicas_are_consecutive_seeds_and_the_plan_counts_them():
    lo, up = _layers()
    one = build_setup(lo, up, preset_name="quick", seed=3)
    four = build_setup(lo, up, preset_name="quick", seed=3, replicas=4)
    assert one.seeds == [3] and four.seeds == [3, 4, 5, 6]
    assert four.info["replicas"] == 4
    assert four.plan.steps == 4 * one.plan.steps          # each replica thermalises and shears again
    # another seed is another DPD random stream, the same cell otherwise
    a, b = four.scene_for(3).render(), four.scene_for(4).render()
    assert a != b and a.count("\n") == b.count("\n")
    for bad in (0, -1, 2.5, True, "2"):
        with pytest.raises(ParameterError, match="replicas"):
            build_setup(lo, up, preset_name="quick", replicas=bad)


def test_reversals_render_a_square_wave_whose_half_periods_are_the_segments():
    """Each half period is one more stage of the same length whose only command sets the wall to the other sign;
    the measuring fixes live across all of them; the plan counts them; the estimators get one segment each."""
    lo, up = _layers()
    one = build_setup(lo, up, preset_name="quick")
    four = build_setup(lo, up, preset_name="quick", reversals=4)
    assert one.segments is None and one.info["half_periods"] == 1
    n = four.info["n_shear"]
    assert four.segments == [(0, 1.0), (n, -1.0), (2 * n, 1.0), (3 * n, -1.0)]
    n_eq = one.info["n_equilibrate"]
    assert four.plan.steps - n_eq == 4 * (one.plan.steps - n_eq)
    deck = four.scene_for(1).render()
    U0 = four.wall_speed
    sets = re.findall(r"^velocity top set (\S+) 0 0 units box", deck, flags=re.M)
    assert [float(v) / U0 for v in sets] == pytest.approx([1, -1, 1, -1], rel=1e-7)
    assert re.findall(r"^run (\d+)", deck, flags=re.M) == [str(n_eq)] + [str(n)] * 4
    assert deck.count("unfix profiles\n") == 1 and deck.rindex("unfix profiles") > deck.rindex("run ")
    assert deck.count("reset_timestep 0") == 1
    # one half period renders exactly as the start-up alone
    assert build_setup(lo, up, preset_name="quick", reversals=1).scene_for(1).render() == one.scene_for(1).render()
    for bad in (0, 65, 1.5, True):
        with pytest.raises(ParameterError, match="reversals"):
            build_setup(lo, up, preset_name="quick", reversals=bad)


def test_half_periods_are_split_and_sign_corrected_for_the_steady_estimators(tmp_path):
    """Synthetic run files of a 3-half-period run: the wall forces and window profiles come back per half period,
    its steps counted from its own start and its sign undone (a reversed half period reads like a forward one)."""
    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="quick", reversals=3, room_probe=False)
    st = v.setup
    n, nfreq = st.info["n_shear"], st.info["frame_every"]
    steps = np.arange(nfreq, 3 * n + 1, nfreq, dtype=float)
    sign = np.where(steps <= n, 1.0, np.where(steps <= 2 * n, -1.0, 1.0))
    force = np.column_stack([steps, 2.0 * sign, -3.0 * sign])
    np.savetxt(tmp_path / "wall_force.dat", force, header="TimeStep f1 f2")
    parts = v._wall_forces(tmp_path)
    assert len(parts) == 3
    for p in parts:
        assert p[0, 0] == nfreq and p[-1, 0] == n
        assert np.all(p[:, 1] == 2.0) and np.all(p[:, 2] == -3.0)
    ws = wall_stress(parts, 1.0, 0)
    assert ws.samples == 3 and ws.bottom == pytest.approx(2.0) and ws.top == pytest.approx(3.0)
    # the window profiles: 3 x n_frames frames of rows 0..2 holding +-(row + 1)
    n_frames = n // nfreq
    rows = np.arange(3)
    h = st.info["spacing"]
    with open(tmp_path / "profile_window.dat", "w") as fh:
        fh.write("# Chunk-averaged data for fix profiles_window and group fluid\n# Timestep Number-of-chunks Total-count\n"
                 "# Chunk Coord1 Ncount vx\n")
        for s, sg in zip(steps, sign):
            fh.write(f"{int(s)} 3 30\n")
            for r in rows:
                fh.write(f"{r + 1} {r * h:.8g} 10 {sg * (r + 1):.8g}\n")
    prof = v._window_profiles(tmp_path, n_frames, rows[::-1], h)
    assert len(prof) == 3
    for p in prof:
        assert p.shape == (n_frames, 3) and np.all(p == np.array([3.0, 2.0, 1.0]))


@pytest.mark.slow
def test_two_smoke_replicas_are_averaged_and_counted(tmp_path, capsys):
    """Two short start-ups: the JSON says 2, each replica's nu and transient RMS are reported, the average is
    their mean (the run is too short for physics: only the bookkeeping is checked)."""
    lo, up = _layers()
    res = LayeredViscometer(lo, up, preset="smoke", replicas=2, workdir=tmp_path / "w").run()
    d = res.as_dict()
    assert d["replicas"] == 2 and len(d["nu_replicas"]) == 2
    L = res.layered
    assert len(L["transient_rms_replicas"]) == 2
    assert len(L["interface_velocity_replicas"]) == 2
    assert L["interface_velocity_stderr"] == pytest.approx(
        abs(np.diff(L["interface_velocity_replicas"])[0]) / 2, rel=1e-9)   # std(ddof=1)/sqrt(2) of two values
    # the average of two noisy start-ups is nearer the exact curves than the worse of them
    assert L["transient_rms"] < max(L["transient_rms_replicas"])
    assert (tmp_path / "w" / "replica_1" / "profile.dat").exists()


@pytest.mark.slow
def test_the_verdict_is_the_scenes_against_its_si_target(tmp_path):
    """The verdict compares the whole profile's nu (m^2/s) with the two-layer target in m^2/s.  It was judged
    against the DPD layer's own target in reduced units (0.508 rc^2/tau for water), so every layered run read
    "fail (the target is outside 2 sigma of the measurement)", the 16-replica same-fluid reference run too
    (nu_fit 1.048 +- 0.117 x target).  Smoke cell: with a 100 % band it passes, inside 2 sigma
    it carries no parenthesis; against the reduced target it would have read -100 % and failed.  (The smoke
    cell is one noisy start-up: +52 % with the linear 2D model, +95 % after session 13's; the band is 100 %.)"""
    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="smoke", room_probe=False, workdir=tmp_path / "w", accept=1.0)
    res = v.run(plot=False)
    assert res.nu_target == pytest.approx(8.93e-7, rel=1e-3)          # water, m^2/s
    err, u = res.error, res.extra["nu_uncertainty"] / res.nu
    assert abs(err) < 1.0 and res.extra["verdict"].startswith("pass"), (err, res.extra["verdict"])
    assert ("outside 2 sigma" in res.extra["verdict"]) == (abs(err) > 2 * u)


@pytest.mark.slow
def test_a_reversed_wall_drags_the_fluid_the_other_way_and_each_half_period_is_a_start_up(tmp_path):
    """Smoke cell, three half periods in LAMMPS: the fluid pulls the moving wall back in each of them (the force
    on it changes sign with the wall), the estimators see three start-ups, and the lower layer's mixing is read
    at both ends of the shear."""
    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="smoke", reversals=3, room_probe=False, workdir=tmp_path / "w")
    res = v.run(plot=False)
    raw = np.loadtxt(tmp_path / "w" / "replica_0" / "wall_force.dat", comments="#", ndmin=2)
    parts = v._wall_forces(tmp_path / "w" / "replica_0")
    n = v.setup.info["n_shear"]
    signs = [np.sign(np.mean(raw[(raw[:, 0] > k * n) & (raw[:, 0] <= (k + 1) * n), 2])) for k in range(3)]
    assert signs == [-1.0, 1.0, -1.0]                  # F_top opposes the wall: -, then + when it moves back
    assert all(np.mean(p[:, 2]) < 0 for p in parts)    # sign-corrected: every half period reads forward
    L = res.layered
    assert L["transient_rms_start_ups"] == 3 and len(L["transient_rms_replicas"]) == 3
    assert L["nu_fit_from_rest_start_ups"] == 1 and L["nu_fit_reversals_start_ups"] == 2
    assert L["nu_fit_from_rest"] > 0 and L["nu_fit_reversals"] > 0
    assert len(res.as_dict()["nu_replicas"]) == 3
    # the reversals' error is their start-ups' own spread, fitted per half period; the base viscometer's
    # per-replica fits of the same half periods are a second path to the same numbers
    rev = res.as_dict()["nu_replicas"][1:]
    # the stated error is the larger of the two start-ups' spread and the fit's own error: never below the spread
    assert L["nu_fit_reversals_stderr"] >= np.std(rev, ddof=1) / np.sqrt(2) * (1 - 1e-9)
    assert 0.0 <= L["interface_mixing_first"] <= 1.0 and 0.0 <= L["interface_mixing_last"] <= 1.0


# ------------------------------------------------------------- plain lmp
def test_exported_layered_deck_runs_with_plain_lmp(tmp_path):
    from multiscale import engine

    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="smoke")
    deck = v.export(tmp_path)
    env = dict(os.environ)
    libdir = engine.mpi_library_dir()
    if libdir:
        env["LD_LIBRARY_PATH"] = f"{libdir}:{env.get('LD_LIBRARY_PATH', '')}"
    p = subprocess.run([*engine.lmp_command(), "-in", deck.name], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert "ERROR" not in p.stdout
    for name in ("profile.dat", "heat_rest.dat", "temperature_rest.dat", "temperature_shear.dat"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_dpd_room_runs_in_lammps_and_the_layer_holds_fewer_beads(tmp_path):
    """The room's delete_atoms runs before the first step: LAMMPS reports the beads it removed, the watchdog
    (which stops a run that loses particles) counts from there, and the run completes."""
    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="smoke", region_options={"lower": {"room": 20}}, workdir=tmp_path)
    v.run(plot=False)
    log = (tmp_path / "replica_0" / "log.lammps").read_text()
    lower = v.setup.info["regions"]["lower"]["n_particles"]     # the lower layer is created first
    assert re.search(rf"Deleted 20 atoms, new total = {lower}\b", log), log[-3000:]
    assert re.search(rf"with {v.setup.n_particles} atoms", log)


def test_room_probe_measures_the_packing_first_and_gives_the_room_it_names(tmp_path):
    """room_probe: one start-up (seed + 7919) first; its packing and the room it implies are in the result, and
    the replicas run with that room; a room set by the user is left alone (no probe)."""
    from multiscale.coupling.region import suggested_room

    lo, up = _layers("dpd:water", "sph:density=997.05,viscosity=5.4e-6")
    v = LayeredViscometer(lo, up, preset="smoke", room_probe=True, workdir=tmp_path / "w")
    n0 = v.setup.info["regions"]["lower"]["n_particles"]
    res = v.run(plot=False)
    L = res.layered
    assert (tmp_path / "w" / "room_probe" / "replica_0" / "log.lammps").exists()
    from multiscale.coupling.viscometer import PACKING_TOLERANCE

    p = L["room_lower_probe_packing"]
    assert L["room_lower"] == (suggested_room(n0, p) if p > 1 + PACKING_TOLERANCE else 0)
    assert v.setup.info["regions"]["lower"]["n_particles"] == n0 - L["room_lower"]
    assert any(n.startswith("room probe:") for n in res.notes)
    fixed = LayeredViscometer(lo, up, preset="smoke", room_probe=True, region_options={"lower": {"room": 0}},
                              workdir=tmp_path / "f")
    fixed.run(plot=False)
    assert not (tmp_path / "f" / "room_probe").exists() and fixed.room_probed == {}
    with pytest.raises(ParameterError, match="room_probe"):
        LayeredViscometer(lo, up, preset="smoke", room_probe="yes")


# ------------------------------------------------------------- real runs
@pytest.mark.slow
def test_quick_layered_run_same_fluid(tmp_path, capsys):
    """One real quick run (dpd:water below, sph:water above): every contract key, a figure, an HDF5, loose physics."""
    import json

    from multiscale.cli import print_json
    from multiscale.results import load_h5

    lo, up = _layers()
    res = LayeredViscometer(lo, up, preset="quick").run(out=tmp_path)
    d = res.as_dict()
    capsys.readouterr()
    print_json(d)
    assert json.loads(capsys.readouterr().out)["interface_velocity"] == pytest.approx(d["interface_velocity"])
    saved = load_h5(res.output)
    assert saved["profiles"]["u_star_exact_two_layer"].shape == res.u_star.shape
    for key in LAYERED_KEYS + ("nu_fit", "nu_half", "profile_rms", "slip_top", "slip_bottom", "output"):
        assert key in d and d[key] is not None, key
    assert Path(res.output).exists() and Path(res.plot_path).exists()
    assert res.layered["interface_velocity_exact"] == pytest.approx(res.layered["d1"] / res.gap, rel=1e-9)
    # bounds a broken coupling fails (measured values in docs/coupling.md)
    # the kinds stay apart: DPD beads above the interface plane; with the Newtonian SPH water layer 0.056 (16
    # replicas, reference; 0.028 with the artificial one): the interface sits half a row higher (the first SPH row
    # holds 22 DPD beads of 42, the third < 1, none beyond), no bead wanders into the SPH layer (no hard core: 3-5
    # rows deep, docs/coupling.md)
    assert res.layered["interface_mixing"] < 0.08
    assert abs(d["temperature_lower"] - 1) < 0.05          # the thermal layer stays at its kT
    assert d["temperature_upper"] < 0.05                   # the athermal layer stays cold
    assert d["heat_flow"] > 0                              # heat flows into the athermal layer
    L = res.layered
    for k in ("lower", "upper"):
        assert 0.8 < L[f"packing_{k}"] < 1.25, (k, L[f"packing_{k}"])   # measured 1.05-1.11
    # the quick cell ends at the exact steady time: no steady part for the wall stress, and it says so
    assert "wall_stress" not in L and any("no steady wall stress" in n for n in d["notes"])


@pytest.mark.slow
def test_room_probe_brings_a_squeezed_dpd_layer_back_to_its_lattice_density():
    """Two fluids (eta ratio 6), quick cell: the viscous SPH layer keeps the interface zone open and the DPD bulk
    reads above its lattice in the probe, and the start-up with that room reads closer to it (both during the
    start-up from rest, the window the probe judges).  One start-up each, so the size varies with the
    realisation; reference cell, 16 replicas: 1.079 -> 1.000 with room 38 (docs/coupling.md, twelfth pass;
    sixth pass, judged on the second half of the shear: 1.066 -> 1.005 with room 33)."""
    lo, up = _layers("dpd:water", "sph:density=997.05,viscosity=5.4e-6")
    v = LayeredViscometer(lo, up, preset="quick", room_probe=True)
    L = v.run(plot=False).layered
    assert L["room_lower_probe_packing"] > 1.03 and L["room_lower"] > 0
    assert abs(L["packing_lower_start_up"] - 1) < abs(L["room_lower_probe_packing"] - 1)


@pytest.mark.slow
def test_a_replica_that_blows_up_keeps_the_ones_before_it(tmp_path):
    """Seed 2044 of the same-fluid reference cell lost two SPH particles at step 9850 of its shear (measured, this
    LAMMPS wheel: 1 start-up in ~220 of the sixth pass). Replicas 2043 (whole) and 2044: the run stops with
    InstabilityError, the whole replica's layered estimates are saved with status 'unstable', and the error
    carries them."""
    from multiscale.errors import InstabilityError
    from multiscale.results import load_h5

    lo, up = _layers()
    v = LayeredViscometer(lo, up, preset="reference", seed=2043, replicas=2, duration=1.0, room_probe=False)
    try:
        v.run(out=tmp_path / "out", plot=False)
    except InstabilityError as exc:
        res = exc.partial_result
    else:
        pytest.skip("seed 2044 no longer blows up on this build: the partial path is not reached")
    assert res.status == "unstable" and any("1 of 2 replicas completed" in n for n in res.notes)
    assert np.isfinite(res.layered["packing_lower"]) and np.isfinite(res.layered["interface_velocity"])
    saved = load_h5(res.output)
    assert Path(res.output).exists() and "unstable" in repr(saved)


@pytest.mark.slow
def test_steady_wall_stress_balances_on_both_walls(tmp_path):
    """Momentum balance in the steady state: both walls carry the same stress (docs/coupling.md, fifth pass:
    bottom 1.39 +- 0.34, top 1.29 +- 0.06 x the exact, 4 replicas).  Four quick-cell start-ups of 2.5 steady
    times; the bound is 4 standard errors of the replicas' spread (3 degrees of freedom)."""
    lo, up = _layers()
    res = LayeredViscometer(lo, up, preset="quick", duration=2.5, seed=5, replicas=4).run()
    L = res.layered
    assert abs(L["wall_stress_bottom"] - L["wall_stress_top"]) < 4 * np.hypot(L["wall_stress_bottom_stderr"],
                                                                           L["wall_stress_top_stderr"])
    assert L["wall_stress_ratio"] == pytest.approx(L["wall_stress"] / L["wall_stress_exact"], rel=1e-12)
    for k in ("lower", "upper"):
        assert L[f"eta_{k}_ratio"] > 0 and L[f"eta_{k}_ratio_stderr"] > 0
    # the stress route is nu_fit's steady counterpart, and the uncertainty counts the two routes' difference
    assert res.extra["nu_stress"] == pytest.approx(res.nu_target * L["wall_stress_ratio"], rel=1e-12)
    parts = res.extra["nu_uncertainty_parts"]
    assert parts["estimator (fit vs stress route)"] == pytest.approx(
        0.5 * abs(res.nu_fit - res.extra["nu_stress"]) / res.nu_fit, rel=1e-9)


ACCEPTANCE = "issue 13 acceptance; measured shortfall in docs/coupling.md"


@pytest.fixture(scope="module")
def same_fluid_reference():
    """dpd:water below, sph:water above, reference cell, its 16 replicas (~12-20 min on one idle core)."""
    lo, up = _layers("dpd:water", "sph:water")
    return LayeredViscometer(lo, up, preset="reference").run()


@pytest.fixture(scope="module")
def two_fluids_reference():
    """dpd:water below, an SPH fluid of eta ratio 6.05 above, reference cell: its room probe, then its 16
    replicas (~12 min). The probe reads the DPD bulk at 1.079 x its lattice during the start-up and leaves 38 beads
    out: 1.000 x then (docs/coupling.md, "Twelfth pass"; without a room the upper slope read +8.8 %, sixth pass)."""
    lo, up = _layers("dpd:water", "sph:density=997.05,viscosity=5.4e-6")
    return LayeredViscometer(lo, up, preset="reference").run()


@pytest.mark.long
def test_acceptance_same_fluid_small_interface_slip(same_fluid_reference):
    res = same_fluid_reference
    L = res.layered
    assert res.as_dict()["replicas"] == 16
    # below 5 % of U0 by more than three standard errors of the replicas (docs/coupling.md: 0.001 +- 0.008)
    assert abs(L["interface_slip"]) + 3 * L["interface_slip_stderr"] < 0.05


@pytest.mark.long
@pytest.mark.xfail(reason=ACCEPTANCE, strict=False)
def test_acceptance_same_fluid_one_nu(same_fluid_reference):
    """Item 2 by the command a user types: 16 replicas resolve nu to +-0.11 (0.855 +- 0.100 in session 15), so this
    can fail by noise alone; with the DPD layer's room, 246 start-ups read 0.980 +- 0.023 (docs/coupling.md,
    "Twelfth pass": `workflows/layered_start_up.py run --arm room:22`)."""
    res = same_fluid_reference
    assert abs(res.nu_fit / res.nu_target - 1) < 0.05


@pytest.mark.long
@pytest.mark.xfail(reason=ACCEPTANCE, strict=False)
def test_acceptance_same_fluid_one_nu_by_the_steady_wall_stress(same_fluid_reference):
    """Item 2 by the estimator that does not rest on the start-up: one fluid, tau = eta U0 / d (sixth pass, the
    Newtonian SPH layer: 1.002 +- 0.027 x, 16 replicas, so the 2-sigma margin is 0.056, just over 5 %; fifth
    pass, the artificial one: 1.353 +- 0.030)."""
    L = same_fluid_reference.layered
    assert abs(L["wall_stress_ratio"] - 1) + 2 * L["wall_stress_ratio_stderr"] < 0.05


@pytest.mark.long
def test_acceptance_two_fluids_interface_velocity(two_fluids_reference):
    L = two_fluids_reference.layered
    assert L["slope_ratio_exact"] >= 5
    # docs/coupling.md, sixth pass: 0.858 against 0.870 (16 replicas, Newtonian SPH, DPD room 33)
    assert L["interface_velocity"] == pytest.approx(L["interface_velocity_exact"], rel=0.05)


@pytest.mark.long
def test_acceptance_two_fluids_slopes(two_fluids_reference):
    L = two_fluids_reference.layered
    assert L["slope_lower"] == pytest.approx(L["slope_lower_exact"], rel=0.05)
    assert L["slope_upper"] == pytest.approx(L["slope_upper_exact"], rel=0.05)


@pytest.mark.long
def test_acceptance_two_fluids_transient_rms(two_fluids_reference):
    L = two_fluids_reference.layered
    # docs/coupling.md: 0.044 with 16 replicas, each start-up alone 0.137-0.158: the average is what passes
    assert L["transient_rms"] <= 0.05
    assert min(L["transient_rms_replicas"]) > 0.05


@pytest.mark.slow
def test_acceptance_thermal_layer_temperature_and_heat_flow():
    lo, up = _layers("dpd:water", "sph:water")
    res = LayeredViscometer(lo, up, preset="quick").run()
    assert abs(res.layered["temperature_lower_bulk"] - 1) < 0.02
    assert res.layered["heat_flow"] > 3 * res.layered["heat_flow_stderr"]


@pytest.mark.parametrize("a,b", [(1.0, 1.0), (1.11, 1.0), (0.9, 1.05)])
def test_layer_viscosities_recover_each_layers_factor_from_noisy_exact_profiles(a, b):
    """The two-viscosity fit of exact two-layer profiles (the same-fluid reference cell's geometry, 150 frames,
    21 rows) with thermal-like noise of 0.05 U0 per point recovers both factors within 3 of its standard errors;
    the one-nu fit of the same profiles reads neither layer when they differ (docs/coupling.md, eleventh pass)."""
    from multiscale import couette
    from multiscale.coupling.estimate import layer_viscosities
    from multiscale.coupling.layered import two_layer_solution
    from multiscale.two_layer import TwoLayerCouette

    d1, d2, rho, nu, U0 = 5.25e-4, 4.75e-4, 997.05, 8.93e-7, 6.22e-3
    target = TwoLayerCouette(d1, d2, rho, nu, rho, nu, U0)
    true = TwoLayerCouette(d1, d2, rho, a * nu, rho, b * nu, U0)
    t = np.linspace(0.0, 0.8 * target.steady_time, 151)[1:]
    y = np.linspace(0.0, d1 + d2, 21)
    u = np.asarray(true.velocity(t[:, None], y[None, :])) / U0
    u = u + np.random.default_rng(7).normal(0.0, 0.05, u.shape)
    f = layer_viscosities(t, y, u, target)
    assert abs(f.lower - a) < 3 * f.lower_stderr + 1e-6 and abs(f.upper - b) < 3 * f.upper_stderr + 1e-6, f
    assert 0 < f.lower_stderr < 0.05 and 0 < f.upper_stderr < 0.05 and f.rms == pytest.approx(0.05, rel=0.05)
    one = couette.fit_profiles(t, (d1 + d2) - y, u * U0, d1 + d2, U0, lag=True,
                               solution=two_layer_solution(target, nu)).nu / nu
    if a == b:
        assert one == pytest.approx(a, abs=0.02)
    else:   # outside both layers' factors: the single-nu shape cannot follow two viscosities
        assert not (min(a, b) - 0.01 <= one <= max(a, b) + 0.01), one
    with pytest.raises(ParameterError, match="shape"):
        layer_viscosities(t, y, u[:, :-1], target)
