"""Figures for the trajectory analyses (matplotlib imported only when called).

Each function takes the ``results`` of an analysis and an optional Axes and
returns the Axes it drew on (freud-style ``plot(ax=None)``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_kbi", "plot_van_hove", "plot_profiles", "save_figure"]


def _axes(ax, figsize=(5.5, 4.0)):
    if ax is not None:
        return ax
    from multiscale.plotting import pyplot

    _, ax = pyplot().subplots(figsize=figsize)
    return ax


def plot_kbi(results, ax=None, pair=(0, 0), length_unit="Å"):
    """Running G(R), finite-volume G(L) and the extrapolated G∞ of one pair.

    Parameters
    ----------
    results : MDAnalysis Results of :class:`~multiscale.analysis.KirkwoodBuff`
    ax : matplotlib Axes, optional
    pair : (int, int)
        Species indices.
    length_unit : str
        Label of the length unit.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    i, j = pair
    R = np.asarray(results.R)
    names = results.species
    ax.plot(R, results.running_kbi_raw[i, j], color="0.6", lw=1, label="G(R), raw RDF")
    ax.plot(R, results.running_kbi[i, j], label="G(R), corrected RDF")
    ax.plot(R, results.fv_kbi[i, j], label="G(L), finite volume")
    ax.plot(R, results.u2[i, j], ls=":", label="u2 estimator")
    g = float(results.G_inf[i, j])
    e = float(results.G_inf_err[i, j])
    ax.axhline(g, color="k", ls="--", lw=1, label=f"G∞ = {g:.4g} ± {e:.2g}")
    lo, hi = results.fit_range
    ax.axvspan(lo, hi, color="0.9", zorder=0)
    ax.set_xlabel(f"R or L / {length_unit}")
    ax.set_ylabel(f"G[{names[i]},{names[j]}] / {length_unit}³")
    ax.legend(fontsize=8)
    return ax


def plot_van_hove(results, ax=None, length_unit="Å", time_unit="ps"):
    """G_s(r, t) (and G_d(r, t)/ρ when present, on a twin axis) for every lag.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    if "G_self" in results:
        for lag, gs in zip(results.lags, results.G_self):
            if lag > 0:
                ax.plot(results.r, 4 * np.pi * results.r ** 2 * gs, label=f"t = {lag:g} {time_unit}")
        ax.set_ylabel(f"4πr² G_s(r,t) / {length_unit}⁻¹")
    if "G_distinct_over_rho" in results:
        ax2 = ax.twinx() if "G_self" in results else ax
        for lag, gd in zip(results.lags, results.G_distinct_over_rho):
            ax2.plot(results.r_distinct, gd, ls="--", lw=1, label=f"G_d/ρ, t = {lag:g}")
        ax2.set_ylabel("G_d(r,t)/ρ")
        if ax2 is not ax:
            ax2.legend(fontsize=7, loc="center right")
    ax.set_xlabel(f"r / {length_unit}")
    ax.legend(fontsize=8)
    return ax


def plot_profiles(results, ax=None, quantity="number_density", length_unit="Å"):
    """Concentration profile of every species.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    for name, prof in zip(results.species, results[quantity]):
        ax.plot(results.centers, prof, label=name)
    xl = results.axis if results.mode == "axis" else "r"
    ax.set_xlabel(f"{xl} / {length_unit}")
    ax.set_ylabel("number density / Å⁻³" if quantity == "number_density" else "mass density / g cm⁻³")
    ax.legend(fontsize=8)
    return ax


def save_figure(ax, path):
    """Save the figure of ``ax`` atomically to ``path`` (PNG) and close it."""
    from multiscale.plotting import save_figure as _save

    _save(ax, path)
    return path
