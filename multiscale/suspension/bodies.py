"""Suspended rigid disks (2D cell) and spheres (3D cell): clusters of wall-type particles moving as one body.

A disk of radius R is the set of *wall-lattice* sites ``(i h, (j + 1/2) h)``
within R of its centre (snapped to such a site, so every disk of a cell is
the same): the lattice of the cell's wall rows, half a spacing off the fluid
lattice both ways.  Fluid sites with three or four of their four
wall-lattice neighbours in the disk are removed; every other fluid particle
next to the disk rests in a pocket between two body particles at h/sqrt(2),
the walls' contact geometry, so the fluid interlocks with the body as it
does with the walls.  Body particles leave the SPH sums like wall particles
and touch the fluid, the walls and other disks through the cell's Hertz
contacts.  Each disk carries its own molecule id and LAMMPS integrates it
as a rigid body (``fix rigid/small molecule``).

Facts this relies on (ANCHORS §9, measured in this LAMMPS wheel): rigid
fixes segfault in ``setup_bodies_dynamic`` when body atoms have a diameter
> 0, so body atoms get diameter 0 (their contact radius still drives
``smd/hertz``); ``rigid/small`` needs ``comm_modify cutoff`` above the body
extent.

Measured on the quick cell (one disk, phi = 0.042) with the two simpler
constructions this replaces: retyping the fluid sites inside R with the
walls' contact radius let the fluid pack into the 0.29 h gaps, the cell lost
1 % density, the Tait pressure holding the fluid on the walls halved and
the wall stress fell 27 %; with a contact radius h - r_fluid (no gap) the
density held and the disk moved as a free disk (spin 1.03 x -gamma_dot/2,
speed 0.98 x the local fluid's) but the fluid slid along its flat lattice
faces: relative viscosity 0.93-0.97 instead of Einstein's 1.08.

Radius and solid fraction follow the cell's own convention for its walls:
the flat wall's no-slip plane is the first fluid row, half a spacing off
the wall particles, and the fluid's area is ``Lx d`` (d between the first
and last fluid rows).  So a disk's particles are the wall-lattice sites
within ``R - h/2`` of its centre, its radius is ``R_h = r_out + h/2``
(``r_out`` the outermost particle's distance) and the solid fraction is
``N pi R_h^2 / (Lx d)``; ``fraction_sites`` (particles / fluid sites) is
reported beside it.

Spheres (3D cell) are the same construction one dimension up: the wall
lattice is ``(i h, (j + 1/2) h, k h)`` (the cell's square wall layers), each
fluid site has eight wall-lattice neighbours at sqrt(3) h/2, a fluid site
with five or more of them in the sphere is removed (on a flat face four: the
walls' pocket), ``R_h = r_out + h/2`` and ``phi = N 4/3 pi R_h^3 / (Lx d Lz)``;
placement is periodic along x and z.  The default radius 2.75 h gives 21
particles per disk and 57 per sphere (R_h = 2.74 h in both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from multiscale.errors import ParameterError
from multiscale.scene import Part
from multiscale.suspension.attach import hertz_term
from multiscale.suspension.placement import Packing, check_fraction, place

__all__ = ["body_sites", "disk_sites", "body_radius_spacings", "removed_sites", "SuspendedBodies", "SuspendedDisks",
           "BODY_FILE"]

BODY_FILE = "bodies.dat"
#: rows of free fluid kept between a disk and the wall-gripping first fluid row
WALL_CLEARANCE_ROWS = 1
#: default disk radius in spacings
DEFAULT_RADIUS_SPACINGS = 2.75
#: default clearance between disk surfaces in spacings (at least one fluid particle between two disks)
MIN_GAP_SPACINGS = 1.0


def body_sites(radius_spacings: float, dimension: int = 2) -> np.ndarray:
    """Integer lattice offsets within *radius_spacings* of a site (a disk's or sphere's particles), shape (n, dim)."""
    r = float(radius_spacings)
    n = int(math.floor(r))
    axis = range(-n, n + 1)
    grid = np.array(np.meshgrid(*([list(axis)] * int(dimension)), indexing="ij")).reshape(int(dimension), -1).T
    return grid[np.einsum("ij,ij->i", grid, grid) <= r * r + 1e-9]


def disk_sites(radius_spacings: float) -> np.ndarray:
    """Integer lattice offsets (i, j) within *radius_spacings* of a site (the disk's particles), shape (n, 2)."""
    return body_sites(radius_spacings, 2)


def body_radius_spacings(radius_spacings: float, dimension: int = 2) -> float:
    """No-slip radius R_h / h of the body of nominal radius *radius_spacings* h: outermost particle + h/2."""
    sites = body_sites(radius_spacings - 0.5, dimension)
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", sites, sites)))) + 0.5


def removed_sites(sites: np.ndarray) -> np.ndarray:
    """Fluid-site offsets (in spacings, relative to a body centre on the wall lattice) a body removes.

    Fluid sites sit half a spacing off the wall lattice along every axis, each with 2^dim wall-lattice
    neighbours (4 at h/sqrt(2) in 2D, 8 at sqrt(3) h/2 in 3D); a site with more than half of them in the
    body is inside it, one with half or fewer rests in a pocket of its surface (on a flat face: 2 of 4,
    4 of 8 -- the walls' contact geometry), and is kept.
    """
    sites = np.asarray(sites, int)
    dim = sites.shape[1]
    have = {tuple(int(v) for v in p) for p in sites}
    lo, hi = int(sites.min()) - 1, int(sites.max()) + 1
    corners = np.array(np.meshgrid(*([[-0.5, 0.5]] * dim), indexing="ij")).reshape(dim, -1).T
    axis = np.arange(lo, hi + 1) + 0.5
    cand = np.array(np.meshgrid(*([axis] * dim), indexing="ij")).reshape(dim, -1).T
    out = [f for f in cand
           if sum(tuple(int(round(v)) for v in f + c) in have for c in corners) > len(corners) // 2]
    return np.asarray(out, float).reshape(-1, dim)


def selection_radius(sites: np.ndarray) -> float:
    """Radius (spacings) half-way between the body's outermost site and the next lattice shell out."""
    sites = np.asarray(sites)
    dim = sites.shape[1]
    r2 = np.einsum("ij,ij->i", sites, sites)
    n = int(math.isqrt(int(r2.max()))) + 2
    ring = np.einsum("ij,ij->i", *(2 * [body_sites(n, dim)]))
    nxt = ring[ring > r2.max()].min()
    return 0.5 * (math.sqrt(r2.max()) + math.sqrt(nxt))


def _volume(R: float, dimension: int) -> float:
    return math.pi * R ** 2 if dimension == 2 else 4.0 / 3.0 * math.pi * R ** 3


@dataclass
class SuspendedBodies:
    """Rigid disks (2D cell) or spheres (3D cell) at a solid fraction (a :class:`~multiscale.suspension.attach.SceneExtra`).

    Parameters
    ----------
    fraction : float
        Requested solid fraction: N pi R_h^2 / (Lx d) (disks) or N 4/3 pi R_h^3 / (Lx d Lz) (spheres);
        whole bodies: the nearest achievable is used.
    radius : float or None
        Body radius (m), its no-slip surface; default 2.75 spacings.
    configurations : int
        Random configurations (one replica each; seeds ``seed .. seed + K - 1``).
    seed : int
        First configuration's seed.
    min_gap : float or None
        Clearance between body surfaces (m); default one spacing.
    """

    fraction: float
    radius: float | None = None
    configurations: int = 3
    seed: int = 1
    min_gap: float | None = None
    n_types: int = 1
    dimensions = (2, 3)   # the 2D cell (disks) and the 3D cell (spheres)
    packings: dict = field(default_factory=dict)
    #: ``reference() -> {"nu_reference", "nu_reference_fit"}``: the same cell without bodies (set by the scene builder)
    reference: object = None

    # ------------------------------------------------------------- geometry
    def min_depth_layers(self, h: float) -> int:
        """3D: fluid layers along z so a sphere clears its own periodic image (2 R_h + the clearance)."""
        R = self.radius if self.radius is not None else DEFAULT_RADIUS_SPACINGS * h
        R_h = body_radius_spacings(R / h, 3) * h
        gap = MIN_GAP_SPACINGS * h if self.min_gap is None else self.min_gap
        return int(math.ceil((2 * R_h + gap) / h - 1e-9))

    def layout(self, cell: dict) -> dict:
        """Sites, number of bodies and achieved fraction in *cell* (raises for an impossible request)."""
        h, nx, ny = cell["spacing"], cell["nx"], cell["ny"]
        dim = int(cell.get("dimension", 2))
        nz = int(cell.get("nz", 1)) if dim == 3 else 1
        word = "disk" if dim == 2 else "sphere"
        check_fraction(self.fraction, dim)
        R = self.radius if self.radius is not None else DEFAULT_RADIUS_SPACINGS * h
        if R < 1.5 * h:
            raise ParameterError(f"particle radius {R:.3g} m is below 1.5 spacings (h = {h:.3g} m): a {word} needs at "
                                 f"least a few particles; use --particle-radius {2 * h:.3g} or more")
        sites = body_sites(R / h - 0.5, dim)
        r_out = float(np.sqrt(np.max(np.einsum("ij,ij->i", sites, sites)))) * h
        R_h = r_out + 0.5 * h          # the no-slip surface: half a spacing outside the body particles
        fluid_volume = cell["Lx"] * cell["gap"] * (cell.get("Lz", nz * h) if dim == 3 else 1.0)
        per_body = _volume(R_h, dim) / fluid_volume
        count = int(round(self.fraction / per_body))
        if self.fraction > 0 and count == 0:
            raise ParameterError(f"solid fraction {self.fraction:g} is less than half a {word} in this cell "
                                 f"(one {word} of radius {R:.3g} m takes {per_body:.3g}); raise --solid-fraction, "
                                 "lower --particle-radius or lengthen the cell (--length-ratio"
                                 + (", --depth-layers)" if dim == 3 else ")"))
        reach = float(np.max(np.abs(sites[:, 1])))
        y_lo = (reach + 1.5 + WALL_CLEARANCE_ROWS) * h
        y_hi = (ny - reach - 1.5 - WALL_CLEARANCE_ROWS) * h
        if y_hi < y_lo:
            raise ParameterError(f"{word}s of radius {R:.3g} m do not fit across the gap with a free fluid row "
                                 f"each side ({ny} spacings): lower --particle-radius below {(ny / 2 - 2) * h:.3g} m")
        gap = MIN_GAP_SPACINGS * h if self.min_gap is None else self.min_gap
        if dim == 3 and 2 * R_h + gap > cell.get("Lz", nz * h) * (1 + 1e-9):
            raise ParameterError(f"spheres of radius {R:.3g} m (no-slip {R_h:.3g} m) do not clear their own periodic "
                                 f"image across the cell's depth ({nz} layers of {h:.3g} m): use --depth-layers "
                                 f"{self.min_depth_layers(h)} or more, or lower --particle-radius")
        n_sites = nx * (ny + 1) * nz
        return {"radius": R_h, "radius_requested": R, "sites": sites, "count": count, "dimension": dim,
                "fraction": count * per_body, "fraction_sites": count * len(sites) / n_sites,
                "per_body": per_body, "per_disk": per_body, "centre_range": (y_lo, y_hi),
                "removed": removed_sites(sites), "confinement": cell["gap"] / R_h,
                "gap": gap}

    def packing(self, cell: dict, seed: int) -> Packing:
        """The configuration of *seed* (centres on wall-lattice sites ``(i h, (j + 1/2) h[, k h])``), cached."""
        if seed not in self.packings:
            lay = self.layout(cell)
            h, Lx, dim = cell["spacing"], cell["Lx"], lay["dimension"]
            y_lo, y_hi = lay["centre_range"]
            if dim == 2:
                def snap(c):
                    return (round(c[0] / h) * h % Lx, (math.floor(c[1] / h) + 0.5) * h)
                lo, hi, per = (0.0, y_lo), (Lx, y_hi), (True, False)
            else:
                Lz = cell["Lz"]

                def snap(c):
                    return (round(c[0] / h) * h % Lx, (math.floor(c[1] / h) + 0.5) * h, round(c[2] / h) * h % Lz)
                lo, hi, per = (0.0, y_lo, 0.0), (Lx, y_hi, Lz), (True, False, True)
            self.packings[seed] = place(lay["count"], lay["radius"], lo, hi, per, seed=seed, min_gap=lay["gap"],
                                        snap=snap, dimension=dim)
        return self.packings[seed]

    def atoms(self, cell: dict, seed: int) -> tuple[list, list]:
        """Per body: its particle positions (unwrapped); and the fluid sites it removes (wrapped), shape (n, dim)."""
        lay = self.layout(cell)
        h, dim = cell["spacing"], lay["dimension"]
        period = np.array([cell["Lx"], np.inf] + ([cell["Lz"]] if dim == 3 else []))
        bodies, removed = [], []
        for c in self.packing(cell, seed).centres:
            # unwrapped: create_atoms ... remap yes wraps them into the box (with image flags 0: apply()
            # sets the flags of the wrapped part so rigid/small sees one compact body)
            bodies.append(c + lay["sites"] * h)
            gone = c + lay["removed"] * h
            gone = np.where(np.isfinite(period), np.mod(gone, np.where(np.isfinite(period), period, 1.0)), gone)
            removed.append(gone.reshape(-1, dim))
        return bodies, removed

    # ----------------------------------------------------------- the scene
    def apply(self, scene, cell: dict, seed: int, first_type: int) -> None:
        """Bodies on the wall lattice (one molecule each), fluid removed inside; contacts; rigid integration; output."""
        lay = self.layout(cell)
        pk = self.packing(cell, seed)
        h, Lx, R, T, dim = cell["spacing"], cell["Lx"], lay["radius"], first_type, lay["dimension"]
        Lz = cell.get("Lz", 0.0)
        word = "disks" if dim == 2 else "spheres"
        rmax = selection_radius(lay["sites"]) * h
        bodies, removed = self.atoms(cell, seed)

        def xyz(p):
            return f"{p[0]:.10g} {p[1]:.10g} {p[2] if dim == 3 else 0:.10g}"

        lines = []
        for pts, gone in zip(bodies, removed):
            lines += [f"create_atoms {T} single {xyz(q)} remap yes units box" for q in pts]
            for q in gone:
                lines += [f"region cut sphere {xyz(q)} {0.1 * h:.10g} units box",
                          "delete_atoms region cut compress no", "region cut delete"]
        lines += [f"group bodies type {T}"]
        for k, c in enumerate(pk.centres, start=1):
            def near(x, L):
                return [0] + [sh for sh in (-1, 1) if (x + sh * L - rmax < L and x + sh * L + rmax > 0)]
            shifts = [(sx, sz) for sx in near(c[0], Lx) for sz in (near(c[2], Lz) if dim == 3 else [0])]
            for m, (sx, sz) in enumerate(shifts):
                if dim == 2:
                    region = (f"region disk{k}_{m} cylinder z {c[0] + sx * Lx:.10g} {c[1]:.10g} {rmax:.10g} "
                              f"{-h:.10g} {h:.10g} units box")
                else:
                    region = (f"region disk{k}_{m} sphere {c[0] + sx * Lx:.10g} {c[1]:.10g} {c[2] + sz * Lz:.10g} "
                              f"{rmax:.10g} units box")
                lines += [region, f"group near region disk{k}_{m}", "group body_k intersect near bodies",
                          f"set group body_k mol {k}"]
                if sx or sz:   # these particles were wrapped across x (z): image flags keep the body whole for rigid/small
                    lines.append(f"set group body_k image {-sx} 0 {-sz}")
                lines += ["group near delete", "group body_k delete"]
        lines += [
            f"set group bodies volume {cell['volume']:.10g}",
            f"set group bodies smd/mass/density {cell['rho0']:.10g}",
            "set group bodies diameter 0  # rigid fixes segfault on body atoms with diameter > 0 (ANCHORS §9)",
            f"set group bodies smd/contact/radius {cell['contact_radius']:.10g}  # the walls' contact geometry"]
        scene.setup.append(Part(f"suspended bodies: {len(pk.centres)} rigid {word} of radius {R:.4g} m "
                                f"({lay['fraction']:.4g} solid fraction, configuration seed {seed}), "
                                "particles on the wall lattice so the fluid interlocks with them", lines))
        term = hertz_term(scene, cell)
        E = cell["contact_stiffness"]
        walls = cell["wall_types"]
        term.coeffs += [(str(cell["fluid_type"]), str(T), f"{E:.6g}"),
                        (f"{min(walls)}*{max(walls)}", str(T), f"{E:.6g}"), (str(T), str(T), f"{E:.6g}")]
        term.origin += f"; body contacts (fluid, walls, other bodies) E = {E:.3g} Pa (suspension)"
        extent = 2 * rmax + 3.0 * h
        scene.fixes.append(Part("suspended bodies: rigid-body integration (suspension)", [
            "neigh_modify exclude molecule/intra bodies",
            f"comm_modify vel yes cutoff {extent:.10g}  # rigid/small: ghost cutoff above the body extent",
            "fix bodies_rigid bodies rigid/small molecule",
            "compute body_chunks bodies chunk/atom molecule",
            "compute body_omega bodies omega/chunk body_chunks",
            "compute body_vcm bodies vcm/chunk body_chunks",
            "compute body_com bodies com/chunk body_chunks"],
            styles=[("fix", "rigid/small"), ("compute", "omega/chunk"), ("compute", "vcm/chunk"),
                    ("compute", "com/chunk")]))
        for st in scene.stages:
            if st.name == "shear":
                n = cell["frame_every"]
                st.before.append(f"fix body_out bodies ave/time 1 1 {n} c_body_com[2] c_body_vcm[1] c_body_omega[3] "
                                 f"mode vector file {BODY_FILE}  # body height, speed, spin about z")
                st.after.insert(0, "unfix body_out")

    def finish(self, setup, cell: dict) -> None:
        """K configurations (replicas), the suspension's measurement, metadata, the confinement note."""
        from multiscale.suspension.confinement import note
        from multiscale.suspension.measure import SuspensionMeasurement

        lay = self.layout(cell)
        for k in range(self.configurations):  # place every configuration now: an impossible one is refused before any run
            self.packing(cell, self.seed + k)
        setup.seeds = [self.seed + k for k in range(self.configurations)]
        setup.post_run = tuple(setup.post_run) + (SuspensionMeasurement.hook(setup, self, lay),)
        if setup.stress is not None:   # the start-up fit is not a suspension viscometer (docs/suspensions.md)
            setup.primary = "nu_stress"
        setup.judged = False   # its viscosity is not the fluid's target (relative_viscosity is the answer)
        setup.n_particles += lay["count"] * (len(lay["sites"]) - len(lay["removed"]))
        raised = cell.get("resolution_raised_from")
        setup.plan.notes.append(note(lay["confinement"], lay["dimension"], raised_from=raised,
                                     resolution=cell["ny"] if raised else None))
        setup.info["suspension"] = {"requested_fraction": self.fraction, "solid_fraction": lay["fraction"],
                                    "solid_fraction_sites": lay["fraction_sites"], "dimension": lay["dimension"],
                                    "n_bodies": lay["count"], "radius": lay["radius"],
                                    "confinement_ratio": lay["confinement"],
                                    "particles_per_body": int(len(lay["sites"])),
                                    "configurations": self.configurations}


#: the 2D name (disks) of :class:`SuspendedBodies`
SuspendedDisks = SuspendedBodies
