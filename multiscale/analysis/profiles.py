r"""Per-species concentration profiles along an axis or around a centre.

Along an axis (orthorhombic box), with slabs of width :math:`\Delta z`:

.. math::

   n_s(z) = \frac{\langle N_s(z, z+\Delta z)\rangle}{A\,\Delta z},\qquad
   \rho_s(z) = \frac{\langle M_s(z, z+\Delta z)\rangle}{A\,\Delta z}.

Radially around the centre of mass of a group (minimum image):

.. math::

   n_s(r) = \frac{\langle N_s(r, r+\Delta r)\rangle}{\tfrac{4}{3}\pi\,[(r+\Delta r)^3 - r^3]}.

Units: number concentration in Å⁻³ (MDAnalysis lengths), mass
concentration in g/cm³ (as :class:`MDAnalysis.analysis.lineardensity.LinearDensity`)
and the positions of the bins in Å.
"""

from __future__ import annotations

import numpy as np
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.analysis.results import ResultsGroup

from ..errors import ParameterError, SelectionError
from ._histogram import box_half_width

__all__ = ["ConcentrationProfile", "AMU_PER_A3_TO_G_PER_CM3"]

_AVOGADRO = 6.02214076e23
#: amu/Å³ -> g/cm³
AMU_PER_A3_TO_G_PER_CM3 = 1.0 / (_AVOGADRO * 1e-24)
_AXES = {"x": 0, "y": 1, "z": 2}


class ConcentrationProfile(AnalysisBase):
    r"""Number and mass concentration of each species along an axis or radially.

    Parameters
    ----------
    groups : sequence of AtomGroup
        One group per species (same Universe).
    names : sequence of str, optional
        Species names.
    axis : {'x', 'y', 'z'}, optional
        Profile along this box axis (atoms wrapped into the box first).
    center : AtomGroup, optional
        Profile radially around this group's centre of mass instead.
    binsize : float
        Bin width (Å).  Along an axis the number of bins is
        ``int(L_axis // binsize)`` over ``[0, L_axis)`` of the first frame.
    bins : int, optional
        Number of bins (overrides ``binsize``).
    range : (float, float), optional
        Bin range (Å) along the axis, or ``(0, rmax)`` radially (default
        half the box).  Fixed for the whole run.
    grouping : {'atoms', 'residues'}
        Count atoms, or residue centres of mass carrying the residue mass.

    Attributes
    ----------
    results.edges, results.centers : bin edges / centres (Å).
    results.number_density : (n_species, n_bins) — Å⁻³.
    results.mass_density : (n_species, n_bins) — g/cm³.
    results.number_density_stddev, results.mass_density_stddev : frame-to-frame
        standard deviations.
    results.species : list of str.
    """

    _analysis_algorithm_is_parallelizable = True

    @classmethod
    def get_supported_backends(cls):
        return ("serial", "multiprocessing", "dask")

    def __init__(self, groups, names=None, axis=None, center=None, binsize=0.25, bins=None,
                 range=None, grouping="atoms", **kwargs):
        groups = list(groups)
        if not groups:
            raise SelectionError("give at least one species selection")
        for k, g in enumerate(groups):
            if len(g) == 0:
                raise SelectionError(f"species {k} selection matches no atoms; check --select")
        u = groups[0].universe
        super().__init__(u.trajectory, **kwargs)
        if (axis is None) == (center is None):
            raise ParameterError("give exactly one of axis ('x', 'y', 'z') or center (a group)")
        if axis is not None and axis not in _AXES:
            raise ParameterError(f"axis={axis!r}; use 'x', 'y' or 'z'")
        if center is not None and len(center) == 0:
            raise SelectionError("the --center selection matches no atoms; check it")
        if grouping not in ("atoms", "residues"):
            raise ParameterError(f"grouping={grouping!r}; use 'atoms' or 'residues'")
        dims = u.dimensions
        has_box = dims is not None and np.all(np.asarray(dims[:3]) > 0)
        if axis is not None:
            if not has_box:
                raise ParameterError("a profile along an axis needs a periodic box; "
                                     "use --center for a radial profile, or a trajectory with a box")
            if not np.allclose(dims[3:], 90.0):
                raise ParameterError("profiles along an axis need an orthorhombic box")
        self._groups = groups
        self.names = list(names) if names is not None else [f"s{k}" for k in np.arange(len(groups))]
        self.axis = axis
        self._dim = _AXES.get(axis)
        self._center = center
        self.grouping = grouping
        if range is None:
            if axis is not None:
                range = (0.0, float(dims[self._dim]))
            else:
                if not has_box:
                    raise ParameterError("give range=(0, rmax) for a radial profile without a box")
                range = (0.0, box_half_width(dims))
        lo, hi = (float(v) for v in range)
        if not hi > lo:
            raise ParameterError(f"range={range} must be increasing")
        if bins is None:
            if not binsize > 0:
                raise ParameterError(f"binsize={binsize} must be positive")
            bins = int((hi - lo) // binsize)
        if int(bins) < 1:
            raise ParameterError(f"{bins} bins: binsize is larger than the range")
        self.edges = np.linspace(lo, hi, int(bins) + 1)

    def _prepare(self):
        shape = (len(self._groups), len(self.edges) - 1)
        for key in ("number", "mass", "number_sq", "mass_sq"):
            self.results[key] = np.zeros(shape)
        self.results.n_frames_used = np.zeros(1)
        self.results.volume_sum = np.zeros(1)

    def _coords(self, g, box):
        if self.grouping == "atoms":
            pos, w = g.positions.astype(np.float64), g.masses.astype(np.float64)
        else:
            pos = g.center_of_mass(compound="residues").astype(np.float64)
            w = g.total_mass(compound="residues")
        return pos, w

    def _single_frame(self):
        box = self._ts.dimensions
        r = self.results
        if self._dim is not None:
            L = box[:3]
            slab = L[0] * L[1] * L[2] / L[self._dim] * np.diff(self.edges)
        else:
            from MDAnalysis.lib.distances import minimize_vectors

            c = self._center.center_of_mass().astype(np.float64)
            slab = 4.0 * np.pi * np.diff(self.edges ** 3) / 3.0
        for s, g in enumerate(self._groups):
            pos, w = self._coords(g, box)
            if self._dim is not None:
                x = pos[:, self._dim]
                x = x - np.floor(x / box[self._dim]) * box[self._dim]  # wrap into [0, L)
            else:
                d = pos - c
                if box is not None:
                    d = minimize_vectors(d.astype(np.float32), box).astype(np.float64)
                x = np.sqrt(np.einsum("ij,ij->i", d, d))
            hn, _ = np.histogram(x, bins=self.edges)
            hm, _ = np.histogram(x, bins=self.edges, weights=w)
            hn = hn / slab
            hm = hm / slab * AMU_PER_A3_TO_G_PER_CM3
            r.number[s] += hn
            r.mass[s] += hm
            r.number_sq[s] += hn ** 2
            r.mass_sq[s] += hm ** 2
        r.n_frames_used += 1
        r.volume_sum += self._ts.volume if box is not None else 0.0

    def _get_aggregator(self):
        s = ResultsGroup.ndarray_sum
        return ResultsGroup(lookup={k: s for k in ("number", "mass", "number_sq", "mass_sq",
                                                   "n_frames_used", "volume_sum")})

    def _conclude(self):
        r = self.results
        nf = float(r.n_frames_used[0])
        r.number_density = r.number / nf
        r.mass_density = r.mass / nf
        r.number_density_stddev = np.sqrt(np.maximum(r.number_sq / nf - r.number_density ** 2, 0))
        r.mass_density_stddev = np.sqrt(np.maximum(r.mass_sq / nf - r.mass_density ** 2, 0))
        r.edges = self.edges
        r.centers = 0.5 * (self.edges[1:] + self.edges[:-1])
        r.species = list(self.names)
        r.mode = "axis" if self._dim is not None else "radial"
        r.axis = self.axis

    def plot(self, ax=None, quantity="number_density"):
        """Profiles of every species (returns Axes)."""
        from .plots import plot_profiles

        return plot_profiles(self.results, ax=ax, quantity=quantity)
