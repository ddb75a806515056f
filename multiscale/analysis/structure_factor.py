r"""Long-wavelength structure factors from Kirkwood–Buff integrals.

With number densities :math:`\rho_i`, :math:`\rho = \sum_i\rho_i`,
:math:`x_i = \rho_i/\rho` and the KB integrals :math:`G_{ij}`, the particle
number fluctuations of an open sub-volume are (Kirkwood and Buff 1951)

.. math::

   B_{ij} \equiv \frac{\langle\Delta N_i\,\Delta N_j\rangle}{\langle N\rangle}
         = x_i\delta_{ij} + \rho\,x_i x_j G_{ij}.

One species: :math:`S(0) = B_{11} = 1 + \rho G = \rho\,k_BT\kappa_T`.

Two species, Bhatia–Thornton number–concentration structure factors
(A. B. Bhatia and D. E. Thornton, Phys. Rev. B 2, 3004 (1970)), with
:math:`\Delta = G_{11} + G_{22} - 2G_{12}`:

.. math::

   S_{NN}(0) = \sum_{ij} B_{ij} = 1 + \rho\sum_{ij}x_ix_jG_{ij},\qquad
   S_{cc}(0) = x_2^2B_{11} + x_1^2B_{22} - 2x_1x_2B_{12}
             = x_1x_2\,(1 + \rho x_1x_2\Delta) = \frac{x_1x_2}{\Gamma},

   S_{Nc}(0) = x_2B_{11} - x_1B_{22} + (x_2 - x_1)B_{12}.

They obey the thermodynamic identities :math:`S_{NN}(0) = \rho k_BT\kappa_T
+ \delta^2 S_{cc}(0)` and :math:`S_{Nc}(0) = -\delta\,S_{cc}(0)` with the
dilatation factor :math:`\delta = \rho(\bar V_1 - \bar V_2)`; :math:`k_BT\kappa_T`,
:math:`\bar V_i` and :math:`\Gamma` come from :mod:`.thermo` (KB inversion).

Units: G in length³, densities in length⁻³ of the same length; every
structure factor is dimensionless, :math:`k_BT\kappa_T` is in length³.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .thermo import binary

__all__ = ["number_fluctuations", "s0_one_species", "bhatia_thornton", "s0_from_kbi", "jackknife_error"]


def number_fluctuations(G, densities):
    r"""The matrix :math:`B_{ij} = x_i\delta_{ij} + \rho x_i x_j G_{ij}`.

    Parameters
    ----------
    G : (n, n) array_like
        KB integrals (length³).
    densities : (n,) array_like
        Number densities (length⁻³).

    Returns
    -------
    (n, n) numpy.ndarray
        Dimensionless.
    """
    G = np.atleast_2d(np.asarray(G, dtype=np.float64))
    c = np.atleast_1d(np.asarray(densities, dtype=np.float64))
    n = len(c)
    if G.shape != (n, n):
        raise ParameterError(f"G must be {n}x{n} for {n} densities, got shape {G.shape}")
    if np.any(~np.isfinite(c)) or np.any(c <= 0) or not np.all(np.isfinite(G)):
        raise ParameterError("structure factors need positive densities and finite G")
    rho = c.sum()
    x = c / rho
    return np.diag(x) + rho * np.outer(x, x) * G


def s0_one_species(G, density, G_err=None):
    r""":math:`S(0) = 1 + \rho G^\infty` of a one-component fluid.

    Parameters
    ----------
    G : float
        :math:`G^\infty` (length³).
    density : float
        Number density (length⁻³).
    G_err : float, optional
        Standard error of G.

    Returns
    -------
    (float, float)
        S(0) (dimensionless) and its standard error (NaN without ``G_err``).
    """
    s0 = float(number_fluctuations([[G]], [density])[0, 0])
    err = float(density) * float(G_err) if G_err is not None else float("nan")
    return s0, err


def bhatia_thornton(G, densities):
    r"""Bhatia–Thornton :math:`S_{NN}(0)`, :math:`S_{cc}(0)`, :math:`S_{Nc}(0)` of a binary.

    Parameters
    ----------
    G : (2, 2) array_like
        KB integrals (length³).
    densities : (2,) array_like
        Number densities (length⁻³).

    Returns
    -------
    dict
        ``S_NN``, ``S_cc``, ``S_Nc`` (dimensionless), ``x1``, and from the KB
        inversion ``gamma``, ``kT_kappa_T`` (length³), ``rho_kT_kappa_T``
        (dimensionless) and ``delta`` = :math:`\rho(\bar V_1 - \bar V_2)`.
    """
    B = number_fluctuations(G, densities)
    if B.shape != (2, 2):
        raise ParameterError("Bhatia-Thornton structure factors need exactly two species")
    G = np.asarray(G, dtype=np.float64)
    c = np.asarray(densities, dtype=np.float64)
    rho = c.sum()
    x1, x2 = c / rho
    th = binary(G[0, 0], G[1, 1], G[0, 1], c[0], c[1])
    v1, v2 = th["partial_molar_volumes"]
    return {"S_NN": float(B.sum()),
            "S_cc": float(x2 * x2 * B[0, 0] + x1 * x1 * B[1, 1] - 2 * x1 * x2 * B[0, 1]),
            "S_Nc": float(x2 * B[0, 0] - x1 * B[1, 1] + (x2 - x1) * B[0, 1]),
            "x1": float(x1), "gamma": float(th["gamma"]),
            "kT_kappa_T": float(th["kT_kappa_T"]),
            "rho_kT_kappa_T": float(rho * th["kT_kappa_T"]),
            "delta": float(rho * (v1 - v2))}


def jackknife_error(values):
    r"""Jackknife standard error from leave-one-block-out estimates :math:`\theta_{(b)}`.

    .. math:: \sigma^2 = \frac{n_b - 1}{n_b}\sum_b (\theta_{(b)} - \bar\theta)^2

    Parameters
    ----------
    values : (n_b, ...) array_like
        One estimate per left-out block (any unit; the error has the same).

    Returns
    -------
    numpy.ndarray or float
        NaN where fewer than two finite estimates exist.
    """
    v = np.asarray(values, dtype=np.float64)
    nb = v.shape[0]
    if nb < 2 or not np.all(np.isfinite(v)):
        return np.full(v.shape[1:], np.nan) if v.ndim > 1 else float("nan")
    err = np.sqrt((nb - 1.0) / nb * ((v - v.mean(axis=0)) ** 2).sum(axis=0))
    return float(err) if v.ndim == 1 else err


def _jackknife(results, fn):
    """Jackknife error of ``fn(G)`` over ``results.G_inf_jackknife`` (NaN when absent)."""
    if "G_inf_jackknife" not in results:
        return float("nan")
    c = np.asarray(results.densities, dtype=np.float64)
    return jackknife_error([fn(np.asarray(Gj, dtype=np.float64), c) for Gj in results.G_inf_jackknife])


def s0_from_kbi(results):
    r"""Structure factors from :class:`~multiscale.analysis.KirkwoodBuff` results.

    One species: ``S0`` = :math:`1 + \rho G^\infty` and ``S0_err``.  Two
    species: the :func:`bhatia_thornton` dict, with ``S0`` =
    :math:`S_{NN}(0)`.  The errors ``S0_err`` (and ``gamma_err``) are jackknife
    errors over the frame blocks of the structure factor (and Gamma) itself,
    which keeps the covariance of the G_ij (``results.G_inf_jackknife``);
    ``S0_err_independent`` (and ``gamma_err_independent``) propagate the block
    errors of G as if independent (an overestimate of S_NN's error: the G_ij
    fluctuate together).  Without jackknife estimates the independent ones are
    used.  Both also give ``units`` (the length unit of ``kT_kappa_T`` when present)
    and ``error_method``.

    Raises
    ------
    ParameterError
        More than two species.
    """
    G = np.asarray(results.G_inf, dtype=np.float64)
    Ge = np.asarray(results.G_inf_err, dtype=np.float64)
    c = np.asarray(results.densities, dtype=np.float64)
    lu = results["length_unit"] if "length_unit" in results else "A"
    if len(c) == 1:
        s0, err = s0_one_species(G[0, 0], c[0], Ge[0, 0])
        jk = _jackknife(results, lambda g, cc: s0_one_species(g[0, 0], cc[0])[0])
        ok = np.isfinite(jk)
        return {"S0": s0, "S0_err": float(jk) if ok else err, "S0_err_independent": err,
                "kT_kappa_T": s0 / c[0], "error_method": "jackknife" if ok else "block",
                "units": {"S0": "1", "kT_kappa_T": f"{lu}^3"}}
    if len(c) != 2:
        raise ParameterError(f"structure factors are implemented for one or two species, "
                             f"not {len(c)}")
    out = bhatia_thornton(G, c)
    rho = c.sum()
    x = c / rho
    # dS_NN/dG_ij = rho x_i x_j (G_12 appears twice)
    w = rho * np.outer(x, x)
    out["S0"] = out["S_NN"]
    indep = float(np.sqrt(w[0, 0] ** 2 * Ge[0, 0] ** 2 + w[1, 1] ** 2 * Ge[1, 1] ** 2
                          + (2 * w[0, 1]) ** 2 * Ge[0, 1] ** 2))
    from .mutual import gamma_error

    g_indep = gamma_error(G, Ge, c)
    jk_s = _jackknife(results, lambda g, cc: float(number_fluctuations(g, cc).sum()))
    jk_g = _jackknife(results, lambda g, cc: float(binary(g[0, 0], g[1, 1], g[0, 1], cc[0], cc[1])["gamma"]))
    ok = bool(np.isfinite(jk_s) and np.isfinite(jk_g))
    out["S0_err"] = float(jk_s) if ok else indep
    out["gamma_err"] = float(jk_g) if ok else g_indep
    out["S0_err_independent"], out["gamma_err_independent"] = indep, g_indep
    out["error_method"] = "jackknife" if ok else "block"
    out["units"] = {k: "1" for k in ("S0", "S0_err", "S_NN", "S_cc", "S_Nc", "gamma", "gamma_err",
                                     "rho_kT_kappa_T", "delta", "x1")}
    out["units"]["kT_kappa_T"] = f"{lu}^3"
    return out
