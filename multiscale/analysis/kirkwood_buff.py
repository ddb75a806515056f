r"""Kirkwood–Buff integrals from a trajectory, with finite-size corrections.

The analysis class :class:`KirkwoodBuff` histograms pair distances between
species (atoms, or molecule centres by residue) out to half the box with
bounded memory, normalises the radial distribution functions, applies the
closed-box correction of Ganguly and van der Vegt, and integrates them in
three ways: the running integral :math:`G(R)`, the finite-volume integral
of Krüger et al. (extrapolated to :math:`G^\infty`), and the direct
:math:`u_2` estimator of Krüger and Vlugt.  Error bars come from blocks of
frames.

The integrators are plain functions on a uniform histogram grid so they can
be used (and tested) on analytic RDFs:

* :func:`running_kbi`, :func:`finite_volume_kbi`, :func:`u2_kbi`,
* :func:`extrapolate_kbi`, :func:`ganguly_correction`.

Units: the integrator functions work in whatever unit their grid is in.
:class:`KirkwoodBuff` takes and returns lengths in the trajectory's own
length unit (nm for GROMACS files, Å for in-memory or PDB/DCD/LAMMPS
trajectories; see :mod:`.units`), so ``G_inf`` is in nm³ for a GROMACS
trajectory; ``results.units`` names the unit of every result.

References
----------
J. G. Kirkwood and F. P. Buff, J. Chem. Phys. 19, 774 (1951).
P. Ganguly and N. F. A. van der Vegt, J. Chem. Theory Comput. 9, 1347 (2013).
P. Krüger, S. K. Schnell, D. Bedeaux, S. Kjelstrup, T. J. H. Vlugt and
J.-M. Simon, J. Phys. Chem. Lett. 4, 235 (2013).
P. Krüger and T. J. H. Vlugt, Phys. Rev. E 97, 051301(R) (2018).
"""

from __future__ import annotations

import warnings

import numpy as np
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.analysis.results import ResultsGroup

from ..errors import ParameterError, SelectionError
from ._checks import CheckedFrames, atom_groups, check_memory, integer, real
from ._histogram import DEFAULT_MAX_ELEMENTS, box_half_width, pair_histogram
from .units import resolve_units

__all__ = [
    "KirkwoodBuff",
    "running_kbi",
    "finite_volume_kbi",
    "u2_kbi",
    "extrapolate_kbi",
    "ganguly_correction",
    "shell_moments",
    "NORMALISATIONS",
]

#: RDF normalisations: ``"N_iN_j/V"`` (ideal-gas tail 1 - 1/N for i = j,
#: the one the Ganguly–van der Vegt correction is derived for) and
#: ``"N_i(N_j-1)/V"`` (tail 1 for i = j; MDAnalysis InterRDF with
#: ``exclusion_block=(1, 1)``).  Both agree for i != j.
NORMALISATIONS = ("N_iN_j/V", "N_i(N_j-1)/V")
METHODS = ("extrapolation", "u2", "running")
CORRECTIONS = ("ganguly", "none")
HISTOGRAM_METHODS = ("auto", "dense", "nsgrid")
#: power of the length unit of each dimensional result (0: dimensionless)
RESULT_LENGTH_POWERS = {
    "volume": 3, "densities": -3, "edges": 1, "r": 1, "R": 1, "fit_range": 1,
    "frame_volumes": 3, "running_kbi": 3, "running_kbi_raw": 3, "fv_kbi": 3, "u2": 3,
    "G_inf": 3, "G_inf_err": 3, "G_inf_extrapolation": 3, "G_inf_extrapolation_err": 3,
    "G_inf_u2": 3, "G_inf_u2_err": 3, "G_inf_running": 3, "G_inf_running_err": 3,
    "G_inf_jackknife": 3, "F_inf": 4, "rdf": 0, "rdf_raw": 0, "rdf_nn": 0,
}


# --------------------------------------------------------------------------
# integrators on a histogram grid
# --------------------------------------------------------------------------
def shell_moments(edges, power):
    r"""Exact bin moments :math:`\int_{r_m}^{r_{m+1}} 4\pi r^p\,dr` for each bin.

    Parameters
    ----------
    edges : (n+1,) array
        Bin edges.
    power : int
        The power :math:`p`.

    Returns
    -------
    (n,) array
    """
    e = np.asarray(edges, dtype=np.float64)
    q = power + 1
    return 4.0 * np.pi * (e[1:] ** q - e[:-1] ** q) / q


def running_kbi(edges, h):
    r"""Running Kirkwood–Buff integral on the bin edges.

    .. math:: G(R) = 4\pi \int_0^R h(r)\, r^2\, dr,\qquad h = g - 1,

    with :math:`h` constant within each bin and the shell volume exact.

    Parameters
    ----------
    edges : (n+1,) array
        Bin edges (length).
    h : (..., n) array
        Total correlation function per bin.

    Returns
    -------
    (..., n) array
        :math:`G(R)` at ``R = edges[1:]`` (length³).
    """
    return np.cumsum(np.asarray(h) * shell_moments(edges, 2), axis=-1)


def finite_volume_kbi(edges, h):
    r"""Finite-volume KBI of a sphere of diameter :math:`L` (Krüger et al. 2013).

    .. math::

       G(L) = \int_0^L 4\pi r^2 h(r)\, w(r/L)\, dr,\qquad
       w(x) = 1 - \tfrac{3}{2}x + \tfrac{1}{2}x^3,

    evaluated at every ``L = edges[1:]`` in O(n) from running moments
    (:math:`h` constant within a bin, the polynomial weight integrated
    exactly).  For large :math:`L`, :math:`G(L) = G^\infty + F^\infty/L`.

    Parameters
    ----------
    edges : (n+1,) array
        Bin edges (length).
    h : (..., n) array
        Total correlation function per bin.

    Returns
    -------
    (..., n) array
        :math:`G(L)` (length³).
    """
    h = np.asarray(h, dtype=np.float64)
    L = np.asarray(edges, dtype=np.float64)[1:]
    s2 = np.cumsum(h * shell_moments(edges, 2), axis=-1)
    s3 = np.cumsum(h * shell_moments(edges, 3), axis=-1)
    s5 = np.cumsum(h * shell_moments(edges, 5), axis=-1)
    return s2 - 1.5 * s3 / L + 0.5 * s5 / L ** 3


def u2_kbi(edges, h):
    r"""Direct estimator of :math:`G^\infty` from a sphere of diameter :math:`L`.

    .. math::

       G^\infty \approx \int_0^L 4\pi r^2 h(r)\, u_2(r/L)\, dr,\qquad
       u_2(x) = 1 - \tfrac{23}{8}x^3 + \tfrac{3}{4}x^4 + \tfrac{9}{8}x^5

    (Krüger and Vlugt 2018), at every ``L = edges[1:]``, O(n).

    Parameters
    ----------
    edges : (n+1,) array
        Bin edges (length).
    h : (..., n) array
        Total correlation function per bin.

    Returns
    -------
    (..., n) array
        Estimate of :math:`G^\infty` for each :math:`L` (length³).
    """
    h = np.asarray(h, dtype=np.float64)
    L = np.asarray(edges, dtype=np.float64)[1:]
    s = {p: np.cumsum(h * shell_moments(edges, p), axis=-1) for p in (2, 5, 6, 7)}
    return (s[2] - 23.0 / 8.0 * s[5] / L ** 3 + 0.75 * s[6] / L ** 4
            + 9.0 / 8.0 * s[7] / L ** 5)


def extrapolate_kbi(L, G_L, fit_range):
    r"""Extrapolate finite-volume KBIs to the thermodynamic limit.

    Fits :math:`L\,G(L) = G^\infty L + F^\infty` by least squares over
    ``fit_range[0] <= L <= fit_range[1]``; the slope is :math:`G^\infty`.

    Parameters
    ----------
    L : (n,) array
        Sphere diameters (length).
    G_L : (..., n) array
        Finite-volume KBIs (length³).
    fit_range : (float, float)
        Range of :math:`L` used in the fit (length).

    Returns
    -------
    G_inf : (...) array
        Slope (length³).
    F_inf : (...) array
        Intercept (length⁴), the surface term.
    """
    L = np.asarray(L, dtype=np.float64)
    sel = (L >= fit_range[0]) & (L <= fit_range[1])
    if sel.sum() < 2:
        raise ParameterError(
            f"the KBI fit range {tuple(fit_range)} holds fewer than two points of L; "
            "widen --fit-range or use more bins")
    x = L[sel]
    y = np.asarray(G_L)[..., sel] * x
    A = np.vstack([x, np.ones_like(x)]).T
    coef, *_ = np.linalg.lstsq(A, np.moveaxis(y, -1, 0).reshape(len(x), -1), rcond=None)
    shape = np.asarray(G_L).shape[:-1]
    return coef[0].reshape(shape), coef[1].reshape(shape)


def ganguly_correction(edges, g, n_j, volume, same):
    r"""Closed-box RDF correction of Ganguly and van der Vegt (2013).

    .. math::

       g^{GV}_{ij}(r) = g_{ij}(r)\,
       \frac{N_j (1 - V_s/V)}{N_j (1 - V_s/V) - \Delta N_{ij}(r) - \delta_{ij}},
       \qquad V_s = \tfrac{4}{3}\pi r^3,\quad
       \Delta N_{ij}(r) = \rho_j \int_0^r 4\pi r'^2 (g_{ij} - 1)\, dr'.

    Valid only for :math:`g` normalised by :math:`N_i N_j / V` (for
    :math:`i=j` its tail is :math:`1 - 1/N`); convert first otherwise.
    :math:`\Delta N` is evaluated at each bin centre; ``volume`` is the
    (mean) box volume.

    Parameters
    ----------
    edges : (n+1,) array
        Bin edges (length).
    g : (n,) array
        RDF normalised by :math:`N_i N_j / V`.
    n_j : int
        Number of particles of species j.
    volume : float
        Box volume (length³).
    same : bool
        ``True`` for i = j (the Kronecker delta).

    Returns
    -------
    (n,) array
        Corrected RDF.
    """
    g = np.asarray(g, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    shells = shell_moments(e, 2)
    h = g - 1.0
    # running excess number to the centre of each bin
    r_c = 0.5 * (e[1:] + e[:-1])
    inner = np.concatenate(([0.0], np.cumsum(h * shells)[:-1]))
    half = h * 4.0 * np.pi * (r_c ** 3 - e[:-1] ** 3) / 3.0
    delta_n = n_j / volume * (inner + half)
    free = n_j * (1.0 - 4.0 * np.pi * r_c ** 3 / (3.0 * volume))
    denom = free - delta_n - (1.0 if same else 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # the correction is undefined where the remaining particle count is <= 0
        return np.where(denom > 0, g * free / denom, np.nan)


# --------------------------------------------------------------------------
# the analysis
# --------------------------------------------------------------------------
class KirkwoodBuff(CheckedFrames, AnalysisBase):
    r"""Kirkwood–Buff integrals between species of a periodic trajectory.

    For each pair of species :math:`(i, j)` the radial distribution
    function is histogrammed out to ``rmax`` (default: half the box), then

    .. math::

       G_{ij}(R) = 4\pi\int_0^R [g_{ij}(r) - 1]\, r^2\, dr,\qquad
       G_{ij}(L) = \int_0^L 4\pi r^2 [g_{ij}(r) - 1]\, w(r/L)\, dr,

    and :math:`G^\infty_{ij}` is estimated by the slope of :math:`L G(L)`
    against :math:`L` (``method='extrapolation'``), by the :math:`u_2`
    estimator at the largest :math:`L` (``'u2'``), or by the mean of the
    running integral over ``fit_range`` (``'running'``).  The RDF used for
    the integrals is corrected for the closed box (Ganguly–van der Vegt)
    unless ``correction='none'``.

    Parameters
    ----------
    groups : sequence of AtomGroup
        One group per species, all from one Universe, pairwise disjoint.
    names : sequence of str, optional
        Species names (default ``"s0", "s1", ...``).
    by : {'atoms', 'residues'}
        Particles are atoms, or residue centres (molecules made whole by
        minimum image relative to their first atom, then averaged).
    center : {'mass', 'geometry'}
        Weights of the residue centres (``by='residues'`` only).
    rmax : float, optional
        Largest distance (``length_unit``).  Default: 0.49 × the smallest box width of
        the first frame (so a fluctuating NPT box stays valid); must not
        exceed half the box in any frame.
    nbins : int
        Number of histogram bins on ``[0, rmax)``.
    normalisation : {'N_iN_j/V', 'N_i(N_j-1)/V'}
        Normalisation of the reported raw RDF ``results.rdf_raw``.
    correction : {'ganguly', 'none'}
        Closed-box correction applied to the RDF that is integrated.  It is
        always computed from the :math:`N_iN_j/V`-normalised RDF (where it
        is valid) whatever ``normalisation`` is.
    method : {'extrapolation', 'u2', 'running'}
        Estimator reported as ``results.G_inf``.
    fit_range : (float, float), optional
        Range of :math:`L` (or :math:`R` for ``'running'``) in ``length_unit``.
        Default: ``(0.5 rmax, rmax)``.
    n_blocks : int
        Number of contiguous frame blocks for the standard errors.
    max_elements : int
        Pair distances held in memory at once (see :mod:`._histogram`).
    histogram_method : {'auto', 'dense', 'nsgrid'}
        Passed to :func:`._histogram.pair_histogram`.
    length_unit : str, optional
        Unit of the lengths given and returned (default: the trajectory's,
        see :mod:`.units`).
    memory_budget : int, optional
        Refuse to start when the predicted memory (:meth:`predicted_memory`)
        exceeds this many bytes (default :data:`._checks.MEMORY_BUDGET`, 1 GiB).

    Attributes
    ----------
    results.species : list of str
    results.counts : (n,) array — particles per species.
    results.length_unit : str — the length unit L of every result below.
    results.units : dict — unit of each result (``{"G_inf": "nm^3", ...}``).
    results.volume : float — mean box volume (L³).
    results.densities : (n,) array — number densities (L⁻³).
    results.edges : (nbins+1,) array — bin edges (L); ``results.r`` centres.
    results.R : (nbins,) array — upper bin edges, where G(R) and G(L) are given (L).
    results.rdf_raw : (n, n, nbins) array — RDF in ``normalisation``.
    results.rdf : (n, n, nbins) array — RDF that is integrated (corrected).
    results.running_kbi, results.running_kbi_raw : (n, n, nbins) — G(R) (L³).
    results.fv_kbi : (n, n, nbins) — finite-volume G(L) (L³).
    results.u2 : (n, n, nbins) — u2 estimate for each L (L³).
    results.G_inf, results.G_inf_err : (n, n) — chosen estimator and its
        block standard error (L³); also ``G_inf_extrapolation``,
        ``G_inf_u2``, ``G_inf_running`` and their ``*_err``.
    results.G_inf_jackknife : (n_blocks, n, n) — the chosen estimator with one
        frame block left out, for errors of functions of the whole G matrix
        (:func:`.structure_factor.jackknife_error`; NaN with fewer than two blocks) (L³).
    results.F_inf : (n, n) — surface term from the extrapolation (L⁴).
    results.frame_counts : (n_frames, n_pairs, nbins) int — raw per-frame
        pair counts (unordered pairs for i = j); ``results.frame_volumes``.

    Notes
    -----
    Supports ``backend='multiprocessing'`` and ``'dask'``: the only
    accumulators are the per-frame histograms, stacked in frame order.
    """

    _analysis_algorithm_is_parallelizable = True

    @classmethod
    def get_supported_backends(cls):
        return ("serial", "multiprocessing", "dask")

    def __init__(self, groups, names=None, by="atoms", center="mass", rmax=None,
                 nbins=200, normalisation="N_iN_j/V", correction="ganguly",
                 method="extrapolation", fit_range=None, n_blocks=10,
                 max_elements=DEFAULT_MAX_ELEMENTS, histogram_method="auto",
                 length_unit=None, memory_budget=None, **kwargs):
        groups = atom_groups(groups)
        u = groups[0].universe
        super().__init__(u.trajectory, **kwargs)
        if by not in ("atoms", "residues"):
            raise ParameterError(f"by={by!r} is not valid; use 'atoms' or 'residues'")
        if center not in ("mass", "geometry"):
            raise ParameterError(f"center={center!r} is not valid; use 'mass' or 'geometry'")
        if normalisation not in NORMALISATIONS:
            raise ParameterError(f"normalisation={normalisation!r}; use one of {NORMALISATIONS}")
        if correction not in CORRECTIONS:
            raise ParameterError(f"correction={correction!r}; use one of {CORRECTIONS}")
        if method not in METHODS:
            raise ParameterError(f"method={method!r}; use one of {METHODS}")
        if histogram_method not in HISTOGRAM_METHODS:
            raise ParameterError(f"histogram_method={histogram_method!r}; "
                                 f"use one of {HISTOGRAM_METHODS}")
        nbins = integer(nbins, "nbins", minimum=2)
        self.n_blocks = integer(n_blocks, "n_blocks", minimum=1)
        self.max_elements = integer(max_elements, "max_elements", minimum=1)
        self.memory_budget = memory_budget
        self.nbins = nbins
        self.pairs = [(i, j) for i in range(len(groups)) for j in range(i, len(groups))]
        self._groups = groups
        self._check_memory(1)  # before any bin array is made
        if u.dimensions is None or np.any(np.asarray(u.dimensions[:3]) <= 0):
            raise ParameterError(
                "the trajectory has no periodic box: Kirkwood-Buff integrals need one; "
                "use a trajectory written with box dimensions")
        self.units = resolve_units(u, length_unit)
        self._by = by
        self._center = center
        if names is None:
            names = [f"s{k}" for k in range(len(groups))]
        elif isinstance(names, str):
            raise ParameterError("names must be a list of strings, one per species")
        self.names = [str(v) for v in names]
        if len(self.names) != len(groups):
            raise ParameterError("give one name per species selection")
        self._check_disjoint()
        half = box_half_width(u.dimensions)  # Å
        ul = self.units.length
        if rmax is None:
            rmax_a = 0.98 * half
        else:
            rmax_a = self.units.from_user(real(rmax, "rmax", positive=True))
        if rmax_a > half * (1 + 1e-6):  # float32 boxes
            raise ParameterError(
                f"rmax={self.units.to_user(rmax_a):.4g} {ul} exceeds half the box "
                f"({self.units.to_user(half):.4g} {ul}); minimum-image distances are wrong "
                "beyond it: pass a smaller rmax")
        self._rmax = rmax_a                       # Å, what MDAnalysis works in
        self.rmax = self.units.to_user(rmax_a)    # the user's length unit
        self._edges = np.linspace(0.0, rmax_a, nbins + 1)
        self.edges = self.units.to_user(self._edges)
        self.normalisation = normalisation
        self.correction = correction
        self.method = method
        if fit_range is None:
            self._fit_range = (0.5 * rmax_a, rmax_a)
        else:
            try:
                lo, hi = fit_range
            except (TypeError, ValueError):
                raise ParameterError(f"fit_range={fit_range!r} must be two numbers (lo, hi)") from None
            lo, hi = real(lo, "fit_range[0]"), real(hi, "fit_range[1]")
            if not 0 <= lo < hi:
                raise ParameterError(f"fit_range=({lo:g}, {hi:g}) must be increasing and >= 0")
            self._fit_range = (self.units.from_user(lo), self.units.from_user(hi))
        self.fit_range = tuple(self.units.to_user(v) for v in self._fit_range)
        self.histogram_method = histogram_method

    # ---------------------------------------------------------------- helpers
    def _check_disjoint(self):
        key = "ix" if self._by == "atoms" else "resindices"
        sets = [set(getattr(g, key) if self._by == "atoms" else g.residues.resindices)
                for g in self._groups]
        for i in range(len(sets)):
            for j in range(i + 1, len(sets)):
                if sets[i] & sets[j]:
                    raise SelectionError(
                        f"species {self.names[i]!r} and {self.names[j]!r} overlap; "
                        "make the selections disjoint")

    def _n_particles(self, g):
        return len(g) if self._by == "atoms" else len(g.residues)

    def _positions(self, g, box):
        if self._by == "atoms":
            return g.positions
        from MDAnalysis.lib.distances import minimize_vectors

        pos = g.positions.astype(np.float64)
        resix = g.resindices
        uniq, inv = np.unique(resix, return_inverse=True)
        first = np.zeros(len(uniq), dtype=np.intp)
        # index of the first atom of each residue within g
        first[inv[::-1]] = np.arange(len(g))[::-1]
        rel = minimize_vectors((pos - pos[first[inv]]).astype(np.float32), box)
        whole = pos[first[inv]] + rel
        w = g.masses.astype(np.float64) if self._center == "mass" else np.ones(len(g))
        wsum = np.bincount(inv, weights=w)
        if np.any(wsum <= 0):
            raise ParameterError("a residue has zero total mass; use center='geometry'")
        c = np.stack([np.bincount(inv, weights=w * whole[:, k]) for k in range(3)], axis=1)
        return (c / wsum[:, None]).astype(np.float32)

    def predicted_memory(self, n_frames):
        """Predicted peak memory (bytes) of the histograms and results for ``n_frames``.

        Per-frame pair counts (int64, frames x pairs x bins), about twelve
        (species x species x bins) float64 arrays for each of the
        ``n_blocks + 1`` estimates, and the ``max_elements`` distances of a chunk.
        """
        n = len(self._groups)
        per_bins = 8 * self.nbins * (n_frames * len(self.pairs) + 12 * n * n * (self.n_blocks + 1))
        return per_bins + 3 * 8 * self.max_elements

    def _check_memory(self, n_frames):
        check_memory(self.predicted_memory(n_frames), self.memory_budget,
                     f"KirkwoodBuff with {self.nbins} bins over {n_frames} frame(s)")

    # ---------------------------------------------------------- AnalysisBase
    def _prepare(self):
        self._check_memory(self.n_frames)
        self.results.frame_counts = np.zeros((self.n_frames, len(self.pairs), self.nbins),
                                             dtype=np.int64)
        self.results.frame_volumes = np.zeros(self.n_frames)

    def _single_frame(self):
        box = self._ts.dimensions
        if box is None or np.any(box[:3] <= 0):
            raise ParameterError(
                f"frame {self._ts.frame} has no periodic box; KBI needs one in every frame")
        if self._rmax > box_half_width(box) * (1 + 1e-6):
            raise ParameterError(
                f"rmax={self.rmax:.4g} {self.units.length} exceeds half the box in frame "
                f"{self._ts.frame}; pass a smaller rmax")
        pos = [self._positions(g, box) for g in self._groups]
        for p, (i, j) in enumerate(self.pairs):
            self.results.frame_counts[self._frame_index, p] = pair_histogram(
                pos[i], None if i == j else pos[j], rmax=self._rmax, nbins=self.nbins,
                box=box, method=self.histogram_method, max_elements=self.max_elements)
        self.results.frame_volumes[self._frame_index] = self._ts.volume

    def _get_aggregator(self):
        return ResultsGroup(lookup={"frame_counts": ResultsGroup.ndarray_vstack,
                                    "frame_volumes": ResultsGroup.ndarray_hstack})

    def _estimate(self, counts, volume):
        """Full pipeline on summed counts of ``nf`` frames -> dict of arrays."""
        counts, nf = counts
        n = len(self._groups)
        N = np.array([self._n_particles(g) for g in self._groups], dtype=np.float64)
        shells = shell_moments(self._edges, 2)
        shape = (n, n, self.nbins)
        g_nn = np.zeros(shape)
        g_raw = np.zeros(shape)
        g_cor = np.zeros(shape)
        for p, (i, j) in enumerate(self.pairs):
            ordered = counts[p] * (2.0 if i == j else 1.0)
            g = ordered / (nf * shells * N[i] * N[j] / volume)
            g_nn[i, j] = g_nn[j, i] = g
            if i == j and self.normalisation == "N_i(N_j-1)/V":
                raw = g * N[j] / (N[j] - 1.0) if N[j] > 1 else np.full_like(g, np.nan)
            else:
                raw = g
            g_raw[i, j] = g_raw[j, i] = raw
            if self.correction == "ganguly":
                c = ganguly_correction(self._edges, g, N[j], volume, same=(i == j))
            else:
                c = raw
            g_cor[i, j] = g_cor[j, i] = c
        h = g_cor - 1.0
        R = self._edges[1:]
        out = {"rdf_nn": g_nn, "rdf_raw": g_raw, "rdf": g_cor,
               "running_kbi": running_kbi(self._edges, h),
               "running_kbi_raw": running_kbi(self._edges, g_nn - 1.0),
               "fv_kbi": finite_volume_kbi(self._edges, h),
               "u2": u2_kbi(self._edges, h)}
        out["G_inf_extrapolation"], out["F_inf"] = extrapolate_kbi(R, out["fv_kbi"], self._fit_range)
        out["G_inf_u2"] = out["u2"][..., -1]
        win = (R >= self._fit_range[0]) & (R <= self._fit_range[1])
        out["G_inf_running"] = out["running_kbi"][..., win].mean(axis=-1)
        return out

    def pool(self, others):
        """Re-estimate from the frames of this run and of finished runs on the same system.

        Independent trajectories of one system (replicas, or segments of one run) are
        analysed separately and pooled here: their per-frame pair counts are stacked
        (this run's first) and every estimate, block error and jackknife estimate is
        recomputed as if one trajectory held all frames (the blocks then span the runs).

        Parameters
        ----------
        others : sequence of KirkwoodBuff
            Finished analyses with the same species counts, bins, range and options.

        Returns
        -------
        KirkwoodBuff
            ``self``, its results replaced by the pooled ones.

        Raises
        ------
        ParameterError
            A run that is not finished or differs in particles, bins, range or options.
        """
        runs = [self, *others]
        key = lambda k: (list(map(self._n_particles, k._groups)), k.nbins, float(k._rmax), k.pairs,  # noqa: E731
                         k.method, k.correction, k.normalisation, tuple(k._fit_range), k._by)
        for k in runs:
            if not hasattr(k, "_frame_volumes_raw"):
                raise ParameterError("pool() needs finished KirkwoodBuff runs: call run() first")
            if key(k) != key(self):
                raise ParameterError("pool() takes runs of the same system and options (particles, bins, "
                                     "rmax, method, correction, fit range)")
        self.results.frame_counts = np.concatenate([k._frame_counts_raw for k in runs], axis=0)
        self.results.frame_volumes = np.concatenate([k._frame_volumes_raw for k in runs])
        own = (self._frame_counts_raw, self._frame_volumes_raw)
        self._conclude()
        # pooling again starts from this run's own frames
        self._frame_counts_raw, self._frame_volumes_raw = own
        self.n_frames = len(self.results.frame_volumes)
        return self

    def _conclude(self):
        fc = self.results.frame_counts
        fv = self.results.frame_volumes
        self._frame_counts_raw, self._frame_volumes_raw = fc, np.array(fv, dtype=np.float64)
        nf = len(fv)
        n = len(self._groups)
        N = np.array([self._n_particles(g) for g in self._groups])
        volume = float(np.mean(fv))
        est = self._estimate((fc.sum(axis=0), nf), volume)
        nb = min(self.n_blocks, nf)
        blocks = [b for b in np.array_split(np.arange(nf), nb) if len(b)]
        keys = ("G_inf_extrapolation", "G_inf_u2", "G_inf_running")
        errs = {k: np.full((n, n), np.nan) for k in keys}
        jack = np.full((max(len(blocks), 1), n, n), np.nan)
        if len(blocks) >= 2:
            per = [self._estimate((fc[b].sum(axis=0), len(b)), float(np.mean(fv[b])))
                   for b in blocks]
            for k in keys:
                vals = np.array([p[k] for p in per])
                errs[k] = vals.std(axis=0, ddof=1) / np.sqrt(len(blocks))
            # leave-one-block-out estimates of the chosen G_inf: a function of the whole
            # matrix (S(0), Gamma) gets its error with the G covariance kept (jackknife)
            total = fc.sum(axis=0)
            for q, b in enumerate(blocks):
                rest = np.setdiff1d(np.arange(nf), b)
                jack[q] = self._estimate((total - fc[b].sum(axis=0), len(rest)),
                                         float(np.mean(fv[rest])))["G_inf_" + self.method]
        else:
            warnings.warn("fewer than two frame blocks: KBI error bars are NaN")
        rel_dv = float(np.std(fv) / volume) if nf > 1 else 0.0
        if self.correction == "ganguly" and rel_dv > 0.01:
            warnings.warn(f"the box volume fluctuates by {100 * rel_dv:.1f} %: the closed-box "
                          "(Ganguly-van der Vegt) correction assumes a fixed volume and uses "
                          "the mean; prefer an NVT trajectory")
        r = self.results
        r.species = list(self.names)
        r.counts = N
        r.volume = volume
        r.volume_rel_std = rel_dv
        r.densities = N / volume
        r.edges = self._edges
        r.r = 0.5 * (self._edges[1:] + self._edges[:-1])
        r.R = self._edges[1:]
        r.rdf_normalisation = self.normalisation
        r.correction = self.correction
        r.method = self.method
        r.fit_range = np.array(self._fit_range)
        r.n_blocks = len(blocks)
        for k, v in est.items():
            r[k] = v
        for k in keys:
            r[k + "_err"] = errs[k]
        r.G_inf = est["G_inf_" + self.method]
        r.G_inf_err = errs["G_inf_" + self.method]
        r.G_inf_jackknife = jack
        # MDAnalysis works in Å: hand every length-carrying result over in the user's unit
        u = self.units
        for key, power in RESULT_LENGTH_POWERS.items():
            if power:
                r[key] = u.to_user(np.asarray(r[key], dtype=np.float64), power)
        r.volume = float(r.volume)
        r.length_unit = u.length
        r.units = {key: (u.L(power) if power else "1") for key, power in RESULT_LENGTH_POWERS.items()}

    # ---------------------------------------------------------------- output
    def plot(self, ax=None, pair=None):
        """Running and finite-volume KBIs against R, one panel per pair.

        Returns
        -------
        list of matplotlib.axes.Axes
            One per pair (every pair i <= j, or only ``pair``).
        """
        from .plots import plot_kbi

        return plot_kbi(self.results, ax=ax, pair=pair)
