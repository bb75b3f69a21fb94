"""Tests of levyglass.fitting.fits and levyglass.fitting.scaling on synthetic data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from levyglass.fitting.fits import (
    FitResult,
    ZFit,
    binomial_T,
    fit_power_law,
    fit_z,
    fit_z_samples,
    z_windows,
)
from levyglass.fitting.scaling import (
    collapse_prt,
    collapse_quality,
    collapse_time_transmission,
    fit_z_collapse,
    z_ansatz,
    z_levy_lorentz,
)

L_SERIES = np.geomspace(20, 2000, 8)


def _coverage_band(n, p=0.6827, k=3.0):
    s = math.sqrt(p * (1 - p) / n)
    return p - k * s, p + k * s


# ----------------------------------------------------------------------------- fit_power_law
def test_exact_power_law_is_recovered_exactly():
    x = np.geomspace(1, 100, 7)
    fr = fit_power_law(x, 2.5 * x**-0.7, 0.01 * 2.5 * x**-0.7)
    assert fr.exponent == pytest.approx(-0.7, abs=1e-12)
    assert fr.prefactor == pytest.approx(2.5, rel=1e-12)
    assert fr.chi2 == pytest.approx(0.0, abs=1e-18)
    assert fr.dof == 5 and fr.n_points == 7 and fr.x_range == (1.0, 100.0)
    assert fr.scale == 1.0
    # a scalar yerr is broadcast
    fs = fit_power_law(x, 2.5 * x**-0.7, 0.01)
    assert fs.exponent == pytest.approx(-0.7, abs=1e-12) and fs.n_points == 7


def test_errors_match_the_analytic_wls_formula():
    """With sigma_ln y = s constant the slope error is s / sqrt(sum (ln x - mean)^2)."""
    x = np.geomspace(3, 300, 9)
    s = 0.02
    y = 4 * x**1.3
    fr = fit_power_law(x, y, s * y)
    lx = np.log(x)
    assert fr.exponent_err == pytest.approx(s / np.sqrt(np.sum((lx - lx.mean()) ** 2)), rel=1e-10)
    assert fr.cov.shape == (2, 2)


def test_error_scaling_when_chi2_red_exceeds_one():
    rng = np.random.default_rng(11)
    x = np.geomspace(1, 100, 12)
    y = x**-0.5 * np.exp(rng.normal(0, 0.1, x.size))  # scatter 0.1, claimed errors 0.01
    e = 0.01 * y
    scaled = fit_power_law(x, y, e)
    raw = fit_power_law(x, y, e, scale_errors=False)
    assert scaled.chi2_red > 1
    assert scaled.scale == pytest.approx(math.sqrt(scaled.chi2_red))
    assert scaled.exponent_err == pytest.approx(raw.exponent_err * scaled.scale)
    assert raw.p_value == pytest.approx(stats.chi2.sf(raw.chi2, raw.dof))


@settings(deadline=None, max_examples=40)
@given(b=st.floats(-3, 3), A=st.floats(1e-3, 1e3), seed=st.integers(0, 2**31))
def test_recovered_within_error_bars(b, A, seed):
    rng = np.random.default_rng(seed)
    x = np.geomspace(5, 5000, 10)
    y = A * x**b
    e = 0.02 * y
    fr = fit_power_law(x, y + rng.normal(0, e), e)
    assert abs(fr.exponent - b) < 5 * fr.exponent_err  # 5 sigma: fails with p ~ 6e-7
    assert abs(math.log(fr.prefactor / A)) < 5 * fr.prefactor_err / fr.prefactor


@pytest.mark.parametrize("scale_errors", [False, True])
def test_fit_power_law_coverage(scale_errors):
    """Over 400 seeds the 1-sigma interval covers the true exponent at ~68%.

    Unscaled errors must have the nominal coverage; scaled ones (never scaled down) may
    only over-cover, and not by much.
    """
    n = 400
    hits = 0
    for seed in range(n):
        rng = np.random.default_rng(seed)
        y = 3 * L_SERIES**-0.8
        e = 0.03 * y
        fr = fit_power_law(L_SERIES, y + rng.normal(0, e), e, scale_errors=scale_errors)
        hits += abs(fr.exponent + 0.8) < fr.exponent_err
    lo, hi = _coverage_band(n)
    cov = hits / n
    if scale_errors:
        assert lo < cov < 0.80
    else:
        assert lo < cov < hi


def test_unweighted_fit_uses_scatter():
    rng = np.random.default_rng(5)
    x = np.geomspace(1, 1e3, 20)
    y = x**0.3 * np.exp(rng.normal(0, 0.05, x.size))
    fr = fit_power_law(x, y)
    res = np.log(y) - (np.log(fr.prefactor) + fr.exponent * np.log(x))
    lx = np.log(x)
    se = np.sqrt(np.sum(res**2) / (x.size - 2) / np.sum((lx - lx.mean()) ** 2))
    assert fr.exponent_err == pytest.approx(se, rel=1e-10)
    assert math.isnan(fr.p_value) and fr.method == "ols-loglog"


def test_to_dict_is_json_ready():
    import json

    fr = fit_z(L_SERIES, np.array([900, 700, 500, 380, 270, 200, 150, 110]), 1000)
    d = fr.to_dict()
    json.dumps(d)
    assert d["z"] == pytest.approx(fr.z) and d["z_err"] == pytest.approx(fr.z_err)
    assert set(FitResult.__dataclass_fields__) <= set(d)


# ----------------------------------------------------------------------------- fit_z
def test_binomial_T():
    T, e = binomial_T([10, 50], [100, 100])
    np.testing.assert_allclose(T, [0.1, 0.5])
    np.testing.assert_allclose(e, np.sqrt(T * (1 - T) / 100))


@pytest.mark.parametrize("z", [1.4, 1.7, 2.0])
def test_fit_z_recovers_z(z):
    rng = np.random.default_rng(int(z * 100))
    N = 200_000
    T = 0.9 * (L_SERIES / L_SERIES[0]) ** -(z - 1)
    fr = fit_z(L_SERIES, rng.binomial(N, T), N)
    assert isinstance(fr, ZFit)
    assert abs(fr.z - z) < 4 * fr.z_err
    assert fr.z_err < 0.01


def test_fit_z_coverage_with_binomial_counts():
    n = 400
    z = 1.7
    N = 20_000
    T = 0.9 * (L_SERIES / L_SERIES[0]) ** -(z - 1)
    hits = {False: 0, True: 0}
    for seed in range(n):
        k = np.random.default_rng(seed).binomial(N, T)
        for sc in (False, True):
            fr = fit_z(L_SERIES, k, N, scale_errors=sc)
            hits[sc] += abs(fr.z - z) < fr.z_err
    lo, hi = _coverage_band(n)
    assert lo < hits[False] / n < hi
    assert lo < hits[True] / n < 0.80


def test_fit_z_refuses_zero_or_full_transmission():
    with pytest.raises(ValueError, match="0 < T < 1"):
        fit_z([10, 20, 40], [5, 0, 1], 100)
    with pytest.raises(ValueError):
        fit_z([10, 20, 40], [5, 200, 1], 100)


def test_fit_z_samples_uses_sample_scatter():
    rng = np.random.default_rng(8)
    z = 1.6
    m = 6
    Tm = 0.8 * (L_SERIES / 20) ** -(z - 1)
    samples = Tm * np.exp(rng.normal(0, 0.05, (m, L_SERIES.size)))
    fr = fit_z_samples(L_SERIES, samples)
    assert abs(fr.z - z) < 4 * fr.z_err
    # the same as a weighted fit of means with standard errors
    ref = fit_power_law(L_SERIES, samples.mean(0), samples.std(0, ddof=1) / math.sqrt(m))
    assert fr.exponent == pytest.approx(ref.exponent) and fr.exponent_err == pytest.approx(ref.exponent_err)
    # ragged input: one array per L
    ragged = [samples[: 2 + (j % 3), j] for j in range(L_SERIES.size)]
    fr2 = fit_z_samples(L_SERIES, ragged)
    assert abs(fr2.z - z) < 5 * fr2.z_err
    with pytest.raises(ValueError, match="at least 2 samples"):
        fit_z_samples(L_SERIES, samples[:1])


# ----------------------------------------------------------------------------- z_windows
def test_z_windows_midpoints_and_values():
    L = np.array([60.0, 120, 250, 400, 800, 1500, 3000])
    # z grows with L: local slope changes
    zL = 1.5 + 0.1 * np.log10(L / 60)
    # build T by integrating d ln T / d ln L = -(z(L) - 1)
    lnL = np.log(L)
    lnT = np.concatenate([[0.0], np.cumsum(-((zL[1:] + zL[:-1]) / 2 - 1) * np.diff(lnL))])
    T = 0.5 * np.exp(lnT)
    w = z_windows(L, T, 0.01 * T, width=4, step=1)
    assert len(w) == 4
    assert w.L_mid[0] == (60 + 400) / 2 == 230
    np.testing.assert_allclose(w.L_first, L[:4])
    np.testing.assert_allclose(w.L_last, L[3:])
    assert np.all(np.diff(w.z) > 0)  # follows the growth of z(L)
    # disjoint windows of 2 points give the exact local slopes
    w2 = z_windows(L, T, 0.01 * T, width=2, step=1)
    np.testing.assert_allclose(w2.z, (zL[1:] + zL[:-1]) / 2, rtol=1e-12)
    ds = w.to_dataset()
    assert "z" in ds and ds.sizes["window"] == 4
    with pytest.raises(ValueError):
        z_windows(L, T, 0.01 * T, width=8)
    with pytest.raises(ValueError):
        z_windows(L, T, 0.01 * T, width=1)


def test_z_windows_errors_cover():
    rng = np.random.default_rng(2)
    z = 1.8
    N = 50_000
    L = np.geomspace(30, 3000, 9)
    T = 0.9 * (L / 30) ** -(z - 1)
    k = rng.binomial(N, T)
    Th, Te = binomial_T(k, N)
    w = z_windows(L, Th, Te, width=3, step=2)
    assert len(w) == 4
    assert np.all(np.abs(w.z - z) < 5 * w.z_err)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("call", [
    lambda: fit_power_law([1, 2, 3], [1, -2, 3]),
    lambda: fit_power_law([1, 2, 3], [1, 2]),
    lambda: fit_power_law([1], [1], [0.1]),
    lambda: fit_power_law([2, 2, 2], [1, 2, 3]),
    lambda: fit_power_law([1, 2, 3], [1, 2, 3], [0.1, 0.0, 0.1]),
    lambda: fit_power_law([1, 2], [1, 2]),
    lambda: fit_power_law([1, np.nan, 3], [1, 2, 3]),
    lambda: binomial_T([1, 2], 0),
])
def test_fit_bad_input(call):
    with pytest.raises(ValueError):
        call()


# ----------------------------------------------------------------------------- ansätze
def test_ansatze():
    assert z_ansatz(0.0) == 1.0 and z_ansatz(0.5) == pytest.approx(4 / 3)
    np.testing.assert_allclose(z_ansatz([0.8, 1.0, 1.5]), [2 / 1.2, 2.0, 2.0])
    np.testing.assert_allclose(z_levy_lorentz([0.2, 0.999, 1.0, 1.7]), [1.2, 1.999, 2.0, 2.0])
    # both are continuous at alpha = 1
    assert z_ansatz(1 - 1e-9) == pytest.approx(2.0) and z_levy_lorentz(1 - 1e-9) == pytest.approx(2.0)


# ----------------------------------------------------------------------------- collapses
def _scaling_f(u):
    """A transmission-time scaling function with a rise, a peak and a tail."""
    return u**-1.5 * np.exp(-0.3 / u) * np.exp(-u)


def _transmission_data(z, seed, N=10**6, Ls=(50, 100, 200, 400)):
    rng = np.random.default_rng(seed)
    edges = np.geomspace(1, 1e6, 81)
    t = np.sqrt(edges[:-1] * edges[1:])
    hists = []
    for L in Ls:
        # expected counts: N * integral of T(t, L) over the bin, T = L^(1-2z) f(t/L^z)
        fine = np.geomspace(1, 1e6, 81 * 20 + 1)
        dens = L ** (1 - 2 * z) * _scaling_f(fine / L**z)
        cum = np.concatenate([[0], np.cumsum(np.diff(fine) * (dens[1:] + dens[:-1]) / 2)])
        mu = N * np.diff(np.interp(edges, fine, cum))
        hists.append(rng.poisson(mu))
    return edges, hists, np.array(Ls, float), N, t


def test_collapse_time_transmission_transform():
    edges, hists, Ls, N, t = _transmission_data(1.7, 0)
    c = collapse_time_transmission(edges, hists, Ls, 1.7, n_rays=N)
    dt = np.diff(edges)
    np.testing.assert_allclose(c.xs[2], t / Ls[2] ** 1.7)
    np.testing.assert_allclose(c.ys[2], Ls[2] ** (2 * 1.7 - 1) * hists[2] / (N * dt))
    np.testing.assert_allclose(c.yerrs[2], Ls[2] ** (2 * 1.7 - 1) * np.sqrt(hists[2]) / (N * dt))
    # integral of the rescaled curve is L^(z-1) T(L) -> the same for all L
    tot = [np.sum(y * np.diff(edges) / L**1.7) for y, L in zip(c.ys, Ls)]
    np.testing.assert_allclose(tot, tot[0], rtol=0.02)


@pytest.mark.parametrize("z_true,seed", [(1.5, 1), (1.8, 2)])
def test_fit_z_collapse_transmission_finds_true_z(z_true, seed):
    edges, hists, Ls, N, _ = _transmission_data(z_true, seed)
    fit = fit_z_collapse(collapse_time_transmission, edges, hists, Ls, n_rays=N, n_boot=20,
                         z_bounds=(1.0, 2.6))
    assert fit.method == "bootstrap"
    assert abs(fit.z - z_true) < 4 * fit.z_err
    assert fit.z_err < 0.02
    # perfect within noise: reduced chi-square ~ 1
    assert 0.5 < fit.quality < 2.0
    # and worse at wrong z
    for dz in (-0.1, 0.1):
        assert collapse_time_transmission(edges, hists, Ls, z_true + dz, n_rays=N).quality > 5 * fit.quality


def _prt_data(z, seed, n_walkers=200_000, times=(100.0, 400.0, 1600.0, 6400.0)):
    """Walker distances with P(r, t) = l^-1 f(r/l), f the Rayleigh-like 2 u exp(-u^2)."""
    rng = np.random.default_rng(seed)
    edges = np.geomspace(0.1, 1e4, 61)
    rows = []
    for t in times:
        ell = t ** (1 / z)
        r = ell * np.sqrt(rng.exponential(size=n_walkers))  # density 2u exp(-u^2) in u = r/l
        rows.append(np.histogram(r, edges)[0])
    return edges, np.array(rows), np.array(times)


def test_fit_z_collapse_prt_finds_true_z():
    z_true = 1.6
    edges, counts, times = _prt_data(z_true, 4)
    fit = fit_z_collapse(collapse_prt, edges, counts, times, counts=True, n_boot=20,
                         z_bounds=(1.0, 2.6))
    assert abs(fit.z - z_true) < 4 * fit.z_err and fit.z_err < 0.03
    good = collapse_prt(edges, counts, times, z_true, counts=True).quality
    for dz in (-0.15, 0.15):
        assert collapse_prt(edges, counts, times, z_true + dz, counts=True).quality > 3 * good
    # the densities passed in directly give the same curves
    dr = np.diff(edges)
    dens = counts / (counts.sum(1, keepdims=True) * dr)
    c1 = collapse_prt(edges, dens, times, z_true)
    c2 = collapse_prt(edges, counts, times, z_true, counts=True)
    for a, b in zip(c1.ys, c2.ys):
        np.testing.assert_allclose(a, b)


def test_collapse_quality_properties():
    x = np.geomspace(0.1, 10, 30)
    y = np.exp(-x) / x
    # identical curves: zero
    assert collapse_quality([x, x * 1.0], [y, y]) == 0.0
    # offset by a factor c: mean squared log difference ln(c)^2
    assert collapse_quality([x, x], [y, 2 * y]) == pytest.approx(math.log(2) ** 2)
    # with errors: normalised by the summed variances
    s = 0.1
    q = collapse_quality([x, x], [y, 2 * y], [s * y, s * 2 * y])
    assert q == pytest.approx(math.log(2) ** 2 / (2 * s**2), rel=1e-6)
    # no overlap: inf
    assert collapse_quality([x, x * 1e3], [y, y]) == math.inf
    with pytest.raises(ValueError):
        collapse_quality([x], [y])


def test_collapse_curvature_error_without_errors():
    z_true = 1.7
    edges, hists, Ls, N, _ = _transmission_data(z_true, 9)
    fracs = [h / N for h in hists]
    fit = fit_z_collapse(collapse_time_transmission, edges, fracs, Ls, z_bounds=(1.0, 2.6))
    assert fit.method == "curvature" and np.isfinite(fit.z_err) and fit.z_err > 0
    assert abs(fit.z - z_true) < 0.02
    d = fit.to_dict()
    assert d["z"] == fit.z


def test_reprs_show_the_physics():
    import numpy as np

    from levyglass.fitting.fits import fit_z
    from levyglass.geometry.measures import fit_alpha_exp

    L = np.array([60.0, 120.0, 240.0, 480.0])
    fr = fit_z(L, np.round(10_000 * 0.3 * (L / 60) ** -0.6), np.full(4, 10_000))
    assert repr(fr).startswith(f"ZFit(z={fr.z:.4f} ± {fr.z_err:.4f}") and "exponent" not in repr(fr)
    fa = fit_alpha_exp(L, 0.1 * (L / 60) ** -0.3)
    assert repr(fa).startswith(f"AlphaExpFit(alpha_exp={fa.alpha_exp:.4f}")


def test_fit_z_samples_floor_bounds_the_error_bars():
    """Two samples that happen to agree give no scatter: the counting error is the floor."""
    from levyglass.fitting.fits import fit_z_samples

    L = np.array([10.0, 20.0, 40.0, 80.0])
    T = 0.5 * L ** -0.8
    same = np.vstack([T, T])
    with pytest.raises(ValueError, match="all equal"):
        fit_z_samples(L, same)
    floor = 0.01 * T
    fr = fit_z_samples(L, same, floor=floor)
    assert fr.z == pytest.approx(1.8, abs=1e-9) and fr.method.endswith("floored")
    # where the samples scatter more than the floor, the floor changes nothing
    rng = np.random.default_rng(3)
    noisy = T * (1 + 0.1 * rng.standard_normal((2, L.size)))
    a = fit_z_samples(L, noisy)
    b = fit_z_samples(L, noisy, floor=1e-9 * T)
    assert a.z == b.z and a.z_err == b.z_err


# ----------------------------------------------------------------------------- extrapolation length
@pytest.mark.parametrize("z, L_e", [(1.8, 60.0), (1.5, 150.0), (1.7, 0.0)])
def test_fit_z_extrapolated_recovers_z_and_L_e(z, L_e):
    """Binomial counts drawn from A (L + L_e)^-(z-1): both parameters come back within
    4σ of the truth; with L_e = 0 it is the plain power law."""
    from levyglass.fitting.fits import fit_z_extrapolated

    rng = np.random.default_rng(int(100 * z + L_e))
    N = 400_000
    T = 0.9 * ((L_SERIES + L_e) / (L_SERIES[0] + L_e)) ** -(z - 1)
    Tm, Te = binomial_T(rng.binomial(N, T), N)
    fr = fit_z_extrapolated(L_SERIES, Tm, Te)
    assert abs(fr.z - z) < 4 * fr.z_err, fr
    assert fr.dof == L_SERIES.size - 3
    if L_e > 0:
        assert abs(fr.L_e - L_e) < 4 * fr.L_e_err, fr
        # the plain power law over the same sizes reads a z below the truth
        assert fit_z(L_SERIES, Tm * N, N).z < z - 4 * fr.z_err
    else:
        assert fr.L_e < 4 * max(fr.L_e_err, 1.0)
    assert np.allclose(fr.predict(L_SERIES), Tm, rtol=0.02)


def test_fit_z_extrapolated_coverage():
    """The 1σ interval of z holds the truth in about 68 % of 300 synthetic series."""
    from levyglass.fitting.fits import fit_z_extrapolated

    n, z, L_e, N = 300, 1.7, 80.0, 100_000
    T = 0.9 * ((L_SERIES + L_e) / (L_SERIES[0] + L_e)) ** -(z - 1)
    hits = 0
    for seed in range(n):
        Tm, Te = binomial_T(np.random.default_rng(seed).binomial(N, T), N)
        fr = fit_z_extrapolated(L_SERIES, Tm, Te, scale_errors=False)
        hits += abs(fr.z - z) < fr.z_err
    lo, hi = _coverage_band(n)
    assert lo < hits / n < hi


def test_fit_z_extrapolated_bad_input():
    from levyglass.fitting.fits import fit_z_extrapolated

    with pytest.raises(ValueError, match="at least 4 distinct sizes"):
        fit_z_extrapolated([10, 20, 40], [0.5, 0.3, 0.2], [0.01] * 3)
    with pytest.raises(ValueError, match="same length"):
        fit_z_extrapolated([10, 20, 40, 80], [0.5, 0.3, 0.2], [0.01] * 3)
    with pytest.raises(ValueError, match="T_err"):
        fit_z_extrapolated([10, 20, 40, 80], [0.5, 0.3, 0.2, 0.1], [0.01, 0.0, 0.01, 0.01])
