"""Mixed scenes (issue 15): placement, bodies, salting, STL walls, rheology anchors, CLI refusals.

Fast: no case here runs more than one short LAMMPS deck; the physics
validations (fraction series, shear-rate dependence) are in
``tests/test_suspension_slow.py`` behind ``@pytest.mark.slow``.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import multiscale as ms
from multiscale.cli import main
from multiscale.errors import BudgetError, FileFormatError, ParameterError
from multiscale.suspension import confinement, placement, rheology, stl
from multiscale.suspension.bodies import body_radius_spacings, body_sites, disk_sites, removed_sites
from multiscale.viscometer import Viscometer


@pytest.fixture(scope="module")
def enc():
    """Oil in the 20-spacing cell (a resolution given: the suspension cell is not resized)."""
    return ms.generic("oil", framework="sph", resolution=20)


@pytest.fixture(scope="module")
def enc3():
    """Oil in the 3D cell at 16 spacings across the gap (h = 6.25e-5 m)."""
    return ms.generic("oil", framework="sph", dimension=3, resolution=16)


# ----------------------------------------------------------------- placement
def test_fraction_at_random_close_packing_is_refused_with_the_numbers():
    with pytest.raises(placement.PlacementError, match=r"random close packing.*0\.82-0\.84.*0\.547"):
        placement.check_fraction(0.83, 2)
    with pytest.raises(placement.PlacementError, match=r"0\.634-0\.64.*0\.38"):
        placement.check_fraction(0.64, 3)
    placement.check_fraction(0.5, 2)   # below: accepted (placement may still fail, see below)


def test_rsa_keeps_clearance_across_the_periodic_boundary_and_differs_by_seed():
    lo, hi, R, gap = (0.0, 0.0), (10.0, 10.0), 0.5, 0.2
    a = placement.place(40, R, lo, hi, (True, False), seed=1, min_gap=gap)
    b = placement.place(40, R, lo, hi, (True, False), seed=2, min_gap=gap)
    c = placement.place(40, R, lo, hi, (True, False), seed=1, min_gap=gap)
    d = a.centres[:, None, :] - a.centres[None, :, :]
    d[..., 0] -= 10.0 * np.round(d[..., 0] / 10.0)
    r = np.hypot(d[..., 0], d[..., 1]) + np.eye(40) * 1e9
    assert r.min() >= 2 * R + gap - 1e-12
    assert not np.allclose(a.centres, b.centres) and np.array_equal(a.centres, c.centres)


def test_rsa_beyond_jamming_fails_with_what_to_do():
    # 2D RSA jams at 0.547 (Hinrichsen et al. 1986): ask for 0.6 in a 10 x 10 periodic box
    n = int(0.6 * 100 / (math.pi * 0.25))
    with pytest.raises(placement.PlacementError, match=r"placed only \d+ of \d+.*jams at 0\.547.*lower --solid-fraction"):
        placement.place(n, 0.5, (0, 0), (10, 10), (True, True), seed=1, max_attempts=20000)


# -------------------------------------------------------------------- bodies
def test_disk_sites_and_removed_fluid_are_the_wall_lattice_construction():
    s = disk_sites(2.25)
    assert len(s) == 21                      # i^2 + j^2 <= 5.06: 1 + 4 + 4 + 4 + 8
    gone = removed_sites(s)
    assert len(gone) == 16
    have = {tuple(p) for p in s}
    for fx, fy in gone:                      # every removed fluid site has >= 3 of its 4 wall-lattice neighbours inside
        n = sum((int(round(fx + a)), int(round(fy + b))) in have for a in (-.5, .5) for b in (-.5, .5))
        assert n >= 3


def test_solid_fraction_is_whole_disks_of_the_no_slip_radius(enc):
    v = Viscometer(enc, solid_fraction=0.1, configurations=2, length_ratio=2.4)
    info = v.setup.info["suspension"]
    h, d, Lx = 5e-5, 1e-3, 48 * 5e-5
    R_h = (math.sqrt(5) + 0.5) * h
    assert info["radius"] == pytest.approx(R_h)
    assert info["n_bodies"] == 4 and info["solid_fraction"] == pytest.approx(4 * math.pi * R_h ** 2 / (Lx * d))
    assert v.setup.seeds == [1, 2] and v.setup.primary == "nu_stress"
    deck1, deck2 = (v.setup.scene_for(s).render() for s in v.setup.seeds)
    assert deck1 != deck2                                  # two configurations
    assert len(re.findall(r"create_atoms 4 single \S+ \S+ 0 remap yes", deck1)) == 4 * 21
    assert "fix bodies_rigid bodies rigid/small molecule" in deck1
    assert "set group bodies diameter 0" in deck1 and "create_box 4 box" in deck1
    assert v.setup.n_particles == 48 * 21 + 96 + 4 * (21 - 16)


def test_sphere_sites_and_removed_fluid_are_the_3d_wall_lattice_construction():
    s = body_sites(2.25, 3)
    # |(i, j, k)|^2 <= 5.06: shells 0, 1, 2, 3, 4, 5 hold 1 + 6 + 12 + 8 + 6 + 24 lattice points
    assert len(s) == 57 and body_radius_spacings(2.75, 3) == pytest.approx(math.sqrt(5) + 0.5)
    have = {tuple(p) for p in s}
    corners = [(a, b, c) for a in (-.5, .5) for b in (-.5, .5) for c in (-.5, .5)]

    def inside(f):
        return sum(tuple(int(round(x + d)) for x, d in zip(f, c)) in have for c in corners)

    gone = removed_sites(s)
    assert all(inside(f) >= 5 for f in gone)                 # more than half of the 8 neighbours in the sphere
    axis = np.arange(-4, 4) + 0.5
    kept = [f for f in np.array(np.meshgrid(axis, axis, axis, indexing="ij")).reshape(3, -1).T
            if inside(f) and not any(np.allclose(f, g) for g in gone)]
    assert kept and max(inside(f) for f in kept) == 4         # the flat-face pocket: four body neighbours (the walls')
    # the removed fluid volume approximates the sphere's: 1 + 4/3 pi r_out^3 h^-3 within a shell
    assert len(gone) == pytest.approx(4 / 3 * math.pi * math.sqrt(5) ** 3, rel=0.35)


def _sphere_cell(enc3, **kw):
    v = Viscometer(enc3, **{"configurations": 2, "length_ratio": 1.5, **kw})
    return v, v.setup.info["suspension"]


def test_spheres_fill_whole_volume_fractions_and_clear_each_other_across_x_and_z(enc3):
    v, info = _sphere_cell(enc3, solid_fraction=0.1)
    h, d = 6.25e-5, 1e-3
    nx, nz = 24, v.setup.info["nz"]
    R_h = (math.sqrt(5) + 0.5) * h
    assert nz == 7                                            # depth sized so a sphere clears its image: 2 R_h + h
    assert info["radius"] == pytest.approx(R_h) and info["dimension"] == 3
    per = 4 / 3 * math.pi * R_h ** 3 / (nx * h * d * nz * h)
    assert info["n_bodies"] == round(0.1 / per) == 3
    assert info["solid_fraction"] == pytest.approx(3 * per)
    assert info["confinement_ratio"] == pytest.approx(d / R_h)
    assert v.setup.seeds == [1, 2] and v.setup.primary == "nu_stress"
    deck = v.setup.scene_for(1).render()
    box = re.search(r"region box block 0 (\S+) \S+ \S+ 0 (\S+) units box", deck)
    Lx, Lz = float(box.group(1)), float(box.group(2))
    assert (Lx, Lz) == (pytest.approx(nx * h), pytest.approx(nz * h))
    pts = np.array([[float(x) for x in m] for m in re.findall(r"create_atoms 4 single (\S+) (\S+) (\S+) remap yes", deck)])
    assert len(pts) == 3 * 57
    centres = pts.reshape(3, 57, 3).mean(axis=1)              # unwrapped positions: each body is compact
    spread = np.linalg.norm(pts.reshape(3, 57, 3) - centres[:, None], axis=-1)
    assert spread.max() == pytest.approx(math.sqrt(5) * h)     # within R_h - h/2 of its centre
    for i in range(3):
        for j in range(i):
            dd = centres[i] - centres[j]
            dd[0] -= Lx * round(dd[0] / Lx)
            dd[2] -= Lz * round(dd[2] / Lz)
            assert np.linalg.norm(dd) >= 2 * R_h + h - 1e-12   # one spacing of clearance (minimum image)
    assert np.all(centres[:, 1] - R_h >= h) and np.all(centres[:, 1] + R_h <= d - h)   # a free row at each wall
    assert "rigid/small molecule" in deck and "region disk1_0 sphere" in deck
    assert v.setup.n_particles == nx * 17 * nz + 2 * nx * nz + 3 * (57 - len(removed_sites(body_sites(2.25, 3))))


def test_a_sphere_wrapped_across_z_gets_image_flags(enc3):
    v, _ = _sphere_cell(enc3, solid_fraction=0.1, configurations=6)
    lz = v.setup.info["nz"] * 6.25e-5
    found = False
    spheres = v.setup.post_run[0].hook.extra
    for seed in v.setup.seeds:
        cz = spheres.packings[seed].centres[:, 2]
        deck = v.setup.scene_for(seed).render()
        crosses = np.any((cz < 3 * 6.25e-5) | (cz > lz - 3 * 6.25e-5))
        assert crosses == bool(re.search(r"set group body_k image -?\d+ 0 -?[1-9]", deck))
        found |= bool(crosses)
    assert found                 # some configuration has a sphere across the z boundary


def test_3d_spheres_refused_at_random_close_packing_unplaceable_or_too_deep(enc3):
    with pytest.raises(placement.PlacementError, match=r"random close packing of spheres.*0\.38"):
        Viscometer(enc3, solid_fraction=0.64)
    with pytest.raises(placement.PlacementError, match=r"placed only \d+ of \d+ spheres"):
        Viscometer(enc3, solid_fraction=0.3)
    with pytest.raises(ParameterError, match=r"own periodic image.*--depth-layers 7"):
        Viscometer(enc3, solid_fraction=0.05, depth_layers=6)
    with pytest.raises(ParameterError, match="salt and meshed walls are built for the 2D cell"):
        Viscometer(enc3, salt="thin:0.1")


def test_the_default_suspension_cell_is_sized_from_the_disk_radius():
    """Left to defaults the gap is resolved so that d/R_h >= 10.9; what the user set is kept, with a note."""
    v = Viscometer(ms.generic("oil", framework="sph"), solid_fraction=0.05)
    info = v.setup.info["suspension"]
    assert v.encoded.numerics["resolution"] == 30 and v.encoded.params["spacing"] == pytest.approx(1e-3 / 30)
    assert info["confinement_ratio"] == pytest.approx(30 / (math.sqrt(5) + 0.5))
    assert info["confinement_ratio"] >= confinement.CONFINEMENT_MIN[2]
    assert any("resolution raised from 20 to 30" in n and "d/R_h = 10.96" in n for n in v.setup.plan.notes)
    kept = Viscometer(ms.generic("oil", framework="sph", resolution=20), solid_fraction=0.05)
    assert kept.encoded.numerics["resolution"] == 20
    note = [n for n in kept.setup.plan.notes if n.startswith("confinement")][0]
    assert "d/R_h = 7.31" in note and "+18 % against Einstein's 2" in note and "widen the gap" in note
    radius = Viscometer(ms.generic("oil", framework="sph"), solid_fraction=0.05, particle_radius=1.4e-4)
    assert radius.encoded.numerics["resolution"] == 20        # a radius in metres: the resolution does not change d/R
    plain = Viscometer(ms.generic("oil", framework="sph"))
    assert plain.encoded.numerics["resolution"] == 20 and not any("confinement" in n for n in plain.setup.plan.notes)
    # the expected excess passes through the measured points
    for dim in (2, 3):
        for r, e, _ in confinement.MEASURED[dim]:
            assert confinement.expected_excess(r, dim) == pytest.approx(e)
    # 3D: the measured 16-spacing cell is the default (d/R_h = 5.85 >= 5.8); a coarser one is raised to it
    three = Viscometer(ms.generic("oil", framework="sph", dimension=3), solid_fraction=0.05)
    assert three.encoded.numerics["resolution"] == 16
    assert any("d/R_h = 5.85" in n and "-7 % against Einstein's 2.5" in n for n in three.setup.plan.notes)
    coarse = Viscometer(ms.generic("oil", framework="sph", dimension=3, gap=0.75e-3, resolution=12), solid_fraction=0.05)
    assert coarse.encoded.numerics["resolution"] == 12 and any("widen the gap" in n for n in coarse.setup.plan.notes)


class _NoOp:
    n_types = 0

    def apply(self, scene, cell, seed, first_type):
        pass

    def finish(self, setup, cell):
        pass


def test_plain_deck_is_untouched_by_the_extras_hook(enc):
    from multiscale.frameworks.sph_viscometer import build_setup

    plain = Viscometer(enc).setup.scene_for(1).render()
    hooked = build_setup(enc, extras=(_NoOp(),), seed=1).scene_for(1).render()
    assert plain == hooked
    for word in ("rigid/small", "molecule", "salt", "bodies", "create_atoms 2 single", "type/ratio"):
        assert word not in plain
    assert "create_box 3 box" in plain
    zero = Viscometer(enc, solid_fraction=0.0).setup.scene_for(1).render()
    assert zero == plain


# ------------------------------------------------------------------- salting
@pytest.mark.parametrize("kind", ["grain", "thin"])
def test_salt_renders_only_its_styles(enc, kind):
    v = Viscometer(enc, salt=f"{kind}:0.1", configurations=2)
    deck = v.setup.scene_for(1).render()
    assert "set group salt_candidates type/ratio 4 0.1 1001" in deck and "create_box 4 box" in deck
    assert ("fix integrate_salt salt nve" in deck) == (kind == "grain")
    assert ("pair_coeff 1 4 smd/ulsph *CROSS" in deck) == (kind == "thin")
    assert "rigid/small" not in deck


def test_thin_salt_beside_disks_touches_them(enc):
    deck = Viscometer(enc, solid_fraction=0.05, salt="thin:0.1", configurations=1).setup.scene_for(1).render()
    assert "create_box 5 box" in deck and "pair_coeff 2*4 5 smd/hertz" in deck


# ------------------------------------------------------------------------ STL
def _cube():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    f = [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4), (2, 3, 7), (2, 7, 6), (1, 2, 6), (1, 6, 5),
         (0, 4, 7), (0, 7, 3)]
    return v[np.array(f)]


def test_stl_ascii_and_binary_read_the_same_mesh(tmp_path):
    tris = _cube()
    a = stl.read(stl.write_ascii(tmp_path / "c.stl", tris))
    b = stl.read(stl.write_binary(tmp_path / "cb.stl", tris))
    assert len(a.vertices) == len(b.vertices) == 8 and len(a.faces) == len(b.faces) == 12
    assert np.allclose(np.sort(a.vertices, axis=0), np.sort(b.vertices, axis=0))
    assert stl.check(a, "closed").volume() == pytest.approx(1.0)


def test_closed_use_refuses_open_inside_out_and_broken_meshes(tmp_path):
    tris = _cube()
    with pytest.raises(FileFormatError, match="open .*boundary edges.*closed"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "open.stl", tris[:-1])), "closed")
    with pytest.raises(FileFormatError, match="negative.*reverse"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "inv.stl", tris[:, ::-1])), "closed")
    flipped = tris.copy()
    flipped[0] = flipped[0][::-1]
    with pytest.raises(FileFormatError, match="oriented inconsistently"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "flip.stl", flipped)), "closed")
    deg = np.concatenate([tris, [[[0, 0, 0], [1, 0, 0], [2, 0, 0]]]])
    with pytest.raises(FileFormatError, match="zero area"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "deg.stl", deg)), "closed")
    fin = np.concatenate([tris, [[[0, 0, 0], [1, 0, 0], [0.5, -1, 0.5]]]])
    with pytest.raises(FileFormatError, match="non-manifold"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "fin.stl", fin)), "closed")
    (tmp_path / "junk.stl").write_bytes(b"\x00\xff" * 70)
    with pytest.raises(FileFormatError, match="neither binary STL"):
        stl.read(tmp_path / "junk.stl")
    (tmp_path / "trunc.stl").write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n")
    with pytest.raises(FileFormatError, match="three per facet"):
        stl.read(tmp_path / "trunc.stl")


def test_wall_use_accepts_an_open_sheet_but_not_an_overhang(tmp_path):
    x = np.linspace(0, 1, 9)
    sheet = stl.extruded_profile(x, 0.1 * np.sin(2 * np.pi * x), 0.2)
    stl.check(stl.read(stl.write_ascii(tmp_path / "s.stl", sheet)), "wall")
    with pytest.raises(FileFormatError, match="open"):
        stl.check(stl.read(tmp_path / "s.stl"), "closed")
    with pytest.raises(FileFormatError, match=r"does not face \+y"):
        stl.check(stl.read(stl.write_ascii(tmp_path / "down.stl", sheet[:, ::-1])), "wall")


def test_equilateral_facets_back_map_to_hexagonal_packing():
    h = 1.0
    tris = stl.equilateral_strip(12 * h, 4 * h)            # edge = 4 spacings
    pts = stl.surface_points(stl.Mesh(*_weld(tris)), h)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts)) * 1e9
    assert d.min() == pytest.approx(h)
    counts = np.sum(np.abs(d - h) < 1e-9, axis=1)
    assert counts.max() == 6                                # interior points: six neighbours at one spacing
    inner = pts[(pts[:, 0] > 1.5) & (pts[:, 0] < 10.5) & (np.abs(pts[:, 2]) < 0.5)]
    assert len(inner) and all(counts[np.flatnonzero((pts[:, None] == inner[None]).all(-1).any(1))] == 6)


def _weld(tris):
    m = stl._weld(np.asarray(tris, float), "t")
    return m.vertices, m.faces


def test_flat_mesh_gives_the_flat_walls_particles(enc):
    from multiscale._paths import data_dir

    plain = Viscometer(enc).setup.scene_for(1).render()
    for name in ("flat.stl", "flat_binary.stl"):
        v = Viscometer(enc, wall_mesh=str(data_dir() / "meshes" / name))
        deck = v.setup.scene_for(1).render()
        pts = np.array([[float(a), float(b)] for a, b in re.findall(r"create_atoms 2 single (\S+) (\S+) 0", deck)])
        assert len(pts) == 24 and v.setup.info["wall_mesh"]["fluid_removed"] == 0
        assert np.allclose(np.sort(pts[:, 0]), np.arange(24) * 5e-5, atol=1e-12)
        assert np.allclose(pts[:, 1], -2.5e-5, atol=1e-12)
        assert deck.replace(plain.split("# --- interactions")[0], "") != deck   # the plain cell is its prefix


def test_corrugated_mesh_removes_fluid_under_the_bump(enc):
    from multiscale._paths import data_dir

    v = Viscometer(enc, wall_mesh=str(data_dir() / "meshes" / "corrugated.stl"))
    info = v.setup.info["wall_mesh"]
    assert info["amplitude"] == pytest.approx(7.5e-5, rel=1e-3) and info["fluid_removed"] > 0
    deck = v.setup.scene_for(1).render()
    y = np.array([float(b) for b in re.findall(r"create_atoms 2 single \S+ (\S+) 0", deck)])
    assert len(y) == info["wall_particles"] == 24            # arc length 24.1 h: one particle per spacing
    assert np.ptp(y) == pytest.approx(7.5e-5, rel=0.05)      # the particles follow the bump


# ----------------------------------------------------------------- rheology
def test_rheology_anchors():
    assert rheology.intrinsic(2) == 2.0 and rheology.intrinsic(3) == 2.5
    assert rheology.batchelor(0.1) == pytest.approx(1.312)
    # Krieger-Dougherty reduces to Einstein at small phi: d eta_r/d phi at 0 = [eta]
    eps = 1e-6
    assert (rheology.krieger_dougherty(eps, 3) - 1) / eps == pytest.approx(2.5, rel=1e-4)
    assert rheology.krieger_dougherty(0.3, 2) == pytest.approx((1 - 0.3 / 0.82) ** (-2 * 0.82))


def test_intrinsic_viscosity_fit_recovers_a_known_slope():
    rng = np.random.default_rng(3)
    phi = np.array([0.025, 0.05, 0.075, 0.1])
    err = np.full(4, 0.004)
    eta = 1 + 2.0 * phi + rng.normal(0, 0.004, 4)
    fit = rheology.intrinsic_viscosity(phi, eta, err)
    assert abs(fit["slope"] - 2.0) < 3 * fit["slope_err"] and 0.01 < fit["slope_err"] < 0.1


def test_power_law_verdicts():
    rate = np.array([0.5, 1.0, 2.0])
    assert rheology.power_law(rate, 3.0 * rate)["newtonian"]
    thin = rheology.power_law(rate, rate ** 0.7, err=0.001 * rate ** 0.7)
    assert not thin["newtonian"] and thin["verdict"].startswith("shear thinning")


# ---------------------------------------------------------------------- CLI
BAD = [
    ("rcp", ["--solid-fraction", "0.85"], ["random close packing", "0.82"]),
    ("unplaceable", ["--solid-fraction", "0.5"], ["without overlap", "lower --solid-fraction"]),
    ("tiny", ["--solid-fraction", "0.001"], ["less than half a disk"]),
    ("radius_without_fraction", ["--particle-radius", "1e-4"], ["--solid-fraction"]),
    ("small_radius", ["--solid-fraction", "0.05", "--particle-radius", "5e-5"], ["1.5 spacings"]),
    ("salt_kind", ["--salt", "sugar:0.1"], ["KIND:FRACTION", "grain"]),
    ("salt_fraction", ["--salt", "grain:0.9"], ["fraction"]),
    ("grain_with_disks", ["--solid-fraction", "0.05", "--salt", "grain:0.1"], ["overlap", "--salt thin"]),
    ("mesh_missing", ["--wall-mesh", "/nonexistent/x.stl"], ["no such file"]),
    ("mesh_open_body_is_fine_but_overhang_not", ["--wall-mesh", "{down}"], ["does not face +y"]),
    ("mesh_broken", ["--wall-mesh", "{junk}"], ["neither binary STL"]),
    ("mesh_inconsistent", ["--wall-mesh", "{flip}"], ["oriented inconsistently"]),
    ("mesh_hole", ["--wall-mesh", "{hole}"], ["hole", "close the sheet"]),
    ("mesh_not_periodic", ["--wall-mesh", "{ramp}"], ["not periodic", "one period"]),
    ("rcp_3d", ["--dimension", "3", "--resolution", "16", "--solid-fraction", "0.64"],
     ["random close packing of spheres", "0.38"]),
    ("unplaceable_3d", ["--dimension", "3", "--resolution", "16", "--solid-fraction", "0.3"],
     ["spheres", "without overlap", "lower --solid-fraction"]),
    ("thin_3d", ["--dimension", "3", "--resolution", "16", "--solid-fraction", "0.05", "--depth-layers", "6"],
     ["periodic image", "--depth-layers 7"]),
    ("salt_3d", ["--dimension", "3", "--resolution", "16", "--salt", "thin:0.1"], ["2D cell", "--dimension 2"]),
]


@pytest.mark.parametrize("argv,words", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_mixed_scene_input_exits_2(argv, words, tmp_path, capsys):
    x = np.linspace(0, 1, 9)
    sheet = stl.extruded_profile(x, 0 * x, 0.2)
    files = {"down": stl.write_ascii(tmp_path / "down.stl", sheet[:, ::-1]),
             "flip": stl.write_ascii(tmp_path / "flip.stl", np.concatenate([sheet[:1, ::-1], sheet[1:]])),
             "hole": stl.write_ascii(tmp_path / "hole.stl", np.concatenate([sheet[:6], sheet[8:]])),
             "ramp": stl.write_ascii(tmp_path / "ramp.stl", stl.extruded_profile(x, 1e-4 * x, 0.2))}
    (tmp_path / "junk.stl").write_bytes(b"\x00\xff" * 70)
    files["junk"] = tmp_path / "junk.stl"
    argv = [str(files[a[1:-1]]) if a.startswith("{") else a for a in argv]
    out = tmp_path / "out"
    rc = main(["viscometer", "sph", "--fluid", "oil", *argv, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert not out.exists() or not any(out.iterdir())
    for w in words:
        assert w.lower() in lines[0].lower(), lines[0]


def test_solid_fraction_is_sweepable_and_in_the_help(capsys):
    from multiscale import sweep

    assert {"solid_fraction", "particle_radius", "configurations"} <= set(sweep.names("sph"))
    assert sweep.parse_vary("sph", "solid_fraction=0.05,0.1") == ("solid_fraction", [0.05, 0.1])
    try:
        main(["viscometer", "--help"])
    except SystemExit:
        pass
    text = capsys.readouterr().out
    for flag in ("--solid-fraction", "--particle-radius", "--configurations", "--salt", "--wall-mesh"):
        assert flag in text


# --------------------------------------------------------------- one short run
def test_a_short_suspension_run_reports_its_keys(enc, tmp_path):
    """Quick cell, one disk, one configuration, 0.7 Fo: the keys exist and the disk turns with the shear."""
    v = Viscometer(enc, solid_fraction=0.05, configurations=1, duration=0.7, adaptive=False, frames=70)
    v.setup.post_run[0].hook.extra.reference = lambda: {"nu_reference": 5.0e-5, "nu_reference_fit": 5.0e-5}
    r = v.run()
    d = r.as_dict()
    for k in ("nu_effective", "nu_effective_err", "relative_viscosity", "solid_fraction", "spin_ratio"):
        assert k in d
    assert d["solid_fraction"] == pytest.approx(math.pi * ((math.sqrt(5) + .5) * 5e-5) ** 2 / (24 * 5e-5 * 1e-3))
    assert d["relative_viscosity"] == pytest.approx(d["nu_effective"] / 5.0e-5)
    assert d["spin_ratio"] > 0.3       # spins with the shear (free disk: -gamma_dot/2, ratio 1)
    # the fluid's target is not the suspension's answer: an error against it, no pass/fail (it always read fail)
    assert d["error"] == pytest.approx(r.nu / r.nu_target - 1) and r.extra["verdict"].startswith("none")
    json.dumps(d, default=float)


def test_the_plan_counts_every_configuration_and_the_reference_run(enc):
    """K configurations and the reference cell are K + 1 runs of the same steps: the prediction and the budget
    cover them all (it counted one: a 45 s prediction ran 98 s)."""
    one = Viscometer(enc, solid_fraction=0.05, configurations=1, adaptive=False).setup.plan
    three = Viscometer(enc, solid_fraction=0.05, configurations=3, adaptive=False).setup.plan
    assert three.dt == one.dt and three.steps * 2 == one.steps * 4
    idle = [pl.predict(pl.steps, loaded=False) for pl in (one, three)]   # the machine's load left out
    assert idle[1] > 1.9 * idle[0]
    budget = 1.2 * idle[0]          # fits two runs' prediction, not four (a loaded prediction is only longer)
    with pytest.raises(BudgetError, match="--max-wall-time"):
        Viscometer(enc, solid_fraction=0.05, configurations=3, adaptive=False, max_wall_time=budget)


def test_a_sweep_point_builds_the_suspension_cell():
    from multiscale import sweep

    pts = sweep.grid("sph", [sweep.parse_vary("sph", "solid_fraction=0.05,0.1")])
    from multiscale.sweep.run import _viscometer

    cells = [_viscometer(p, max_wall_time=None, workdir=None).setup for p in pts]
    assert [c.info["suspension"]["n_bodies"] for c in cells] == [1, 2]
    assert all(len(c.seeds) == 3 for c in cells)    # three configurations by default
