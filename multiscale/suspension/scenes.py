"""The mixed-scene options of an SPH cell (``solid_fraction``, ``salt``, ``wall_mesh``, ...) -> scene extras.

:func:`extras_for` is what the SPH framework calls: it removes these options
from the cell keywords and returns the extras in the order their atom types
are numbered (wall mesh, disks, salt).  It also gives the disks and the salt
their reference: the same cell (same options, same wall) without bodies or
salt, run once per process with the same planned duration.
"""

from __future__ import annotations

from multiscale.errors import ParameterError

__all__ = ["MIXED_OPTIONS", "extras_for", "confined_encoding"]

MIXED_OPTIONS = ("solid_fraction", "particle_radius", "configurations", "salt", "wall_mesh")


def extras_for(enc, kw: dict) -> tuple:
    """Pop the mixed-scene options from *kw*; the extras they ask for (empty: the plain cell)."""
    opts = {k: kw.pop(k) for k in MIXED_OPTIONS if k in kw}
    opts = {k: v for k, v in opts.items() if v is not None}
    phi = opts.get("solid_fraction")
    if phi is None or phi == 0:
        orphan = [k for k in ("particle_radius",) if k in opts]
        if orphan:
            raise ParameterError(f"--{orphan[0].replace('_', '-')} needs --solid-fraction PHI (the disks' area fraction)")
    if "configurations" in opts and not (phi or "salt" in opts):
        raise ParameterError("--configurations needs --solid-fraction or --salt (random configurations of what?)")
    if phi and str(opts.get("salt", "")).split(":")[0].strip() == "grain":
        raise ParameterError("--salt grain with --solid-fraction: a grain next to a disk would overlap its particles "
                             "by 0.29 h (as in a wall pocket); use --salt thin with disks, or grains without disks")
    extras = []
    seed = int(kw.get("seed") or 1)
    if "wall_mesh" in opts:
        from multiscale.suspension.wall import MeshWall

        extras.append(MeshWall.from_file(opts["wall_mesh"]))
    reference = _reference(enc, kw, wall_mesh=opts.get("wall_mesh"))
    if phi:
        from multiscale.suspension.bodies import SuspendedBodies

        d = SuspendedBodies(phi, radius=opts.get("particle_radius"), configurations=int(opts.get("configurations", 3)),
                           seed=seed)
        d.reference = reference
        extras.append(d)
    if "salt" in opts:
        from multiscale.suspension.salting import Salt

        s = Salt.parse(opts["salt"], configurations=int(opts.get("configurations", 3 if not phi else 1)), seed=seed)
        s.reference = reference
        s.measure = not phi   # with disks the disks' measurement reports the mixture
        extras.append(s)
    return tuple(extras)


def _reference(enc, kw: dict, wall_mesh=None):
    """A callable giving the reference cell's viscosities (cached per process)."""
    from multiscale.suspension.measure import reference

    common = {k: kw.get(k) for k in ("gap", "wall_speed", "preset", "duration", "dt")}
    cell = {k: v for k, v in kw.items() if k in ("length_ratio", "contact_stiffness", "precompression", "frames")
            and v is not None}
    if wall_mesh:
        cell["wall_mesh"] = wall_mesh
    key = (repr(sorted(enc.params.items())), repr(sorted(enc.numerics.items())), repr(sorted(common.items())),
           repr(sorted(cell.items())))

    def run():
        from multiscale.viscometer import Viscometer

        return Viscometer(enc, gap=common["gap"], wall_speed=common["wall_speed"], preset=common["preset"] or "quick",
                          seed=1, duration=common["duration"], dt=common["dt"], adaptive=False, **cell).run(plot=False)

    return lambda: reference(key, run)


def confined_encoding(fw, enc, cell: dict, preset: str = "quick"):
    """*enc*, or the same fluid re-encoded with more spacings across the gap so that d/R_h >= CONFINEMENT_MIN.

    Only what the user left to defaults is changed: a suspension (``solid_fraction`` > 0) of bodies of the
    default radius (given in spacings), a fluid encoded without ``resolution``, ``q1``, ``c0`` or ``mach``.
    A radius in metres keeps d/R_h whatever the resolution: it is kept, and the result's note names the ratio.
    """
    from multiscale.suspension.bodies import DEFAULT_RADIUS_SPACINGS, body_radius_spacings
    from multiscale.suspension.confinement import default_resolution

    if not cell.get("solid_fraction") or cell.get("particle_radius") is not None or enc.fluid is None:
        return enc
    asked = enc.numerics.get("encode_options")
    if asked is None or any(k in asked for k in ("resolution", "q1", "c0", "mach")):
        return enc
    dim = int(enc.numerics.get("dimension", 2))
    current = int(enc.numerics["resolution"])
    n = default_resolution(body_radius_spacings(DEFAULT_RADIUS_SPACINGS, dim), current, dim)
    if n == current:
        return enc
    new = fw.encode(enc.fluid, preset=preset, **{**asked, "resolution": n})
    new.numerics["resolution_raised_from"] = current
    return new
