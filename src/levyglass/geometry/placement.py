"""Placing Lévy-distributed disks, largest first: the packing engine behind :func:`pack`.

Why this module exists: the paper's packings (§II, §V) put disks one at a time, largest
first, each uniformly at random over where it fits.  Two strategies are implemented,
both as single serial numba kernels (one packing is one random stream, so the result
is bit-identical whatever the number of threads):

``"trials"`` (the paper's rule)
    Each disk tries up to ``attempts`` uniform positions; the first one free of overlap
    is kept, otherwise the disk is skipped.  A bitmap of pixels of ~r_min/5 marks those
    lying wholly within ``r_j + r_min`` of a placed centre (a sure overlap for any radius),
    in 8 x 8 tiles.  A tile whose 64 pixels are all marked is *full*; the open tiles are
    kept in a list (with counts by tile column).  The trials that would land in full tiles
    (95 % of the tail's) are never drawn: the number of them before the next trial in an
    open tile is geometric with the open fraction q of the centre region, and that trial is
    uniform over the open tiles (:func:`_skip_trials`).  The number of trials a disk uses
    and where it lands have exactly the law of the plain rule; ``literal=True`` draws every
    trial (same decisions as a plain implementation on the same stream; the tests compare
    both with it).  That is ``sampler="pixels"``, kept for the tests; by default
    (``sampler="cover"``) a disk makes its first trials so (``HEAD_TRIALS``, at most its
    attempts) only until a disk first fails them; from then on the free-region cells of
    ``"free"`` (below) are kept too, and their union S (whole live cells and room boxes)
    is a superset of where the current disk fits: a trial outside S is a sure failure, so
    with q = |S| / |D| (D the centre region) the number of failures before the next trial
    in S is geometric, counted, not drawn; that trial is drawn uniformly from S, fails if
    outside D or overlapping (S then refined from it as ``"free"`` does: rejections lead to
    room proofs, boxes, killed cells), and the next q is taken from the refined S.  A disk
    that finds no live cell left uses all its attempts.  While S is larger than D the
    trials are drawn over D instead.  Same law of trials and positions again
    (:func:`_free_disk` with ``att >= 0``; tests/test_trials_cover.py compares it with the
    literal rule over many seeds).

``"free"`` (default)
    Samples only from the part of the box where the current disk may still go, so the
    accepted position has exactly the distribution of ``"trials"`` with infinitely many
    attempts (uniform over the valid region), and a disk is skipped only when no room
    is left for it.  While rooms are large each disk first makes up to ``HEAD_TRIALS``
    uniform trials (as ``"trials"`` does); an accepted trial is uniform over the
    valid region too.  The first disk that fails them builds the free-region cells below
    from the packing so far, and every later disk uses them.  The box is cut in square-ish cells.  Each cell ``C`` carries a key,
    an upper bound of its *free radius* ``f*(C) = max_{p in C} phi(p)`` where
    ``phi(p) = min_j(|p - c_j| - r_j)`` (and the distance to the slab walls): a disk of
    radius ``r`` fits somewhere in ``C`` iff ``f*(C) > r``.  Cells whose key is ``<= r``
    are *dead* for the current radius; since radii only decrease, a dead cell waits in a
    bucket indexed by the first radius smaller than its key and is revived then.
    Placing a disk ``j`` lowers the key of the cells it covers once inflated by the
    current radius (single-disk bound ``maxdist(C, c_j) - r_j``).  Cells covered only by
    a union of disks are found when a sampled point is rejected there: a branch-and-bound
    over the cell computes ``f*(C)`` to within ``BB_TOL`` and either kills the cell with
    that sharp key or proves room (a point with ``phi > r``); the branch and bound resolves
    a box in closed form once at most three disks can be nearest in it (corners, crossings
    on the edges, the Apollonius point).  A cell with a room proof is then *boxed*: cut
    into quadtree boxes of about its room's excess radius ``lo - r`` that may hold room
    (disk lists pruned box by box), computed for a radius ``rb = r - (lo - r)`` so that
    they cover its room for the next disks too; below a box where at most three disks can
    be nearest, the finest boxes over the room's bounding box (from its vertices, in closed
    form) are taken at once instead of descending further.  Sampling is uniform over the union of the
    whole live cells and the boxed cells' boxes (a cell drawn by its boxes' area through a
    Fenwick tree, then a box, then a point), followed by the exact overlap test, i.e.
    rejection sampling from a superset of the valid region, which is exact.  A placed disk
    kills the cells it covers and voids the room proofs within reach; the boxes it only
    touches still cover what is left of their rooms.  Boxes are rebuilt when the radius
    falls below their ``rb`` (cells wait in buckets by ``rb``), and refined a level, with a
    fresh room proof, when a cell's boxes keep failing; a disk is skipped only when no live
    cell is left (room narrower than ``BB_TOL``, or than boxes refined to 2**-40 of a cell,
    counts as none).  The pixels of ``"trials"`` (below) stay marked in phase B too: a cell
    whose pixels are all marked holds no point with ``phi >= r_min``, so it is dropped for
    good at the build or when its bucket revives it, without a draw or a branch and bound.
    The work per disk is bounded by the cells near it and those it draws, never by the
    number of live cells.

The overlap test uses a dynamic boundary-cell grid like :mod:`levyglass.geometry.index`:
per cell a ``cover`` id of a disk containing the whole cell (an instant reject for most
trials at high filling) and the head of a linked list of disks whose boundary crosses the
cell, side by side in ``hc`` (``hc[2c]``, ``hc[2c + 1]``; list entries ``ent[2e]`` the disk,
``ent[2e + 1]`` the next entry), so that a lookup touches one cache line, not two.  Two
disks overlap when their centres are closer than ``r_i + r_j - OVERLAP_TOL``; touching is
allowed.  Placing largest first, a disk that overlaps a new one covers its centre or crosses
its circle, so the test of a circle several cells wide visits only the cells the circle
meets (O(r) cells, not O(r**2)).

``method="close"`` then moves the new disk straight toward its nearest neighbour (nearest
surface) to a gap ``eps ~ U(1e-4, 1/4) r_min``, stopping at gap ``eps`` from any disk in
the way; ``method="roll"`` then rolls it around that neighbour, keeping the gap, until it
comes within ``eps`` of a second disk or a wall (paper Fig. 1).  Positions are computed
relative to the neighbour's centre so that gaps of 1e-4 survive rounding.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit, prange

from ..rng import bits_to_double, next_double, store_state, stream_states, xoshiro_step
from .index import _classify, capped_cell, grid_shape, image_shift
from .packing import OVERLAP_TOL, Packing
from .radii import beta_of, radii

__all__ = ["place", "place_radii", "n_for_coverage", "sum_r2", "BB_TOL"]

#: Precision of the branch-and-bound free radius of a cell (units of r_min).
BB_TOL = 1e-7
#: "free": uniform trials a disk makes while the rooms are large (phase A), before the
#: free-region cells are built.
HEAD_TRIALS = 2000
#: Cap of phi in a cell's branch and bound, and reach of the disks it gathers, beyond the
#: current radius (units of the cell's half-perimeter): only phi > r matters for a decision.
_REACH = 0.25
#: "trials" with the cover sampler: the Fenwick tree of the boxed cells is rebuilt when its
#: rounding bound exceeds this fraction of the cover's measure |S| (which sets q = |S|/|D|).
_Q_ROUND = 1e-9
#: Rejections in one cell before its free radius is computed exactly.
_BB_AFTER = 2
#: Rejections in one boxed cell (since its boxes were built) before they are refined.
_BOX_REJ = 32
#: Side of the placement grid's cells for "free" (units of r_min): the fastest of 1, 1.25,
#: 1.5 and 2 at alpha = 1 and 2.8 (wider cells list more disks a cell, narrower ones hold
#: more cells a disk).  Re-measure with bench/pair_pack.py, two trees differing in it.
_CELL = 1.5
#: Bytes a cell of the placement grid and its free-region cells (the grid's cell cap is
#: :data:`levyglass.geometry.index.GRID_BYTES` over this: :func:`_grid`).
BYTES_PER_CELL = 33
#: Room boxes are computed for rb = r - _CACHE_SLACK * (excess radius of the room).
_CACHE_SLACK = 1.0
#: The same for "trials", whose rooms outlive more radii (most of its disks are skipped, not
#: placed in them): a wider slack rebuilds a room's boxes less often, at the price of looser
#: boxes.  3 is the fastest of those tried at alpha = 1 (bench/pair_pack.py --strategy trials).
_CACHE_SLACK_TRIALS = 3.0
#: The overlap test visits only the cells its circle meets when the radius exceeds this
#: many cells.
_RING_CELLS = 4.0
_BIG = 1e300
_EPS_LO = 1e-4
_EPS_HI = 0.25


# ----------------------------------------------------------------------------- n for a coverage
# The radius-count helpers live in radii.py (closed form); re-exported for callers.
from .radii import n_for_coverage, sum_r2  # noqa: E402,F401


# ----------------------------------------------------------------------------- grid helpers
@njit(cache=True, nogil=True, inline="always")
def _xrange(xc, rr, cx, nx, periodic):
    ix0 = int(np.floor((xc - rr) / cx))
    ix1 = int(np.floor((xc + rr) / cx))
    if not periodic:
        if ix0 < 0:
            ix0 = 0
        if ix1 > nx - 1:
            ix1 = nx - 1
    elif ix1 - ix0 + 1 > nx:
        ix0 = 0
        ix1 = nx - 1
    return ix0, ix1


@njit(cache=True, nogil=True, inline="always")
def _yrange(yc, rr, cy, ny):
    iy0 = int(np.floor((yc - rr) / cy))
    iy1 = int(np.floor((yc + rr) / cy))
    if iy1 - iy0 + 1 > ny:
        iy0 = 0
        iy1 = ny - 1
    return iy0, iy1


@njit(cache=True, nogil=True, _nrt=False)
def _count_cells(xi, yi, ri, nx, ny, cx, cy, periodic, tol):
    ix0, ix1 = _xrange(xi, ri, cx, nx, periodic)
    iy0, iy1 = _yrange(yi, ri, cy, ny)
    m = 0
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            if _classify(xi, yi, ri, ix, iy, cx, cy, tol) == 1:
                m += 1
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _insert(i, xi, yi, ri, hc, ent, nent, nx, ny, cx, cy, periodic, tol):
    """List disk ``i`` in the cells its boundary crosses, mark the cells it covers."""
    ix0, ix1 = _xrange(xi, ri, cx, nx, periodic)
    iy0, iy1 = _yrange(yi, ri, cy, ny)
    for iy in range(iy0, iy1 + 1):
        jy = iy % ny
        for ix in range(ix0, ix1 + 1):
            k = _classify(xi, yi, ri, ix, iy, cx, cy, tol)
            if k == 0:
                continue
            c = jy * nx + (ix % nx)
            if k == 1:
                ent[2 * nent] = i
                ent[2 * nent + 1] = hc[2 * c + 1]
                hc[2 * c + 1] = nent
                nent += 1
            else:
                hc[2 * c] = i
    return nent


@njit(cache=True, nogil=True, inline="always")
def _near(d, period, half):
    """Minimum-image difference for |d| < 1.5 period (0 period: not periodic)."""
    if period == 0.0:
        return d
    if d > half:
        return d - period
    if d < -half:
        return d + period
    return d


@njit(cache=True, nogil=True, inline="always")
def _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
    dx = _near(x[j] - px, perx, hx)
    dy = _near(y[j] - py, ly, hy)
    s = rr + r[j] - tol
    return s > 0.0 and dx * dx + dy * dy < s * s


@njit(cache=True, nogil=True, inline="always")
def _list_hit(e, px, py, rr, x, y, r, ent, perx, hx, ly, hy, tol):
    """The first disk of the cell list starting at entry e that :func:`_hits`, or -1."""
    while e >= 0:
        j = ent[2 * e]
        if _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
            return j
        e = ent[2 * e + 1]
    return -1


@njit(cache=True, nogil=True, inline="always")
def _row_cells(iy, jx0, jx1, c0, px, py, rr, x, y, r, hc, ent, nx, cx, cy, ny, perx, hx, ly, hy,
               tol):
    """The cells ix = jx0..jx1 (unwrapped) of grid row iy: a disk of :func:`_overlap`'s
    test in one of them, or -1."""
    row = (iy % ny) * nx
    jx = jx0 % nx - 1  # ix % nx, kept by increments (no division a cell)
    for ix in range(jx0, jx1 + 1):
        jx += 1
        if jx == nx:
            jx = 0
        c = row + jx
        if c == c0:
            continue
        j = hc[2 * c]
        if j >= 0 and _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
            return j
        j = _list_hit(hc[2 * c + 1], px, py, rr, x, y, r, ent, perx, hx, ly, hy, tol)
        if j >= 0:
            return j
    return -1


@njit(cache=True, nogil=True, _nrt=False)
def _overlap(px, py, rr, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly, periodic, tol, ring):
    """Id of a disk that a disk of radius ``rr`` centred at (px, py) would overlap, or -1.

    The centre's cell is looked at first (its cover, then its list: most rejected trials
    end there), then the cells the new disk reaches.  ``ring`` (no disk in the box is
    smaller than rr, as when placing largest first): only the cells its boundary circle
    meets.  A disk j with r_j >= rr that overlaps it either contains its centre (the
    centre's cell is covered by j or lists it) or its circle crosses the new circle, at a
    point of a cell that the circle meets and that lists j; none lies wholly inside it.
    This visits O(rr) cells, not O(rr**2)."""
    perx = lx if periodic else 0.0
    hx = 0.5 * lx
    hy = 0.5 * ly
    jx = int(np.floor(px / cx))
    if periodic:
        jx = jx % nx
    else:
        jx = min(max(jx, 0), nx - 1)
    jy = int(np.floor(py / cy)) % ny
    c0 = jy * nx + jx
    if hc[2 * c0] >= 0:
        return hc[2 * c0]
    j = _list_hit(hc[2 * c0 + 1], px, py, rr, x, y, r, ent, perx, hx, ly, hy, tol)
    if j >= 0:
        return j
    ix0, ix1 = _xrange(px, rr, cx, nx, periodic)
    iy0, iy1 = _yrange(py, rr, cy, ny)
    # the ring pays where the circle is several cells wide (a small one's row arithmetic
    # costs more than the few cells it saves), and needs unwrapped ranges shorter than a period
    if (ring and rr > _RING_CELLS * max(cx, cy) and iy1 - iy0 + 1 < ny
            and (not periodic or ix1 - ix0 + 1 < nx)):
        m = 1e-7  # margin (lengths are in r_min; rounding is ~1e-11 here)
        for iy in range(iy0, iy1 + 1):
            a = iy * cy - py
            b = a + cy
            near = 0.0 if a <= 0.0 <= b else min(abs(a), abs(b))
            if near > rr + m:
                continue  # the circle does not reach this row
            far = max(abs(a), abs(b))
            wo = np.sqrt(max(rr * rr - near * near, 0.0)) + m
            wi = np.sqrt(rr * rr - far * far) - m if far < rr else 0.0
            # the circle's points in the row have |x - px| in [wi, wo]
            la = max(int(np.floor((px - wo) / cx)), ix0)
            rb = min(int(np.floor((px + wo) / cx)), ix1)
            if wi <= 0.0:
                j = _row_cells(iy, la, rb, c0, px, py, rr, x, y, r, hc, ent, nx, cx, cy, ny,
                               perx, hx, ly, hy, tol)
                if j >= 0:
                    return j
                continue
            lb = min(int(np.floor((px - wi) / cx)), rb)
            ra = max(int(np.floor((px + wi) / cx)), la)
            if lb + 1 >= ra:
                lb = rb  # the two arcs' cells touch: one run
            j = _row_cells(iy, la, lb, c0, px, py, rr, x, y, r, hc, ent, nx, cx, cy, ny,
                           perx, hx, ly, hy, tol)
            if j >= 0:
                return j
            if lb < rb:
                j = _row_cells(iy, ra, rb, c0, px, py, rr, x, y, r, hc, ent, nx, cx, cy, ny,
                               perx, hx, ly, hy, tol)
                if j >= 0:
                    return j
        return -1
    for iy in range(iy0, iy1 + 1):
        j = _row_cells(iy, ix0, ix1, c0, px, py, rr, x, y, r, hc, ent, nx, cx, cy, ny, perx,
                       hx, ly, hy, tol)
        if j >= 0:
            return j
    return -1


# ----------------------------------------------------------------------------- free-region cells
def radius_guide(rad):
    """The guide table of :func:`_bucket_of` for the descending radii ``rad`` (int64).

    Bins are uniform in the binary exponent and in the top ``m`` mantissa bits of a key, a
    piecewise-linear log scale that :func:`math.frexp` computes exactly: bin
    ``b = (e - e0) 2**m + floor((2 f - 1) 2**m)`` for ``key = f 2**e``, ``f`` in [1/2, 1).
    ``gt = [m, e0, nbins, A(v_0), ..., A(v_nbins)]`` with ``A(v)`` the number of radii
    ``>= v`` at the lower edge ``v_b`` of each bin, so the answer for a key in bin b lies in
    ``[A(v_{b+1}), A(v_b)]``: a search over the few radii of one bin.  About 4 bins a radius,
    at most 2**21 bins (16 MB).
    """
    rad = np.asarray(rad, dtype=np.float64)
    n = rad.size
    if n == 0:
        return np.array([0, 0, 1, 0, 0], dtype=np.int64)
    e0 = math.frexp(float(rad[-1]))[1]
    e1 = math.frexp(float(rad[0]))[1]
    nexp = e1 - e0 + 1
    m = int(math.floor(math.log2(max(1.0, min(4.0 * n, 2.0 ** 21) / nexp))))
    m = max(0, min(m, 20))
    nb = nexp << m
    b = np.arange(nb + 1, dtype=np.int64)
    v = np.ldexp(0.5 + (b & ((1 << m) - 1)) / float(1 << (m + 1)), (e0 + (b >> m)).astype(np.int32))
    a = n - np.searchsorted(rad[::-1], v, side="left")
    return np.concatenate([np.array([m, e0, nb], dtype=np.int64), a.astype(np.int64)])


@njit(cache=True, nogil=True, _nrt=False)
def _bucket_of(key, rad, gt, k_from):
    """Smallest k >= k_from with rad[k] < key (rad descending); len(rad) if none.

    The guide table ``gt`` (:func:`radius_guide`) narrows the search to the radii of the
    key's bin; a branch-free binary search (the comparison selects the next base with a
    conditional move) finishes it."""
    nr = rad.shape[0]
    if not key > rad[nr - 1]:
        return nr  # no radius below the key (or a NaN key)
    if key > rad[0]:
        return k_from
    f, e = math.frexp(key)
    m = gt[0]
    b = ((e - gt[1]) << m) + int((2.0 * f - 1.0) * (1 << m))
    if b < 0:
        b = 0
    elif b > gt[2] - 1:
        b = gt[2] - 1
    base = gt[4 + b]  # A(v_{b+1}) <= answer <= A(v_b)
    top = gt[3 + b]
    if base < k_from:
        base = k_from
    n = top - base
    while n > 1:
        half = n >> 1
        base = base + half if rad[base + half - 1] >= key else base
        n -= half
    if n == 1 and rad[base] >= key:
        base += 1
    return base


@njit(cache=True, nogil=True, _nrt=False)
def _alive_add(c, alive, apos, nalive):
    apos[c] = nalive
    alive[nalive] = c
    return nalive + 1


@njit(cache=True, nogil=True, _nrt=False)
def _alive_remove(c, alive, apos, nalive):
    p = apos[c]
    last = alive[nalive - 1]
    alive[p] = last
    apos[last] = p
    apos[c] = -1
    return nalive - 1


@njit(cache=True, nogil=True, _nrt=False)
def _bucket_put(c, key, rad, gt, k_from, bhead, bnext, inb):
    if inb[c] or key[c] <= rad[rad.shape[0] - 1]:
        return  # already waiting, or no radius left can fit here
    b = _bucket_of(key[c], rad, gt, k_from)
    if b < rad.shape[0]:
        bnext[c] = bhead[b]
        bhead[b] = c
        inb[c] = 1


@njit(cache=True, nogil=True, inline="always")
def _far_bound(xj, x0, cx, fy, rj):
    """The single-disk bound of a cell's free radius, ``maxdist(cell, c_j) - r_j``, for the
    cell [x0, x0 + cx] of a row whose farthest |y - y_j| is fy."""
    fx = max(abs(xj - x0), abs(xj - x0 - cx))
    return np.sqrt(fx * fx + fy * fy) - rj


@njit(cache=True, nogil=True, _nrt=False)
def _kill_around(xj, yj, rj, rcur, kcur, rad, gt, key, alive, apos, nalive, bhead, bnext, inb, bbst,
                 nx, ny, cx, cy, periodic, sw, fw, scell, fstk, fst):
    """Lower the keys of the cells disk j covers once inflated by ``rcur`` (single-disk bound
    :func:`_far_bound`), kill them and forget the room proofs of the boxed cells it reaches
    (``bbst = 0``).  The room boxes of the cells it reaches but does not kill are kept: a new
    disk only shrinks a room, so they still cover it.  (The build lowers keys alone:
    :func:`_lower_keys`.)"""
    R = rj + rcur
    ix0, ix1 = _xrange(xj, R, cx, nx, periodic)
    iy0, iy1 = _yrange(yj, R, cy, ny)
    jx0 = ix0 % nx
    for iy in range(iy0, iy1 + 1):
        y0 = iy * cy
        fy = max(abs(yj - y0), abs(yj - y0 - cy))
        row = (iy % ny) * nx
        jx = jx0 - 1  # ix % nx, kept by increments (no division a cell)
        for ix in range(ix0, ix1 + 1):
            jx += 1
            if jx == nx:
                jx = 0
            u = _far_bound(xj, ix * cx, cx, fy, rj)
            c = row + jx
            if apos[c] <= -2:
                bbst[-2 - apos[c]] = 0
            if u <= rcur and u < key[c]:
                key[c] = u
                nalive = _drop_cell(c, key, rad, gt, kcur, alive, apos, nalive, bhead, bnext,
                                    inb, sw, fw, scell, fstk, fst)
    return nalive


@njit(cache=True, nogil=True, inline="always")
def _pixel_span(a0, w, h, n):
    """The first and last of the n pixels of side h whose closed extent meets [a0, a0 + w]
    (one too many where rounding leaves it unclear)."""
    p0 = int(np.floor(a0 / h))
    if p0 * h > a0:
        p0 -= 1
    p1 = int(np.ceil((a0 + w) / h)) - 1
    if (p1 + 1) * h < a0 + w:
        p1 += 1
    return max(p0, 0), min(p1, n - 1)


@njit(cache=True, nogil=True, _nrt=False)
def _cell_blocked(c, nx, cx, cy, tiles, nbx, nby, hx, hy):
    """Whether every pixel meeting grid cell c is marked by :func:`_mark_blocked`: then every
    point p of the cell lies within ``r_j + r_min - OVERLAP_TOL`` of some centre, i.e.
    ``phi(p) < r_min - OVERLAP_TOL``, and no disk of the packing's radii fits in the cell.
    (Pixels closed; one too many on a side where rounding leaves it unclear.)"""
    p0, p1 = _pixel_span((c % nx) * cx, cx, hx, nbx)
    q0, q1 = _pixel_span((c // nx) * cy, cy, hy, nby)
    ntx = nbx >> 3
    for q in range(q0, q1 + 1):
        trow = (q >> 3) * ntx
        sh = np.uint64((q & 7) << 3)
        for tcol in range(p0 >> 3, (p1 >> 3) + 1):
            a = max(p0, tcol << 3) & 7
            b = min(p1, (tcol << 3) + 7) & 7
            mask = np.uint64(((1 << (b + 1)) - 1) ^ ((1 << a) - 1)) << sh
            if (tiles[trow + tcol] & mask) != mask:
                return False
    return True


# ----------------------------------------------------------------------------- boxed cells
# A live cell is either *whole* (apos >= 0: its place in ``alive``; sampled uniformly, weight
# one cell area) or *boxed* (apos = -2 - slot: sampled from its cached room boxes, weight
# their total area, in a Fenwick tree over slots).  fst = [free slots on the stack, boxed
# cells, slots ever used, tree updates since its last rebuild].
# fw[0] (no node of the tree) bounds the rounding every node has gathered since the last
# rebuild: an update v -> v + d of a node is off by at most 2**-53 |v + d|, and every node
# holds a partial sum of weights >= 0, at most the total (fw[n], rounding aside).
_FEN_ULP = 2.0 ** -52


@njit(cache=True, nogil=True, _nrt=False)
def _fen_add(fw, s, d):
    n = fw.shape[0] - 1
    i = s + 1
    while i <= n:
        fw[i] += d
        i += i & (-i)
    fw[0] += _FEN_ULP * (abs(fw[n]) + abs(d))


@njit(cache=True, nogil=True, _nrt=False)
def _fen_find(fw, u):
    """(slot, remainder): the slot s whose weight interval [W(<s), W(<=s)) holds u; the tree
    size fw.shape[0] - 1 is a power of two (a slot >= that size: u beyond the total)."""
    n = fw.shape[0] - 1
    pos = 0
    step = n
    while step > 0:
        q = pos + step
        if q <= n and fw[q] <= u:
            pos = q
            u -= fw[q]
        step >>= 1
    return pos, u


@njit(cache=True, nogil=True, _nrt=False)
def _fen_build(fw, sw):
    """The tree afresh from the slot weights (sheds the rounding of many updates)."""
    n = sw.shape[0]
    for i in range(1, n + 1):
        fw[i] = sw[i - 1]
    for i in range(1, n + 1):
        j = i + (i & (-i))
        if j <= n:
            fw[j] += fw[i]
    # a node sums at most log2(n) + 1 partial sums: its rounding is within that many ulps
    fw[0] = (np.log2(n + 1.0) + 1.0) * _FEN_ULP * abs(fw[n])


@njit(cache=True, nogil=True, _nrt=False)
def _unbox(c, apos, sw, fw, scell, fstk, fst):
    """Take boxed cell c out of the tree (it is then neither whole nor boxed: apos = -1)."""
    s = -2 - apos[c]
    _fen_add(fw, s, -sw[s])
    sw[s] = 0.0
    scell[s] = -1
    fstk[fst[0]] = s
    fst[0] += 1
    fst[1] -= 1
    fst[3] += 1
    apos[c] = -1


@njit(cache=True, nogil=True, _nrt=False)
def _pool_compact(pool, plen, coff, apos):
    """Slide the boxes of the boxed cells to the front of the pool (dropping what other cells
    left there); returns the new length.  A segment is a header ``count << 32 | cell`` and
    the boxes, each ``depth | ix << 5 | iy << 34`` (integer position at that depth)."""
    o = 0
    dst = 0
    while o < plen:
        cnt = pool[o] >> 32
        c = pool[o] & 0xFFFFFFFF
        if apos[c] <= -2 and coff[-2 - apos[c]] == o:
            if dst != o:
                for t in range(cnt + 1):
                    pool[dst + t] = pool[o + t]
                coff[-2 - apos[c]] = dst
            dst += cnt + 1
        o += cnt + 1
    return dst


@njit(cache=True, nogil=True, _nrt=False)
def _drop_cell(c, key, rad, gt, k, alive, apos, nalive, bhead, bnext, inb, sw, fw, scell, fstk, fst):
    """Cell c (whole or boxed) has no room for the current radius: off to its bucket."""
    if apos[c] >= 0:
        nalive = _alive_remove(c, alive, apos, nalive)
    elif apos[c] <= -2:
        _unbox(c, apos, sw, fw, scell, fstk, fst)
    _bucket_put(c, key, rad, gt, k + 1, bhead, bnext, inb)
    return nalive


@njit(cache=True, nogil=True, _nrt=False)
def _rb_list(c, b, apos, rbh, rbl, ent_c, ent_n, est):
    """List boxed cell c in rb bucket b (an entry from the free list; est = [free head,
    entries used]).  An entry of bucket b is current only while c is boxed and its slot's
    rbl is b: a cell listed anew (or unboxed) leaves its old entry behind, to be dropped
    when its bucket comes."""
    sl = -2 - apos[c]
    if rbl[sl] == b:
        return
    e = est[0]
    if e >= 0:
        est[0] = ent_n[e]
    else:
        e = est[1]
        est[1] += 1
    ent_c[e] = c
    ent_n[e] = rbh[b]
    rbh[b] = e
    rbl[sl] = b


@njit(cache=True, nogil=True, _nrt=False)
def _box_cell(c, rr, k, deeper, reach, x, y, r, hc, ent, nx, ny, cx, cy,
              lx, ly, periodic, gstamp, gc, gx, gy, gr, lst, hu, hx, hy, hw, hh, hd, hs, hn,
              rad, gt, key, alive, apos, nalive, bhead, bnext, inb, rej, rbh, ent_c, ent_n, est,
              pool, pst, leafx, leafy, leafd, sx, sy, sd, ss, sn, su, sw, fw, scell, fstk, fst,
              bbst, blo, xd, coff, rbl, rbs, w4, diag0, io, slack):
    """(Re)build the room boxes of live cell c for the current radius rr (index k).

    A whole cell, or a boxed one whose room proof a disk voided (``bbst == 0``), first gets
    one from the branch and bound, or is killed with its sharp key.  Its boxes are computed
    for a radius rb a little below rr (``slack``, :data:`_CACHE_SLACK` or
    :data:`_CACHE_SLACK_TRIALS`, times the room's excess radius), so
    they cover the cell's room for every radius >= rb; the cell is listed in the rb bucket
    of the first radius below rb, where they are rebuilt.  ``deeper``: the cell's boxes
    kept failing: a fresh proof, and a level finer if the room is as large as thought.
    The room proof (bbst, blo), extra depth (xd), boxes' offset (coff), rb bucket (rbl)
    and rb (rbs) are kept by slot: only boxed cells have them.
    Returns (code, nalive): 0 killed, 1 boxed, 2 leaf buffer too small (size in io[3]),
    3 pool too small (io[4]), 4 no free slot, 5 no free rb-bucket entry; on 2-5 nothing was
    changed but the key."""
    # phi <= f* <= key[c] all over the cell (the key is an upper bound; 1e-6 covers the
    # keys set to lo, at most 2 BB_TOL below): disks whose surface stays farther than that
    # from the cell are nearest nowhere in it, so the gathering, the branch and bound's cap
    # and the room boxes need reach no farther
    if key[c] + 1e-6 < reach:
        reach = key[c] + 1e-6
    boxed = apos[c] <= -2
    if not boxed and fst[0] == 0 and fst[2] >= sw.shape[0]:
        return 4, nalive
    if est[0] < 0 and est[1] >= ent_c.shape[0]:
        return 5, nalive
    sl = -2 - apos[c] if boxed else -1
    proof = boxed and bbst[sl] != 0
    slab = not periodic
    ix = c % nx
    iy = c // nx
    g = -1
    xe = 0  # extra depth (beyond the room's size) of the boxes, kept only if they are built
    if proof and not deeper:
        lo = blo[sl]
    else:
        # a room proof; when the boxes kept failing, a fresh one too: a disk placed beyond
        # reach since the last (which keeps the proof) may still have shrunk the room
        g = _gather_cell(c, reach, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                         periodic, gstamp, gc, gx, gy, gr)
        io[0] += 1
        lo, hi = _free_radius(ix * cx, iy * cy, cx, cy, rr, reach, gx, gy, gr, g, slab, lx,
                              BB_TOL, rad, gt, k, hu, hx, hy, hw, hh, hd, hs, hn, lst)
        if hi < key[c]:
            key[c] = hi
        if lo <= rr:
            io[5] += 1
            if hi > rr and hi - lo <= 2.0 * BB_TOL:
                # undecided to BB_TOL: a room that narrow counts as none until the radius
                # falls below lo (with radii closer than BB_TOL, as at r_max = 1500 and
                # alpha = 2.8, key hi would revive the cell at every next radius)
                key[c] = lo
            return 0, _drop_cell(c, key, rad, gt, k, alive, apos, nalive, bhead, bnext, inb, sw, fw,
                                 scell, fstk, fst)
        if deeper and proof and lo - rr > 0.5 * (blo[sl] - rr):
            xe = xd[sl] + 1  # the room is as large as thought: the boxes were too coarse
    e = lo - rr
    rb = rr - slack * e if e > 0.0 else rr
    dd = _box_depth(lo - rb, diag0) + xe
    if dd > _MAXD:
        # refined to the limit and still failing: a room that narrow counts as none
        if rr < key[c]:
            key[c] = rr
        return 0, _drop_cell(c, key, rad, gt, k, alive, apos, nalive, bhead, bnext, inb, sw, fw,
                             scell, fstk, fst)
    if g < 0:
        g = _gather_cell(c, reach, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                         periodic, gstamp, gc, gx, gy, gr)
    x0 = ix * cx
    y0 = iy * cy
    cnt = _room_boxes(x0, y0, cx, cy, rb, reach, gx, gy, gr, g, slab, lx, dd,
                      leafx, leafy, leafd, 0, sx, sy, sd, ss, sn, su, lst)
    if cnt > leafx.shape[0]:
        io[3] = 2 * cnt
        return 2, nalive
    if cnt == 0:
        # every box is bounded by rb: so is the free radius
        if rb < key[c]:
            key[c] = rb
        return 0, _drop_cell(c, key, rad, gt, k, alive, apos, nalive, bhead, bnext, inb, sw, fw,
                             scell, fstk, fst)
    plen = pst[0]
    if plen + 1 + cnt > pool.shape[0]:
        plen = _pool_compact(pool, plen, coff, apos)
        pst[0] = plen
        # still full after compaction: grow by half (not double: the pool is the largest
        # work array at r_max = 1500, alpha = 2.8, and old and new live at once while it grows)
        if (3 * (plen + 1 + cnt)) // 2 > pool.shape[0]:
            io[4] = (3 * (plen + 1 + cnt)) // 2
            return 3, nalive
    io[1] += cnt
    io[2] += 1
    o = plen
    pool[o] = (cnt << 32) | c
    w = 0.0
    icx = 1.0 / cx
    icy = 1.0 / cy
    for t in range(cnt):
        d = leafd[t]
        sc = 2.0 ** d
        bxi = int(np.floor((leafx[t] - x0) * icx * sc + 0.5))
        byi = int(np.floor((leafy[t] - y0) * icy * sc + 0.5))
        pool[o + 1 + t] = d | (bxi << 5) | (byi << 34)
        w += w4[d]
    pst[0] = o + 1 + cnt
    if boxed:
        _fen_add(fw, sl, w - sw[sl])
        sw[sl] = w
    else:
        nalive = _alive_remove(c, alive, apos, nalive)
        if fst[0] > 0:
            fst[0] -= 1
            sl = fstk[fst[0]]
        else:
            sl = fst[2]
            fst[2] += 1
        scell[sl] = c
        sw[sl] = w
        _fen_add(fw, sl, w)
        apos[c] = -2 - sl
        fst[1] += 1
        rbl[sl] = -1
    fst[3] += 1
    rej[c] = 0
    bbst[sl] = 1
    blo[sl] = lo
    xd[sl] = xe
    coff[sl] = o
    rbs[sl] = rb
    b = _bucket_of(rb, rad, gt, k + 1)
    if b < rad.shape[0]:
        _rb_list(c, b, apos, rbh, rbl, ent_c, ent_n, est)
    else:
        rbl[sl] = -1
    return 1, nalive


@njit(cache=True, nogil=True, _nrt=False)
def _free_disk(k, rr, reach, state, ox, oy, orr, hc, ent, nx, ny, cx, cy,
               lx, ly, periodic, tol, gstamp, gc, gx, gy, gr, lst, hu, hx, hy, hw, hh, hd, hs, hn,
               rad, gt, key, alive, apos, nalive, bhead, bnext, inb, rej, rbh, ent_c, ent_n, est,
               pool, pst, leafx, leafy, leafd, sx, sy, sd, ss, sn, su, sw, fw, scell, fstk, fst,
               bbst, blo, xd, coff, rbl, rbs, w4, h4, diag0, io, stats, fio, tiles, nbx, nby,
               pxw, pxh, ring, att):
    """"Free", phase B: draw the position of disk k (radius rr) uniformly over where it fits.

    Revives the cells of its radius bucket, rebuilds the room boxes that no longer cover
    their rooms (rb bucket k), then samples: a whole live cell (weight one cell) or a boxed
    cell's boxes (their area), uniformly over the union, followed by the exact overlap test,
    i.e. rejection sampling from a superset of the valid region.  Cells that keep rejecting
    get a room proof and boxes (:func:`_box_cell`).  Returns (code, nalive, px, py): code 1
    placed at (px, py), 0 no room left, >= 2 a work array must grow first (then call again:
    rejection sampling keeps no memory).  fio counts trials and revivals.  No reference
    counting in here (no allocation), so nothing is incref'd in the loops.

    ``att >= 0``: "trials", the paper's rule with ``att`` trials left, uniform over the
    centre region D.  The union S sampled above covers every point where the disk fits, so
    a trial lands in S with probability q = |S| / |D| (S's measure as drawn: whole cells
    and boxes, parts outside D included) and fails surely otherwise: the failures before
    the next trial in S are geometric, counted and not drawn; that trial is drawn from S
    and fails if outside D or overlapping (then S may be refined as above, before the next
    q); code 0 once the trials run out, or at once with all of them used when no live cell
    is left.  While S is larger than D (q >= 1) the trials are drawn over D instead, and a
    failure in a whole live cell counts towards its room proof.  The tree's rounding bound
    (``fw[0]``) is kept below :data:`_Q_ROUND` of |S| by rebuilds, and a draw that lands on
    no boxed cell (rounding) is a failed trial of that measure.  fio[0] counts the trials
    used, counted or drawn (when a work array must grow too: the caller goes on with
    the rest)."""
    n = rad.shape[0]
    slab = not periodic
    slack = _CACHE_SLACK if att < 0 else _CACHE_SLACK_TRIALS
    px = 0.0
    py = 0.0
    # revive the cells whose key exceeds this radius (those whose pixels are all marked
    # are dead for good instead)
    c = bhead[k]
    bhead[k] = -1
    while c >= 0:
        fio[1] += 1
        cn = bnext[c]
        inb[c] = 0
        bnext[c] = -1
        if key[c] > rr:
            if _cell_blocked(c, nx, cx, cy, tiles, nbx, nby, pxw, pxh):
                key[c] = rad[n - 1] - OVERLAP_TOL
                io[6] += 1
            else:
                nalive = _alive_add(c, alive, apos, nalive)
                rej[c] = 0
        else:
            _bucket_put(c, key, rad, gt, k + 1, bhead, bnext, inb)
        c = cn
    if fst[3] > sw.shape[0]:
        _fen_build(fw, sw)
        fst[3] = 0
    # boxes computed for a radius above this one no longer cover their rooms: rebuild
    code = 1
    while rbh[k] >= 0:
        e = rbh[k]
        c = ent_c[e]
        rbh[k] = ent_n[e]
        ent_n[e] = est[0]
        est[0] = e
        if apos[c] > -2 or rbl[-2 - apos[c]] != k:
            continue  # left behind when c was listed anew (or unboxed)
        sl = -2 - apos[c]
        rbl[sl] = -1
        if rbs[sl] > rr:
            stats[12] += 1
            code, nalive = _box_cell(
                c, rr, k, False, reach, ox, oy, orr, hc, ent, nx, ny, cx, cy,
                lx, ly, periodic, gstamp, gc, gx, gy, gr, lst, hu, hx, hy, hw, hh, hd, hs, hn,
                rad, gt, key, alive, apos, nalive, bhead, bnext, inb, rej, rbh, ent_c, ent_n, est,
                pool, pst, leafx, leafy, leafd, sx, sy, sd, ss, sn, su, sw, fw, scell, fstk,
                fst, bbst, blo, xd, coff, rbl, rbs, w4, diag0, io, slack)
            if code >= 2:
                # back on this list (in the entry just freed): again after the growth
                _rb_list(c, k, apos, rbh, rbl, ent_c, ent_n, est)
                break
        else:
            b = _bucket_of(rbs[sl], rad, gt, k + 1)
            if b < n:
                _rb_list(c, b, apos, rbh, rbl, ent_c, ent_n, est)
    ns = sw.shape[0]
    jlast = -1
    perx = lx if periodic else 0.0
    hlx = 0.5 * lx
    hly = 0.5 * ly
    # "trials" (att >= 0): the trials of the paper's rule left to this disk, uniform over
    # the centre region D; those landing outside the cover S are sure failures, counted
    # (a geometric number) instead of drawn
    tmode = att >= 0
    used = 0
    span = lx if periodic else lx - 2.0 * rr
    off = 0.0 if periodic else rr
    dsz = span * ly
    cxy = cx * cy
    # sampling: a whole live cell (weight 1) or a boxed cell's boxes (their area),
    # uniform over the union, then the exact overlap test: rejection sampling from a
    # superset of the valid region
    while code < 2:
        nb = fst[1]
        if nalive == 0 and nb == 0:
            if tmode:
                fio[0] += att  # no room: every trial left fails
            return 0, nalive, px, py  # no room left for this radius
        wb = fw[ns] if nb > 0 else 0.0
        if wb < 0.0:
            wb = 0.0
        tot = nalive + wb  # |S| in cells
        ind = False
        if tmode:
            if used >= att or span <= 0.0:
                fio[0] += att
                return 0, nalive, px, py  # the attempts ran out
            if nb > 0 and fw[0] > _Q_ROUND * tot:
                # the tree's rounding could bias |S| (so q) by more than _Q_ROUND: rebuild
                _fen_build(fw, sw)
                fst[3] = 0
                io[7] += 1
                continue
            # q = |S| / |D|: the trials before the next one in S are sure failures,
            # geometric, P(g) = (1 - q)^g q (S changes only after a trial in S)
            q = tot * cxy / dsz
            if q < 1.0:
                g = np.log(1.0 - next_double(state)) / np.log1p(-q)
                if g >= att - used:
                    fio[0] += att
                    return 0, nalive, px, py
                used += int(g)
            else:
                ind = True  # S larger than D: a plain uniform trial over D
                io[9] += 1
            used += 1
            io[8] += 1
        if ind:
            px = off + next_double(state) * span
            py = next_double(state) * ly
            c = min(int(px / cx), nx - 1) + nx * min(int(py / cy), ny - 1)
            inbox = False
        else:
            u = next_double(state) * tot
            inbox = u >= nalive
            if not inbox:
                c = alive[min(int(u), nalive - 1)]
                ix = c % nx
                iy = c // nx
                px = (ix + next_double(state)) * cx
                py = (iy + next_double(state)) * cy
            else:
                sl, v = _fen_find(fw, u - nalive)
                if sl >= ns or scell[sl] < 0:
                    # u fell where no boxed cell is: the rounding of many updates has piled
                    # up in the tree (it can outweigh boxes of 4**-25 of a cell): rebuild,
                    # draw again ("trials": that part of the measure behind q holds no
                    # valid point, so the trial was a sure failure)
                    if not tmode:
                        fio[0] += 1
                    _fen_build(fw, sw)
                    fst[3] = 0
                    continue
                c = scell[sl]
                o = coff[sl] + 1
                t = 0
                cnt = pool[o - 1] >> 32
                acc = 0.0
                while t < cnt - 1:
                    acc += w4[pool[o + t] & 31]
                    if acc > v:
                        break
                    t += 1
                b = pool[o + t]
                sc = h4[b & 31]
                px = (c % nx + (((b >> 5) & 0x1FFFFFFF) + next_double(state)) * sc) * cx
                py = (c // nx + ((b >> 34) + next_double(state)) * sc) * cy
        if not tmode:
            fio[0] += 1
        if py >= ly:
            py -= ly
        if slab and (px < rr or px > lx - rr):
            j = -2
        elif jlast >= 0 and _hits(jlast, px, py, rr, ox, oy, orr, perx, hlx, ly, hly, tol):
            j = jlast  # the disk that rejected the last trial: most often it does again
        else:
            j = _overlap(px, py, rr, ox, oy, orr, hc, ent, nx, ny, cx, cy,
                         lx, ly, periodic, tol, ring)
            if j == -1:
                if tmode:
                    fio[0] += used
                return 1, nalive, px, py
            jlast = j
        if ind and apos[c] < 0:
            continue  # a trial over D outside the whole live cells: no cell to refine
        if rej[c] < 255:
            rej[c] += 1
        if rej[c] >= (_BOX_REJ if inbox else _BB_AFTER):
            rej[c] = 0
            code, nalive = _box_cell(
                c, rr, k, inbox, reach, ox, oy, orr, hc, ent, nx, ny, cx, cy,
                lx, ly, periodic, gstamp, gc, gx, gy, gr, lst, hu, hx, hy, hw, hh, hd, hs, hn,
                rad, gt, key, alive, apos, nalive, bhead, bnext, inb, rej, rbh, ent_c, ent_n, est,
                pool, pst, leafx, leafy, leafd, sx, sy, sd, ss, sn, su, sw, fw, scell, fstk,
                fst, bbst, blo, xd, coff, rbl, rbs, w4, diag0, io, slack)
    if tmode:
        fio[0] += used  # a work array must grow: the caller goes on with the trials left
    return code, nalive, px, py


@njit(cache=True, nogil=True, inline="always")
def _near_shift(d, period):
    """The shift (0 or +-period) that brings a point to within half a period of another,
    d being their difference (|d| < 1.5 period): :func:`image_shift` without a division."""
    if d >= 0.5 * period:
        return period
    if d < -0.5 * period:
        return -period
    return 0.0


@njit(cache=True, nogil=True, _nrt=False)
def _gather(x0, y0, w, h, reach, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
            periodic, gstamp, gcount, gx, gy, gr):
    """Disks whose surface comes within ``reach`` of the rectangle [x0, x0+w] x [y0, y0+h],
    as centres in the rectangle's frame (x0, y0 as given, not wrapped) in gx, gy, gr.  Every
    periodic image within reach is listed, so that boxes as narrow as 2 r_max stay exact.
    Returns how many (the buffers must be long enough: see the caller)."""
    xm = x0 + 0.5 * w
    ym = y0 + 0.5 * h
    ix0, ix1 = _xrange(xm, 0.5 * w + reach, cx, nx, periodic)
    iy0, iy1 = _yrange(ym, 0.5 * h + reach, cy, ny)
    nsx = 1 if periodic else 0
    m = 0
    # corner grid cells beyond reach are skipped (unless a range spans a whole period, where
    # the unwrapped positions no longer tell the distances)
    r2 = reach * reach if (iy1 - iy0 + 1 < ny and (not periodic or ix1 - ix0 + 1 < nx)) else _BIG
    jx0 = ix0 % nx
    for iy in range(iy0, iy1 + 1):
        row = (iy % ny) * nx
        gyap = max(y0 - (iy + 1) * cy, iy * cy - (y0 + h), 0.0)
        jx = jx0 - 1  # ix % nx, kept by increments (no division a cell)
        for ix in range(ix0, ix1 + 1):
            jx += 1
            if jx == nx:
                jx = 0
            gxap = max(x0 - (ix + 1) * cx, ix * cx - (x0 + w), 0.0)
            if gxap * gxap + gyap * gyap > r2:
                continue  # a corner grid cell beyond reach: a surface within reach of the
                # rectangle crosses a grid cell within reach, whose list holds its disk
            c = row + jx
            j = hc[2 * c]
            e = hc[2 * c + 1]
            while True:
                if j >= 0 and gstamp[j] != gcount:
                    gstamp[j] = gcount
                    bx = x[j] + (_near_shift(xm - x[j], lx) if periodic else 0.0)
                    by = y[j] + _near_shift(ym - y[j], ly)
                    # images other than the nearest are farther than half a period
                    kx = nsx if 0.5 * (lx - w) - r[j] < reach else 0
                    ky = 1 if 0.5 * (ly - h) - r[j] < reach else 0
                    for sxi in range(-kx, kx + 1):
                        xj = bx + sxi * lx
                        qx = min(max(xj, x0), x0 + w)
                        for syi in range(-ky, ky + 1):
                            yj = by + syi * ly
                            qy = min(max(yj, y0), y0 + h)
                            # the surface within reach: dist < reach + r (both > 0)
                            rq = reach + r[j]
                            if (qx - xj) ** 2 + (qy - yj) ** 2 < rq * rq:
                                if m < gx.shape[0]:
                                    gx[m] = xj
                                    gy[m] = yj
                                    gr[m] = r[j]
                                m += 1
                if e < 0:
                    break
                j = ent[2 * e]
                e = ent[2 * e + 1]
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _gather_cell(c, reach, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly, periodic,
                 gstamp, gc, gx, gy, gr):
    """:func:`_gather` for grid cell ``c`` under a new stamp (``gc[0] += 1``); returns how
    many disks there are.  The kernel sizes the buffers from a bound before each disk
    (:func:`_gbuffers`), so more than they hold is an internal error."""
    gc[0] += 1
    g = _gather((c % nx) * cx, (c // nx) * cy, cx, cy, reach, x, y, r, hc, ent,
                nx, ny, cx, cy, lx, ly, periodic, gstamp, gc[0], gx, gy, gr)
    if g > gx.shape[0]:
        raise RuntimeError("levyglass: the gather bound was exceeded")
    return g


@njit(cache=True, nogil=True)
def _grown(a, size, keep, fill):
    """A new array of ``size`` entries (a's dtype): a's first ``keep``, then ``fill``."""
    out = np.empty(size, dtype=a.dtype)
    out[:keep] = a[:keep]
    out[keep:] = fill
    return out


@njit(cache=True, nogil=True)
def _gbuffers(g):
    """Buffers for g gathered disks: gx, gy, gr and the disk lists of :func:`_room_boxes`."""
    return np.empty(g), np.empty(g), np.empty(g), _bb_lst(g)


@njit(cache=True, nogil=True, inline="always")
def _box_eval(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx):
    """(phi at the box centre, an upper bound of phi over the box), from disks lst[s0:s0+n]."""
    qx = bx + 0.5 * bw
    qy = by + 0.5 * bh
    v = cap
    if slab:
        v = min(v, qx, lx - qx)
    for t in range(s0, s0 + n):
        j = lst[t]
        d = np.sqrt((qx - gx[j]) ** 2 + (qy - gy[j]) ** 2) - gr[j]
        if d < v:
            v = d
    return v, _box_upper(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx)


@njit(cache=True, nogil=True, inline="always")
def _box_upper(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx):
    """The upper bound of :func:`_box_eval` alone (what :func:`_room_boxes` needs)."""
    u = cap
    if slab:
        u = min(u, bx + bw, lx - bx)
    for t in range(s0, s0 + n):
        j = lst[t]
        fx = max(abs(gx[j] - bx), abs(gx[j] - bx - bw))
        fy = max(abs(gy[j] - by), abs(gy[j] - by - bh))
        e = np.sqrt(fx * fx + fy * fy) - gr[j]
        if e < u:
            u = e
    return u


@njit(cache=True, nogil=True, inline="always")
def _disk_lower(bx, by, bw, bh, xj, yj, rj):
    """Distance from the box to the surface of disk j (negative inside): a lower bound of
    phi_j over the box."""
    qx = min(max(xj, bx), bx + bw)
    qy = min(max(yj, by), by + bh)
    return np.sqrt((qx - xj) ** 2 + (qy - yj) ** 2) - rj


@njit(cache=True, nogil=True, inline="always")
def _prune(bx, by, bw, bh, u, gx, gy, gr, lst, s0, n, dst):
    """Copy to lst[dst:] the disks of lst[s0:s0+n] that can be the nearest somewhere in the
    box: those whose lower bound ``mindist - r`` over the box does not exceed the box's upper
    bound ``u`` (any other disk is farther than some listed disk at every point of the box,
    so dropping it leaves phi unchanged there).  Returns how many."""
    k = 0
    for t in range(s0, s0 + n):
        j = lst[t]
        # _disk_lower(...) <= u without the square root (a hair of slack keeps ties)
        w = u + gr[j]
        if w < 0.0:
            continue
        qx = min(max(gx[j], bx), bx + bw) - gx[j]
        qy = min(max(gy[j], by), by + bh) - gy[j]
        if qx * qx + qy * qy <= w * w * (1.0 + 1e-12) + 1e-300:
            lst[dst + k] = j
            k += 1
    return k


@njit(cache=True, nogil=True, inline="always")
def _lower(bx, by, bw, bh, gx, gy, gr, lst, s0, n, slab, lx):
    """A lower bound of phi over the box (disks lst[s0:s0+n] and the slab walls)."""
    v = _BIG
    if slab:
        v = min(bx, lx - bx - bw)
    for t in range(s0, s0 + n):
        j = lst[t]
        lb = _disk_lower(bx, by, bw, bh, gx[j], gy[j], gr[j])
        if lb < v:
            v = lb
    return v


#: Most boxes of the finest depth that :func:`_room_close` tests (a room wider: refine).
_CLOSE_MAX = 64
_MAXD = 29  # (boxes are stored as integer positions at their depth: 29 bits each)
#: Frames of the depth-first stacks (at most 3 pending siblings a level, plus the root).
_NFRAME = 3 * _MAXD + 8


@njit(cache=True, nogil=True, inline="always")
def _box_depth(e, diag0):
    """Quadtree depth of room boxes for a room of excess radius e in a cell of diagonal
    diag0: boxes of about e across (8 levels when the excess is unknown, e <= 0)."""
    if e <= 0.0:
        return 8
    if 2.0 * e >= diag0:
        return 0
    return int(np.ceil(np.log2(diag0 / (2.0 * e))))


@njit(cache=True, nogil=True)
def _bb_lst(gcap):
    """Disk-list buffer of :func:`_room_boxes` for up to gcap disks
    (at most four live lists a level of the depth-first search, plus the root's two)."""
    return np.empty((4 * _MAXD + 4) * gcap, dtype=np.int32)


@njit(cache=True, nogil=True, inline="always")
def _outside(px, py, gx, gy, gr, lst, s0, n, rb, j1, j2):
    """Whether (px, py) lies outside (or, to rounding, on) every circle of radius gr + rb
    around the disks lst[s0:s0+n] other than the lst indices j1 and j2 (the circles it was
    computed on)."""
    for t in range(s0, s0 + n):
        if t == j1 or t == j2:
            continue
        j = lst[t]
        R = gr[j] + rb
        if R > 0.0:
            dx = px - gx[j]
            dy = py - gy[j]
            if dx * dx + dy * dy < R * R * (1.0 - 1e-12):
                return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _bounds_with(xa, xb, ya, yb, px, py):
    """The bounds [xa, xb] x [ya, yb] grown to hold (px, py)."""
    return min(xa, px), max(xb, px), min(ya, py), max(yb, py)


@njit(cache=True, nogil=True, _nrt=False)
def _room_close(bx, by, bw, bh, rb, gx, gy, gr, lst, s0, n, x0, y0, w, h, d, dmax, ox, oy, od,
                nout):
    """Room boxes of the box (depth d of the rectangle x0, y0, w, h) where only the disks
    lst[s0:s0+n] (n <= 3) can be nearest and no wall comes within reach, in closed form.

    The room {phi > rb} there is the box minus the disks inflated by rb.  Its boundary is made
    of box edges and circle arcs that it lies outside of, and such an arc's inner points are
    never extreme in x or y (the region goes on beyond them), so its bounding box is that of
    its vertices: box corners outside every circle, crossings of an edge and a circle, and
    crossings of two circles, outside the others.  The boxes of depth dmax that meet that
    bounding box and whose upper bound exceeds rb are appended, as :func:`_room_boxes`
    would (it would also keep boxes outside it that its bounds cannot rule out, and merge
    boxes wholly in the room); returns the new count.  Returns -1, and appends nothing,
    when more than :data:`_CLOSE_MAX` such boxes meet the bounds (the caller refines).
    Vertices on a circle to rounding (1e-12 of its radius squared) count as outside, and
    the bounds get a margin: rounding can only enlarge the cover."""
    big = _BIG
    xa = big
    xb = -big
    ya = big
    yb = -big
    # corners
    for q in range(4):
        px = bx + bw * (q & 1)
        py = by + bh * (q >> 1)
        if _outside(px, py, gx, gy, gr, lst, s0, n, rb, -1, -1):
            xa, xb, ya, yb = _bounds_with(xa, xb, ya, yb, px, py)
    # an edge and a circle
    for t in range(s0, s0 + n):
        j = lst[t]
        R = gr[j] + rb
        if R <= 0.0:
            continue
        for ed in range(4):
            horiz = ed < 2  # edges y = const (0, 1) or x = const (2, 3)
            fv = by + bh * ed if horiz else bx + bw * (ed - 2)
            e2 = R * R - (fv - (gy[j] if horiz else gx[j])) ** 2
            if e2 < 0.0:
                continue
            sq = np.sqrt(e2)
            a0 = bx if horiz else by
            a1 = a0 + (bw if horiz else bh)
            for sg in range(2):
                v = (gx[j] if horiz else gy[j]) + (sq if sg == 0 else -sq)
                px = v if horiz else fv
                py = fv if horiz else v
                if a0 <= v <= a1 and _outside(px, py, gx, gy, gr, lst, s0, n, rb, t, -1):
                    xa, xb, ya, yb = _bounds_with(xa, xb, ya, yb, px, py)
    # two circles
    for t1 in range(s0, s0 + n):
        j1 = lst[t1]
        R1 = gr[j1] + rb
        for t2 in range(t1 + 1, s0 + n):
            j2 = lst[t2]
            R2 = gr[j2] + rb
            if R1 <= 0.0 or R2 <= 0.0:
                continue
            dx = gx[j2] - gx[j1]
            dy = gy[j2] - gy[j1]
            dd = dx * dx + dy * dy
            if dd <= 0.0:
                continue
            dl = np.sqrt(dd)
            if dl > R1 + R2 or dl < abs(R1 - R2):
                continue
            a = (R1 * R1 - R2 * R2 + dd) / (2.0 * dl)
            h2 = R1 * R1 - a * a
            hh = np.sqrt(h2) if h2 > 0.0 else 0.0
            mx = gx[j1] + a * dx / dl
            my = gy[j1] + a * dy / dl
            for sg in range(2):
                sgn = 1.0 if sg == 0 else -1.0
                px = mx - sgn * hh * dy / dl
                py = my + sgn * hh * dx / dl
                if (bx <= px <= bx + bw and by <= py <= by + bh
                        and _outside(px, py, gx, gy, gr, lst, s0, n, rb, t1, t2)):
                    xa, xb, ya, yb = _bounds_with(xa, xb, ya, yb, px, py)
    if xa > xb:
        return nout  # no vertex: no room (a room has one on each of its pieces' boundary)
    # a margin for the rounding of the vertices, then the boxes of depth D over the bounds
    mg = 1e-9 * (bw + bh) + 4e-16 * (abs(bx) + abs(by) + bw + bh)
    xa = max(xa - mg, bx)
    xb = min(xb + mg, bx + bw)
    ya = max(ya - mg, by)
    yb = min(yb + mg, by + bh)
    D = dmax
    sc = 2.0 ** D
    iw = w / sc
    ih = h / sc
    # the box's own range at depth D (dyadic positions: integers)
    ib0 = int(np.floor((bx - x0) / w * sc + 0.5))
    jb0 = int(np.floor((by - y0) / h * sc + 0.5))
    span = 1 << (D - d)
    i0 = max(int(np.floor((xa - x0) / iw)), ib0)
    i1 = min(int(np.floor((xb - x0) / iw)), ib0 + span - 1)
    j0 = max(int(np.floor((ya - y0) / ih)), jb0)
    j1 = min(int(np.floor((yb - y0) / ih)), jb0 + span - 1)
    if (i1 - i0 + 1) * (j1 - j0 + 1) > _CLOSE_MAX:
        return -1
    for jy in range(j0, j1 + 1):
        qy = y0 + jy * ih
        for ix in range(i0, i1 + 1):
            qx = x0 + ix * iw
            if _box_upper(qx, qy, iw, ih, _BIG, gx, gy, gr, lst, s0, n, False, 0.0) <= rb:
                continue
            if nout < ox.shape[0]:
                ox[nout] = qx
                oy[nout] = qy
                od[nout] = D
            nout += 1
    return nout


@njit(cache=True, nogil=True, _nrt=False)
def _room_boxes(x0, y0, w, h, rr, cap, gx, gy, gr, m, slab, lx, dmax, ox, oy, od, nout,
                sx, sy, sd, ss, sn, su, lst):
    """Sub-boxes of the rectangle that may hold centres with phi > rr: every box of depth
    ``dmax`` (side 2**-dmax of the rectangle's) whose upper bound exceeds rr, or a coarser box
    whose lower bound already does (all of it is room).  Their union contains the whole
    room.  Appends (x, y, depth) to ox, oy, od from index ``nout`` while there is space and
    returns the new count (which may exceed the space: then call again with larger arrays)."""
    for t in range(m):
        lst[t] = t
    root = _box_upper(x0, y0, w, h, cap, gx, gy, gr, lst, 0, m, slab, lx)
    if root <= rr:
        return nout
    n0 = _prune(x0, y0, w, h, root, gx, gy, gr, lst, 0, m, m)
    sx[0] = x0
    sy[0] = y0
    sd[0] = 0
    ss[0] = m
    sn[0] = n0
    top = 1
    while top > 0:
        top -= 1
        bx = sx[top]
        by = sy[top]
        d = sd[top]
        s0 = ss[top]
        n = sn[top]
        sc = 0.5 ** d
        bw = w * sc
        bh = h * sc
        if d >= dmax or _lower(bx, by, bw, bh, gx, gy, gr, lst, s0, n, slab, lx) > rr:
            if nout < ox.shape[0]:
                ox[nout] = bx
                oy[nout] = by
                od[nout] = d
            nout += 1
            continue
        ltop = s0 + n
        bw *= 0.5
        bh *= 0.5
        for q in range(4):
            cxq = bx + bw * (q & 1)
            cyq = by + bh * (q >> 1)
            uq = _box_upper(cxq, cyq, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx)
            if uq <= rr:
                continue
            if d + 1 >= dmax or top >= _NFRAME:
                # a box of the finest depth (or out of frames, which cannot happen for
                # dmax <= _MAXD): kept whole, no need to prune its list
                if nout < ox.shape[0]:
                    ox[nout] = cxq
                    oy[nout] = cyq
                    od[nout] = d + 1
                nout += 1
                continue
            k = _prune(cxq, cyq, bw, bh, uq, gx, gy, gr, lst, s0, n, ltop)
            if (1 <= k <= 3 and dmax - d >= 4
                    and (not slab or min(cxq, lx - cxq - bw) >= uq)):
                # at most three disks shape the room here, far from the walls, and a deep
                # descent remains: cover the room's bounding box in closed form
                nb = _room_close(cxq, cyq, bw, bh, rr, gx, gy, gr, lst, ltop, k, x0, y0, w, h,
                                 d + 1, dmax, ox, oy, od, nout)
                if nb >= 0:
                    nout = nb
                    continue
            sx[top] = cxq
            sy[top] = cyq
            sd[top] = d + 1
            ss[top] = ltop
            sn[top] = k
            top += 1
            ltop += k
    return nout


@njit(cache=True, nogil=True, inline="always")
def _heap_copy(hu, hx, hy, hw, hh, hd, hs, hn, i, j):
    """Entry j of the heap's arrays to slot i."""
    hu[i] = hu[j]
    hx[i] = hx[j]
    hy[i] = hy[j]
    hw[i] = hw[j]
    hh[i] = hh[j]
    hd[i] = hd[j]
    hs[i] = hs[j]
    hn[i] = hn[j]


@njit(cache=True, nogil=True, _nrt=False)
def _heap_push(hu, hx, hy, hw, hh, hd, hs, hn, size, u, bx, by, bw, bh, bd, bs, bn):
    """Add a box (bound u; origin, size, depth, disk list bs:bs+bn) to the max-heap."""
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if hu[p] >= u:
            break
        _heap_copy(hu, hx, hy, hw, hh, hd, hs, hn, i, p)
        i = p
    hu[i] = u
    hx[i] = bx
    hy[i] = by
    hw[i] = bw
    hh[i] = bh
    hd[i] = bd
    hs[i] = bs
    hn[i] = bn
    return size + 1


@njit(cache=True, nogil=True, _nrt=False)
def _heap_pop(hu, hx, hy, hw, hh, hd, hs, hn, size):
    """Drop the top of the max-heap (read it first); returns the new size."""
    size -= 1
    u = hu[size]
    i = 0
    while True:
        lft = 2 * i + 1
        if lft >= size:
            break
        c = lft
        if lft + 1 < size and hu[lft + 1] > hu[lft]:
            c = lft + 1
        if u >= hu[c]:
            break
        _heap_copy(hu, hx, hy, hw, hh, hd, hs, hn, i, c)
        i = c
    _heap_copy(hu, hx, hy, hw, hh, hd, hs, hn, i, size)
    return size


@njit(cache=True, nogil=True, inline="always")
def _phi_list(px, py, gx, gy, gr, lst, s0, n):
    """min over disks lst[s0:s0+n] of the distance from (px, py) to the disk's surface."""
    v = _BIG
    for t in range(s0, s0 + n):
        j = lst[t]
        d = np.sqrt((px - gx[j]) ** 2 + (py - gy[j]) ** 2) - gr[j]
        if d < v:
            v = d
    return v


@njit(cache=True, nogil=True, inline="always")
def _quad_roots(a, b, c):
    """(count, t1, t2): the real roots of a t^2 + b t + c = 0 by the cancellation-free
    formula; a negligible leading coefficient is solved as linear."""
    if abs(a) > 1e-14 * (abs(b) + abs(c)) and a != 0.0:
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return 0, 0.0, 0.0
        w = -0.5 * (b + np.sqrt(disc) if b >= 0.0 else b - np.sqrt(disc))
        if w == 0.0:
            return 1, 0.0, 0.0
        return 2, w / a, c / w
    if b != 0.0:
        return 1, -c / b, 0.0
    return 0, 0.0, 0.0


@njit(cache=True, nogil=True, _nrt=False)
def _exact_max(bx, by, bw, bh, gx, gy, gr, lst, s0, n, thr):
    """The maximum over the box of phi = min_j (|p - c_j| - r_j), j in lst[s0:s0+n], n = 2 or
    3 (no walls, no cap), when it exceeds ``thr``; otherwise a value <= thr (phi at a point
    of the box); or -_BIG when a degenerate case makes it unsafe (then refine).

    phi restricted to a line is a minimum of convex functions, so on an edge its maximum
    is at an end or where two of them cross; inside the box a local maximum needs three
    equal terms (an Apollonius point: with two, the gradients would have to be opposite,
    which is a saddle).  Every candidate is computed in closed form, polished by Newton
    steps on the well-conditioned equations, clamped into the box and evaluated there:
    the result is phi at a point of the box (a lower bound) and, up to rounding, f*.
    An edge is skipped when no point of it can beat ``thr`` or the best so far: phi <= d_l
    everywhere and d_l is largest at an end of the edge (convex along a line), so the edge's
    maximum is at most min_l max(d_l(end0), d_l(end1)); the Apollonius point likewise with
    the box's corners."""
    best = -_BIG
    # corners
    for q in range(4):
        v = _phi_list(bx + bw * (q & 1), by + bh * (q >> 1), gx, gy, gr, lst, s0, n)
        if v > best:
            best = v
    # crossings of two terms on the four edges
    for ed in range(4):
        if ed == 0:
            p0x, p0y, dx, dy = bx, by, bw, 0.0
        elif ed == 1:
            p0x, p0y, dx, dy = bx, by + bh, bw, 0.0
        elif ed == 2:
            p0x, p0y, dx, dy = bx, by, 0.0, bh
        else:
            p0x, p0y, dx, dy = bx + bw, by, 0.0, bh
        a2 = dx * dx + dy * dy
        ue = _BIG
        for ia in range(s0, s0 + n):
            i = lst[ia]
            d0 = (p0x - gx[i]) ** 2 + (p0y - gy[i]) ** 2
            d1 = (p0x + dx - gx[i]) ** 2 + (p0y + dy - gy[i]) ** 2
            ue = min(ue, np.sqrt(max(d0, d1)) - gr[i])
        if ue <= max(best, thr):
            continue
        for ia in range(s0, s0 + n):
            i = lst[ia]
            ax = p0x - gx[i]
            ay = p0y - gy[i]
            a1 = 2.0 * (dx * ax + dy * ay)
            a0 = ax * ax + ay * ay
            for jb in range(ia + 1, s0 + n):
                j = lst[jb]
                ex = p0x - gx[j]
                ey = p0y - gy[j]
                b1 = 2.0 * (dx * ex + dy * ey)
                b0 = ex * ex + ey * ey
                dl = gr[i] - gr[j]
                m = a1 - b1
                qq = a0 - b0 - dl * dl
                c2 = m * m - 4.0 * dl * dl * a2
                c1 = 2.0 * m * qq - 4.0 * dl * dl * b1
                c0 = qq * qq - 4.0 * dl * dl * b0
                nr, t1, t2 = _quad_roots(c2, c1, c0)
                for rt in range(nr):
                    t = t1 if rt == 0 else t2
                    if not (t > -0.5 and t < 1.5):
                        continue
                    # Newton on g(t) = |p - c_i| - |p - c_j| - (r_i - r_j)
                    for _ in range(3):
                        sa = np.sqrt(max(a2 * t * t + a1 * t + a0, 1e-300))
                        sb = np.sqrt(max(a2 * t * t + b1 * t + b0, 1e-300))
                        gv = sa - sb - dl
                        if abs(gv) <= 4e-16 * (sa + sb):
                            break  # converged to rounding (the closed form often is)
                        gd = (2.0 * a2 * t + a1) / (2.0 * sa) - (2.0 * a2 * t + b1) / (2.0 * sb)
                        if gd == 0.0:
                            break
                        t -= gv / gd
                    if t < 0.0:
                        t = 0.0
                    elif t > 1.0:
                        t = 1.0
                    v = _phi_list(p0x + t * dx, p0y + t * dy, gx, gy, gr, lst, s0, n)
                    if v > best:
                        best = v
    if n == 3:
        if _box_upper(bx, by, bw, bh, _BIG, gx, gy, gr, lst, s0, n, False, 0.0) <= max(best, thr):
            return best
        i1 = lst[s0]
        i2 = lst[s0 + 1]
        i3 = lst[s0 + 2]
        ux = gx[i2] - gx[i1]
        uy = gy[i2] - gy[i1]
        vx = gx[i3] - gx[i1]
        vy = gy[i3] - gy[i1]
        det = 4.0 * (ux * vy - uy * vx)
        if abs(det) <= 1e-9 * 4.0 * (ux * ux + uy * uy + vx * vx + vy * vy):
            return -_BIG  # nearly collinear centres: refine instead
        r1 = gr[i1]
        # 2 (c_i - c_1) . p' = |c_i - c_1|^2 + r1^2 - ri^2 + 2 rho (r1 - ri)   (p' = p - c_1)
        u1 = ux * ux + uy * uy + r1 * r1 - gr[i2] * gr[i2]
        u2 = vx * vx + vy * vy + r1 * r1 - gr[i3] * gr[i3]
        w1 = 2.0 * (r1 - gr[i2])
        w2 = 2.0 * (r1 - gr[i3])
        # p' = P + rho Q
        pxx = (2.0 * vy * u1 - 2.0 * uy * u2) / det
        pyy = (-2.0 * vx * u1 + 2.0 * ux * u2) / det
        qxx = (2.0 * vy * w1 - 2.0 * uy * w2) / det
        qyy = (-2.0 * vx * w1 + 2.0 * ux * w2) / det
        e2 = qxx * qxx + qyy * qyy - 1.0
        e1 = 2.0 * (pxx * qxx + pyy * qyy - r1)
        e0 = pxx * pxx + pyy * pyy - r1 * r1
        nr, s1, s2 = _quad_roots(e2, e1, e0)
        for rt in range(nr):
            rho = s1 if rt == 0 else s2
            qx = gx[i1] + pxx + rho * qxx
            qy = gy[i1] + pyy + rho * qyy
            if not (qx > bx - bw and qx < bx + 2.0 * bw and qy > by - bh and qy < by + 2.0 * bh):
                continue
            # Newton on |p - c_i| - r_i - rho = 0, i = 1..3 (unknowns p, rho)
            for _ in range(3):
                d1x = qx - gx[i1]
                d1y = qy - gy[i1]
                d2x = qx - gx[i2]
                d2y = qy - gy[i2]
                d3x = qx - gx[i3]
                d3y = qy - gy[i3]
                n1 = np.sqrt(d1x * d1x + d1y * d1y)
                n2 = np.sqrt(d2x * d2x + d2y * d2y)
                n3 = np.sqrt(d3x * d3x + d3y * d3y)
                if n1 == 0.0 or n2 == 0.0 or n3 == 0.0:
                    break
                # eliminate rho: f_a = (n1 - r1) - (n2 - r2), f_b = (n1 - r1) - (n3 - r3)
                fa = n1 - r1 - n2 + gr[i2]
                fb = n1 - r1 - n3 + gr[i3]
                if max(abs(fa), abs(fb)) <= 4e-16 * (n1 + n2 + n3):
                    break  # converged to rounding
                jax = d1x / n1 - d2x / n2
                jay = d1y / n1 - d2y / n2
                jbx = d1x / n1 - d3x / n3
                jby = d1y / n1 - d3y / n3
                dj = jax * jby - jay * jbx
                if dj == 0.0:
                    break
                qx -= (fa * jby - fb * jay) / dj
                qy -= (-fa * jbx + fb * jax) / dj
            qx = min(max(qx, bx), bx + bw)
            qy = min(max(qy, by), by + bh)
            v = _phi_list(qx, qy, gx, gy, gr, lst, s0, n)
            if v > best:
                best = v
    return best


@njit(cache=True, nogil=True, _nrt=False)
def _free_radius(x0, y0, w, h, rcur, cap, gx, gy, gr, m, slab, lx, tol, rad, gt, kcur, hu, hx, hy,
                 hw, hh, hd, hs, hn, bl):
    """Best-first branch and bound for f* = max over the rectangle of min(phi, cap).

    Returns (lo, hi): lo = phi at a point of the rectangle and hi >= f*.  The search stops
    as soon as the answer is as sharp as its use needs:

    * ``hi - lo <= tol`` (always enough);
    * room (lo > rcur): once hi - lo <= (lo - rcur) / 4, so that lo - rcur, the room's
      excess radius that sizes the sampling boxes, is known to 25 %;
    * no room (hi <= rcur): once no radius still to come (``rad[kcur+1:]``, descending)
      lies in [lo, hi): the key hi then revives the cell at exactly the radius lo would,
      so a sharper bound would change nothing (and never before hi <= rcur).

    Every box carries the list of the disks that can be nearest somewhere in it (pruned
    from its parent's, :func:`_prune`), in ``bl`` (append-only; when it is full a child
    shares its parent's list).  hu ... hn are the heap's work arrays; ``bl`` must hold at
    least ``m`` entries (both allocated once by the caller)."""
    maxd = 40
    hcap = hu.shape[0]
    nr = rad.shape[0]
    nb = bl.shape[0]
    for t in range(m):
        bl[t] = t
    best, root = _box_eval(x0, y0, w, h, cap, gx, gy, gr, bl, 0, m, slab, lx)
    ltop = m
    n0 = m
    if ltop + m <= nb:
        n0 = _prune(x0, y0, w, h, root, gx, gy, gr, bl, 0, m, ltop)
    s00 = ltop if ltop + m <= nb else 0
    ltop += n0 if s00 > 0 else 0
    # thr: stop once every bound is <= thr (see the docstring); recomputed when best improves
    thr = -_BIG
    if best <= rcur:
        b = _bucket_of(best, rad, gt, kcur + 1)
        thr = rad[b - 1] if b - 1 >= kcur + 1 else rcur
    deep = -_BIG
    size = _heap_push(hu, hx, hy, hw, hh, hd, hs, hn, 0, root, x0, y0, w, h, 0, s00, n0)
    while size > 0:
        u = hu[0]
        if u <= best + tol or u <= thr:
            break
        if best > rcur and u - best <= 0.25 * (best - rcur):
            break
        if size + 4 > hcap:
            break
        bx = hx[0]
        by = hy[0]
        bw = hw[0]
        bh = hh[0]
        bd = hd[0]
        s0 = hs[0]
        n = hn[0]
        size = _heap_pop(hu, hx, hy, hw, hh, hd, hs, hn, size)
        if bd >= maxd:
            if u > deep:
                deep = u
            continue
        hw2 = 0.5 * bw
        hh2 = 0.5 * bh
        improved = False
        for q in range(4):
            cxq = bx + hw2 * (q & 1)
            cyq = by + hh2 * (q >> 1)
            v, uq = _box_eval(cxq, cyq, hw2, hh2, cap, gx, gy, gr, bl, s0, n, slab, lx)
            if v > best:
                best = v
                improved = True
            if uq > best + tol:
                if ltop + n <= nb:
                    k = _prune(cxq, cyq, hw2, hh2, uq, gx, gy, gr, bl, s0, n, ltop)
                    if (k >= 1 and k <= 3 and uq <= cap
                            and (not slab or min(cxq, lx - cxq - hw2) >= uq)):
                        # at most three disks can be nearest in the box and no wall comes
                        # closer: its maximum of phi in closed form
                        if k == 1:
                            # phi is the one disk's distance, largest at the farthest
                            # corner, where it equals uq (the same formula as _box_eval's)
                            j = bl[ltop]
                            fx = max(abs(gx[j] - cxq), abs(gx[j] - cxq - hw2))
                            fy = max(abs(gy[j] - cyq), abs(gy[j] - cyq - hh2))
                            ex = uq if np.sqrt(fx * fx + fy * fy) - gr[j] == uq else -_BIG
                        else:
                            ex = _exact_max(cxq, cyq, hw2, hh2, gx, gy, gr, bl, ltop, k, best)
                        if ex > -_BIG:
                            if ex > best:
                                best = ex
                                improved = True
                            continue
                    size = _heap_push(hu, hx, hy, hw, hh, hd, hs, hn, size, uq, cxq, cyq, hw2, hh2,
                                      bd + 1, ltop, k)
                    ltop += k
                else:
                    size = _heap_push(hu, hx, hy, hw, hh, hd, hs, hn, size, uq, cxq, cyq, hw2, hh2,
                                      bd + 1, s0, n)
        if improved:
            if best > rcur:
                thr = -_BIG
            elif kcur + 1 < nr:
                b = _bucket_of(best, rad, gt, kcur + 1)
                thr = rad[b - 1] if b - 1 >= kcur + 1 else rcur
    hi = best + tol
    if size > 0 and hu[0] > hi:
        hi = hu[0]
    if deep > hi:
        hi = deep
    if hi > root:
        hi = root
    if hi < best:
        hi = best
    return best, hi


# ----------------------------------------------------------------------------- close / roll
@njit(cache=True, nogil=True, _nrt=False)
def _nearest(px, py, rr, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly, periodic):
    """(j, gap) of the disk whose surface is nearest to the disk (px, py, rr), or (-1, inf)."""
    perx = lx if periodic else 0.0
    w = 2.0 * max(cx, cy) + rr
    lim = 2.0 * max(lx, ly) + rr
    best = _BIG
    bj = -1
    while True:
        ix0, ix1 = _xrange(px, w, cx, nx, periodic)
        iy0, iy1 = _yrange(py, w, cy, ny)
        for iy in range(iy0, iy1 + 1):
            wy = iy % ny
            for ix in range(ix0, ix1 + 1):
                c = wy * nx + (ix % nx)
                j = hc[2 * c]
                e = hc[2 * c + 1]
                while True:
                    if j >= 0:
                        dx = x[j] + image_shift(x[j], px, perx) - px
                        dy = y[j] + image_shift(y[j], py, ly) - py
                        d = np.sqrt(dx * dx + dy * dy) - r[j]
                        if d < best:
                            best = d
                            bj = j
                    if e < 0:
                        break
                    j = ent[2 * e]
                    e = ent[2 * e + 1]
        if bj >= 0 and best <= w:
            break
        if w > lim:
            break
        w *= 2.0
    return bj, best - rr


@njit(cache=True, nogil=True, _nrt=False)
def _move_close(px, py, rr, eps, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                periodic, tol):
    """Move toward the nearest neighbour to gap ``eps``; returns (qx, qy, nb) where nb is
    the disk now at gap ``eps`` (or the nearest one when no move was needed), -1 if none."""
    perx = lx if periodic else 0.0
    j, gap = _nearest(px, py, rr, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly, periodic)
    if j < 0:
        return px, py, -1
    if gap <= eps:
        return px, py, j
    dxj = x[j] + image_shift(x[j], px, perx) - px
    dyj = y[j] + image_shift(y[j], py, ly) - py
    dj = np.sqrt(dxj * dxj + dyj * dyj)
    ux = dxj / dj
    uy = dyj / dj
    s = gap - eps
    tbest = s
    blk = j
    # disks in the swept region (segment p -> p + s u, inflated by rr + eps)
    ex = 0.5 * s * abs(ux) + rr + eps + 1e-9
    ey = 0.5 * s * abs(uy) + rr + eps + 1e-9
    mx = px + 0.5 * s * ux
    my = py + 0.5 * s * uy
    ix0, ix1 = _xrange(mx, ex, cx, nx, periodic)
    iy0, iy1 = _yrange(my, ey, cy, ny)
    for iy in range(iy0, iy1 + 1):
        wy = iy % ny
        for ix in range(ix0, ix1 + 1):
            c = wy * nx + (ix % nx)
            k = hc[2 * c]
            e = hc[2 * c + 1]
            while True:
                if k >= 0 and k != j:
                    dx = x[k] + image_shift(x[k], mx, perx) - px
                    dy = y[k] + image_shift(y[k], my, ly) - py
                    R = rr + r[k] + eps
                    b = ux * dx + uy * dy
                    c2 = dx * dx + dy * dy - R * R
                    t = _BIG
                    if c2 <= 0.0:
                        if b > 0.0:
                            t = 0.0
                    elif b > 0.0:
                        disc = b * b - c2
                        if disc >= 0.0:
                            t = c2 / (b + np.sqrt(disc))
                    if t < tbest:
                        tbest = t
                        blk = k
                if e < 0:
                    break
                k = ent[2 * e]
                e = ent[2 * e + 1]
    if tbest <= 0.0:
        return px, py, blk
    qx = px + tbest * ux
    qy = py + tbest * uy
    # exact gap eps to the disk that stopped us, relative to its centre
    bx = x[blk] + image_shift(x[blk], qx, perx)
    by = y[blk] + image_shift(y[blk], qy, ly)
    vx = qx - bx
    vy = qy - by
    vn = np.sqrt(vx * vx + vy * vy)
    R = rr + r[blk] + eps
    qx = bx + R * (vx / vn)
    qy = by + R * (vy / vn)
    return qx, qy, blk


@njit(cache=True, nogil=True, inline="always")
def _entry(phi_c, a, th0, sig):
    """Angle travelled (direction sig) from th0 to the start of the arc (phi_c - a, phi_c + a)."""
    two_pi = 2.0 * np.pi
    start = phi_c - sig * a
    d = sig * (start - th0)
    d = d - two_pi * np.floor(d / two_pi)
    return d


@njit(cache=True, nogil=True, _nrt=False)
def _roll(qx, qy, rr, eps, nb, sig, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
          periodic, tol):
    """Roll the disk (qx, qy, rr) around disk ``nb`` (direction sig = +-1), keeping its
    distance to nb's centre, until within ``eps`` of another disk or a wall."""
    perx = lx if periodic else 0.0
    bx = x[nb] + image_shift(x[nb], qx, perx)
    by = y[nb] + image_shift(y[nb], qy, ly)
    vx = qx - bx
    vy = qy - by
    rho = np.sqrt(vx * vx + vy * vy)
    th0 = np.arctan2(vy, vx)
    two_pi = 2.0 * np.pi
    slack = 1e-9
    # already within eps of a second disk or a wall?
    j2, g2 = _nearest_excluding(qx, qy, rr, nb, eps, x, y, r, hc, ent, nx, ny,
                                cx, cy, lx, ly, periodic)
    if j2 >= 0:
        return qx, qy
    if not periodic and (qx - rr <= eps * (1 + slack) or lx - qx - rr <= eps * (1 + slack)):
        return qx, qy
    best = two_pi
    if not periodic:
        # left wall: bx + rho cos th <= rr + eps ; right: bx + rho cos th >= lx - rr - eps
        cl = (rr + eps - bx) / rho
        if cl > -1.0:
            if cl >= 1.0:
                return qx, qy
            a = np.pi - np.arccos(cl)
            d = _entry(np.pi, a, th0, sig)
            if d < best:
                best = d
        cr = (lx - rr - eps - bx) / rho
        if cr < 1.0:
            if cr <= -1.0:
                return qx, qy
            a = np.arccos(cr)
            d = _entry(0.0, a, th0, sig)
            if d < best:
                best = d
    # walk the circle of centres in chunks
    chunk_len = 4.0 * max(rr + eps, max(cx, cy))
    dth = min(two_pi, chunk_len / rho)
    done = 0.0
    while done < best and done < two_pi:
        tm = th0 + sig * (done + 0.5 * dth)
        mx = bx + rho * np.cos(tm)
        my = by + rho * np.sin(tm)
        ext = rho * 0.5 * dth + rr + eps + 1e-9
        ix0, ix1 = _xrange(mx, ext, cx, nx, periodic)
        iy0, iy1 = _yrange(my, ext, cy, ny)
        for iy in range(iy0, iy1 + 1):
            wy = iy % ny
            for ix in range(ix0, ix1 + 1):
                c = wy * nx + (ix % nx)
                k = hc[2 * c]
                e = hc[2 * c + 1]
                while True:
                    if k >= 0 and k != nb:
                        dx = x[k] + image_shift(x[k], mx, perx) - bx
                        dy = y[k] + image_shift(y[k], my, ly) - by
                        D = np.sqrt(dx * dx + dy * dy)
                        R = rr + r[k] + eps
                        if D > 0.0:
                            cv = (rho * rho + D * D - R * R) / (2.0 * rho * D)
                            if cv < 1.0 and cv > -1.0:
                                a = np.arccos(cv)
                                d = _entry(np.arctan2(dy, dx), a, th0, sig)
                                if d < best:
                                    best = d
                    if e < 0:
                        break
                    k = ent[2 * e]
                    e = ent[2 * e + 1]
        done += dth
    if best >= two_pi:
        return qx, qy
    th = th0 + sig * best
    nqx = bx + rho * np.cos(th)
    nqy = by + rho * np.sin(th)
    return nqx, nqy


@njit(cache=True, nogil=True, _nrt=False)
def _nearest_excluding(px, py, rr, nb, eps, x, y, r, hc, ent, nx, ny, cx, cy,
                       lx, ly, periodic):
    """A disk other than nb within gap ``eps`` (1e-9 slack) of the disk (px, py, rr), or -1."""
    perx = lx if periodic else 0.0
    reach = rr + eps * (1.0 + 1e-9) + 1e-12
    ix0, ix1 = _xrange(px, reach, cx, nx, periodic)
    iy0, iy1 = _yrange(py, reach, cy, ny)
    for iy in range(iy0, iy1 + 1):
        wy = iy % ny
        for ix in range(ix0, ix1 + 1):
            c = wy * nx + (ix % nx)
            k = hc[2 * c]
            e = hc[2 * c + 1]
            while True:
                if k >= 0 and k != nb:
                    dx = x[k] + image_shift(x[k], px, perx) - px
                    dy = y[k] + image_shift(y[k], py, ly) - py
                    d = np.sqrt(dx * dx + dy * dy) - r[k] - rr
                    if d <= eps * (1.0 + 1e-9):
                        return k, d
                if e < 0:
                    break
                k = ent[2 * e]
                e = ent[2 * e + 1]
    return -1, _BIG


# ----------------------------------------------------------------------------- the kernel
@njit(cache=True, nogil=True, _nrt=False)
def _wrap(v, period):
    v = v - period * np.floor(v / period)
    if v >= period:
        v -= period
    if v < 0.0:
        v = 0.0
    return v


@njit(cache=True, nogil=True, _nrt=False)
def _lower_keys(xj, yj, rj, rcur, rdead, key, nx, ny, cx, cy, periodic):
    """:func:`_kill_around` of the build (keys lowered, nothing killed), with the cells
    that lie wholly within ``r_j + rdead`` of the centre (dead for good: no disk of the
    packing fits) set to ``rdead`` a row's run at a time instead of one by one."""
    R = rj + rcur
    ix0, ix1 = _xrange(xj, R, cx, nx, periodic)
    iy0, iy1 = _yrange(yj, R, cy, ny)
    runs = not periodic or ix1 - ix0 + 1 < nx  # unwrapped columns shorter than a period
    rd = rj + rdead
    for iy in range(iy0, iy1 + 1):
        y0 = iy * cy
        fy = max(abs(yj - y0), abs(yj - y0 - cy))
        wy = iy % ny
        da = ix0
        db = ix0 - 1
        if runs and fy < rd:
            # farthest corner within rd: |x0 - xj| and |x1 - xj| <= W (shrunk for rounding)
            w = np.sqrt(rd * rd - fy * fy) * (1.0 - 1e-12) - 1e-9
            da = max(int(np.ceil((xj - w) / cx)), ix0)
            db = min(int(np.floor((xj + w) / cx)) - 1, ix1)
            if db < da:
                da = ix0
                db = ix0 - 1
        row = wy * nx
        jx = ix0 % nx  # ix % nx, kept by increments (no division a cell)
        for ix in range(ix0, ix1 + 1):
            if da <= ix <= db:
                v = rdead
            else:
                v = _far_bound(xj, ix * cx, cx, fy, rj)
                if v > rcur:
                    v = _BIG  # not covered once inflated: the key stays
            key[row + jx] = min(key[row + jx], v)
            jx += 1
            if jx == nx:
                jx = 0


@njit(cache=True, nogil=True, _nrt=False)
def _build_cells(rr, k, m, x, y, r, key, alive, apos, bhead, bnext, inb, bbst, rad, gt, nx, ny, cx, cy,
                 lx, slab, periodic, sw, fw, scell, fstk, fst, tiles, nbx, nby, hx, hy, io):
    """Free-region cells for disk k (radius rr) given the m disks placed so far: keys from
    the walls, lowered by every disk (:func:`_kill_around` without killing); cells whose
    pixels are all marked (:func:`_cell_blocked`) are dead for good; live cells are those
    whose key exceeds rr, the others wait in the bucket of their key.  Returns the live
    count (io[6] counts the cells the pixels killed)."""
    for iy in range(ny):
        for ix in range(nx):
            key[iy * nx + ix] = min((ix + 1) * cx, lx - ix * cx) if slab else _BIG
    rdead = rad[rad.shape[0] - 1] - OVERLAP_TOL
    for i in range(m):
        _lower_keys(x[i], y[i], r[i], rr, rdead, key, nx, ny, cx, cy, periodic)
    nalive = 0
    for c in range(nx * ny):
        if key[c] > rdead and _cell_blocked(c, nx, cx, cy, tiles, nbx, nby, hx, hy):
            key[c] = rdead
            io[6] += 1
        elif key[c] > rr:
            nalive = _alive_add(c, alive, apos, nalive)
        else:
            _bucket_put(c, key, rad, gt, k, bhead, bnext, inb)
    return nalive


@njit(cache=True, nogil=True, _nrt=False)
def _mark_blocked(xj, yj, rj, rmin, tiles, full, nbx, nby, hx, hy, periodic, ntl, tpos, colnf):
    """Mark the pixels that lie wholly within ``rj + rmin`` of the centre (xj, yj) (minus a
    safety margin): a centre anywhere in such a pixel overlaps disk j, whatever its radius
    (>= rmin).  Pixels come in tiles of 8 x 8, one uint64 a tile (``tiles``), and a tile
    whose 64 pixels are all marked gets its bit in ``full`` and leaves the list of open
    tiles (``ntl[:colnf[-1]]``, positions ``tpos``; ``colnf[j]`` counts the open tiles of
    tile column j).  Rows wrap in y, columns in x when periodic (nbx and nby are multiples
    of 8)."""
    R = rj + rmin - OVERLAP_TOL - 1e-7
    if R <= 0.0:
        return
    ntx = nbx >> 3
    iy0 = int(np.floor((yj - R) / hy))
    iy1 = int(np.floor((yj + R) / hy))
    for iy in range(iy0, iy1 + 1):
        y0 = iy * hy
        fy = max(abs(yj - y0), abs(yj - y0 - hy))
        if fy >= R:
            continue
        W = np.sqrt(R * R - fy * fy)
        ix0 = int(np.ceil((xj - W) / hx))
        ix1 = int(np.floor((xj + W) / hx)) - 1
        if not periodic:
            ix0 = max(ix0, 0)
            ix1 = min(ix1, nbx - 1)
        elif ix1 - ix0 + 1 > nbx:
            ix0 = 0
            ix1 = nbx - 1
        if ix1 < ix0:
            continue
        wy = iy % nby
        if wy < 0:
            wy += nby
        trow = (wy >> 3) * ntx
        sh = np.uint64((wy & 7) << 3)
        # the run ix0..ix1, wrapped into at most two runs within [0, nbx)
        a0 = ix0 % nbx
        if a0 < 0:
            a0 += nbx
        b0 = a0 + (ix1 - ix0)
        for seg in range(2):
            if seg == 0:
                lo = a0
                hi = min(b0, nbx - 1)
            else:
                if b0 < nbx:
                    break
                lo = 0
                hi = b0 - nbx
            # a byte of a tile word at a time: the row's 8 pixels in tile column tcol
            for tcol in range(lo >> 3, (hi >> 3) + 1):
                p0 = max(lo, tcol << 3) & 7
                p1 = min(hi, (tcol << 3) + 7) & 7
                mask = np.uint64(((1 << (p1 + 1)) - 1) ^ ((1 << p0) - 1)) << sh
                t = trow + tcol
                old = tiles[t]
                v = old | mask
                if v == old:
                    continue
                tiles[t] = v
                if v == np.uint64(0xFFFFFFFFFFFFFFFF):
                    full[t >> 3] |= np.uint8(1 << (t & 7))
                    # the tile leaves the open list (swap with the last)
                    last = colnf[ntx] - 1
                    p = tpos[t]
                    u = ntl[last]
                    ntl[p] = u
                    tpos[u] = p
                    tpos[t] = -1
                    colnf[ntx] = last
                    colnf[tcol] -= 1


@njit(cache=True, nogil=True, _nrt=False)
def _skip_trials(rr, attempts, state, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                 periodic, tol, tiles, nbx, nby, hx, hy, tc, ntl, colnf, ring):
    """The paper's rule for one disk, up to ``attempts`` uniform positions over the centre
    region D (the first free of overlap is kept), drawn without materialising the trials
    that land in full tiles (sure overlaps): with q the fraction of D covered by open tiles,
    the number of trials before the next one in an open tile is geometric, P(g) = (1-q)^g q,
    and that trial is uniform over (open tiles) ∩ D.  The number of trials used and the
    position kept have exactly the law of the literal rule (:func:`_uniform_trials`); only
    the random stream is spent differently.  Returns (px, py, trials used), px = -1 if none
    was free."""
    ntx = nbx >> 3
    nopen = colnf[ntx]
    if nopen == 0:
        return -1.0, 0.0, attempts
    tw = 8.0 * hx  # tiles: 8 x 8 pixels of hx x hy
    th = 8.0 * hy
    span = lx if periodic else lx - 2.0 * rr
    off = 0.0 if periodic else rr
    if span <= 0.0:
        return -1.0, 0.0, attempts
    # open area inside D, in tile units: whole columns inside D count fully, the (at most
    # two a side) columns cut by D's edges by their fraction
    a_open = float(nopen)
    if not periodic:
        j0 = int(off / tw)  # first column not wholly left of off
        j1 = min(int((off + span) / tw), ntx - 1)  # column holding the right edge
        for j in range(0, j0):
            a_open -= colnf[j]
        for j in range(j1 + 1, ntx):
            a_open -= colnf[j]
        for j in (j0, j1):
            f = (min((j + 1) * tw, off + span) - max(j * tw, off)) / tw
            if f < 0.0:
                f = 0.0
            a_open -= (1.0 - f) * colnf[j]
            if j0 == j1:
                break
    q = a_open * (tw * th) / (span * ly)
    if q <= 0.0:
        return -1.0, 0.0, attempts
    lq = np.log1p(-q) if q < 1.0 else -np.inf
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    a = 0
    while True:
        # trials in full tiles before the next one in an open tile
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        if q < 1.0:
            g = np.log(1.0 - bits_to_double(u)) / lq
            if g >= attempts - a:
                a = attempts
                break
            a += int(g)
        a += 1
        # uniform over (open tiles) ∩ D: a uniform open tile, a uniform point in it,
        # redrawn (the same trial) while outside D
        while True:
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            t = ntl[min(int(bits_to_double(u) * nopen), nopen - 1)]
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            fx = 8.0 * bits_to_double(u)  # in [0, 8): the pixel column in the tile is int(fx)
            px = (8 * (t % ntx) + fx) * hx
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            fy = 8.0 * bits_to_double(u)
            py = (8 * (t // ntx) + fy) * hy
            if periodic or (px >= off and px <= off + span):
                break
        if py >= ly:
            py -= ly
        if periodic and px >= lx:
            px -= lx
        tc[0] += 1
        if (tiles[t] >> np.uint64((int(fy) << 3) + int(fx))) & np.uint64(1):
            if a >= attempts:
                break
            continue
        tc[1] += 1
        if _overlap(px, py, rr, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                    periodic, tol, ring) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, a
        if a >= attempts:
            break
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, attempts


@njit(cache=True, nogil=True, _nrt=False)
def _uniform_trials(rr, attempts, state, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                    periodic, tol, tiles, full, nbx, nby, hx, hy, tc, ring):
    """The paper's rule for one disk: up to ``attempts`` uniform positions, the first free of
    overlap is kept.  Returns (px, py, trials used), px = -1 if none was free.  The bitmap
of :func:`_mark_blocked` rejects most trials at the cost of one bit (mostly the tile's).  (A separate
    function without reference counting: called from the kernel's loop, every call to
    :func:`_overlap` would otherwise incref and decref its eight arrays.)"""
    span = lx if periodic else lx - 2.0 * rr
    off = 0.0 if periodic else rr
    ihx = 1.0 / hx
    ihy = 1.0 / hy
    ntx = nbx >> 3
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    for a in range(attempts):
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        px = off + bits_to_double(u) * span
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        py = bits_to_double(u) * ly
        # a pixel lying wholly within rj + r_min of some centre: sure overlap
        bx = min(int(px * ihx), nbx - 1)
        by = min(int(py * ihy), nby - 1)
        t = (by >> 3) * ntx + (bx >> 3)
        if full[t >> 3] & (1 << (t & 7)):
            continue
        tc[0] += 1
        if (tiles[t] >> np.uint64(((by & 7) << 3) + (bx & 7))) & np.uint64(1):
            continue
        tc[1] += 1
        if _overlap(px, py, rr, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
                    periodic, tol, ring) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, a + 1
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, attempts


@njit(cache=True, nogil=True, _nrt=False)
def _trials(literal, rr, attempts, state, x, y, r, hc, ent, nx, ny, cx, cy, lx, ly,
            periodic, tol, tiles, full, nbx, nby, hx, hy, tc, ntl, colnf, ring):
    """One disk's uniform trials: every one drawn (``literal``) or the sure failures skipped."""
    if literal:
        return _uniform_trials(rr, attempts, state, x, y, r, hc, ent, nx, ny, cx,
                               cy, lx, ly, periodic, tol, tiles, full, nbx, nby, hx, hy, tc, ring)
    return _skip_trials(rr, attempts, state, x, y, r, hc, ent, nx, ny, cx, cy, lx,
                        ly, periodic, tol, tiles, nbx, nby, hx, hy, tc, ntl, colnf, ring)


# the disk loop's state between calls of _disks (ks, int64; the disk area in fa[0])
_K, _M, _NENT, _PLACED, _SKIPPED, _TRIED, _TRIALS, _REACHED, _NREV, _PHASE_A, _NALIVE, _REDO, \
    _NEED, _USED = range(14)
_NKS = 14
#: Length of the kernel's stats array (see :func:`_pack_kernel`).
_NSTATS = 25


@njit(cache=True, nogil=True, _nrt=False)
def _disks(ks, fa, rad, ox, oy, orr, lx, ly, periodic, nx, ny, free, method, attempts, fill_area,
           state, stats, hc, ent, key, apos, alive, bnext, inb, rej, bhead, gstamp, tiles, full,
           nbx, nby, ntl, tpos, colnf, rbh, gt, head_trials, literal, rmin, rmin0, gc, gx, gy, gr,
           lst, sx, sy, sd, ss, sn, su, hu, hx, hy, hw, hh, hd, hs, hn, sw, fw, scell, fstk, fst,
           bbst, blo, xd, coff, rbl, rbs, w4, h4, ent_c, ent_n, est, io, pst, fio, leafx, leafy,
           leafd, diag0, pool, tcount, cover):
    """The disk loop of :func:`_pack_kernel`, from the state in ``ks`` and ``fa``, to the end
    (returns 0) or until a work array must grow (returns its code, with the state saved and
    the disk to be sampled afresh: 2-5 as :func:`_box_cell`'s, 6 the list entries for
    ``ks[_NEED]`` more, 7 the gathering buffers for ``ks[_NEED]`` disks; "trials" goes on
    with the ``attempts - ks[_USED]`` trials the disk has left).  ``cover``: "trials" with
    the free-region cells as the cover of its trials (phase B of :func:`_free_disk`)."""
    n = rad.shape[0]
    cx = lx / nx
    cy = ly / ny
    tol = OVERLAP_TOL
    itol = 1e-9 * max(1.0, lx, ly)
    slab = not periodic
    pxw = lx / nbx
    pxh = ly / nby
    cap = ent.shape[0] // 2
    k = ks[_K]
    m = ks[_M]
    nent = ks[_NENT]
    placed = ks[_PLACED]
    skipped = ks[_SKIPPED]
    tried = ks[_TRIED]
    trials = ks[_TRIALS]
    reached = ks[_REACHED]
    nrev = ks[_NREV]
    phase_a = ks[_PHASE_A] != 0
    nalive = ks[_NALIVE]
    redo = ks[_REDO] != 0
    used = ks[_USED]
    area = fa[0]
    cells = free or cover
    code = 0
    while True:
        if not redo:
            k += 1
            used = 0  # trials the disk has used
        if k >= n:
            break
        if gc[0] > 2_000_000_000:
            for t in range(gstamp.shape[0]):
                gstamp[t] = -1
            gc[0] = 0
        if area >= fill_area:
            reached = 1
            break
        rr = rad[k]
        ring = rr <= fa[1]  # no disk in the box smaller (only fixed disks can be)
        if (k & 1023) == 0:
            stats[14] = k  # progress, read by the caller's thread
            stats[16] = nalive
            stats[17] = fst[1]
            stats[18] = pst[0]
            stats[19] = pool.shape[0]
            stats[4] = io[0]
            stats[5] = io[2]
        if not redo:
            tried += 1
        redo = False
        # list entries for the disk, if placed (a bound on the cells its boundary crosses)
        need = 4 * (int(2 * rr / cx) + int(2 * rr / cy) + 6)
        if nent + need > cap:
            ks[_NEED] = need
            code = 6
            redo = True
            break
        ok = False
        px = 0.0
        py = 0.0
        if phase_a:
            # "trials": the disk's first trials (its attempts if fewer) over the open tiles
            h = head_trials if free else min(head_trials, attempts)
            px, py, a = _trials(literal, rr, h, state, ox, oy, orr, hc, ent, nx, ny,
                                cx, cy, lx, ly, periodic, tol, tiles, full, nbx, nby, pxw, pxh,
                                tcount, ntl, colnf, ring)
            trials += a
            used += a
            ok = px >= 0.0
            if not ok:
                # rooms got small: build the free-region cells from the packing so far
                phase_a = False
                nalive = _build_cells(rr, k, m, ox, oy, orr, key, alive, apos, bhead, bnext, inb,
                                      bbst, rad, gt, nx, ny, cx, cy, lx, slab, periodic, sw, fw,
                                      scell, fstk, fst, tiles, nbx, nby, pxw, pxh, io)
                stats[10] = k
        if cells and not ok:
            reach = rr + _REACH * (cx + cy) + 1e-6
            # images of disks whose surface comes within reach of a cell: each holds a disk
            # of radius rmin0 within reach + 2 rmin0 of the cell, and those are disjoint
            rho = reach + 2.0 * rmin0
            gbound = int(1.05 * (cx * cy + 2.0 * rho * (cx + cy) + np.pi * rho * rho)
                         / (np.pi * rmin0 * rmin0)) + 16
            if gbound > gx.shape[0]:
                ks[_NEED] = gbound
                code = 7
                redo = True
                break
            # (called with no trial left too: it revives the cells of this radius's bucket)
            att = -1 if free else attempts - used
            code, nalive, px, py = _free_disk(
                k, rr, reach, state, ox, oy, orr, hc, ent, nx, ny, cx, cy, lx, ly,
                periodic, tol, gstamp, gc, gx, gy, gr, lst, hu, hx, hy, hw, hh, hd, hs, hn, rad, gt,
                key, alive, apos, nalive, bhead, bnext, inb, rej, rbh, ent_c, ent_n, est, pool,
                pst, leafx, leafy, leafd, sx, sy, sd, ss, sn, su, sw, fw, scell, fstk, fst, bbst,
                blo, xd, coff, rbl, rbs, w4, h4, diag0, io, stats, fio, tiles, nbx, nby, pxw, pxh,
                ring, att)
            trials += fio[0]
            used += fio[0]
            nrev += fio[1]
            fio[0] = 0
            fio[1] = 0
            ok = code == 1
            if code >= 2:
                redo = True  # a buffer was too small: grown by the caller, then afresh
                break
            code = 0
        elif not cells:
            px, py, a = _trials(literal, rr, attempts, state, ox, oy, orr, hc, ent, nx, ny, cx,
                                cy, lx, ly, periodic, tol, tiles, full, nbx, nby, pxw, pxh, tcount,
                                ntl, colnf, ring)
            trials += a
            ok = px >= 0.0
        if not ok:
            skipped += 1
            continue
        if method > 0 and m > 0:
            eps = _EPS_LO + (_EPS_HI - _EPS_LO) * next_double(state)
            qx, qy, nb = _move_close(px, py, rr, eps, ox, oy, orr, hc, ent, nx, ny,
                                     cx, cy, lx, ly, periodic, tol)
            if method == 2 and nb >= 0:
                sig = 1.0 if next_double(state) < 0.5 else -1.0
                qx, qy = _roll(qx, qy, rr, eps, nb, sig, ox, oy, orr, hc, ent, nx, ny,
                               cx, cy, lx, ly, periodic, tol)
            if periodic:
                qx = _wrap(qx, lx)
            qy = _wrap(qy, ly)
            good = True
            if slab and (qx - rr < 0.0 or qx + rr > lx):
                good = False
            elif _overlap(qx, qy, rr, ox, oy, orr, hc, ent, nx, ny, cx, cy, lx, ly,
                          periodic, tol, ring) != -1:
                good = False
            if good:
                px = qx
                py = qy
        ox[m] = px
        oy[m] = py
        orr[m] = rr
        nent = _insert(m, px, py, rr, hc, ent, nent, nx, ny, cx, cy, periodic, itol)
        if cells and not phase_a:
            nalive = _kill_around(px, py, rr, rr, k, rad, gt, key, alive, apos, nalive, bhead, bnext,
                                  inb, bbst, nx, ny, cx, cy, periodic, sw, fw, scell, fstk, fst)
        # the pixels: phase A's sure rejections, phase B's cells dead for good
        _mark_blocked(px, py, rr, rmin, tiles, full, nbx, nby, pxw, pxh, periodic, ntl, tpos, colnf)
        area += np.pi * rr * rr
        m += 1
        placed += 1
    ks[_K] = k
    ks[_M] = m
    ks[_NENT] = nent
    ks[_PLACED] = placed
    ks[_SKIPPED] = skipped
    ks[_TRIED] = tried
    ks[_TRIALS] = trials
    ks[_REACHED] = reached
    ks[_NREV] = nrev
    ks[_PHASE_A] = 1 if phase_a else 0
    ks[_NALIVE] = nalive
    ks[_REDO] = 1 if redo else 0
    ks[_USED] = used
    fa[0] = area
    return code



@njit(cache=True, nogil=True)
def _pack_kernel(rad, fx, fy, fr, lx, ly, periodic, nx, ny, free, method, attempts, fill_area,
                 state, ox, oy, orr, stats, hc, ent, key, apos, alive, bnext, inb,
                 rej, bhead, gstamp, tiles, full, tdims, ntl, tpos, colnf, rbh, gt,
                 head_trials, literal, cover):
    """Place disks of radii ``rad`` (descending) after the fixed disks (fx, fy, fr).

    The big work arrays come from :func:`_kernel_arrays` (numpy allocates them, with huge
    pages where the system allows it).

    Writes the placed disks (fixed ones first) into ox, oy, orr and returns how many.
    ``stats``: [placed, skipped, tried, trials, bb_calls, box_builds, reached(0/1), room_boxes,
    revivals, full_tests, cells_from, pixel_tests, box_rebuilds, bb_kills, progress, redos, and, as
    of the last progress mark, whole live cells, boxed cells, pool length, pool size, then
    buffer_grows, pixel_kills, tree_rebuilds, cover_draws, d_trials]:
    ``box_builds`` the times a cell's room boxes were computed, ``room_boxes`` the boxes they
    gave, ``revivals`` cells taken out of a radius bucket, ``full_tests`` the uniform trials
    that the blocked-pixel bitmap could not reject, ``cells_from`` the disk at which "free"
    built its free-region cells (-1 for "trials"), ``pixel_tests`` the uniform trials that
    landed in a tile not wholly marked, ``box_rebuilds`` the box builds because the radius
    fell below the one they were computed for, ``bb_kills`` the branch and bounds that found
    no room, ``progress`` the radius reached (read by the
    caller's thread), ``redos`` the disks sampled afresh after a work array grew, ``buffer_grows``
    the list-entry and gathering buffers grown before a disk was drawn (nothing re-sampled),
    ``pixel_kills`` the cells found dead for good from the pixels (at the build or revived),
    ``tree_rebuilds`` the Fenwick rebuilds "trials" made to keep q = |S|/|D| exact,
    ``cover_draws`` the trials "trials" drew in phase B (the others were counted), ``d_trials``
    those of them drawn over D because the cover was larger.
    ``cover``: "trials" samples its trials through the free-region cells (see
    :func:`place_radii`'s ``sampler``).
    """
    cells = free or cover
    n = rad.shape[0]
    nf = fx.shape[0]
    cx = lx / nx
    cy = ly / ny
    tol = OVERLAP_TOL
    itol = 1e-9 * max(1.0, lx, ly)
    slab = not periodic
    cap = ent.shape[0] // 2
    nent = 0
    nbx = tdims[0]
    nby = tdims[1]
    rmin = rad[n - 1] if n > 0 else 1.0
    tcount = np.zeros(2, dtype=np.int64)
    pxw = lx / nbx
    pxh = ly / nby
    nalive = 0
    gc = np.zeros(1, dtype=np.int64)  # the stamp of the current gathering
    gcap = 256
    gx = np.empty(gcap)
    gy = np.empty(gcap)
    gr = np.empty(gcap)
    sx = np.empty(_NFRAME)
    sy = np.empty(_NFRAME)
    sd = np.empty(_NFRAME, dtype=np.int64)
    ss = np.empty(_NFRAME, dtype=np.int64)
    sn = np.empty(_NFRAME, dtype=np.int64)
    su = np.empty(_NFRAME)
    lst = _bb_lst(gcap)
    hcap = 4096
    hu = np.empty(hcap)
    hx = np.empty(hcap)
    hy = np.empty(hcap)
    hw = np.empty(hcap)
    hh = np.empty(hcap)
    hd = np.empty(hcap, dtype=np.int64)
    hs = np.empty(hcap, dtype=np.int64)
    hn = np.empty(hcap, dtype=np.int64)
    r0 = rad[0] if n > 0 else 1.0
    rmin0 = rmin if nf == 0 else min(rmin, fr.min())  # the smallest radius in the box
    # boxed cells: slot weights, their Fenwick tree (size a power of two), owners, free slots
    scap = 1 << 6  # (small starts: every growth path is taken in small packings too)
    sw = np.zeros(scap)
    fw = np.zeros(scap + 1)
    scell = np.full(scap, -1, dtype=np.int32)
    fstk = np.empty(scap, dtype=np.int32)
    fst = np.zeros(4, dtype=np.int64)
    # a boxed slot's room proof (bbst 1, its phi blo), extra depth, boxes' offset in the
    # pool, rb bucket and rb
    bbst = np.zeros(scap, dtype=np.uint8)
    blo = np.zeros(scap)
    xd = np.zeros(scap, dtype=np.uint8)
    coff = np.zeros(scap, dtype=np.int64)
    rbl = np.full(scap, -1, dtype=np.int32)
    rbs = np.zeros(scap)
    w4 = np.empty(_MAXD + 1)  # area of a box of depth d, in cells
    h4 = np.empty(_MAXD + 1)  # its side, in cell sides
    for d in range(_MAXD + 1):
        h4[d] = 0.5 ** d
        w4[d] = h4[d] * h4[d]
    # rb-bucket entries (cell, next) and [free-list head, entries used]
    ecap = 1 << 6
    ent_c = np.empty(ecap, dtype=np.int32)
    ent_n = np.empty(ecap, dtype=np.int32)
    est = np.array([-1, 0], dtype=np.int64)
    # bb calls, room boxes, box builds, needs (leaf, pool), bb kills, pixel kills, tree
    # rebuilds, "trials"' trials drawn from the cover and over D
    io = np.zeros(10, dtype=np.int64)
    pst = np.zeros(1, dtype=np.int64)  # pool length
    fio = np.zeros(2, dtype=np.int64)  # trials and revivals of _free_disk
    # "free" (and "trials" with the cover sampler) starts with plain trials (phase A) when
    # head_trials > 0; the free-region cells are built when a disk first fails them (phase B)
    phase_a = cells and head_trials > 0
    if cells and not phase_a:
        nalive = _build_cells(r0, 0, 0, ox, oy, orr, key, alive, apos, bhead, bnext, inb, bbst, rad, gt,
                              nx, ny, cx, cy, lx, slab, periodic, sw, fw, scell, fstk, fst, tiles,
                              nbx, nby, pxw, pxh, io)
    m = 0
    area = 0.0
    for i in range(nf):
        ox[m] = fx[i]
        oy[m] = fy[i]
        orr[m] = fr[i]
        need = _count_cells(fx[i], fy[i], fr[i], nx, ny, cx, cy, periodic, itol)
        if nent + need > cap:
            cap = max(2 * cap, nent + need + 1024)
            ent = _grown(ent, 2 * cap, 2 * nent, 0)
        nent = _insert(m, fx[i], fy[i], fr[i], hc, ent, nent, nx, ny, cx, cy, periodic, itol)
        if cells and not phase_a:
            nalive = _kill_around(fx[i], fy[i], fr[i], r0, -1, rad, gt, key, alive, apos, nalive,
                                  bhead, bnext, inb, bbst, nx, ny, cx, cy, periodic, sw, fw, scell,
                                  fstk, fst)
        _mark_blocked(fx[i], fy[i], fr[i], rmin, tiles, full, nbx, nby, pxw, pxh, periodic,
                      ntl, tpos, colnf)
        area += np.pi * fr[i] * fr[i]
        m += 1
    leafx = np.empty(64)
    leafy = np.empty(64)
    leafd = np.empty(64, dtype=np.int64)
    diag0 = np.sqrt(cx * cx + cy * cy)
    # pool of room boxes: per boxed cell a header (count << 32 | cell), then its boxes (one int64 each)
    pool = np.empty(1 << 10, dtype=np.int64)
    # the disk loop runs in _disks, which allocates nothing (so numba reference-counts none of
    # the ~80 arrays it passes on, as it would in a loop that may reassign them): when a work
    # array must grow it returns a code, the array grows here and the loop goes on (a disk
    # interrupted is sampled afresh: rejection sampling keeps no memory, so no law changes)
    ks = np.zeros(_NKS, dtype=np.int64)
    ks[_K] = -1
    ks[_M] = m
    ks[_NENT] = nent
    ks[_PHASE_A] = 1 if phase_a else 0
    ks[_NALIVE] = nalive
    # the disk area so far, and the smallest fixed disk (the overlap test's ring needs no
    # disk in the box smaller than the one tested)
    fa = np.array([area, fr.min() if nf > 0 else _BIG])
    while True:
        code = _disks(ks, fa, rad, ox, oy, orr, lx, ly, periodic, nx, ny, free, method, attempts,
                      fill_area, state, stats, hc, ent, key, apos, alive, bnext, inb, rej, bhead,
                      gstamp, tiles, full, nbx, nby, ntl, tpos, colnf, rbh, gt, head_trials,
                      literal, rmin, rmin0, gc, gx, gy, gr, lst, sx, sy, sd, ss, sn, su, hu, hx, hy,
                      hw, hh, hd, hs, hn, sw, fw, scell, fstk, fst, bbst, blo, xd, coff, rbl, rbs,
                      w4, h4, ent_c, ent_n, est, io, pst, fio, leafx, leafy, leafd, diag0, pool,
                      tcount, cover)
        if code == 0:
            break
        if code == 2 and io[3] > leafx.shape[0]:
            leafx = np.empty(io[3])
            leafy = np.empty(io[3])
            leafd = np.empty(io[3], dtype=np.int64)
        elif code == 3:
            pool = _grown(pool, io[4], pst[0], 0)
        elif code == 4:
            ns = sw.shape[0]
            s2 = 2 * ns
            sw = _grown(sw, s2, ns, 0.0)  # empty slots weigh nothing
            scell = _grown(scell, s2, ns, -1)
            fstk = _grown(fstk, s2, ns, 0)
            bbst = _grown(bbst, s2, ns, 0)
            blo = _grown(blo, s2, ns, 0.0)
            xd = _grown(xd, s2, ns, 0)
            coff = _grown(coff, s2, ns, 0)
            rbl = _grown(rbl, s2, ns, -1)
            rbs = _grown(rbs, s2, ns, 0.0)
            fw = np.zeros(s2 + 1)
            _fen_build(fw, sw)
            fst[3] = 0
        elif code == 5:
            ne = ent_c.shape[0]
            ent_c = _grown(ent_c, 2 * ne, ne, 0)
            ent_n = _grown(ent_n, 2 * ne, ne, 0)
        elif code == 6:
            cap = ent.shape[0] // 2
            cap = max(2 * cap, ks[_NENT] + ks[_NEED] + 1024)
            ent = _grown(ent, 2 * cap, 2 * ks[_NENT], 0)
        elif code == 7:
            gx, gy, gr, lst = _gbuffers(ks[_NEED])
        if code <= 5:
            stats[15] += 1
        else:
            stats[20] += 1  # grown before the disk was drawn
    m = ks[_M]
    area = fa[0]
    if area >= fill_area:
        reached = 1
    else:
        reached = ks[_REACHED]
    stats[0] = ks[_PLACED]
    stats[1] = ks[_SKIPPED]
    stats[2] = ks[_TRIED]
    stats[3] = ks[_TRIALS]
    stats[4] = io[0]
    stats[5] = io[2]
    stats[6] = reached
    stats[7] = io[1]
    stats[13] = io[5]
    stats[21] = io[6]
    stats[22] = io[7]
    stats[23] = io[8]
    stats[24] = io[9]
    stats[8] = ks[_NREV]
    stats[9] = tcount[1]
    stats[11] = tcount[0]
    if not cells:
        stats[10] = -1
    elif ks[_PHASE_A]:
        stats[10] = n  # never left phase A
    return m


# ----------------------------------------------------------------------------- Python layer
_METHOD_CODE = {"random": 0, "close": 1, "roll": 2}


def _grid(lx, ly, cell):
    """The placement grid's (nx, ny) for target ``cell``, within the one cell cap."""
    return grid_shape(lx, ly, capped_cell(lx, ly, cell, BYTES_PER_CELL))


def _kernel_arrays(rad, fr, lx, ly, nx, ny, free, head_trials):
    """The kernel's big work arrays, allocated (and initialised) by numpy; ``free``: with the
    free-region cells ("free", or "trials" with the cover sampler)."""
    ncell = nx * ny
    n = rad.size
    # per cell (cover, list head): a disk containing the whole cell, the first entry of its
    # boundary list (side by side: a lookup touches one cache line)
    hc = np.full(2 * ncell, -1, dtype=np.int32)
    # entries of the boundary lists if every disk were placed (a bound; the kernel grows it)
    cmin = min(lx / nx, ly / ny)
    span = np.floor(2.0 * np.concatenate([rad, fr]) / cmin)
    cap0 = max(1024, int(np.sum(np.minimum((span + 2.0) ** 2, 4.0 * (span + 3.0)))) + 1024)
    ent = np.empty(2 * cap0, dtype=np.int32)  # list entries (disk, next entry)
    m = ncell if free else 1
    key = np.empty(m)
    apos = np.full(m, -1, dtype=np.int32)
    alive = np.empty(m, dtype=np.int32)
    bnext = np.full(m, -1, dtype=np.int32)
    inb = np.zeros(m, dtype=np.uint8)
    rej = np.zeros(m, dtype=np.uint8)
    bhead = np.full(n + 1 if free else 1, -1, dtype=np.int32)
    gstamp = np.full(n + fr.size, -1, dtype=np.int32)
    if free and head_trials == 0:
        nbx = nby = 8
    else:
        # blocked-pixel bitmap: pixels of about r_min / 5 (at most ~4e9) in tiles of 8 x 8
        rmin = float(rad[-1]) if n else 1.0
        hpix = max(rmin / 5.0, math.sqrt(lx * ly / 4.0e9))
        nbx = 8 * max(1, int(math.ceil(lx / (8.0 * hpix))))
        nby = 8 * max(1, int(math.ceil(ly / (8.0 * hpix))))
    ntile = (nbx >> 3) * (nby >> 3)
    tiles = np.zeros(ntile, dtype=np.uint64)
    full = np.zeros((ntile + 7) // 8, dtype=np.uint8)
    tdims = np.array([nbx, nby], dtype=np.int64)
    # open (not full) tiles: a list with positions, and their count by tile column (last: all)
    ntl = np.arange(ntile, dtype=np.int32)
    tpos = np.arange(ntile, dtype=np.int32)
    colnf = np.full((nbx >> 3) + 1, nby >> 3, dtype=np.int64)
    colnf[-1] = ntile
    rbh = np.full(n + 1 if free else 1, -1, dtype=np.int32)  # rb buckets of boxed cells
    gt = radius_guide(rad) if free else np.zeros(5, dtype=np.int64)
    return (hc, ent, key, apos, alive, bnext, inb, rej, bhead, gstamp,
            tiles, full, tdims, ntl, tpos, colnf, rbh, gt)


def default_cell(strategy, sampler="cover"):
    """The placement grid's cell side (units of r_min) for a strategy (and the sampler of
    "trials"), before the cell cap (:func:`_grid`)."""
    return _CELL if strategy == "free" or sampler == "cover" else 2.0


#: Samplers of the trials of strategy "trials" (:func:`place_radii`).
SAMPLERS = ("cover", "pixels")


def _uses_cells(strategy, sampler, literal):
    """Whether the kernel keeps the free-region cells: "free", and "trials" with the cover
    sampler (not when every trial is drawn)."""
    return strategy == "free" or (sampler == "cover" and not literal)


def place_radii(rad, lx, ly, boundary="slab", *, strategy="free", method="random",
                attempts=10_000, seed=0, fill_area=None, cell=None, fixed=None,
                head_trials=HEAD_TRIALS, literal=False, sampler="cover", progress=False):
    """Place disks of the given radii (descending) in a box; the engine of :func:`place`.

    Parameters
    ----------
    rad : array_like of float64
        Radii, largest first.
    lx, ly : float
        Box; y is periodic, x too when ``boundary == "periodic"``.
    strategy, method, attempts : see :func:`levyglass.pack`.
    seed : int
        Root seed of the single random stream.
    fill_area : float, optional
        Stop once the disk area reaches this value.
    cell : float, optional
        Grid cell (units of r_min); by default 1.5 (:data:`_CELL`), 2 for "trials" with the
        pixel sampler or ``literal``, wider where the grid would pass the cell cap
        (:data:`levyglass.geometry.index.GRID_BYTES` over :data:`BYTES_PER_CELL`).
    fixed : tuple of arrays (x, y, r), optional
        Disks already in the box (they come first in the result; for tests).
    head_trials : int
        "free", and "trials" with the cover sampler: uniform trials a disk makes (over the
        open pixel tiles; "trials": at most its attempts) before the free-region cells are
        built, which happens when a disk first fails them (0: build them at once).  Exact
        either way; see the module docstring.
    literal : bool
        "trials": draw every uniform trial one by one (the paper's rule as written, kept as
        the reference the tests compare with); ``sampler`` is then ignored.
    sampler : {"cover", "pixels"}
        "trials": how the sure failures are skipped, same law of trials and positions
        either way (module docstring).  "cover" (default): the trials outside the cover S
        of the valid region kept by the free-region cells (those of "free") are counted,
        a geometric number with q = |S|/|D|, and the others drawn from S.  "pixels": the
        trials in full pixel tiles are counted, the others drawn over the open tiles
        (:func:`_skip_trials`; every disk, as before the cover existed).
    progress : bool
        Show a progress bar (tqdm, on a terminal only) of the radii gone through.

    Returns
    -------
    (x, y, r, stats) : arrays of the disks in the box and a dict of counts.
    """
    rad = np.ascontiguousarray(rad, dtype=np.float64)
    if rad.ndim != 1:
        raise ValueError("rad must be one-dimensional")
    if rad.size > 1 and np.any(np.diff(rad) > 0):
        raise ValueError("rad must be in descending order")
    if rad.size and rad[-1] <= 0:
        raise ValueError("radii must be > 0")
    if rad.size > np.iinfo(np.int32).max - 1:
        raise ValueError("too many disks for int32 ids")
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {SAMPLERS}, not {sampler!r}")
    periodic = boundary == "periodic"
    free = strategy == "free"
    cells = _uses_cells(strategy, sampler, literal)
    cover = cells and not free
    if cell is None:
        cell = default_cell(strategy, "pixels" if literal else sampler)
    nx, ny = _grid(lx, ly, float(cell))
    if fixed is None:
        fx = fy = fr = np.empty(0)
    else:
        fx, fy, fr = (np.ascontiguousarray(a, dtype=np.float64) for a in fixed)
    n_out = rad.size + fx.size
    ox = np.empty(n_out)
    oy = np.empty(n_out)
    orr = np.empty(n_out)
    stats = np.zeros(_NSTATS, dtype=np.int64)
    arrays = _kernel_arrays(rad, fr, lx, ly, nx, ny, cells, head_trials)
    state = stream_states(int(seed), "placement", 1)[0].copy()
    fa = math.inf if fill_area is None else float(fill_area)
    t0 = time.perf_counter()
    args = (rad, fx, fy, fr, float(lx), float(ly), periodic, nx, ny, free, _METHOD_CODE[method],
            int(attempts), fa, state, ox, oy, orr, stats, *arrays, int(head_trials), bool(literal),
            cover)
    if progress:
        m = _with_progress(args, stats, rad.size)
    else:
        m = _pack_kernel(*args)
    secs = time.perf_counter() - t0
    st = dict(box_rebuilds=int(stats[12]), bb_kills=int(stats[13]), redos=int(stats[15]),
              buffer_grows=int(stats[20]), pixel_kills=int(stats[21]),
              tree_rebuilds=int(stats[22]), cover_draws=int(stats[23]), d_trials=int(stats[24]), placed=int(stats[0]), skipped=int(stats[1]), tried=int(stats[2]),
              trials=int(stats[3]), bb_calls=int(stats[4]), box_builds=int(stats[5]), room_boxes=int(stats[7]),
              fill_reached=bool(stats[6]), revivals=int(stats[8]), full_tests=int(stats[9]), cells_from=int(stats[10]), pixel_tests=int(stats[11]), seconds=secs, strategy=strategy,
              sampler=None if free else ("literal" if literal else sampler), method=method,
              n_radii=int(rad.size), cell=float(lx / nx), grid=[nx, ny])
    return ox[:m].copy(), oy[:m].copy(), orr[:m].copy(), st


def _with_progress(args, stats, n):
    """Run the kernel (it releases the GIL) in a thread while this one shows its progress
    (``stats[14]``, the radius reached) as a tqdm bar with an ETA."""
    import threading

    from tqdm.auto import tqdm

    out = []

    def run():
        try:
            out.append(_pack_kernel(*args))
        except BaseException as e:  # re-raised in the caller's thread
            out.append(e)

    th = threading.Thread(target=run, name="levyglass-pack", daemon=True)
    with tqdm(total=n, desc="packing", unit="disk", unit_scale=True, disable=None,
              mininterval=1.0) as bar:
        th.start()
        done = 0
        while th.is_alive():
            th.join(0.5)
            k = int(stats[14])
            if k > done:
                bar.update(k - done)
                done = k
        bar.update(max(0, int(stats[2]) - done))
    if isinstance(out[0], BaseException):
        raise out[0]
    return out[0]


def place(params, seed, *, lx, ly, cell=None, progress=False) -> Packing:
    """Build the packing :func:`levyglass.pack` asked for (arguments already validated);
    ``progress`` shows a progress bar (on a terminal).

    The radii are those of eq. (1) for ``n`` disks.  At maximal filling ``n`` is the
    smallest with sum(pi r_k^2) >= coverage * lx * ly; at fixed filling (paper §V: "we
    increment the number of disks until we reach the desired value of f", r_min = 1) it is
    the smallest with sum(pi r_k^2) >= fill * lx * ly, and all of them are placed by the
    usual rule, so the filling fraction is ``fill`` less the area of the skipped disks."""
    t0 = time.perf_counter()
    n = params.get("n")
    fill = params.get("fill")
    if n is None:
        share = params["coverage"] if fill is None else fill
        n = n_for_coverage(params["r_max"], params["alpha"], share * lx * ly)
    rad = radii(n, params["r_max"], params["alpha"])
    x, y, r, st = place_radii(rad, lx, ly, params["boundary"], strategy=params["strategy"],
                              method=params["method"], attempts=params["attempts"], seed=seed,
                              cell=cell, progress=progress)
    st["seconds_total"] = time.perf_counter() - t0
    if fill is not None:
        st["fill_target"] = float(fill)
        st["skipped_area"] = float(np.pi * (np.sum(rad * rad) - np.sum(r * r)))
    return Packing.from_arrays(x, y, r, lx, ly, params["boundary"], params=params, seed=seed,
                               stats=st)
