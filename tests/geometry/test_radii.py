"""Radii of eq. (1) and the n of maximal filling, against independent computations."""

import math

import numpy as np
import pytest

from levyglass.geometry.radii import n_for_coverage, radii, sum_r2


def eq1(n, r_max, alpha):
    """Eq. (1) written out term by term in plain Python (beta = alpha + d - 1, d = 2)."""
    beta = alpha + 1.0
    kmax = n - 1
    return [r_max * (1.0 + (k / kmax) * (r_max**beta - 1.0)) ** (-1.0 / beta) for k in range(n)]


@pytest.mark.parametrize("n,r_max,alpha", [(2, 5.0, 1.0), (17, 10.0, 0.4), (1000, 200.0, 2.8),
                                           (333, 1500.0, 0.1)])
def test_radii_match_eq1(n, r_max, alpha):
    r = radii(n, r_max, alpha)
    ref = np.array(eq1(n, r_max, alpha))
    assert r.shape == (n,)
    np.testing.assert_allclose(r, ref, rtol=1e-12)
    assert r[0] == r_max and r[-1] == 1.0
    assert np.all(np.diff(r) <= 0)


def test_radii_are_the_c_librarys_pow_bit_for_bit():
    """A seed fixes a packing on any machine: the radii come from the C library's pow
    element by element (Python's float ``**``), not from numpy's array power, whose SIMD
    paths (AVX-512 or not) differ in the last bits between CPUs."""
    n, r_max, alpha = 50_001, 1500.0, 1.0
    r = radii(n, r_max, alpha)
    beta = alpha + 1.0
    span = math.expm1(beta * math.log(r_max))
    for k in range(1, n - 1, 997):
        assert r[k] == r_max * (1.0 + (k / (n - 1)) * span) ** (-1.0 / beta), k


def test_radii_single():
    assert radii(1, 7.0, 1.0).tolist() == [7.0]


@pytest.mark.parametrize("kw,name", [(dict(n=0, r_max=5, alpha=1), "n"),
                                     (dict(n=5, r_max=0.5, alpha=1), "r_max"),
                                     (dict(n=5, r_max=5, alpha=0), "alpha"),
                                     (dict(n=2.5, r_max=5, alpha=1), "n")])
def test_radii_bad_input(kw, name):
    with pytest.raises(ValueError, match=name):
        radii(**kw)


@pytest.mark.parametrize("n,r_max,alpha", [(5, 3.0, 1.0), (12345, 50.0, 0.7), (3_000_001, 20.0, 2.8)])
def test_sum_r2_chunked_equals_numpy(n, r_max, alpha):
    r = radii(n, r_max, alpha)
    assert sum_r2(n, r_max, alpha) == pytest.approx(float(np.sum(r * r)), rel=1e-12)


@pytest.mark.parametrize("r_max,alpha", [(10.0, 1.0), (50.0, 0.4), (30.0, 2.8), (200.0, 1.0)])
def test_n_for_coverage_is_smallest(r_max, alpha):
    lx = 6 * r_max
    area = lx * 4 * lx
    n = n_for_coverage(r_max, alpha, area)
    s = lambda m: math.pi * float(np.sum(radii(m, r_max, alpha) ** 2))  # noqa: E731
    assert s(n) >= area
    assert s(n - 1) < area


def test_n_for_coverage_paper_sizes():
    # the figure: about 1.7e5 radii at alpha = 1, r_max = 200, coverage 1
    n = n_for_coverage(200.0, 1.0, 1200.0 * 4800.0)
    assert 1.6e5 < n < 1.8e5
