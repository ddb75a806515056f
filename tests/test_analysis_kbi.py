"""Kirkwood-Buff integrals: integrators on analytic RDFs, ideal gas, PY hard spheres."""

import numpy as np
import pytest
from scipy.integrate import quad

from multiscale.analysis.kirkwood_buff import (extrapolate_kbi, finite_volume_kbi,
                                               ganguly_correction, running_kbi, u2_kbi)

from _analysis_helpers import ideal_gas, memory_universe
from multiscale.errors import ParameterError

# --------------------------------------------------------------- analytic RDF
G_EXACT = {1: -1.78470, 2: -2.04102, 3: -2.12813}   # ANCHORS §6 (Krüger test RDF)


def kruger_g(r, chi):
    r = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 1 + 1.5 / r * np.exp((1 - r) / chi) * np.cos(2 * np.pi * (r - 1.05))
    return np.where(r >= 0.95, g, 0.0)


def grid(L, dr):
    edges = np.linspace(0.0, L, int(round(L / dr)) + 1)
    return edges, 0.5 * (edges[1:] + edges[:-1])


def quad_weighted(chi, L, weight):
    """Independent adaptive quadrature of 4 pi r^2 h(r) weight(r/L) on [0, L]."""
    core = quad(lambda r: -4 * np.pi * r * r * weight(r / L), 0, 0.95)[0]
    tail = quad(lambda r: 4 * np.pi * r * r * (kruger_g(r, chi) - 1) * weight(r / L),
                0.95, L, limit=1000)[0]
    return core + tail


def u2(x):
    return 1 - 23 / 8 * x ** 3 + 0.75 * x ** 4 + 9 / 8 * x ** 5


@pytest.mark.parametrize("chi", [1, 2, 3])
def test_running_integral_reaches_exact_G_inf(chi):
    edges, rc = grid(80.0, 0.001)
    G = running_kbi(edges, kruger_g(rc, chi) - 1)
    assert G[-1] == pytest.approx(G_EXACT[chi], abs=1e-4)


@pytest.mark.parametrize("chi", [1, 2, 3])
def test_u2_and_finite_volume_match_quadrature_at_L10(chi):
    edges, rc = grid(10.0, 0.0005)
    h = kruger_g(rc, chi) - 1
    assert u2_kbi(edges, h)[-1] == pytest.approx(quad_weighted(chi, 10.0, u2), abs=1e-4)
    w = lambda x: 1 - 1.5 * x + 0.5 * x ** 3  # noqa: E731
    assert finite_volume_kbi(edges, h)[-1] == pytest.approx(quad_weighted(chi, 10.0, w), abs=1e-4)
    assert running_kbi(edges, h)[-1] == pytest.approx(quad_weighted(chi, 10.0, lambda x: 1.0),
                                                      abs=1e-4)
    # for slowly decaying h, u2 at L = 10 is a far better estimate than truncation
    if chi >= 2:
            assert abs(u2_kbi(edges, h)[-1] - G_EXACT[chi]) < 0.2 * abs(
            running_kbi(edges, h)[-1] - G_EXACT[chi])


def test_u2_at_L10_chi2_value():
    # ANCHORS §6 quotes -2.03496 (u2) and -2.16242 (truncation): both sit 1.3e-3 from
    # the adaptive-quadrature values below, a grid artefact of the quoted source.
    edges, rc = grid(10.0, 0.0005)
    h = kruger_g(rc, 2) - 1
    assert u2_kbi(edges, h)[-1] == pytest.approx(-2.036263, abs=2e-5)
    assert running_kbi(edges, h)[-1] == pytest.approx(-2.163732, abs=2e-5)


def test_extrapolation_recovers_exact_surface_law():
    # h chosen so that G(L) = G_inf + F/L + C/L^3 exactly: a compact h
    edges, rc = grid(20.0, 0.001)
    h = np.where(rc < 1.0, -1.0, 0.0)
    G_L = finite_volume_kbi(edges, h)
    g_inf, f_inf = extrapolate_kbi(edges[1:], G_L, (10.0, 20.0))
    assert g_inf == pytest.approx(-4 * np.pi / 3, rel=2e-3)
    assert f_inf == pytest.approx(1.5 * np.pi, rel=2e-2)  # -(3/2) * int 4 pi r^3 h


# ------------------------------------------------------------ Percus-Yevick
def py_hard_sphere_g(eta, r_max=12.0, n=2 ** 14):
    """PY hard-sphere g(r), sigma = 1: analytic Wertheim-Thiele c(r), OZ solved by FFT.

    c(r) = -l1 - 6 eta l2 r - eta l1 r^3 / 2 inside the core (0 outside); the
    radial Fourier transforms are sine sums on r_n = n dr (DST-I).
    """
    from scipy.fft import dst

    rho = 6 * eta / np.pi
    l1 = (1 + 2 * eta) ** 2 / (1 - eta) ** 4
    l2 = -(1 + eta / 2) ** 2 / (1 - eta) ** 4
    dr = r_max / n
    r = np.arange(1, 2 * n + 1) * dr
    c = np.where(r < 1, -l1 - 6 * eta * l2 * r - 0.5 * eta * l1 * r ** 3, 0.0)
    dk = np.pi / ((len(r) + 1) * dr)
    k = np.arange(1, len(r) + 1) * dk
    ck = 4 * np.pi * dr / k * dst(r * c, type=1) / 2
    gam_k = ck / (1 - rho * ck) - ck            # OZ: h = c + rho c*h
    gam = dk / (2 * np.pi ** 2 * r) * dst(k * gam_k, type=1) / 2
    g = np.where(r < 1, 0.0, 1 + gam + c)
    return r, g, rho


def test_percus_yevick_kbi():
    eta = 0.4
    r, g, rho = py_hard_sphere_g(eta)
    dr = r[1] - r[0]
    assert g[np.searchsorted(r, 1.0) + 1] == pytest.approx((1 + eta / 2) / (1 - eta) ** 2,
                                                             rel=5e-3)  # PY contact value
    edges = np.concatenate(([0.0], r + dr / 2))   # bins centred on the grid points
    G = running_kbi(edges, g - 1)
    at10 = int(round(10.0 / dr)) - 1
    assert 1 + rho * G[at10] == pytest.approx((1 - eta) ** 4 / (1 + 2 * eta) ** 2, rel=0.01)
    assert G[at10] == pytest.approx(-0.4 * np.pi, rel=0.01)


# ------------------------------------------------------------------ ideal gas
def test_ganguly_correction_makes_ideal_tail_exactly_one():
    edges = np.linspace(0, 10, 101)
    n, vol = 500, 20.0 ** 3
    g = np.full(100, (n - 1) / n)
    assert np.allclose(ganguly_correction(edges, g, n, vol, same=True), 1.0, atol=1e-12)


def test_ideal_gas_raw_and_corrected():
    from multiscale.analysis import KirkwoodBuff

    n = 1000
    u = ideal_gas(n=n, frames=100, box=30.0, seed=3)
    kb = KirkwoodBuff([u.atoms], nbins=100, rmax=15.0).run()
    r = kb.results
    R = r.R
    expected = -4 * np.pi * R ** 3 / (3 * n)
    raw = r.running_kbi_raw[0, 0]
    # raw G(R) follows -4 pi R^3 / 3N within the block error of the raw curve,
    # recomputed here from the per-frame pair counts with plain numpy
    shells = 4 * np.pi / 3 * np.diff(r.edges ** 3)
    per = []
    for b in np.array_split(np.arange(100), 10):
        g = 2 * r.frame_counts[b, 0].mean(axis=0) / (shells * n * n / 30.0 ** 3)
        per.append(np.cumsum((g - 1) * shells))
    assert np.allclose(np.mean(per, axis=0), raw)
    se = np.std(per, axis=0, ddof=1) / np.sqrt(10)
    big = R > 5
    assert np.all(np.abs(raw[big] - expected[big]) < 4 * se[big])
    assert abs(raw[-1] - expected[-1]) < 0.3 * abs(expected[-1])
    # corrected: G_inf = 0 within three standard errors, for every estimator
    for m in ("extrapolation", "u2", "running"):
        g, e = r[f"G_inf_{m}"][0, 0], r[f"G_inf_{m}_err"][0, 0]
        assert np.isfinite(e) and e > 0
        assert abs(g) < 3 * e, (m, g, e)
    # and the correction removed most of the -4 pi R^3/3N bias
    assert abs(r.G_inf[0, 0]) < 0.3 * abs(expected[-1])


def test_normalisation_is_tracked():
    from multiscale.analysis import KirkwoodBuff

    u = ideal_gas(n=300, frames=5, box=20.0, seed=4)
    a = KirkwoodBuff([u.atoms], nbins=20, normalisation="N_iN_j/V").run().results
    b = KirkwoodBuff([u.atoms], nbins=20, normalisation="N_i(N_j-1)/V").run().results
    assert a.rdf_normalisation == "N_iN_j/V" and b.rdf_normalisation == "N_i(N_j-1)/V"
    assert np.allclose(b.rdf_raw, a.rdf_raw * 300 / 299)
    # the correction works from the N_iN_j RDF whichever is reported
    assert np.allclose(a.rdf, b.rdf)
    assert np.allclose(a.G_inf, b.G_inf)


def test_matches_interrdf_and_residue_centres():
    """Binary mixture: g_ij against InterRDF; by='residues' on 2-bead molecules."""
    from MDAnalysis.analysis.rdf import InterRDF

    from multiscale.analysis import KirkwoodBuff

    rng = np.random.default_rng(5)
    n_mol, box = 200, 25.0
    centres = rng.random((4, n_mol, 1, 3)) * box
    bead = np.concatenate([centres - [0.5, 0, 0], centres + [0.5, 0, 0]], axis=2)
    coords = np.mod(bead.reshape(4, 2 * n_mol, 3), box)       # molecules broken by PBC
    resindex = np.repeat(np.arange(n_mol), 2)
    names = np.array(["A", "B"] * n_mol)
    u = memory_universe(coords, box=[box] * 3, names=names, resindex=resindex)
    a, b = u.select_atoms("name A"), u.select_atoms("name B")
    rmax = 12.0
    kb = KirkwoodBuff([a, b], nbins=60, rmax=rmax).run()
    ref = InterRDF(a, b, nbins=60, range=(0, rmax)).run()
    assert np.allclose(kb.results.rdf_raw[0, 1], ref.results.rdf, rtol=1e-10, atol=1e-12)
    ref_aa = InterRDF(a, a, nbins=60, range=(0, rmax), exclusion_block=(1, 1)).run()
    kb2 = KirkwoodBuff([a], nbins=60, rmax=rmax, normalisation="N_i(N_j-1)/V").run()
    assert np.allclose(kb2.results.rdf_raw[0, 0][1:], ref_aa.results.rdf[1:], rtol=1e-10)
    # residue centres (geometry) are the unbroken molecule centres
    kr = KirkwoodBuff([u.atoms], by="residues", center="geometry", nbins=60, rmax=rmax).run()
    cu = memory_universe(np.mod(centres[:, :, 0, :], box), box=[box] * 3)
    kc = KirkwoodBuff([cu.atoms], nbins=60, rmax=rmax).run()
    assert np.array_equal(kr.results.frame_counts, kc.results.frame_counts)
    assert kr.results.counts[0] == n_mol


def test_multiprocessing_backend_gives_identical_results():
    from multiscale.analysis import KirkwoodBuff

    u = ideal_gas(n=400, frames=12, box=20.0, seed=6)
    s = KirkwoodBuff([u.atoms], nbins=40, n_blocks=4).run()
    p = KirkwoodBuff([u.atoms], nbins=40, n_blocks=4).run(backend="multiprocessing", n_workers=2)
    assert np.array_equal(s.results.frame_counts, p.results.frame_counts)
    assert np.allclose(s.results.G_inf, p.results.G_inf)
    assert np.allclose(s.results.G_inf_err, p.results.G_inf_err, equal_nan=True)


def test_multiprocessing_workers_do_not_inherit_a_held_lock():
    """A lock held by another thread at the moment the workers start (here tqdm's, which every progress bar
    takes and tqdm's monitor thread holds now and then) must not reach the workers: forked workers would wait
    on it forever (the suite hung so once).  The run happens in a child process so a regression fails, not hangs."""
    import subprocess
    import sys
    from pathlib import Path

    code = """
import sys, threading, time
sys.path.insert(0, %r)
from tqdm import tqdm
from _analysis_helpers import ideal_gas
from multiscale.analysis import KirkwoodBuff
lock, held = tqdm.get_lock(), threading.Event()
def hold():
    with lock:
        held.set()
        time.sleep(2.0)
threading.Thread(target=hold, daemon=True).start()
held.wait()
u = ideal_gas(n=200, frames=8, box=20.0, seed=6)
r = KirkwoodBuff([u.atoms], nbins=20, n_blocks=2).run(backend="multiprocessing", n_workers=2)
print("ok", int(r.results.frame_counts.sum()))
""" % str(Path(__file__).parent)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.startswith("ok"), (p.returncode, p.stdout, p.stderr[-1500:])


def test_chunked_histogram_matches_full_matrix():
    from MDAnalysis.lib.distances import distance_array, self_distance_array

    from multiscale.analysis._histogram import pair_histogram

    rng = np.random.default_rng(7)
    box = np.array([18.0, 21.0, 19.0, 90, 90, 90])
    a, b = rng.random((333, 3)) * box[:3], rng.random((250, 3)) * box[:3]
    for method in ("dense", "nsgrid"):
        for rmax in (9.0, 3.0):
            ref = np.histogram(self_distance_array(a, box=box), bins=30, range=(0, rmax))[0]
            got = pair_histogram(a, rmax=rmax, nbins=30, box=box, method=method, max_elements=999)
            assert np.array_equal(got, ref)
            ref = np.histogram(distance_array(a, b, box=box), bins=30, range=(0, rmax))[0]
            got = pair_histogram(a, b, rmax=rmax, nbins=30, box=box, method=method,
                                 max_elements=999)
            assert np.array_equal(got, ref)


@pytest.mark.parametrize("nbins", [7, 200, 1000])
def test_fast_kernel_counts_equal_mdanalysis_pair_for_pair(nbins):
    """Single-precision kernel + exact re-binning near edges == numpy.histogram of
    MDAnalysis' double-precision distance_array (what InterRDF bins), count for count."""
    from MDAnalysis.lib.distances import distance_array

    from multiscale.analysis._histogram import pair_histogram

    rng = np.random.default_rng(11)
    box = np.array([31.0, 27.5, 29.0, 90, 90, 90], dtype=np.float32)
    x = (rng.random((1600, 3)) * box[:3]).astype(np.float32)
    x[::3] += box[:3]                     # unwrapped images must not matter
    x[1::5] -= 2 * box[:3]
    a, b = x[:800], x[800:]
    rmax = 0.5 * 27.5

    def ref(d):
        d = d[d <= rmax]
        return np.histogram(d, bins=nbins, range=(0.0, rmax))[0]

    kw = dict(rmax=rmax, nbins=nbins, method="dense")
    d = distance_array(a, a, box=box)
    assert np.array_equal(pair_histogram(a, None, box=box, **kw), ref(d[np.triu_indices(800, 1)]))
    d = distance_array(a, b, box=box)
    assert np.array_equal(pair_histogram(a, b, box=box, **kw), ref(d))
    np.fill_diagonal(d, np.inf)
    assert np.array_equal(pair_histogram(a, b, box=box, exclude_diagonal=True, **kw), ref(d))
    # no box, and a triclinic box (the double-precision fallback)
    d = distance_array(a, b)
    assert np.array_equal(pair_histogram(a, b, box=None, **kw), ref(d))
    tri = np.array([31.0, 31.0, 31.0, 70, 80, 90], dtype=np.float32)
    d = distance_array(a, b, box=tri)
    got = pair_histogram(a, b, box=tri, rmax=10.0, nbins=nbins, method="dense")
    assert np.array_equal(got, np.histogram(d[d < 10.0], bins=nbins, range=(0.0, 10.0))[0])
    # bounded memory: re-binning in small batches gives the same counts
    d = distance_array(a, a, box=box)
    assert np.array_equal(pair_histogram(a, None, box=box, max_elements=1000, **kw),
                          ref(d[np.triu_indices(800, 1)]))


def test_pooling_two_halves_equals_the_whole_trajectory():
    """KirkwoodBuff.pool on two segments gives exactly the analysis of all their frames."""
    from multiscale.analysis import KirkwoodBuff

    u = ideal_gas(n=300, frames=40, box=18.0, seed=8)
    sel = [u.atoms[:200], u.atoms[200:]]
    whole = KirkwoodBuff(sel, nbins=40).run().results
    a = KirkwoodBuff(sel, nbins=40).run(stop=20)
    b = KirkwoodBuff(sel, nbins=40).run(start=20)
    pooled = a.pool([b]).results
    for key in ("G_inf", "G_inf_err", "G_inf_jackknife", "rdf"):
        assert np.allclose(pooled[key], whole[key], rtol=1e-12, atol=1e-12), key
    assert a.n_frames == 40
    with pytest.raises(ParameterError):
        a.pool([KirkwoodBuff(sel, nbins=50).run(stop=5)])
    with pytest.raises(ParameterError):
        a.pool([KirkwoodBuff(sel, nbins=40)])
