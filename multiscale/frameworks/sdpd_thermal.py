"""Thermal check of an sdpd fluid at rest: temperature and velocity fluctuations.

At rest the only motion is thermal, so the per-component velocity variance is
:math:`\\langle v_x^2\\rangle = k_B T/m` with :math:`m = \\rho_0 h^2` (2D, per
unit depth); the kinetic temperature reads :math:`T (1 - 1.3\\,\\Delta t\\,\\nu/h^2)`
(ANCHORS §9).  :func:`at_rest` runs the viscometer cell of an encoded fluid
without the shear stage and returns both.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from multiscale import engine
from multiscale.scene import Part, Stage

__all__ = ["at_rest"]


def at_rest(enc, *, steps: int | None = None, seed: int = 1, dt: float | None = None, workdir=None) -> dict:
    """Run *enc* (an sdpd EncodedFluid) at rest; temperature (K) and rms velocity (m/s).

    Parameters
    ----------
    enc : EncodedFluid
    steps : int, optional
        Sampled steps after the cell's equilibration (default: 100 particle viscous times h^2/nu).
    seed : int
    dt : float, optional
        Force the time step (s).
    workdir : path, optional
        Where LAMMPS runs (a temporary directory by default).

    Returns
    -------
    dict
        ``temperature`` (K, mean over the sample), ``temperature_stderr`` (K, from 5 block means),
        ``temperature_target`` (K), ``v_rms_x``,
        ``v_rms_y`` (m/s), ``thermal_speed`` (sqrt(kT/m), m/s), ``dt`` (s), ``steps``.
    """
    from multiscale import registry

    fw = registry.get(enc.framework)
    setup = fw.viscometer_setup(enc, seed=seed, dt=dt)
    p = enc.params
    h, nu = float(p["spacing"]), float(p["viscosity"])
    n_sample = int(steps or max(200, math.ceil(100 * h * h / nu / setup.plan.dt)))
    sc = setup.scene_for(seed)
    sc.stages = [sc.stages[0], Stage("sample", n_sample, before=[
        "variable vx2 atom vx*vx", "variable vy2 atom vy*vy",
        "compute vx2 all reduce ave v_vx2", "compute vy2 all reduce ave v_vy2",
        "thermo_style custom step temp c_vx2 c_vy2", f"thermo {max(1, n_sample // 50)}"],
        origin="at rest: thermal motion only")]
    sc.outputs = [Part("thermo output", ["thermo_modify norm no lost error", "thermo 1000"])]
    base = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="multiscale-sdpd-rest-"))
    try:
        res = engine.run_deck(sc.render(), base)
    finally:
        if not workdir:   # a scratch directory of ours: the caller asked to keep nothing
            shutil.rmtree(base, ignore_errors=True)
    block = res.thermo[-1]
    keep = block["Step"] > block["Step"][0] + 0.2 * n_sample   # skip the first fifth of the sample
    m = float(p["density"]) * h * h
    T = float(p["temperature"])
    temps = block["Temp"][keep]
    blocks = np.array_split(temps, 5)   # standard error from 5 block means (the samples are correlated)
    stderr = float(np.std([b.mean() for b in blocks], ddof=1) / math.sqrt(len(blocks)))
    return {"temperature": float(np.mean(temps)), "temperature_stderr": stderr, "temperature_target": T,
            "v_rms_x": float(math.sqrt(np.mean(block["c_vx2"][keep]))),
            "v_rms_y": float(math.sqrt(np.mean(block["c_vy2"][keep]))),
            "thermal_speed": math.sqrt(1.380649e-23 * T / m), "dt": setup.plan.dt, "steps": n_sample}
