"""Packings: no overlap (checked with scipy's cKDTree, not our index), containment, wrap,
filling, fixed filling, determinism, files, close/roll gaps, the "free" strategy's
distribution and exactness, bad input."""

import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import stats
from scipy.spatial import cKDTree

from levyglass.cli import main
from levyglass.geometry.packing import FORMAT_NAME, FORMAT_VERSION, Packing, load_packing, pack
from levyglass.geometry.params import OVERLAP_TOL, PackParams
from levyglass.geometry.placement import place_radii
from levyglass.geometry.radii import radii


def kdtree_overlaps(p):
    """Overlapping pairs by minimum images, independent of levyglass's index."""
    if p.n < 2:
        return 0
    box = [p.lx if p.periodic_x else 3.0 * p.lx, p.ly]
    t = cKDTree(np.column_stack([p.x, p.y]), boxsize=box)
    pairs = t.query_pairs(2.0 * p.r.max(), output_type="ndarray")
    if pairs.size == 0:
        return 0
    dx = np.abs(p.x[pairs[:, 0]] - p.x[pairs[:, 1]])
    if p.periodic_x:
        dx = np.minimum(dx, p.lx - dx)
    dy = np.abs(p.y[pairs[:, 0]] - p.y[pairs[:, 1]])
    dy = np.minimum(dy, p.ly - dy)
    s = p.r[pairs[:, 0]] + p.r[pairs[:, 1]] - OVERLAP_TOL
    return int(np.sum(dx * dx + dy * dy < s * s))


def check_geometry(p):
    assert kdtree_overlaps(p) == 0
    assert np.all((p.y >= 0) & (p.y < p.ly))
    if p.boundary == "slab":
        assert np.all(p.x - p.r >= 0) and np.all(p.x + p.r <= p.lx)
    else:
        assert np.all((p.x >= 0) & (p.x < p.lx))
    assert p.filling_fraction == pytest.approx(math.fsum(math.pi * float(r) ** 2 for r in p.r) / (p.lx * p.ly),
                                               rel=1e-12)


@settings(deadline=None, max_examples=12)
@given(alpha=st.sampled_from([0.5, 1.0, 2.0]), r_max=st.sampled_from([3.0, 6.0]),
       boundary=st.sampled_from(["slab", "periodic"]), method=st.sampled_from(["random", "close", "roll"]),
       strategy=st.sampled_from(["free", "trials"]), seed=st.integers(0, 10**6))
def test_packings_are_valid(alpha, r_max, boundary, method, strategy, seed):
    p = pack(alpha, r_max, rs=4, aspect=2, boundary=boundary, method=method, strategy=strategy,
             seed=seed, **({"attempts": 300} if strategy == "trials" else {}))
    check_geometry(p)
    assert p.stats["placed"] + p.stats["skipped"] == p.stats["tried"] == p.stats["n_radii"]
    assert p.n == p.stats["placed"]


def test_wraps_across_y():
    # large disks in a narrow period: some must straddle y = 0 / ly and still not overlap
    p = pack(1.0, 5.0, rs=4, aspect=1.2, seed=4)
    check_geometry(p)
    assert np.any((p.y - p.r < 0) | (p.y + p.r > p.ly))


def _eq1_area(n, r_max, alpha):
    """Total disk area of the n radii of eq. (1), term by term in plain Python."""
    beta = alpha + 1.0
    if n == 1:
        return math.pi * r_max**2
    return math.fsum(math.pi * (r_max * (1.0 + (k / (n - 1)) * (r_max**beta - 1.0)) ** (-1.0 / beta)) ** 2
                     for k in range(n))


@pytest.mark.parametrize("strategy", ["free", "trials"])
@pytest.mark.parametrize("fill,alpha,r_max", [(0.3, 1.0, 8.0), (0.7, 0.8, 10.0), (0.7, 1.2, 6.0)])
def test_fixed_filling_is_the_papers_n(fill, alpha, r_max, strategy):
    # paper §V: "we increment the number of disks until we reach the desired value of f",
    # r_min = 1, then place them all by the usual rule
    p = pack(alpha, r_max, fill=fill, strategy=strategy, seed=5)
    check_geometry(p)
    n = p.stats["n_radii"]
    assert _eq1_area(n, r_max, alpha) >= fill * p.area > _eq1_area(n - 1, r_max, alpha)
    assert p.r.min() == 1.0 or p.stats["skipped"] > 0        # r_min = 1, not a truncated list
    assert p.stats["placed"] + p.stats["skipped"] == n
    lost = math.pi * (np.sum(radii(n, r_max, alpha) ** 2) - np.sum(p.r**2)) / p.area
    assert p.stats["skipped_area"] / p.area == pytest.approx(lost, abs=1e-12)
    # the filling is the radii's area (f plus the last disk's overshoot) less the skipped ones'
    assert p.filling_fraction == pytest.approx(_eq1_area(n, r_max, alpha) / p.area - lost, abs=1e-12)
    assert abs(p.filling_fraction - fill) < 3e-3


def test_fixed_filling_reports_the_disks_that_found_no_room():
    # a fill the paper's rule cannot reach with 20 trials a disk: placed anyway, skips counted
    p = pack(1.0, 5.0, fill=0.85, attempts=20, seed=1)
    assert p.stats["skipped"] > 0
    n = p.stats["n_radii"]
    assert p.stats["placed"] + p.stats["skipped"] == n
    assert p.filling_fraction == pytest.approx(
        (_eq1_area(n, 5.0, 1.0) - p.stats["skipped_area"]) / p.area, abs=1e-12)
    assert p.filling_fraction < 0.85 - 0.1


def test_fill_and_n_conflict():
    with pytest.raises(ValueError, match="fill"):
        pack(1.0, 5.0, fill=0.5, n=100, seed=1)


@pytest.mark.parametrize("strategy", ["free", "trials"])
def test_same_seed_same_packing(strategy):
    kw = {"attempts": 500} if strategy == "trials" else {}
    a = pack(1.0, 6.0, method="roll", strategy=strategy, seed=11, **kw)
    b = pack(1.0, 6.0, method="roll", strategy=strategy, seed=11, **kw)
    c = pack(1.0, 6.0, method="roll", strategy=strategy, seed=12, **kw)
    for k in "xyr":
        assert np.array_equal(getattr(a, k), getattr(b, k))
    assert not np.array_equal(a.x[: min(a.n, c.n)], c.x[: min(a.n, c.n)])


def test_free_grows_its_buffers_between_disks():
    # the room-box buffers start small: growing them re-samples the disk (counted in
    # "redos"); the packing stays valid and the same seed still gives the same packing
    a = pack(1.0, 20.0, strategy="free", seed=1)
    b = pack(1.0, 20.0, strategy="free", seed=1)
    assert a.stats["redos"] >= 1
    assert kdtree_overlaps(a) == 0
    assert np.array_equal(a.x, b.x)



def test_free_from_the_first_disk_grows_its_gathering_buffers():
    # with no head trials the free-region cells serve the largest disks too: the gathering
    # buffers (256 disks at first) must grow for r = 20 (the bound is 578), which the disk
    # loop asks of its caller before drawing; valid and reproducible all the same
    from levyglass.geometry.radii import radii

    rad = radii(600, 20.0, 1.0)
    runs = [place_radii(rad, 120.0, 480.0, "slab", seed=5, head_trials=0) for _ in range(2)]
    (x, y, r, st), (x2, _, _, _) = runs
    p = Packing.from_arrays(x, y, r, 120.0, 480.0, boundary="slab")
    assert st["placed"] == 600 and st["cells_from"] == 0 and st["buffer_grows"] >= 1
    assert kdtree_overlaps(p) == 0
    assert np.array_equal(x, x2)

def test_progress_bar_changes_nothing(capsys):
    # with progress the kernel runs in a thread of its own; the packing is the same
    a = pack(1.0, 12.0, strategy="free", seed=5)
    b = pack(1.0, 12.0, strategy="free", seed=5, progress=True)
    for k in "xyr":
        assert np.array_equal(getattr(a, k), getattr(b, k))
    assert a.stats["placed"] == b.stats["placed"]


def test_same_packing_with_one_thread(tmp_path):
    code = ("import sys, numpy as np; from levyglass import pack; "
            "p = pack(1.0, 6.0, method='close', seed=21); np.save(sys.argv[1], np.stack([p.x, p.y, p.r]))")
    out = tmp_path / "one.npy"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    subprocess.run([sys.executable, "-c", code, str(out)], check=True, env=env, timeout=600)
    p = pack(1.0, 6.0, method="close", seed=21)
    assert np.array_equal(np.load(out), np.stack([p.x, p.y, p.r]))


def test_save_load_round_trip(tmp_path):
    p = pack(1.0, 5.0, boundary="periodic", seed=3)
    f = p.save(tmp_path / "p.h5")
    q = load_packing(f)
    for k in "xyr":
        assert np.array_equal(getattr(p, k), getattr(q, k))
    assert (q.lx, q.ly, q.boundary, q.seed) == (p.lx, p.ly, p.boundary, p.seed)
    assert q.params == p.params and q.stats["placed"] == p.stats["placed"]


def _save_v1(p, path):
    """A packing file as version 1 of the format wrote it (2D: attributes lx, ly, boundary;
    datasets x, y, r along the dimension ``disk``): the old writer, kept here to test that
    such files still load."""
    with h5py.File(path, "w") as f:
        f.attrs.update(format=FORMAT_NAME, format_version=1, levyglass_version="0.1.0",
                       lx=p.lx, ly=p.ly, boundary=p.boundary, n=p.n,
                       seed=str(-1 if p.seed is None else int(p.seed)),
                       params=json.dumps(p.params, sort_keys=True),
                       stats=json.dumps(p.stats, sort_keys=True),
                       checksum=p.checksum(), Conventions="CF-1.10")
        disk = f.create_dataset("disk", shape=(p.n,), dtype="f4")
        disk.make_scale(f"This is a netCDF dimension but not a netCDF variable.{p.n:10d}")
        for name, data in (("x", np.asarray(p.x)), ("y", np.asarray(p.y)), ("r", p.r)):
            d = f.create_dataset(name, data=data)
            d.dims[0].attach_scale(disk)
    return path


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_format_2_writes_the_box_per_axis_and_reads_back(tmp_path, boundary):
    p = pack(1.0, 5.0, boundary=boundary, seed=4)
    assert p.centers.shape == (p.n, 2) and p.box.lengths == (p.lx, p.ly)
    assert p.box.periodic == (boundary == "periodic", True)
    f = p.save(tmp_path / "v2.h5")
    with h5py.File(f, "r") as h:
        assert int(h.attrs["format_version"]) == FORMAT_VERSION == 2
        assert int(h.attrs["dimension"]) == 2 and "lx" not in h.attrs
        assert list(h.attrs["lengths"]) == [p.lx, p.ly]
        assert list(h.attrs["periodic"]) == [int(boundary == "periodic"), 1]
        assert np.array_equal(h["x"][...], p.centers[:, 0]) and np.array_equal(h["y"][...], p.centers[:, 1])
    q = load_packing(f)
    assert np.array_equal(q.centers, p.centers) and np.array_equal(q.r, p.r)
    assert q.box == p.box and q.boundary == boundary and q.checksum() == p.checksum()


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_format_1_files_still_load(tmp_path, boundary):
    p = pack(1.0, 5.0, boundary=boundary, seed=5)
    q = load_packing(_save_v1(p, tmp_path / "v1.h5"))
    assert np.array_equal(q.centers, p.centers) and np.array_equal(q.r, p.r)
    assert q.box == p.box and q.seed == p.seed and q.params == p.params
    # written again, it is a version 2 file with the same disks
    again = load_packing(q.save(tmp_path / "again.h5"))
    assert np.array_equal(again.centers, p.centers) and again.checksum() == p.checksum()


def test_unknown_format_versions_and_dimensions_are_refused(tmp_path):
    p = pack(1.0, 5.0, seed=6)
    for ver in (0, 3):
        f = p.save(tmp_path / f"v{ver}.h5")
        with h5py.File(f, "r+") as h:
            h.attrs["format_version"] = ver
        with pytest.raises(ValueError, match=f"{f.name}.*version {ver}"):
            load_packing(f)
    f = p.save(tmp_path / "d4.h5")
    with h5py.File(f, "r+") as h:
        h.attrs["dimension"] = 4
        h.attrs["lengths"] = [p.lx, p.ly, p.ly, p.ly]
        h.attrs["periodic"] = [0, 1, 1, 1]
    with pytest.raises(ValueError, match="d4.h5.*dimension 4"):
        load_packing(f)
    # a file that says 3D but holds no z column is damaged, not read as 2D
    f = p.save(tmp_path / "d3.h5")
    with h5py.File(f, "r+") as h:
        h.attrs["dimension"] = 3
        h.attrs["lengths"] = [p.lx, p.ly, p.ly]
        h.attrs["periodic"] = [0, 1, 1]
    with pytest.raises(ValueError, match="d3.h5: damaged or incomplete"):
        load_packing(f)


def test_centres_views_are_read_only():
    p = pack(1.0, 5.0, seed=7)
    assert np.shares_memory(p.x, p.centers) and np.array_equal(p.y, p.centers[:, 1])
    with pytest.raises(ValueError):
        p.x[0] = 1.0


def test_fresh_seed_is_recorded_and_round_trips(tmp_path):
    # seed=None draws 53 bits of OS entropy (exact in any JSON reader); the file keeps it
    p = pack(1.0, 5.0, seed=None)
    assert 0 <= p.seed < 2**53
    q = load_packing(p.save(tmp_path / "fresh.h5"))
    assert q.seed == p.seed
    again = pack(1.0, 5.0, seed=q.seed)
    assert np.array_equal(again.x, p.x)
    # old 128-bit seeds still load and repeat exactly
    big = pack(1.0, 5.0, seed=2**127 + 12345)
    b = load_packing(big.save(tmp_path / "big.h5"))
    assert b.seed == 2**127 + 12345 and np.array_equal(pack(1.0, 5.0, seed=b.seed).x, big.x)


def test_bad_files_are_refused_with_their_name(tmp_path):
    p = pack(1.0, 5.0, seed=3)
    good = p.save(tmp_path / "good.h5")
    data = good.read_bytes()
    trunc = tmp_path / "trunc.h5"
    trunc.write_bytes(data[: len(data) // 2])
    text = tmp_path / "text.h5"
    text.write_text("hello")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.zeros(3)
    bad_n = tmp_path / "bad_n.h5"
    bad_n.write_bytes(data)
    with h5py.File(bad_n, "a") as f:
        f.attrs["n"] = p.n + 1
    outside = tmp_path / "outside.h5"
    outside.write_bytes(data)
    with h5py.File(outside, "a") as f:
        f["x"][0] = -5.0
    for path in (trunc, text, foreign, bad_n, outside, tmp_path / "missing.h5"):
        with pytest.raises(ValueError, match=path.name):
            load_packing(path)


def test_overlaps_finds_planted_overlaps():
    p = pack(1.0, 6.0, seed=8)
    assert p.overlaps()[0] == 0
    x = p.x.copy()
    y = p.y.copy()
    # move disk 5 onto disk 3 and disk 9 half across disk 4's rim
    x[5], y[5] = x[3], y[3]
    x[9] = p.x[4]
    y[9] = (p.y[4] + 0.5 * (p.r[4] + p.r[9])) % p.ly
    q = Packing.from_arrays(x, y, p.r, p.lx, p.ly, p.boundary, check_overlaps=False)
    m, pairs = q.overlaps()
    assert m == kdtree_overlaps(q) >= 2
    found = {tuple(sorted(t)) for t in pairs.tolist()}
    assert (3, 5) in found and (4, 9) in found
    with pytest.raises(ValueError, match="overlapping"):
        q.validate()


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_close_leaves_gaps_between_1e4_and_quarter(boundary):
    # "trials" positions are rarely already within 1e-4 of a disk, so nearly every gap is
    # a moved one (the free strategy often lands in rooms narrower than that: no move)
    p = pack(1.0, 6.0, method="close", boundary=boundary, strategy="trials", attempts=3000, seed=9)
    check_geometry(p)
    gaps = []
    for i in range(1, p.n):
        dx = np.abs(p.x[:i] - p.x[i])
        if p.periodic_x:
            dx = np.minimum(dx, p.lx - dx)
        dy = np.abs(p.y[:i] - p.y[i])
        dy = np.minimum(dy, p.ly - dy)
        gaps.append(np.min(np.hypot(dx, dy) - p.r[:i] - p.r[i]))
    gaps = np.array(gaps)
    assert np.all(gaps >= -OVERLAP_TOL)
    assert np.mean(gaps <= 0.25 + 1e-9) > 0.95
    assert np.mean(gaps >= 1e-4 * (1 - 1e-6)) > 0.95


def test_roll_touches_two_bodies():
    p = pack(1.0, 6.0, method="roll", seed=10)
    check_geometry(p)
    twos = 0
    for i in range(2, p.n):
        dx = np.abs(p.x[:i] - p.x[i])
        dy = np.abs(p.y[:i] - p.y[i])
        dy = np.minimum(dy, p.ly - dy)
        g = np.hypot(dx, dy) - p.r[:i] - p.r[i]
        near = int(np.sum(g <= 0.25 + 1e-9))
        near += int(p.x[i] - p.r[i] <= 0.25 + 1e-9) + int(p.lx - p.x[i] - p.r[i] <= 0.25 + 1e-9)
        twos += near >= 2
    assert twos / (p.n - 2) > 0.9


def _second_disk_x(strategy, seeds):
    out = []
    for s in seeds:
        x, y, r, st_ = place_radii(np.array([2.0]), 20.0, 20.0, "slab", strategy=strategy,
                                   attempts=10**6, seed=s, fixed=(np.array([10.0]), np.array([10.0]),
                                                                  np.array([5.0])))
        assert st_["placed"] == 1
        out.append(x[1])
    return np.array(out)


def _exact_cdf(x):
    # valid centres: 2 <= x <= 18 and outside the circle of radius 7 around (10, 10)
    grid = np.linspace(2.0, 18.0, 20001)
    chord = 2.0 * np.sqrt(np.clip(49.0 - (grid - 10.0) ** 2, 0.0, None))
    dens = 20.0 - chord
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(grid))])
    return np.interp(x, grid, cdf / cdf[-1])


@pytest.mark.parametrize("strategy", ["free", "trials"])
def test_position_distribution_is_uniform_over_the_free_region(strategy):
    xs = _second_disk_x(strategy, range(600))
    assert stats.kstest(xs, _exact_cdf).pvalue > 1e-4


def test_free_and_trials_agree():
    a = _second_disk_x("free", range(1000, 1500))
    b = _second_disk_x("trials", range(2000, 2500))
    assert stats.ks_2samp(a, b).pvalue > 1e-4


def _lattice(R, gap_excess):
    """A triangular lattice of disks of radius R in a commensurate periodic box whose
    holes leave room of free radius 1 + gap_excess."""
    a = math.sqrt(3.0) * (R + 1.0 + gap_excess)
    mx, my = 3, 2
    lx, ly = a * mx, a * math.sqrt(3.0) * my
    xs, ys = [], []
    for j in range(2 * my):
        for i in range(mx):
            xs.append((i + 0.5 * (j % 2)) * a)
            ys.append(j * a * math.sqrt(3.0) / 2)
    return np.array(xs), np.array(ys), np.full(len(xs), R), lx, ly


def test_free_finds_tiny_room_and_skips_only_without_room():
    fx, fy, fr, lx, ly = _lattice(3.0, 1e-3)
    # room of free radius 1.001: a disk of radius 1 fits, one of 1.002 does not
    x, y, r, st_ = place_radii(np.array([1.002, 1.0]), lx, ly, "periodic", strategy="free", seed=1,
                               fixed=(fx, fy, fr))
    assert st_["skipped"] == 1 and st_["placed"] == 1 and r[-1] == 1.0
    p = Packing.from_arrays(x, y, r, lx, ly, "periodic")
    assert kdtree_overlaps(p) == 0
    # the paper's rule with a modest number of attempts misses that room
    _, _, _, st_t = place_radii(np.array([1.0]), lx, ly, "periodic", strategy="trials", attempts=1000,
                                seed=1, fixed=(fx, fy, fr))
    assert st_t["skipped"] == 1


def test_free_fills_every_tiny_room_in_turn():
    # 24 holes of free radius 1.001 between 12 disks; five disks of slowly decreasing radius
    # each take a hole (the later ones from room boxes cached for a slightly smaller
    # radius): all are placed, none overlaps, and the last one's hole is uniform over the 24
    fx, fy, fr, lx, ly = _lattice(3.0, 1e-3)
    rad = np.array([1.0008, 1.0006, 1.0004, 1.0002, 1.0])
    last = []
    for s in range(240):
        x, y, r, st_ = place_radii(rad, lx, ly, "periodic", strategy="free", seed=s,
                                   fixed=(fx, fy, fr))
        assert st_["placed"] == 5 and st_["box_builds"] > 0
        p = Packing.from_arrays(x, y, r, lx, ly, "periodic")
        assert kdtree_overlaps(p) == 0
        last.append((x[-1], y[-1]))
    # group the positions (minimum image) into holes: disks only go into the 24 holes
    centres, counts = [], []
    for px, py in last:
        for i, (hx, hy) in enumerate(centres):
            dx = (px - hx + lx / 2) % lx - lx / 2
            dy = (py - hy + ly / 2) % ly - ly / 2
            if dx * dx + dy * dy < 0.25:
                counts[i] += 1
                break
        else:
            centres.append((px, py))
            counts.append(1)
    assert len(centres) <= 24
    counts = np.array(counts + [0] * (24 - len(centres)))
    assert stats.chisquare(counts).pvalue > 1e-4


def test_free_draws_rooms_in_proportion_to_their_area():
    # shrinking one lattice disk widens the six holes around it: their rooms for a disk of
    # radius 1 are ~2.8 times the other eighteen's (areas from a fine grid of phi).  The
    # disk lands in a hole with probability proportional to its room's area (rooms drawn
    # through the boxed cells' Fenwick tree by their boxes' area, then rejection)
    fx, fy, fr, lx, ly = _lattice(3.0, 1e-3)
    fr = fr.copy()
    fr[4] -= 2e-3
    a = lx / 3
    X, Y, R = [], [], []
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            X += list(fx + sx * lx)
            Y += list(fy + sy * ly)
            R += list(fr)
    X, Y, R = np.array(X), np.array(Y), np.array(R)
    holes = []
    for j in range(4):
        for i in range(3):
            x0, y0 = (i + 0.5 * (j % 2)) * a, j * a * math.sqrt(3.0) / 2
            for s in (1, -1):
                holes.append(((x0 + a / 2) % lx, (y0 + s * a / (2 * math.sqrt(3.0))) % ly))
    holes = np.array(holes)
    h = 1.2e-2
    g = np.linspace(-h, h, 801)
    areas = []
    for hx, hy in holes:
        GX, GY = np.meshgrid(hx + g, hy + g)
        ph = (np.sqrt((GX[..., None] - X) ** 2 + (GY[..., None] - Y) ** 2) - R).min(-1)
        assert ph[0].max() < 1 and ph[-1].max() < 1 and ph[:, 0].max() < 1 and ph[:, -1].max() < 1
        areas.append((ph > 1.0).mean())
    areas = np.array(areas)
    assert 2.5 < areas.max() / areas.min() < 3.1
    counts = np.zeros(len(holes))
    for seed in range(300):
        x, y, r, st_ = place_radii(np.array([1.0]), lx, ly, "periodic", strategy="free",
                                   seed=seed, fixed=(fx, fy, fr))
        assert st_["placed"] == 1
        dx = (x[-1] - holes[:, 0] + lx / 2) % lx - lx / 2
        dy = (y[-1] - holes[:, 1] + ly / 2) % ly - ly / 2
        i = int(np.argmin(dx * dx + dy * dy))
        assert dx[i] ** 2 + dy[i] ** 2 < h * h
        counts[i] += 1
    expected = 300 * areas / areas.sum()
    assert stats.chisquare(counts, expected).pvalue > 1e-4
    big = areas > 2 * areas.min()
    p_big = areas[big].sum() / areas.sum()
    se = math.sqrt(p_big * (1 - p_big) / 300)
    assert abs(counts[big].sum() / 300 - p_big) < 4 * se


@pytest.mark.parametrize("kw,name", [
    (dict(alpha=0.0), "alpha"), (dict(alpha=-1.0), "alpha"), (dict(r_max=0.5), "r_max"),
    (dict(rs=0.0), "rs"), (dict(rs=-2.0), "rs"), (dict(aspect=0.0), "aspect"),
    (dict(fill=0.0), "fill"), (dict(fill=1.0), "fill"), (dict(fill=1.5), "fill"),
    (dict(n=0), "n"), (dict(coverage=0.0), "coverage"), (dict(method="shake"), "method"),
    (dict(boundary="box"), "boundary"), (dict(strategy="magic"), "strategy"),
    (dict(attempts=0), "attempts"), (dict(rs=1.5), "rs"), (dict(seed=-1), "seed"),
    (dict(boundary="periodic", rs=2.5), "rs"), (dict(aspect=0.4), "aspect")])
def test_bad_input(kw, name):
    args = dict(alpha=1.0, r_max=5.0)
    args.update(kw)
    with pytest.raises(ValueError, match=name):
        pack(args.pop("alpha"), args.pop("r_max"), **args)


def test_cli_pack_json_and_errors(tmp_path, capsys):
    out = tmp_path / "p.h5"
    rc = main(["pack", "--alpha", "1.0", "--r-max", "5", "--seed", "1", "--method", "close",
               "-o", str(out), "--json"])
    assert rc == 0
    import json

    s = json.loads(capsys.readouterr().out)
    p = load_packing(out)
    assert s["placed"] == p.n and s["filling_fraction"] == pytest.approx(p.filling_fraction)
    for k in ("skipped", "turbid_fraction", "n_radii", "seconds"):
        assert k in s
    rc = main(["pack", "--alpha", "-1", "--r-max", "5", "-o", str(tmp_path / "q.h5")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "alpha" in err
    rc = main(["plot", "packing", str(tmp_path / "nothere.h5"), "-o", str(tmp_path / "x.png")])
    assert rc == 2 and "nothere.h5" in capsys.readouterr().err


def test_cli_exit_status_in_a_subprocess(tmp_path):
    r = subprocess.run([sys.executable, "-m", "levyglass.cli", "pack", "--alpha", "1", "--r-max", "5",
                        "--fill", "2", "-o", str(tmp_path / "q.h5")], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 2 and "fill" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_cli_plot_packing(tmp_path):
    out = tmp_path / "p.h5"
    assert main(["pack", "--alpha", "1.0", "--r-max", "5", "--seed", "1", "-o", str(out)]) == 0
    png = tmp_path / "p.png"
    assert main(["plot", "packing", str(out), "-o", str(png)]) == 0
    assert png.stat().st_size > 1000


@settings(deadline=None, max_examples=8)
@given(rs_extra=st.floats(0.0, 1.0), strategy=st.sampled_from(["free", "trials"]),
       method=st.sampled_from(["random", "close"]), seed=st.integers(0, 10**6))
def test_narrow_periodic_boxes_are_valid(rs_extra, strategy, method, seed):
    # periods down to 2 r_max + 4: neighbours are seen through every periodic image
    r_max = 12.0
    rs = (2 * r_max + 4) / r_max + rs_extra
    p = pack(1.0, r_max, rs=rs, aspect=1.0, boundary="periodic", strategy=strategy, method=method,
             seed=seed, **({"attempts": 300} if strategy == "trials" else {}))
    check_geometry(p)
    assert p.filling_fraction > 0.75


def test_big_disks_never_swallow_smaller_fixed_ones():
    """The overlap test of a wide circle looks only at the cells its circle meets, which is
    complete only when no disk in the box is smaller: fixed disks smaller than the disks
    placed must switch it off.  Small fixed disks, then disks of radius 8 (over 4 cells of
    1.9), drawn by "free" from its cells at once (head_trials=0: in the trials the pixels,
    marked to r_j + r_min with r_min the smallest disk to place, reject such centres
    anyway).  With the switch left on, these 20 seeds give 6 overlaps in 277 disks."""
    lx, ly = 80.0, 80.0
    placed = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        fx, fy = rng.uniform(0.0, lx, 40), rng.uniform(0.0, ly, 40)
        keep = cKDTree(np.c_[fx, fy], boxsize=[lx, ly]).query(np.c_[fx, fy], k=2)[0][:, 1] > 1.2
        fx, fy = fx[keep], fy[keep]
        x, y, r, st_ = place_radii(np.full(20, 8.0), lx, ly, "periodic", strategy="free",
                                   head_trials=0, seed=seed, fixed=(fx, fy, np.full(fx.size, 0.5)),
                                   cell=1.9)
        placed += st_["placed"]
        assert kdtree_overlaps(Packing.from_arrays(x, y, r, lx, ly, "periodic")) == 0
    assert placed > 200


def _phi_slopes(strategy, sizes, seeds=(1, 2)):
    """d ln phi / d ln L between consecutive sizes, phi averaged over the seeds."""
    phi = [np.mean([pack(0.2, r, seed=s, strategy=strategy).turbid_fraction for s in seeds]) for r in sizes]
    return np.diff(np.log(phi)) / np.diff(np.log(sizes))


def test_papers_rule_packing_fails_at_alpha_02():
    # Sec. III: at alpha = 0.2 "the packing fails": with the paper's rule phi(L) stops
    # falling (the paper: phi -> 0.04 beyond L_D ~ 650), while the saturated limit ("free")
    # keeps phi falling as a power law over the same sizes
    trials = _phi_slopes("trials", [10, 20, 40, 80, 160, 320])
    assert trials[-1] - trials[0] > 0.15, trials      # flattens: -0.47 -> -0.21 measured
    free = _phi_slopes("free", [10, 20, 40, 80, 160])
    assert abs(free[-1] - free[0]) < 0.1, free         # no flattening: -0.66 ... -0.63
    assert trials[-1] > free[-1] + 0.2


def test_a_fixed_filling_that_cannot_be_reached_says_so():
    import warnings

    from levyglass.geometry.packing import FILL_SHORTFALL, FillNotReached

    with pytest.warns(FillNotReached, match=r"requested f = 0.999, reached 0\.\d+: \d+ disks found no room"):
        p = pack(1.0, 20.0, fill=0.999, seed=1)
    assert p.filling_fraction < 0.999 - FILL_SHORTFALL
    with warnings.catch_warnings():
        warnings.simplefilter("error", FillNotReached)
        q = pack(1.0, 20.0, fill=0.5, seed=1)  # reachable: no word
    assert q.filling_fraction >= 0.5 - FILL_SHORTFALL


def test_the_cli_warns_in_one_line(capsys, tmp_path):
    from helpers.cli_checks import run_cli

    rc, out, err = run_cli(capsys, "pack", "--alpha", 1, "--r-max", 20, "--fill", 0.999, "--seed", 1,
                           "-o", tmp_path / "p.h5")
    assert rc == 0
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(lines) == 1 and lines[0].startswith("levyglass: warning: fill: requested f = 0.999")


def test_an_ignored_parameter_is_refused_not_dropped():
    """pack() refuses what a packing kind would ignore, as the CLI does."""
    with pytest.raises(ValueError, match=r"attempts .* strategy 'free' makes none"):
        pack(1.0, 10.0, strategy="free", attempts=500, seed=1)
    with pytest.raises(ValueError, match=r"give n or coverage, not both"):
        pack(1.0, 10.0, n=50, coverage=0.5, seed=1)
    # the defaults a record carries load back: a free packing's file names attempts=10000
    p = pack(1.0, 10.0, strategy="free", seed=1)
    assert PackParams.check(**p.params).to_dict() == p.params
