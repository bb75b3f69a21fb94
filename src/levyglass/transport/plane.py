"""The two-dimensional steps of a ray: what the walker loops leave to the dimension.

Why this module exists: a walker's loop (:mod:`levyglass.transport.kernels`) is the same
in any dimension -- draw an exponential, advance, tally, scatter -- while finding the first
disk hit, crossing disks, drawing a direction and meeting the walls are not.  This module
is the 2D implementation of those steps; :mod:`levyglass.transport.dimension` gives them
their dimension-free names and picks this module for a 2D :class:`~.records.RayCells`
(a 3D module would sit beside it with the same functions).  Positions, directions and
their reciprocals are tuples ``(x, y)``.

Finding the next disk.  The index lists in each cell the disks whose boundary crosses
it, so a walker in the turbid region can only enter a disk through a listed boundary.
:func:`cell_table` copies, cell by cell in the index's CSR order, the listed disks'
``[x, y, r**2]`` with each centre moved to the periodic image nearest to the cell.
:func:`first_hit` walks the cells along the segment (Amanatides-Woo) and tests the listed
disks; a disk listed in a cell may be entered beyond that cell, so the nearest candidate
is kept and accepted once its entry is no farther than the current cell's exit.
Ray/disk test with ``w = p - c``, ``b = w.u``, ``c2 = w.w - R^2``,
``D = R^2 - |w - b u|^2`` (the perpendicular form, accurate for near-tangent rays):
a miss if ``D <= 0``; if the walker is on or inside the disk (``c2 <= 0``) it enters at
t = 0 only when moving inward (``b < 0``), otherwise it is leaving and the disk is
ignored.  The disk just left is skipped in the next search (a line crosses a convex disk
once; it is recognised by its centre lying inside the candidate), which makes tangent
chords, exits and the 1e-4 gaps of close packings robust.

Directions: isotropic ones from von Neumann's rejection (no trigonometry).  The cell walk
reads one contiguous table (no ``items -> disk`` indirection, no image arithmetic), uses
unsigned indices (no negative-index code) and avoids unpredictable branches where they
cost most: one comparison for "moving towards the disk and not missing it", one for "the
walk may stop", branch-free direction constants.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from ..geometry.index import point_in_disk
from ..rng import bits_to_double, xoshiro_step
from .records import (INJ_LAMBERTIAN, INJ_NORMAL, ST_ENTRY_WALL, ST_FAR_WALL, ST_SCATTER, ST_STUCK,
                      RayCells)

__all__ = ["disk_table", "cell_table", "first_hit", "advance", "trace_segment", "entry_point",
           "injected_direction", "scattered_direction", "turbid_point", "origin", "wrap_slab", "ray_cells",
           "wrap_box", "unwrap", "moved", "displaced_norm2", "record_point"]

_INV32 = 1.0 / 4294967296.0
_xo = xoshiro_step
_u01 = bits_to_double


# ---------------------------------------------------------------------------- directions
@njit(cache=True, nogil=True, inline="always")
def _disk_point(s0, s1, s2, s3):
    """A point (a, b) uniform in the unit disk (0 excluded) from 32-bit halves of one draw
    each try, and q = a^2 + b^2: (a, b, q, state)."""
    while True:
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        a = float(bits >> uint64(32)) * _INV32 * 2.0 - 1.0
        b = float(bits & uint64(0xFFFFFFFF)) * _INV32 * 2.0 - 1.0
        q = a * a + b * b
        if q > 0.0 and q <= 1.0:
            return a, b, q, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _iso(s0, s1, s2, s3):
    """Isotropic unit vector without trigonometry (von Neumann): a point (a, b) uniform
    in the unit disk gives the angle 2*atan2(b, a), uniform on the circle."""
    a, b, q, s0, s1, s2, s3 = _disk_point(s0, s1, s2, s3)
    iq = 1.0 / q
    return (a * a - b * b) * iq, 2.0 * a * b * iq, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _iso_inv(s0, s1, s2, s3):
    """:func:`_iso` (the same draws and direction) with the reciprocals of the components
    for the cell walk: ``(ux, uy, 1/ux, 1/uy, state)``, the three divisions independent
    (``1/ux = q / (a^2 - b^2)``; inf for a zero component)."""
    a, b, q, s0, s1, s2, s3 = _disk_point(s0, s1, s2, s3)
    iq = 1.0 / q
    A = a * a - b * b
    B = 2.0 * a * b
    ux = A * iq
    uy = B * iq
    iux = q / A if ux != 0.0 else np.inf
    iuy = q / B if uy != 0.0 else np.inf
    return ux, uy, iux, iuy, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _recip(u):
    """``1 / u``, inf for 0."""
    return 1.0 / u if u != 0.0 else np.inf


@njit(cache=True, nogil=True, inline="always")
def _inject(mode, s0, s1, s2, s3):
    """First direction at x = 0 into the slab (ux > 0), by ``INJ_*`` code ``mode``."""
    if mode == INJ_NORMAL:
        return 1.0, 0.0, s0, s1, s2, s3
    if mode == INJ_LAMBERTIAN:
        # cosine-weighted: sin(theta) uniform in (-1, 1)
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        uy = 2.0 * _u01(bits) - 1.0
        ux = np.sqrt(1.0 - uy * uy)
        if ux <= 0.0:
            ux = 1e-300
        return ux, uy, s0, s1, s2, s3
    # uniform in angle over the inward half plane
    while True:
        ux, uy, s0, s1, s2, s3 = _iso(s0, s1, s2, s3)
        if ux != 0.0:
            break
    return abs(ux), uy, s0, s1, s2, s3


# ---------------------------------------------------------------------------- tables
def disk_table(centers, r):
    """The (n, 4) float64 table ``[x, y, r**2, r]`` of disks of ``centers`` (n, 2) and radii
    ``r`` (one cache line a disk instead of three scattered loads)."""
    d = np.empty((r.size, 4), dtype=np.float64)
    d[:, 0] = centers[:, 0]
    d[:, 1] = centers[:, 1]
    d[:, 2] = r * r
    d[:, 3] = r
    return d


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _fill_cells(disks, index, table):
    start, items = index.start, index.items
    nx, ny = index.grid.shape
    cx, cy = index.grid.size
    lx, ly = index.grid.box.lengths
    periodic = index.grid.box.periodic[0]
    m = 0
    hlx = 0.5 * lx
    hly = 0.5 * ly
    for jy in range(ny):
        ycw = (jy + 0.5) * cy
        for jx in range(nx):
            xcw = (jx + 0.5) * cx
            c = jy * nx + jx
            for k in range(start[c], start[c + 1]):
                j = items[k]
                xj = disks[j, 0]
                yj = disks[j, 1]
                dyc = yj - ycw
                if dyc > hly:
                    yj -= ly
                elif dyc < -hly:
                    yj += ly
                if periodic:
                    dxc = xj - xcw
                    if dxc > hlx:
                        xj -= lx
                    elif dxc < -hlx:
                        xj += lx
                table[m] = xj
                table[m + 1] = yj
                table[m + 2] = disks[j, 2]
                m += 3


def cell_table(disks, index):
    """The flat float64 table of ``len(index.items)`` rows ``[x, y, r**2]`` (row ``k`` at
    ``3 k``) in the index's CSR order: row ``k`` is disk ``index.items[k]`` of the
    :func:`disk_table` ``disks``, its centre moved to the periodic image nearest to the
    cell that lists it (see :func:`first_hit`).  The kernels read it instead of ``items``
    and the disks: one contiguous run of loads a cell, no image logic in the loop, 24 bytes
    an entry."""
    table = np.empty(3 * index.items.shape[0], dtype=np.float64)
    _fill_cells(disks, index, table)
    return table


# ---------------------------------------------------------------------------- the cell walk
@njit(cache=True, nogil=True, inline="always")
def first_hit(position, direction, inverse, tlim, left, cells):
    """First disk entered along ``p + t u``, ``0 <= t <= tlim`` (``tlim`` finite).

    Parameters
    ----------
    position : (float, float)
        Start (turbid region or on a boundary).  Its y may be outside ``[0, ly)``; in a
        periodic box so may its x.
    direction : (float, float)
        Unit direction u.
    inverse : (float, float)
        ``1 / u`` per axis (inf for a zero component).
    tlim : float
        Search length (units of r_min).
    left : (float, float)
        Centre of the disk image just left, skipped (inf: none).
    cells : RayCells

    Returns
    -------
    k, tin, tout, hit : int, float, float, (float, float)
        Entry hit (its disk is ``items[k]`` of the index; -1 if none), entry and exit
        distance along the ray and the centre of the image that is hit (in the frame of
        the start).
    """
    px, py = position
    ux, uy = direction
    iux, iuy = inverse
    (nx, ny), (cx, cy), (lx, ly) = cells.grid.shape, cells.grid.size, cells.grid.box.lengths
    icx, icy = cells.inverse_size
    d = _dirsetup(ux, uy, iux, iuy, cx, cy)
    k, tin, tout, hx, hy = _hit(px, py, ux, uy, d, tlim, left[0], left[1], cells.table,
                                cells.start, nx, ny, cx, cy, icx, icy, lx, ly,
                                cells.grid.box.periodic[0])
    return k, tin, tout, (hx, hy)


@njit(cache=True, nogil=True, inline="always")
def _dirsetup(ux, uy, iux, iuy, cx, cy):
    """The per-direction constants of the cell walk (one step has one direction):
    ``(iux, iuy, stx, sty, fx, fy, dtx, dty)`` -- cell steps (-1, 0, 1), 1 if the next
    boundary is the upper one, and the distance between boundaries (inf for a zero
    component).  Branch-free: the signs of a fresh direction are unpredictable."""
    fx = int(ux > 0.0)
    fy = int(uy > 0.0)
    stx = fx - int(ux < 0.0)
    sty = fy - int(uy < 0.0)
    dtx = cx * abs(iux)
    dty = cy * abs(iuy)
    return iux, iuy, stx, sty, fx, fy, dtx, dty


@njit(cache=True, nogil=True, inline="always")
def _hit(px, py, ux, uy, dirc, tlim, lcx, lcy, table, start, nx, ny, cx, cy, icx, icy,
         lx, ly, periodic):
    """The first disk entered (:func:`first_hit`), with the direction constants ``dirc`` of :func:`_dirsetup`.

    Notes
    -----
    The image of a listed centre is the one nearest to the cell (the index lists a disk in
    the cells its boundary crosses, and periods exceed 2 r_max + a cell), stored as such
    in ``table``: a row ``iy`` is ``jy + qy * ny`` with ``jy`` in [0, ny), and the walker is
    tested in the frame of the wrapped row, ``py - qy * ly``.  The disk just left is
    recognised by its centre ``(lcx, lcy)`` lying inside the candidate (disks do not
    overlap, and other images are a period away).  Indices are unsigned (no negative-index
    wrap code in the loop).
    """
    iux, iuy, stx, sty, fx, fy, dtx, dty = dirc
    ix = int(np.floor(px * icx))
    iy = int(np.floor(py * icy))
    tmx = ((ix + fx) * cx - px) * iux if stx != 0 else np.inf
    tmy = ((iy + fy) * cy - py) * iuy if sty != 0 else np.inf
    if iy >= 0 and iy < ny:
        qy = 0
        jy = iy
    else:
        qy = iy // ny
        jy = iy - qy * ny
    oy = qy * ly
    qx = 0
    ox = 0.0
    if periodic:
        if ix >= 0 and ix < nx:
            jx = ix
        else:
            qx = ix // nx
            jx = ix - qx * nx
        ox = qx * lx
    else:
        jx = min(max(ix, 0), nx - 1)
    # the walker, and the disk just left, in the frame of the wrapped cell
    wpx = px - ox
    wpy = py - oy
    wlx = lcx - ox
    wly = lcy - oy
    best = np.inf
    bout = np.inf
    bk = np.uint64(0)
    bwx = 0.0
    bwy = 0.0
    one = np.uint64(1)
    three = np.uint64(3)
    while True:
        c = np.uint64(jy * nx + jx)
        k = np.uint64(start[c]) * three
        k1 = np.uint64(start[c + one]) * three
        while k < k1:
            ex0 = table[k]
            ey0 = table[k + one]
            rr = table[k + np.uint64(2)]
            wx = wpx - ex0
            wy = wpy - ey0
            b = wx * ux + wy * uy
            ex = wx - b * ux
            ey = wy - b * uy
            d = rr - (ex * ex + ey * ey)
            # b >= 0: moving away from the centre (outside: a miss; inside: leaving);
            # d <= 0: the line misses the disk (or is tangent to it).  One comparison
            # for b < 0 and d > 0: the outcome is unpredictable, so one branch, not two.
            if min(-b, d) > 0.0:
                sq = np.sqrt(d)
                c2 = wx * wx + wy * wy - rr
                # c2 <= 0: on or inside the boundary, moving inward: entry at t = 0
                tin = max(c2, 0.0) / (sq - b)
                if tin < best:
                    gx = wlx - ex0
                    gy = wly - ey0
                    if not (gx * gx + gy * gy < rr):
                        best = tin
                        bout = sq - b
                        bwx = wx
                        bwy = wy
                        bk = k
            k += three
        texit = min(tmx, tmy)
        # stop when best <= texit or texit >= tlim (one branch; a - b > 0 iff a > b)
        if not (min(best - texit, tlim - texit) > 0.0):
            break
        if tmx < tmy:
            ix += stx
            tmx += dtx
            if periodic:
                jx += stx
                if jx == nx:
                    jx = 0
                    qx += 1
                    ox = qx * lx
                    wpx = px - ox
                    wlx = lcx - ox
                elif jx < 0:
                    jx = nx - 1
                    qx -= 1
                    ox = qx * lx
                    wpx = px - ox
                    wlx = lcx - ox
            else:
                jx = min(max(ix, 0), nx - 1)
        else:
            iy += sty
            tmy += dty
            jy += sty
            if jy == ny:
                jy = 0
                qy += 1
                oy = qy * ly
                wpy = py - oy
                wly = lcy - oy
            elif jy < 0:
                jy = ny - 1
                qy -= 1
                oy = qy * ly
                wpy = py - oy
                wly = lcy - oy
    if best <= tlim:
        return np.int64(bk // three), best, bout, px - bwx, py - bwy
    return -1, np.inf, np.inf, 0.0, 0.0


@njit(cache=True, nogil=True, inline="always")
def _wall(px, ux, iux, xw, slab):
    """Distance to the wall ahead, ``xw`` (lx when moving to +x, else 0); inf in a periodic
    box or when moving along y.  Branch-free in the sign of ``ux``."""
    if not slab or ux == 0.0:
        return np.inf
    return max((xw - px) * iux, 0.0)


@njit(cache=True, nogil=True, inline="always")
def advance(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset):
    """One step: move along ``direction`` (``inverse`` its reciprocals, inf for a zero
    component) consuming ``s`` of turbid path, crossing disks freely.

    Returns ``(position, l, status, ncross, npath)``: the end point, the path length ``l``
    (``s`` plus the chords, or less if a wall was reached), the status (``ST_*`` of
    :mod:`.records`), the number of disks crossed and the number of points recorded.  When
    ``path`` has rows, disk entry and exit points (shifted by ``offset``) are appended to
    it from row ``npath`` on.
    """
    px, py = position
    ux, uy = direction
    iux, iuy = inverse
    ox, oy = offset
    (nx, ny), (cx, cy), (lx, ly) = cells.grid.shape, cells.grid.size, cells.grid.box.lengths
    icx, icy = cells.inverse_size
    table, start = cells.table, cells.start
    periodic = not slab
    rem = s
    l = 0.0
    lcx = np.inf
    lcy = np.inf
    ncross = 0
    nmax = path.shape[0]
    dirc = _dirsetup(ux, uy, iux, iuy, cx, cy)
    xw = lx if ux > 0.0 else 0.0
    while True:
        tw = _wall(px, ux, iux, xw, slab)
        tlim = rem if rem < tw else tw
        k, tin, tout, hx, hy = _hit(px, py, ux, uy, dirc, tlim, lcx, lcy,
                                    table, start, nx, ny, cx, cy, icx, icy, lx, ly, periodic)
        if k >= 0:
            if npath < nmax:
                path[npath, 0] = px + tin * ux + ox
                path[npath, 1] = py + tin * uy + oy
                npath += 1
            if npath < nmax:
                path[npath, 0] = px + tout * ux + ox
                path[npath, 1] = py + tout * uy + oy
                npath += 1
            lcx = hx
            lcy = hy
            px += tout * ux
            py += tout * uy
            l += tout
            rem -= tin
            if rem < 0.0:
                rem = 0.0
            ncross += 1
            if ncross > max_cross:
                return (px, py), l, ST_STUCK, ncross, npath
            continue
        if tw <= rem:
            l += tw
            if ux > 0.0:
                return (lx, py + tw * uy), l, ST_FAR_WALL, ncross, npath
            return (0.0, py + tw * uy), l, ST_ENTRY_WALL, ncross, npath
        px += rem * ux
        py += rem * uy
        l += rem
        return (px, py), l, ST_SCATTER, ncross, npath


def trace_segment(position, direction, length, disks, index, out_j, out_t):
    """Disks crossed by the straight segment ``p + t u``, ``0 <= t <= length`` (geometric
    length, chords included; the segment is not stopped by slab walls), of the
    :func:`disk_table` ``disks`` listed by ``index``.

    Writes disk ids into ``out_j`` and ``(t_in, t_out)`` into ``out_t`` (shape (m, 2));
    returns the number of crossings (may exceed ``m``; only ``m`` are written).
    A chord cut by the segment's end is reported with ``t_out`` beyond ``length``.
    (Builds the :func:`cell_table` of the disks, then runs the kernel.)
    """
    cells = ray_cells(index, cell_table(disks, index))
    return _trace(tuple(float(v) for v in position), tuple(float(v) for v in direction),
                  float(length), cells, index.items, out_j, out_t)


def ray_cells(index, table):
    """The :class:`~.records.RayCells` of the grid of ``index`` and its :func:`cell_table`
    ``table`` (``start`` as int32 when it fits)."""
    start = index.start
    if start[-1] < 2**31 - 1:
        start = start.astype(np.int32)
    return RayCells(index.grid, tuple(1.0 / c for c in index.grid.size), start, table)


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _trace(position, direction, length, cells, items, out_j, out_t):
    px, py = position
    ux, uy = direction
    inverse = (1.0 / ux if ux != 0.0 else np.inf, 1.0 / uy if uy != 0.0 else np.inf)
    t0 = 0.0
    left = (np.inf, np.inf)
    n = 0
    m = out_j.shape[0]
    while True:
        k, tin, tout, hit = first_hit((px + t0 * ux, py + t0 * uy), direction, inverse,
                                      length - t0, left, cells)
        if k < 0:
            return n
        if n < m:
            out_j[n] = items[k]
            out_t[n, 0] = t0 + tin
            out_t[n, 1] = t0 + tout
        n += 1
        t0 += tout
        left = hit
        if t0 >= length:
            return n


# ---------------------------------------------------------------------------- the walker's steps
@njit(cache=True, nogil=True, inline="always")
def entry_point(cells, s0, s1, s2, s3):
    """A point uniform on the entry face x = 0 of a slab: ``(position, state)``."""
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    py = _u01(bits) * cells.grid.box.lengths[1]
    return (0.0, py), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def injected_direction(cells, mode, s0, s1, s2, s3):
    """The first direction into the slab by ``INJ_*`` code ``mode``: ``(direction,
    inverse, state)``."""
    ux, uy, s0, s1, s2, s3 = _inject(mode, s0, s1, s2, s3)
    return (ux, uy), (_recip(ux), _recip(uy)), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def scattered_direction(cells, s0, s1, s2, s3):
    """An isotropic direction: ``(direction, inverse, state)``."""
    ux, uy, iux, iuy, s0, s1, s2, s3 = _iso_inv(s0, s1, s2, s3)
    return (ux, uy), (iux, iuy), s0, s1, s2, s3


@njit(cache=True, nogil=True)
def turbid_point(cells, disks, s0, s1, s2, s3):
    """A point uniform in the turbid region of a periodic box (rejection): ``(position,
    state)``."""
    lx, ly = cells.grid.box.lengths
    while True:
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        px = _u01(bits) * lx
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        py = _u01(bits) * ly
        if point_in_disk(px, py, disks.centers, disks.radius, disks.index) < 0:
            return (px, py), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def origin(cells):
    """The zero vector."""
    return (0.0, 0.0)


@njit(cache=True, nogil=True, inline="always")
def wrap_slab(cells, position):
    """``position`` with its periodic coordinate (y) brought into the box."""
    px, py = position
    ly = cells.grid.box.lengths[1]
    if py >= ly or py < 0.0:
        py -= np.floor(py / ly) * ly
        if py >= ly:  # rounding
            py = 0.0
    return (px, py)


@njit(cache=True, nogil=True, inline="always")
def wrap_box(cells, position):
    """``position`` brought into a periodic box."""
    qx, qy = position
    lx, ly = cells.grid.box.lengths
    px = qx - np.floor(qx / lx) * lx
    py = qy - np.floor(qy / ly) * ly
    if px >= lx:
        px = 0.0
    if py >= ly:
        py = 0.0
    return (px, py)


@njit(cache=True, nogil=True, inline="always")
def unwrap(cells, position, offset, slab):
    """``(position, offset)``: the position brought into the box along its periodic axes
    and the offset that undoes it moved by as much (for unwrapped paths)."""
    px, py = position
    ox, oy = offset
    lx, ly = cells.grid.box.lengths
    wy = np.floor(py / ly) * ly
    py -= wy
    oy += wy
    if not slab:
        wx = np.floor(px / lx) * lx
        px -= wx
        ox += wx
    return (px, py), (ox, oy)


@njit(cache=True, nogil=True, inline="always")
def moved(vector, length, direction):
    """``vector + length * direction``."""
    return (vector[0] + length * direction[0], vector[1] + length * direction[1])


@njit(cache=True, nogil=True, inline="always")
def displaced_norm2(vector, length, direction):
    """``|vector + length * direction|^2``."""
    ex = vector[0] + length * direction[0]
    ey = vector[1] + length * direction[1]
    return ex * ex + ey * ey


@njit(cache=True, nogil=True, inline="always")
def record_point(path, npath, position, offset):
    """Write ``position + offset`` into row ``npath`` of ``path``; return ``npath + 1``."""
    path[npath, 0] = position[0] + offset[0]
    path[npath, 1] = position[1] + offset[1]
    return npath + 1
