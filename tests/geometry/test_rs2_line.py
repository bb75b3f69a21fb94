"""A disk as wide as the slab (R_S = 2: lx = 2 r_max).  Its centre range [r, lx - r] is the
single line x = lx / 2; the literal rule's trials land on it (x = r + u * 0, y uniform), so
the disk is placed there at the first trial that is free of overlap.  Every sampler and
strategy must do the same: before, the samplers of areas skipped it (a zero-area range),
so a packing at R_S = 2 lacked its largest disk (pi / 16 of the box)."""

import numpy as np
import pytest
from scipy.stats import kstest

import levyglass as lg
from levyglass.geometry import placement as P

# (strategy, keyword arguments of place_radii) for every sampler
SAMPLERS = [
    ("trials", {"literal": True}),
    ("trials", {}),                       # the cover sampler (default)
    ("trials", {"head_trials": 0}),       # the cover built at once
    ("trials", {"sampler": "pixels"}),
    ("free", {}),
    ("free", {"head_trials": 0}),
]
IDS = ["literal", "cover", "cover-head0", "pixels", "free", "free-head0"]


@pytest.mark.parametrize("strategy,kw", SAMPLERS, ids=IDS)
@pytest.mark.parametrize("fill", [None, 0.5])
def test_rs2_packing_holds_its_largest_disk_on_the_midline(strategy, kw, fill):
    r_max = 6.0
    p = lg.pack(1.0, r_max, rs=2.0, fill=fill, seed=11, strategy=strategy,
                **({"attempts": 200} if strategy == "trials" else {}))
    lx = p.lx
    assert lx == 2.0 * r_max
    big = np.flatnonzero(p.r == r_max)
    assert big.size == 1, "the r_max disk is missing"
    assert p.x[big[0]] == lx / 2  # the single point of its centre range
    assert 0.0 <= p.y[big[0]] < p.ly
    # at least the disk's own share of the box: pi r^2 / (2 r * 8 r) = pi / 16
    assert p.filling_fraction >= np.pi / 16


@pytest.mark.parametrize("strategy,kw", SAMPLERS, ids=IDS)
def test_line_disk_follows_the_literal_law(strategy, kw):
    # a fixed disk of radius 2 at the slab's centre blocks the midline where
    # |y - ly/2| < r_max + 2: the line disk's y is uniform over the rest, and with
    # `attempts` trials it is skipped with probability b**attempts (b the blocked share)
    r_max, lx = 4.0, 8.0
    ly = 4 * lx
    fixed = (np.array([lx / 2]), np.array([ly / 2]), np.array([2.0]))
    b = 2 * (r_max + 2.0) / ly
    attempts = 2
    n = 400
    ys, placed = [], 0
    for seed in range(n):
        x, y, r, st = P.place_radii(np.array([r_max]), lx, ly, "slab", strategy=strategy,
                                    attempts=attempts, seed=seed, fixed=fixed, **kw)
        got = np.flatnonzero(r == r_max)
        if got.size:
            placed += 1
            assert x[got[0]] == lx / 2
            ys.append(y[got[0]])
    ys = np.array(ys)
    assert np.all(np.abs(ys - ly / 2) >= r_max + 2.0 - 1e-9)  # never on the fixed disk
    # y uniform on the free part: fold it onto [0, 1) through the free arc length
    u = ((ys - ly / 2 - (r_max + 2.0)) % ly) / (ly * (1 - b))
    assert kstest(u, "uniform").pvalue > 1e-3
    if strategy == "trials":
        p_place = 1.0 - b ** attempts
        se = np.sqrt(p_place * (1 - p_place) / n)
        assert abs(placed / n - p_place) < 4 * se
    else:  # the saturated limit: placed whenever the line has room
        assert placed == n


def test_rs2_line_disk_same_position_for_every_sampler():
    # the line disk is drawn by the literal trials in every sampler, from the same stream
    r_max = 5.0
    pos = set()
    for strategy, kw in SAMPLERS:
        x, y, r, _ = P.place_radii(np.array([r_max, 1.0]), 2 * r_max, 8 * r_max, "slab",
                                   strategy=strategy, attempts=50, seed=3, **kw)
        pos.add((x[0], y[0], r[0]))
    assert len(pos) == 1
