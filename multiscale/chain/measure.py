"""The numbers the chain hands on, measured on any trajectory with the analysis classes.

The same function measures the molecular input and every DPD iterate, so the two
sides of each comparison come from the same code: :class:`~multiscale.analysis.KirkwoodBuff`
(closed-box correction, finite-volume extrapolation, block errors) gives S(0)
(:func:`~multiscale.analysis.structure_factor.s0_from_kbi`: 1 + rho G for one species,
Bhatia-Thornton S_NN(0) for two), kT kappa_T, and for two species Gamma and the
partial molar volumes; :func:`~multiscale.analysis.diffusion.self_diffusion` gives each
species' D from the MSD (data-chosen window, error bar from particle subsets);
Darken and Gamma give D_Fick (:func:`~multiscale.analysis.mutual.fick_error`).  The
errors of S(0) and Gamma are jackknife errors over frame blocks
(:func:`~multiscale.analysis.structure_factor.jackknife_error`), which keep the covariance
of the G_ij; ``*_err_independent`` are the older first-order ones (G errors independent).

Units: the trajectory's own (nm and ps for GROMACS files; for a DPD dump MDAnalysis'
nominal Å and ps, which are rc and tau), named in ``units``; D also in m²/s for
files with physical units.
"""

from __future__ import annotations

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["measure", "add_diffusion"]


def measure(groups, names=None, by="atoms", diffusion=True, kbi_options=None, start=None, stop=None,
            step=None, verbose=False, pool=None) -> dict:
    """S(0), Gamma, partial molar volumes, D_self, Darken and D_Fick of one or two species.

    Parameters
    ----------
    groups : sequence of AtomGroup
        One or two disjoint species of one Universe.
    names : sequence of str, optional
    by : {'atoms', 'residues'}
        Particles of the KB integrals (molecule centres for ``'residues'``).
    diffusion : bool
        Also measure the self-diffusion coefficients (the slow part).
    kbi_options : dict, optional
        Passed to :class:`~multiscale.analysis.KirkwoodBuff`.
    pool : list of KirkwoodBuff, optional
        Finished analyses of other independent trajectories of the same system: the S(0),
        Gamma and their errors are those of all their frames and these
        (:meth:`~multiscale.analysis.KirkwoodBuff.pool`); this run's analysis is appended to
        the list (a caller keeps the list to pool the next trajectory).

    Returns
    -------
    dict
        ``species``, ``counts``, ``x`` (mole fractions), ``density`` (total, length^-3),
        ``s0``, ``s0_err``, ``kT_kappa_T`` (length^3), and for two species ``gamma``,
        ``gamma_err``, ``partial_molar_volumes`` (length^3); with ``diffusion``: ``D_self``,
        ``D_self_err`` (length²/time, per species), ``D_self_si``, ``D_MS`` (Darken), ``D_fick``,
        ``D_fick_err`` (two species; one species: D_MS = D_fick = D_self); ``rdf`` (r, g_ij),
        ``kbi_running`` (R, G_ij(R)), ``msd`` (lags, per species); ``units``.

    Raises
    ------
    ParameterError
        No periodic box, more than two species, or a trajectory too short for a diffusion slope.
    """
    from multiscale.analysis import KirkwoodBuff
    from multiscale.analysis.structure_factor import s0_from_kbi

    groups = list(groups)
    if len(groups) not in (1, 2):
        raise ParameterError(f"the chain takes one or two species, got {len(groups)}: give one or two --select")
    u = groups[0].universe
    if u.dimensions is None or np.any(np.asarray(u.dimensions[:3]) <= 0):
        raise ParameterError("the trajectory has no periodic box: S(0) and Gamma need one; "
                             "give a trajectory written with box dimensions")
    names = list(names) if names else [f"s{k}" for k in range(len(groups))]
    kb = KirkwoodBuff(groups, names=names, by=by, **(kbi_options or {})).run(
        start=start, stop=stop, step=step, verbose=verbose)
    if pool is not None:
        if pool:
            kb.pool(pool)
        pool.append(kb)
    r = kb.results
    sf = s0_from_kbi(r)
    c = np.asarray(r.densities, dtype=float)
    x = c / c.sum()
    lu = r.length_unit
    out = {"species": names, "counts": [int(v) for v in r.counts], "x": x.tolist(), "density": float(c.sum()),
           "s0": float(sf["S0"]), "s0_err": float(sf["S0_err"]),
           "s0_err_independent": float(sf["S0_err_independent"]), "error_method": sf["error_method"], "kT_kappa_T": float(sf["kT_kappa_T"]),
           "G_inf": np.asarray(r.G_inf).tolist(), "G_inf_err": np.asarray(r.G_inf_err).tolist(),
           "n_frames": int(kb.n_frames),
           "rdf": {"r": np.asarray(r.r), "g": np.asarray(r.rdf)},
           "kbi_running": {"R": np.asarray(r.R), "G": np.asarray(r.running_kbi)}}
    units = {"density": f"{lu}^-3", "s0": "1", "s0_err": "1", "kT_kappa_T": f"{lu}^3", "G_inf": f"{lu}^3"}
    if len(groups) == 2:
        out.update(gamma=float(sf["gamma"]), gamma_err=float(sf["gamma_err"]),
                   gamma_err_independent=float(sf["gamma_err_independent"]),
                   S_cc=float(sf["S_cc"]), delta=float(sf["delta"]))
        from multiscale.analysis.thermo import binary

        th = binary(r.G_inf[0, 0], r.G_inf[1, 1], r.G_inf[0, 1], c[0], c[1])
        out["partial_molar_volumes"] = [float(v) for v in th["partial_molar_volumes"]]
        units.update(gamma="1", partial_molar_volumes=f"{lu}^3")
    out["length_unit"] = lu
    out["units"] = units
    if diffusion:
        add_diffusion(out, groups, start=start, stop=stop, step=step, verbose=verbose)
    return out


def add_diffusion(out: dict, groups, start=None, stop=None, step=None, verbose=False) -> dict:
    """Add D_self (per species), Darken D_MS and D_fick to a :func:`measure` dict (in place)."""
    from multiscale.analysis.diffusion import self_diffusion
    from multiscale.analysis.mutual import fick_error
    from multiscale.analysis.thermo import darken

    x = np.asarray(out["x"])
    units = out["units"]
    lu = out["length_unit"]
    sd = [self_diffusion(g, start=start, stop=stop, step=step, verbose=verbose) for g in groups]
    D = [s["D"] for s in sd]
    De = [s["D_err"] for s in sd]
    si = sd[0]["D_si"] / sd[0]["D"] if sd[0]["D"] else float("nan")
    tu = sd[0]["time_unit"]
    if len(groups) == 2:
        d_ms = darken(float(x[0]), D[0], D[1])
        fick = out["gamma"] * d_ms
        fick_err = fick_error(out["gamma"], out["gamma_err"], float(x[0]), D[0], De[0], D[1], De[1])
    else:
        d_ms, fick, fick_err = D[0], D[0], De[0]
    out.update(D_self=D, D_self_err=De, D_self_si=[v * si for v in D], D_MS=d_ms, D_MS_si=d_ms * si,
               D_fick=fick, D_fick_err=fick_err, D_fick_si=fick * si, D_fick_err_si=fick_err * si,
               fit_range=[s["fit_range"] for s in sd],
               msd={"lags": np.asarray(sd[0]["lags"]), "msd": np.array([s["msd"] for s in sd])})
    dunit = f"{lu}^2/{tu}"
    units.update(D_self=dunit, D_MS=dunit, D_fick=dunit, D_self_si="m^2/s", D_MS_si="m^2/s",
                 D_fick_si="m^2/s", fit_range=tu)
    out["time_unit"] = tu
    return out
