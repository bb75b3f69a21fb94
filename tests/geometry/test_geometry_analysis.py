"""Tests of levyglass.geometry.measures: analytic V/A, alpha_eff, sampled V/A, epsilon, phi(L)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from levyglass.geometry.measures import (
    alpha_eff,
    alpha_eff_window,
    epsilon,
    fit_alpha_exp,
    turbid_series,
    va_analytic,
    va_asymptotic,
    va_sampled,
)
from levyglass.geometry.packing import Packing
from levyglass.geometry.radii import radii

alphas = st.floats(min_value=0.0, max_value=3.0, allow_nan=False)
rmaxes = st.floats(min_value=1.0, max_value=1e5, allow_nan=False)


def va_quad(r_max, alpha, d=2):
    """V/A by direct numerical integration of eq. v_a_continui with p(r) = r^-(1+beta)."""
    beta = alpha + d - 1
    if r_max == 1.0:
        return 1.0 / d
    # substitute r = e^s so that the integrands are smooth on [0, ln r_max]
    ell = math.log(r_max)
    V = integrate.quad(lambda s: math.exp(s * (d - beta)), 0.0, ell, epsabs=0, epsrel=1e-12)[0]
    A = integrate.quad(lambda s: math.exp(s * (d - 1 - beta)), 0.0, ell, epsabs=0, epsrel=1e-12)[0]
    # C_V / C_A = 1/d
    return V / (d * A)


def va_paper(r_max, alpha):
    """Eq. analyt_finite exactly as printed (d = 2), for alpha away from 0 and 1."""
    return 0.5 * (r_max ** (1 - alpha) - 1) / (r_max ** (-alpha) - 1) * (-alpha) / (1 - alpha)


def one_minus_alpha_eff_paper(L, alpha):
    """Eq. VA_dlog exactly as printed."""
    return (1 - alpha) / (1 - L ** (alpha - 1)) + alpha * L ** (-alpha) / (L ** (-alpha) - 1)


# ----------------------------------------------------------------------------- V/A
@settings(deadline=None, max_examples=60)
@given(r_max=rmaxes, alpha=alphas, d=st.sampled_from([2, 3]))
def test_va_analytic_matches_numerical_integral(r_max, alpha, d):
    assert va_analytic(r_max, alpha, d=d) == pytest.approx(va_quad(r_max, alpha, d), rel=1e-9)


@pytest.mark.parametrize("alpha", [0.3, 0.6, 1.4, 2.5])
def test_va_analytic_matches_printed_formula(alpha):
    r = np.geomspace(2, 1e4, 9)
    np.testing.assert_allclose(va_analytic(r, alpha), va_paper(r, alpha), rtol=1e-12)


def test_va_analytic_limits_exact():
    r = np.array([1.0, 1.5, 10.0, 1500.0])
    # alpha = 1: (1/2) ln r / (1 - 1/r); r = 1 -> 1/2
    want1 = np.where(r == 1, 0.5, 0.5 * np.log(r) / (1 - 1 / np.where(r == 1, 2, r)))
    np.testing.assert_allclose(va_analytic(r, 1.0), want1, rtol=1e-14)
    # alpha -> 0: (r - 1) / (2 ln r)
    want0 = np.where(r == 1, 0.5, (r - 1) / (2 * np.log(np.where(r == 1, 2, r))))
    np.testing.assert_allclose(va_analytic(r, 0.0), want0, rtol=1e-14)
    # continuity around the limits
    for a0 in (1.0, 0.0):
        for rr in (10.0, 1500.0):
            near = va_analytic(rr, a0 + 1e-9)
            assert near == pytest.approx(va_analytic(rr, a0), rel=1e-7)


def test_va_analytic_vectorised_and_scalar():
    out = va_analytic(np.array([[10.0], [100.0]]), np.array([0.5, 1.0, 1.5]))
    assert out.shape == (2, 3)
    assert isinstance(va_analytic(10.0, 0.5), float)
    assert out[1, 0] == pytest.approx(va_analytic(100.0, 0.5))


@pytest.mark.parametrize("alpha,r_max", [(0.6, 100.0), (0.2, 50.0), (1.0, 30.0), (1.8, 20.0)])
def test_va_sampled_of_eq1_radii_converges_to_analytic(alpha, r_max):
    """Eq. (1) lays radii on the quantiles of p(r): V/A converges as 1/n."""
    target = va_analytic(r_max, alpha)
    e1 = va_sampled(radii(40_000, r_max, alpha)) / target - 1
    e2 = va_sampled(radii(160_000, r_max, alpha)) / target - 1
    assert abs(e2) < 3e-3
    assert 3.0 < e1 / e2 < 5.0  # first-order convergence in 1/n


def test_va_sampled_definition_and_packing():
    r = np.array([1.0, 2.0, 3.0])
    want = np.mean(np.pi * r**2) / np.mean(2 * np.pi * r)
    assert va_sampled(r) == pytest.approx(want, rel=1e-14)
    p = Packing.from_arrays([3.0, 10.0, 20.0], [1.0, 5.0, 9.0], r, 30.0, 12.0)
    assert va_sampled(p) == pytest.approx(want, rel=1e-14)
    # 3d: <4/3 pi r^3> / <4 pi r^2>
    want3 = np.mean(4 / 3 * np.pi * r**3) / np.mean(4 * np.pi * r**2)
    assert va_sampled(r, d=3) == pytest.approx(want3, rel=1e-14)


# ----------------------------------------------------------------------------- asymptotics
@pytest.mark.parametrize("alpha", [0.1, 0.5, 0.9])
def test_va_asymptotic_below_one(alpha):
    r = 10.0 ** (8 / min(alpha, 1 - alpha))  # corrections r^-alpha and r^-(1-alpha) <= 1e-8
    assert va_analytic(r, alpha) / va_asymptotic(r, alpha) == pytest.approx(1.0, abs=1e-6)
    # and it grows as r^(1 - alpha)
    assert va_asymptotic(4 * r, alpha) / va_asymptotic(r, alpha) == pytest.approx(4 ** (1 - alpha))


@pytest.mark.parametrize("alpha", [1.2, 1.8, 2.8])
def test_va_asymptotic_above_one_is_the_constant(alpha):
    assert va_asymptotic(1e3, alpha) == pytest.approx(alpha / (2 * (alpha - 1)))
    r = 10.0 ** (8 / (alpha - 1))
    assert va_analytic(r, alpha) == pytest.approx(alpha / (2 * (alpha - 1)), rel=1e-7)


def test_va_asymptotic_at_one_is_log():
    r = 1e12
    assert va_asymptotic(r, 1.0) == pytest.approx(0.5 * math.log(r))
    assert va_analytic(r, 1.0) / va_asymptotic(r, 1.0) == pytest.approx(1.0, abs=1e-11)


# ----------------------------------------------------------------------------- alpha_eff
def _numerical_alpha_eff(alpha, r, h=1e-4):
    lp = math.log(va_analytic(r * math.exp(h), alpha))
    lm = math.log(va_analytic(r * math.exp(-h), alpha))
    return 1.0 - (lp - lm) / (2 * h)


@settings(deadline=None, max_examples=80)
@given(alpha=alphas, log_r=st.floats(min_value=0.01, max_value=12.0))
def test_alpha_eff_is_the_log_derivative(alpha, log_r):
    r = math.exp(log_r)
    assert alpha_eff(alpha, r) == pytest.approx(_numerical_alpha_eff(alpha, r), abs=1e-7)


@pytest.mark.parametrize("alpha", [0.0, 1e-12, 0.5 - 1e-10, 0.5, 0.5 + 1e-10, 1 - 1e-12, 1.0,
                                   1 + 1e-12, 1 - 1e-5, 1 + 1e-5])
@pytest.mark.parametrize("r", [1.0 + 1e-9, 1.01, 10.0, 1500.0, 1e8])
def test_alpha_eff_at_and_near_the_removable_points(alpha, r):
    ae = alpha_eff(alpha, r)
    assert np.isfinite(ae)
    if r > 1.001:
        assert ae == pytest.approx(_numerical_alpha_eff(alpha, r), abs=1e-6)
    # continuity in alpha
    assert ae == pytest.approx(alpha_eff(alpha + 1e-7, r), abs=1e-6)


def test_alpha_eff_matches_printed_formula_away_from_singularities():
    L = np.geomspace(2, 1e4, 15)
    for a in (0.2, 0.45, 0.7, 1.3, 1.9):
        np.testing.assert_allclose(1 - alpha_eff(a, L), one_minus_alpha_eff_paper(L, a), rtol=1e-10)


def test_alpha_eff_continuous_on_a_dense_grid():
    a = np.linspace(0.0, 2.0, 20001)  # hits 0.5 and 1.0 exactly, and everything near them
    for r in (1.0, 1.0 + 1e-12, 3.0, 250.0, 1e6):
        ae = alpha_eff(a, r)
        assert np.all(np.isfinite(ae))
        assert np.max(np.abs(np.diff(ae))) < 1e-3  # step 1e-4 in alpha, slope O(1)
    rr = np.geomspace(1.0, 1e9, 20001)
    for a0 in (0.0, 0.5, 1.0):
        ae = alpha_eff(a0, rr)
        assert np.all(np.isfinite(ae)) and np.max(np.abs(np.diff(ae))) < 1e-3


@settings(deadline=None, max_examples=80)
@given(alpha=st.floats(min_value=1e-3, max_value=3.0), log_r=st.floats(min_value=0.05, max_value=15))
def test_alpha_eff_orders_as_the_paper_says(alpha, log_r):
    """alpha_eff > alpha below 1/2, = alpha at 1/2, < alpha above (paper Fig. tab:alpha_eff)."""
    r = math.exp(log_r)
    ae = alpha_eff(alpha, r)
    if alpha < 0.5 - 1e-6:
        assert ae > alpha
    elif alpha > 0.5 + 1e-6:
        assert ae < alpha
    assert alpha_eff(0.5, r) == pytest.approx(0.5, abs=1e-13)


def test_alpha_eff_limits():
    # L -> 1: 1/2 for every alpha; L -> infinity: alpha (alpha < 1) or 1 (alpha >= 1)
    a = np.array([0.0, 0.2, 0.7, 1.0, 1.6, 2.8])
    np.testing.assert_allclose(alpha_eff(a, 1.0), 0.5, atol=1e-15)
    big = alpha_eff(a, 1e200)
    m = (a != 1) & (a != 0)
    np.testing.assert_allclose(big[m], np.minimum(a, 1.0)[m], atol=1e-9)
    # alpha = 0 and 1 approach their limits only logarithmically
    assert big[a == 0][0] == pytest.approx(1.0 / math.log(1e200), abs=1e-12)
    assert big[a == 1][0] == pytest.approx(1.0 - 1.0 / math.log(1e200), abs=1e-12)
    # monotone approach for alpha > 1/2
    rr = np.geomspace(2, 1e6, 50)
    for a0 in (0.7, 1.2, 1.8):
        assert np.all(np.diff(alpha_eff(a0, rr)) > 0)


def test_alpha_eff_window_is_a_fit_of_va():
    lo, hi = 10.0, 1500.0
    grid = np.geomspace(lo, hi, 64)
    for a in (0.6, 1.2):
        slope = np.polyfit(np.log(grid), np.log(va_analytic(grid, a)), 1)[0]
        assert alpha_eff_window(a, lo, hi) == pytest.approx(1 - slope, abs=1e-12)
        # between the pointwise values at the ends
        ends = sorted([alpha_eff(a, lo), alpha_eff(a, hi)])
        assert ends[0] < alpha_eff_window(a, lo, hi) < ends[1]


def test_tab_alpha_exp_reading():
    """Our reading of tab:alpha_exp_2_4_6 (docs/paper_tables.md): a *measured* alpha_exp.

    For alpha < 1/2 the analytic alpha_eff lies in (alpha, 1/2) at every size, yet the table
    gives 0.53-0.56 at alpha = 0.4, so those entries cannot be the analytic alpha_eff; for
    alpha >= 0.8 they agree with alpha_eff at the paper's large sizes (r_max ~ 10^3).
    """
    from levyglass.experiments.presets import PAPER_TABLES

    table = PAPER_TABLES["tab:alpha_exp_2_4_6"]
    assert len(table) == 24
    rr = np.geomspace(1.0, 1e12, 400)
    for (rs, a), val in table.items():
        if a < 0.5:
            assert np.all(alpha_eff(a, rr) <= 0.5) and val > 0.5
        if a >= 0.8 and rs == 6:
            assert abs(alpha_eff(a, 1000.0) - val) < 0.03


# ----------------------------------------------------------------------------- epsilon, series
def _packing(lx, ly, r, seed=0):
    """Disks at random places (they may overlap: only area sums are used here)."""
    rng = np.random.default_rng(seed)
    n = len(r)
    x = np.clip(rng.uniform(0, lx, n), r, lx - r)
    y = rng.uniform(0, ly, n)
    return Packing.from_arrays(x, y, r, lx, ly, check_overlaps=False)


def test_epsilon_against_independent_computation():
    r = np.array([5.0, 3.0, 2.0, 1.0, 1.0])
    p = _packing(30.0, 120.0, r)
    f = np.sum(np.pi * r**2) / (30.0 * 120.0)
    V = np.mean(np.pi * r**2)
    A = np.mean(2 * np.pi * r)
    # eq. eps: 1 - f = eps A / V f
    eps_ind = (1 - f) * V / (A * f)
    assert epsilon(p) == pytest.approx(eps_ind, rel=1e-13)
    assert epsilon(f, va=V / A) == pytest.approx(eps_ind, rel=1e-13)
    with pytest.raises(ValueError):
        epsilon(0.5)
    with pytest.raises(ValueError):
        epsilon(1.5, va=1.0)


def test_turbid_series_dataset():
    alpha = 0.8
    packs = []
    for rm in (5.0, 10.0, 20.0):
        lx = 6 * rm
        r = radii(30, rm, alpha)
        for s in (0, 1):
            p = _packing(lx, 4 * lx, r[s:], seed=s)
            p.params["alpha"] = alpha
            p.params["r_max"] = rm
            packs.append(p)
    ds = turbid_series(packs)
    assert list(ds["L"].values) == [30.0, 60.0, 120.0]
    for k in ("phi", "phi_err", "f", "va", "va_analytic", "epsilon", "alpha_eff", "n", "n_samples"):
        assert k in ds
    i = 1
    g = [p for p in packs if p.lx == 60.0]
    phis = [p.turbid_fraction for p in g]
    assert ds["phi"].values[i] == pytest.approx(np.mean(phis))
    assert ds["phi_err"].values[i] == pytest.approx(np.std(phis, ddof=1) / math.sqrt(2))
    np.testing.assert_allclose(ds["phi"] + ds["f"], 1.0)
    assert ds["va_analytic"].values[i] == pytest.approx(va_analytic(10.0, alpha))
    assert ds["alpha_eff"].values[i] == pytest.approx(alpha_eff(alpha, 10.0))
    assert ds.attrs["alpha"] == alpha and ds.attrs["rs"] == pytest.approx(6.0)
    assert np.all(np.isnan(ds["va_radii"]))  # no stats["n_radii"]: unknown
    for p in packs:
        p.stats["n_radii"] = 30
    ds = turbid_series(packs)
    assert ds["va_radii"].values[i] == pytest.approx(va_sampled(radii(30, 10.0, alpha)))
    with pytest.raises(ValueError):
        turbid_series([])


# ----------------------------------------------------------------------------- alpha_exp
def test_fit_alpha_exp_recovers_exponent():
    rng = np.random.default_rng(3)
    L = np.geomspace(60, 9000, 10)
    a_true = 0.74
    phi = 0.8 * L ** (a_true - 1)
    err = 0.01 * phi
    fr = fit_alpha_exp(L, phi * (1 + rng.normal(0, 0.01, L.size)), err)
    assert abs(fr.alpha_exp - a_true) < 3 * fr.alpha_exp_err
    assert fr.alpha_exp_err < 0.01
    d = fr.to_dict()
    assert d["alpha_exp"] == pytest.approx(fr.alpha_exp)
    # unweighted: error from the scatter
    fu = fit_alpha_exp(L, phi * (1 + rng.normal(0, 0.01, L.size)))
    assert fu.method == "ols-loglog" and abs(fu.alpha_exp - a_true) < 4 * fu.alpha_exp_err


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("call", [
    lambda: va_analytic(0.5, 1.0),
    lambda: va_analytic(10.0, -0.1),
    lambda: va_analytic(np.nan, 1.0),
    lambda: va_analytic(10.0, 1.0, d=4),
    lambda: alpha_eff(-1.0, 10.0),
    lambda: alpha_eff(1.0, 0.0),
    lambda: va_asymptotic(10.0, np.inf),
    lambda: va_sampled([]),
    lambda: va_sampled([1.0, -1.0]),
    lambda: alpha_eff_window(1.0, 10.0, 5.0),
])
def test_bad_input_raises_value_error(call):
    with pytest.raises(ValueError):
        call()


# ----------------------------------------------------------------------------- real packings
@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.8, 1.2])
def test_alpha_exp_tracks_alpha_eff_on_real_packings(alpha):
    """Paper §III: where epsilon(L) is constant, alpha_exp from phi(L) ~ alpha_eff over the range."""
    from levyglass.commands.geometry import geometry_series

    ds, packs = geometry_series(alpha, [5, 10, 20, 40], seed=1, strategy="trials")
    for p in packs:
        p.validate()
    eps = ds["epsilon"].values
    assert np.ptp(eps) / eps.mean() < 0.15  # a working packing: epsilon roughly constant
    ae = ds.attrs["alpha_eff_window"]
    assert abs(ds.attrs["alpha_exp"] - ae) < 3 * ds.attrs["alpha_exp_err"] + 0.03
    # the placed disks' V/A exceeds that of all radii (small ones are the skipped ones),
    # and all radii follow eq. analyt_finite to within the discretisation
    ok = np.isfinite(ds["va_radii"].values)
    if ok.any():
        np.testing.assert_allclose(ds["va_radii"].values[ok], ds["va_analytic"].values[ok], rtol=0.02)
        assert np.all(ds["va"].values[ok] >= ds["va_radii"].values[ok])
