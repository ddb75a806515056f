"""Pair-distance histograms with bounded memory.

MDAnalysis' ``capped_distance`` falls back to a full N×M distance matrix
when the cutoff is a large fraction of the box, which at half the box (the
range Kirkwood–Buff integrals need) is a memory wall for 10⁴–10⁵ beads.
The functions here never hold more than ``max_elements`` distances at a
time: rows of the reference set are processed in chunks with
:func:`MDAnalysis.lib.distances.distance_array` (dense, for long ranges) or
:func:`MDAnalysis.lib.distances.capped_distance` with ``method='nsgrid'``
(sparse, for short ranges), and each chunk is binned immediately with
:func:`numpy.bincount` on uniform bins.

All lengths are in the units of the positions (Å for MDAnalysis).
"""

from __future__ import annotations

import numpy as np

__all__ = ["pair_histogram", "box_half_width", "DEFAULT_MAX_ELEMENTS"]

#: Default number of pair distances held in memory at once (8 MiB of float64).
DEFAULT_MAX_ELEMENTS = 1 << 20


def box_half_width(dimensions) -> float:
    """Half the smallest perpendicular width of a periodic cell.

    Parameters
    ----------
    dimensions : array_like
        ``[lx, ly, lz, alpha, beta, gamma]`` (MDAnalysis convention, Å, degrees).

    Returns
    -------
    float
        The largest distance up to which minimum-image distances are exact.
    """
    from MDAnalysis.lib.mdamath import triclinic_vectors

    a, b, c = triclinic_vectors(np.asarray(dimensions, dtype=np.float64))
    volume = abs(np.dot(a, np.cross(b, c)))
    widths = [volume / np.linalg.norm(np.cross(b, c)),
              volume / np.linalg.norm(np.cross(c, a)),
              volume / np.linalg.norm(np.cross(a, b))]
    return 0.5 * float(min(widths))


_TRI_CACHE: dict = {}


def _lower_mask(k):
    """Boolean (k, k) mask of the lower triangle including the diagonal (cached)."""
    m = _TRI_CACHE.get(k)
    if m is None:
        if len(_TRI_CACHE) > 8:
            _TRI_CACHE.clear()
        m = _TRI_CACHE[k] = np.tri(k, dtype=bool)
    return m


def _bin_into(counts, d, inv_dr, nbins):
    """Add distances ``d`` (any shape, modified in place) to ``counts``."""
    d = d.ravel()
    d *= inv_dr
    np.minimum(d, nbins, out=d)  # out-of-range (and inf) -> overflow bin
    idx = d.astype(np.intp)
    counts += np.bincount(idx, minlength=nbins + 1)[: nbins + 1]


def pair_histogram(a, b=None, *, rmax, nbins, box, exclude_diagonal=False,
                   method="auto", max_elements=DEFAULT_MAX_ELEMENTS):
    """Histogram of pair distances on uniform bins ``[0, rmax)``.

    Parameters
    ----------
    a : (n, 3) array
        Reference positions.
    b : (m, 3) array or None
        Configuration positions.  ``None`` means pairs *within* ``a``, each
        unordered pair ``i < j`` counted once.
    rmax : float
        Upper edge of the last bin (length unit of the positions).
    nbins : int
        Number of bins of width ``rmax / nbins``.
    box : array_like or None
        MDAnalysis ``dimensions``; ``None`` for no periodic boundaries.
    exclude_diagonal : bool
        With ``b`` given and ``len(a) == len(b)``, skip the pairs ``(i, i)``
        (the same particle in two configurations, as in the distinct van
        Hove function).
    method : {'auto', 'dense', 'nsgrid'}
        ``'dense'`` chunks rows of ``distance_array``; ``'nsgrid'`` chunks
        rows of ``capped_distance(method='nsgrid')``; ``'auto'`` picks
        ``'nsgrid'`` when the cutoff sphere holds less than 5 % of the box.
    max_elements : int
        Upper bound on the distances held in memory at once.

    Returns
    -------
    numpy.ndarray of int64, shape (nbins,)
        Pair counts per bin (pairs at ``r >= rmax`` are dropped).
    """
    from MDAnalysis.lib.distances import capped_distance, distance_array

    a = np.ascontiguousarray(a, dtype=np.float32)
    same = b is None
    b = a if same else np.ascontiguousarray(b, dtype=np.float32)
    if exclude_diagonal and (same or len(a) != len(b)):
        raise ValueError("exclude_diagonal needs two configurations of equal size")
    nbins = int(nbins)
    rmax = float(rmax)
    inv_dr = nbins / rmax
    counts = np.zeros(nbins + 1, dtype=np.int64)
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return counts[:nbins]

    if method == "auto":
        method = "dense"
        if box is not None:
            volume = float(np.prod(np.asarray(box)[:3]))
            if 4.0 / 3.0 * np.pi * rmax ** 3 < 0.05 * volume:
                method = "nsgrid"
    if method not in ("dense", "nsgrid"):
        raise ValueError(f"unknown histogram method {method!r}")

    rows = max(1, int(max_elements) // max(m, 1))
    if method == "nsgrid":
        # the expected number of pairs per row is what bounds memory here
        if box is not None:
            frac = min(1.0, 4.0 / 3.0 * np.pi * rmax ** 3 / float(np.prod(np.asarray(box)[:3])))
            rows = max(1, int(max_elements / max(1.0, 2.0 * frac * m)))
    for start in range(0, n, rows):
        stop = min(n, start + rows)
        if method == "dense":
            cols = start if same else 0
            d = distance_array(a[start:stop], b[cols:], box=box)
            if same:
                k = stop - start
                d[:, :k][_lower_mask(k)] = np.inf  # keep j > i only
            elif exclude_diagonal:
                k = np.arange(stop - start)
                d[k, start + k] = np.inf
            _bin_into(counts, d, inv_dr, nbins)
        else:
            pairs, d = capped_distance(a[start:stop], b, max_cutoff=rmax, box=box,
                                       method="nsgrid", return_distances=True)
            if same:
                keep = pairs[:, 1] > pairs[:, 0] + start
                d = d[keep]
            elif exclude_diagonal:
                keep = pairs[:, 1] != pairs[:, 0] + start
                d = d[keep]
            if len(d):
                _bin_into(counts, np.array(d, dtype=np.float64), inv_dr, nbins)
    return counts[:nbins]
