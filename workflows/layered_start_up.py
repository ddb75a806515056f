"""Reproduce docs/coupling.md's eleventh pass: the same-fluid layered start-up from rest, pooled over many seeds.

Issue 13 item 2 asks one nu fitted to the whole same-fluid profile (``--lower dpd:water --upper sph:water``) to
lie within 5 % of the target.  One 16-replica reference run has an error of ~11 % (thermal noise of the DPD
layer), so the answer needs a few hundred start-ups.  This workflow runs them one seed per LAMMPS run, on as
many worker processes as asked, keeps every start-up's profiles (``OUT/ARM_sSEED.npz``, resumable), and fits
the mean profile of each arm with the viscometer's own fit (``couette.fit_profiles(lag=True)`` against the
exact two-layer curves) and with the layered result's one factor per layer
(``coupling.estimate.layer_viscosities``), each with a bootstrap over start-ups.

Arms (each is the reference cell, same fluid, one replica per seed, no room unless the arm gives one; the
probe is off):

* ``rest:TAU`` -- the shipped protocol with TAU DPD time units at rest before the start (the preset's 30);
* ``wall:GW`` -- the shipped protocol with the DPD wall friction factor GW (the DPD region's ``wall_friction``,
  the preset's 5) in place of the preset's: where the DPD layer's no-slip plane lies (docs/coupling.md, twelfth
  pass);
* ``room:R`` -- the shipped protocol with R beads of the DPD layer left out (its ``room`` option): the
  layer's bulk packing during the start-up (docs/coupling.md, twelfth pass);
* ``preshear:P:R`` -- first +U0 for P steady times, then R steady times at rest, then the measured start-up
  (rheometry's pre-shear and rest; an R&D stage inserted into the scene, not a product option).

Every start-up's shear stage is 0.8 steady times long (the transient; the preset's 2.5 add steady frames that
hold no information on nu).

Usage::

    python workflows/layered_start_up.py run --arm rest:30 --seeds 10001-10400 --workers 2 --out out/start_up
    python workflows/layered_start_up.py run --arm preshear:0.9:0.9 --seeds 8001-8050 --workers 2 --out out/start_up
    python workflows/layered_start_up.py fit --out out/start_up

About 15-20 s per start-up on one core (7,600 steps at rest and 10,500 sheared, 1104 particles).
"""

from __future__ import annotations

import argparse
import glob
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DURATION = 0.8   # steady times of shear per start-up


def _viscometer(arm: str, seed: int, workdir: Path):
    import multiscale.coupling.layered as layered
    from multiscale.coupling import LayeredViscometer
    from multiscale.coupling.cli import parse_layer
    from multiscale.scene import Stage
    from multiscale.two_layer import TwoLayerCouette

    kind, *args = arm.split(":")
    options = ({"lower": {"wall_friction": float(args[0])}} if kind == "wall" else
               {"lower": {"room": int(args[0])}} if kind == "room" else None)
    base = layered.preset
    if kind == "rest":   # the preset's rest, for this cell only (the scene is built here, not at run time)
        layered.preset = lambda name: {**base(name), "equilibration_tau": float(args[0])}
    try:
        v = LayeredViscometer(parse_layer("dpd:water", "--lower"), parse_layer("sph:water", "--upper"),
                              preset="reference", replicas=1, room_probe=False, duration=DURATION, seed=seed,
                              workdir=workdir, region_options=options)
    finally:
        layered.preset = base
    if kind == "preshear":
        st = v.setup
        steady = TwoLayerCouette.from_metadata(st.info["exact"]).steady_time
        n_p, n_r = (100 * int(round(float(a) * steady / st.plan.dt / 100)) for a in args)
        inner, U0 = st.scene_for, st.wall_speed

        def scene_for(seed_value):
            sc = inner(seed_value)
            i = next(k for k, g in enumerate(sc.stages) if g.name.startswith("shear"))
            sc.stages[i:i] = [Stage("pre-shear", n_p, before=[f"velocity top set {U0:.8g} 0 0 units box"],
                                    origin=f"R&D: pre-shear at U0 for {args[0]} steady times"),
                              Stage("rest", n_r, before=["velocity top set 0 0 0 units box"],
                                    origin=f"R&D: rest for {args[1]} steady times")]
            return sc
        st.scene_for = scene_for
    elif kind not in ("rest", "wall", "room"):
        raise SystemExit(f"unknown arm {arm!r}: rest:TAU, wall:GW, room:R or preshear:P:R")
    return v


def _one(arm: str, seed: int, out: str) -> str:
    path = Path(out) / f"{arm.replace(':', '_')}_s{seed}.npz"
    if path.exists():
        return f"{path.name}: kept"
    v = _viscometer(arm, seed, Path(out) / "work" / path.stem)
    r = v.run(plot=False)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, t=r.t, y=r.y_star, u=r.u_star, nu=r.nu_fit, nu_target=r.nu_target, status=r.status)
    tmp.replace(path)
    return f"{path.name}: nu_fit/target {r.nu_fit / r.nu_target:.3f} ({r.status})"


def _seeds(text: str) -> list[int]:
    from multiscale.lists import parse_list

    if "-" in text and "," not in text:
        a, b = parse_list(text.replace("-", ","), "--seeds", kind=int, low=0, example="1-16")
        return list(range(a, b + 1))
    return parse_list(text, "--seeds", kind=int, low=0, unique=True, example="1,2,5")


def run(arm: str, seeds: list[int], workers: int, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for line in pool.map(_one, [arm] * len(seeds), seeds, [str(out)] * len(seeds)):
            print(line, flush=True)


def fit(out: Path, resamples: int = 100) -> None:
    from multiscale import couette
    from multiscale.coupling.estimate import layer_viscosities
    from multiscale.two_layer import TwoLayerCouette

    st = _viscometer("rest:30", 1, out / "work" / "fit").setup
    model = TwoLayerCouette.from_metadata(st.info["exact"])
    rng = np.random.default_rng(0)
    arms = sorted({Path(f).name.rsplit("_s", 1)[0] for f in glob.glob(str(out / "*_s*.npz"))})
    for arm in arms:
        runs = [np.load(f) for f in sorted(glob.glob(str(out / f"{arm}_s*.npz")))]
        runs = [r for r in runs if str(r["status"]) == "completed"]
        t, y, target = runs[0]["t"], runs[0]["y"], float(runs[0]["nu_target"])
        U = np.array([r["u"] for r in runs])

        def nu(sel):
            f = couette.fit_profiles(t, y * st.gap, U[sel].mean(0) * st.wall_speed, st.gap, st.wall_speed,
                                     lag=True, solution=st.solution)
            return f.nu / target
        def layers(sel):   # the layered result's own two-viscosity fit (nu_fit_lower_ratio / nu_fit_upper_ratio)
            f = layer_viscosities(t, st.gap * (1.0 - y), U[sel].mean(0), model)
            return f.lower, f.upper
        boot = [nu(rng.integers(0, len(U), len(U))) for _ in range(resamples)]
        print(f"{arm}: {len(U)} start-ups, nu_fit / target {nu(slice(None)):.3f} +- {np.std(boot):.3f} "
              f"(bootstrap over start-ups, 16-84 % [{np.percentile(boot, 16):.3f}, {np.percentile(boot, 84):.3f}])")
        lo, up = layers(slice(None))
        two = np.array([layers(rng.integers(0, len(U), len(U))) for _ in range(max(2, resamples // 5))])
        print(f"    one factor per layer: lower (DPD) {lo:.3f} +- {two[:, 0].std():.3f}, upper (SPH) {up:.3f} +- "
              f"{two[:, 1].std():.3f} x target (bootstrap, {len(two)} resamples)")
        plane = np.array([_wall_plane(t, y, U[sel].mean(0), model) for sel in
                          [slice(None)] + [rng.integers(0, len(U), len(U)) for _ in range(max(2, resamples // 5))]])
        print(f"    one nu with the bottom wall's no-slip plane free: nu / target {plane[0, 0]:.3f} +- "
              f"{plane[1:, 0].std():.3f}, plane {plane[0, 1]:+.4f} +- {plane[1:, 1].std():.4f} d above the first "
              f"fluid row (bootstrap, {len(plane) - 1} resamples)")


def _wall_plane(t, y_star, u, model):
    """One nu and the bottom wall's no-slip plane (a height above the first fluid row, in units of the gap) fitted
    to the whole profile: the exact two-layer start-up of a lower layer thinner by that height (R&D: where the
    DPD wall row grips its layer, docs/coupling.md, twelfth pass)."""
    from scipy.optimize import least_squares

    from multiscale.two_layer import TwoLayerCouette

    d = model.d1 + model.d2
    yb = d * (1.0 - y_star)

    def residual(p):
        nu, lag, shift = p
        cell = TwoLayerCouette(model.d1 - shift * d, model.d2, model.rho1, nu * model.nu1, model.rho2,
                               nu * model.nu2, model.U0)
        tt = np.clip(t - lag, 0.0, None)
        return (np.asarray(cell.velocity(tt[:, None], np.clip(yb - shift * d, 0.0, None)[None, :])) / model.U0
                - u).ravel()

    r = least_squares(residual, [1.0, 0.0, 0.0], x_scale=[0.05, 1e-3, 0.01])
    return r.x[0], r.x[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("run", "fit"))
    ap.add_argument("--arm", default="rest:30")
    ap.add_argument("--seeds", default="1-16", help="A-B or a comma list")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--resamples", type=int, default=100)
    ap.add_argument("--out", type=Path, default=Path("out/start_up"))
    a = ap.parse_args(argv)
    if a.what == "run":
        run(a.arm, _seeds(a.seeds), a.workers, a.out.resolve())
    else:
        fit(a.out.resolve(), a.resamples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
