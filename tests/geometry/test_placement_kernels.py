"""The placement engine's building blocks against brute force: the paper's trial rule
(bit for bit, same random stream), the blocked-pixel bitmap, the room boxes and the
branch-and-bound free radius of the "free" strategy."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from levyglass.geometry import placement as P
from levyglass.geometry.placement import bnb as P_bnb
from levyglass.geometry.placement import cells as P_cells
from levyglass.geometry.placement import driver as P_driver
from levyglass.geometry.placement import grid as P_grid
from levyglass.geometry.placement import pixels as P_pixels
from levyglass.geometry.placement import rooms as P_rooms
from levyglass.geometry.placement import state as P_state
from levyglass.geometry.placement import tuning as P_tuning
from levyglass.geometry import index as P_index
from levyglass.geometry.params import OVERLAP_TOL
from levyglass.geometry.radii import radii
from levyglass.rng import next_double, stream_states
from scipy.spatial import cKDTree


def reference_trials(rad, lx, ly, periodic, attempts, seed):
    """The paper's rule in plain numpy: each disk tries up to ``attempts`` uniform
    positions drawn from the kernel's stream; the first free of overlap is kept."""
    state = stream_states(int(seed), "placement", 1)[0].copy()
    xs, ys, rs = [], [], []
    for rr in rad:
        span = lx if periodic else lx - 2.0 * rr
        off = 0.0 if periodic else rr
        for _ in range(attempts):
            px = off + next_double(state) * span
            py = next_double(state) * ly
            if xs:
                x = np.array(xs)
                y = np.array(ys)
                r = np.array(rs)
                dx = np.abs(x - px)
                if periodic:
                    dx = np.minimum(dx, lx - dx)
                dy = np.abs(y - py)
                dy = np.minimum(dy, ly - dy)
                s = rr + r - OVERLAP_TOL
                if np.any(dx * dx + dy * dy < s * s):
                    continue
            xs.append(px)
            ys.append(py)
            rs.append(rr)
            break
    return np.array(xs), np.array(ys), np.array(rs)


@pytest.mark.parametrize("periodic", [False, True])
def test_trials_kernel_is_the_paper_rule_bit_for_bit(periodic):
    # literal mode: the bitmap and the index only skip work, so every decision, hence every
    # position, is the one the plain rule makes with the same random numbers
    rad = radii(260, 6.0, 1.0)
    lx, ly = 24.0, 48.0
    x, y, r, st_ = P.place_radii(rad, lx, ly, "periodic" if periodic else "slab",
                                 strategy="trials", attempts=150, seed=7, literal=True)
    xr, yr, rr = reference_trials(rad, lx, ly, periodic, 150, 7)
    assert st_["skipped"] > 20  # the tail was reached: many disks found no room
    np.testing.assert_array_equal(r, rr)
    np.testing.assert_array_equal(x, xr)
    np.testing.assert_array_equal(y, yr)


def _dense_slab():
    # a well-filled slab: most tiles of the bitmap are full, some rooms are left
    rad = radii(400, 6.0, 1.0)
    x, y, r, _ = P.place_radii(rad, 24.0, 48.0, "slab", strategy="trials", attempts=100, seed=3,
                               sampler="pixels")
    return x, y, r, 24.0, 48.0


def _free_fraction(x, y, r, lx, ly, rr, npts=2_000_000, seed=0):
    """Fraction of the centre region D = [rr, lx - rr] x [0, ly) where a disk of radius rr
    fits, and the fitting points (plain Monte Carlo with a k-d tree, y periodic)."""
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(rr, lx - rr, npts), rng.uniform(0.0, ly, npts)])
    tree = cKDTree(q)
    ok = np.ones(npts, dtype=bool)
    for sy in (-ly, 0.0, ly):
        hits = tree.query_ball_point(np.column_stack([x, np.mod(y, ly) + sy]),
                                     rr + r - OVERLAP_TOL, workers=-1)
        for h in hits:
            ok[h] = False
    return ok.mean(), q[ok]


def test_skipping_full_tiles_keeps_the_law_of_the_paper_rule():
    # the pixel skip-ahead sampler against the exact law of the literal rule: a disk
    # with A attempts is placed with probability 1 - (1-p)^A, uses E min(G, A) =
    # (1 - (1-p)^A) / p trials, and lands uniformly over where it fits
    x, y, r, lx, ly = _dense_slab()
    rr = 1.0
    p, good = _free_fraction(x, y, r, lx, ly, rr)
    assert 1e-4 < p < 0.05
    A = int(round(0.7 / p))
    P_ok = 1.0 - (1.0 - p) ** A
    n = 1500
    placed, trials, xs = 0, [], []
    for s in range(n):
        xo, yo, ro, st_ = P.place_radii(np.array([rr]), lx, ly, "slab", strategy="trials",
                                        attempts=A, seed=100 + s, fixed=(x, y, r),
                                        sampler="pixels")
        trials.append(st_["trials"])
        if st_["placed"]:
            placed += 1
            xs.append((xo[-1], yo[-1]))
    # errors: the sample's own, and that of p from the Monte Carlo (propagated)
    se_p = np.sqrt(p * (1.0 - p) / 2_000_000)
    dP = A * (1.0 - p) ** (A - 1) * se_p
    sig = np.sqrt(P_ok * (1.0 - P_ok) / n + dP**2)
    assert abs(placed / n - P_ok) < 4.0 * sig
    t = np.array(trials, dtype=float)
    dE = abs((A * (1.0 - p) ** (A - 1) * p - P_ok) / p**2) * se_p
    assert abs(t.mean() - P_ok / p) < 4.0 * np.sqrt(t.var() / n + dE**2)
    # positions: the k-d tree of the fitting Monte-Carlo points has them all nearby, and
    # the mean position is that of the free region
    xs = np.array(xs)
    d, _ = cKDTree(good).query(xs)
    assert d.max() < 0.1
    for c in (0, 1):
        se = good[:, c].std() / np.sqrt(len(xs))
        assert abs(xs[:, c].mean() - good[:, c].mean()) < 4.0 * se


@settings(deadline=None, max_examples=25)
@given(seed=st.integers(0, 10**6), periodic=st.booleans(),
       cell=st.sampled_from([0.23, 0.5, 1.0, 2.3]))
def test_overlap_test_finds_every_overlap(seed, periodic, cell):
    """_overlap, scanning the whole reach and only the cells the new circle meets (ring),
    against brute force with minimum images: disks packed largest first, then queries of
    radii up to the smallest, many of them within 1e-8 of touching a disk."""
    rng = np.random.default_rng(seed)
    lx, ly = 40.0, 56.0
    rad = np.sort(rng.uniform(3.0, 9.0, 40))[::-1]  # query circles many cells wide
    x, y, r, _ = P.place_radii(rad, lx, ly, "periodic" if periodic else "slab",
                               strategy="trials", attempts=200, seed=seed)
    nx, ny = P_driver._grid(lx, ly, cell)
    hc = P_grid.empty_cells(nx * ny)
    ent = np.empty(2 * 200_000, dtype=np.int32)
    g = P_state.grid(x, y, r, hc, ent, nx, ny, lx, ly, periodic, itol=1e-9 * ly)
    nent = 0
    for i in range(x.size):
        nent = P_grid._insert(i, x[i], y[i], r[i], g, nent)
    q = 4000
    rr = rng.uniform(0.05, r.min(), q)
    px = rng.uniform(0.0, lx, q)
    py = rng.uniform(0.0, ly, q)
    # half the queries put the new disk within 1e-8 of touching a random disk, outside or in
    j = rng.integers(0, x.size, q)
    th = rng.uniform(0.0, 2.0 * np.pi, q)
    gap = rng.uniform(-1e-8, 1e-8, q)
    near = rng.random(q) < 0.5
    px = np.where(near, (x[j] + (r[j] + rr + gap) * np.cos(th)) % lx, px)
    py = np.where(near, (y[j] + (r[j] + rr + gap) * np.sin(th)) % ly, py)
    if not periodic:
        keep = (px > rr) & (px < lx - rr)
        px, py, rr = px[keep], py[keep], rr[keep]
    dx = np.abs(px[:, None] - x[None, :])
    if periodic:
        dx = np.minimum(dx, lx - dx)
    dy = np.abs(py[:, None] - y[None, :])
    dy = np.minimum(dy, ly - dy)
    s = rr[:, None] + r[None, :] - OVERLAP_TOL
    brute = (dx * dx + dy * dy < s * s).any(axis=1)
    for ring in (False, True):
        got = np.array([P_grid._overlap(a, b, c, g, ring) for a, b, c in zip(px, py, rr)])
        np.testing.assert_array_equal(got >= 0, brute)
        # the disk returned does overlap
        hit = got[got >= 0]
        assert brute.sum() == hit.size and np.all(
            (dx * dx + dy * dy < s * s)[np.flatnonzero(got >= 0), hit])
    assert 0 < brute.sum() < brute.size


@settings(deadline=None, max_examples=40)
@given(xj=st.floats(-3.0, 40.0), yj=st.floats(-3.0, 70.0), rj=st.floats(0.2, 9.0),
       periodic=st.booleans())
def test_marked_pixels_lie_wholly_within_reach(xj, yj, rj, periodic):
    lx, ly, rmin = 32.0, 64.0, 1.0
    nbx, nby = 8 * 12, 8 * 20
    hx, hy = lx / nbx, ly / nby
    ntile = (nbx >> 3) * (nby >> 3)
    pix = P_state.pixels(nbx, nby, lx, ly, rmin, periodic)  # nothing marked, as the kernel's
    tiles, full, ntl, tpos, colnf = pix.tiles, pix.full, pix.ntl, pix.tpos, pix.colnf
    P_pixels._mark_blocked(xj, yj, rj, pix)
    # a second disk, then the first again (which changes nothing)
    P_pixels._mark_blocked(xj + 1.7, yj - 0.9, 0.5 * rj, pix)
    P_pixels._mark_blocked(xj, yj, rj, pix)
    iy, ix = np.mgrid[0:nby, 0:nbx]
    t = (iy >> 3) * (nbx >> 3) + (ix >> 3)
    bit = ((tiles[t] >> ((iy & 7) * 8 + (ix & 7)).astype(np.uint64)) & np.uint64(1)).astype(bool)
    # margin of every pixel: reach minus the farthest corner's distance from the nearest
    # image of a centre (> 0: the pixel lies wholly within that disk's reach)
    margin = np.full(bit.shape, -np.inf)
    shifts_x = [-lx, 0.0, lx] if periodic else [0.0]
    for xc, yc, rc in ((xj, yj, rj), (xj + 1.7, yj - 0.9, 0.5 * rj)):
        reach = rc + rmin - OVERLAP_TOL
        for sx in shifts_x:
            for sy in (-ly, 0.0, ly):
                cx, cy = xc + sx, yc + sy
                fx = np.maximum(np.abs(cx - ix * hx), np.abs(cx - (ix + 1) * hx))
                fy = np.maximum(np.abs(cy - iy * hy), np.abs(cy - (iy + 1) * hy))
                margin = np.maximum(margin, reach - np.sqrt(fx * fx + fy * fy))
    assert np.all(margin[bit] > 0.0)  # sound: a marked pixel is a sure overlap
    # and nearly complete: the pixels well inside are marked
    inner = margin > 1e-6
    if inner.any():
        assert bit[inner].mean() > 0.999
    # full tiles are exactly the tiles with 64 marked pixels
    words_full = tiles == np.uint64(0xFFFFFFFFFFFFFFFF)
    flags = ((full[np.arange(ntile) >> 3] >> (np.arange(ntile) & 7)) & 1).astype(bool)
    np.testing.assert_array_equal(flags, words_full)
    # the open list holds exactly the other tiles, with consistent positions and counts
    nopen = colnf[-1]
    open_ = np.sort(ntl[:nopen])
    np.testing.assert_array_equal(open_, np.flatnonzero(~words_full))
    np.testing.assert_array_equal(tpos[ntl[:nopen]], np.arange(nopen))
    cols = np.bincount(open_ % (nbx >> 3), minlength=nbx >> 3)
    np.testing.assert_array_equal(colnf[:-1], cols)


@settings(deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 12), ncx=st.integers(5, 40),
       periodic=st.booleans())
def test_a_cell_is_blocked_only_where_no_disk_fits(seed, n, ncx, periodic):
    """_cell_blocked (the cells phase B kills for good from the pixels) against an
    independent look at the pixels meeting the cell, and against phi on a fine lattice."""
    rng = np.random.default_rng(seed)
    lx, ly, rmin = 32.0, 64.0, 1.0
    nbx, nby = 8 * 12, 8 * 20
    hx, hy = lx / nbx, ly / nby
    pix = P_state.pixels(nbx, nby, lx, ly, rmin, periodic)
    tiles = pix.tiles
    xs = rng.uniform(0.0, lx, n)
    ys = rng.uniform(0.0, ly, n)
    rs = rng.uniform(0.5, 9.0, n)
    for xj, yj, rj in zip(xs, ys, rs):
        P_pixels._mark_blocked(xj, yj, rj, pix)
    nx, ny = ncx, 2 * ncx + 1  # cells that do not line up with the pixels
    cx, cy = lx / nx, ly / ny
    iy, ix = np.mgrid[0:nby, 0:nbx]
    t = (iy >> 3) * (nbx >> 3) + (ix >> 3)
    bit = ((tiles[t] >> ((iy & 7) * 8 + (ix & 7)).astype(np.uint64)) & np.uint64(1)).astype(bool)
    shifts_x = [-lx, 0.0, lx] if periodic else [0.0]
    blocked = 0
    for c in range(nx * ny):
        got = P_pixels._cell_blocked(c, nx, cx, cy, pix)
        x0, y0 = (c % nx) * cx, (c // nx) * cy
        # the pixels whose closed square meets the closed cell (a hair inside its edges,
        # so that a pixel touching it at an edge alone does not count)
        px = np.arange(nbx)
        py = np.arange(nby)
        mx = ((px + 1) * hx > x0 + 1e-9) & (px * hx < x0 + cx - 1e-9)
        my = ((py + 1) * hy > y0 + 1e-9) & (py * hy < y0 + cy - 1e-9)
        inside = bit[np.ix_(my, mx)].all()
        if inside and not got:
            # allowed only where the cell's edge lies on a pixel edge (one pixel too many)
            on_edge = (min(abs(x0 / hx - round(x0 / hx)), abs((x0 + cx) / hx - round((x0 + cx) / hx)),
                           abs(y0 / hy - round(y0 / hy)), abs((y0 + cy) / hy - round((y0 + cy) / hy)))
                       < 1e-6)
            assert on_edge, c
        if got:
            assert inside, c
            blocked += 1
            # sound: phi < rmin - tol all over the cell (a lattice of points, corners too)
            gx, gy = np.meshgrid(np.linspace(x0, x0 + cx, 9), np.linspace(y0, y0 + cy, 9))
            phi = np.full(gx.shape, np.inf)
            for xj, yj, rj in zip(xs, ys, rs):
                for sx in shifts_x:
                    for sy in (-ly, 0.0, ly):
                        phi = np.minimum(phi, np.hypot(gx - xj - sx, gy - yj - sy) - rj)
            assert phi.max() < rmin - OVERLAP_TOL
    if rs.max() > 4.0 * max(cx, cy):
        assert blocked > 0  # a disk several cells wide blocks the cells well inside it


@settings(deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), periodic=st.booleans(), cell=st.sampled_from([0.3, 1.0, 1.7]))
def test_build_keys_are_the_single_disk_bounds(seed, periodic, cell):
    """_lower_keys (the build's keys) against the single-disk bound computed cell by cell
    with minimum images: equal wherever the cell may hold a disk, <= rdead elsewhere."""
    rng = np.random.default_rng(seed)
    lx, ly = 30.0, 44.0
    nx, ny = P_driver._grid(lx, ly, cell)
    cx, cy = lx / nx, ly / ny
    rcur, rdead = 1.3, 1.0 - OVERLAP_TOL
    key = np.full(nx * ny, P_tuning._BIG)
    ref = key.copy()
    iy, ix = np.divmod(np.arange(nx * ny), nx)
    for _ in range(8):
        xj, yj, rj = rng.uniform(0.0, lx), rng.uniform(0.0, ly), rng.uniform(0.2, 9.0)
        P_cells._lower_keys(xj, yj, rj, rcur, rdead, key, nx, ny, cx, cy, periodic)
        for sx in ((-lx, 0.0, lx) if periodic else (0.0,)):
            for sy in (-ly, 0.0, ly):
                x0, y0 = ix * cx - (xj + sx), iy * cy - (yj + sy)
                fx = np.maximum(np.abs(x0), np.abs(x0 + cx))
                fy = np.maximum(np.abs(y0), np.abs(y0 + cy))
                u = np.sqrt(fx * fx + fy * fy) - rj
                # the kernel visits the cells of its box: those the disk inflated by rcur
                # meets (nearest point within rj + rcur)
                nxd = np.maximum(np.maximum(x0, -(x0 + cx)), 0.0)
                nyd = np.maximum(np.maximum(y0, -(y0 + cy)), 0.0)
                inbox = np.hypot(nxd, nyd) <= rj + rcur
                ref = np.where(inbox & (u <= rcur), np.minimum(ref, u), ref)
    live = ref > rdead
    np.testing.assert_allclose(key[live], ref[live], rtol=0, atol=1e-12)
    assert np.all(key[~live] <= rdead)
    assert live.any() and (~live).any()


@settings(deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), periodic=st.booleans(), cell=st.sampled_from([0.31, 1.0, 2.2]))
def test_insert_lists_and_covers_as_cell_by_cell(seed, periodic, cell):
    """_insert (covered runs found from their ends) against _classify applied to every
    cell of the disk's box in row order: the same covers, the same lists in the same order
    (newest first, through the slots and the chain), and as many chain entries as lists of
    four disks or more need."""
    rng = np.random.default_rng(seed)
    lx, ly = 30.0, 44.0
    nx, ny = P_driver._grid(lx, ly, cell)
    cx, cy = lx / nx, ly / ny
    tol = 1e-9 * ly
    hc = P_grid.empty_cells(nx * ny)
    ent = np.empty(2 * 400_000, dtype=np.int32)
    ref_cover = np.full(nx * ny, -1)
    ref_lists = [[] for _ in range(nx * ny)]
    g = P_state.grid(np.empty(0), np.empty(0), np.empty(0), hc, ent, nx, ny, lx, ly, periodic,
                     itol=tol)
    nent = 0
    for i in range(10):
        if i < 6:
            xi, yi = rng.uniform(0.0, lx), rng.uniform(0.0, ly)
            ri = rng.uniform(4.0, 12.0) if i == 0 else rng.choice([rng.uniform(0.05, 1.0),
                                                                   rng.uniform(1.0, 12.0)])
        else:
            # rings around disk 5: lists of five and six disks, chained from the third
            ri += 0.01
        nent = P_grid._insert(i, xi, yi, ri, g, nent)
        ix0, ix1 = P_grid._xrange(xi, ri, cx, nx, periodic)
        iy0, iy1 = P_grid._yrange(yi, ri, cy, ny)
        for iy in range(iy0, iy1 + 1):
            for ix in range(ix0, ix1 + 1):
                k = P_index._classify(xi, yi, ri, ix, iy, cx, cy, tol)
                c = (iy % ny) * nx + ix % nx
                if k == 1:
                    ref_lists[c].insert(0, i)
                elif k == 2:
                    ref_cover[c] = i
    np.testing.assert_array_equal(hc[0::4], ref_cover)
    # a list of L >= 4 disks chains L - 2 entries (from the third disk on); shorter ones none
    assert nent == sum(len(v) - 2 for v in ref_lists if len(v) >= 4)
    for c in range(nx * ny):
        assert P_grid.cell_list(hc, ent, c) == ref_lists[c], c
    assert (ref_cover >= 0).any()
    lens = [len(v) for v in ref_lists]
    assert max(lens) >= 5  # the rings: lists long enough to chain


def random_disks(rng, n, box):
    gx = rng.uniform(-1.0, box + 1.0, n)
    gy = rng.uniform(-1.0, box + 1.0, n)
    gr = rng.uniform(0.05, 0.6, n)
    return gx, gy, gr


def phi_brute(px, py, gx, gy, gr, cap):
    d = np.sqrt((px[:, None] - gx) ** 2 + (py[:, None] - gy) ** 2) - gr
    return np.minimum(d.min(axis=1), cap)


@settings(deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 14))
def test_free_radius_brackets_the_true_maximum(seed, n):
    rng = np.random.default_rng(seed)
    gx, gy, gr = random_disks(rng, n, 1.0)
    cap = 3.0
    hp = P_state.heap(4096)
    rad = np.linspace(0.6, 0.001, 5000)
    k = int(rng.integers(0, 4000))
    rcur = rad[k]
    bl = np.empty(int(rng.integers(n, 400)), dtype=np.int32)  # also when it fills up
    lo, hi = P_bnb._free_radius(0.0, 0.0, 1.0, 1.0, rcur, cap, gx, gy, gr, n, False, 1.0, 1e-9,
                            rad, P_cells.radius_guide(rad), k, hp, bl)
    q = rng.uniform(0.0, 1.0, (20000, 2))
    f = phi_brute(q[:, 0], q[:, 1], gx, gy, gr, cap).max()
    assert lo <= hi + 1e-15
    assert hi >= f - 1e-12  # hi bounds the maximum (lo is phi at a point, so lo <= max)
    if lo <= rcur:
        # no room: hi revives the cell at the radius the true maximum would, since no
        # radius still to come lies between lo <= f* and hi
        assert hi <= rcur + 1e-12

        def revival(v):
            return np.searchsorted(-rad[k + 1:], -v, side="right")
        assert revival(hi) == revival(lo) or hi - lo <= 1e-9
    else:
        assert lo > rcur  # a proven room


def _refined_max(f, x0, y0, w, h, starts=10, steps=45):
    """The maximum of f over the box by a 201 x 201 grid, then zooming in on the best grid
    points, halving a 21 x 21 window at each step (an independent numerical optimum: it
    agreed with the closed form to 1e-15 on 3000 random cases; shrinking the window faster
    loses narrow ridges)."""
    xs = np.linspace(x0, x0 + w, 201)
    ys = np.linspace(y0, y0 + h, 201)
    X, Y = np.meshgrid(xs, ys)
    F = f(X, Y)
    best = F.max()
    for i in np.argsort(F.ravel())[-starts:]:
        cx, cy, s = X.ravel()[i], Y.ravel()[i], w / 100
        for _ in range(steps):
            xs = np.clip(np.linspace(cx - s, cx + s, 21), x0, x0 + w)
            ys = np.clip(np.linspace(cy - s, cy + s, 21), y0, y0 + h)
            X2, Y2 = np.meshgrid(xs, ys)
            F2 = f(X2, Y2)
            j = np.argmax(F2)
            cx, cy = X2.ravel()[j], Y2.ravel()[j]
            best = max(best, F2.ravel()[j])
            s /= 2
    return best


@settings(deadline=None, max_examples=60)
@given(seed=st.integers(0, 10**6), n=st.integers(2, 3), spread=st.sampled_from([0.5, 2.0, 6.0]))
def test_exact_box_maximum_of_two_or_three_disks(seed, n, spread):
    # the closed-form maximum of phi over a box (corners, crossings on the edges, the
    # Apollonius point) against an independent numerical optimum
    rng = np.random.default_rng(seed)
    gx = rng.uniform(0.5 - spread, 0.5 + spread, n)
    gy = rng.uniform(0.5 - spread, 0.5 + spread, n)
    gr = rng.uniform(0.05, 0.3 * spread + 0.2, n)
    lst = np.arange(n, dtype=np.int32)
    ex = P_bnb._exact_max(0.0, 0.0, 1.0, 1.0, gx, gy, gr, lst, 0, n, -np.inf)
    if ex == -P_tuning._BIG:
        return  # degenerate (collinear centres): the caller refines instead

    def f(X, Y):
        d = np.sqrt((X[..., None] - gx) ** 2 + (Y[..., None] - gy) ** 2) - gr
        return d.min(axis=-1)
    ref = _refined_max(f, 0.0, 0.0, 1.0, 1.0)
    assert ref <= ex + 1e-9  # nothing in the box beats it
    assert ex <= ref + 1e-9  # and it is attained (phi at a point of the box)
    # with a threshold: the maximum when it exceeds the threshold, else a value below it
    below = P_bnb._exact_max(0.0, 0.0, 1.0, 1.0, gx, gy, gr, lst, 0, n, ref - 0.01)
    assert abs(below - ex) <= 1e-12 * max(1.0, abs(ex))
    above = P_bnb._exact_max(0.0, 0.0, 1.0, 1.0, gx, gy, gr, lst, 0, n, ref + 0.01)
    assert above <= ref + 1e-9  # phi at a point of the box: below the threshold, not the max


def test_free_radius_matches_a_refined_maximum():
    # the branch and bound (exact leaves included) brackets the maximum as sharply as
    # the radii still to come need
    rng = np.random.default_rng(3)
    hp = P_state.heap(4096)
    rad = np.linspace(3.0, 1e-3, 200_001)  # radii to come, 1.5e-5 apart
    for _ in range(40):
        n = int(rng.integers(3, 10))
        gx, gy, gr = random_disks(rng, n, 1.0)
        bl = np.empty(400, dtype=np.int32)
        lo, hi = P_bnb._free_radius(0.0, 0.0, 1.0, 1.0, 3.0, 3.0, gx, gy, gr, n, False, 1.0, 1e-9,
                                rad, P_cells.radius_guide(rad), 0, hp, bl)

        def f(X, Y):
            d = np.sqrt((X[..., None] - gx) ** 2 + (Y[..., None] - gy) ** 2) - gr
            return np.minimum(d.min(axis=-1), 3.0)
        ref = _refined_max(f, 0.0, 0.0, 1.0, 1.0)
        assert lo <= ref + 1e-9 and ref <= hi + 1e-9
        # no room for 3.0: sharp enough that no radius to come lies between lo and hi
        assert hi - lo <= 1.5e-5 + 1e-9


def _room_boxes_of(gx, gy, gr, rr, cap, dmax):
    ox = np.empty(1 << 16)
    oy = np.empty(1 << 16)
    od = np.empty(1 << 16, dtype=np.int64)
    lst = P_bnb._bb_lst(64)
    m = P_rooms._room_boxes(0.0, 0.0, 1.0, 1.0, rr, cap, gx, gy, gr, gx.size, False, 1.0, dmax, ox, oy,
                            od, 0, P_state.stack(), lst)
    assert 0 <= m <= ox.size
    return ox[:m], oy[:m], 0.5 ** od[:m], od[:m]


@settings(deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 14), dmax=st.integers(0, 9))
def test_room_boxes_contain_every_room_point(seed, n, dmax):
    rng = np.random.default_rng(seed)
    gx, gy, gr = random_disks(rng, n, 1.0)
    cap = 3.0
    q = rng.uniform(0.0, 1.0, (40000, 2))
    ph = phi_brute(q[:, 0], q[:, 1], gx, gy, gr, cap)
    rr = float(np.quantile(ph, 0.9))  # a radius that fits in about a tenth of the cell
    ox, oy, side, od = _room_boxes_of(gx, gy, gr, rr, cap, dmax)
    assert ox.size > 0
    room = q[ph > rr]
    inside = ((room[:, None, 0] >= ox) & (room[:, None, 0] <= ox + side)
              & (room[:, None, 1] >= oy) & (room[:, None, 1] <= oy + side))
    assert inside.any(axis=1).all()  # the boxes cover the room
    assert np.all(od <= dmax)
    # boxes do not overlap (their union is sampled by area)
    area = float(np.sum(side * side))
    assert area <= 1.0 + 1e-12



@settings(deadline=None, max_examples=40)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 10), excess=st.sampled_from([1e-2, 1e-4, 1e-6]))
def test_room_boxes_cover_a_tiny_room(seed, n, excess):
    # a radius just below the free radius: a room a few 1e-6 .. 1e-2 across, covered by boxes
    # of the depth the engine would use, through the closed form of _room_close (at most
    # three disks shape the room below some depth); checked by points sampled around the
    # maximum, and the boxes are disjoint
    rng = np.random.default_rng(seed)
    gx, gy, gr = random_disks(rng, n, 1.0)
    cap = 3.0
    f = lambda X, Y: np.minimum(np.min(np.sqrt((X[..., None] - gx) ** 2
                                               + (Y[..., None] - gy) ** 2) - gr, axis=-1), cap)
    fmax = _refined_max(f, 0.0, 0.0, 1.0, 1.0, starts=4, steps=30)
    if fmax >= cap - 0.1:
        return  # the cap, not the disks, bounds phi here
    rr = fmax - excess
    rb = rr - excess  # the engine's cache slack: boxes for a radius the excess lower
    dmax = P_bnb._box_depth(fmax - rb, np.sqrt(2.0))
    ox, oy, side, od = _room_boxes_of(gx, gy, gr, rb, cap, dmax)
    assert ox.size > 0
    # points of the room for rb: around the maximum (found by the fine search) and uniform
    X = np.linspace(0.0, 1.0, 401)
    G = f(*np.meshgrid(X, X))
    iy, ix = np.unravel_index(np.argmax(G), G.shape)
    c = np.array([X[ix], X[iy]])
    pts = np.concatenate([rng.uniform(0.0, 1.0, (20000, 2)),
                          np.clip(c + rng.uniform(-1, 1, (40000, 2)) * 4 * (fmax - rb + 3e-3),
                                  0.0, 1.0)])
    room = pts[f(pts[:, 0], pts[:, 1]) > rb]
    inside = ((room[:, None, 0] >= ox) & (room[:, None, 0] <= ox + side)
              & (room[:, None, 1] >= oy) & (room[:, None, 1] <= oy + side))
    assert inside.any(axis=1).all()
    assert np.all(od <= dmax)
    lo = np.maximum(ox[:, None], ox[None]) < np.minimum(ox + side, (ox + side)[:, None]) - 1e-15
    lo &= np.maximum(oy[:, None], oy[None]) < np.minimum(oy + side, (oy + side)[:, None]) - 1e-15
    np.fill_diagonal(lo, False)
    assert not lo.any()  # disjoint: their union is sampled by area


def _first_smaller(rad, key, k_from):
    ref = k_from
    while ref < rad.size and not rad[ref] < key:
        ref += 1
    return ref


def test_bucket_of_is_the_first_smaller_radius():
    # the guide table narrows the search to one bin; checked against a plain scan, with ties,
    # keys on the radii, next to them and on the bins' edges, outside the range, and NaN
    rng = np.random.default_rng(0)
    cases = []
    for n in [1, 2, 3, 5, 17, 100, 1000]:
        cases.append(np.sort(rng.choice(rng.uniform(1, 5, n), n))[::-1].copy())  # with ties
        cases.append(np.sort(rng.uniform(0.3, 1500.0, n))[::-1].copy())  # many exponents
    cases.append(radii(5000, 200.0, 1.0))  # eq. (1): dense near r_min, many radii a bin
    cases.append(np.full(50, 2.5))
    for rad in cases:
        n = rad.size
        gt = P_cells.radius_guide(rad)
        m, e0, nb = gt[:3]
        edges = np.ldexp(0.5 + (np.arange(nb + 1) % (1 << m)) / float(1 << (m + 1)),
                         (e0 + np.arange(nb + 1) // (1 << m)).astype(np.int32))
        assert np.all(np.diff(edges) > 0) and edges[0] <= rad[-1] and edges[-1] > rad[0]
        pick = rad[:: max(1, n // 30)]
        keys = (list(rng.uniform(0.1, 1.1 * rad[0], 20)) + list(pick)
                + list(np.nextafter(pick, 0.0)) + list(np.nextafter(pick, np.inf))
                + list(edges[:: max(1, edges.size // 25)]) + [-1.0, 0.0, 1e300, np.nan])
        for k_from in sorted({0, 1, n // 3, n // 2, max(0, n - 1), n}):
            for key in keys:
                want = _first_smaller(rad, key, k_from)
                assert P_cells._bucket_of(key, rad, gt, k_from) == want, (n, key, k_from)


def test_fenwick_tree_draws_slots_by_weight_after_many_updates():
    # boxed cells are drawn through a Fenwick tree of their box areas; after many updates of
    # large weights the rounding left in the tree can outweigh tiny ones, and a rebuild
    # restores exact partial sums (the sampler rebuilds when a draw lands on no cell)
    rng = np.random.default_rng(7)
    n = 64
    sw = np.zeros(n)
    fw = np.zeros(n + 1)
    for _ in range(20000):
        s = int(rng.integers(n))
        w = float(rng.uniform(0.0, 1.0))
        P_cells._fen_add(fw, s, w - sw[s])
        sw[s] = w
    for s in range(n):  # leave only tiny weights behind, on a few slots
        P_cells._fen_add(fw, s, -sw[s])
        sw[s] = 0.0
    tiny = 4.0 ** -25
    for s in (3, 17, 40):
        sw[s] = tiny * (1 + s % 3)
        P_cells._fen_add(fw, s, sw[s])
    # the failure the sampler guards against: the tree's total is mostly rounding, and
    # fw[0] bounds it ("trials" rebuilds when it exceeds _Q_ROUND of the total)
    assert fw[n] > 10 * sw.sum()
    assert abs(fw[n] - sw.sum()) <= fw[0]
    assert fw[0] > 1e3 * P_tuning._Q_ROUND * fw[n]
    slots = [P_cells._fen_find(fw, u)[0] for u in rng.uniform(0.0, fw[n], 200)]
    assert sum(s >= n or sw[s] == 0.0 for s in slots) > 100  # most draws land on no cell
    P_cells._fen_build(fw, sw)
    assert fw[n] == pytest.approx(sw.sum(), rel=1e-12)
    assert abs(fw[n] - sw.sum()) <= fw[0] < P_tuning._Q_ROUND * fw[n]
    counts = np.zeros(n)
    for u in rng.uniform(0.0, fw[n], 6000):
        s, rem = P_cells._fen_find(fw, u)
        assert 0 <= s < n and sw[s] > 0 and -1e-30 <= rem <= sw[s] * (1 + 1e-9)
        counts[s] += 1
    p = sw / sw.sum()
    se = np.sqrt(6000 * p * (1 - p))
    assert np.all(np.abs(counts - 6000 * p) <= 4 * se + 1e-9)
