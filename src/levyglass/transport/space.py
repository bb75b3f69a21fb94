"""The three-dimensional steps of a ray: what the walker loops leave to the dimension, for
spheres.

Why this module exists: the walker loops of :mod:`levyglass.transport.kernels` are the
same in any dimension; :mod:`levyglass.transport.plane` holds their 2D steps (disks) and
this module the 3D ones (spheres), with the same functions under the same names.
:mod:`levyglass.transport.dimension` picks this module for a :class:`~.records.RayCells`
whose grid is 3D.  Positions, directions and their reciprocals are tuples ``(x, y, z)``;
y and z are periodic, x periodic in a periodic box and walled (x = 0, x = lx) in a slab.

Finding the next sphere (as in 2D, one more axis).  The index
(:func:`levyglass.geometry.index.build_index`) lists in each cell the spheres whose
surface crosses it, so a walker in the turbid region can only enter a sphere through a
listed surface.  :func:`cell_table` copies, cell by cell in the index's CSR order
(``c = (iz * ny + iy) * nx + ix``), the listed spheres' ``[x, y, z, r**2]`` with each
centre moved to the periodic image nearest to the cell.  :func:`first_hit` walks the
cells along the segment (Amanatides-Woo in three axes) and tests the listed spheres; the
nearest candidate is kept and accepted once its entry is no farther than the current
cell's exit.  Ray/sphere test with ``w = p - c``, ``b = w.u``, ``D = R^2 - |w - b u|^2``:
a miss if ``D <= 0``; entry at ``t = max(|w|^2 - R^2, 0) / (sqrt(D) - b)`` only when
moving inward (``b < 0``), exit at ``sqrt(D) - b``.  The sphere just left is skipped in
the next search (recognised by its centre lying inside the candidate: spheres do not
overlap), so a chord is crossed once and exactly.

Directions: scattering is uniform on the unit sphere (Marsaglia: ``(a, b)`` uniform in
the unit disk, ``q = a^2 + b^2``, ``u = (1 - 2q, 2a sqrt(1 - q), 2b sqrt(1 - q))``).  The
first direction of a ray entering at x = 0 (``INJ_*`` of :mod:`.records`): "isotropic" is
uniform in solid angle over the inward hemisphere (``cos(theta) = u_x`` uniform in
(0, 1]: ``|u_x|`` of a uniform direction), "lambertian" cosine-weighted
(``cos(theta) = sqrt(U)``: ``(a, b)`` uniform in the unit disk lifted to the hemisphere,
``u = (sqrt(1 - q), a, b)``), "normal" along +x.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.index import point_in_sphere
from ..rng import bits_to_double, xoshiro_step
from .plane import _disk_point, _recip, ray_cells
from .records import INJ_LAMBERTIAN, INJ_NORMAL, ST_ENTRY_WALL, ST_FAR_WALL, ST_SCATTER, ST_STUCK

__all__ = ["disk_table", "cell_table", "first_hit", "advance", "trace_segment", "entry_point",
           "injected_direction", "scattered_direction", "turbid_point", "origin", "wrap_slab",
           "ray_cells", "wrap_box", "unwrap", "moved", "displaced_norm2", "record_point"]

_xo = xoshiro_step
_u01 = bits_to_double


# ---------------------------------------------------------------------------- directions
@njit(cache=True, nogil=True, inline="always")
def _iso(s0, s1, s2, s3):
    """A unit vector uniform on the sphere (Marsaglia, no trigonometry)."""
    a, b, q, s0, s1, s2, s3 = _disk_point(s0, s1, s2, s3)
    f = 2.0 * np.sqrt(1.0 - q)
    return 1.0 - 2.0 * q, a * f, b * f, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _inject(mode, s0, s1, s2, s3):
    """First direction at x = 0 into the slab (ux > 0), by ``INJ_*`` code ``mode``."""
    if mode == INJ_NORMAL:
        return 1.0, 0.0, 0.0, s0, s1, s2, s3
    if mode == INJ_LAMBERTIAN:
        # cosine-weighted: a point uniform in the unit disk lifted to the hemisphere
        a, b, q, s0, s1, s2, s3 = _disk_point(s0, s1, s2, s3)
        ux = np.sqrt(1.0 - q)
        if ux <= 0.0:
            ux = 1e-300
        return ux, a, b, s0, s1, s2, s3
    # uniform in solid angle over the inward hemisphere: cos(theta) uniform in (0, 1]
    while True:
        ux, uy, uz, s0, s1, s2, s3 = _iso(s0, s1, s2, s3)
        if ux != 0.0:
            break
    return abs(ux), uy, uz, s0, s1, s2, s3


# ---------------------------------------------------------------------------- tables
def disk_table(centers, r):
    """The (n, 4) float64 table ``[x, y, z, r**2]`` of spheres of ``centers`` (n, 3) and
    radii ``r`` (the 3D counterpart of :func:`levyglass.transport.plane.disk_table`)."""
    d = np.empty((r.size, 4), dtype=np.float64)
    d[:, :3] = centers[:, :3]
    d[:, 3] = r * r
    return d


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _fill_cells(spheres, index, table):
    start, items = index.start, index.items
    nx, ny, nz = index.grid.shape
    cx, cy, cz = index.grid.size
    lx, ly, lz = index.grid.box.lengths
    periodic = index.grid.box.periodic[0]
    hlx = 0.5 * lx
    hly = 0.5 * ly
    hlz = 0.5 * lz
    m = 0
    for jz in range(nz):
        zcw = (jz + 0.5) * cz
        for jy in range(ny):
            ycw = (jy + 0.5) * cy
            for jx in range(nx):
                xcw = (jx + 0.5) * cx
                c = (jz * ny + jy) * nx + jx
                for k in range(start[c], start[c + 1]):
                    j = items[k]
                    xj = spheres[j, 0]
                    yj = spheres[j, 1]
                    zj = spheres[j, 2]
                    d = yj - ycw
                    if d > hly:
                        yj -= ly
                    elif d < -hly:
                        yj += ly
                    d = zj - zcw
                    if d > hlz:
                        zj -= lz
                    elif d < -hlz:
                        zj += lz
                    if periodic:
                        d = xj - xcw
                        if d > hlx:
                            xj -= lx
                        elif d < -hlx:
                            xj += lx
                    table[m] = xj
                    table[m + 1] = yj
                    table[m + 2] = zj
                    table[m + 3] = spheres[j, 3]
                    m += 4


def cell_table(spheres, index):
    """The flat float64 table of ``len(index.items)`` rows ``[x, y, z, r**2]`` (row ``k``
    at ``4 k``) in the index's CSR order: row ``k`` is sphere ``index.items[k]`` of the
    :func:`disk_table` ``spheres``, its centre moved to the periodic image nearest to the
    centre of the cell that lists it."""
    table = np.empty(4 * index.items.size, dtype=np.float64)
    _fill_cells(spheres, index, table)
    return table


# ---------------------------------------------------------------------------- the cell walk
@njit(cache=True, nogil=True, inline="always")
def _dirsetup(ux, uy, uz, iux, iuy, iuz, cx, cy, cz):
    """Per-direction constants of the cell walk: reciprocals, cell steps (-1, 0, 1), 1 if
    the next boundary is the upper one, distance between boundaries (inf for a zero
    component)."""
    fx = int(ux > 0.0)
    fy = int(uy > 0.0)
    fz = int(uz > 0.0)
    stx = fx - int(ux < 0.0)
    sty = fy - int(uy < 0.0)
    stz = fz - int(uz < 0.0)
    return (iux, iuy, iuz, stx, sty, stz, fx, fy, fz, cx * abs(iux), cy * abs(iuy),
            cz * abs(iuz))


@njit(cache=True, nogil=True, inline="always")
def _hit(px, py, pz, ux, uy, uz, dirc, tlim, lcx, lcy, lcz, table, start, nx, ny, nz,
         cx, cy, cz, icx, icy, icz, lx, ly, lz, periodic):
    """The first sphere entered (:func:`first_hit`) with the constants ``dirc`` of
    :func:`_dirsetup`: ``(k, tin, tout, hx, hy, hz)``.

    The walker is tested in the frame of the wrapped cell ``(jx, jy, jz)``: a cell index
    ``i = j + q n`` has the offset ``q L`` (the table's images are the ones nearest to the
    wrapped cell); the sphere just left is recognised by its centre ``(lcx, lcy, lcz)``
    lying inside the candidate."""
    iux, iuy, iuz, stx, sty, stz, fx, fy, fz, dtx, dty, dtz = dirc
    ix = int(np.floor(px * icx))
    iy = int(np.floor(py * icy))
    iz = int(np.floor(pz * icz))
    tmx = ((ix + fx) * cx - px) * iux if stx != 0 else np.inf
    tmy = ((iy + fy) * cy - py) * iuy if sty != 0 else np.inf
    tmz = ((iz + fz) * cz - pz) * iuz if stz != 0 else np.inf
    qy = iy // ny
    jy = iy - qy * ny
    qz = iz // nz
    jz = iz - qz * nz
    if periodic:
        qx = ix // nx
        jx = ix - qx * nx
    else:
        qx = 0
        jx = min(max(ix, 0), nx - 1)
    ox = qx * lx
    oy = qy * ly
    oz = qz * lz
    wpx = px - ox
    wpy = py - oy
    wpz = pz - oz
    wlx = lcx - ox
    wly = lcy - oy
    wlz = lcz - oz
    best = np.inf
    bout = np.inf
    bk = np.uint64(0)
    bwx = 0.0
    bwy = 0.0
    bwz = 0.0
    # unsigned indices: no negative-index wrap code in the loop
    one = np.uint64(1)
    two = np.uint64(2)
    three = np.uint64(3)
    four = np.uint64(4)
    while True:
        c = np.uint64((jz * ny + jy) * nx + jx)
        k = np.uint64(start[c]) * four
        k1 = np.uint64(start[c + one]) * four
        while k < k1:
            ex0 = table[k]
            ey0 = table[k + one]
            ez0 = table[k + two]
            rr = table[k + three]
            wx = wpx - ex0
            wy = wpy - ey0
            wz = wpz - ez0
            b = wx * ux + wy * uy + wz * uz
            ex = wx - b * ux
            ey = wy - b * uy
            ez = wz - b * uz
            d = rr - (ex * ex + ey * ey + ez * ez)
            # moving towards the centre (b < 0) and not missing the sphere (d > 0)
            if min(-b, d) > 0.0:
                sq = np.sqrt(d)
                c2 = wx * wx + wy * wy + wz * wz - rr
                tin = max(c2, 0.0) / (sq - b)
                if tin < best:
                    gx = wlx - ex0
                    gy = wly - ey0
                    gz = wlz - ez0
                    if not (gx * gx + gy * gy + gz * gz < rr):
                        best = tin
                        bout = sq - b
                        bwx = wx
                        bwy = wy
                        bwz = wz
                        bk = k
            k += four
        texit = min(tmx, tmy, tmz)
        if not (min(best - texit, tlim - texit) > 0.0):
            break
        if tmx <= tmy and tmx <= tmz:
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
        elif tmy <= tmz:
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
        else:
            tmz += dtz
            jz += stz
            if jz == nz:
                jz = 0
                qz += 1
                oz = qz * lz
                wpz = pz - oz
                wlz = lcz - oz
            elif jz < 0:
                jz = nz - 1
                qz -= 1
                oz = qz * lz
                wpz = pz - oz
                wlz = lcz - oz
    if best <= tlim:
        return np.int64(bk // four), best, bout, px - bwx, py - bwy, pz - bwz
    return -1, np.inf, np.inf, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True, inline="always")
def first_hit(position, direction, inverse, tlim, left, cells):
    """First sphere entered along ``p + t u``, ``0 <= t <= tlim`` (``tlim`` finite); the
    3D :func:`levyglass.transport.plane.first_hit`.

    Returns ``(k, tin, tout, hit)``: the entry ``k`` of the index (its sphere is
    ``items[k]``; -1 if none), the entry and exit distances and the centre of the image
    hit (in the frame of the start); ``left`` is the centre of the image just left
    (inf: none)."""
    px, py, pz = position
    ux, uy, uz = direction
    iux, iuy, iuz = inverse
    (nx, ny, nz), (cx, cy, cz) = cells.grid.shape, cells.grid.size
    lx, ly, lz = cells.grid.box.lengths
    icx, icy, icz = cells.inverse_size
    d = _dirsetup(ux, uy, uz, iux, iuy, iuz, cx, cy, cz)
    k, tin, tout, hx, hy, hz = _hit(px, py, pz, ux, uy, uz, d, tlim, left[0], left[1], left[2],
                                    cells.table, cells.start, nx, ny, nz, cx, cy, cz,
                                    icx, icy, icz, lx, ly, lz, cells.grid.box.periodic[0])
    return k, tin, tout, (hx, hy, hz)


@njit(cache=True, nogil=True, inline="always")
def _wall(px, ux, iux, xw, slab):
    """Distance to the wall ahead ``xw``; inf in a periodic box or when ``ux == 0``."""
    if not slab or ux == 0.0:
        return np.inf
    return max((xw - px) * iux, 0.0)


@njit(cache=True, nogil=True, inline="always")
def advance(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset):
    """One step: move along ``direction`` consuming ``s`` of turbid path, crossing spheres
    along their chords, stopped at a slab's walls.  Returns ``(position, l, status,
    ncross, npath)`` as :func:`levyglass.transport.plane.advance` (sphere entries and exits
    appended to ``path`` when it has rows)."""
    px, py, pz = position
    ux, uy, uz = direction
    iux, iuy, iuz = inverse
    ox, oy, oz = offset
    (nx, ny, nz), (cx, cy, cz) = cells.grid.shape, cells.grid.size
    lx, ly, lz = cells.grid.box.lengths
    icx, icy, icz = cells.inverse_size
    table, start = cells.table, cells.start
    periodic = not slab
    rem = s
    l = 0.0
    lcx = np.inf
    lcy = np.inf
    lcz = np.inf
    ncross = 0
    nmax = path.shape[0]
    dirc = _dirsetup(ux, uy, uz, iux, iuy, iuz, cx, cy, cz)
    xw = lx if ux > 0.0 else 0.0
    while True:
        tw = _wall(px, ux, iux, xw, slab)
        tlim = rem if rem < tw else tw
        k, tin, tout, hx, hy, hz = _hit(px, py, pz, ux, uy, uz, dirc, tlim, lcx, lcy, lcz,
                                        table, start, nx, ny, nz, cx, cy, cz, icx, icy, icz,
                                        lx, ly, lz, periodic)
        if k >= 0:
            if npath < nmax:
                path[npath, 0] = px + tin * ux + ox
                path[npath, 1] = py + tin * uy + oy
                path[npath, 2] = pz + tin * uz + oz
                npath += 1
            if npath < nmax:
                path[npath, 0] = px + tout * ux + ox
                path[npath, 1] = py + tout * uy + oy
                path[npath, 2] = pz + tout * uz + oz
                npath += 1
            lcx = hx
            lcy = hy
            lcz = hz
            px += tout * ux
            py += tout * uy
            pz += tout * uz
            l += tout
            rem -= tin
            if rem < 0.0:
                rem = 0.0
            ncross += 1
            if ncross > max_cross:
                return (px, py, pz), l, ST_STUCK, ncross, npath
            continue
        if tw <= rem:
            l += tw
            if ux > 0.0:
                return (lx, py + tw * uy, pz + tw * uz), l, ST_FAR_WALL, ncross, npath
            return (0.0, py + tw * uy, pz + tw * uz), l, ST_ENTRY_WALL, ncross, npath
        px += rem * ux
        py += rem * uy
        pz += rem * uz
        l += rem
        return (px, py, pz), l, ST_SCATTER, ncross, npath


def trace_segment(position, direction, length, spheres, index, out_j, out_t):
    """Spheres crossed by the straight segment ``p + t u``, ``0 <= t <= length`` (not
    stopped by slab walls), of the :func:`disk_table` ``spheres`` listed by ``index``.

    Writes sphere ids into ``out_j`` and ``(t_in, t_out)`` into ``out_t`` (shape (m, 2));
    returns the number of crossings (may exceed ``m``; only ``m`` are written).  A chord
    cut by the segment's end is reported with ``t_out`` beyond ``length``."""
    cells = ray_cells(index, cell_table(spheres, index))
    return _trace(tuple(float(v) for v in position), tuple(float(v) for v in direction),
                  float(length), cells, index.items, out_j, out_t)


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _trace(position, direction, length, cells, items, out_j, out_t):
    px, py, pz = position
    ux, uy, uz = direction
    inverse = (_recip(ux), _recip(uy), _recip(uz))
    t0 = 0.0
    left = (np.inf, np.inf, np.inf)
    n = 0
    m = out_j.shape[0]
    while True:
        k, tin, tout, hit = first_hit((px + t0 * ux, py + t0 * uy, pz + t0 * uz), direction,
                                      inverse, length - t0, left, cells)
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
    _, ly, lz = cells.grid.box.lengths
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    py = _u01(bits) * ly
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    pz = _u01(bits) * lz
    return (0.0, py, pz), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def injected_direction(cells, mode, s0, s1, s2, s3):
    """The first direction into the slab by ``INJ_*`` code ``mode``: ``(direction,
    inverse, state)``."""
    ux, uy, uz, s0, s1, s2, s3 = _inject(mode, s0, s1, s2, s3)
    return (ux, uy, uz), (_recip(ux), _recip(uy), _recip(uz)), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def scattered_direction(cells, s0, s1, s2, s3):
    """A direction uniform on the unit sphere: ``(direction, inverse, state)``."""
    ux, uy, uz, s0, s1, s2, s3 = _iso(s0, s1, s2, s3)
    return (ux, uy, uz), (_recip(ux), _recip(uy), _recip(uz)), s0, s1, s2, s3


@njit(cache=True, nogil=True)
def turbid_point(cells, disks, s0, s1, s2, s3):
    """A point uniform in the turbid region of a periodic box (rejection): ``(position,
    state)``."""
    lx, ly, lz = cells.grid.box.lengths
    while True:
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        px = _u01(bits) * lx
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        py = _u01(bits) * ly
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        pz = _u01(bits) * lz
        if point_in_sphere(px, py, pz, disks.centers, disks.radius, disks.index) < 0:
            return (px, py, pz), s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def origin(cells):
    """The zero vector."""
    return (0.0, 0.0, 0.0)


@njit(cache=True, nogil=True, inline="always")
def _wrap(v, period):
    v -= np.floor(v / period) * period
    if v >= period:  # rounding
        v = 0.0
    return v


@njit(cache=True, nogil=True, inline="always")
def wrap_slab(cells, position):
    """``position`` with its periodic coordinates (y, z) brought into the box."""
    px, py, pz = position
    _, ly, lz = cells.grid.box.lengths
    if py >= ly or py < 0.0:
        py = _wrap(py, ly)
    if pz >= lz or pz < 0.0:
        pz = _wrap(pz, lz)
    return (px, py, pz)


@njit(cache=True, nogil=True, inline="always")
def wrap_box(cells, position):
    """``position`` brought into a periodic box."""
    px, py, pz = position
    lx, ly, lz = cells.grid.box.lengths
    return (_wrap(px, lx), _wrap(py, ly), _wrap(pz, lz))


@njit(cache=True, nogil=True, inline="always")
def unwrap(cells, position, offset, slab):
    """``(position, offset)``: the position brought into the box along its periodic axes
    and the offset that undoes it moved by as much (for unwrapped paths)."""
    px, py, pz = position
    ox, oy, oz = offset
    lx, ly, lz = cells.grid.box.lengths
    w = np.floor(py / ly) * ly
    py -= w
    oy += w
    w = np.floor(pz / lz) * lz
    pz -= w
    oz += w
    if not slab:
        w = np.floor(px / lx) * lx
        px -= w
        ox += w
    return (px, py, pz), (ox, oy, oz)


@njit(cache=True, nogil=True, inline="always")
def moved(vector, length, direction):
    """``vector + length * direction``."""
    return (vector[0] + length * direction[0], vector[1] + length * direction[1],
            vector[2] + length * direction[2])


@njit(cache=True, nogil=True, inline="always")
def displaced_norm2(vector, length, direction):
    """``|vector + length * direction|^2``."""
    ex = vector[0] + length * direction[0]
    ey = vector[1] + length * direction[1]
    ez = vector[2] + length * direction[2]
    return ex * ex + ey * ey + ez * ez


@njit(cache=True, nogil=True, inline="always")
def record_point(path, npath, position, offset):
    """Write ``position + offset`` into row ``npath`` of ``path``; return ``npath + 1``."""
    path[npath, 0] = position[0] + offset[0]
    path[npath, 1] = position[1] + offset[1]
    path[npath, 2] = position[2] + offset[2]
    return npath + 1
