r"""Green--Kubo transport coefficients from equilibrium time series.

Viscosity from the autocorrelation of the off-diagonal pressure tensor
(seed report Eq. 1, in 3D over the three independent components):

.. math::

    \eta = \frac{V}{k_B T} \int_0^\infty \langle P_{\alpha\beta}(t)\,P_{\alpha\beta}(0)\rangle\,dt,
    \qquad \nu = \eta / \rho_m,

and self-diffusion from the velocity autocorrelation,
:math:`D = \frac{1}{3}\int_0^\infty \langle \mathbf v(t)\cdot\mathbf v(0)\rangle dt`.

For DPD the pressure tensor must hold the virial of the conservative,
dissipative *and* random pair forces -- LAMMPS' ``pair dpd`` tallies the full
pair force, so ``compute pressure`` is right as it is.

Errors come from block averaging: the series is cut into ``n_blocks``
independent blocks, each gives its own running integral, and the spread
of the blocks at the plateau is the standard error.  The plateau starts
where the block-averaged autocorrelation is first compatible with zero
(within ``plateau_sigma`` standard errors); the value reported is the mean
running integral over ``[t_p, 2 t_p]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from multiscale.errors import ParameterError

__all__ = ["GreenKubo", "autocorrelation"]


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Unbiased autocorrelation of each column of *x* (T, k) up to *max_lag*, via FFT."""
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    size = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, n=size, axis=0)
    acf = np.fft.irfft(f * np.conj(f), n=size, axis=0)[:max_lag]
    return acf / (n - np.arange(max_lag))[:, None]


@dataclass
class GreenKubo:
    """Green--Kubo integral of a stationary series.

    Parameters
    ----------
    series : array (T,) or (T, k)
        Equilibrium samples: off-diagonal pressures (pressure units) for
        viscosity, or velocity components for diffusion.  Columns are
        equivalent components, averaged.
    dt : float
        Time between samples (time unit of the run).
    prefactor : float
        Multiplies the integral: :math:`V/k_BT` for viscosity, 1/3 for
        a velocity autocorrelation summed over x, y, z (pass the three
        components as columns and prefactor=1).
    n_blocks : int
        Independent blocks for the error bar (>= 3).
    max_lag : float, optional
        Longest lag integrated, in time units (default: a tenth of a block).
    plateau_sigma : float
        The plateau starts where |ACF| < plateau_sigma * its block stderr.
    """

    series: np.ndarray
    dt: float
    prefactor: float = 1.0
    n_blocks: int = 8
    max_lag: float | None = None
    plateau_sigma: float = 2.0
    results: dict = field(default_factory=dict)

    def compute(self) -> "GreenKubo":
        x = np.asarray(self.series, float)
        if x.ndim == 1:
            x = x[:, None]
        if not np.isfinite(x).all():
            raise ParameterError("Green-Kubo series holds NaN/inf: the run that produced it was unstable")
        if self.n_blocks < 3:
            raise ParameterError("n_blocks must be >= 3 for an error bar")
        n_block = x.shape[0] // self.n_blocks
        lag = int(self.max_lag / self.dt) if self.max_lag else max(10, n_block // 10)
        if n_block < 4 * lag:
            raise ParameterError(f"series too short: {x.shape[0]} samples in {self.n_blocks} blocks for a lag of "
                                 f"{lag} samples; run longer or lower max_lag")
        x = x - x.mean(axis=0)
        acfs = np.array([autocorrelation(x[b * n_block:(b + 1) * n_block], lag).mean(axis=1)
                         for b in range(self.n_blocks)])
        t = np.arange(lag) * self.dt
        # running integrals (trapezoid) per block
        run = self.prefactor * np.concatenate(
            [np.zeros((self.n_blocks, 1)), np.cumsum(0.5 * (acfs[:, 1:] + acfs[:, :-1]) * self.dt, axis=1)], axis=1)
        acf_mean, acf_err = acfs.mean(axis=0), acfs.std(axis=0, ddof=1) / np.sqrt(self.n_blocks)
        run_mean, run_err = run.mean(axis=0), run.std(axis=0, ddof=1) / np.sqrt(self.n_blocks)
        below = np.nonzero(np.abs(acf_mean[1:]) < self.plateau_sigma * acf_err[1:])[0]
        i_p = int(below[0]) + 1 if len(below) else lag // 2
        i_p = max(i_p, 2)
        window = slice(i_p, min(lag, 2 * i_p + 1))
        value = float(run_mean[window].mean())
        err = float(np.sqrt(np.mean(run_err[window] ** 2)))
        self.results = {"value": value, "stderr": err, "t_plateau": float(t[i_p]), "t": t,
                        "acf": acf_mean, "acf_stderr": acf_err, "running": run_mean, "running_stderr": run_err,
                        "n_blocks": self.n_blocks, "plateau_found": bool(len(below))}
        return self

    def plot(self, ax=None):
        """Running integral with its block error band; returns the Axes."""
        from multiscale.plotting import pyplot

        plt = pyplot()
        if ax is None:
            _, ax = plt.subplots(figsize=(5, 3.5))
        r = self.results
        ax.plot(r["t"], r["running"], label="running integral")
        ax.fill_between(r["t"], r["running"] - r["running_stderr"], r["running"] + r["running_stderr"], alpha=0.3)
        ax.axvline(r["t_plateau"], ls=":", color="k")
        ax.axhline(r["value"], ls="--", color="C1", label=f"plateau {r['value']:.4g} ± {r['stderr']:.2g}")
        ax.set_xlabel("lag")
        ax.legend(fontsize=8)
        return ax
