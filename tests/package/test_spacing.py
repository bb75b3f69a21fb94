"""levyglass._spacing: log-spaced grids from the C library, point by point."""

import math

import numpy as np

from levyglass._spacing import geomspace, logspace


def test_logspace_is_ten_to_evenly_spaced_exponents():
    e = logspace(-2.0, 10.0, 121)
    assert e.size == 121 and e[0] == 10.0 ** -2.0 and e[-1] == 10.0 ** 10.0
    for i in (1, 37, 119):  # each point is Python's float ** of its exponent, bit for bit
        assert e[i] == 10.0 ** (-2.0 + i * (12.0 / 120))
    assert logspace(3.0, 5.0, 1).tolist() == [1000.0]


def test_geomspace_hits_both_ends_with_one_ratio():
    t = geomspace(10.0, 3000.0, 12)
    assert t[0] == 10.0 and t[-1] == 3000.0
    ratio = t[1:] / t[:-1]
    np.testing.assert_allclose(ratio, (300.0) ** (1 / 11), rtol=1e-13)
    assert math.isclose(float(np.prod(ratio)), 300.0, rel_tol=1e-12)
    assert geomspace(7.0, 9.0, 1).tolist() == [7.0]


def test_short_grids_as_numpy():
    for n in (0, 1, 2):
        assert geomspace(7.0, 9.0, n).tolist() == np.geomspace(7.0, 9.0, n).tolist()
        assert logspace(1.0, 2.0, n).tolist() == np.logspace(1.0, 2.0, n).tolist()
