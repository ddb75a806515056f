r"""Thermodynamics from Kirkwood–Buff integrals, and mutual diffusion.

Kirkwood–Buff inversion (Ben-Naim, *Molecular Theory of Solutions*, 2006,
ch. 4): with number densities :math:`c_i` and integrals :math:`G_{ij}`,

.. math::

   B_{ij} = c_i\delta_{ij} + c_i c_j G_{ij},\qquad A = B^{-1},

   kT\kappa_T = \frac{1}{\sum_{ij} c_i c_j A_{ij}},\qquad
   \bar V_i = \frac{\sum_j c_j A_{ij}}{\sum_{kl} c_k c_l A_{kl}},

   \frac{V}{kT}\left(\frac{\partial\mu_i}{\partial N_j}\right)_{T,V} = A_{ij},\qquad
   \left(\frac{\partial\mu_i}{\partial N_j}\right)_{T,P} =
   \left(\frac{\partial\mu_i}{\partial N_j}\right)_{T,V}
   - \frac{\bar V_i \bar V_j}{V\kappa_T}.

Binary closed forms (:math:`\Delta = G_{11}+G_{22}-2G_{12}`,
:math:`c = c_1 + c_2`):

.. math::

   \eta = c_1 + c_2 + c_1c_2\Delta,\quad
   \zeta = 1 + c_1G_{11} + c_2G_{22} + c_1c_2(G_{11}G_{22} - G_{12}^2),

   kT\kappa_T = \zeta/\eta,\quad
   \bar V_1 = \frac{1 + c_2(G_{22}-G_{12})}{\eta},\quad
   \Gamma = 1 + \left(\frac{\partial\ln\gamma_1}{\partial\ln x_1}\right)_{T,P}
          = \frac{1}{1 + c\,x_1x_2\Delta}.

Mutual diffusion: :math:`D_\mathrm{Fick} = \Gamma\,Đ`, with the
Maxwell–Stefan diffusivity from Darken's relation
:math:`Đ \approx x_2 D_{1,\mathrm{self}} + x_1 D_{2,\mathrm{self}}`.

Units: whatever the inputs carry — G in length³, c in length⁻³ give
:math:`kT\kappa_T` and :math:`\bar V_i` in length³ (per molecule).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = ["kb_inversion", "binary", "darken", "fick", "self_diffusion", "mutual_diffusion"]


def kb_inversion(G, densities):
    r"""n-component Kirkwood–Buff inversion.

    Parameters
    ----------
    G : (n, n) array_like
        Symmetric matrix of KBIs (length³).
    densities : (n,) array_like
        Number densities :math:`c_i` (length⁻³).

    Returns
    -------
    dict
        ``kT_kappa_T`` (length³), ``partial_molar_volumes`` (n,) (length³
        per molecule), ``dmu_dN_TV`` and ``dmu_dN_TP`` — the matrices
        :math:`(V/kT)\,\partial\mu_i/\partial N_j` (dimensionless), and
        ``gamma`` — the (n-1)×(n-1) thermodynamic-factor matrix
        :math:`\Gamma_{ij} = (x_i/kT)\,\partial\mu_i/\partial x_j` at constant
        T, P with :math:`x_n` eliminated (the scalar Γ for a binary).
    """
    G = np.asarray(G, dtype=np.float64)
    c = np.asarray(densities, dtype=np.float64)
    n = len(c)
    if G.shape != (n, n):
        raise ParameterError(f"G must be {n}x{n} for {n} densities, got shape {G.shape}")
    if np.any(c <= 0) or not np.all(np.isfinite(G)):
        raise ParameterError("KB inversion needs positive densities and finite G")
    B = np.diag(c) + np.outer(c, c) * G
    try:
        A = np.linalg.inv(B)
    except np.linalg.LinAlgError as exc:
        raise ParameterError(f"the KB matrix is singular ({exc}); check the integrals") from None
    s = float(c @ A @ c)
    kT_kappa = 1.0 / s
    vbar = (A @ c) / s
    ctot = c.sum()
    x = c / ctot
    # (V/kT) dmu_i/dN_j at constant T, V and at constant T, P
    mu_TV = A
    mu_TP = A - np.outer(vbar, vbar) / kT_kappa
    # thermodynamic factor, x_n eliminated: N (mu_ij - mu_in) x_i / kT;
    # N/V = ctot so N * (dmu/dN)/kT = ctot * (V/kT) dmu/dN
    gam = np.array([[x[i] * ctot * (mu_TP[i, j] - mu_TP[i, n - 1]) for j in range(n - 1)]
                    for i in range(n - 1)])
    return {"kT_kappa_T": kT_kappa, "partial_molar_volumes": vbar,
            "dmu_dN_TV": mu_TV, "dmu_dN_TP": mu_TP, "gamma": gam}


def binary(G11, G22, G12, c1, c2):
    r"""Closed-form binary KB thermodynamics.

    Parameters
    ----------
    G11, G22, G12 : float
        KBIs (length³).
    c1, c2 : float
        Number densities (length⁻³).

    Returns
    -------
    dict
        ``gamma`` (Γ, dimensionless), ``kT_kappa_T`` (length³),
        ``partial_molar_volumes`` ``[V1, V2]`` (length³ per molecule),
        ``Delta`` (length³), ``eta`` (length⁻³), ``zeta`` (dimensionless).
    """
    if c1 <= 0 or c2 <= 0:
        raise ParameterError("binary KB thermodynamics needs two positive densities")
    delta = G11 + G22 - 2.0 * G12
    eta = c1 + c2 + c1 * c2 * delta
    zeta = 1.0 + c1 * G11 + c2 * G22 + c1 * c2 * (G11 * G22 - G12 ** 2)
    c = c1 + c2
    x1, x2 = c1 / c, c2 / c
    return {"gamma": 1.0 / (1.0 + c * x1 * x2 * delta),
            "kT_kappa_T": zeta / eta,
            "partial_molar_volumes": [(1.0 + c2 * (G22 - G12)) / eta,
                                      (1.0 + c1 * (G11 - G12)) / eta],
            "Delta": delta, "eta": eta, "zeta": zeta}


def darken(x1, D1, D2):
    r"""Maxwell–Stefan diffusivity from Darken's relation.

    .. math:: Đ = x_2 D_1 + x_1 D_2

    Parameters
    ----------
    x1 : float
        Mole fraction of component 1.
    D1, D2 : float
        Self-diffusion coefficients (any consistent unit, e.g. Å²/ps).

    Returns
    -------
    float
    """
    if not 0.0 <= x1 <= 1.0:
        raise ParameterError(f"mole fraction x1={x1} must lie in [0, 1]")
    return (1.0 - x1) * D1 + x1 * D2


def fick(gamma, D_ms):
    r"""Fick mutual diffusion coefficient :math:`D = \Gamma\,Đ`."""
    return gamma * D_ms


def self_diffusion(t, msd, fit_range=None, dim=3):
    r"""Self-diffusion coefficient from the Einstein relation.

    .. math:: \mathrm{MSD}(t) \simeq 2\,d\,D\,t + b

    Parameters
    ----------
    t : (n,) array
        Lag times (e.g. ps).
    msd : (n,) array
        Mean-square displacements (e.g. Å²).
    fit_range : (float, float), optional
        Range of ``t`` for the straight-line fit (default: the upper 80 %
        of the lags, skipping the ballistic start).
    dim : int
        Dimensionality (3).

    Returns
    -------
    D : float
        Diffusion coefficient (length²/time).
    D_err : float
        Standard error of the slope / (2 d) (fit residuals only).
    """
    t = np.asarray(t, dtype=np.float64)
    msd = np.asarray(msd, dtype=np.float64)
    if fit_range is None:
        fit_range = (t.min() + 0.2 * (t.max() - t.min()), t.max())
    sel = (t >= fit_range[0]) & (t <= fit_range[1]) & np.isfinite(msd)
    if sel.sum() < 2:
        raise ParameterError(f"fewer than two MSD points in the fit range {tuple(fit_range)}; "
                             "give more lags or widen the range")
    tt, yy = t[sel], msd[sel]
    A = np.vstack([tt, np.ones_like(tt)]).T
    coef, res, *_ = np.linalg.lstsq(A, yy, rcond=None)
    if sel.sum() > 2:
        resid = yy - A @ coef
        s2 = resid @ resid / (sel.sum() - 2)
        slope_err = np.sqrt(s2 / np.sum((tt - tt.mean()) ** 2))
    else:
        slope_err = np.nan
    return coef[0] / (2 * dim), slope_err / (2 * dim)


def mutual_diffusion(G, densities, D_self):
    r"""Binary Fick diffusion coefficient from KBIs and self-diffusivities.

    Parameters
    ----------
    G : (2, 2) array_like
        KBIs (length³).
    densities : (2,) array_like
        Number densities (length⁻³).
    D_self : (2,) array_like
        Self-diffusion coefficients.

    Returns
    -------
    dict
        ``gamma``, ``x1``, ``D_MS`` (Darken), ``D_Fick``.
    """
    G = np.asarray(G, dtype=np.float64)
    c1, c2 = (float(v) for v in densities)
    th = binary(G[0, 0], G[1, 1], G[0, 1], c1, c2)
    x1 = c1 / (c1 + c2)
    d_ms = darken(x1, float(D_self[0]), float(D_self[1]))
    return {"gamma": th["gamma"], "x1": x1, "D_MS": d_ms, "D_Fick": fick(th["gamma"], d_ms)}
