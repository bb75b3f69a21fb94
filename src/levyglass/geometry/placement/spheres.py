"""Placing Lévy-distributed spheres, largest first, under the paper's rule: the 3D kernel.

Why this module exists: ``pack(..., dim=3)`` puts spheres one at a time, largest first,
each making up to ``attempts`` trials uniform over its allowed centre region D (slab:
``r <= x <= lx - r``, ``0 <= y < ly``, ``0 <= z < lz``; periodic box: the whole box) and
keeping the first free of overlap, or skipped if none is (the rule of the paper's §II in
three dimensions).  Two samplers give the same law:

``literal=True``
    draws every trial (three uniforms) and tests it: the rule as written, the reference.

default (sure failures counted, not drawn)
    A bitmap of voxels (side about ``VOXEL`` r_min, in tiles of 4 x 4 x 4 = one 64-bit word)
    marks the voxels lying wholly within ``r_j + r_mark - OVERLAP_TOL`` of a placed centre
    j: a trial there overlaps j for every radius ``r >= r_mark``.  With S the open
    (unmarked) voxels and q = |S ∩ D| / |D|, the number of trials before the next one in S
    is geometric, P(g) = (1 - q)^g q, and that trial is uniform over S ∩ D (a uniform open
    voxel, by the open counts of blocks of 8 tiles in a Fenwick tree, a uniform point in
    it, drawn again while outside D; once the open voxels are few, a uniform entry of a
    list of them, drawn again while stale).  S is fixed while those trials are counted (it only
    changes when a sphere is placed), every trial outside S is a sure failure, and trials
    are independent and uniform over D: so the number of trials a sphere uses, whether it
    is skipped, and where it lands (uniform over where it fits) have exactly the law of the
    literal rule; only the random streams are spent differently.  ``r_mark`` follows the
    radii down a ladder (:data:`LADDER`, from at most :data:`MARK_CAP`; the bitmap is
    rebuilt from the placed spheres when the radius falls below it), so that S stays tight
    for the larger radii too.
    A sphere whose x range is narrower than a tile (R_S close to 2) draws every trial.

The overlap test is exact: spheres overlap when their centres are closer than
``r_i + r_j - OVERLAP_TOL`` (touching is allowed), with the minimum image on periodic
axes.  It goes through a grid of cells of about ``SPHERE_CELL`` r_min that lists a placed
sphere in the cells its boundary sphere may cross (O(r^2) of them) and records in
``cover`` one sphere wholly containing each cell.  Placing largest first (``r_j >= r``), a
sphere j that overlaps a new one of centre p either contains p (then p's cell is covered
or lists j) or has its boundary cross the new sphere's boundary (then a cell that the new
boundary crosses lists j): the test visits p's cell and the cells the new boundary may
cross.

Groups, and threads.  Sphere k draws its trials in S from a stream of its own (SplitMix64
from one key of the packing's stream and k).  Spheres go in groups of up to :data:`GROUP`
consecutive ones, all of radius at least r_mark: every sphere of a group draws in the same
S and tests against the same packing P (the spheres placed before the group); then, in
order, each one's first trial free of P is tested against the spheres of the group placed
before it, and should it overlap one, that sphere's next trials go on against P and them.
This keeps the literal law: a trial outside S, or overlapping P, overlaps the larger
packing as well, so the first trial free of it is the first of those free of P that
misses the group's spheres; and trials are independent, so the sampler may change from
one to the next.  The spheres of a group are shared among the threads (one after the
other on one thread, with the same streams and the same results), and the bitmap rebuilds
run on every thread, each marking the tiles of its own z layers, which gives the same
bits and counts.
So a seed fixes the packing, and its counters, whatever the number of threads.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
from numba import njit, prange, uint64

from ...rng import bits_to_double, stream_states, xoshiro_step, store_state
from ..budget import SPHERE_CELL, VOXEL, VOXEL_LIST_BYTES, sphere_grid_shape, voxel_tiles
from ..params import OVERLAP_TOL

__all__ = ["place_spheres", "SPHERE_STATS", "LADDER", "LADDER_FLOOR"]

#: Counters of the kernel's ``stats`` array, by slot: spheres placed and skipped, trials
#: used (counted and drawn), trials drawn, exact overlap tests, bitmap rebuilds, list
#: entries of the overlap grid, open-voxel lists made or compacted, spheres of a group
#: whose first free trial overlapped a sphere of the group placed before them.
SPHERE_STATS = ("placed", "skipped", "trials", "drawn", "tests", "rebuilds", "entries", "lists",
                "regrouped")
(_PLACED, _SKIPPED, _TRIALS, _DRAWN, _TESTS, _REBUILDS, _ENTRIES, _LISTS,
 _REGROUPED) = range(len(SPHERE_STATS))
#: The slot after them: the radii gone through (read by a progress bar while the kernel runs).
_PROGRESS = len(SPHERE_STATS)

#: The marking radius r_mark steps down to r_min + LADDER (r - r_min) when the radius r
#: falls below it (and to r_min once r - r_min < :data:`LADDER_FLOOR`).
LADDER = 0.7
LADDER_FLOOR = 0.1
#: ... and is never above MARK_CAP: the large spheres, which find room at once, are not
#: worth rebuilding the bitmap for (nor marking their inflated balls (r_j + r)^3 wide).
MARK_CAP = 10.0
#: The open counts are kept per block of 2**BLOCK_SHIFT tiles (a Fenwick tree over the
#: blocks): a draw walks the tree, then the block's tiles.
BLOCK_SHIFT = 3
#: Spheres a group (module docstring): at most this many consecutive spheres, all of radius
#: at least r_mark, try against the same packing, on every thread.
GROUP = 8
#: Below this open fraction of the voxels, the open voxels are drawn from a list of them.
LIST_FROM = 0.02
#: Margins of the cell and voxel classifications (units of r_min), far above rounding.
_EPS = 1e-7

_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def _popcount(x):
    x = x - ((x >> uint64(1)) & uint64(0x5555555555555555))
    x = (x & uint64(0x3333333333333333)) + ((x >> uint64(2)) & uint64(0x3333333333333333))
    x = (x + (x >> uint64(4))) & uint64(0x0F0F0F0F0F0F0F0F)
    return int((x * uint64(0x0101010101010101)) >> uint64(56))


@njit(cache=True, nogil=True, inline="always")
def _box_dist2(px, py, pz, x0, y0, z0, sx, sy, sz):
    """(nearest, farthest) squared distance from (px, py, pz) to the box
    [x0, x0 + sx] x [y0, y0 + sy] x [z0, z0 + sz]."""
    qx = min(max(px, x0), x0 + sx) - px
    qy = min(max(py, y0), y0 + sy) - py
    qz = min(max(pz, z0), z0 + sz) - pz
    fx = max(abs(px - x0), abs(px - x0 - sx))
    fy = max(abs(py - y0), abs(py - y0 - sy))
    fz = max(abs(pz - z0), abs(pz - z0 - sz))
    return qx * qx + qy * qy + qz * qz, fx * fx + fy * fy + fz * fz


# ----------------------------------------------------------------------------- overlap grid
@njit(cache=True, nogil=True)
def _grid_add(j, P, hc, ent, nent, shape, size, perx):
    """List sphere j in the cells its boundary may cross (``hc[c, 0]``: the head of cell c's
    chain in ``ent``, pairs (sphere, next)), and as the cover (``hc[c, 1]``) of the cells it
    contains wholly (when they have none); returns (ent, nent), ``ent`` grown if need be."""
    nx, ny, nz = shape
    cx, cy, cz = size
    x, y, z, r = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
    rp2 = (r + _EPS) ** 2
    rm2 = (r - _EPS) ** 2
    ix0 = int(math.floor((x - r - _EPS) / cx))
    ix1 = int(math.floor((x + r + _EPS) / cx))
    if not perx:
        ix0 = max(ix0, 0)
        ix1 = min(ix1, nx - 1)
    iy0 = int(math.floor((y - r - _EPS) / cy))
    iy1 = int(math.floor((y + r + _EPS) / cy))
    iz0 = int(math.floor((z - r - _EPS) / cz))
    iz1 = int(math.floor((z + r + _EPS) / cz))
    for iz in range(iz0, iz1 + 1):
        wz = iz % nz
        for iy in range(iy0, iy1 + 1):
            wy = iy % ny
            for ix in range(ix0, ix1 + 1):
                d0, d1 = _box_dist2(x, y, z, ix * cx, iy * cy, iz * cz, cx, cy, cz)
                if d0 > rp2:
                    continue
                c = (wz * ny + wy) * nx + (ix % nx)
                if d1 < rm2:
                    if hc[c, 1] < 0:
                        hc[c, 1] = j
                    continue
                if 2 * nent + 2 > ent.shape[0]:
                    grown = np.empty(2 * ent.shape[0], dtype=np.int32)
                    grown[: ent.shape[0]] = ent
                    ent = grown
                ent[2 * nent] = j
                ent[2 * nent + 1] = hc[c, 0]
                hc[c, 0] = nent
                nent += 1
    return ent, nent


@njit(cache=True, nogil=True, inline="always")
def _pair(j, px, py, pz, r, P, lengths, perx):
    """Whether sphere j and the sphere (p, r) overlap (minimum image on periodic axes)."""
    lx, ly, lz = lengths
    dx = P[j, 0] - px
    if perx:
        dx -= lx * math.floor(dx / lx + 0.5)
    dy = P[j, 1] - py
    dy -= ly * math.floor(dy / ly + 0.5)
    dz = P[j, 2] - pz
    dz -= lz * math.floor(dz / lz + 0.5)
    s = r + P[j, 3] - OVERLAP_TOL
    return s > 0.0 and dx * dx + dy * dy + dz * dz < s * s


@njit(cache=True, nogil=True)
def _cell_hit(c, px, py, pz, r, P, hc, ent, lengths, perx, tests):
    """A sphere of cell c (its cover, then its list) overlapping (p, r), or -1."""
    j = hc[c, 1]
    if j >= 0:
        tests[0] += 1
        if _pair(j, px, py, pz, r, P, lengths, perx):
            return j
    e = hc[c, 0]
    while e >= 0:
        j = ent[2 * e]
        tests[0] += 1
        if _pair(j, px, py, pz, r, P, lengths, perx):
            return j
        e = ent[2 * e + 1]
    return -1


@njit(cache=True, nogil=True)
def _overlap(px, py, pz, r, P, hc, ent, shape, size, lengths, perx, tests):
    """A placed sphere overlapping the sphere of centre p and radius r (not smaller than
    any placed one), or -1: p's cell, then the cells the boundary of (p, r) may cross."""
    nx, ny, nz = shape
    cx, cy, cz = size
    ix = min(int(px / cx), nx - 1)
    iy = min(int(py / cy), ny - 1)
    iz = min(int(pz / cz), nz - 1)
    c0 = (iz * ny + iy) * nx + ix
    j = _cell_hit(c0, px, py, pz, r, P, hc, ent, lengths, perx, tests)
    if j >= 0:
        return j
    # the boundary of (p, r) crosses, in the column of cells (ky, kz), the cells whose x
    # lies at a distance in [a, b] from px: a, b from the column's nearest and farthest
    # points in (y, z) (O(r^2) cells, not the O(r^3) of the bounding box)
    rp2 = (r + _EPS) ** 2
    rm2 = (r - _EPS) ** 2 if r > _EPS else 0.0
    iy0 = int(math.floor((py - r - _EPS) / cy))
    iy1 = int(math.floor((py + r + _EPS) / cy))
    iz0 = int(math.floor((pz - r - _EPS) / cz))
    iz1 = int(math.floor((pz + r + _EPS) / cz))
    for kz in range(iz0, iz1 + 1):
        wz = kz % nz
        z0 = kz * cz
        qz = min(max(pz, z0), z0 + cz) - pz
        fz = max(abs(pz - z0), abs(pz - z0 - cz))
        for ky in range(iy0, iy1 + 1):
            wy = ky % ny
            y0 = ky * cy
            qy = min(max(py, y0), y0 + cy) - py
            fy = max(abs(py - y0), abs(py - y0 - cy))
            d0 = qy * qy + qz * qz
            if d0 > rp2:
                continue
            d1 = fy * fy + fz * fz
            b = math.sqrt(rp2 - d0)
            a = math.sqrt(rm2 - d1) if rm2 > d1 else 0.0
            # x in [px + a, px + b] and [px - b, px - a] (one range when they meet)
            lo1 = int(math.floor((px + a) / cx))
            hi1 = int(math.floor((px + b) / cx))
            lo0 = int(math.floor((px - b) / cx))
            hi0 = int(math.floor((px - a) / cx))
            if hi0 >= lo1 - 1:
                hi0 = hi1
                lo1 = hi1 + 1
            for half in range(2):
                klo = lo0 if half == 0 else lo1
                khi = hi0 if half == 0 else hi1
                if not perx:
                    klo = max(klo, 0)
                    khi = min(khi, nx - 1)
                for kx in range(klo, khi + 1):
                    c = (wz * ny + wy) * nx + (kx % nx)
                    if c == c0:
                        continue
                    j = _cell_hit(c, px, py, pz, r, P, hc, ent, lengths, perx, tests)
                    if j >= 0:
                        return j
    return -1


# ----------------------------------------------------------------------------- voxel bitmap
@njit(cache=True, nogil=True, inline="always")
def _fen_add(fen, b, d):
    i = b + 1
    nb = fen.shape[0] - 1
    while i <= nb:
        fen[i] += d
        i += i & (-i)


@njit(cache=True, nogil=True, inline="always")
def _tile_mask(x, r2, x0, hx, srow):
    """The voxels of a tile at x0 (4 x 4 x 4 voxels, of side hx in x) whose farthest corner
    lies within sqrt(r2) of the centre, as bits ``(vz * 4 + vy) * 4 + vx``; ``srow[4 vz +
    vy]``: the squared farthest (y, z) distance of the tile's row (vy, vz) of voxels."""
    # distances to the tile's five voxel faces across x, then each voxel's farthest
    e0 = abs(x - x0)
    e1 = abs(x - x0 - hx)
    e2 = abs(x - x0 - 2 * hx)
    e3 = abs(x - x0 - 3 * hx)
    e4 = abs(x - x0 - 4 * hx)
    a0 = max(e0, e1)
    a1 = max(e1, e2)
    a2 = max(e2, e3)
    a3 = max(e3, e4)
    a0 *= a0
    a1 *= a1
    a2 *= a2
    a3 *= a3
    mask = uint64(0)
    for i in range(16):
        s = srow[i]
        b = ((uint64(1) if s + a0 < r2 else uint64(0))
             | (uint64(2) if s + a1 < r2 else uint64(0))
             | (uint64(4) if s + a2 < r2 else uint64(0))
             | (uint64(8) if s + a3 < r2 else uint64(0)))
        mask |= b << uint64(4 * i)
    return mask


@njit(cache=True, nogil=True)
def _mark_ball(x, y, z, reff, tiles, tshape, hsize, perx, wz_lo, wz_hi, counts, blk, fen, layer,
               vs, srow):
    """Mark the voxels lying wholly within ``reff`` of (x, y, z) in the tiles of z layers
    [wz_lo, wz_hi); with ``counts``, update the open counts too (per block of tiles and its
    Fenwick tree, per x layer of voxels, in total ``vs[0]``).  ``srow``: scratch of 16.

    A tile is visited when its nearest point lies within reff, and marked whole when its
    farthest does: the squared distances are the sums qx^2 + qy^2 + qz^2 of the nearest
    (farthest) offsets on each axis, those of y and z taken once a row of tiles (a row
    whose nearest (y, z) offset alone reaches r2 is passed over: the sum only grows with
    qx^2)."""
    ntx, nty, ntz = tshape
    hx, hy, hz = hsize
    tx_, ty_, tz_ = 4.0 * hx, 4.0 * hy, 4.0 * hz
    r2 = reff * reff
    tx0 = int(math.floor((x - reff) / tx_))
    tx1 = int(math.floor((x + reff) / tx_))
    if not perx:
        tx0 = max(tx0, 0)
        tx1 = min(tx1, ntx - 1)
    ty0 = int(math.floor((y - reff) / ty_))
    ty1 = int(math.floor((y + reff) / ty_))
    tz0 = int(math.floor((z - reff) / tz_))
    tz1 = int(math.floor((z + reff) / tz_))
    wx0 = tx0 % ntx
    cur = -1
    delta = 0
    col = uint64(0x1111111111111111)
    for kz in range(tz0, tz1 + 1):
        wz = kz % ntz
        if wz < wz_lo or wz >= wz_hi:
            continue
        z0 = kz * tz_
        qz = min(max(z, z0), z0 + tz_) - z
        fz = max(abs(z - z0), abs(z - z0 - tz_))
        qz2 = qz * qz
        fz2 = fz * fz
        for ky in range(ty0, ty1 + 1):
            y0 = ky * ty_
            qy = min(max(y, y0), y0 + ty_) - y
            qy2 = qy * qy
            if qy2 + qz2 >= r2:
                continue
            fy = max(abs(y - y0), abs(y - y0 - ty_))
            fy2 = fy * fy
            wy = ky % nty
            base = (wz * nty + wy) * ntx
            rows = False
            wx = wx0
            for kx in range(tx0, tx1 + 1):
                x0 = kx * tx_
                qx = min(max(x, x0), x0 + tx_) - x
                cwx = wx
                t = base + wx
                wx += 1
                if wx == ntx:
                    wx = 0
                if qx * qx + qy2 + qz2 >= r2:
                    continue
                old = tiles[t]
                if old == _ONES:
                    continue
                fx = max(abs(x - x0), abs(x - x0 - tx_))
                if fx * fx + fy2 + fz2 < r2:
                    mask = _ONES
                else:
                    if not rows:
                        # the row's squared farthest (y, z) offsets, voxel row by voxel row
                        for vz in range(4):
                            a = max(abs(z - z0 - vz * hz), abs(z - z0 - (vz + 1) * hz))
                            for vy in range(4):
                                b = max(abs(y - y0 - vy * hy), abs(y - y0 - (vy + 1) * hy))
                                srow[4 * vz + vy] = a * a + b * b
                        rows = True
                    mask = _tile_mask(x, r2, x0, hx, srow)
                if not counts:
                    tiles[t] = old | mask
                    continue
                new = mask & ~old
                if new == 0:
                    continue
                tiles[t] = old | new
                k = _popcount(new)
                bi = t >> BLOCK_SHIFT
                if bi != cur:
                    if cur >= 0 and delta != 0:
                        blk[cur] -= delta
                        _fen_add(fen, cur, -delta)
                    cur = bi
                    delta = 0
                delta += k
                vs[0] -= k
                if layer.shape[0] > 0:
                    for v in range(4):
                        layer[4 * cwx + v] -= _popcount(new & (col << uint64(v)))
    if cur >= 0 and delta != 0:
        blk[cur] -= delta
        _fen_add(fen, cur, -delta)


@njit(cache=True, nogil=True)
def _vox_mark(x, y, z, reff, tiles, blk, fen, layer, vs, tshape, hsize, perx, srow):
    """Mark the voxels lying wholly within ``reff`` of (x, y, z) and update the open counts
    (:func:`_mark_ball` over every z layer)."""
    _mark_ball(x, y, z, reff, tiles, tshape, hsize, perx, 0, tshape[2], True, blk, fen, layer, vs,
               srow)


@njit(cache=True, nogil=True)
def _vox_reset(tiles, blk, fen, layer, vs, tshape):
    """All voxels open: the bitmap and its counts before any sphere is marked."""
    ntx, nty, ntz = tshape
    nt = tiles.shape[0]
    tiles[:] = 0
    nb = blk.shape[0]
    for b in range(nb):
        blk[b] = 64 * (min(nt, (b + 1) << BLOCK_SHIFT) - (b << BLOCK_SHIFT))
    fen[:] = 0
    for b in range(nb):  # O(nb) Fenwick build
        i = b + 1
        fen[i] += blk[b]
        p = i + (i & (-i))
        if p <= nb:
            fen[p] += fen[i]
    for i in range(layer.shape[0]):
        layer[i] = 16 * nty * ntz
    vs[0] = 64 * nt


@njit(cache=True, nogil=True)
def _vox_draw(u, tiles, blk, fen, vs, nbits):
    """The open voxel of rank ``floor(u * open)`` (u in [0, 1)): (tile, bit in the tile)."""
    k = min(int(u * vs[0]), vs[0] - 1)
    nb = fen.shape[0] - 1
    pos = 0
    step = nbits
    while step > 0:
        if pos + step <= nb and fen[pos + step] <= k:
            pos += step
            k -= fen[pos]
        step >>= 1
    t = pos << BLOCK_SHIFT
    while True:
        o = 64 - _popcount(tiles[t])
        if k < o:
            break
        k -= o
        t += 1
    w = ~tiles[t]
    while k > 0:
        w &= w - uint64(1)
        k -= 1
    bit = _popcount((w & (~w + uint64(1))) - uint64(1))
    return t, bit


@njit(cache=True, nogil=True)
def _open_in_d(r, layer, vs, hx, lx):
    """Open voxel volume inside the slab's x range [r, lx - r], in voxels."""
    s = float(vs[0])
    nvx = layer.shape[0]
    lo = r
    hi = lx - r
    for i in range(0, min(nvx, int(lo / hx) + 1)):
        f = (min((i + 1) * hx, hi) - max(i * hx, lo)) / hx
        s -= layer[i] * (1.0 - min(max(f, 0.0), 1.0))
    for i in range(max(int(lo / hx) + 1, int(hi / hx)), nvx):
        f = (min((i + 1) * hx, hi) - max(i * hx, lo)) / hx
        s -= layer[i] * (1.0 - min(max(f, 0.0), 1.0))
    return s


# ----------------------------------------------------------------------------- one sphere
@njit(cache=True, nogil=True)
def _literal_trials(r, attempts, state, P, hc, ent, shape, size, lengths,
                    perx, tests):
    """The paper's rule for one sphere, every trial drawn: up to ``attempts`` uniform
    positions over D, the first free of overlap kept.  Returns (x, y, z, trials used),
    x = -1 if none was free."""
    lx, ly, lz = lengths
    span = lx if perx else lx - 2.0 * r
    off = 0.0 if perx else r
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    for a in range(attempts):
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        px = off + bits_to_double(u) * span
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        py = bits_to_double(u) * ly
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        pz = bits_to_double(u) * lz
        if _overlap(px, py, pz, r, P, hc, ent, shape, size, lengths, perx,
                    tests) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, pz, a + 1
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, 0.0, attempts


@njit(cache=True, nogil=True, inline="always")
def _splitmix(x):
    """SplitMix64's output function (Steele, Lea and Flood 2014) of a 64-bit counter."""
    z = (x ^ (x >> uint64(30))) * uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> uint64(27))) * uint64(0x94D049BB133111EB)
    return z ^ (z >> uint64(31))


@njit(cache=True, nogil=True)
def _sphere_state(key, k, st):
    """The xoshiro256** state of sphere k's trials (``st``, 4 words): SplitMix64 from the
    packing's ``key``, 4 words a sphere."""
    g = uint64(0x9E3779B97F4A7C15)
    x = key + uint64(4) * uint64(k) * g
    st[0] = _splitmix(x + g)
    st[1] = _splitmix(x + uint64(2) * g)
    st[2] = _splitmix(x + uint64(3) * g)
    st[3] = _splitmix(x + uint64(4) * g)


@njit(cache=True, nogil=True)
def _counted_trials(r, attempts, state, P, hc, ent, shape, size, lengths,
                    perx, tests, tiles, blk, fen, layer, vs, tshape, hsize, nbits, drawn, alist,
                    la):
    """The paper's rule for one sphere with the trials outside the open voxels S counted,
    not drawn (module docstring): same law of trials used and position as
    :func:`_literal_trials`.  Returns (x, y, z, trials used), x = -1 if none was free."""
    lx, ly, lz = lengths
    ntx, nty, ntz = tshape
    hx, hy, hz = hsize
    if vs[0] <= 0:
        return -1.0, 0.0, 0.0, attempts
    if perx:
        q = float(vs[0]) / (4.0 * ntx * 4.0 * nty * 4.0 * ntz)
        off = 0.0
        hi = lx
    else:
        q = _open_in_d(r, layer, vs, hx, lx) * hx * hy * hz / ((lx - 2.0 * r) * ly * lz)
        off = r
        hi = lx - r
    if q <= 0.0:
        return -1.0, 0.0, 0.0, attempts
    lq = math.log1p(-q) if q < 1.0 else -math.inf
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    a = 0
    while True:
        # trials in marked voxels (sure failures) before the next one in S
        u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        if q < 1.0:
            g = math.log(1.0 - bits_to_double(u)) / lq
            if g >= attempts - a:
                break
            a += int(g)
        a += 1
        # that trial: uniform over S ∩ D (drawn again, the same trial, while outside D)
        while True:
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            if la[0] > 0:
                # a uniform entry of the open-voxel list, drawn again while it is stale
                # (marked since the list was made): uniform over the open voxels
                while True:
                    e = min(int(bits_to_double(u) * la[0]), la[0] - 1)
                    v = _ent_get(alist, e)
                    t = v >> 6
                    bit = v & 63
                    if not (tiles[t] >> uint64(bit)) & uint64(1):
                        break
                    u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            else:
                tf, bf = _vox_draw(bits_to_double(u), tiles, blk, fen, vs, nbits)
                t = np.int64(tf)
                bit = np.int64(bf)
            tx = t % ntx
            ty = (t // ntx) % nty
            tz = t // (ntx * nty)
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            px = (4 * tx + (bit & 3) + bits_to_double(u)) * hx
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            py = (4 * ty + ((bit >> 2) & 3) + bits_to_double(u)) * hy
            u, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            pz = (4 * tz + (bit >> 4) + bits_to_double(u)) * hz
            if px >= off and px <= hi:
                break
        if px >= lx:
            px -= lx
        if py >= ly:
            py -= ly
        if pz >= lz:
            pz -= lz
        drawn[0] += 1
        if _overlap(px, py, pz, r, P, hc, ent, shape, size, lengths, perx, tests) == -1:
            store_state(state, s0, s1, s2, s3)
            return px, py, pz, a
        if a >= attempts:
            break
    store_state(state, s0, s1, s2, s3)
    return -1.0, 0.0, 0.0, attempts


@njit(cache=True, nogil=True, parallel=True)
def _counted_group(k, g, rad, key, out, cnt, sts, attempts, P, hc, ent, shape, size, lengths,
                   perx, tiles, blk, fen, layer, vs, tshape, hsize, nbits, alist, la, threads):
    """Spheres k ... k + g - 1 of a group against the same packing and the same open voxels,
    on every thread (``threads > 1``) or one after the other: row i of ``out`` is (x, y, z,
    trials used) of sphere k + i, row i of ``cnt`` its (pair tests, trials drawn); ``sts[i]``
    is left at the state after its last trial."""
    if threads > 1:
        for i in prange(g):
            _group_member(i, k, rad, key, out, cnt, sts, attempts, P, hc, ent, shape, size,
                          lengths, perx, tiles, blk, fen, layer, vs, tshape, hsize, nbits, alist,
                          la)
    else:
        for i in range(g):
            _group_member(i, k, rad, key, out, cnt, sts, attempts, P, hc, ent, shape, size,
                          lengths, perx, tiles, blk, fen, layer, vs, tshape, hsize, nbits, alist,
                          la)


@njit(cache=True, nogil=True)
def _group_member(i, k, rad, key, out, cnt, sts, attempts, P, hc, ent, shape, size, lengths,
                  perx, tiles, blk, fen, layer, vs, tshape, hsize, nbits, alist, la):
    """Sphere k + i of :func:`_counted_group`, from the start of its stream."""
    st = sts[i]
    _sphere_state(key, k + i, st)
    cnt[i, 0] = 0
    cnt[i, 1] = 0
    px, py, pz, a = _counted_trials(rad[k + i], attempts, st, P, hc, ent, shape, size, lengths,
                                    perx, cnt[i, 0:1], tiles, blk, fen, layer, vs, tshape, hsize,
                                    nbits, cnt[i, 1:2], alist, la)
    out[i, 0] = px
    out[i, 1] = py
    out[i, 2] = pz
    out[i, 3] = a


@njit(cache=True, nogil=True, inline="always")
def _ent_get(alist, e):
    """Entry e of the open-voxel list: the voxel 64 * tile + bit, in 5 bytes (one load of a
    cache line, where a tile array and a bit array beside it took two)."""
    i = 5 * e
    return (np.int64(alist[i]) | (np.int64(alist[i + 1]) << 8) | (np.int64(alist[i + 2]) << 16)
            | (np.int64(alist[i + 3]) << 24) | (np.int64(alist[i + 4]) << 32))


@njit(cache=True, nogil=True, inline="always")
def _ent_put(alist, e, v):
    i = 5 * e
    for b in range(5):
        alist[i + b] = np.uint8((v >> (8 * b)) & 255)


@njit(cache=True, nogil=True)
def _list_fill(tiles, alist, la):
    """The open-voxel list (:func:`_ent_get`, 5 bytes a voxel) from the bitmap: every open
    voxel once."""
    na = 0
    for t in range(tiles.shape[0]):
        w = ~tiles[t]
        while w != 0:
            _ent_put(alist, na, 64 * t + _popcount((w & (~w + uint64(1))) - uint64(1)))
            na += 1
            w &= w - uint64(1)
    la[0] = na


@njit(cache=True, nogil=True)
def _list_compact(tiles, alist, la):
    """Drop the stale entries (voxels marked since) of the open-voxel list."""
    j = 0
    for i in range(la[0]):
        v = _ent_get(alist, i)
        if not (tiles[v >> 6] >> uint64(v & 63)) & uint64(1):
            _ent_put(alist, j, v)
            j += 1
    la[0] = j


@njit(cache=True, nogil=True)
def _list_keep(tiles, alist, la, vs, list_from):
    """Before a sphere: make the open-voxel list once the open voxels are few enough, or
    drop its stale entries once they are half of it; returns the lists made or compacted."""
    if la[0] == 0 and 5 * vs[0] <= alist.shape[0] and vs[0] <= list_from * 64.0 * tiles.shape[0]:
        _list_fill(tiles, alist, la)
        return 1
    if la[0] > 0 and 2 * vs[0] < la[0]:
        _list_compact(tiles, alist, la)
        return 1
    return 0


# ----------------------------------------------------------------------------- the sphere loop
@njit(cache=True, nogil=True)
def _rebuild(rm, m, P, tiles, blk, fen, layer, vs, tshape, hsize, perx, srow):
    """The bitmap for marking radius rm from the m spheres placed, one sphere after the
    other (the reference of :func:`_rebuild_threads`)."""
    _vox_reset(tiles, blk, fen, layer, vs, tshape)
    for j in range(m):
        _vox_mark(P[j, 0], P[j, 1], P[j, 2], P[j, 3] + rm - OVERLAP_TOL - _EPS, tiles, blk, fen, layer, vs,
                  tshape, hsize, perx, srow)


@njit(cache=True, nogil=True, parallel=True)
def _rebuild_threads(rm, m, P, tiles, blk, fen, layer, vs, tshape, hsize, perx, nch):
    """:func:`_rebuild` on every thread, the same bitmap and counts bit for bit: each
    thread marks the tiles of its own z layers (the marks of a tile are an OR, so their
    order does not matter), then the open counts are recounted from the bitmap.  ``nch``:
    chunks of z layers (a few a thread; any number gives the same result)."""
    ntx, nty, ntz = tshape
    nt = tiles.shape[0]
    nch = min(ntz, max(1, nch))
    for c in prange(nch):
        lo = c * ntz // nch
        hi = (c + 1) * ntz // nch
        tiles[lo * nty * ntx: hi * nty * ntx] = 0
        srow = np.empty(16)
        for j in range(m):
            _mark_ball(P[j, 0], P[j, 1], P[j, 2], P[j, 3] + rm - OVERLAP_TOL - _EPS, tiles, tshape,
                       hsize, perx, lo, hi, False, blk, fen, layer, vs, srow)
    nb = blk.shape[0]
    for b in prange(nb):
        o = 0
        for t in range(b << BLOCK_SHIFT, min(nt, (b + 1) << BLOCK_SHIFT)):
            o += 64 - _popcount(tiles[t])
        blk[b] = o
    fen[:] = 0
    total = 0
    for b in range(nb):  # O(nb) Fenwick build
        total += blk[b]
        i = b + 1
        fen[i] += blk[b]
        q = i + (i & (-i))
        if q <= nb:
            fen[q] += fen[i]
    vs[0] = total
    nl = layer.shape[0]
    if nl > 0:
        # open voxels per x layer: partial counts per chunk of z layers, then summed
        part = np.zeros((nch, nl), dtype=np.int64)
        col = uint64(0x1111111111111111)
        for c in prange(nch):
            for t in range((c * ntz // nch) * nty * ntx, ((c + 1) * ntz // nch) * nty * ntx):
                w = ~tiles[t]
                if w == 0:
                    continue
                wx = t % ntx
                for v in range(4):
                    part[c, 4 * wx + v] += _popcount(w & (col << uint64(v)))
        for i in range(nl):
            o = 0
            for c in range(nch):
                o += part[c, i]
            layer[i] = o


@njit(cache=True, nogil=True)
def _put(m, px, py, pz, r, rm, P, hc, ent, nent, shape, size, perx, mark, tiles, blk, fen, layer,
         vs, tshape, hsize, srow):
    """Place sphere m at p: its row of ``P``, its cells in the grid and, with ``mark``, its
    voxels in the bitmap (marked for radii >= rm); returns (ent, nent)."""
    P[m, 0] = px
    P[m, 1] = py
    P[m, 2] = pz
    P[m, 3] = r
    ent, nent = _grid_add(m, P, hc, ent, nent, shape, size, perx)
    if mark:
        _vox_mark(px, py, pz, r + rm - OVERLAP_TOL - _EPS, tiles, blk, fen, layer, vs, tshape,
                  hsize, perx, srow)
    return ent, nent


@njit(cache=True, nogil=True)
def _sphere_kernel(rad, nfix, P, hc, ent, shape, size, lengths, perx,
                   attempts, literal, state, tiles, blk, fen, layer, tshape, hsize, alist, list_from,
                   stats, nch, threads):
    """Place the spheres of radii ``rad`` (descending) after the ``nfix`` fixed ones already
    in ``P``; returns (number of spheres in the box, the grid's entries array)."""
    nent = 0
    for j in range(nfix):
        ent, nent = _grid_add(j, P, hc, ent, nent, shape, size, perx)
    m = nfix
    n = rad.shape[0]
    rmin = rad[n - 1] if n > 0 else 1.0
    rm = min(rad[0], max(MARK_CAP, rmin)) if n > 0 else 1.0
    vs = np.zeros(1, dtype=np.int64)
    tests = np.zeros(1, dtype=np.int64)
    drawn = np.zeros(1, dtype=np.int64)
    la = np.zeros(1, dtype=np.int64)
    srow = np.empty(16)
    # a group's spheres: their streams, results (x, y, z, trials used) and counts (pair
    # tests, trials drawn)
    sts = np.zeros((GROUP, 4), dtype=np.uint64)
    out = np.zeros((GROUP, 4))
    cnt = np.zeros((GROUP, 2), dtype=np.int64)
    key = uint64(0)
    if not literal:
        key, s0, s1, s2, s3 = xoshiro_step(state[0], state[1], state[2], state[3])
        store_state(state, s0, s1, s2, s3)
    nbits = 1
    while 2 * nbits <= fen.shape[0] - 1:
        nbits *= 2
    lx = lengths[0]
    tile_x = 4.0 * hsize[0]
    if not literal:
        _rebuild_threads(rm, m, P, tiles, blk, fen, layer, vs, tshape, hsize, perx, nch)
    k = 0
    while k < n:
        r = rad[k]
        stats[_PROGRESS] = k
        if not literal and r < rm:
            rm = rmin if r - rmin < LADDER_FLOOR else rmin + LADDER * (r - rmin)
            _rebuild_threads(rm, m, P, tiles, blk, fen, layer, vs, tshape, hsize, perx, nch)
            stats[_REBUILDS] += 1
            la[0] = 0
        if not literal:
            stats[_LISTS] += _list_keep(tiles, alist, la, vs, list_from)
        if literal or (not perx and lx - 2.0 * r < tile_x):
            px, py, pz, a = _literal_trials(r, attempts, state, P, hc, ent,
                                            shape, size, lengths, perx, tests)
            if not literal:
                drawn[0] += a
        elif k + 1 < n and rad[k + 1] >= rm:
            # a group: spheres k ... k + g - 1 draw in the same open voxels and test against
            # the same packing (on every thread), then each one's first free trial is tested
            # against the group's spheres placed before it (module docstring)
            g = 2
            while g < GROUP and k + g < n and rad[k + g] >= rm:
                g += 1
            _counted_group(k, g, rad, key, out, cnt, sts, attempts, P, hc, ent, shape, size,
                           lengths, perx, tiles, blk, fen, layer, vs, tshape, hsize, nbits, alist,
                           la, threads)
            m0 = m
            for i in range(g):
                r = rad[k + i]
                stats[_PROGRESS] = k + i
                tests[0] += cnt[i, 0]
                drawn[0] += cnt[i, 1]
                px, py, pz, a = out[i, 0], out[i, 1], out[i, 2], int(out[i, 3])
                hit = False
                if px >= 0.0:
                    for j in range(m0, m):
                        tests[0] += 1
                        if _pair(j, px, py, pz, r, P, lengths, perx):
                            hit = True
                            break
                if hit:
                    # that trial overlaps a sphere of the group: the next ones, against the
                    # packing with it (trials are independent: their sampler may change
                    # between two)
                    stats[_REGROUPED] += 1
                    if a >= attempts:
                        px = -1.0
                    else:
                        px, py, pz, b = _counted_trials(r, attempts - a, sts[i], P, hc, ent,
                                                        shape, size, lengths, perx, tests, tiles,
                                                        blk, fen, layer, vs, tshape, hsize, nbits,
                                                        drawn, alist, la)
                        a += b
                stats[_TRIALS] += a
                if px < 0.0:
                    stats[_SKIPPED] += 1
                    continue
                ent, nent = _put(m, px, py, pz, r, rm, P, hc, ent, nent, shape, size, perx, True,
                                 tiles, blk, fen, layer, vs, tshape, hsize, srow)
                m += 1
                stats[_PLACED] += 1
            k += g
            continue
        else:
            _sphere_state(key, k, sts[0])
            px, py, pz, a = _counted_trials(r, attempts, sts[0], P, hc, ent,
                                            shape, size, lengths, perx, tests, tiles, blk, fen,
                                            layer, vs, tshape, hsize, nbits, drawn, alist, la)
        k += 1
        stats[_TRIALS] += a
        if px < 0.0:
            stats[_SKIPPED] += 1
            continue
        ent, nent = _put(m, px, py, pz, r, rm, P, hc, ent, nent, shape, size, perx, not literal,
                         tiles, blk, fen, layer, vs, tshape, hsize, srow)
        m += 1
        stats[_PLACED] += 1
    stats[_TESTS] = tests[0]
    stats[_DRAWN] = drawn[0] if not literal else stats[_TRIALS]
    stats[_ENTRIES] = nent
    return m, ent


# ----------------------------------------------------------------------------- Python layer
def place_spheres(rad, lengths, boundary="slab", *, attempts=10_000, seed=0, literal=False,
                  fixed=None, cell=None, voxel=None, list_from=LIST_FROM, progress=False,
                  report=None):
    """Place spheres of the given radii (descending) in a box under the paper's rule.

    Parameters
    ----------
    rad : array_like of float64
        Radii, largest first (units of r_min).
    lengths : (lx, ly, lz)
        Box; y and z periodic, x too when ``boundary == "periodic"``.
    attempts : int
        Uniform trials a sphere (>= 1).
    seed : int
        Root seed of the single random stream (the stream of 2D's ``place``:
        ``stream_states(seed, "placement", 1)``).
    literal : bool
        Draw every trial (the reference); default: the trials in marked voxels counted.
    fixed : tuple of arrays (x, y, z, r), optional
        Spheres already in the box, none smaller than ``rad[0]`` (they come first in the
        result; for tests).
    cell, voxel : float, optional
        Side of the overlap grid's cells and of the voxels (default
        :data:`~levyglass.geometry.budget.SPHERE_CELL`, :data:`~levyglass.geometry.budget.VOXEL`,
        widened under their memory caps).
    list_from : float
        The open fraction of the voxels below which a trial's voxel is drawn from a list
        of the open voxels instead of the Fenwick tree (same law; default
        :data:`LIST_FROM`; at most :data:`~levyglass.geometry.budget.VOXEL_LIST_BYTES`).
    progress : bool
        Show a progress bar (tqdm, on a terminal only) of the radii gone through.
    report : callable, optional
        Called as ``report(radii_done, n_radii, seconds)`` about every 30 s while the
        kernel runs (benchmarks).

    Returns
    -------
    (centers, r, stats) : (m, 3) and (m,) float64 arrays of the spheres in the box and a
    dict of counts (:data:`SPHERE_STATS`, ``seconds``).
    """
    rad = np.ascontiguousarray(rad, dtype=np.float64)
    if rad.ndim != 1:
        raise ValueError("rad must be one-dimensional")
    if rad.size > 1 and np.any(np.diff(rad) > 0):
        raise ValueError("rad must be in descending order")
    if rad.size and not np.all(rad > 0):
        raise ValueError("radii must be > 0")
    if rad.size > np.iinfo(np.int32).max - 1:
        raise ValueError("too many spheres for int32 ids")
    lx, ly, lz = (float(v) for v in lengths)
    perx = boundary == "periodic"
    if boundary not in ("slab", "periodic"):
        raise ValueError(f"boundary must be one of 'slab', 'periodic', got {boundary!r}")
    if rad.size and 2.0 * rad[0] > min(lx, ly, lz):
        raise ValueError(f"the largest sphere (r = {rad[0]}) must fit the box {lx} x {ly} x {lz}")
    if fixed is None:
        fx = np.empty((0, 4))
    else:
        fx = np.column_stack([np.asarray(a, dtype=np.float64) for a in fixed])
        if rad.size and fx.shape[0] and fx[:, 3].min() < rad[0]:
            raise ValueError("fixed spheres must be no smaller than rad[0] (largest first)")
    shape = sphere_grid_shape((lx, ly, lz), SPHERE_CELL if cell is None else float(cell))
    size = (lx / shape[0], ly / shape[1], lz / shape[2])
    # a cell's list head and its cover side by side (a test reads both: one cache line)
    hc = np.full((math.prod(shape), 2), -1, dtype=np.int32)
    n_out = rad.size + fx.shape[0]
    # x, y, z, r of a sphere side by side (the overlap test reads all four: one cache line)
    P = np.zeros((n_out, 4))
    P[: fx.shape[0]] = fx
    ent = np.empty(2 * max(1024, 12 * n_out // 2), dtype=np.int32)
    if literal:
        tshape = (1, 1, 1)
    else:
        tshape = voxel_tiles((lx, ly, lz), VOXEL if voxel is None else float(voxel))
    hsize = (lx / (4 * tshape[0]), ly / (4 * tshape[1]), lz / (4 * tshape[2]))
    nt = math.prod(tshape)  # < 2**32 (VOXEL_BYTES): an open-voxel list entry, 64 t + bit, fits 5 bytes
    tiles = np.zeros(nt, dtype=np.uint64)
    nb = (nt + (1 << BLOCK_SHIFT) - 1) >> BLOCK_SHIFT
    blk = np.zeros(nb, dtype=np.int64)
    fen = np.zeros(nb + 1, dtype=np.int64)
    layer = np.zeros(0 if perx else 4 * tshape[0], dtype=np.int64)
    state = stream_states(int(seed), "placement", 1)[0].copy()
    stats = np.zeros(len(SPHERE_STATS) + 1, dtype=np.int64)
    # the open-voxel list, used once the open voxels are few enough (pages never written
    # take no memory)
    cap = min(64 * nt, int(VOXEL_LIST_BYTES // 5), int(list_from * 64 * nt) + 1)
    alist = np.empty(5 if literal else 5 * cap, dtype=np.uint8)
    args = (rad, fx.shape[0], P, hc, ent, shape, size, (lx, ly, lz), perx, int(attempts),
            bool(literal), state, tiles, blk, fen, layer, tshape, hsize, alist, float(list_from),
            stats, _chunks(numba.get_num_threads()), numba.get_num_threads())
    t0 = time.perf_counter()
    if progress or report is not None:
        m, ent = _watched(args, stats, rad.size, progress, report, t0)
    else:
        m, ent = _sphere_kernel(*args)
    secs = time.perf_counter() - t0
    st = {name: int(stats[i]) for i, name in enumerate(SPHERE_STATS)}
    st.update(seconds=secs, strategy="trials", sampler="literal" if literal else "voxels",
              method="random", n_radii=int(rad.size), cell=float(size[0]), grid=list(shape),
              voxel=float(hsize[0]), tiles=list(tshape))
    del hc, ent, tiles, blk, fen
    centers = np.column_stack((P[:m, 0], P[:m, 1], P[:m, 2]))
    return centers, P[:m, 3].copy(), st


def _chunks(threads: int) -> int:
    """Chunks of z layers of a threaded bitmap rebuild: one on one thread, else a few a
    thread (their marks are uneven where the large spheres lie)."""
    return 1 if threads <= 1 else 4 * threads


def _watched(args, stats, n, progress, report, t0):
    """Run the kernel (it releases the GIL) in a thread while this one shows its progress
    (``stats[_PROGRESS]``) as a tqdm bar and/or calls ``report`` every 30 s."""
    import threading

    out = []

    def run():
        try:
            out.append(_sphere_kernel(*args))
        except BaseException as e:  # re-raised in the caller's thread
            out.append(e)

    th = threading.Thread(target=run, name="levyglass-pack3d", daemon=True)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc="packing", unit="sphere", unit_scale=True, disable=None,
                   mininterval=1.0)
    th.start()
    done = 0
    last = t0
    while th.is_alive():
        th.join(0.5)
        k = int(stats[_PROGRESS])
        if bar is not None and k > done:
            bar.update(k - done)
            done = k
        now = time.perf_counter()
        if report is not None and now - last >= 30.0:
            report(k, n, now - t0)
            last = now
    if bar is not None:
        bar.update(n - done)
        bar.close()
    if isinstance(out[0], BaseException):
        raise out[0]
    return out[0]
