"""The chain's files: one HDF5 per stage, each naming the sha256 of its parent, and one PNG per hand-off.

``md_input.h5`` (parent: sha256 of the topology and trajectory) -> ``dpd_calibration.h5`` ->
``dpd_viscometer.h5`` -> ``sph_viscometer.h5``; the provenance group of each holds
``parent_file`` and ``parent_sha256``.  ``chain.json`` holds the result and the sha256 of every
stage file.  Figures: ``structure.png`` (g(r) and G(R), input vs DPD, r in rc),
``msd.png`` (MSD in m² against t in s through the time map), ``viscometer_profiles.png``
(DPD and SPH start-up profiles against the exact solution).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["write_stages", "public"]


def public(res: dict) -> dict:
    """The JSON-ready part of a chain result (no private ``_stages``)."""
    from multiscale.jsonio import jsonable

    return jsonable({k: v for k, v in res.items() if not k.startswith("_")})


def _measure_data(m: dict) -> dict:
    return {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in m.items()
            if k not in ("rdf", "kbi_running", "msd", "units", "species")} | {
        "species": json.dumps(m["species"]), "units": m["units"], "rdf": m["rdf"], "kbi_running": m["kbi_running"],
        **({"msd": m["msd"]} if "msd" in m else {})}


def write_stages(d: Path, res: dict) -> None:
    """Write every file of the chain into directory *d* (called by the output layer)."""
    from multiscale.results import provenance, save_h5, write_text_atomic

    from multiscale.chain.pipeline import sha256

    st = res["_stages"]
    shas = {}
    p1 = d / "md_input.h5"
    save_h5(p1, {"measured": _measure_data(st["md"])},
            provenance(stage="md_input", topology=st["topology"], trajectory=st["trajectory"],
                       parent_file=[st["topology"], st["trajectory"]],
                       parent_sha256=[sha256(st["topology"]), sha256(st["trajectory"])]))
    shas[p1.name] = sha256(p1)
    cal = st["cal"]
    p2 = d / "dpd_calibration.h5"
    save_h5(p2, {"params": {k: v for k, v in res["dpd_params"].items() if v is not None},
                 "first_guess": {k: v for k, v in res["dpd_first_guess"].items() if v is not None},
                 "iterations": json.dumps(res["iterations"]), "measured": _measure_data(st["meso"]),
                 "time_map": {"mode": res["time_map"], "relation": res["time_map_relation"], "tau_s": res["tau_s"],
                              "rc_m": res["rc_m"]},
                 "deck": {"text": cal["run"].deck}},
            provenance(stage="dpd_calibration", parent_file="md_input.h5", parent_sha256=shas[p1.name],
                       seeds=[it["seed"] for it in res["iterations"]], deck=cal["run"].deck))
    shas[p2.name] = sha256(p2)
    v1 = st["meso_viscometer"]
    p3 = d / "dpd_viscometer.h5"
    save_h5(p3, v1.to_data() | {"chain": {"nu_dpd_si": res["nu_dpd_si"], "tau_s": res["tau_s"], "rc_m": res["rc_m"]}},
            provenance(stage="dpd_viscometer", parent_file="dpd_calibration.h5", parent_sha256=shas[p2.name],
                       framework=v1.framework, deck=v1.deck))
    shas[p3.name] = sha256(p3)
    v2 = st["continuum_viscometer"]
    p4 = d / "sph_viscometer.h5"
    save_h5(p4, v2.to_data() | {"chain": {"nu_target": res["nu_dpd_si"], "nu_sph": res["nu_sph"]}},
            provenance(stage="sph_viscometer", parent_file="dpd_viscometer.h5", parent_sha256=shas[p3.name],
                       framework=v2.framework, deck=v2.deck))
    shas[p4.name] = sha256(p4)
    _figures(d, res)
    write_text_atomic(d / "chain.json", json.dumps(public(res) | {"sha256": shas}, indent=1) + "\n")


def _figures(d: Path, res: dict) -> None:
    from multiscale.plotting import pyplot, save_figure

    plt = pyplot()
    st = res["_stages"]
    md, dm = st["md"], st["meso"]
    rc = st["rc_user"]
    n = len(md["species"])
    pairs = [(i, j) for i in range(n) for j in range(i, n)]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for (i, j), c in zip(pairs, ("C0", "C1", "C2")):
        lab = f"{md['species'][i]}-{md['species'][j]}"
        ax[0].plot(md["rdf"]["r"] / rc, md["rdf"]["g"][i, j], color=c, label=f"input {lab}")
        ax[0].plot(dm["rdf"]["r"], dm["rdf"]["g"][i, j], "--", color=c, label=f"DPD {lab}")
        ax[1].plot(md["kbi_running"]["R"] / rc, md["kbi_running"]["G"][i, j] / rc ** 3, color=c, label=f"input {lab}")
        ax[1].plot(dm["kbi_running"]["R"], dm["kbi_running"]["G"][i, j], "--", color=c, label=f"DPD {lab}")
    ax[0].set_xlabel("r / rc")
    ax[0].set_ylabel("g(r)")
    ax[1].set_xlabel("R / rc")
    ax[1].set_ylabel("G(R) / rc^3")
    ax[0].legend(fontsize=7)
    ax[1].set_title(f"S(0): input {res['s0_input']:.3g}, DPD {res['s0_dpd']:.3g}", fontsize=9)
    save_figure(fig, d / "structure.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in range(n):
        ax.plot(md["msd"]["lags"] * st["s_per"], md["msd"]["msd"][k] * st["m_per"] ** 2, "o-",
                label=f"input {md['species'][k]}")
        ax.plot(dm["msd"]["lags"] * st["tau"], dm["msd"]["msd"][k] * res["rc_m"] ** 2, "s--",
                label=f"DPD {k + 1} ({res['time_map']} time map)")
    ax.set_xlabel("t / s")
    ax.set_ylabel("MSD / m^2")
    ax.legend(fontsize=7)
    save_figure(fig, d / "msd.png")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for a, r, title in ((ax[0], st["meso_viscometer"], "DPD (rc, tau)"), (ax[1], st["continuum_viscometer"], "SPH (SI)")):
        r.plot(ax=a)
        a.set_title(f"{title}: nu_fit = {r.nu_fit:.4g}", fontsize=9)
    save_figure(fig, d / "viscometer_profiles.png")
