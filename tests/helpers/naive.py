"""Deliberately simple pure-Python / numpy references for the transport tests.

Nothing here uses the spatial index or numba: brute force over every disk and every
periodic image, so that the kernels are checked against an independent implementation.
"""

from __future__ import annotations

import math

import numpy as np


def segment_disks(px, py, ux, uy, length, x, y, r, lx, ly, periodic_x):
    """All chords of the segment p + t u, 0 <= t <= length, with disks (every image).

    Returns a list of ``(t_in, t_out, j, d)`` sorted by t_in, where ``d = R^2 - dist^2``
    (line-centre distance) tells how tangent the crossing is.  A crossing is listed when
    the line enters the disk at 0 <= t_in <= length.
    """
    out = []
    if periodic_x:
        nx_img = int(math.ceil((abs(px) + length) / lx)) + 1
        shifts_x = [k * lx for k in range(-nx_img, nx_img + 1)]
    else:
        shifts_x = [0.0]
    # enough y images for a segment much longer than ly
    ny_img = int(math.ceil((abs(py) + length) / ly)) + 1
    for j in range(len(r)):
        for sxx in shifts_x:
            for k in range(-ny_img, ny_img + 1):
                cx_ = x[j] + sxx
                cy_ = y[j] + k * ly
                wx = px - cx_
                wy = py - cy_
                b = wx * ux + wy * uy
                qx = wx - b * ux
                qy = wy - b * uy
                d = r[j] ** 2 - (qx * qx + qy * qy)
                if d <= 0:
                    continue
                sq = math.sqrt(d)
                t1 = -b - sq
                t2 = -b + sq
                if 0.0 <= t1 <= length:
                    out.append((t1, t2, j, d))
    out.sort()
    return out


def rejection_packing(n_try, radii, lx, ly, boundary="slab", seed=0, gap=0.0):
    """A simple random packing: try ``n_try`` placements per radius in ``radii`` (largest
    first), keep those that overlap nothing (gap ``gap`` between surfaces).  O(n^2)."""
    rng = np.random.default_rng(seed)
    xs, ys, rs = [], [], []
    for rad in sorted(radii, reverse=True):
        for _ in range(n_try):
            if boundary == "slab":
                cx_ = rng.uniform(rad, lx - rad)
            else:
                cx_ = rng.uniform(0, lx)
            cy_ = rng.uniform(0, ly)
            ok = True
            for xo, yo, ro in zip(xs, ys, rs):
                dx = cx_ - xo
                if boundary == "periodic":
                    dx -= lx * round(dx / lx)
                dy = cy_ - yo
                dy -= ly * round(dy / ly)
                if dx * dx + dy * dy < (rad + ro + gap) ** 2:
                    ok = False
                    break
            if ok:
                xs.append(cx_)
                ys.append(cy_)
                rs.append(rad)
                break
    return np.array(xs), np.array(ys), np.array(rs)


def empty_slab_transmission(lx, mfp, n_rays, seed):
    """Rays through an empty slab of thickness ``lx``: enter at x = 0 with an angle
    uniform in (-pi/2, pi/2), exponential steps, isotropic scattering.  Returns the
    number transmitted.  Only x matters (y is periodic and irrelevant)."""
    rng = np.random.default_rng(seed)
    x = np.zeros(n_rays)
    c = np.cos(rng.uniform(-np.pi / 2, np.pi / 2, n_rays))
    transmitted = 0
    while x.size:
        x = x + rng.exponential(mfp, x.size) * c
        out_t = x >= lx
        out_r = x <= 0
        transmitted += int(out_t.sum())
        keep = ~(out_t | out_r)
        x = x[keep]
        c = np.cos(rng.uniform(0, 2 * np.pi, x.size))
    return transmitted


def empty_slab_transmission_3d(lx, mfp, n_rays, seed, injection="isotropic"):
    """Rays through an empty 3D slab of thickness ``lx``: only the x component of the
    direction matters.  First u_x: uniform in (0, 1] ("isotropic": uniform in solid angle
    over the hemisphere), sqrt(U) ("lambertian"), 1 ("normal"); later u_x uniform in
    [-1, 1] (uniform on the sphere, Archimedes).  Returns the number transmitted."""
    rng = np.random.default_rng(seed)
    x = np.zeros(n_rays)
    if injection == "isotropic":
        c = 1.0 - rng.random(n_rays)
    elif injection == "lambertian":
        c = np.sqrt(1.0 - rng.random(n_rays))
    else:
        c = np.ones(n_rays)
    transmitted = 0
    while x.size:
        x = x + rng.exponential(mfp, x.size) * c
        out_t = x >= lx
        out_r = x <= 0
        transmitted += int(out_t.sum())
        keep = ~(out_t | out_r)
        x = x[keep]
        c = rng.uniform(-1.0, 1.0, x.size)
    return transmitted


def segment_spheres(p, u, length, centers, r, lengths, periodic_x):
    """All chords of the segment p + t u, 0 <= t <= length, with spheres (every image
    within reach, brute force over all of them): sorted ``(t_in, t_out, j)`` of the
    crossings entered at 0 <= t_in <= length."""
    p = np.asarray(p, dtype=float)
    u = np.asarray(u, dtype=float)
    L = np.asarray(lengths, dtype=float)
    reach = [int(math.ceil((abs(p[a]) + length) / L[a])) + 1 for a in range(3)]
    if not periodic_x:
        reach[0] = 0
    k = np.stack(np.meshgrid(*[np.arange(-m, m + 1) for m in reach], indexing="ij"), -1)
    shifts = k.reshape(-1, 3) * L
    c = (centers[:, None, :] + shifts[None, :, :]).reshape(-1, 3)
    j = np.repeat(np.arange(len(r)), len(shifts))
    w = p - c
    b = w @ u
    e = w - b[:, None] * u
    d = np.repeat(np.asarray(r, dtype=float) ** 2, len(shifts)) - np.sum(e * e, axis=1)
    hit = d > 0
    sq = np.sqrt(np.where(hit, d, 0.0))
    t1 = -b - sq
    t2 = -b + sq
    hit &= (t1 >= 0.0) & (t1 <= length)
    return sorted((float(a), float(bb), int(jj)) for a, bb, jj in zip(t1[hit], t2[hit], j[hit]))
