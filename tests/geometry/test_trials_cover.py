"""The paper's trial rule run through the cover sampler (``strategy="trials"``, the default
``sampler="cover"``): the trials that land outside the free-region cells' cover S of the
valid region are counted (a geometric number, q = |S| / |D|), the others drawn from S.
Same law of trials used and of positions as the rule drawing every trial
(``literal=True``), which these tests compare it with over many seeds."""

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.stats import ks_2samp

from levyglass.geometry import placement as P
from levyglass.geometry.params import OVERLAP_TOL
from levyglass.geometry.radii import radii


def _box(r_max, alpha=1.0):
    # the paper's slab shape (pack's): L_x = 6 r_max, L_y = 4 L_x, maximal filling
    lx = 6.0 * r_max
    ly = 4.0 * lx
    return radii(P.n_for_coverage(r_max, alpha, lx * ly), r_max, alpha), lx, ly


def _runs(rad, lx, ly, boundary, seeds, attempts, **kw):
    rows = []
    for s in seeds:
        _, _, r, st = P.place_radii(rad, lx, ly, boundary, strategy="trials", attempts=attempts,
                                    seed=s, **kw)
        rows.append((st["placed"], st["trials"], np.pi * np.sum(r * r) / (lx * ly),
                     st["cover_draws"], st["d_trials"]))
    return np.array(rows, dtype=float)


def _agree(a, b, nsig=4.0):
    """|mean a - mean b| within nsig of the two samples' own standard errors."""
    se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    return abs(a.mean() - b.mean()), nsig * se


@pytest.mark.parametrize("boundary,attempts,head", [("slab", 40, P.HEAD_TRIALS),
                                                    ("periodic", 40, P.HEAD_TRIALS),
                                                    ("slab", 150, 0)])
def test_cover_sampler_keeps_the_law_of_the_literal_rule(boundary, attempts, head):
    # alpha = 1, r_max = 8 at maximal filling: about half the disks are skipped with so few
    # attempts, so the number placed, the trials used and the filling all depend on the law
    # of each disk's trials; head 0 builds the cells at once (S larger than D at first:
    # trials over D), the default after the first disk that fails its head trials.  It can
    # fail: with q taken 1.2 |S|/|D| the slab case's filling is 23 sigma off (placed 3.4,
    # trials 4.1); with the trial drawn from S left uncounted, trials 17 and filling 17 sigma
    rad, lx, ly = _box(8.0)
    n = 300
    lit = _runs(rad, lx, ly, boundary, range(1000, 1000 + n), attempts, literal=True)
    cov = _runs(rad, lx, ly, boundary, range(5000, 5000 + n), attempts, head_trials=head)
    assert 0.2 * rad.size < lit[:, 0].mean() < 0.8 * rad.size
    assert cov[:, 3].min() > 0  # the cover drew trials in every run
    if head == 0:
        assert cov[:, 4].min() > 0  # ... and trials over D while S was larger
    assert cov[:, 3].mean() < 0.2 * cov[:, 1].mean()  # most trials were counted, not drawn
    for col in range(3):  # placed, trials used, filling fraction
        d, tol = _agree(lit[:, col], cov[:, col])
        assert d < tol, (col, lit[:, col].mean(), cov[:, col].mean(), tol)


def _dense_slab():
    # a well-filled slab (the pixel sampler: the configuration of test_placement_kernels)
    rad = radii(400, 6.0, 1.0)
    x, y, r, _ = P.place_radii(rad, 24.0, 48.0, "slab", strategy="trials", attempts=100, seed=3,
                               sampler="pixels")
    return x, y, r, 24.0, 48.0


def _free_points(x, y, r, lx, ly, rr, npts=2_000_000, seed=0):
    """Fraction of D = [rr, lx - rr] x [0, ly) where a disk of radius rr fits, and the fitting
    points (plain Monte Carlo with a k-d tree, y periodic)."""
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(rr, lx - rr, npts), rng.uniform(0.0, ly, npts)])
    tree = cKDTree(q)
    ok = np.ones(npts, dtype=bool)
    for sy in (-ly, 0.0, ly):
        for h in tree.query_ball_point(np.column_stack([x, np.mod(y, ly) + sy]),
                                       rr + r - OVERLAP_TOL, workers=1):
            ok[h] = False
    return ok.mean(), q[ok]


@pytest.mark.parametrize("head", [0, 7])
def test_one_disk_through_the_cover_has_the_law_of_the_rule(head):
    # one disk with A attempts in a fixed dense slab: placed with probability 1 - (1-p)^A,
    # E trials = (1 - (1-p)^A) / p, and its position uniform over where it fits (two-sample
    # KS of x and of y against Monte-Carlo points of the valid region); head 7: its first
    # 7 trials over the open pixel tiles, the rest through the cover
    x, y, r, lx, ly = _dense_slab()
    rr = 1.0
    p, good = _free_points(x, y, r, lx, ly, rr)
    assert 1e-4 < p < 0.05
    A = int(round(0.7 / p))
    P_ok = 1.0 - (1.0 - p) ** A
    n = 1500
    placed, trials, draws, xs = 0, [], 0, []
    for s in range(n):
        xo, yo, ro, st_ = P.place_radii(np.array([rr]), lx, ly, "slab", strategy="trials",
                                        attempts=A, seed=100 + s, fixed=(x, y, r),
                                        head_trials=head)
        assert st_["cells_from"] == 0 or head > 0
        trials.append(st_["trials"])
        draws += st_["cover_draws"]
        if st_["placed"]:
            placed += 1
            xs.append((xo[-1], yo[-1]))
    assert draws > 0
    se_p = np.sqrt(p * (1.0 - p) / 2_000_000)  # binomial error of p (the Monte Carlo's)
    dP = A * (1.0 - p) ** (A - 1) * se_p
    sig = np.sqrt(P_ok * (1.0 - P_ok) / n + dP**2)
    assert abs(placed / n - P_ok) < 4.0 * sig
    t = np.array(trials, dtype=float)
    dE = abs((A * (1.0 - p) ** (A - 1) * p - P_ok) / p**2) * se_p
    assert abs(t.mean() - P_ok / p) < 4.0 * np.sqrt(t.var() / n + dE**2)
    xs = np.array(xs)
    d, _ = cKDTree(good).query(xs)
    assert d.max() < 0.1
    for c in (0, 1):
        assert ks_2samp(xs[:, c], good[:, c]).pvalue > 1e-3


@pytest.mark.parametrize("head", [0, 10])
@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_a_disk_without_room_uses_every_attempt(head, boundary):
    # touching unit disks on a square lattice: the holes hold disks of radius sqrt(2) - 1 at
    # most, so a disk of radius 0.5 fits nowhere; the rule spends all its attempts
    g = np.arange(10) * 2.0 + 1.0
    fx, fy = (a.ravel() for a in np.meshgrid(g, g))
    fr = np.ones(fx.size)
    for att in (1, 777):
        _, _, r, st = P.place_radii(np.array([0.5]), 20.0, 20.0, boundary, strategy="trials",
                                    attempts=att, seed=3, fixed=(fx, fy, fr), head_trials=head)
        assert st["skipped"] == 1 and st["placed"] == 0 and r.size == fx.size
        assert st["trials"] == att
        assert st["cover_draws"] <= att - min(head, att)


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_cover_packings_have_no_overlaps_and_repeat_for_a_seed(boundary):
    rad, lx, ly = _box(20.0)
    out = [P.place_radii(rad, lx, ly, boundary, strategy="trials", attempts=300, seed=11)
           for _ in range(2)]
    (x, y, r, st), (x2, y2, r2, _) = out
    assert st["cover_draws"] > 0 and st["skipped"] > 0
    for a, b in ((x, x2), (y, y2), (r, r2)):
        np.testing.assert_array_equal(a, b)
    assert np.all((y >= 0) & (y < ly))
    if boundary == "slab":
        assert np.all(x - r >= 0.0) and np.all(x + r <= lx)
        box = [lx * 3.0, ly]  # no wrap in x
    else:
        assert np.all((x >= 0) & (x < lx))
        box = [lx, ly]
    tree = cKDTree(np.column_stack([x, y]), boxsize=box)
    pairs = tree.query_pairs(2.0 * r.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dx = np.abs(x[i] - x[j])
    if boundary == "periodic":
        dx = np.minimum(dx, lx - dx)
    dy = np.abs(y[i] - y[j])
    dy = np.minimum(dy, ly - dy)
    assert np.all(np.hypot(dx, dy) >= r[i] + r[j] - OVERLAP_TOL * 1.0001)


def test_sampler_keyword_is_checked_and_the_pixel_path_stays():
    rad, lx, ly = _box(6.0)
    _, _, _, st = P.place_radii(rad, lx, ly, "slab", strategy="trials", attempts=50, seed=1,
                                sampler="pixels")
    assert st["cells_from"] == -1 and st["cover_draws"] == 0 and st["sampler"] == "pixels"
    _, _, _, st = P.place_radii(rad, lx, ly, "slab", strategy="trials", attempts=50, seed=1)
    assert st["cells_from"] >= 0 and st["sampler"] == "cover"
    with pytest.raises(ValueError, match="sampler"):
        P.place_radii(rad, lx, ly, "slab", strategy="trials", sampler="tiles")
