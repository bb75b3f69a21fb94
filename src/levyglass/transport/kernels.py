"""Numba kernels for rays and walkers in Lévy packings (paper §II, Fig. 2).

Why this module exists: the paper's runs need ~10^11 scattering events, so the walk is
compiled and kept tight.  Everything here takes plain arrays (the per-cell disk table of
:func:`cell_table`, built from the packing and the CSR arrays of
:mod:`levyglass.geometry.index`) and writes plain tallies; the
Python side (:mod:`levyglass.transport.observables`) validates, splits work into chunks
and reduces.

The dynamics.  A walker at a scattering point draws ``s ~ Exp(mean mfp)`` and an
isotropic direction, then moves straight.  Only the path in the turbid region consumes
``s``; every disk met on the way is crossed ballistically along its chord (``l = s + s̄``).
So a step is one straight segment; it ends in the turbid region after ``s`` of turbid
path, or at a wall of a slab (x = 0 reflection, x = lx transmission).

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

Random numbers: each chunk of walkers owns a xoshiro256** state (see :mod:`levyglass.rng`);
the generator is inlined here on local variables (the same stream as ``rng.next_u64``).
Exponentials come from a ziggurat (exact, no logarithm in ~99% of draws) and isotropic
directions from von Neumann's rejection (no trigonometry).

Speed notes: the kernels that loop run with ``_nrt=False`` (they allocate nothing), so no
reference counts are touched in the hot loop -- with them, atomic increments on shared
array headers cost a quarter of the time on one core and serialised two threads.  Tallies
live in locals and are written once per chunk.  The cell walk reads one contiguous table
(no ``items -> disk`` indirection, no image arithmetic), uses unsigned indices (no
negative-index code) and avoids unpredictable branches where they cost most: one
comparison for "moving towards the disk and not missing it", one for "the walk may stop",
branch-free direction constants; histogram bins come from a bit-level log.  Measured
alternatives that did not pay: a 4-wide vector test of padded blocks of disks, a
branch-free scalar test, float32 tables, fused multiply-adds.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir as llvmir
from numba import njit, types, uint64
from numba.core.extending import intrinsic

from ..geometry.index import point_in_disk
from ..rng import INV_2_53, bits_to_double, xoshiro_step

__all__ = [
    "INJ_ISOTROPIC", "INJ_LAMBERTIAN", "INJ_NORMAL",
    "C_TRANSMITTED", "C_REFLECTED", "C_LOST", "C_SCATTER", "C_CROSS", "C_STEPS", "C_RDROP",
    "C_NCOUNT", "F_STEP_SUM", "F_STEP_SUM2", "F_TIME_T", "F_TIME_R", "F_NSUM",
    "first_hit", "trace_segment", "transmit_chunk", "spread_chunk", "path_chunk",
]

INJ_ISOTROPIC = 0
INJ_LAMBERTIAN = 1
INJ_NORMAL = 2

# slots of the per-chunk int64 counter array
C_TRANSMITTED = 0
C_REFLECTED = 1
C_LOST = 2
C_SCATTER = 3
C_CROSS = 4  # disk crossings
C_STEPS = 5  # completed scatter-to-scatter steps tallied in the step histogram
C_RDROP = 6  # spread samples with r outside the r_edges range
C_NCOUNT = 8

# slots of the per-chunk float64 sums
F_STEP_SUM = 0
F_STEP_SUM2 = 1
F_TIME_T = 2
F_TIME_R = 3
F_NSUM = 4

# status returned by advance()
ST_SCATTER = 0
ST_RIGHT = 1  # reached x = lx
ST_LEFT = 2   # reached x = 0
ST_STUCK = 3  # too many crossings in one step

_INV32 = 1.0 / 4294967296.0


# ---------------------------------------------------------------------------- rng
# xoshiro256** on local state (the stream of levyglass.rng.next_u64) and [0, 1) from 53 bits
_xo = xoshiro_step
_u01 = bits_to_double


def _zig_tables():
    """Marsaglia-Tsang ziggurat tables for the unit exponential, 256 layers, with the
    magnitude drawn from 53 bits (``ke`` scaled by 2^53, ``we`` by 2^-53)."""
    de = 7.69711747013104972
    ve = 3.949659822581572e-3
    m = 2.0 ** 53
    ke = np.zeros(256, dtype=np.uint64)
    we = np.zeros(256)
    fe = np.zeros(256)
    q = ve / np.exp(-de)
    ke[0] = np.uint64((de / q) * m)
    ke[1] = 0
    we[0] = q / m
    we[255] = de / m
    fe[0] = 1.0
    fe[255] = np.exp(-de)
    tde = de
    for i in range(254, 0, -1):
        tde = -np.log(ve / tde + np.exp(-tde))
        ke[i + 1] = np.uint64((tde / de) * m)
        de = tde
        fe[i] = np.exp(-tde)
        we[i] = tde / m
    return ke, we, fe


_ZKE, _ZWE, _ZFE = _zig_tables()
_ZR = 7.69711747013104972


@njit(cache=True, nogil=True)
def _exp_tail(iz, jz, s0, s1, s2, s3):
    """The rare branch of the ziggurat (about 1% of draws)."""
    while True:
        if iz == 0:
            bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
            return _ZR - np.log((float(bits >> uint64(11)) + 1.0) * INV_2_53), s0, s1, s2, s3
        x = float(jz) * _ZWE[iz]
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        if _ZFE[iz] + _u01(bits) * (_ZFE[iz - 1] - _ZFE[iz]) < np.exp(-x):
            return x, s0, s1, s2, s3
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        iz = int(bits & uint64(255))
        jz = bits >> uint64(11)
        if jz < _ZKE[iz]:
            return float(jz) * _ZWE[iz], s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _zexp(s0, s1, s2, s3):
    """A unit exponential by the ziggurat (exact; no logarithm in ~99% of draws): layer
    from the low 8 bits, magnitude from the top 53."""
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    iz = int(bits & uint64(255))
    jz = bits >> uint64(11)
    if jz < _ZKE[iz]:
        return float(jz) * _ZWE[iz], s0, s1, s2, s3
    return _exp_tail(iz, jz, s0, s1, s2, s3)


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
    """First direction at x = 0 into the slab (ux > 0)."""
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


# ---------------------------------------------------------------------------- geometry
def disk_table(packing):
    """The (n, 4) float64 table ``[x, y, r**2, r]`` the kernels read (one cache line a
    disk instead of three scattered loads)."""
    d = np.empty((packing.n, 4), dtype=np.float64)
    d[:, 0] = packing.x
    d[:, 1] = packing.y
    d[:, 2] = packing.r * packing.r
    d[:, 3] = packing.r
    return d


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _fill_cells(D, start, items, nx, ny, cx, cy, lx, ly, periodic, E):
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
                xj = D[j, 0]
                yj = D[j, 1]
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
                E[m] = xj
                E[m + 1] = yj
                E[m + 2] = D[j, 2]
                m += 3


def cell_table(D, start, items, nx, ny, cx, cy, lx, ly, periodic):
    """The flat float64 table of ``len(items)`` rows ``[x, y, r**2]`` (row ``k`` at
    ``3 k``) in the index's CSR order: row ``k`` is disk ``items[k]`` with its centre moved
    to the periodic image nearest to the cell that lists it (see :func:`first_hit`).  The
    kernels read it instead of ``items`` and ``D``: one contiguous run of loads a cell, no
    image logic in the loop, 24 bytes an entry."""
    E = np.empty(3 * items.shape[0], dtype=np.float64)
    _fill_cells(D, start, items, nx, ny, cx, cy, float(lx), float(ly), bool(periodic), E)
    return E


@njit(cache=True, nogil=True, inline="always")
def first_hit(px, py, ux, uy, iux, iuy, tlim, lcx, lcy,
              E, start, nx, ny, cx, cy, icx, icy, lx, ly, periodic):
    """First disk entered along ``p + t u``, ``0 <= t <= tlim`` (``tlim`` finite).

    Parameters
    ----------
    px, py : float
        Start (turbid region or on a boundary).  ``py`` may be outside ``[0, ly)``; in a
        periodic box so may ``px``.
    ux, uy : float
        Unit direction.
    iux, iuy : float
        ``1 / ux``, ``1 / uy`` (inf for a zero component).
    tlim : float
        Search length (units of r_min).
    lcx, lcy : float
        Centre of the disk image just left, skipped (inf: none).
    E : ndarray of float64, shape (3 len(items),)
        Per-cell entries ``[x, y, r**2]`` (:func:`cell_table`).
    start, nx, ny, cx, cy : index arrays and grid (see ``DiskIndex``).
    icx, icy : float
        ``1 / cx``, ``1 / cy``.
    lx, ly : float
        Box; y is periodic, x only if ``periodic``.
    periodic : bool

    Returns
    -------
    k, tin, tout, hx, hy : int, float, float, float, float
        Entry hit (its disk is ``items[k]``; -1 if none), entry and exit distance along
        the ray and the centre of the image that is hit (in the frame of ``p``).
    """
    d = _dirsetup(ux, uy, iux, iuy, cx, cy)
    return _hit(px, py, ux, uy, d, tlim, lcx, lcy, E, start, nx, ny, cx, cy, icx, icy,
                lx, ly, periodic)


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
def _hit(px, py, ux, uy, dirc, tlim, lcx, lcy, E, start, nx, ny, cx, cy, icx, icy,
         lx, ly, periodic):
    """:func:`first_hit` with the direction constants ``dirc`` of :func:`_dirsetup`.

    Notes
    -----
    The image of a listed centre is the one nearest to the cell (the index lists a disk in
    the cells its boundary crosses, and periods exceed 2 r_max + a cell), stored as such
    in ``E``: a row ``iy`` is ``jy + qy * ny`` with ``jy`` in [0, ny), and the walker is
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
            ex0 = E[k]
            ey0 = E[k + one]
            rr = E[k + np.uint64(2)]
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
def advance(px, py, ux, uy, iux, iuy, s, E, start, nx, ny, cx, cy, lx, ly, slab,
            max_cross, rec, nrec, oy):
    """One step: move along ``u`` (reciprocals ``iux, iuy``, inf for a zero component)
    consuming ``s`` of turbid path, crossing disks freely.

    Returns ``(px, py, l, status, ncross, nrec)``: the end point, the path length ``l``
    (``s`` plus the chords, or less if a wall was reached), the status (``ST_*``), the
    number of disks crossed and the number of points recorded.  When ``rec`` has rows,
    disk entry and exit points (y shifted by ``oy``) are appended to it.
    """
    periodic = not slab
    icx = 1.0 / cx
    icy = 1.0 / cy
    rem = s
    l = 0.0
    lcx = np.inf
    lcy = np.inf
    ncross = 0
    nmax = rec.shape[0]
    dirc = _dirsetup(ux, uy, iux, iuy, cx, cy)
    xw = lx if ux > 0.0 else 0.0
    while True:
        tw = _wall(px, ux, iux, xw, slab)
        tlim = rem if rem < tw else tw
        k, tin, tout, hx, hy = _hit(px, py, ux, uy, dirc, tlim, lcx, lcy,
                                    E, start, nx, ny, cx, cy, icx, icy, lx, ly, periodic)
        if k >= 0:
            if nrec < nmax:
                rec[nrec, 0] = px + tin * ux
                rec[nrec, 1] = py + tin * uy + oy
                nrec += 1
            if nrec < nmax:
                rec[nrec, 0] = px + tout * ux
                rec[nrec, 1] = py + tout * uy + oy
                nrec += 1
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
                return px, py, l, ST_STUCK, ncross, nrec
            continue
        if tw <= rem:
            l += tw
            if ux > 0.0:
                return lx, py + tw * uy, l, ST_RIGHT, ncross, nrec
            return 0.0, py + tw * uy, l, ST_LEFT, ncross, nrec
        px += rem * ux
        py += rem * uy
        l += rem
        return px, py, l, ST_SCATTER, ncross, nrec


def trace_segment(px, py, ux, uy, length, D, start, items, nx, ny, cx, cy, lx, ly,
                  slab, out_j, out_t):
    """Disks crossed by the straight segment ``p + t u``, ``0 <= t <= length`` (geometric
    length, chords included; the segment is not stopped by slab walls).

    Writes disk ids into ``out_j`` and ``(t_in, t_out)`` into ``out_t`` (shape (m, 2));
    returns the number of crossings (may exceed ``m``; only ``m`` are written).
    A chord cut by the segment's end is reported with ``t_out`` beyond ``length``.
    (Builds the :func:`cell_table` of ``D`` and the index, then runs the kernel.)
    """
    E = cell_table(D, start, items, nx, ny, cx, cy, lx, ly, not slab)
    return _trace(float(px), float(py), float(ux), float(uy), float(length), E, start, items,
                  nx, ny, float(cx), float(cy), float(lx), float(ly), bool(slab), out_j, out_t)


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _trace(px, py, ux, uy, length, E, start, items, nx, ny, cx, cy, lx, ly, slab,
           out_j, out_t):
    periodic = not slab
    iux = 1.0 / ux if ux != 0.0 else np.inf
    iuy = 1.0 / uy if uy != 0.0 else np.inf
    t0 = 0.0
    lcx = np.inf
    lcy = np.inf
    n = 0
    m = out_j.shape[0]
    while True:
        qx = px + t0 * ux
        qy = py + t0 * uy
        k, tin, tout, hx, hy = first_hit(qx, qy, ux, uy, iux, iuy, length - t0, lcx, lcy,
                                         E, start, nx, ny, cx, cy, 1.0 / cx, 1.0 / cy,
                                         lx, ly, periodic)
        if k < 0:
            return n
        if n < m:
            out_j[n] = items[k]
            out_t[n, 0] = t0 + tin
            out_t[n, 1] = t0 + tout
        n += 1
        t0 += tout
        lcx = hx
        lcy = hy
        if t0 >= length:
            return n


@intrinsic
def _f64_bits(typingctx, x):
    """The bits of a float64 as an int64 (a bitcast)."""
    if not isinstance(x, types.Float) or x.bitwidth != 64:
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], llvmir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bits_f64(typingctx, b):
    """The float64 with the bits of an int64 (a bitcast)."""
    if not isinstance(b, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], llvmir.DoubleType())

    return types.float64(types.int64), codegen


_LN2 = 0.6931471805599453


@njit(cache=True, nogil=True, inline="always")
def _approx_log(v):
    """``log(v)`` to within 1e-3 for a positive normal float64, without a libm call: the
    exponent from the bits plus a cubic in the mantissa."""
    bits = _f64_bits(v)
    e = (bits >> 52) - 1023
    t = _bits_f64((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000) - 1.0
    return (e + t + t * (1.0 - t) * (0.42086454 - 0.15638611 * t)) * _LN2


@njit(cache=True, nogil=True, inline="always")
def _logbin(v, lo, inv, nb, edges):
    """Bin of ``v`` on the log-spaced ``edges`` (nb + 1 of them): 0 underflow, 1..nb the
    bins ``[edges[k-1], edges[k])``, nb + 1 overflow.  An approximate log
    (:func:`_approx_log`) gives the bin (almost always exactly, else to within one), then
    comparisons with ``edges`` make it exact."""
    if not (v >= edges[0]):
        return 0
    if v >= edges[nb]:
        return nb + 1
    k = int((_approx_log(v) - lo) * inv)
    if k < 0:
        k = 0
    elif k > nb - 1:
        k = nb - 1
    while v < edges[k]:
        k -= 1
    while v >= edges[k + 1]:
        k += 1
    return k + 1


# ---------------------------------------------------------------------------- slab rays
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def transmit_chunk(state, n_rays, E, start, nx, ny, cx, cy, lx, ly,
                   mfp, inj, max_steps, max_cross,
                   tlo, tinv, tnb, tedges, llo, linv, lnb, ledges,
                   counts, fsums, th_t, th_r, lh, empty):
    """Run ``n_rays`` rays through a slab from one xoshiro state (``state``, uint64[4],
    advanced in place).

    Tallies (added to, never reset): ``counts`` int64[C_NCOUNT], ``fsums`` float64[F_NSUM],
    exit-time histograms ``th_t``, ``th_r`` (int64, tnb + 2: underflow, bins, overflow) on
    log-spaced ``tedges`` (``tlo = log(tedges[0])``, ``tinv`` = bins per unit of log),
    and the step-length histogram ``lh`` (int64, lnb + 2)
    of complete scatter-to-scatter steps (the injection step and a step cut by a wall are
    not complete and are left out).  ``empty`` is a (0, 2) float64 array (no recording;
    the kernel allocates nothing, so it runs without reference counting).
    """
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    # tallies in locals: no memory traffic (or false sharing) in the hot loop
    n_tr = 0
    n_re = 0
    n_lost = 0
    n_sc = 0
    n_cross = 0
    n_steps = 0
    f_l = 0.0
    f_l2 = 0.0
    f_tt = 0.0
    f_tr = 0.0
    for ray in range(n_rays):
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        py = _u01(bits) * ly
        px = 0.0
        ux, uy, s0, s1, s2, s3 = _inject(inj, s0, s1, s2, s3)
        iux = _recip(ux)
        iuy = _recip(uy)
        t = 0.0
        nsc = 0
        while True:
            e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
            s = e * mfp
            px, py, l, st, nc, _ = advance(px, py, ux, uy, iux, iuy, s, E, start,
                                           nx, ny, cx, cy, lx, ly, True, max_cross,
                                           empty, 0, 0.0)
            n_cross += nc
            t += l
            if st == ST_RIGHT:
                n_tr += 1
                th_t[_logbin(t, tlo, tinv, tnb, tedges)] += 1
                f_tt += t
                break
            if st == ST_LEFT:
                n_re += 1
                th_r[_logbin(t, tlo, tinv, tnb, tedges)] += 1
                f_tr += t
                break
            if st == ST_STUCK:
                n_lost += 1
                break
            # scattering in the turbid region
            nsc += 1
            if nsc > 1:  # the injection step does not start at a scattering
                lh[_logbin(l, llo, linv, lnb, ledges)] += 1
                n_steps += 1
                f_l += l
                f_l2 += l * l
            if py >= ly or py < 0.0:
                py -= np.floor(py / ly) * ly
                if py >= ly:  # rounding
                    py = 0.0
            if nsc >= max_steps:
                n_lost += 1
                break
            ux, uy, iux, iuy, s0, s1, s2, s3 = _iso_inv(s0, s1, s2, s3)
        n_sc += nsc
    counts[C_TRANSMITTED] += n_tr
    counts[C_REFLECTED] += n_re
    counts[C_LOST] += n_lost
    counts[C_SCATTER] += n_sc
    counts[C_CROSS] += n_cross
    counts[C_STEPS] += n_steps
    fsums[F_STEP_SUM] += f_l
    fsums[F_STEP_SUM2] += f_l2
    fsums[F_TIME_T] += f_tt
    fsums[F_TIME_R] += f_tr
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3


# ---------------------------------------------------------------------------- periodic walkers
@njit(cache=True, nogil=True)
def _start_point(s0, s1, s2, s3, x, y, r, index, lx, ly):
    """A point uniform in the turbid region of a periodic box (rejection)."""
    while True:
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        px = _u01(bits) * lx
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        py = _u01(bits) * ly
        if point_in_disk(px, py, x, y, r, index) < 0:
            return px, py, s0, s1, s2, s3


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def spread_chunk(state, n_walk, E, x, y, r, start, index, nx, ny, cx, cy, lx, ly,
                 mfp, max_steps, max_cross, times, r_edges,
                 counts, nt, m2, m4, prt, llo, linv, lnb, ledges, lh, fsums, empty):
    """Run ``n_walk`` walkers in a periodic box, sampling unwrapped displacements at
    ``times`` (increasing, >= 0), mid-flight included (a step is one straight segment).

    Adds to ``nt`` (int64, per time: walkers sampled), ``m2``/``m4`` (float64 sums of r^2 and
    r^4), ``prt`` (int64, (n_times, len(r_edges) - 1): counts of r = |displacement| in
    ``[r_edges[k], r_edges[k+1])``, the last bin closed; r beyond is dropped and counted in
    ``counts[C_RDROP]``), the step histogram ``lh`` and ``counts``/``fsums``.
    """
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    ntimes = times.shape[0]
    nrb = r_edges.shape[0] - 1
    rhi = r_edges[nrb]
    for w in range(n_walk):
        px, py, s0, s1, s2, s3 = _start_point(s0, s1, s2, s3, x, y, r, index, lx, ly)
        dx = 0.0  # unwrapped displacement at the current scattering point
        dy = 0.0
        t = 0.0
        k = 0
        nsc = 0
        lost = False
        while k < ntimes:
            ux, uy, iux, iuy, s0, s1, s2, s3 = _iso_inv(s0, s1, s2, s3)
            e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
            s = e * mfp
            qx, qy, l, st, nc, _ = advance(px, py, ux, uy, iux, iuy, s, E, start,
                                           nx, ny, cx, cy, lx, ly, False, max_cross,
                                           empty, 0, 0.0)
            counts[C_CROSS] += nc
            if st == ST_STUCK:
                lost = True
                break
            while k < ntimes and times[k] <= t + l:
                h = times[k] - t
                ex = dx + h * ux
                ey = dy + h * uy
                rr2 = ex * ex + ey * ey
                nt[k] += 1
                m2[k] += rr2
                m4[k] += rr2 * rr2
                rad = np.sqrt(rr2)
                if rad >= r_edges[0] and rad <= rhi:
                    b = np.searchsorted(r_edges, rad, side="right") - 1
                    if b >= nrb:
                        b = nrb - 1
                    prt[k, b] += 1
                else:
                    counts[C_RDROP] += 1
                k += 1
            t += l
            dx += l * ux
            dy += l * uy
            px = qx - np.floor(qx / lx) * lx
            py = qy - np.floor(qy / ly) * ly
            if px >= lx:
                px = 0.0
            if py >= ly:
                py = 0.0
            nsc += 1
            if nsc > 1:
                lh[_logbin(l, llo, linv, lnb, ledges)] += 1
                counts[C_STEPS] += 1
                fsums[F_STEP_SUM] += l
                fsums[F_STEP_SUM2] += l * l
            if nsc >= max_steps and k < ntimes:
                lost = True
                break
        counts[C_SCATTER] += nsc
        if lost:
            counts[C_LOST] += 1
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def path_chunk(state, E, x, y, r, start, index, nx, ny, cx, cy, lx, ly, slab,
               mfp, inj, max_cross, rec):
    """Path of one walker (slab: injected ray until it leaves; periodic: walker from the
    turbid region) until it ends or ``rec`` (k, 2) is full; unwrapped points.  Returns the
    number of points."""
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    nmax = rec.shape[0]
    if slab:
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        py = _u01(bits) * ly
        px = 0.0
        ux, uy, s0, s1, s2, s3 = _inject(inj, s0, s1, s2, s3)
        iux = _recip(ux)
        iuy = _recip(uy)
    else:
        px, py, s0, s1, s2, s3 = _start_point(s0, s1, s2, s3, x, y, r, index, lx, ly)
        ux, uy, iux, iuy, s0, s1, s2, s3 = _iso_inv(s0, s1, s2, s3)
    rec[0, 0] = px
    rec[0, 1] = py
    nrec = 1
    ox = 0.0
    oy = 0.0
    while nrec < nmax:
        e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
        s = e * mfp
        # record with x offset too: shift rec afterwards is simpler via oy only, so for
        # periodic boxes points are written relative and shifted by ox here
        n0 = nrec
        px, py, l, st, nc, nrec = advance(px, py, ux, uy, iux, iuy, s, E, start,
                                          nx, ny, cx, cy, lx, ly, slab, max_cross,
                                          rec, nrec, oy)
        for q in range(n0, nrec):
            rec[q, 0] += ox
        if nrec < nmax:
            rec[nrec, 0] = px + ox
            rec[nrec, 1] = py + oy
            nrec += 1
        if st != ST_SCATTER:
            break
        wy = np.floor(py / ly) * ly
        py -= wy
        oy += wy
        if not slab:
            wx = np.floor(px / lx) * lx
            px -= wx
            ox += wx
        ux, uy, iux, iuy, s0, s1, s2, s3 = _iso_inv(s0, s1, s2, s3)
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3
    return nrec
