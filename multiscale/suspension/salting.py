"""Salting: a second particle kind mixed into the SPH fluid at a number fraction.

``KIND:FRACTION`` (``--salt grain:0.1``) retypes that fraction of the fluid
particles off the two wall-gripped rows (rows 1 .. N-1; a grain in a wall
pocket would overlap the wall particles by 0.29 h -- measured: the watchdog
stopped such runs at step 50), chosen at random per configuration (LAMMPS
``set type/ratio``, exact count):

* ``grain`` -- another *interaction*: the particle leaves the SPH sums and
  touches the fluid and the walls through the cell's Hertz contacts only, a
  free solid grain of one spacing integrated with ``fix nve``.  Its contact
  radius is ``h - r_fluid`` (the fluid rests one spacing away, so the packing
  and its pressure are kept, as for the disks); grains do not touch each
  other (two neighbouring grains would overlap by 0.29 h at once);
* ``thin`` -- another *fluid*: an SPH particle whose own artificial
  viscosity is ``VISCOUS_FACTOR`` times the fluid's ``q1``
  (``smd/ulsph *CROSS`` between the two kinds).

The measured viscosity against the fraction, and its shear-rate dependence
at several wall speeds, are what :mod:`multiscale.suspension.rheology`
judges Newtonian or not; nothing here assumes either.
"""

from __future__ import annotations

from dataclasses import dataclass

from multiscale.errors import ParameterError, shorten
from multiscale.scene import Part
from multiscale.suspension.attach import hertz_term

__all__ = ["KINDS", "Salt", "VISCOUS_FACTOR"]

KINDS = ("grain", "thin")
#: q1 of a "thin" particle over the fluid's (below 1: the planned viscous time step stays valid)
VISCOUS_FACTOR = 0.5
#: largest salt fraction accepted (a majority "salt" is another fluid: encode that one instead)
MAX_FRACTION = 0.5


@dataclass
class Salt:
    """A second particle kind at *fraction* of the fluid particles (a scene extra)."""

    kind: str
    fraction: float
    configurations: int = 3
    seed: int = 1
    n_types: int = 1
    #: report the salt's own relative viscosity (False when disks report the mixture)
    measure: bool = True
    #: ``reference() -> {"nu_reference", "nu_reference_fit"}``: the same cell without salt
    reference: object = None

    @classmethod
    def parse(cls, text: str, **kw) -> "Salt":
        """``"grain:0.1"`` -> Salt (ParameterError naming the kinds and the range)."""
        kind, sep, frac = str(text).partition(":")
        kind = kind.strip()
        if not sep or kind not in KINDS:
            raise ParameterError(f"--salt {shorten(repr(text), 60)}: expected KIND:FRACTION with KIND one of "
                                 f"{', '.join(KINDS)} (e.g. --salt grain:0.1)")
        try:
            f = float(frac)
        except ValueError:
            raise ParameterError(f"--salt {shorten(repr(text), 60)}: the fraction must be a number in (0, "
                                 f"{MAX_FRACTION:g}] (e.g. --salt grain:0.1)") from None
        if not (0 < f <= MAX_FRACTION):
            raise ParameterError(f"--salt fraction {f:g} must be in (0, {MAX_FRACTION:g}]: above it the salt is the "
                                 "majority fluid; encode that fluid instead")
        return cls(kind, f, **kw)

    def apply(self, scene, cell: dict, seed: int, first_type: int) -> None:
        T, F = first_type, cell["fluid_type"]
        g = cell["fluid_group"]
        h, d = cell["spacing"], cell["gap"]
        lines = [f"region salt_rows block 0 {cell['Lx']:.10g} {0.5 * h:.10g} {d - 0.5 * h:.10g} {-h:.10g} {h:.10g} units box"
                 "  # off the wall-gripped first and last rows",
                 "group in_salt_rows region salt_rows",
                 f"group salt_candidates intersect in_salt_rows {g}",
                 f"set group salt_candidates type/ratio {T} {self.fraction:.10g} {1000 + int(seed)}",
                 "group salt_candidates delete", "group in_salt_rows delete", "group salt type " + str(T)]
        term = hertz_term(scene, cell)
        E = cell["contact_stiffness"]
        walls = f"{min(cell['wall_types'])}*{max(cell['wall_types'])}"
        if T > max(cell["wall_types"]) + 1:   # earlier extras' types (disks) touch the salt like walls
            walls = f"{min(cell['wall_types'])}*{T - 1}"
        if self.kind == "grain":
            lines += [f"group {g} clear", f"group {g} type {F}",
                      f"set group salt smd/contact/radius {cell['spacing'] - cell['contact_radius']:.10g}"
                      "  # the fluid rests one spacing from a grain"]
            term.coeffs += [(str(F), str(T), f"{E:.6g}"), (walls, str(T), f"{E:.6g}")]
            scene.pair.append(_none(T))
            scene.fixes.append(Part("salt: free grains, Newton's equations (salting)",
                                    ["fix integrate_salt salt nve"], styles=[("fix", "nve")]))
        else:
            fluid = next(t for t in scene.pair if t.style == "smd/ulsph")
            i, j, args = fluid.coeffs[0]
            parts = args.split()
            parts[3] = f"{float(parts[3]) * VISCOUS_FACTOR:.6g}"   # *COMMON rho0 c0 q1 ...
            fluid.coeffs += [(str(T), str(T), " ".join(parts)), (str(F), str(T), "*CROSS")]
            fluid.origin += f"; salt: SPH particles with {VISCOUS_FACTOR:g} x q1 (salting)"
            term.coeffs += [(walls, str(T), f"{E:.6g}")]
            lines += [f"group {g} clear", f"group {g} type {F} {T}"]
        scene.setup.append(Part(f"salt: {100 * self.fraction:g} % of the fluid particles are {self.kind} "
                                f"(configuration seed {seed}; salting)", lines))

    def finish(self, setup, cell: dict) -> None:
        n_fluid = cell["nx"] * (cell["ny"] + 1)
        setup.info["salt"] = {"kind": self.kind, "fraction": self.fraction, "configurations": self.configurations}
        if not self.measure:
            return
        from multiscale.suspension.measure import SuspensionMeasurement

        setup.seeds = [self.seed + k for k in range(self.configurations)]
        layout = {"fraction": self.fraction, "count": int(round(self.fraction * (n_fluid - 2 * cell["nx"])))}
        setup.post_run = tuple(setup.post_run) + (SuspensionMeasurement.hook(setup, self, layout, "salt_fraction"),)
        if setup.stress is not None:   # as for the disks: the wall-stress route is the measurement
            setup.primary = "nu_stress"
        setup.judged = False   # its viscosity is not the fluid's target (relative_viscosity is the answer)


def _none(T: int):
    from multiscale.scene import PairTerm

    return PairTerm("none", "", [(str(T), str(T), "")], origin="salt grains do not touch each other")
