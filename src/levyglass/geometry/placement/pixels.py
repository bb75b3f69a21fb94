"""The blocked-pixel bitmap (pixels within ``r_j + r_min`` of a centre, 8 x 8 tiles) and the
trials of ``"trials"``: drawn one by one, or the failures in full tiles counted.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from ...rng import bits_to_double, store_state, xoshiro_step
from ..params import OVERLAP_TOL
from .grid import _overlap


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
def _cell_blocked(c, nx, cx, cy, pix):
    """Whether every pixel of ``pix`` meeting grid cell c (of nx a row, sides cx x cy) is
    marked by :func:`_mark_blocked`: then every
    point p of the cell lies within ``r_j + r_min - OVERLAP_TOL`` of some centre, i.e.
    ``phi(p) < r_min - OVERLAP_TOL``, and no disk of the packing's radii fits in the cell.
    (Pixels closed; one too many on a side where rounding leaves it unclear.)"""
    tiles, nbx, nby, hx, hy = pix.tiles, pix.nbx, pix.nby, pix.hx, pix.hy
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


@njit(cache=True, nogil=True, _nrt=False)
def _mark_blocked(xj, yj, rj, pix):
    """Mark the pixels of ``pix`` that lie wholly within ``rj + pix.rmin`` of the centre
    (xj, yj) (minus a safety margin): a centre anywhere in such a pixel overlaps disk j,
    whatever its radius (>= rmin).  Pixels come in tiles of 8 x 8, one uint64 a tile
    (``tiles``), and a tile whose 64 pixels are all marked gets its bit in ``full`` and
    leaves the list of open tiles (``ntl[:colnf[-1]]``, positions ``tpos``; ``colnf[j]``
    counts the open tiles of tile column j).  Rows wrap in y, columns in x when periodic
    (nbx and nby are multiples of 8)."""
    tiles, full, ntl, tpos, colnf = pix.tiles, pix.full, pix.ntl, pix.tpos, pix.colnf
    nbx, nby, hx, hy, periodic = pix.nbx, pix.nby, pix.hx, pix.hy, pix.periodic
    R = rj + pix.rmin - OVERLAP_TOL - 1e-7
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
def _skip_trials(rr, attempts, state, g, pix, ring):
    """The paper's rule for one disk, up to ``attempts`` uniform positions over the centre
    region D (the first free of overlap is kept), drawn without materialising the trials
    that land in full tiles (sure overlaps): with q the fraction of D covered by open tiles,
    the number of trials before the next one in an open tile is geometric, P(g) = (1-q)^g q,
    and that trial is uniform over (open tiles) ∩ D.  The number of trials used and the
    position kept have exactly the law of the literal rule (:func:`_uniform_trials`); only
    the random stream is spent differently.  Returns (px, py, trials used), px = -1 if none
    was free."""
    tiles, ntl, colnf, nbx, hx, hy = pix.tiles, pix.ntl, pix.colnf, pix.nbx, pix.hx, pix.hy
    tc = pix.tc
    (lx, ly), periodic = g.cells.box.lengths, g.cells.box.periodic[0]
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
            ng = np.log(1.0 - bits_to_double(u)) / lq
            if ng >= attempts - a:
                a = attempts
                break
            a += int(ng)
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
        if _overlap(px, py, rr, g, ring) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, a
        if a >= attempts:
            break
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, attempts


@njit(cache=True, nogil=True, _nrt=False)
def _uniform_trials(rr, attempts, state, g, pix, ring):
    """The paper's rule for one disk: up to ``attempts`` uniform positions, the first free of
    overlap is kept.  Returns (px, py, trials used), px = -1 if none was free.  The bitmap
of :func:`_mark_blocked` rejects most trials at the cost of one bit (mostly the tile's).  (A separate
    function without reference counting: called from the kernel's loop, every call to
    :func:`_overlap` would otherwise incref and decref its eight arrays.)"""
    tiles, full, nbx, nby, hx, hy = pix.tiles, pix.full, pix.nbx, pix.nby, pix.hx, pix.hy
    tc = pix.tc
    (lx, ly), periodic = g.cells.box.lengths, g.cells.box.periodic[0]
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
        if _overlap(px, py, rr, g, ring) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, a + 1
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, attempts


@njit(cache=True, nogil=True, _nrt=False)
def _trials(literal, rr, attempts, state, g, pix, ring):
    """One disk's uniform trials (grid g, bitmap pix): every one drawn (``literal``) or the
    sure failures skipped."""
    if literal:
        return _uniform_trials(rr, attempts, state, g, pix, ring)
    return _skip_trials(rr, attempts, state, g, pix, ring)
