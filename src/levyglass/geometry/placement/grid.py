"""The overlap grid: per cell a covering disk and a boundary list; inserting a disk, the
exact overlap test, and gathering the disks near a region.

A cell's record is four int32 in ``cell_lists`` (16 bytes: four cells a cache line), ``cell_lists[4c]``
the cover and ``cell_lists[4c + 1 : 4c + 4]`` the first three disks of its boundary list in the
order they came; from a fourth on, the third slot holds ``-2 - e`` for the entry ``e`` of
a linked list in ``chain`` (``chain[2e]`` the disk, ``chain[2e + 1]`` the next entry) that holds
the third disk and those after it, newest first.  Nearly every cell of a packing lists at
most three disks (alpha = 2.8, r_max = 300, cells of 1.9 r_min: 99.2 % of the entries),
so reading a cell's list is one load, and the reads of its disks are independent of each
other: not a chain of cache misses, as with a linked list alone (BENCHMARKS.md: the
alpha = 2.8, r_max = 1500 packing 13 % faster).  Every reader visits a cell's disks newest
first (the chain, then the slots backwards), the order of a plain linked list.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from ..box import classify_cell
from .tuning import _BIG, _RING_CELLS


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
def _count_cells(xi, yi, ri, g):
    """The cells of grid g that the boundary of disk (xi, yi, ri) crosses."""
    (nx, ny), (cx, cy) = g.cells.shape, g.cells.size
    ix0, ix1 = _xrange(xi, ri, cx, nx, g.cells.box.periodic[0])
    iy0, iy1 = _yrange(yi, ri, cy, ny)
    m = 0
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            if classify_cell(xi, yi, ri, ix, iy, cx, cy, g.insert_tol) == 1:
                m += 1
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _insert(i, xi, yi, ri, g, nent):
    """List disk ``i`` in the cells of grid g its boundary crosses (list entries from
    ``nent`` on, at most two a cell: returns the new count), mark the cells it covers."""
    cell_lists, chain, tol = g.cell_lists, g.chain, g.insert_tol
    (nx, ny), (cx, cy) = g.cells.shape, g.cells.size
    ix0, ix1 = _xrange(xi, ri, cx, nx, g.cells.box.periodic[0])
    iy0, iy1 = _yrange(yi, ri, cy, ny)
    for iy in range(iy0, iy1 + 1):
        jy = iy % ny
        for ix in range(ix0, ix1 + 1):
            k = classify_cell(xi, yi, ri, ix, iy, cx, cy, tol)
            if k == 0:
                continue
            c = jy * nx + (ix % nx)
            if k == 1:
                nent = _list_add(cell_lists, chain, c, i, nent)
            else:
                cell_lists[_HC * c] = i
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


#: int32 a cell in the grid's ``cell_lists``: the cover and three list slots (module docstring).
_HC = 4


def empty_cells(ncell):
    """The ``cell_lists`` of a grid of ``ncell`` cells with no disk: no cover, empty lists."""
    return np.full(_HC * ncell, -1, dtype=np.int32)


@njit(cache=True, nogil=True, inline="always")
def _list_add(cell_lists, chain, c, i, nent):
    """Add disk i to cell c's boundary list (module docstring): a free slot, or an entry
    of the chain (two when the third slot's disk moves into it); returns the new count of
    entries (``nent`` those used before)."""
    b = _HC * c
    if cell_lists[b + 1] < 0:
        cell_lists[b + 1] = i
    elif cell_lists[b + 2] < 0:
        cell_lists[b + 2] = i
    elif cell_lists[b + 3] == -1:
        cell_lists[b + 3] = i
    else:
        s = cell_lists[b + 3]
        if s >= 0:
            # the fourth disk: the third moves into the chain, at its end
            chain[2 * nent] = s
            chain[2 * nent + 1] = -1
            nxt = nent
            nent += 1
        else:
            nxt = -2 - s
        chain[2 * nent] = i
        chain[2 * nent + 1] = nxt
        cell_lists[b + 3] = -2 - nent
        nent += 1
    return nent


@njit(cache=True, nogil=True, inline="always")
def _list_head(cell_lists, chain, c):
    """The first of cell c's listed disks (newest first) as a cursor ``(j, e, s)``: j the
    disk (-1: the list is empty), e the chain entry after it, s the slot after the chain
    (read by :func:`_list_next`)."""
    b = _HC * c
    t = cell_lists[b + 3]
    if t < -1:
        e = -2 - t
        return chain[2 * e], chain[2 * e + 1], 2
    if t >= 0:
        return t, -1, 2
    j = cell_lists[b + 2]
    if j >= 0:
        return j, -1, 1
    return cell_lists[b + 1], -1, 0


@njit(cache=True, nogil=True, inline="always")
def _list_next(cell_lists, chain, c, e, s):
    """The cursor after ``(j, e, s)`` of :func:`_list_head` (j = -1 past the end)."""
    if e >= 0:
        return chain[2 * e], chain[2 * e + 1], s
    if s > 0:
        return cell_lists[_HC * c + s], -1, s - 1
    return -1, -1, 0


@njit(cache=True, nogil=True, inline="always")
def _walk_next(cell_lists, chain, c, e, ls):
    """A walk of cell c that starts at its cover, ``(cell_lists[_HC * c], -1, -1)``: the next disk
    as :func:`_list_next`'s cursor (the list's head after the cover; j = -1 past the end)."""
    if ls < 0:
        return _list_head(cell_lists, chain, c)
    return _list_next(cell_lists, chain, c, e, ls)


@njit(cache=True, nogil=True, inline="always")
def _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
    dx = _near(x[j] - px, perx, hx)
    dy = _near(y[j] - py, ly, hy)
    s = rr + r[j] - tol
    return s > 0.0 and dx * dx + dy * dy < s * s


@njit(cache=True, nogil=True, inline="always")
def _list_hit(c, px, py, rr, x, y, r, cell_lists, chain, perx, hx, ly, hy, tol):
    """The first disk of cell c's list that :func:`_hits`, or -1."""
    j, e, ls = _list_head(cell_lists, chain, c)
    while j >= 0:
        if _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
            return j
        j, e, ls = _list_next(cell_lists, chain, c, e, ls)
    return -1


@njit(cache=True, nogil=True, inline="always")
def _row_cells(iy, jx0, jx1, c0, px, py, rr, x, y, r, cell_lists, chain, nx, cx, cy, ny, perx, hx, ly, hy,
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
        j = cell_lists[_HC * c]
        if j >= 0 and _hits(j, px, py, rr, x, y, r, perx, hx, ly, hy, tol):
            return j
        j = _list_hit(c, px, py, rr, x, y, r, cell_lists, chain, perx, hx, ly, hy, tol)
        if j >= 0:
            return j
    return -1


@njit(cache=True, nogil=True, inline="always")
def _overlap(px, py, rr, g, ring):
    """:func:`_overlap_f` on the fields of grid g."""
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    return _overlap_f(px, py, rr, g.x, g.y, g.r, g.cell_lists, g.chain, nx, ny, cx, cy, lx, ly,
                      g.cells.box.periodic[0], g.tol, ring)


@njit(cache=True, nogil=True, _nrt=False)
def _overlap_f(px, py, rr, x, y, r, cell_lists, chain, nx, ny, cx, cy, lx, ly, periodic, tol, ring):
    """Id of a disk of grid g that a disk of radius ``rr`` centred at (px, py) would
    overlap, or -1.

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
    if cell_lists[_HC * c0] >= 0:
        return cell_lists[_HC * c0]
    j = _list_hit(c0, px, py, rr, x, y, r, cell_lists, chain, perx, hx, ly, hy, tol)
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
                j = _row_cells(iy, la, rb, c0, px, py, rr, x, y, r, cell_lists, chain, nx, cx, cy, ny,
                               perx, hx, ly, hy, tol)
                if j >= 0:
                    return j
                continue
            lb = min(int(np.floor((px - wi) / cx)), rb)
            ra = max(int(np.floor((px + wi) / cx)), la)
            if lb + 1 >= ra:
                lb = rb  # the two arcs' cells touch: one run
            j = _row_cells(iy, la, lb, c0, px, py, rr, x, y, r, cell_lists, chain, nx, cx, cy, ny,
                           perx, hx, ly, hy, tol)
            if j >= 0:
                return j
            if lb < rb:
                j = _row_cells(iy, ra, rb, c0, px, py, rr, x, y, r, cell_lists, chain, nx, cx, cy, ny,
                               perx, hx, ly, hy, tol)
                if j >= 0:
                    return j
        return -1
    for iy in range(iy0, iy1 + 1):
        j = _row_cells(iy, ix0, ix1, c0, px, py, rr, x, y, r, cell_lists, chain, nx, cx, cy, ny, perx,
                       hx, ly, hy, tol)
        if j >= 0:
            return j
    return -1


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
def _gather(x0, y0, w, h, reach, g, gather_stamp, gcount, gx, gy, gr):
    """Disks of grid g whose surface comes within ``reach`` of the rectangle [x0, x0+w] x
    [y0, y0+h], as centres in the rectangle's frame (x0, y0 as given, not wrapped) in gx,
    gy, gr; ``gather_stamp`` marks those listed with ``gcount``.  Every periodic image within
    reach is listed, so that boxes as narrow as 2 r_max stay exact.  Returns how many (the
    buffers must be long enough: see the caller)."""
    x, y, r, cell_lists, chain = g.x, g.y, g.r, g.cell_lists, g.chain
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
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
            j, e, ls = cell_lists[_HC * c], -1, -1  # the cover, then the list
            while True:
                if j >= 0 and gather_stamp[j] != gcount:
                    gather_stamp[j] = gcount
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
                j, e, ls = _walk_next(cell_lists, chain, c, e, ls)
                if j < 0:
                    break
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _gather_cell(c, reach, g, sc):
    """:func:`_gather` for grid cell ``c`` into the buffers of :class:`Scratch` ``sc``, under
    a new stamp (``sc.current_stamp[0] += 1``); returns how many disks there are.  The kernel sizes the
    buffers from a bound before each disk (:func:`_gbuffers`), so more than they hold is an
    internal error."""
    sc.current_stamp[0] += 1
    nx = g.cells.shape[0]
    cx, cy = g.cells.size
    m = _gather((c % nx) * cx, (c // nx) * cy, cx, cy, reach, g, sc.gather_stamp,
                sc.current_stamp[0], sc.gx, sc.gy, sc.gr)
    if m > sc.gx.shape[0]:
        raise RuntimeError("levyglass: the gather bound was exceeded")
    return m


@njit(cache=True, nogil=True)
def _grown(a, size, keep, fill):
    """A new array of ``size`` entries (a's dtype): a's first ``keep``, then ``fill``."""
    out = np.empty(size, dtype=a.dtype)
    out[:keep] = a[:keep]
    out[keep:] = fill
    return out


@njit(cache=True, nogil=True, _nrt=False)
def _wrap(v, period):
    v = v - period * np.floor(v / period)
    if v >= period:
        v -= period
    if v < 0.0:
        v = 0.0
    return v
