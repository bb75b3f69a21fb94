"""``method="close"`` (move toward the nearest disk to a small gap) and ``"roll"`` (roll
around it until a second contact), paper Fig. 1.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from ..box import image_shift
from .grid import _HC, _walk_next, _xrange, _yrange
from .tuning import _BIG


@njit(cache=True, nogil=True, _nrt=False)
def _nearest(px, py, rr, g, skip, w, lim):
    """(j, gap) of the disk of grid g other than ``skip`` whose surface is nearest to the
    disk (px, py, rr), or (-1, inf): among the disks listed in the cells within ``w`` of
    (px, py), w doubled until one lies within w of the point or w exceeds ``lim``."""
    x, y, r, cell_lists, chain = g.x, g.y, g.r, g.cell_lists, g.chain
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
    perx = lx if periodic else 0.0
    best = _BIG
    bj = -1
    while True:
        ix0, ix1 = _xrange(px, w, cx, nx, periodic)
        iy0, iy1 = _yrange(py, w, cy, ny)
        for iy in range(iy0, iy1 + 1):
            wy = iy % ny
            for ix in range(ix0, ix1 + 1):
                c = wy * nx + (ix % nx)
                j, e, ls = cell_lists[_HC * c], -1, -1  # the cover, then the list
                while True:
                    if j >= 0 and j != skip:
                        dx = x[j] + image_shift(x[j], px, perx) - px
                        dy = y[j] + image_shift(y[j], py, ly) - py
                        d = np.sqrt(dx * dx + dy * dy) - r[j]
                        if d < best:
                            best = d
                            bj = j
                    j, e, ls = _walk_next(cell_lists, chain, c, e, ls)
                    if j < 0:
                        break
        if bj >= 0 and best <= w:
            break
        if w > lim:
            break
        w *= 2.0
    return bj, best - rr


@njit(cache=True, nogil=True, _nrt=False)
def _move_close(px, py, rr, eps, g):
    """Move toward the nearest neighbour (in grid g) to gap ``eps``; returns (qx, qy, nb)
    where nb is the disk now at gap ``eps`` (or the nearest one when no move was needed),
    -1 if none."""
    x, y, r, cell_lists, chain = g.x, g.y, g.r, g.cell_lists, g.chain
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
    perx = lx if periodic else 0.0
    j, gap = _nearest(px, py, rr, g, -1, 2.0 * max(cx, cy) + rr, 2.0 * max(lx, ly) + rr)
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
            k, e, ls = cell_lists[_HC * c], -1, -1  # the cover, then the list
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
                k, e, ls = _walk_next(cell_lists, chain, c, e, ls)
                if k < 0:
                    break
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
def _roll(qx, qy, rr, eps, nb, sig, g):
    """Roll the disk (qx, qy, rr) around disk ``nb`` of grid g (direction sig = +-1),
    keeping its distance to nb's centre, until within ``eps`` of another disk or a wall."""
    x, y, r, cell_lists, chain = g.x, g.y, g.r, g.cell_lists, g.chain
    (nx, ny), (cx, cy), (lx, ly) = g.cells.shape, g.cells.size, g.cells.box.lengths
    periodic = g.cells.box.periodic[0]
    perx = lx if periodic else 0.0
    bx = x[nb] + image_shift(x[nb], qx, perx)
    by = y[nb] + image_shift(y[nb], qy, ly)
    vx = qx - bx
    vy = qy - by
    rho = np.sqrt(vx * vx + vy * vy)
    th0 = np.arctan2(vy, vx)
    two_pi = 2.0 * np.pi
    slack = 1e-9
    # already within eps (1e-9 slack) of a second disk or a wall?
    ge = eps * (1.0 + 1e-9)
    j2, g2 = _nearest(qx, qy, rr, g, nb, rr + ge + 1e-12, 0.0)
    if j2 >= 0 and g2 <= ge:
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
                k, e, ls = cell_lists[_HC * c], -1, -1  # the cover, then the list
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
                    k, e, ls = _walk_next(cell_lists, chain, c, e, ls)
                    if k < 0:
                        break
        done += dth
    if best >= two_pi:
        return qx, qy
    th = th0 + sig * best
    nqx = bx + rho * np.cos(th)
    nqy = by + rho * np.sin(th)
    return nqx, nqy
