"""S(0) and Bhatia-Thornton structure factors from KB integrals: identities and limits."""

import numpy as np
import pytest

from multiscale.analysis.structure_factor import (bhatia_thornton, number_fluctuations,
                                                  s0_from_kbi, s0_one_species)
from multiscale.analysis.thermo import binary, kb_inversion
from multiscale.errors import ParameterError

from _analysis_helpers import ideal_gas


def random_states(k=20, seed=4):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        c = rng.uniform(2.0, 8.0, 2)                 # nm^-3
        G = rng.uniform(-0.3, 0.1, (2, 2))           # nm^3, hard-core-like (negative)
        G = 0.5 * (G + G.T)
        yield G, c


@pytest.mark.parametrize("G,c", list(random_states()))
def test_bhatia_thornton_identities_against_kb_inversion(G, c):
    """Fluctuation route (B matrix) vs the closed-form KB inversion of thermo.binary:
    S_NN = rho kT kappa_T + delta^2 S_cc, S_Nc = -delta S_cc, S_cc = x1 x2 / Gamma."""
    bt = bhatia_thornton(G, c)
    th = binary(G[0, 0], G[1, 1], G[0, 1], c[0], c[1])
    rho = c.sum()
    x1, x2 = c / rho
    delta = rho * (th["partial_molar_volumes"][0] - th["partial_molar_volumes"][1])
    assert bt["S_NN"] == pytest.approx(rho * th["kT_kappa_T"] + delta ** 2 * bt["S_cc"], rel=1e-10)
    assert bt["S_Nc"] == pytest.approx(-delta * bt["S_cc"], rel=1e-9, abs=1e-12)
    assert bt["S_cc"] == pytest.approx(x1 * x2 / th["gamma"], rel=1e-12)
    # the general n-component inversion agrees with the binary closed forms
    inv = kb_inversion(G, c)
    assert inv["kT_kappa_T"] == pytest.approx(bt["kT_kappa_T"], rel=1e-10)


def test_limits():
    c = np.array([6.0, 2.0])
    # ideal mixture: no correlations
    bt = bhatia_thornton(np.zeros((2, 2)), c)
    assert bt["S_NN"] == pytest.approx(1.0) and bt["S_cc"] == pytest.approx(0.75 * 0.25)
    assert bt["S_Nc"] == pytest.approx(0.0, abs=1e-15) and bt["gamma"] == pytest.approx(1.0)
    # two labels of one fluid: S_NN is the one-species S(0), S_cc stays ideal
    G = -0.1
    bt = bhatia_thornton(np.full((2, 2), G), c)
    s0, _ = s0_one_species(G, c.sum())
    assert bt["S_NN"] == pytest.approx(s0, rel=1e-12) and s0 == pytest.approx(1 - 0.8)
    assert bt["S_cc"] == pytest.approx(0.75 * 0.25, rel=1e-12)
    # one species: S(0) = rho kT kappa_T of the KB inversion
    inv = kb_inversion([[G]], [8.0])
    assert s0 == pytest.approx(8.0 * inv["kT_kappa_T"], rel=1e-12)
    assert number_fluctuations([[G]], [8.0])[0, 0] == pytest.approx(s0)


def test_bad_input():
    with pytest.raises(ParameterError):
        bhatia_thornton(np.zeros((3, 3)), [1.0, 1.0, 1.0])
    with pytest.raises(ParameterError):
        number_fluctuations([[np.nan]], [1.0])
    with pytest.raises(ParameterError):
        number_fluctuations([[0.0]], [-1.0])


def test_s0_of_an_ideal_gas_trajectory_is_one():
    from multiscale.analysis import KirkwoodBuff

    u = ideal_gas(n=1500, frames=40, box=25.0, seed=21)
    kb = KirkwoodBuff([u.atoms], nbins=60).run()
    out = s0_from_kbi(kb.results)
    assert out["S0_err"] > 0 and out["units"]["kT_kappa_T"] == "A^3"
    assert abs(out["S0"] - 1.0) < 4 * out["S0_err"] + 0.01
    # two random labels of the same ideal gas: S_NN ~ 1, S_cc ~ x1 x2
    kb2 = KirkwoodBuff([u.atoms[:1000], u.atoms[1000:]], nbins=60).run()
    bt = s0_from_kbi(kb2.results)
    assert abs(bt["S0"] - 1.0) < 4 * bt["S0_err"] + 0.01
    assert bt["S_cc"] == pytest.approx(1000 * 500 / 1500 ** 2, rel=0.1)


def test_jackknife_error_of_a_mean_is_the_standard_error():
    """For a mean, leave-one-out estimates give exactly std/sqrt(n) (the textbook identity)."""
    from multiscale.analysis.structure_factor import jackknife_error

    x = np.random.default_rng(5).normal(size=12)
    loo = np.array([np.delete(x, b).mean() for b in range(len(x))])
    assert jackknife_error(loo) == pytest.approx(x.std(ddof=1) / np.sqrt(len(x)), rel=1e-12)
    assert np.isnan(jackknife_error([1.0]))


def test_s0_and_gamma_errors_describe_the_scatter_of_independent_trajectories():
    """Error bars against the measured scatter of 24 independent ideal-gas trajectories.

    Two random labels of an ideal gas: S_NN(0) = 1 and Gamma = 1 exactly.  The jackknife
    errors (covariance of the G_ij kept) must describe the trajectory-to-trajectory
    scatter (in a dense liquid, unlike here, the independent propagation is far too wide:
    docs/chain.md).
    """
    from multiscale.analysis import KirkwoodBuff

    s0, gam, e_s, e_g = [], [], [], []
    for seed in range(24):
        u = ideal_gas(n=400, frames=20, box=16.0, seed=100 + seed)
        out = s0_from_kbi(KirkwoodBuff([u.atoms[:280], u.atoms[280:]], nbins=40).run().results)
        assert out["error_method"] == "jackknife"
        s0.append(out["S0"]); gam.append(out["gamma"])
        e_s.append(out["S0_err"]); e_g.append(out["gamma_err"])
    # 24 samples: the sample std is known to about +-15 % (one sigma)
    for vals, errs in ((s0, e_s), (gam, e_g)):
        ratio = np.mean(errs) / np.std(vals, ddof=1)
        assert 0.6 < ratio < 1.6, ratio
    assert abs(np.mean(s0) - 1.0) < 4 * np.std(s0) / np.sqrt(24)
    assert abs(np.mean(gam) - 1.0) < 4 * np.std(gam) / np.sqrt(24)
