"""Equilibrium runs for Green--Kubo: the second, independent route to viscosity.

A framework that supports it provides ``equilibrium_setup(enc, ...)`` ->
:class:`EquilibriumSetup`: a periodic box at rest that records the three
off-diagonal pressure components every ``sample_every`` steps and the
mean-squared displacement.  :class:`EquilibriumRun` runs the replicas,
integrates the pressure autocorrelation with
:class:`~multiscale.analysis.GreenKubo` (blocks cut from every replica; the
block spread is the error bar, GreenKubo's rule picks the plateau) and fits
the MSD for the self-diffusion coefficient (replica spread).

.. math::

    \\eta = \\frac{V}{k_BT}\\int_0^\\infty \\langle P_{\\alpha\\beta}(t) P_{\\alpha\\beta}(0)\\rangle dt,
    \\quad \\nu = \\eta/\\rho_m, \\qquad D = \\lim \\frac{\\langle \\Delta r^2\\rangle}{6t}.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from multiscale import engine, registry
from multiscale.analysis.green_kubo import GreenKubo
from multiscale.encoded import EncodedFluid
from multiscale.errors import ParameterError
from multiscale.results import provenance, save_h5
from multiscale.scene import Scene
from multiscale.timestep import Plan

__all__ = ["EquilibriumSetup", "EquilibriumRun", "GreenKuboResult"]


@dataclass
class EquilibriumSetup:
    """What a framework hands :class:`EquilibriumRun` (framework units)."""

    scene_for: Callable[[int], Scene]
    plan: Plan
    volume: float
    kT: float
    mass_density: float
    sample_dt: float
    seeds: list
    n_particles: int
    pressure_file: str = "pressure.dat"
    msd_file: str = "msd.dat"
    max_lag: float = 6.0         # longest lag integrated (framework time unit)
    blocks_per_replica: int = 4  # Green-Kubo blocks cut from each replica (each >= 4 max_lag long)
    info: dict = field(default_factory=dict)


@dataclass
class GreenKuboResult:
    """Green--Kubo viscosity and MSD self-diffusion, with replica error bars."""

    framework: str
    params: dict
    nu: float
    nu_stderr: float
    eta: float
    eta_stderr: float
    D: float
    D_stderr: float
    t_plateau: float
    temperature: float
    temperature_stderr: float
    replicas: int
    n_particles: int
    n_steps: int
    dt: float
    wall_time: float
    t: np.ndarray
    running: np.ndarray
    running_stderr: np.ndarray
    output: str | None = None
    mapping: dict = field(default_factory=dict)

    @property
    def nu_si(self):
        if "length_unit_m" in self.mapping and "time_unit_s" in self.mapping:
            return self.nu * self.mapping["length_unit_m"] ** 2 / self.mapping["time_unit_s"]
        return None

    def as_dict(self) -> dict:
        keys = ("framework", "params", "nu", "nu_stderr", "eta", "eta_stderr", "D", "D_stderr", "t_plateau",
                "temperature", "temperature_stderr", "replicas", "n_particles", "n_steps", "dt", "wall_time", "output")
        d = {k: getattr(self, k) for k in keys}
        d.update({"method": "green-kubo", "nu_fit": self.nu, "nu_fit_stderr": self.nu_stderr, "nu_half": None,
                  "schmidt": self.nu / self.D if self.D else None, "nu_si": self.nu_si})
        return d

    def save(self, path) -> Path:
        data = {"result": {k: v for k, v in self.as_dict().items() if k != "params"}, "params": self.params,
                "series": {"t": self.t, "running_nu": self.running, "running_nu_stderr": self.running_stderr}}
        return save_h5(path, data, provenance=provenance(framework=self.framework))


class EquilibriumRun:
    """Green--Kubo viscosity of an encoded fluid from equilibrium replicas.

    Parameters
    ----------
    encoded : EncodedFluid
    duration : float, optional
        Sampled time per replica (framework time unit).
    replicas : int, optional
    seed : int
    np : int
    """

    def __init__(self, encoded: EncodedFluid, *, duration: float | None = None, replicas: int | None = None,
                 seed: int = 1, np: int = 1, box: float | None = None, dt: float | None = None,
                 max_wall_time: float | None = None, progress: bool = False):
        fw = registry.get(encoded.framework)
        if not fw.has_equilibrium:
            raise ParameterError(f"framework {encoded.framework!r} has no equilibrium (Green-Kubo) run: "
                                 f"{fw.no_equilibrium_reason()}")
        self.encoded, self.np, self.progress = encoded, int(np), progress
        self.setup: EquilibriumSetup = fw.equilibrium_setup(encoded, duration=duration, replicas=replicas, seed=seed,
                                                            np=np, box=box, dt=dt, max_wall_time=max_wall_time)

    def run(self, out=None) -> GreenKuboResult:
        st = self.setup
        t0 = time.perf_counter()
        base = Path(tempfile.mkdtemp(prefix="multiscale-gk-"))
        series, temps, Ds, steps = [], [], [], 0
        try:
            for k, seed in enumerate(st.seeds):
                scene = st.scene_for(seed)
                rd = base / f"replica_{k}"
                res = engine.run_deck(scene.render(), rd, self.np, progress=self.progress, files=scene.files,
                                      desc=f"green-kubo {k + 1}/{len(st.seeds)}")
                steps += res.steps
                data = np.loadtxt(rd / st.pressure_file, ndmin=2)
                series.append(data[:, 1:4])
                temps.append(float(data[:, 4].mean()) if data.shape[1] > 4 else st.kT)
                msd = np.loadtxt(rd / st.msd_file, ndmin=2)
                tm = (msd[:, 0] - msd[0, 0]) * st.plan.dt
                late = tm > 0.25 * tm[-1]
                Ds.append(float(np.polyfit(tm[late], msd[late, 1], 1)[0] / 6.0))
        finally:
            shutil.rmtree(base, ignore_errors=True)
        gk = self._green_kubo(series)
        r = gk.results
        n = len(series)
        sem = (lambda a: float(np.std(a, ddof=1) / math.sqrt(len(a))) if len(a) > 1 else float("nan"))
        nu = float(r["value"])
        result = GreenKuboResult(
            framework=self.encoded.framework, params=dict(self.encoded.params), nu=nu, nu_stderr=float(r["stderr"]),
            eta=nu * st.mass_density, eta_stderr=float(r["stderr"]) * st.mass_density, D=float(np.mean(Ds)),
            D_stderr=sem(np.array(Ds)), t_plateau=float(r["t_plateau"]), temperature=float(np.mean(temps)),
            temperature_stderr=sem(np.array(temps)), replicas=n, n_particles=st.n_particles, n_steps=steps,
            dt=st.plan.dt, wall_time=time.perf_counter() - t0, t=r["t"], running=r["running"],
            running_stderr=r["running_stderr"], mapping=dict(self.encoded.mapping))
        if out is not None:
            result.output = str(Path(out).resolve() / "greenkubo.h5")
            result.save(result.output)
        return result

    def _green_kubo(self, series: list) -> GreenKubo:
        """One :class:`~multiscale.analysis.GreenKubo` over all replicas.

        Each replica's (T, 3) off-diagonal pressures are trimmed to a common
        length, centred on their own mean, and cut into ``blocks_per_replica``
        blocks; concatenating the replicas then lets GreenKubo's blocks fall
        exactly on whole pieces of single replicas (no block straddles two
        runs), so the block spread is the error bar and GreenKubo's plateau
        rule (first lag where the block-mean ACF is within 2 standard errors
        of zero; value = mean running integral over [t_p, 2 t_p]) picks the
        plateau.  This is the only plateau search in the package.
        """
        st = self.setup
        m = max(1, int(st.blocks_per_replica))
        lag = int(st.max_lag / st.sample_dt)
        length = min(len(p) for p in series) // m * m
        if length // m < 4 * lag:
            raise ParameterError(f"Green-Kubo replica too short: {min(len(p) for p in series)} samples for "
                                 f"{m} blocks of at least 4 x {st.max_lag:g} lag; raise --duration")
        x = np.concatenate([p[:length] - p[:length].mean(axis=0) for p in series])  # each run's own mean
        n_blocks = m * len(series)
        if n_blocks < 3:
            raise ParameterError("Green-Kubo needs at least 3 blocks: use --replicas 2 or more")
        return GreenKubo(x, st.sample_dt, prefactor=st.volume / st.kT / st.mass_density, n_blocks=n_blocks,
                         max_lag=st.max_lag).compute()
