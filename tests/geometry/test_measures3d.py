"""The geometric measurements of paper §III for spheres (d = 3), against independent
computations: V/A and alpha_eff from the integrals of eq. v_a_continui written for d = 3
(numerical quadrature in r, C_V = 4/3 pi and C_A = 4 pi, beta = alpha + 2), the sampled radii
of eq. (1), and epsilon and phi on 3D packings against a Monte Carlo of points and a
section-by-section measurement (Delesse: the mean area fraction of planes is f)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from helpers.spheres import covered_fraction_mc, sphere_packing
from levyglass.geometry.box import make_box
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
from levyglass.plots3d import section_circles


def va3_quad(r_max, alpha):
    """V/A of spheres: C_V int r^3 p dr / (C_A int r^2 p dr), p(r) = r^-(1 + beta), beta =
    alpha + 2, by quadrature in r itself (not in ln r, unlike the 2D test)."""
    beta = alpha + 2.0
    V = integrate.quad(lambda r: 4 / 3 * math.pi * r**3 * r ** -(1 + beta), 1.0, r_max,
                       epsabs=0, epsrel=1e-12, limit=200)[0]
    A = integrate.quad(lambda r: 4 * math.pi * r**2 * r ** -(1 + beta), 1.0, r_max,
                       epsabs=0, epsrel=1e-12, limit=200)[0]
    return V / A


CASES = [(a, rm) for a in (0.2, 0.5, 0.8, 1.0, 1.3, 1.9) for rm in (1.5, 10.0, 300.0, 1e4)]


@pytest.mark.parametrize("alpha,r_max", CASES)
def test_va_analytic_d3_is_the_sphere_integral(alpha, r_max):
    assert va_analytic(r_max, alpha, d=3) == pytest.approx(va3_quad(r_max, alpha), rel=1e-9)


@pytest.mark.parametrize("alpha", [0.3, 0.7, 1.5])
def test_va_d3_is_two_thirds_of_d2(alpha):
    # C_V/C_A = 1/3 against 1/2, the same integrals otherwise (beta = alpha + d - 1)
    r = np.geomspace(1.0, 1e5, 11)
    np.testing.assert_allclose(va_analytic(r, alpha, d=3), 2 / 3 * va_analytic(r, alpha, d=2),
                               rtol=1e-14)
    np.testing.assert_allclose(va_asymptotic(r[1:], alpha, d=3),
                               2 / 3 * va_asymptotic(r[1:], alpha, d=2), rtol=1e-14)


@pytest.mark.parametrize("alpha", [0.3, 0.7, 1.5])
def test_va_asymptotic_d3(alpha):
    # eq. divergences with C_V(3)/C_A(3) = 1/3
    r = 1e9
    if alpha < 1:
        want = alpha / (1 - alpha) * r ** (1 - alpha) / 3
    else:
        want = alpha / (3 * (alpha - 1))
    assert va_asymptotic(r, alpha, d=3) == pytest.approx(want, rel=1e-14)
    assert va_analytic(r, alpha, d=3) == pytest.approx(want, rel=0.02)


@pytest.mark.parametrize("alpha,r_max", [(a, rm) for a in (0.2, 0.5, 0.8, 1.3, 1.9)
                                         for rm in (3.0, 50.0, 2000.0)])
def test_alpha_eff_d3_is_the_log_derivative_of_the_sphere_integral(alpha, r_max):
    h = 1e-4
    slope = (math.log(va3_quad(r_max * math.exp(h), alpha))
             - math.log(va3_quad(r_max * math.exp(-h), alpha))) / (2 * h)
    assert alpha_eff(alpha, r_max, d=3) == pytest.approx(1 - slope, abs=1e-6)
    assert alpha_eff(alpha, r_max, d=3) == alpha_eff(alpha, r_max)  # d drops out exactly


def test_alpha_eff_window_d3_is_a_fit_of_the_sphere_integral():
    alpha, lo, hi = 0.8, 5.0, 200.0
    grid = np.geomspace(lo, hi, 64)
    slope = np.polyfit(np.log(grid), np.log([va3_quad(g, alpha) for g in grid]), 1)[0]
    assert alpha_eff_window(alpha, lo, hi, d=3) == pytest.approx(1 - slope, abs=1e-9)


@pytest.mark.parametrize("alpha,r_max", [(0.6, 10.0), (1.0, 8.0), (1.8, 5.0)])
def test_va_sampled_of_eq1_sphere_radii_converges_to_analytic(alpha, r_max):
    """Eq. (1) with beta = alpha + 2 lays radii on the quantiles of p(r): V/A converges as 1/n
    once n >> r_max^beta (the quantile spacing must resolve the top of p(r), which holds a
    fraction ~ r_max^-beta of the radii; here r_max^beta < 600 against n >= 40 000)."""
    target = va_analytic(r_max, alpha, d=3)
    e1 = va_sampled(radii(40_000, r_max, alpha, d=3), d=3) / target - 1
    e2 = va_sampled(radii(160_000, r_max, alpha, d=3), d=3) / target - 1
    assert abs(e2) < 3e-3
    assert 3.0 < e1 / e2 < 5.0


def _p3(r, lengths=(30.0, 40.0, 50.0), seed=0, **kw):
    return sphere_packing(r, lengths, seed=seed, **kw)


def test_va_sampled_takes_the_packings_dimension():
    r = np.array([4.0, 3.0, 2.0, 1.5, 1.0])
    p = _p3(r)
    assert p.n == r.size
    want = np.mean(4 / 3 * np.pi * p.r**3) / np.mean(4 * np.pi * p.r**2)
    assert va_sampled(p) == pytest.approx(want, rel=1e-14)
    assert va_sampled(p, d=3) == va_sampled(p)
    with pytest.raises(ValueError, match="d must be the packing's dimension 3"):
        va_sampled(p, d=2)


@pytest.fixture(scope="module")
def sphere_slab():
    r = radii(700, 5.0, 0.9, d=3)
    return _p3(r, lengths=(20.0, 30.0, 30.0), seed=4, params={"alpha": 0.9, "r_max": 5.0},
               stats={"n_radii": 700}, n_try=150)


def test_phi_and_epsilon_of_a_3d_packing_against_monte_carlo(sphere_slab):
    p = sphere_slab
    assert p.n > 200
    f_mc, err = covered_fraction_mc(p, 60_000, seed=5)
    assert abs(p.turbid_fraction - (1 - f_mc)) < 4 * err
    # eq. eps with the Monte Carlo f and V/A of spheres computed here
    va = np.sum(4 / 3 * np.pi * p.r**3) / np.sum(4 * np.pi * p.r**2)
    eps_mc = (1 - f_mc) / f_mc * va
    deps = va * err / f_mc**2  # |d eps / d f| err
    assert abs(epsilon(p) - eps_mc) < 4 * deps
    # and exactly, from the packing's own f
    f = np.sum(4 / 3 * np.pi * p.r**3) / (20.0 * 30.0 * 30.0)
    assert epsilon(p) == pytest.approx((1 - f) / f * va, rel=1e-12)


def test_phi_of_a_3d_packing_is_the_mean_section_area_fraction(sphere_slab):
    """Delesse: the area fraction of a plane at a uniform depth has mean f (volume)."""
    p = sphere_slab
    for axis in ("x", "z"):
        L = p.box.lengths["xyz".index(axis)]
        depths = (np.arange(400) + 0.5) * L / 400  # midpoint rule: converges fast
        fa = np.array([section_circles(p, d, axis).area_fraction for d in depths])
        assert fa.mean() == pytest.approx(p.filling_fraction, rel=2e-3)


def test_turbid_series_of_3d_packings():
    alpha = 0.8
    packs = []
    for rm in (3.0, 4.0, 6.0):
        lx = 4 * rm
        r = radii(300, rm, alpha, d=3)
        for s in (0, 1):
            packs.append(_p3(r, lengths=(lx, 2 * lx, 2 * lx), seed=10 + s, n_try=60,
                             params={"alpha": alpha, "r_max": rm}, stats={"n_radii": 300}))
    ds = turbid_series(packs)
    assert ds.attrs["dim"] == 3 and list(ds["L"].values) == [12.0, 16.0, 24.0]
    for i, rm in enumerate((3.0, 4.0, 6.0)):
        g = packs[2 * i: 2 * i + 2]
        vol = [4 / 3 * np.pi * np.sum(q.r**3) / np.prod(q.box.lengths) for q in g]
        assert ds["phi"].values[i] == pytest.approx(1 - np.mean(vol), rel=1e-12)
        assert ds["phi_err"].values[i] == pytest.approx(np.std(vol, ddof=1) / math.sqrt(2))
        va = [np.sum(q.r**3) / (3 * np.sum(q.r**2)) for q in g]
        assert ds["va"].values[i] == pytest.approx(np.mean(va), rel=1e-12)
        assert ds["va_analytic"].values[i] == pytest.approx(va3_quad(rm, alpha), rel=1e-9)
        r_all = radii(300, rm, alpha, d=3)
        assert ds["va_radii"].values[i] == pytest.approx(np.sum(r_all**3) / (3 * np.sum(r_all**2)))
        eps = [(1 - f) / f * v for f, v in zip(vol, va)]
        assert ds["epsilon"].values[i] == pytest.approx(np.mean(eps), rel=1e-12)
    fr = fit_alpha_exp(ds["L"].values, ds["phi"].values)
    assert np.isfinite(fr.alpha_exp)
    assert "sum r^3/(3 sum r^2)" in ds.attrs["description"]


def test_turbid_series_refuses_mixed_dimensions():
    p3 = _p3(np.array([2.0, 1.0]))
    p2 = Packing.from_arrays([5.0], [5.0], [1.0], 30.0, 40.0)
    with pytest.raises(ValueError, match="one dimension"):
        turbid_series([p2, p3])


def test_d_is_checked():
    for f in (lambda: alpha_eff(0.5, 10.0, d=4), lambda: va_analytic(10.0, 0.5, d=0),
              lambda: alpha_eff_window(0.5, 2.0, 10.0, d=5), lambda: va_sampled([1.0], d=4)):
        with pytest.raises(ValueError, match="d"):
            f()


def test_a_3d_packing_box_is_by_volume():
    # a single sphere: f = 4/3 pi r^3 / V exactly, phi = 1 - f
    p = Packing.from_centers([[5.0, 5.0, 5.0]], [2.0], make_box((10.0, 10.0, 10.0),
                                                             (False, True, True)))
    ds = turbid_series([p], alpha=1.0)
    assert ds["phi"].values[0] == pytest.approx(1 - 4 / 3 * np.pi * 8 / 1000, rel=1e-14)
    assert ds["va_analytic"].values[0] == pytest.approx(va3_quad(2.0, 1.0), rel=1e-9)
