"""The transient early-stop rule (multiscale.early_stop): unit cases, exact-solution replay, a real run."""

import numpy as np
import pytest

import multiscale as ms
from multiscale import couette
from multiscale.early_stop import Estimate, decide
from multiscale.errors import ParameterError
from multiscale.viscometer import Viscometer


def _h(*rows):
    return [Estimate(t, nu, err) for t, nu, err in rows]


def test_rule_needs_every_condition():
    ok = _h((0.12, 1.004, 1e-3), (0.2, 1.0, 1e-3))
    assert decide(ok, 0.02).stop
    assert not decide(_h((0.05, 1.0, 1e-3), (0.09, 1.0, 1e-3)), 0.02).stop          # t* < Fo_1/2 = 0.0947
    assert decide(_h((0.07, 1.0, 1e-3), (0.096, 1.0, 1e-3)), 0.02).stop             # one half-time is enough
    assert not decide(_h((0.12, 1.0, 1e-3), (0.2, 1.0, 0.03)), 0.02).stop           # stderr 3 % > 2 %
    assert not decide(_h((0.12, 1.02, 1e-3), (0.2, 1.0, 1e-3)), 0.02).stop          # moved 2 % > 0.5 %
    assert not decide(_h((0.12, 1.006, 1e-3), (0.2, 1.0, 1e-3)), 0.02).stop         # moved 0.6 % > 0.5 %
    assert decide(_h((0.12, 1.006, 1e-3), (0.2, 1.0, 1e-3)), 0.02, drift=0.5).stop  # ... < 1 % with drift 0.5
    assert not decide(_h((0.19, 1.0, 1e-3), (0.2, 1.0, 1e-3)), 0.02).stop           # no fit with <= 80 % of t*
    assert not decide([], 0.02).stop
    assert "moved" in decide(_h((0.12, 1.02, 1e-3), (0.2, 1.0, 1e-3)), 0.02).reason


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, float("nan")])
def test_bad_tolerance_is_a_parameter_error(bad):
    with pytest.raises(ParameterError):
        decide(_h((0.2, 1.0, 1e-3)), bad)


def test_replay_on_exact_profiles_with_a_decaying_start_up_defect():
    """Exact start-up Couette profiles at nu plus a defect that dies out like the SPH wall lag:
    the rule stops before t* = 0.3 and the fit there is within the tolerance of the true nu."""
    nu, d, U0 = 2e-5, 1e-3, 1e-3
    y = np.linspace(0, 1, 21)
    t = np.linspace(0, 0.7, 351)[1:] * d * d / nu
    ts = nu * t / d ** 2
    rng = np.random.default_rng(3)
    u = couette.velocity(ts[:, None], y[None, :]) - 0.05 * np.exp(-ts[:, None] / 0.03) * np.sin(np.pi * y)[None, :]
    u = U0 * (u + 0.002 * rng.standard_normal(u.shape))
    hist, stopped = [], None
    for k in range(20, len(t) + 1, 7):
        f = couette.fit_profiles(t[:k], y * d, u[:k], d, U0, lag=True)
        hist.append(Estimate(f.nu * (t[k - 1] - f.lag_time) / d ** 2, f.nu, f.nu_stderr, k))
        if decide(hist, 0.02).stop:
            stopped = hist[-1]
            break
    assert stopped is not None and stopped.t_star < 0.3
    assert abs(stopped.nu / nu - 1) < 0.02


def test_transient_stop_in_the_real_viscometer_matches_the_steady_run():
    """2D quick cell, LAMMPS: the early-stopped run reads nu within 2 % of the steady run, in fewer steps."""
    enc = ms.generic(ms.Fluid(name="t", density=1000, kinematic_viscosity=2e-5), framework="sph")
    full = Viscometer(enc).run()
    early = Viscometer(enc, stop="transient").run()
    assert early.converged and any("early stop" in n for n in early.notes)
    assert abs(early.nu_fit / full.nu_fit - 1) < 0.02, (early.nu_fit, full.nu_fit)
    assert early.n_steps < 0.6 * full.n_steps, (early.n_steps, full.n_steps)


def test_check_schedule_lands_one_check_just_past_the_earliest_stop():
    """The viscometer's checks (transient rule) are spaced in t*; one lands within 1 % past MIN_FOURIER."""
    from types import SimpleNamespace

    from multiscale import early_stop
    from multiscale.viscometer import runner

    nu, dt, d = 1.7e-5, 3.5e-7, 1e-3
    st = SimpleNamespace(gap=d, plan=SimpleNamespace(dt=dt, steps=160_000), nu_expected=nu, step0=0)
    fo_per_step = nu * dt / d ** 2
    lo = early_stop.MIN_FOURIER
    fo, landed = 0.0, []
    while fo < 2 * lo:
        fo += runner._steps_to_next_check(st, nu, fo) * fo_per_step
        landed.append(fo)
    past = [f for f in landed if f >= lo]
    assert lo <= past[0] <= lo * 1.01, landed
    gaps = np.diff([f for f in landed if f > lo])
    assert np.all(gaps <= runner.CHECK_FOURIER * 1.01), gaps     # fine spacing once the stop is near
    assert landed[1] - landed[0] >= 2 * runner.CHECK_FOURIER        # coarse spacing far from it
    assert runner._steps_to_next_check(st, float("nan"), 0.1) == st.plan.steps // 50   # a failed fit
