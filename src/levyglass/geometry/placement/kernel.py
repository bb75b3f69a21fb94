"""The placement kernel: one disk's sampling from the free region (:func:`_free_disk`), the
disk loop (:func:`_disks`) and its restartable driver (:func:`_pack_kernel`).
"""

from __future__ import annotations


import numpy as np
from numba import njit

from ...rng import next_double
from ..params import OVERLAP_TOL
from .free_radius import _gbuffers
from .cells import _alive_add, _bucket_of, _bucket_put, _build_cells, _fen_build, _fen_find, _kill_around, _rb_list
from .close_and_roll import _move_close, _roll
from .counters import (FIO_NAMES, FIO_REVIVALS, FIO_TRIALS, IO_BB_CALLS, IO_BOX_BUILDS,
                       IO_COVER_DRAWS, IO_D_TRIALS, IO_LEAF_NEED, IO_NAMES, IO_PIXEL_KILLS,
                       IO_POOL_NEED, IO_TREE_REBUILDS, S_BB_CALLS, S_BOXED_CELLS, S_BOX_BUILDS,
                       S_BOX_REBUILDS, S_BUFFER_GROWS, S_CELLS_FROM, S_FILL_REACHED, S_FULL_TESTS,
                       S_LIVE_CELLS, S_PIXEL_TESTS, S_PLACED, S_POOL_LENGTH, S_POOL_SIZE,
                       S_PROGRESS, S_REDOS, S_REVIVALS, S_SKIPPED, S_TRIALS, S_TRIED, _IO_OF_S, _K,
                       _M, _NALIVE, _NEED, _NENT, _NKS, _NREV, _PHASE_A, _PLACED, _REACHED, _REDO,
                       _SKIPPED, _S_OF_IO, _TRIALS, _TRIED, _USED)
from .grid import _count_cells, _grown, _hits, _insert, _overlap, _wrap
from .pixels import _cell_blocked, _mark_blocked, _trials
from .rooms import _box_cell
from .state import Boxes, Counters, Grid, Scratch, _boxes, _scratch
from .tuning import _BB_AFTER, _BIG, _BOX_REJ, _CACHE_FLOOR_TRIALS, _CACHE_SLACK, _CACHE_SLACK_TRIALS, _EPS_HI, _EPS_LO, _Q_ROUND, _REACH


@njit(cache=True, nogil=True, _nrt=False)
def _free_disk(k, rr, reach, att, ring, state, g, pix, cl, bx, sc, ct, nalive):
    """"Free", phase B: draw the position of disk k (radius rr) uniformly over where it fits
    (grid g, pixels pix, cells cl with nalive whole live ones, boxed cells bx, scratch sc,
    counters ct; ``state`` the random stream).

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
    no boxed cell (rounding) is a failed trial of that measure.  fio[FIO_TRIALS] counts the trials
    used, counted or drawn (when a work array must grow too: the caller goes on with
    the rest)."""
    ox, oy, orr, tol = g.x, g.y, g.r, g.tol
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
    rad, key, alive, apos, bhead, bnext = cl.rad, cl.key, cl.alive, cl.apos, cl.bhead, cl.bnext
    inb, rej = cl.inb, cl.rej
    sw, fw, fst = bx.slot_weight, bx.weight_tree, bx.slot_counts
    scell, coff, pool = bx.slot_cell, bx.pool_offset, bx.pool
    rb_heads, rbl, rbs = bx.rb_heads, bx.rb_bucket, bx.rb_radius
    ent_c, ent_n, est = bx.rb_entry_cell, bx.rb_entry_next, bx.rb_entry_state
    w4, h4 = bx.box_area, bx.box_side
    io, fio = ct.io, ct.fio
    n = rad.shape[0]
    slab = not periodic
    slack = _CACHE_SLACK if att < 0 else _CACHE_SLACK_TRIALS
    floor = 0.0 if att < 0 else _CACHE_FLOOR_TRIALS
    px = 0.0
    py = 0.0
    # revive the cells whose key exceeds this radius (those whose pixels are all marked
    # are dead for good instead)
    c = bhead[k]
    bhead[k] = -1
    while c >= 0:
        fio[FIO_REVIVALS] += 1
        cn = bnext[c]
        inb[c] = 0
        bnext[c] = -1
        if key[c] > rr:
            if _cell_blocked(c, nx, cx, cy, pix):
                key[c] = rad[n - 1] - OVERLAP_TOL
                io[IO_PIXEL_KILLS] += 1
            else:
                nalive = _alive_add(c, cl, nalive)
                rej[c] = 0
        else:
            _bucket_put(c, k + 1, cl)
        c = cn
    if fst[3] > sw.shape[0]:
        _fen_build(fw, sw)
        fst[3] = 0
    # boxes computed for a radius above this one no longer cover their rooms: rebuild
    code = 1
    while rb_heads[k] >= 0:
        e = rb_heads[k]
        c = ent_c[e]
        rb_heads[k] = ent_n[e]
        ent_n[e] = est[0]
        est[0] = e
        if apos[c] > -2 or rbl[-2 - apos[c]] != k:
            continue  # left behind when c was listed anew (or unboxed)
        sl = -2 - apos[c]
        rbl[sl] = -1
        if rbs[sl] > rr:
            ct.stats[S_BOX_REBUILDS] += 1
            code, nalive = _box_cell(c, rr, k, False, reach, slack, floor, g, cl, bx, sc, io, nalive)
            if code >= 2:
                # back on this list (in the entry just freed): again after the growth
                _rb_list(c, k, apos, bx)
                break
        else:
            b = _bucket_of(rbs[sl], rad, cl.gt, k + 1)
            if b < n:
                _rb_list(c, b, apos, bx)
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
                fio[FIO_TRIALS] += att  # no room: every trial left fails
            return 0, nalive, px, py  # no room left for this radius
        wb = fw[ns] if nb > 0 else 0.0
        if wb < 0.0:
            wb = 0.0
        tot = nalive + wb  # |S| in cells
        ind = False
        if tmode:
            if used >= att or span <= 0.0:
                fio[FIO_TRIALS] += att
                return 0, nalive, px, py  # the attempts ran out
            if nb > 0 and fw[0] > _Q_ROUND * tot:
                # the tree's rounding could bias |S| (so q) by more than _Q_ROUND: rebuild
                _fen_build(fw, sw)
                fst[3] = 0
                io[IO_TREE_REBUILDS] += 1
                continue
            # q = |S| / |D|: the trials before the next one in S are sure failures,
            # geometric, P(g) = (1 - q)^g q (S changes only after a trial in S)
            q = tot * cxy / dsz
            if q < 1.0:
                ng = np.log(1.0 - next_double(state)) / np.log1p(-q)
                if ng >= att - used:
                    fio[FIO_TRIALS] += att
                    return 0, nalive, px, py
                used += int(ng)
            else:
                ind = True  # S larger than D: a plain uniform trial over D
                io[IO_D_TRIALS] += 1
            used += 1
            io[IO_COVER_DRAWS] += 1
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
                        fio[FIO_TRIALS] += 1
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
                side = h4[b & 31]
                px = (c % nx + (((b >> 5) & 0x1FFFFFFF) + next_double(state)) * side) * cx
                py = (c // nx + ((b >> 34) + next_double(state)) * side) * cy
        if not tmode:
            fio[FIO_TRIALS] += 1
        if py >= ly:
            py -= ly
        if slab and (px < rr or px > lx - rr):
            j = -2
        elif jlast >= 0 and _hits(jlast, px, py, rr, ox, oy, orr, perx, hlx, ly, hly, tol):
            j = jlast  # the disk that rejected the last trial: most often it does again
        else:
            j = _overlap(px, py, rr, g, ring)
            if j == -1:
                if tmode:
                    fio[FIO_TRIALS] += used
                return 1, nalive, px, py
            jlast = j
        if ind and apos[c] < 0:
            continue  # a trial over D outside the whole live cells: no cell to refine
        if rej[c] < 255:
            rej[c] += 1
        if rej[c] >= (_BOX_REJ if inbox else _BB_AFTER):
            rej[c] = 0
            code, nalive = _box_cell(c, rr, k, inbox, reach, slack, floor, g, cl, bx, sc, io, nalive)
    if tmode:
        fio[FIO_TRIALS] += used  # a work array must grow: the caller goes on with the trials left
    return code, nalive, px, py


#: "free": the uniform trials a disk as wide as the slab makes on its centre line (the
#: saturated rule's law there, unless less than ~1e-6 of the line is free; only the first
#: disk of an R_S = 2 slab meets it, in an empty box)
_LINE_TRIALS = 10**7


@njit(cache=True, nogil=True, _nrt=False)
def _disks(ks, fa, run, rmin0, state, g, pix, cl, bx, sc, ct):
    """The disk loop of :func:`_pack_kernel` (settings ``run``, rmin0 the smallest radius in
    the box, the state records), from the state in ``ks`` and ``fa``, to the end
    (returns 0) or until a work array must grow (returns its code, with the state saved and
    the disk to be sampled afresh: 2-5 as :func:`_box_cell`'s, 6 the list entries for
    ``ks[_NEED]`` more, 7 the gathering buffers for ``ks[_NEED]`` disks; "trials" goes on
    with the ``attempts - ks[_USED]`` trials the disk has left).  ``cover``: "trials" with
    the free-region cells as the cover of its trials (phase B of :func:`_free_disk`)."""
    rad = cl.rad
    ox, oy, orr = g.x, g.y, g.r
    (cx, cy), (lx, ly) = g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
    free, method, attempts, fill_area = run.free, run.method, run.attempts, run.fill_area
    head_trials, literal = run.head_trials, run.literal
    stats, io, fio = ct.stats, ct.io, ct.fio
    gc, gather_stamp = sc.current_stamp, sc.gather_stamp
    n = rad.shape[0]
    slab = not periodic
    cap = g.chain.shape[0] // 2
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
    cells = free or run.cover
    code = 0
    while True:
        if not redo:
            k += 1
            used = 0  # trials the disk has used
        if k >= n:
            break
        if gc[0] > 2_000_000_000:
            for t in range(m):  # the rows of disks placed (the others were never stamped)
                gather_stamp[t] = 0
            gc[0] = 0
        if area >= fill_area:
            reached = 1
            break
        rr = rad[k]
        ring = rr <= fa[1]  # no disk in the box smaller (only fixed disks can be)
        if (k & 1023) == 0:
            stats[S_PROGRESS] = k  # progress, read by the caller's thread
            stats[S_LIVE_CELLS] = nalive
            stats[S_BOXED_CELLS] = bx.slot_counts[1]
            stats[S_POOL_LENGTH] = bx.pool_length[0]
            stats[S_POOL_SIZE] = bx.pool.shape[0]
            stats[S_BB_CALLS] = io[IO_BB_CALLS]
            stats[S_BOX_BUILDS] = io[IO_BOX_BUILDS]
        if not redo:
            tried += 1
        redo = False
        # list entries for the disk, if placed (a bound on twice the cells its boundary
        # crosses: a cell's fourth disk moves its third into the chain too)
        need = 8 * (int(2 * rr / cx) + int(2 * rr / cy) + 6)
        if nent + need > cap:
            ks[_NEED] = need
            code = 6
            redo = True
            break
        ok = False
        px = 0.0
        py = 0.0
        # a disk as wide as the slab (R_S = 2: lx = 2 r): its centre range is the single
        # line x = lx / 2, of zero area, which no sampler of areas can draw from; the
        # literal rule's trials land on it (x = r + u * 0), so this disk takes them: all
        # its attempts; "free" (uniform over the line's free part), _LINE_TRIALS of them
        line = slab and lx - 2.0 * rr == 0.0
        if phase_a or not cells or line:
            # uniform trials over the open tiles: all the disk's attempts ("trials" without
            # the free-region cells), or its first trials (phase A; "trials": its attempts if
            # fewer)
            h = attempts if not cells else (head_trials if free else min(head_trials, attempts))
            if line:
                h = _LINE_TRIALS if free else attempts - used
            px, py, a = _trials(literal or line, rr, h, state, g, pix, ring)
            trials += a
            used += a
            ok = px >= 0.0
            if phase_a and not ok:
                # rooms got small: build the free-region cells from the packing so far
                phase_a = False
                nalive = _build_cells(rr, k, m, g, cl, pix, io)
                stats[S_CELLS_FROM] = k
        if cells and not ok:
            reach = rr + _REACH * (cx + cy) + 1e-6
            # images of disks whose surface comes within reach of a cell: each holds a disk
            # of radius rmin0 within reach + 2 rmin0 of the cell, and those are disjoint
            rho = reach + 2.0 * rmin0
            gbound = int(1.05 * (cx * cy + 2.0 * rho * (cx + cy) + np.pi * rho * rho)
                         / (np.pi * rmin0 * rmin0)) + 16
            if gbound > sc.gx.shape[0]:
                ks[_NEED] = gbound
                code = 7
                redo = True
                break
            # (called with no trial left too: it revives the cells of this radius's bucket)
            att = -1 if free else attempts - used
            code, nalive, px, py = _free_disk(k, rr, reach, att, ring, state, g, pix, cl, bx, sc,
                                              ct, nalive)
            trials += fio[FIO_TRIALS]
            used += fio[FIO_TRIALS]
            nrev += fio[FIO_REVIVALS]
            fio[FIO_TRIALS] = 0
            fio[FIO_REVIVALS] = 0
            ok = code == 1
            if code >= 2:
                redo = True  # a buffer was too small: grown by the caller, then afresh
                break
            code = 0
        if not ok:
            skipped += 1
            continue
        if method > 0 and m > 0:
            eps = _EPS_LO + (_EPS_HI - _EPS_LO) * next_double(state)
            qx, qy, nb = _move_close(px, py, rr, eps, g)
            if method == 2 and nb >= 0:
                sig = 1.0 if next_double(state) < 0.5 else -1.0
                qx, qy = _roll(qx, qy, rr, eps, nb, sig, g)
            if periodic:
                qx = _wrap(qx, lx)
            qy = _wrap(qy, ly)
            good = True
            if slab and (qx - rr < 0.0 or qx + rr > lx):
                good = False
            elif _overlap(qx, qy, rr, g, ring) != -1:
                good = False
            if good:
                px = qx
                py = qy
        ox[m] = px
        oy[m] = py
        orr[m] = rr
        nent = _insert(m, px, py, rr, g, nent)
        if cells and not phase_a:
            nalive = _kill_around(px, py, rr, rr, k, g, cl, bx, nalive)
        # the pixels: phase A's sure rejections, phase B's cells dead for good
        _mark_blocked(px, py, rr, pix)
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
def _regrown(code, ks, g, bx, sc, io):
    """The records after :func:`_disks` returned ``code`` (2-7): the work array it names
    grown, the record holding it built anew around it; returns (g, bx, sc)."""
    if code == 2 and io[IO_LEAF_NEED] > sc.leafx.shape[0]:
        nl = io[IO_LEAF_NEED]
        sc = Scratch(sc.gather_stamp, sc.current_stamp, sc.gx, sc.gy, sc.gr, sc.lst, sc.stack,
                     sc.heap, np.empty(nl), np.empty(nl), np.empty(nl, dtype=np.int64))
    elif code == 3:
        bx = Boxes(bx.slot_weight, bx.weight_tree, bx.slot_cell, bx.free_slots, bx.slot_counts,
                   bx.room_proved, bx.room_phi, bx.extra_depth, bx.pool_offset,
                   bx.rb_bucket, bx.rb_radius, bx.rb_heads,
                   bx.rb_entry_cell, bx.rb_entry_next, bx.rb_entry_state,
                   _grown(bx.pool, io[IO_POOL_NEED], bx.pool_length[0], 0), bx.pool_length,
                   bx.box_area, bx.box_side)
    elif code == 4:
        ns = bx.slot_weight.shape[0]
        s2 = 2 * ns
        sw = _grown(bx.slot_weight, s2, ns, 0.0)  # empty slots weigh nothing
        fw = np.zeros(s2 + 1)
        _fen_build(fw, sw)
        bx.slot_counts[3] = 0
        bx = Boxes(sw, fw, _grown(bx.slot_cell, s2, ns, -1), _grown(bx.free_slots, s2, ns, 0),
                   bx.slot_counts, _grown(bx.room_proved, s2, ns, 0), _grown(bx.room_phi, s2, ns, 0.0),
                   _grown(bx.extra_depth, s2, ns, 0), _grown(bx.pool_offset, s2, ns, 0),
                   _grown(bx.rb_bucket, s2, ns, -1), _grown(bx.rb_radius, s2, ns, 0.0),
                   bx.rb_heads, bx.rb_entry_cell, bx.rb_entry_next, bx.rb_entry_state,
                   bx.pool, bx.pool_length, bx.box_area, bx.box_side)
    elif code == 5:
        ne = bx.rb_entry_cell.shape[0]
        bx = Boxes(bx.slot_weight, bx.weight_tree, bx.slot_cell, bx.free_slots, bx.slot_counts,
                   bx.room_proved, bx.room_phi, bx.extra_depth, bx.pool_offset,
                   bx.rb_bucket, bx.rb_radius, bx.rb_heads,
                   _grown(bx.rb_entry_cell, 2 * ne, ne, 0), _grown(bx.rb_entry_next, 2 * ne, ne, 0),
                   bx.rb_entry_state, bx.pool, bx.pool_length, bx.box_area, bx.box_side)
    elif code == 6:
        cap = g.chain.shape[0] // 2
        cap = max(2 * cap, ks[_NENT] + ks[_NEED] + 1024)
        g = _with_chain(g, _grown(g.chain, 2 * cap, 2 * ks[_NENT], 0))
    elif code == 7:
        gx, gy, gr, lst = _gbuffers(ks[_NEED])
        sc = Scratch(sc.gather_stamp, sc.current_stamp, gx, gy, gr, lst, sc.stack, sc.heap,
                     sc.leafx, sc.leafy, sc.leafd)
    return g, bx, sc


@njit(cache=True, nogil=True)
def _with_chain(g, chain):
    """Grid g with the list entries ``chain`` (grown)."""
    return Grid(g.x, g.y, g.r, g.cell_lists, chain, g.cells, g.tol, g.insert_tol)


@njit(cache=True, nogil=True)
def _pack_kernel(rad, fixed_x, fixed_y, fixed_r, run, state, g, pix, cl, rb_heads, gather_stamp, stats):
    """Place disks of radii ``rad`` (descending) after the fixed disks (fixed_x, fixed_y, fixed_r).

    ``run``: the settings (:class:`Run`); ``state``: the random stream; ``g``, ``pix``,
    ``cl``: the overlap grid, the pixels and the free-region cells (:class:`Grid`,
    :class:`Pixels`, :class:`Cells`), and ``rb_heads``, ``gather_stamp`` the rb buckets and the
    gathering stamps, allocated (and initialised) by numpy in :func:`_kernel_records`, with
    huge pages where the system allows it; the kernel allocates the rest (:class:`Boxes`,
    :class:`Scratch`, :class:`Counters`).

    Writes the placed disks (fixed ones first) into g.x, g.y, g.r and returns how many.
    ``stats``: the counters named in :data:`S_NAMES` (slot ``S_<NAME>``):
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
    ``run.cover``: "trials" samples its trials through the free-region cells (see
    :func:`place_radii`'s ``sampler``).
    """
    cells = run.free or run.cover
    n = rad.shape[0]
    nf = fixed_x.shape[0]
    cap = g.chain.shape[0] // 2
    nent = 0
    rmin = pix.rmin
    nalive = 0
    sc = _scratch(gather_stamp, 256)
    r0 = rad[0] if n > 0 else 1.0
    rmin0 = rmin if nf == 0 else min(rmin, fixed_r.min())  # the smallest radius in the box
    bx = _boxes(rb_heads)
    # bb calls, room boxes, box builds, needs (leaf, pool), bb kills, pixel kills, tree
    # rebuilds, "trials"' trials drawn from the cover and over D; trials and revivals of
    # _free_disk
    ct = Counters(stats, np.zeros(len(IO_NAMES), dtype=np.int64),
                  np.zeros(len(FIO_NAMES), dtype=np.int64))
    io = ct.io
    # "free" (and "trials" with the cover sampler) starts with plain trials (phase A) when
    # head_trials > 0; the free-region cells are built when a disk first fails them (phase B)
    phase_a = cells and run.head_trials > 0
    if cells and not phase_a:
        nalive = _build_cells(r0, 0, 0, g, cl, pix, io)
    m = 0
    area = 0.0
    for i in range(nf):
        g.x[m] = fixed_x[i]
        g.y[m] = fixed_y[i]
        g.r[m] = fixed_r[i]
        need = 2 * _count_cells(fixed_x[i], fixed_y[i], fixed_r[i], g)
        if nent + need > cap:
            cap = max(2 * cap, nent + need + 1024)
            g = _with_chain(g, _grown(g.chain, 2 * cap, 2 * nent, 0))
        nent = _insert(m, fixed_x[i], fixed_y[i], fixed_r[i], g, nent)
        if cells and not phase_a:
            nalive = _kill_around(fixed_x[i], fixed_y[i], fixed_r[i], r0, -1, g, cl, bx, nalive)
        _mark_blocked(fixed_x[i], fixed_y[i], fixed_r[i], pix)
        area += np.pi * fixed_r[i] * fixed_r[i]
        m += 1
    # the disk loop runs in _disks, which allocates nothing (so numba reference-counts none of
    # the arrays of the records it passes on, as it would in a loop that may reassign them):
    # when a work array must grow it returns a code, the array grows here (_regrown) and the
    # loop goes on (a disk interrupted is sampled afresh: rejection sampling keeps no memory,
    # so no law changes)
    ks = np.zeros(_NKS, dtype=np.int64)
    ks[_K] = -1
    ks[_M] = m
    ks[_NENT] = nent
    ks[_PHASE_A] = 1 if phase_a else 0
    ks[_NALIVE] = nalive
    # the disk area so far, and the smallest fixed disk (the overlap test's ring needs no
    # disk in the box smaller than the one tested)
    fa = np.array([area, fixed_r.min() if nf > 0 else _BIG])
    while True:
        code = _disks(ks, fa, run, rmin0, state, g, pix, cl, bx, sc, ct)
        if code == 0:
            break
        g, bx, sc = _regrown(code, ks, g, bx, sc, io)
        if code <= 5:
            stats[S_REDOS] += 1
        else:
            stats[S_BUFFER_GROWS] += 1  # grown before the disk was drawn
    m = ks[_M]
    area = fa[0]
    if area >= run.fill_area:
        reached = 1
    else:
        reached = ks[_REACHED]
    stats[S_PLACED] = ks[_PLACED]
    stats[S_SKIPPED] = ks[_SKIPPED]
    stats[S_TRIED] = ks[_TRIED]
    stats[S_TRIALS] = ks[_TRIALS]
    for t in range(len(_S_OF_IO)):
        stats[_S_OF_IO[t]] = io[_IO_OF_S[t]]
    stats[S_FILL_REACHED] = reached
    stats[S_REVIVALS] = ks[_NREV]
    stats[S_FULL_TESTS] = pix.tc[1]
    stats[S_PIXEL_TESTS] = pix.tc[0]
    if not cells:
        stats[S_CELLS_FROM] = -1
    elif ks[_PHASE_A]:
        stats[S_CELLS_FROM] = n  # never left phase A
    return m
