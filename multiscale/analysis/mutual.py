r"""Mutual (Fick) diffusion of a binary mixture from one equilibrium trajectory.

Kirkwood–Buff integrals (:class:`~multiscale.analysis.KirkwoodBuff`) give
the thermodynamic factor :math:`\Gamma` (:func:`.thermo.binary`); the MSD of
each species gives its self-diffusion coefficient
(:func:`.diffusion.self_diffusion`); Darken's relation gives the
Maxwell–Stefan diffusivity and

.. math:: D_\mathrm{Fick} = \Gamma\,(x_2 D_1 + x_1 D_2)

(:func:`.thermo.mutual_diffusion`).  Darken neglects velocity
cross-correlations; the error bar of :math:`\Gamma` is the jackknife error over
frame blocks (:func:`.structure_factor.s0_from_kbi`, the covariance of the G_ij
kept; :func:`gamma_error` propagates the block errors as if independent), and
the D error bars enter :math:`D_\mathrm{Fick}` to first order.

Units: lengths and times of the analysis (nm and ps for GROMACS files), D
also in m²/s (``*_si``).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ._checks import atom_groups

__all__ = ["gamma_error", "fick_error", "mutual_diffusion"]


def gamma_error(G, G_err, densities):
    r"""First-order error of :math:`\Gamma = 1/(1 + \rho x_1x_2\Delta)` from independent G errors.

    .. math:: \sigma_\Gamma = \Gamma^2\rho x_1x_2\,\sigma_\Delta,\qquad
              \sigma_\Delta^2 = \sigma_{11}^2 + \sigma_{22}^2 + 4\sigma_{12}^2
    """
    from .thermo import binary

    G = np.asarray(G, dtype=np.float64)
    Ge = np.asarray(G_err, dtype=np.float64)
    c = np.asarray(densities, dtype=np.float64)
    th = binary(G[0, 0], G[1, 1], G[0, 1], c[0], c[1])
    rho = c.sum()
    x1 = c[0] / rho
    d_err = np.sqrt(Ge[0, 0] ** 2 + Ge[1, 1] ** 2 + 4 * Ge[0, 1] ** 2)
    return float(th["gamma"] ** 2 * rho * x1 * (1 - x1) * d_err)


def fick_error(gamma, gamma_err, x1, D1, D1_err, D2, D2_err):
    r"""First-order error of :math:`D_\mathrm{Fick} = \Gamma(x_2D_1 + x_1D_2)` (independent inputs)."""
    d_ms = (1 - x1) * D1 + x1 * D2
    d_ms_err = np.hypot((1 - x1) * D1_err, x1 * D2_err)
    return float(np.hypot(gamma_err * d_ms, gamma * d_ms_err))


def mutual_diffusion(groups, names=None, by="residues", start=None, stop=None, step=None,
                     kbi_options=None, diffusion_options=None, length_unit=None,
                     time_unit=None, verbose=False):
    r"""Γ, self-diffusion and Fick diffusion of a binary mixture.

    Parameters
    ----------
    groups : (AtomGroup, AtomGroup)
        The two species.
    names : (str, str), optional
    by : {'atoms', 'residues'}
        Particles of the KB integrals (molecules for ``'residues'``); the
        MSDs are always those of the atoms (beads), which for multi-bead
        molecules reach the molecular D at long lags.
    start, stop, step : int, optional
        Frames analysed (both analyses).
    kbi_options, diffusion_options : dict, optional
        Passed to :class:`~multiscale.analysis.KirkwoodBuff` and
        :func:`.diffusion.self_diffusion`.
    length_unit, time_unit : str, optional
        Units (default the trajectory's).

    Returns
    -------
    dict
        ``species``, ``counts``, ``x1``, ``G_inf``, ``G_inf_err``, ``densities``,
        ``gamma``, ``gamma_err``, ``kT_kappa_T``, ``partial_molar_volumes``,
        ``D_self``, ``D_self_err``, ``D_self_si``, ``D_MS``, ``D_Fick``,
        ``D_Fick_err`` (+ ``_si``), ``self_diffusion`` (per species dicts),
        ``length_unit``, ``time_unit``, ``units``, and ``kbi`` (the
        KirkwoodBuff object, for plots).

    Raises
    ------
    ParameterError
        Not two species; a trajectory too short for a diffusion slope.
    """
    from .diffusion import self_diffusion
    from .kirkwood_buff import KirkwoodBuff
    from .thermo import binary, mutual_diffusion as _fick

    groups = atom_groups(groups)
    if len(groups) != 2:
        raise ParameterError(f"mutual diffusion needs exactly two species, got {len(groups)}; "
                             "give two --select")
    names = list(names) if names is not None else ["s0", "s1"]
    kb = KirkwoodBuff(groups, names=names, by=by, length_unit=length_unit,
                      **(kbi_options or {})).run(start=start, stop=stop, step=step,
                                                 verbose=verbose)
    r = kb.results
    G, Ge, c = r.G_inf, r.G_inf_err, r.densities
    th = binary(G[0, 0], G[1, 1], G[0, 1], c[0], c[1])
    sd = [self_diffusion(g, start=start, stop=stop, step=step, length_unit=length_unit,
                         time_unit=time_unit, verbose=verbose, **(diffusion_options or {}))
          for g in groups]
    D = [s["D"] for s in sd]
    De = [s["D_err"] for s in sd]
    md = _fick(G, c, D)
    from .structure_factor import s0_from_kbi

    g_err = float(s0_from_kbi(r)["gamma_err"])   # jackknife (G covariance kept); gamma_error if absent
    f_err = fick_error(md["gamma"], g_err, md["x1"], D[0], De[0], D[1], De[1])
    si = sd[0]["D_si"] / sd[0]["D"] if sd[0]["D"] else float("nan")
    lu, tu = r.length_unit, sd[0]["time_unit"]
    dunit = f"{lu}^2/{tu}"
    return {
        "species": names, "counts": [int(v) for v in r.counts], "x1": md["x1"],
        "G_inf": G, "G_inf_err": Ge, "densities": c, "gamma": md["gamma"], "gamma_err": g_err,
        "kT_kappa_T": th["kT_kappa_T"], "partial_molar_volumes": th["partial_molar_volumes"],
        "D_self": D, "D_self_err": De, "D_self_si": [s["D_si"] for s in sd],
        "D_self_err_si": [s["D_err_si"] for s in sd],
        "D_MS": md["D_MS"], "D_Fick": md["D_Fick"], "D_Fick_err": f_err,
        "D_MS_si": md["D_MS"] * si, "D_Fick_si": md["D_Fick"] * si, "D_Fick_err_si": f_err * si,
        "self_diffusion": sd, "n_frames": int(kb.n_frames), "length_unit": lu, "time_unit": tu,
        "units": {"G_inf": f"{lu}^3", "G_inf_err": f"{lu}^3", "densities": f"{lu}^-3",
                  "gamma": "1", "gamma_err": "1", "kT_kappa_T": f"{lu}^3",
                  "partial_molar_volumes": f"{lu}^3", "D_self": dunit, "D_self_err": dunit,
                  "D_MS": dunit, "D_Fick": dunit, "D_Fick_err": dunit, "D_self_si": "m^2/s",
                  "D_MS_si": "m^2/s", "D_Fick_si": "m^2/s", "D_Fick_err_si": "m^2/s"},
        "kbi": kb,
    }
