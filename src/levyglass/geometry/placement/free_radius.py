"""The branch and bound of a cell's free radius ``max phi`` and its closed-form leaves
(corners, edge crossings, the Apollonius point), with its heap and list buffers.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from .cells import _bucket_of
from .tuning import _BIG


@njit(cache=True, nogil=True)
def _gbuffers(g):
    """Buffers for g gathered disks: gx, gy, gr and the disk lists of :func:`_room_boxes`."""
    return np.empty(g), np.empty(g), np.empty(g), _bb_lst(g)


@njit(cache=True, nogil=True, inline="always")
def _box_eval(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx):
    """(phi at the box centre, an upper bound of phi over the box), from disks lst[s0:s0+n]."""
    qx = bx + 0.5 * bw
    qy = by + 0.5 * bh
    v = cap
    if slab:
        v = min(v, qx, lx - qx)
    for t in range(s0, s0 + n):
        j = lst[t]
        d = np.sqrt((qx - gx[j]) ** 2 + (qy - gy[j]) ** 2) - gr[j]
        if d < v:
            v = d
    return v, _box_upper(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx)


@njit(cache=True, nogil=True, inline="always")
def _box_upper(bx, by, bw, bh, cap, gx, gy, gr, lst, s0, n, slab, lx):
    """The upper bound of :func:`_box_eval` alone (what :func:`_room_boxes` needs)."""
    u = cap
    if slab:
        u = min(u, bx + bw, lx - bx)
    for t in range(s0, s0 + n):
        j = lst[t]
        fx = max(abs(gx[j] - bx), abs(gx[j] - bx - bw))
        fy = max(abs(gy[j] - by), abs(gy[j] - by - bh))
        e = np.sqrt(fx * fx + fy * fy) - gr[j]
        if e < u:
            u = e
    return u


@njit(cache=True, nogil=True, inline="always")
def _disk_lower(bx, by, bw, bh, xj, yj, rj):
    """Distance from the box to the surface of disk j (negative inside): a lower bound of
    phi_j over the box."""
    qx = min(max(xj, bx), bx + bw)
    qy = min(max(yj, by), by + bh)
    return np.sqrt((qx - xj) ** 2 + (qy - yj) ** 2) - rj


@njit(cache=True, nogil=True, inline="always")
def _prune(bx, by, bw, bh, u, gx, gy, gr, lst, s0, n, dst):
    """Copy to lst[dst:] the disks of lst[s0:s0+n] that can be the nearest somewhere in the
    box: those whose lower bound ``mindist - r`` over the box does not exceed the box's upper
    bound ``u`` (any other disk is farther than some listed disk at every point of the box,
    so dropping it leaves phi unchanged there).  Returns how many."""
    k = 0
    for t in range(s0, s0 + n):
        j = lst[t]
        # _disk_lower(...) <= u without the square root (a hair of slack keeps ties)
        w = u + gr[j]
        if w < 0.0:
            continue
        qx = min(max(gx[j], bx), bx + bw) - gx[j]
        qy = min(max(gy[j], by), by + bh) - gy[j]
        if qx * qx + qy * qy <= w * w * (1.0 + 1e-12) + 1e-300:
            lst[dst + k] = j
            k += 1
    return k


@njit(cache=True, nogil=True, inline="always")
def _lower(bx, by, bw, bh, gx, gy, gr, lst, s0, n, slab, lx):
    """A lower bound of phi over the box (disks lst[s0:s0+n] and the slab walls)."""
    v = _BIG
    if slab:
        v = min(bx, lx - bx - bw)
    for t in range(s0, s0 + n):
        j = lst[t]
        lb = _disk_lower(bx, by, bw, bh, gx[j], gy[j], gr[j])
        if lb < v:
            v = lb
    return v


#: Most boxes of the finest depth that :func:`_room_close` tests (a room wider: refine).
_CLOSE_MAX = 64


_MAXD = 29  # (boxes are stored as integer positions at their depth: 29 bits each)


#: Frames of the depth-first stacks (at most 3 pending siblings a level, plus the root).
_NFRAME = 3 * _MAXD + 8


@njit(cache=True, nogil=True, inline="always")
def _box_depth(e, diag0):
    """Quadtree depth of room boxes for a room of excess radius e in a cell of diagonal
    diag0: boxes of about e across (8 levels when the excess is unknown, e <= 0)."""
    if e <= 0.0:
        return 8
    if 2.0 * e >= diag0:
        return 0
    return int(np.ceil(np.log2(diag0 / (2.0 * e))))


@njit(cache=True, nogil=True)
def _bb_lst(gcap):
    """Disk-list buffer of :func:`_room_boxes` for up to gcap disks
    (at most four live lists a level of the depth-first search, plus the root's two)."""
    return np.empty((4 * _MAXD + 4) * gcap, dtype=np.int32)


@njit(cache=True, nogil=True, inline="always")
def _outside(px, py, gx, gy, gr, lst, s0, n, rb, j1, j2):
    """Whether (px, py) lies outside (or, to rounding, on) every circle of radius gr + rb
    around the disks lst[s0:s0+n] other than the lst indices j1 and j2 (the circles it was
    computed on)."""
    for t in range(s0, s0 + n):
        if t == j1 or t == j2:
            continue
        j = lst[t]
        R = gr[j] + rb
        if R > 0.0:
            dx = px - gx[j]
            dy = py - gy[j]
            if dx * dx + dy * dy < R * R * (1.0 - 1e-12):
                return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _bounds_with(xa, xb, ya, yb, px, py):
    """The bounds [xa, xb] x [ya, yb] grown to hold (px, py)."""
    return min(xa, px), max(xb, px), min(ya, py), max(yb, py)


@njit(cache=True, nogil=True, inline="always")
def _heap_set(hp, i, u, bx, by, bw, bh, bd, bs, bn):
    """Slot i of :class:`Heap` hp holds the box (bound u; origin, size, depth, disk list
    bs:bs+bn)."""
    hp.u[i] = u
    hp.x[i] = bx
    hp.y[i] = by
    hp.w[i] = bw
    hp.h[i] = bh
    hp.d[i] = bd
    hp.s[i] = bs
    hp.n[i] = bn


@njit(cache=True, nogil=True, inline="always")
def _heap_copy(hp, i, j):
    """Entry j of the heap's arrays to slot i."""
    _heap_set(hp, i, hp.u[j], hp.x[j], hp.y[j], hp.w[j], hp.h[j], hp.d[j], hp.s[j], hp.n[j])


@njit(cache=True, nogil=True, _nrt=False)
def _heap_push(hp, size, u, bx, by, bw, bh, bd, bs, bn):
    """Add a box (bound u; origin, size, depth, disk list bs:bs+bn) to the max-heap hp of
    ``size`` entries; returns the new size."""
    hu = hp.u
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if hu[p] >= u:
            break
        _heap_copy(hp, i, p)
        i = p
    _heap_set(hp, i, u, bx, by, bw, bh, bd, bs, bn)
    return size + 1


@njit(cache=True, nogil=True, _nrt=False)
def _heap_pop(hp, size):
    """Drop the top of the max-heap hp (read it first); returns the new size."""
    hu = hp.u
    size -= 1
    u = hu[size]
    i = 0
    while True:
        lft = 2 * i + 1
        if lft >= size:
            break
        c = lft
        if lft + 1 < size and hu[lft + 1] > hu[lft]:
            c = lft + 1
        if u >= hu[c]:
            break
        _heap_copy(hp, i, c)
        i = c
    _heap_copy(hp, i, size)
    return size


@njit(cache=True, nogil=True, inline="always")
def _phi_list(px, py, gx, gy, gr, lst, s0, n):
    """min over disks lst[s0:s0+n] of the distance from (px, py) to the disk's surface."""
    v = _BIG
    for t in range(s0, s0 + n):
        j = lst[t]
        d = np.sqrt((px - gx[j]) ** 2 + (py - gy[j]) ** 2) - gr[j]
        if d < v:
            v = d
    return v


@njit(cache=True, nogil=True, inline="always")
def _quad_roots(a, b, c):
    """(count, t1, t2): the real roots of a t^2 + b t + c = 0 by the cancellation-free
    formula; a negligible leading coefficient is solved as linear."""
    if abs(a) > 1e-14 * (abs(b) + abs(c)) and a != 0.0:
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return 0, 0.0, 0.0
        w = -0.5 * (b + np.sqrt(disc) if b >= 0.0 else b - np.sqrt(disc))
        if w == 0.0:
            return 1, 0.0, 0.0
        return 2, w / a, c / w
    if b != 0.0:
        return 1, -c / b, 0.0
    return 0, 0.0, 0.0


@njit(cache=True, nogil=True, _nrt=False)
def _exact_max(bx, by, bw, bh, gx, gy, gr, lst, s0, n, thr):
    """The maximum over the box of phi = min_j (|p - c_j| - r_j), j in lst[s0:s0+n], n = 2 or
    3 (no walls, no cap), when it exceeds ``thr``; otherwise a value <= thr (phi at a point
    of the box); or -_BIG when a degenerate case makes it unsafe (then refine).

    phi restricted to a line is a minimum of convex functions, so on an edge its maximum
    is at an end or where two of them cross; inside the box a local maximum needs three
    equal terms (an Apollonius point: with two, the gradients would have to be opposite,
    which is a saddle).  Every candidate is computed in closed form, polished by Newton
    steps on the well-conditioned equations, clamped into the box and evaluated there:
    the result is phi at a point of the box (a lower bound) and, up to rounding, f*.
    An edge is skipped when no point of it can beat ``thr`` or the best so far: phi <= d_l
    everywhere and d_l is largest at an end of the edge (convex along a line), so the edge's
    maximum is at most min_l max(d_l(end0), d_l(end1)); the Apollonius point likewise with
    the box's corners."""
    best = -_BIG
    # corners
    for q in range(4):
        v = _phi_list(bx + bw * (q & 1), by + bh * (q >> 1), gx, gy, gr, lst, s0, n)
        if v > best:
            best = v
    # crossings of two terms on the four edges
    for ed in range(4):
        if ed == 0:
            p0x, p0y, dx, dy = bx, by, bw, 0.0
        elif ed == 1:
            p0x, p0y, dx, dy = bx, by + bh, bw, 0.0
        elif ed == 2:
            p0x, p0y, dx, dy = bx, by, 0.0, bh
        else:
            p0x, p0y, dx, dy = bx + bw, by, 0.0, bh
        a2 = dx * dx + dy * dy
        ue = _BIG
        for ia in range(s0, s0 + n):
            i = lst[ia]
            d0 = (p0x - gx[i]) ** 2 + (p0y - gy[i]) ** 2
            d1 = (p0x + dx - gx[i]) ** 2 + (p0y + dy - gy[i]) ** 2
            ue = min(ue, np.sqrt(max(d0, d1)) - gr[i])
        if ue <= max(best, thr):
            continue
        for ia in range(s0, s0 + n):
            i = lst[ia]
            ax = p0x - gx[i]
            ay = p0y - gy[i]
            a1 = 2.0 * (dx * ax + dy * ay)
            a0 = ax * ax + ay * ay
            for jb in range(ia + 1, s0 + n):
                j = lst[jb]
                ex = p0x - gx[j]
                ey = p0y - gy[j]
                b1 = 2.0 * (dx * ex + dy * ey)
                b0 = ex * ex + ey * ey
                dl = gr[i] - gr[j]
                m = a1 - b1
                qq = a0 - b0 - dl * dl
                c2 = m * m - 4.0 * dl * dl * a2
                c1 = 2.0 * m * qq - 4.0 * dl * dl * b1
                c0 = qq * qq - 4.0 * dl * dl * b0
                nr, t1, t2 = _quad_roots(c2, c1, c0)
                for rt in range(nr):
                    t = t1 if rt == 0 else t2
                    if not (t > -0.5 and t < 1.5):
                        continue
                    # Newton on g(t) = |p - c_i| - |p - c_j| - (r_i - r_j)
                    for _ in range(3):
                        sa = np.sqrt(max(a2 * t * t + a1 * t + a0, 1e-300))
                        sb = np.sqrt(max(a2 * t * t + b1 * t + b0, 1e-300))
                        gv = sa - sb - dl
                        if abs(gv) <= 4e-16 * (sa + sb):
                            break  # converged to rounding (the closed form often is)
                        gd = (2.0 * a2 * t + a1) / (2.0 * sa) - (2.0 * a2 * t + b1) / (2.0 * sb)
                        if gd == 0.0:
                            break
                        t -= gv / gd
                    if t < 0.0:
                        t = 0.0
                    elif t > 1.0:
                        t = 1.0
                    v = _phi_list(p0x + t * dx, p0y + t * dy, gx, gy, gr, lst, s0, n)
                    if v > best:
                        best = v
    if n == 3:
        if _box_upper(bx, by, bw, bh, _BIG, gx, gy, gr, lst, s0, n, False, 0.0) <= max(best, thr):
            return best
        i1 = lst[s0]
        i2 = lst[s0 + 1]
        i3 = lst[s0 + 2]
        ux = gx[i2] - gx[i1]
        uy = gy[i2] - gy[i1]
        vx = gx[i3] - gx[i1]
        vy = gy[i3] - gy[i1]
        det = 4.0 * (ux * vy - uy * vx)
        if abs(det) <= 1e-9 * 4.0 * (ux * ux + uy * uy + vx * vx + vy * vy):
            return -_BIG  # nearly collinear centres: refine instead
        r1 = gr[i1]
        # 2 (c_i - c_1) . p' = |c_i - c_1|^2 + r1^2 - ri^2 + 2 rho (r1 - ri)   (p' = p - c_1)
        u1 = ux * ux + uy * uy + r1 * r1 - gr[i2] * gr[i2]
        u2 = vx * vx + vy * vy + r1 * r1 - gr[i3] * gr[i3]
        w1 = 2.0 * (r1 - gr[i2])
        w2 = 2.0 * (r1 - gr[i3])
        # p' = P + rho Q
        pxx = (2.0 * vy * u1 - 2.0 * uy * u2) / det
        pyy = (-2.0 * vx * u1 + 2.0 * ux * u2) / det
        qxx = (2.0 * vy * w1 - 2.0 * uy * w2) / det
        qyy = (-2.0 * vx * w1 + 2.0 * ux * w2) / det
        e2 = qxx * qxx + qyy * qyy - 1.0
        e1 = 2.0 * (pxx * qxx + pyy * qyy - r1)
        e0 = pxx * pxx + pyy * pyy - r1 * r1
        nr, s1, s2 = _quad_roots(e2, e1, e0)
        for rt in range(nr):
            rho = s1 if rt == 0 else s2
            qx = gx[i1] + pxx + rho * qxx
            qy = gy[i1] + pyy + rho * qyy
            if not (qx > bx - bw and qx < bx + 2.0 * bw and qy > by - bh and qy < by + 2.0 * bh):
                continue
            # Newton on |p - c_i| - r_i - rho = 0, i = 1..3 (unknowns p, rho)
            for _ in range(3):
                d1x = qx - gx[i1]
                d1y = qy - gy[i1]
                d2x = qx - gx[i2]
                d2y = qy - gy[i2]
                d3x = qx - gx[i3]
                d3y = qy - gy[i3]
                n1 = np.sqrt(d1x * d1x + d1y * d1y)
                n2 = np.sqrt(d2x * d2x + d2y * d2y)
                n3 = np.sqrt(d3x * d3x + d3y * d3y)
                if n1 == 0.0 or n2 == 0.0 or n3 == 0.0:
                    break
                # eliminate rho: f_a = (n1 - r1) - (n2 - r2), f_b = (n1 - r1) - (n3 - r3)
                fa = n1 - r1 - n2 + gr[i2]
                fb = n1 - r1 - n3 + gr[i3]
                if max(abs(fa), abs(fb)) <= 4e-16 * (n1 + n2 + n3):
                    break  # converged to rounding
                jax = d1x / n1 - d2x / n2
                jay = d1y / n1 - d2y / n2
                jbx = d1x / n1 - d3x / n3
                jby = d1y / n1 - d3y / n3
                dj = jax * jby - jay * jbx
                if dj == 0.0:
                    break
                qx -= (fa * jby - fb * jay) / dj
                qy -= (-fa * jbx + fb * jax) / dj
            qx = min(max(qx, bx), bx + bw)
            qy = min(max(qy, by), by + bh)
            v = _phi_list(qx, qy, gx, gy, gr, lst, s0, n)
            if v > best:
                best = v
    return best


@njit(cache=True, nogil=True, _nrt=False)
def _free_radius(x0, y0, w, h, rcur, cap, gx, gy, gr, m, slab, lx, tol, rad, gt, kcur, hp, bl):
    """Best-first branch and bound for f* = max over the rectangle of min(phi, cap).

    Returns (lo, hi): lo = phi at a point of the rectangle and hi >= f*.  The search stops
    as soon as the answer is as sharp as its use needs:

    * ``hi - lo <= tol`` (always enough);
    * room (lo > rcur): once hi - lo <= (lo - rcur) / 4, so that lo - rcur, the room's
      excess radius that sizes the sampling boxes, is known to 25 %;
    * no room (hi <= rcur): once no radius still to come (``rad[kcur+1:]``, descending)
      lies in [lo, hi): the key hi then revives the cell at exactly the radius lo would,
      so a sharper bound would change nothing (and never before hi <= rcur).

    Every box carries the list of the disks that can be nearest somewhere in it (pruned
    from its parent's, :func:`_prune`), in ``bl`` (append-only; when it is full a child
    shares its parent's list).  ``hp`` is the heap (:class:`Heap`); ``bl`` must hold at
    least ``m`` entries (both allocated once by the caller)."""
    hu = hp.u
    maxd = 40
    hcap = hu.shape[0]
    nr = rad.shape[0]
    nb = bl.shape[0]
    for t in range(m):
        bl[t] = t
    best, root = _box_eval(x0, y0, w, h, cap, gx, gy, gr, bl, 0, m, slab, lx)
    ltop = m
    n0 = m
    if ltop + m <= nb:
        n0 = _prune(x0, y0, w, h, root, gx, gy, gr, bl, 0, m, ltop)
    s00 = ltop if ltop + m <= nb else 0
    ltop += n0 if s00 > 0 else 0
    # thr: stop once every bound is <= thr (see the docstring); recomputed when best improves
    thr = -_BIG
    if best <= rcur:
        b = _bucket_of(best, rad, gt, kcur + 1)
        thr = rad[b - 1] if b - 1 >= kcur + 1 else rcur
    deep = -_BIG
    size = _heap_push(hp, 0, root, x0, y0, w, h, 0, s00, n0)
    while size > 0:
        u = hu[0]
        if u <= best + tol or u <= thr:
            break
        if best > rcur and u - best <= 0.25 * (best - rcur):
            break
        if size + 4 > hcap:
            break
        bx = hp.x[0]
        by = hp.y[0]
        bw = hp.w[0]
        bh = hp.h[0]
        bd = hp.d[0]
        s0 = hp.s[0]
        n = hp.n[0]
        size = _heap_pop(hp, size)
        if bd >= maxd:
            if u > deep:
                deep = u
            continue
        hw2 = 0.5 * bw
        hh2 = 0.5 * bh
        improved = False
        for q in range(4):
            cxq = bx + hw2 * (q & 1)
            cyq = by + hh2 * (q >> 1)
            v, uq = _box_eval(cxq, cyq, hw2, hh2, cap, gx, gy, gr, bl, s0, n, slab, lx)
            if v > best:
                best = v
                improved = True
            if uq > best + tol:
                if ltop + n <= nb:
                    k = _prune(cxq, cyq, hw2, hh2, uq, gx, gy, gr, bl, s0, n, ltop)
                    if (k >= 1 and k <= 3 and uq <= cap
                            and (not slab or min(cxq, lx - cxq - hw2) >= uq)):
                        # at most three disks can be nearest in the box and no wall comes
                        # closer: its maximum of phi in closed form
                        if k == 1:
                            # phi is the one disk's distance, largest at the farthest
                            # corner, where it equals uq (the same formula as _box_eval's)
                            j = bl[ltop]
                            fx = max(abs(gx[j] - cxq), abs(gx[j] - cxq - hw2))
                            fy = max(abs(gy[j] - cyq), abs(gy[j] - cyq - hh2))
                            ex = uq if np.sqrt(fx * fx + fy * fy) - gr[j] == uq else -_BIG
                        else:
                            ex = _exact_max(cxq, cyq, hw2, hh2, gx, gy, gr, bl, ltop, k, best)
                        if ex > -_BIG:
                            if ex > best:
                                best = ex
                                improved = True
                            continue
                    size = _heap_push(hp, size, uq, cxq, cyq, hw2, hh2, bd + 1, ltop, k)
                    ltop += k
                else:
                    size = _heap_push(hp, size, uq, cxq, cyq, hw2, hh2, bd + 1, s0, n)
        if improved:
            if best > rcur:
                thr = -_BIG
            elif kcur + 1 < nr:
                b = _bucket_of(best, rad, gt, kcur + 1)
                thr = rad[b - 1] if b - 1 >= kcur + 1 else rcur
    hi = best + tol
    if size > 0 and hu[0] > hi:
        hi = hu[0]
    if deep > hi:
        hi = deep
    if hi > root:
        hi = root
    if hi < best:
        hi = best
    return best, hi
