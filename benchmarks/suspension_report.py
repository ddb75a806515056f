"""Tables and figures of the issue-15 acceptance runs (``benchmarks/suspension_runs.py``).

Usage: ``python benchmarks/suspension_report.py RUNS_DIR`` with RUNS_DIR holding
``fractions.json``, ``confinement.json``, ``spheres.json``, ``spheres_confinement.json``,
``salting.json``, ``walls.json`` and ``defaults.json`` (the CLI runs of the default cell,
``multiscale viscometer sph --fluid oil --solid-fraction PHI --json``, one label per output); figures go to
``docs/figures/``, Markdown tables to stdout.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from multiscale.plotting import pyplot, save_figure
from multiscale.suspension import rheology

FIG = Path(__file__).resolve().parent.parent / "docs" / "figures"


def _load(d: Path, name: str) -> dict:
    p = d / f"{name}.json"
    return {k: v for k, v in json.loads(p.read_text()).items() if "error" not in v} if p.exists() else {}


def fractions(runs: dict, label: str = "d = 20 h (d/R_h = 7.3), 48 x 20 cell", extra: dict | None = None) -> None:
    rows = sorted(runs.values(), key=lambda r: r["solid_fraction"])
    phi = np.array([r["solid_fraction"] for r in rows])
    eta = np.array([r["relative_viscosity"] for r in rows])
    err = np.array([r["relative_viscosity_err"] for r in rows])
    etaf = np.array([r["relative_viscosity_fit"] for r in rows])
    errf = np.array([r["relative_viscosity_fit_err"] for r in rows])
    print("| phi | disks | eta_r (wall stress) | eta_r (start-up fit) | Einstein 1+2phi | Batchelor | KD 2D | spin / free | speed / local |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r, f in zip(rows, phi):
        print(f"| {f:.4f} | {r['n_bodies']:.0f} | {r['relative_viscosity']:.4f} ± {r['relative_viscosity_err']:.4f} | "
              f"{r['relative_viscosity_fit']:.4f} ± {r['relative_viscosity_fit_err']:.4f} | {rheology.einstein(f, 2):.4f} | "
              f"{rheology.batchelor(f):.4f} | {rheology.krieger_dougherty(f, 2):.4f} | "
              f"{r.get('spin_ratio', float('nan')):.3f} ± {r.get('spin_ratio_err', float('nan')):.3f} | "
              f"{r.get('speed_ratio', float('nan')):.3f} |")
    dilute = phi <= 0.1 + 1e-9
    for label, y, e in (("wall stress", eta, err), ("start-up fit", etaf, errf)):
        fit = rheology.intrinsic_viscosity(phi[dilute], y[dilute], e[dilute])
        print(f"\nintrinsic viscosity ({label}, {fit['n']} fractions <= 0.1): [eta] = {fit['slope']:.3f} ± "
              f"{fit['slope_err']:.3f}; Einstein 2D = 2: {100 * (fit['slope'] / 2 - 1):+.1f} % (chi2_red {fit['chi2_red']:.2g})")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    x = np.linspace(0, max(0.32, phi.max() * 1.05), 200)
    ax.plot(x, rheology.einstein(x, 2), "k-", label="Einstein 2D, 1 + 2φ")
    ax.plot(x, rheology.krieger_dougherty(x, 2), "k--", label="Krieger-Dougherty, [η] = 2, φm = 0.82")
    ax.plot(x, rheology.batchelor(x), "k:", label="Batchelor (3D), 1 + 2.5φ + 6.2φ²")
    ax.errorbar(phi, eta, yerr=err, fmt="o", label=f"SPH, wall stress, {label}")
    ax.errorbar(phi, etaf, yerr=errf, fmt="s", mfc="none", label="SPH, start-up fit (same runs)")
    if extra:
        ex = sorted(extra.values(), key=lambda r: r["solid_fraction"])
        ax.errorbar([r["solid_fraction"] for r in ex], [r["relative_viscosity"] for r in ex],
                    yerr=[r["relative_viscosity_err"] for r in ex], fmt="D", label="SPH, wall stress, d = 30 h (d/R_h = 11)")
    ax.set_xlabel("solid fraction φ")
    ax.set_ylabel("relative viscosity η_r")
    ax.legend(fontsize=8)
    save_figure(fig, FIG / "suspension_fractions.png")


def spheres(sets: dict) -> None:
    """3D sphere series: one table per cell, [eta] fits against Einstein's 2.5, Batchelor and KD (3D) beside."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    top = 0.11
    for label, runs in sets.items():
        rows = sorted(runs.values(), key=lambda r: r["solid_fraction"])
        phi = np.array([r["solid_fraction"] for r in rows])
        eta = np.array([r["relative_viscosity"] for r in rows])
        err = np.array([r["relative_viscosity_err"] for r in rows])
        # gap / no-slip radius; runs recorded before the key existed: d/R_h of the 2.75 h default sphere
        conf = rows[0].get("confinement_ratio") or float(label.split("h = d/")[1].split(")")[0]) / (5 ** 0.5 + 0.5)
        print(f"\n### {label} (d/R_h = {conf:.2f})\n")
        print("| phi | spheres | eta_r (wall stress) | eta_r (start-up fit) | Einstein 1+2.5phi | Batchelor | KD 3D | "
              "spin / free | speed / local |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r, f in zip(rows, phi):
            print(f"| {f:.4f} | {r['n_bodies']:.0f} | {r['relative_viscosity']:.4f} ± {r['relative_viscosity_err']:.4f} | "
                  f"{r['relative_viscosity_fit']:.4f} ± {r['relative_viscosity_fit_err']:.4f} | "
                  f"{rheology.einstein(f, 3):.4f} | {rheology.batchelor(f):.4f} | {rheology.krieger_dougherty(f, 3):.4f} | "
                  f"{r.get('spin_ratio', float('nan')):.3f} ± {r.get('spin_ratio_err', float('nan')):.3f} | "
                  f"{r.get('speed_ratio', float('nan')):.3f} |")
        dilute = phi <= 0.1 + 1e-9
        fit = rheology.intrinsic_viscosity(phi[dilute], eta[dilute], err[dilute])
        print(f"\nintrinsic viscosity (wall stress, {fit['n']} fractions <= 0.1, d/R_h = {conf:.2f}): [eta] = "
              f"{fit['slope']:.3f} ± {fit['slope_err']:.3f}; Einstein 3D = 2.5: {100 * (fit['slope'] / 2.5 - 1):+.1f} % "
              f"(chi2_red {fit['chi2_red']:.2g})")
        ax.errorbar(phi, eta, yerr=err, fmt="o", label=f"SPH spheres, wall stress, {label} (d/R_h = {conf:.2f})")
        top = max(top, phi.max() * 1.05)
    x = np.linspace(0, top, 100)
    ax.plot(x, rheology.einstein(x, 3), "k-", label="Einstein, 1 + 2.5φ")
    ax.plot(x, rheology.batchelor(x), "k:", label="Batchelor, 1 + 2.5φ + 6.2φ²")
    ax.plot(x, rheology.krieger_dougherty(x, 3), "k--", label="Krieger-Dougherty, [η] = 2.5, φm = 0.64")
    ax.set_xlabel("solid fraction φ")
    ax.set_ylabel("relative viscosity η_r")
    ax.legend(fontsize=7)
    save_figure(fig, FIG / "suspension_spheres.png")


def salting(runs: dict) -> None:
    print("\n| salt | fraction | eta_r (wall stress) | eta_r (start-up fit) |")
    print("|---|---|---|---|")
    curves: dict = {}
    for label, r in runs.items():
        if "salt_fraction" in r and "U0" not in label:
            kind = label.split(":")[0]
            curves.setdefault(kind, []).append((r["salt_fraction"], r["relative_viscosity"], r["relative_viscosity_err"],
                                                r["relative_viscosity_fit"]))
            print(f"| {kind} | {r['salt_fraction']:.2f} | {r['relative_viscosity']:.4f} ± {r['relative_viscosity_err']:.4f} | "
                  f"{r['relative_viscosity_fit']:.4f} |")
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for kind, pts in curves.items():
        pts = np.array(sorted(pts))
        a.errorbar(pts[:, 0], pts[:, 1], yerr=pts[:, 2], fmt="o-", label=f"{kind} (wall stress)")
        a.plot(pts[:, 0], pts[:, 3], "s--", mfc="none", label=f"{kind} (start-up fit)")
    a.axhline(1, color="k", lw=0.5)
    a.set_xlabel("salt fraction (number)")
    a.set_ylabel("relative viscosity")
    a.legend(fontsize=8)
    print("\n| case | U0 (m/s) | shear rate (1/s) | nu (m2/s, wall stress) | tau (Pa) |")
    print("|---|---|---|---|---|")
    series: dict = {}
    for label, r in runs.items():
        if "U0" not in label:
            continue
        case = label.split(" U0")[0]
        nu = r.get("nu_effective", r.get("nu_stress"))
        nu_err = r.get("nu_effective_err")
        rate = r["wall_speed"] / 1e-3
        tau = 918.0 * 1.02 * nu * rate
        series.setdefault(case, []).append((rate, tau, (nu_err or 0.0) / nu * tau, nu))
        print(f"| {case} | {r['wall_speed']:.2g} | {rate:.3g} | {nu:.5g} | {tau:.4g} |")
    for case, pts in series.items():
        pts = np.array(sorted(pts))
        if len(pts) < 2:
            continue
        pl = rheology.power_law(pts[:, 0], pts[:, 1], pts[:, 2] if np.any(pts[:, 2] > 0) else None)
        print(f"\n{case}: {pl['verdict']} (nu from {pts[0, 3]:.5g} to {pts[-1, 3]:.5g} m2/s over a 4x shear rate)")
        b.errorbar(pts[:, 0], pts[:, 1] / pts[:, 0], yerr=pts[:, 2] / pts[:, 0], fmt="o-",
                   label=f"{case}: n = {pl['n']:.3f} ± {pl['n_err']:.3f}")
    b.set_xscale("log")
    b.set_xlabel("shear rate U0/d (1/s)")
    b.set_ylabel("τ / shear rate (Pa s)")
    b.legend(fontsize=8)
    save_figure(fig, FIG / "suspension_salting.png")


def walls(runs: dict) -> None:
    from multiscale.results import load_h5

    print("\n| wall | nu_fit (m2/s) | nu_stress (m2/s) | vs flat cell (fit, stress) |")
    print("|---|---|---|---|")
    ref = runs.get("flat plain")
    for label, r in runs.items():
        rel = (f"{100 * (r['nu_fit'] / ref['nu_fit'] - 1):+.3f} %, {100 * (r['nu_stress'] / ref['nu_stress'] - 1):+.3f} %"
               if ref else "")
        print(f"| {label} | {r['nu_fit']:.5g} | {r['nu_stress']:.5g} | {rel} |")
    r = runs.get("corrugated mesh")
    if not r or not r.get("output"):
        return
    data = load_h5(r["output"])
    prof = data["profiles"]
    u, y = np.asarray(prof["u_star"]), np.asarray(prof["y_star"])
    deck = data["deck"]["text"]
    deck = deck.decode() if isinstance(deck, bytes) else str(deck)
    import re

    wall = np.array([[float(a), float(b)] for a, b in re.findall(r"create_atoms 2 single (\S+) (\S+) 0", deck)])
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    a.plot(wall[:, 0] * 1e3, wall[:, 1] * 1e3, "ko", ms=3, label="wall particles (from corrugated.stl)")
    a.set_xlabel("x (mm)")
    a.set_ylabel("y (mm)")
    a.set_aspect("equal")
    a.set_ylim(-0.1, 1.05)
    a.axhline(1.0 + 0.025, color="k", lw=2, label="moving wall")
    a.legend(fontsize=7, loc="center right")
    late = u[int(0.7 * len(u)):].mean(axis=0)
    b.plot(late, 1 - y, "o", label="corrugated wall, steady u*")
    if ref and ref.get("output"):
        pr = load_h5(ref["output"])["profiles"]
        up = np.asarray(pr["u_star"])
        b.plot(up[int(0.7 * len(up)):].mean(axis=0), 1 - np.asarray(pr["y_star"]), "s", mfc="none", label="flat wall")
    b.set_xlabel("u / U0")
    b.set_ylabel("y / d")
    b.legend(fontsize=8)
    save_figure(fig, FIG / "suspension_corrugated_wall.png")


def _dilute_series(runs: dict, title: str, cell: str, with_fit_route: bool = False) -> None:
    """A 2D dilute series: its table rows and the intrinsic viscosity against Einstein's 2."""
    if not runs:
        return
    print(f"\n## {title}\n")
    rows = sorted(runs.values(), key=lambda r: r["solid_fraction"])
    for r in rows:
        fit_cell = (f" {r['relative_viscosity_fit']:.4f} ± {r['relative_viscosity_fit_err']:.4f} |"
                    if with_fit_route else "")
        print(f"| {r['solid_fraction']:.4f} | {r['n_bodies']:.0f} | {r['relative_viscosity']:.4f} ± "
              f"{r['relative_viscosity_err']:.4f} |{fit_cell} {rheology.einstein(r['solid_fraction'], 2):.4f} | "
              f"{r.get('spin_ratio', float('nan')):.3f} |")
    fit = rheology.intrinsic_viscosity([r["solid_fraction"] for r in rows], [r["relative_viscosity"] for r in rows],
                                       [r["relative_viscosity_err"] for r in rows])
    print(f"\nintrinsic viscosity (wall stress, {cell}, {fit['n']} fractions): [eta] = {fit['slope']:.3f} ± "
          f"{fit['slope_err']:.3f}; Einstein 2D = 2: {100 * (fit['slope'] / 2 - 1):+.1f} %")


if __name__ == "__main__":
    d = Path(sys.argv[1])
    FIG.mkdir(parents=True, exist_ok=True)
    conf = _load(d, "confinement")   # the d = 30 h series, drawn beside the fractions too
    _dilute_series(conf, "confinement (d = 30 h)", "d = 30 h", with_fit_route=True)
    sph = {lab: _load(d, name) for lab, name in (("3D, 16 x 17 x 14 cell (h = d/16)", "spheres"),
                                                  ("3D, 16 x 21 x 11 cell (h = d/20)", "spheres_confinement"))}
    sph = {k: v for k, v in sph.items() if v}
    if sph:
        print("\n## spheres (3D)")
        spheres(sph)
    _dilute_series(_load(d, "defaults"), "the default suspension cell (2D)", "default cell")
    for name, fn in (("fractions", fractions), ("salting", salting), ("walls", walls)):
        runs = _load(d, name)
        if runs:
            print(f"\n## {name}\n")
            fn(runs, extra=conf) if name == "fractions" else fn(runs)
