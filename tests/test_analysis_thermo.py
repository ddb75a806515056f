"""KB thermodynamics: matrix inversion against binary closed forms and known limits."""

import numpy as np
import pytest

from multiscale.analysis.thermo import (binary, darken, kb_inversion, mutual_diffusion,
                                        self_diffusion)
from multiscale.errors import ParameterError


@pytest.mark.parametrize("G,c", [
    ([[-30.0, 5.0], [5.0, -80.0]], [0.02, 0.01]),
    ([[-20.0, -25.0], [-25.0, -18.0]], [0.03, 0.004]),
])
def test_matrix_form_equals_binary_closed_forms(G, c):
    G, c = np.array(G), np.array(c)
    m = kb_inversion(G, c)
    b = binary(G[0, 0], G[1, 1], G[0, 1], *c)
    assert m["kT_kappa_T"] == pytest.approx(b["kT_kappa_T"], rel=1e-12)
    assert np.allclose(m["partial_molar_volumes"], b["partial_molar_volumes"], rtol=1e-12)
    assert m["gamma"][0, 0] == pytest.approx(b["gamma"], rel=1e-12)
    # Euler: sum_i c_i V_i = 1; Gibbs-Duhem at constant T, P: sum_i N_i dmu_i/dN_j = 0
    assert c @ m["partial_molar_volumes"] == pytest.approx(1.0, rel=1e-12)
    assert np.allclose(c @ m["dmu_dN_TP"], 0.0, atol=1e-9 * np.abs(m["dmu_dN_TP"]).max())


def test_pure_fluid_and_ideal_mixture_limits():
    m = kb_inversion([[-7.0]], [0.1])
    assert m["kT_kappa_T"] == pytest.approx((1 + 0.1 * -7.0) / 0.1)   # 1 + rho G = rho kT kappa
    # ideal mixture: all G equal -> Delta = 0 -> Gamma = 1
    b = binary(-9.0, -9.0, -9.0, 0.02, 0.05)
    assert b["gamma"] == pytest.approx(1.0)
    # ideal gas mixture (G = 0): kT kappa_T = 1 / c, V_i = 1 / c
    g0 = kb_inversion(np.zeros((2, 2)), [0.02, 0.03])
    assert g0["kT_kappa_T"] == pytest.approx(1 / 0.05)
    assert np.allclose(g0["partial_molar_volumes"], 1 / 0.05)


def test_ternary_gamma_is_identity_for_ideal_solution():
    m3 = kb_inversion(np.full((3, 3), -9.0), [0.02, 0.05, 0.01])
    assert np.allclose(m3["gamma"], np.eye(2), atol=1e-12)


def test_darken_fick_and_msd():
    assert darken(0.25, 2.0, 4.0) == pytest.approx(0.75 * 2.0 + 0.25 * 4.0)
    t = np.linspace(0, 100, 51)
    D, err = self_diffusion(t, 6 * 0.3 * t + 0.5)
    assert D == pytest.approx(0.3) and err < 1e-10
    G = np.array([[-30.0, 5.0], [5.0, -80.0]])
    out = mutual_diffusion(G, [0.02, 0.01], [1.0, 2.0])
    b = binary(-30.0, -80.0, 5.0, 0.02, 0.01)
    assert out["D_Fick"] == pytest.approx(b["gamma"] * (1 / 3 * 1.0 + 2 / 3 * 2.0))
    with pytest.raises(ParameterError):
        self_diffusion([1.0], [2.0])
    with pytest.raises(ParameterError):
        kb_inversion([[1.0]], [0.0])
