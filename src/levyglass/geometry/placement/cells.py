"""The free-region cells: keys (bounds of the free radius), radius buckets, the live list,
cells killed around a placed disk, and the Fenwick tree and pool of the boxed cells.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import OVERLAP_TOL
from .counters import IO_PIXEL_KILLS
from .grid import _xrange, _yrange
from .pixels import _cell_blocked
from .tuning import _BIG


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
def _alive_add(c, cl, nalive):
    """Cell c joins the whole live cells of ``cl`` (nalive of them); returns their count."""
    cl.apos[c] = nalive
    cl.alive[nalive] = c
    return nalive + 1


@njit(cache=True, nogil=True, _nrt=False)
def _alive_remove(c, cl, nalive):
    """Cell c leaves the whole live cells (apos -1); returns their count."""
    alive = cl.alive
    apos = cl.apos
    p = apos[c]
    last = alive[nalive - 1]
    alive[p] = last
    apos[last] = p
    apos[c] = -1
    return nalive - 1


@njit(cache=True, nogil=True, _nrt=False)
def _bucket_put(c, k_from, cl):
    """Cell c waits in the bucket of the first radius from index k_from below its key."""
    rad = cl.rad
    if cl.inb[c] or cl.key[c] <= rad[rad.shape[0] - 1]:
        return  # already waiting, or no radius left can fit here
    b = _bucket_of(cl.key[c], rad, cl.gt, k_from)
    if b < rad.shape[0]:
        cl.bnext[c] = cl.bhead[b]
        cl.bhead[b] = c
        cl.inb[c] = 1


@njit(cache=True, nogil=True, inline="always")
def _far_bound(xj, x0, cx, fy, rj):
    """The single-disk bound of a cell's free radius, ``maxdist(cell, c_j) - r_j``, for the
    cell [x0, x0 + cx] of a row whose farthest |y - y_j| is fy."""
    fx = max(abs(xj - x0), abs(xj - x0 - cx))
    return np.sqrt(fx * fx + fy * fy) - rj


@njit(cache=True, nogil=True, _nrt=False)
def _kill_around(xj, yj, rj, rcur, kcur, g, cl, bx, nalive):
    """Lower the keys of the cells (of grid g) disk j covers once inflated by ``rcur``
    (current radius index kcur; single-disk bound
    :func:`_far_bound`), kill them and forget the room proofs of the boxed cells it reaches
    (``bbst = 0``).  The room boxes of the cells it reaches but does not kill are kept: a new
    disk only shrinks a room, so they still cover it.  (The build lowers keys alone:
    :func:`_lower_keys`.)  Returns the count of whole live cells."""
    (nx, ny), (cx, cy) = g.cells.shape, g.cells.size
    key, apos = cl.key, cl.apos
    bbst = bx.room_proved
    R = rj + rcur
    ix0, ix1 = _xrange(xj, R, cx, nx, g.cells.box.periodic[0])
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
                nalive = _drop_cell(c, kcur, cl, bx, nalive)
    return nalive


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
def _unbox(c, apos, bx):
    """Take boxed cell c out of the tree (it is then neither whole nor boxed: apos = -1)."""
    sw, fw, fst = bx.slot_weight, bx.weight_tree, bx.slot_counts
    s = -2 - apos[c]
    _fen_add(fw, s, -sw[s])
    sw[s] = 0.0
    bx.slot_cell[s] = -1
    bx.free_slots[fst[0]] = s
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
def _drop_cell(c, k, cl, bx, nalive):
    """Cell c (whole or boxed) has no room for the current radius (index k): off to its
    bucket.  Returns the count of whole live cells."""
    apos = cl.apos
    if apos[c] >= 0:
        nalive = _alive_remove(c, cl, nalive)
    elif apos[c] <= -2:
        _unbox(c, apos, bx)
    _bucket_put(c, k + 1, cl)
    return nalive


@njit(cache=True, nogil=True, _nrt=False)
def _rb_list(c, b, apos, bx):
    """List boxed cell c in rb bucket b (an entry from the free list; est = [free head,
    entries used]).  An entry of bucket b is current only while c is boxed and its slot's
    rbl is b: a cell listed anew (or unboxed) leaves its old entry behind, to be dropped
    when its bucket comes."""
    rbl, est, ent_n = bx.rb_bucket, bx.rb_entry_state, bx.rb_entry_next
    sl = -2 - apos[c]
    if rbl[sl] == b:
        return
    e = est[0]
    if e >= 0:
        est[0] = ent_n[e]
    else:
        e = est[1]
        est[1] += 1
    bx.rb_entry_cell[e] = c
    ent_n[e] = bx.rb_heads[b]
    bx.rb_heads[b] = e
    rbl[sl] = b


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
def _build_cells(rr, k, m, g, cl, pix, io):
    """Free-region cells ``cl`` for disk k (radius rr) given the m disks placed so far in
    grid g: keys from
    the walls, lowered by every disk (:func:`_kill_around` without killing); cells whose
    pixels are all marked (:func:`_cell_blocked`) are dead for good; live cells are those
    whose key exceeds rr, the others wait in the bucket of their key.  Returns the live
    count (io[IO_PIXEL_KILLS] counts the cells the pixels killed)."""
    (nx, ny), (cx, cy) = g.cells.shape, g.cells.size
    lx, periodic = g.cells.box.lengths[0], g.cells.box.periodic[0]
    slab = not periodic
    x, y, r = g.x, g.y, g.r
    key, rad = cl.key, cl.rad
    for iy in range(ny):
        for ix in range(nx):
            key[iy * nx + ix] = min((ix + 1) * cx, lx - ix * cx) if slab else _BIG
    rdead = rad[rad.shape[0] - 1] - OVERLAP_TOL
    for i in range(m):
        _lower_keys(x[i], y[i], r[i], rr, rdead, key, nx, ny, cx, cy, periodic)
    nalive = 0
    for c in range(nx * ny):
        if key[c] > rdead and _cell_blocked(c, nx, cx, cy, pix):
            key[c] = rdead
            io[IO_PIXEL_KILLS] += 1
        elif key[c] > rr:
            nalive = _alive_add(c, cl, nalive)
        else:
            _bucket_put(c, k, cl)
    return nalive
