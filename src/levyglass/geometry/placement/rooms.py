"""Room boxes: the quadtree boxes of a cell with a room proof that may hold room for the
current radius, built for a smaller radius so that they serve the next disks too.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from .free_radius import _CLOSE_MAX, _MAXD, _NFRAME, _bounds_with, _box_depth, _box_upper, _free_radius, _lower, _outside, _prune
from .cells import _alive_remove, _bucket_of, _drop_cell, _fen_add, _pool_compact, _rb_list
from .counters import IO_BB_CALLS, IO_BB_KILLS, IO_BOX_BUILDS, IO_LEAF_NEED, IO_POOL_NEED, IO_ROOM_BOXES
from .grid import _gather_cell
from .tuning import BB_TOL, _BIG


@njit(cache=True, nogil=True, _nrt=False)
def _box_cell(c, rr, k, deeper, reach, slack, floor, g, cl, bx, sc, io, nalive):
    """(Re)build the room boxes of live cell c for the current radius rr (index k): grid g,
    cells cl (nalive whole live ones), boxed cells bx, scratch sc, counters io.

    A whole cell, or a boxed one whose room proof a disk voided (``bbst == 0``), first gets
    one from the branch and bound, or is killed with its sharp key.  Its boxes are computed
    for a radius rb a little below rr (``slack``, :data:`_CACHE_SLACK` or
    :data:`_CACHE_SLACK_TRIALS`, times the room's excess radius), so
    they cover the cell's room for every radius >= rb; the cell is listed in the rb bucket
    of the first radius below rb, where they are rebuilt.  ``deeper``: the cell's boxes
    kept failing: a fresh proof, and a level finer if the room is as large as thought.
    The room proof (bbst, blo), extra depth (xd), boxes' offset (coff), rb bucket (rbl)
    and rb (rbs) are kept by slot: only boxed cells have them.
    Returns (code, nalive): 0 killed, 1 boxed, 2 leaf buffer too small (size in io[IO_LEAF_NEED]),
    3 pool too small (io[IO_POOL_NEED]), 4 no free slot, 5 no free rb-bucket entry; on 2-5 nothing was
    changed but the key."""
    # phi <= f* <= key[c] all over the cell (the key is an upper bound; 1e-6 covers the
    # keys set to lo, at most 2 BB_TOL below): disks whose surface stays farther than that
    # from the cell are nearest nowhere in it, so the gathering, the branch and bound's cap
    # and the room boxes need reach no farther
    nx, lx = g.cells.shape[0], g.cells.box.lengths[0]
    cx, cy = g.cells.size
    key, apos, rad, gt = cl.key, cl.apos, cl.rad, cl.gt
    sw, fw, fst = bx.slot_weight, bx.weight_tree, bx.slot_counts
    bbst, blo, xd, coff = bx.room_proved, bx.room_phi, bx.extra_depth, bx.pool_offset
    rbl, pool, pst = bx.rb_bucket, bx.pool, bx.pool_length
    gx, gy, gr, leafx, leafy, leafd = sc.gx, sc.gy, sc.gr, sc.leafx, sc.leafy, sc.leafd
    if key[c] + 1e-6 < reach:
        reach = key[c] + 1e-6
    boxed = apos[c] <= -2
    if not boxed and fst[0] == 0 and fst[2] >= sw.shape[0]:
        return 4, nalive
    if bx.rb_entry_state[0] < 0 and bx.rb_entry_state[1] >= bx.rb_entry_cell.shape[0]:
        return 5, nalive
    sl = -2 - apos[c] if boxed else -1
    proof = boxed and bbst[sl] != 0
    slab = not g.cells.box.periodic[0]
    ix = c % nx
    iy = c // nx
    m = -1
    xe = 0  # extra depth (beyond the room's size) of the boxes, kept only if they are built
    if proof and not deeper:
        lo = blo[sl]
    else:
        # a room proof; when the boxes kept failing, a fresh one too: a disk placed beyond
        # reach since the last (which keeps the proof) may still have shrunk the room
        m = _gather_cell(c, reach, g, sc)
        io[IO_BB_CALLS] += 1
        lo, hi = _free_radius(ix * cx, iy * cy, cx, cy, rr, reach, gx, gy, gr, m, slab, lx,
                              BB_TOL, rad, gt, k, sc.heap, sc.lst)
        if hi < key[c]:
            key[c] = hi
        if lo <= rr:
            io[IO_BB_KILLS] += 1
            if hi > rr and hi - lo <= 2.0 * BB_TOL:
                # undecided to BB_TOL: a room that narrow counts as none until the radius
                # falls below lo (with radii closer than BB_TOL, as at r_max = 1500 and
                # alpha = 2.8, key hi would revive the cell at every next radius)
                key[c] = lo
            return 0, _drop_cell(c, k, cl, bx, nalive)
        if deeper and proof and lo - rr > 0.5 * (blo[sl] - rr):
            xe = xd[sl] + 1  # the room is as large as thought: the boxes were too coarse
    e = lo - rr
    rb = rr - max(slack * e, floor) if e > 0.0 else rr
    dd = _box_depth(lo - rb, np.sqrt(cx * cx + cy * cy)) + xe
    if dd > _MAXD:
        # refined to the limit and still failing: a room that narrow counts as none
        if rr < key[c]:
            key[c] = rr
        return 0, _drop_cell(c, k, cl, bx, nalive)
    if m < 0:
        m = _gather_cell(c, reach, g, sc)
    x0 = ix * cx
    y0 = iy * cy
    cnt = _room_boxes(x0, y0, cx, cy, rb, reach, gx, gy, gr, m, slab, lx, dd,
                      leafx, leafy, leafd, 0, sc.stack, sc.lst)
    if cnt > leafx.shape[0]:
        io[IO_LEAF_NEED] = 2 * cnt
        return 2, nalive
    if cnt == 0:
        # every box is bounded by rb: so is the free radius
        if rb < key[c]:
            key[c] = rb
        return 0, _drop_cell(c, k, cl, bx, nalive)
    plen = pst[0]
    if plen + 1 + cnt > pool.shape[0]:
        plen = _pool_compact(pool, plen, coff, apos)
        pst[0] = plen
        # still full after compaction: grow by half (not double: the pool is the largest
        # work array at r_max = 1500, alpha = 2.8, and old and new live at once while it grows)
        if (3 * (plen + 1 + cnt)) // 2 > pool.shape[0]:
            io[IO_POOL_NEED] = (3 * (plen + 1 + cnt)) // 2
            return 3, nalive
    io[IO_ROOM_BOXES] += cnt
    io[IO_BOX_BUILDS] += 1
    o = plen
    pool[o] = (cnt << 32) | c
    w = 0.0
    icx = 1.0 / cx
    icy = 1.0 / cy
    for t in range(cnt):
        d = leafd[t]
        scale = 2.0 ** d
        bxi = int(np.floor((leafx[t] - x0) * icx * scale + 0.5))
        byi = int(np.floor((leafy[t] - y0) * icy * scale + 0.5))
        pool[o + 1 + t] = d | (bxi << 5) | (byi << 34)
        w += bx.box_area[d]
    pst[0] = o + 1 + cnt
    if boxed:
        _fen_add(fw, sl, w - sw[sl])
        sw[sl] = w
    else:
        nalive = _alive_remove(c, cl, nalive)
        if fst[0] > 0:
            fst[0] -= 1
            sl = bx.free_slots[fst[0]]
        else:
            sl = fst[2]
            fst[2] += 1
        bx.slot_cell[sl] = c
        sw[sl] = w
        _fen_add(fw, sl, w)
        apos[c] = -2 - sl
        fst[1] += 1
        rbl[sl] = -1
    fst[3] += 1
    cl.rej[c] = 0
    bbst[sl] = 1
    blo[sl] = lo
    xd[sl] = xe
    coff[sl] = o
    bx.rb_radius[sl] = rb
    b = _bucket_of(rb, rad, gt, k + 1)
    if b < rad.shape[0]:
        _rb_list(c, b, apos, bx)
    else:
        rbl[sl] = -1
    return 1, nalive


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
def _room_boxes(x0, y0, w, h, rr, cap, gx, gy, gr, m, slab, lx, dmax, ox, oy, od, nout, st, lst):
    """Sub-boxes of the rectangle that may hold centres with phi > rr: every box of depth
    ``dmax`` (side 2**-dmax of the rectangle's) whose upper bound exceeds rr, or a coarser box
    whose lower bound already does (all of it is room).  Their union contains the whole
    room.  Appends (x, y, depth) to ox, oy, od from index ``nout`` while there is space and
    returns the new count (which may exceed the space: then call again with larger arrays).
    ``st``: the depth-first stack (:class:`Stack`); ``lst``: the disk lists."""
    sx = st.x
    sy = st.y
    sd = st.d
    ss = st.s
    sn = st.n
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
