"""3D packings under the paper's rule (``pack(..., dim=3)``): overlaps, containment, the radii
of eq. (1) with d = 3, N from the volume, seeds, fixed filling, bad input, and the law of
the default sampler (trials in marked voxels counted, not drawn) against the literal rule
that draws every trial."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.stats import ks_2samp

from levyglass.geometry.packing import FillNotReached, pack
from levyglass.geometry.params import OVERLAP_TOL, PackParams
from levyglass.geometry.placement.spheres import place_spheres
from levyglass.geometry.radii import n_for_volume, radii


def _eq1(n, r_max, alpha, d=3):
    """Eq. (1) written out here (an independent evaluation)."""
    beta = alpha + d - 1
    k = np.arange(n, dtype=float)
    return r_max * (1.0 + k / (n - 1) * (r_max ** beta - 1.0)) ** (-1.0 / beta)


def _pairs_brute(c, r, lengths, periodic):
    """Overlapping pairs by brute force, minimum image on the periodic axes."""
    L = np.array(lengths)
    out = []
    for i in range(len(r)):
        d = c[i + 1:] - c[i]
        for a in range(3):
            if periodic[a]:
                d[:, a] -= L[a] * np.floor(d[:, a] / L[a] + 0.5)
        dist = np.sqrt((d * d).sum(axis=1))
        bad = np.nonzero(dist < r[i] + r[i + 1:] - OVERLAP_TOL)[0]
        out += [(i, i + 1 + j) for j in bad]
    return out


def _pairs_kdtree(c, r, lengths, periodic):
    """Overlapping pairs with scipy's cKDTree (boxsize on the periodic axes; a box three
    times as wide on x in a slab, so that no image across x is ever near)."""
    box = np.array([L if p else 3.0 * L for L, p in zip(lengths, periodic)])
    pts = np.mod(c, box)
    tree = cKDTree(pts, boxsize=box)
    pairs = tree.query_pairs(2.0 * r.max(), output_type="ndarray")
    if pairs.size == 0:
        return []
    d = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    d -= box * np.round(d / box)
    dist = np.sqrt((d * d).sum(axis=1))
    bad = dist < r[pairs[:, 0]] + r[pairs[:, 1]] - OVERLAP_TOL
    return [tuple(p) for p in pairs[bad]]


def _check_packing(p):
    c, r = p.centers, p.r
    lx, ly, lz = p.box.lengths
    assert c.shape == (p.n, 3) and p.box.periodic[1:] == (True, True)
    assert np.all((c[:, 1] >= 0) & (c[:, 1] < ly) & (c[:, 2] >= 0) & (c[:, 2] < lz))
    if p.box.periodic[0]:
        assert np.all((c[:, 0] >= 0) & (c[:, 0] < lx))
    else:
        assert np.all(c[:, 0] - r >= 0) and np.all(c[:, 0] + r <= lx)
    assert np.all(np.diff(r) <= 0)
    return c, r, p.box.lengths, p.box.periodic


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_no_overlaps_brute_force_and_kdtree(boundary):
    p = pack(1.0, 4.0, dim=3, rs=4.0, aspect=1.0, boundary=boundary, seed=7, attempts=300)
    c, r, lengths, periodic = _check_packing(p)
    assert p.stats["placed"] == p.n > 50
    assert _pairs_brute(c, r, lengths, periodic) == []
    assert _pairs_kdtree(c, r, lengths, periodic) == []


def test_the_overlap_checks_can_fail():
    # the two references find a pair that overlaps across the periodic y edge only
    c = np.array([[5.0, 0.5, 5.0], [5.0, 9.6, 5.0]])
    r = np.array([1.0, 1.0])
    for f in (_pairs_brute, _pairs_kdtree):
        assert f(c, r, (10.0, 10.0, 10.0), (False, True, True)) == [(0, 1)]
        assert f(c, r, (10.0, 10.0, 10.0), (False, False, False)) == []


def test_radii_follow_eq1_with_d3_and_n_follows_the_volume():
    p = pack(0.8, 5.0, dim=3, rs=4.0, aspect=1.0, seed=3, attempts=200)
    n = p.stats["n_radii"]
    lx = 20.0
    V = lx ** 3
    ref = _eq1(n, 5.0, 0.8)
    # N: the smallest with sum 4/3 pi r^3 >= V (radii depend on N)
    assert 4 / 3 * np.pi * np.sum(ref ** 3) >= V > 4 / 3 * np.pi * np.sum(_eq1(n - 1, 5.0, 0.8) ** 3)
    # every placed radius is one of eq. (1)'s, largest first, and the first is r_max
    assert np.allclose(radii(n, 5.0, 0.8, 3), ref, rtol=1e-13, atol=0)
    idx = np.searchsorted(-ref, -p.r)
    assert np.allclose(ref[np.minimum(idx, n - 1)], p.r, rtol=1e-12)
    assert p.r[0] == 5.0


@pytest.mark.parametrize("alpha,r_max,vol", [(1.0, 10.0, 1e5), (0.5, 30.0, 3e6), (2.5, 4.0, 2e3)])
def test_n_for_volume_against_the_exact_sum(alpha, r_max, vol):
    n = n_for_volume(r_max, alpha, vol)
    s = lambda m: 4 / 3 * np.pi * np.sum(_eq1(m, r_max, alpha) ** 3)  # noqa: E731
    assert s(n) >= vol > s(n - 1)


def test_same_seed_same_packing_on_one_or_two_threads():
    import numba

    runs = []
    for t in (1, 2):
        numba.set_num_threads(t)
        runs.append(pack(1.0, 4.0, dim=3, rs=4.0, aspect=1.0, boundary="periodic", seed=11,
                         attempts=500))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    a, b = runs
    assert np.array_equal(a.centers, b.centers) and np.array_equal(a.r, b.r)
    # the counters too: on two threads the spheres of a group try side by side, on one
    # after each other, with the same streams
    keys = ("placed", "skipped", "trials", "drawn", "tests", "rebuilds", "lists", "regrouped")
    assert {k: a.stats[k] for k in keys} == {k: b.stats[k] for k in keys}
    assert a.stats["skipped"] > 0.3 * a.stats["placed"]
    c = pack(1.0, 4.0, dim=3, rs=4.0, aspect=1.0, boundary="periodic", seed=12, attempts=500)
    assert not np.array_equal(a.centers[:5], c.centers[:5])


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_threaded_rebuild_equals_the_serial_one(boundary):
    """The voxel bitmap rebuilt on 1 and 2 threads (each its own z layers, counts recounted)
    equals the one marked sphere after sphere: tiles, block counts, Fenwick tree, x layers
    and the open total, bit for bit, at several marking radii."""
    import numba

    from levyglass.geometry.budget import VOXEL, voxel_tiles
    from levyglass.geometry.placement import spheres as S

    p = pack(1.0, 6.0, dim=3, rs=4.0, aspect=1.0, boundary=boundary, seed=3, attempts=2000)
    P = np.column_stack((p.x, p.y, p.z, p.r))
    lengths = (p.lx, p.ly, p.lz)
    tshape = voxel_tiles(lengths, VOXEL)
    hsize = tuple(L / (4 * t) for L, t in zip(lengths, tshape))
    nt = math.prod(tshape)
    nb = (nt + (1 << S.BLOCK_SHIFT) - 1) >> S.BLOCK_SHIFT
    perx = boundary == "periodic"

    def state():
        return (np.zeros(nt, np.uint64), np.zeros(nb, np.int64), np.zeros(nb + 1, np.int64),
                np.zeros(0 if perx else 4 * tshape[0], np.int64), np.zeros(1, np.int64))

    for rm, m in ((3.0, 10), (1.3, P.shape[0] // 4), (1.0, P.shape[0])):
        ref = state()
        S._rebuild(rm, m, P, *ref, tshape, hsize, perx, np.empty(16))
        assert 0 < ref[4][0] < 64 * nt, (rm, m)
        for threads in (1, 2):
            numba.set_num_threads(threads)
            got = state()
            got[0][:] = 12345  # a stale bitmap is overwritten
            S._rebuild_threads(rm, m, P, *got, tshape, hsize, perx, 4 * threads + 1)
            for a, b in zip(ref, got):
                assert np.array_equal(a, b), (rm, threads)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


@pytest.mark.parametrize("perx", [False, True])
def test_ball_marks_are_the_voxels_wholly_within_the_ball(perx):
    """One ball's marks (:func:`_vox_mark`) against their definition voxel by voxel: a voxel
    is marked when its farthest corner lies within reff of the centre (or of its images
    across the periodic axes); the open counts (total, per x layer, per block and in the
    Fenwick tree) follow. Balls of radius 0.04 to 3 (voxels of about 0.36, a box of
    7.0 x 8.6 x 10.4), some across the periodic edges."""
    from levyglass.geometry.placement import spheres as S

    tshape = (5, 6, 7)
    hsize = (0.35, 0.36, 0.37)
    nt = math.prod(tshape)
    nb = (nt + (1 << S.BLOCK_SHIFT) - 1) >> S.BLOCK_SHIFT
    lengths = np.array([4 * t * h for t, h in zip(tshape, hsize)])
    edges = [np.arange(4 * t + 1) * h for t, h in zip(tshape, hsize)]
    rng = np.random.default_rng(5)
    full = part = empty = 0
    for _ in range(60):
        c = rng.uniform(0, 1, 3) * lengths
        reff = rng.choice([rng.uniform(0.04, 0.6), rng.uniform(0.6, 3.0)])
        tiles = np.zeros(nt, np.uint64)
        blk = np.zeros(nb, np.int64)
        fen = np.zeros(nb + 1, np.int64)
        layer = np.zeros(0 if perx else 4 * tshape[0], np.int64)
        vs = np.zeros(1, np.int64)
        S._vox_reset(tiles, blk, fen, layer, vs, tshape)
        S._vox_mark(c[0], c[1], c[2], reff, tiles, blk, fen, layer, vs, tshape, hsize, perx,
                    np.empty(16))
        # the definition: the farthest corner of each voxel from each image of the centre
        far2 = np.full([4 * t for t in tshape], np.inf)
        shifts = [(-1, 0, 1) if (a > 0 or perx) else (0,) for a in range(3)]
        for sx in shifts[0]:
            for sy in shifts[1]:
                for sz in shifts[2]:
                    q = c + lengths * np.array([sx, sy, sz])
                    f = [np.maximum(np.abs(q[a] - e[:-1]), np.abs(q[a] - e[1:])) ** 2
                         for a, e in enumerate(edges)]
                    far2 = np.minimum(far2, f[0][:, None, None] + f[1][None, :, None]
                                      + f[2][None, None, :])
        want = far2 < reff * reff
        # the kernel's bits: tile (tz, ty, tx), bit (vz * 4 + vy) * 4 + vx
        bits = (tiles[:, None] >> np.arange(64, dtype=np.uint64)) & np.uint64(1)
        got = bits.reshape(tshape[2], tshape[1], tshape[0], 4, 4, 4).astype(bool)
        got = got.transpose(2, 5, 1, 4, 0, 3).reshape(want.shape)
        assert np.array_equal(got, want), (c, reff)
        full += int(np.sum(tiles == np.uint64(2**64 - 1)))
        part += int(np.sum((tiles != 0) & (tiles != np.uint64(2**64 - 1))))
        empty += int(not want.any())
        assert vs[0] == want.size - want.sum()
        if not perx:
            assert np.array_equal(layer, (~want).sum(axis=(1, 2)))
        open_t = 64 - np.array([bin(int(t)).count("1") for t in tiles])
        assert np.array_equal(blk, np.add.reduceat(open_t, np.arange(0, nt, 1 << S.BLOCK_SHIFT)))
        # the Fenwick tree: the open voxel of rank k is the k-th in (tile, bit) order
        opened = [(t, b) for t in range(nt) for b in range(64) if not (int(tiles[t]) >> b) & 1]
        nbits = 1 << (nb.bit_length() - 1)
        for k in sorted({0, vs[0] // 3, vs[0] - 1}):
            assert S._vox_draw((k + 0.5) / vs[0], tiles, blk, fen, vs, nbits) == opened[k]
    assert full > 0 and part > 50 and 0 < empty < 60


def test_fixed_filling_by_volume():
    p = pack(1.0, 4.0, dim=3, rs=4.0, aspect=1.0, fill=0.25, seed=5)
    V = 16.0 ** 3
    n = p.stats["n_radii"]
    assert n == n_for_volume(4.0, 1.0, 0.25 * V)
    f = 4 / 3 * np.pi * np.sum(p.r ** 3) / V
    total = 4 / 3 * np.pi * np.sum(_eq1(n, 4.0, 1.0) ** 3)
    assert f == pytest.approx((total - p.stats["skipped_volume"]) / V, rel=1e-9)
    assert 0.25 - 0.005 <= f <= 0.25 + 4 / 3 * np.pi * 64 / V
    with pytest.warns(FillNotReached):
        pack(1.0, 4.0, dim=3, rs=4.0, aspect=1.0, fill=0.9, seed=5, attempts=20)


def test_rs2_zero_width_range_one_sphere_and_one_attempt():
    # R_S = 2: the largest sphere's x range is the plane x = lx / 2
    for lit in (True, False):
        c, r, st = place_spheres(np.array([5.0, 5.0]), (10.0, 10.0, 10.0), "slab", seed=1,
                                 attempts=5, literal=lit)
        assert c[0, 0] == 5.0 and r[0] == 5.0
        assert st["placed"] == 1 and st["skipped"] == 1 and st["trials"] == 1 + 5
    p = pack(1.0, 5.0, dim=3, rs=2.0, aspect=2.0, seed=2, attempts=50)
    assert p.centers[0, 0] == 5.0 and p.r[0] == 5.0
    _check_packing(p)
    # one sphere; one attempt
    p = pack(1.0, 3.0, dim=3, rs=4.0, aspect=1.0, n=1, seed=2)
    assert p.n == 1 and p.stats["trials"] == 1
    p = pack(1.0, 3.0, dim=3, rs=4.0, aspect=1.0, seed=2, attempts=1)
    assert p.stats["trials"] == p.stats["n_radii"]
    assert p.stats["placed"] + p.stats["skipped"] == p.stats["n_radii"]


def _runs(rad, lengths, boundary, seeds, attempts, literal, **kw):
    rows = []
    V = math.prod(lengths)
    for s in seeds:
        _, r, st = place_spheres(rad, lengths, boundary, attempts=attempts, seed=s, literal=literal,
                                 **kw)
        rows.append((st["placed"], st["trials"], 4 / 3 * np.pi * np.sum(r ** 3) / V, st["drawn"],
                     st["lists"], st["regrouped"]))
    return np.array(rows, dtype=float)


def _agree(a, b, nsig=4.0):
    se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    return abs(a.mean() - b.mean()), nsig * se


@pytest.mark.parametrize("boundary,list_from", [("slab", 0.02), ("periodic", 0.02), ("slab", 1.0)])
def test_counted_trials_keep_the_law_of_the_literal_rule(boundary, list_from):
    # alpha = 1, r_max = 3 in a 12^3 box at maximal filling with 30 attempts: a good part of
    # the spheres is skipped, so the number placed, the trials used and the filling depend
    # on the law of every sphere's trials
    lengths = (12.0, 12.0, 12.0)
    rad = radii(n_for_volume(3.0, 1.0, math.prod(lengths)), 3.0, 1.0, 3)
    n = 200
    lit = _runs(rad, lengths, boundary, range(1000, 1000 + n), 30, True)
    # list_from = 1: the open voxels drawn from their list from the first sphere on
    fast = _runs(rad, lengths, boundary, range(5000, 5000 + n), 30, False, list_from=list_from)
    assert 0.2 * rad.size < lit[:, 0].mean() < 0.9 * rad.size
    assert fast[:, 3].mean() < 0.5 * fast[:, 1].mean()  # most trials counted, not drawn
    if list_from == 1.0:
        assert fast[:, 4].min() > 0  # the open-voxel list drew trials in every run
    # spheres of a group whose first free trial overlapped one placed before them in the
    # group went on trying: that path is under the law too
    assert fast[:, 5].sum() > 0.5 * n, fast[:, 5].sum()
    for col in range(3):
        d, tol = _agree(lit[:, col], fast[:, col])
        assert d < tol, (col, lit[:, col].mean(), fast[:, col].mean(), tol)


def test_counted_trials_against_the_exact_free_volume():
    # one fixed sphere of radius R at the centre of a periodic box, then spheres of radius
    # r: each trial fails exactly when it lands within R + r - tol of the centre, so the
    # trials a sphere uses are geometric with p = 1 - (4/3) pi (R + r - tol)^3 / V,
    # truncated at the attempts, and it is skipped with probability (1 - p)^attempts
    L, R, r, att = 10.0, 3.9, 1.0, 3  # R + r < L / 2: the excluded ball does not wrap onto itself
    p = 1.0 - 4 / 3 * np.pi * (R + r - OVERLAP_TOL) ** 3 / L ** 3
    fixed = (np.array([5.0]), np.array([5.0]), np.array([5.0]), np.array([R]))
    used = []
    for s in range(4000):
        _, _, st = place_spheres(np.array([r]), (L, L, L), "periodic", attempts=att, seed=s,
                                 fixed=fixed)
        used.append((st["trials"], st["skipped"]))
    used = np.array(used, dtype=float)
    k = np.arange(1, att + 1)
    pk = p * (1 - p) ** (k - 1)
    mean = np.sum(k * pk) + att * (1 - p) ** att  # skipped: all attempts used
    var = np.sum(k * k * pk) + att * att * (1 - p) ** att - mean ** 2
    assert abs(used[:, 0].mean() - mean) < 4 * math.sqrt(var / len(used))
    ps = (1 - p) ** att
    assert abs(used[:, 1].mean() - ps) < 4 * math.sqrt(ps * (1 - ps) / len(used))


def test_counted_trials_place_uniformly_over_the_free_region():
    # positions of the first small sphere after a fixed large one, slab: literal and
    # counted samplers give the same law of x, and of the distance to the large sphere
    lengths = (12.0, 12.0, 12.0)
    fixed = (np.array([6.0]), np.array([6.0]), np.array([6.0]), np.array([5.0]))
    out = {}
    for lit in (True, False):
        rows = []
        for s in range(1500):
            c, _, st = place_spheres(np.array([1.5]), lengths, "slab", attempts=50,
                                     seed=s + (0 if lit else 10**6), fixed=fixed, literal=lit)
            if st["placed"]:
                d = c[1] - c[0]
                d[1:] -= 12.0 * np.round(d[1:] / 12.0)
                rows.append((c[1, 0], c[1, 1], np.sqrt(d @ d)))
        out[lit] = np.array(rows)
    for col in range(3):
        assert ks_2samp(out[True][:, col], out[False][:, col]).pvalue > 1e-4
    # and every placement is free of the large sphere
    assert out[False][:, 2].min() >= 6.5 - OVERLAP_TOL


@pytest.mark.parametrize("kw,msg", [
    (dict(dim=4), "dim must be one of 2, 3"),
    (dict(dim=1), "dim must be one of 2, 3"),
    (dict(dim=3, boundary="periodic", rs=1.9), "rs must be >= 2"),
    (dict(dim=3, aspect=0.3), "aspect must be >= 2/rs"),
    (dict(dim=3, rs=1.5), "rs must be >= 2"),
    (dict(dim=3, strategy="free"), "strategy must be 'trials' in 3D"),
    (dict(dim=3, method="roll"), "method must be 'random' in 3D"),
    (dict(dim=3, method="close"), "method must be 'random' in 3D"),
    (dict(dim=3, n=10**11), "n=100000000000 is too large"),
])
def test_bad_input_refused_in_one_line(kw, msg):
    import time

    t = time.perf_counter()
    with pytest.raises(ValueError, match=msg) as e:
        pack(1.0, 4.0, seed=1, **kw)
    assert "\n" not in str(e.value)
    assert time.perf_counter() - t < 5.0


def test_sizes_too_big_for_memory_refused_before_allocating():
    with pytest.raises(ValueError, match="r_max=3000.0 is too large") as e:
        PackParams.check(1.0, 3000.0, dim=3, rs=6.0, aspect=2.0)
    assert "\n" not in str(e.value)


def test_2d_params_record_unchanged():
    d = PackParams.check(1.0, 8.0).to_dict()
    assert "dim" not in d
    d3 = PackParams.check(1.0, 8.0, dim=3, rs=4.0, aspect=1.0).to_dict()
    assert d3["dim"] == 3 and PackParams(**d3).lz == 32.0


def test_cli_pack_dim3(tmp_path, capsys):
    import h5py

    from levyglass.cli import main

    out = tmp_path / "p3.h5"
    assert main(["pack", "--dim", "3", "--alpha", "1", "--r-max", "3", "--rs", "4", "--aspect", "1",
                 "--seed", "1", "--attempts", "100", "-o", str(out)]) == 0
    assert "spheres placed" in capsys.readouterr().out
    with h5py.File(out) as f:
        assert int(f.attrs["dimension"]) == 3 and "z" in f
        assert list(f.attrs["lengths"]) == [12.0, 12.0, 12.0]
    assert main(["pack", "--dim", "4", "--alpha", "1", "--r-max", "3",
                 "-o", str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "levyglass: error: --dim must be one of 2, 3, got 4"
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.slow
def test_larger_packing_no_overlaps_kdtree():
    p = pack(1.0, 10.0, dim=3, rs=6.0, aspect=2.0, seed=3)
    c, r, lengths, periodic = _check_packing(p)
    assert _pairs_kdtree(c, r, lengths, periodic) == []


def test_the_voxel_budget_keeps_voxel_ids_within_the_list_entries():
    # an open-voxel list entry holds a voxel as 64 * tile + bit in 5 bytes: the bitmap's
    # memory cap widens the voxels of any box before its tiles could reach 2**32 (2**34 fit)
    from levyglass.geometry.budget import VOXEL_BYTES, voxel_tiles

    for lengths in ((100.0, 100.0, 100.0), (600.0, 1200.0, 1200.0), (6e4, 1.2e5, 1.2e5)):
        nt = math.prod(voxel_tiles(lengths, 0.01))
        assert 8 * nt <= 1.01 * VOXEL_BYTES and nt < 2 ** 32, (lengths, nt)


def test_an_open_voxel_list_entry_keeps_every_voxel_id_of_five_bytes():
    # the 5-byte entries against the values they hold, at the edges of each byte
    from levyglass.geometry.placement.spheres import _ent_get, _ent_put

    vals = np.array([0, 1, 63, 64, 255, 256, 2 ** 32 - 1, 2 ** 32, 64 * (2 ** 32 - 1) + 63,
                     2 ** 40 - 1], dtype=np.int64)
    buf = np.zeros(5 * vals.size + 5, dtype=np.uint8)
    for e, v in enumerate(vals):
        _ent_put(buf, e, v)
    assert [_ent_get(buf, e) for e in range(vals.size)] == list(vals)
    assert buf[-5:].tolist() == [0] * 5
