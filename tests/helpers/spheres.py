"""Small 3D packings for tests, built without the package's packer: plain rejection of
uniform centres (an independent packer), and a Monte Carlo of points for the covered
volume (scipy's cKDTree, minimum image across the periodic axes)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from levyglass.geometry.box import make_box
from levyglass.geometry.packing import Packing


def rejection_spheres(radii, lengths, periodic_x=False, n_try=300, seed=0):
    """Place ``radii`` (largest first) by rejection: each tries ``n_try`` uniform centres
    (inside the slab's walls along x; anywhere along a periodic axis) and keeps the first
    one that overlaps no sphere placed before (minimum image).  Returns centres (n, 3) and
    radii of the spheres placed."""
    rng = np.random.default_rng(seed)
    lx, ly, lz = lengths
    period = np.array([lx if periodic_x else np.inf, ly, lz])
    cs = np.empty((0, 3))
    rs = np.empty(0)
    for r in radii:
        if 2 * r > min(ly, lz) or (not periodic_x and 2 * r > lx):
            continue
        lo = 0.0 if periodic_x else r
        hi = lx if periodic_x else lx - r
        cand = np.column_stack([rng.uniform(lo, hi, n_try), rng.uniform(0, ly, n_try),
                                rng.uniform(0, lz, n_try)])
        if rs.size:
            d = np.abs(cand[:, None, :] - cs[None, :, :])
            d = np.minimum(d, np.where(np.isfinite(period), period - d, d))
            ok = np.all(np.sum(d * d, axis=2) >= (rs[None, :] + r) ** 2, axis=1)
            hits = np.flatnonzero(ok)
            if not hits.size:
                continue
            c = cand[hits[0]]
        else:
            c = cand[0]
        cs = np.vstack([cs, c])
        rs = np.append(rs, r)
    return cs, rs


def sphere_packing(radii, lengths, periodic_x=False, n_try=300, seed=0, params=None,
                   stats=None):
    """A :class:`Packing` of the spheres :func:`rejection_spheres` places (they overlap by
    construction nowhere, so the package's own overlap check is skipped: it compiles)."""
    c, r = rejection_spheres(radii, lengths, periodic_x, n_try, seed)
    return Packing.from_centers(c, r, make_box(lengths, (periodic_x, True, True)),
                                params=params, stats=stats, check_overlaps=False)


def covered_fraction_mc(packing, n_points, seed=0):
    """Fraction of ``n_points`` uniform points of the box inside some sphere, and its
    binomial standard error (cKDTree over the centres, periodic y and z, and x in a
    periodic box; a slab's x gets a period far larger than the box)."""
    rng = np.random.default_rng(seed)
    lengths = np.array(packing.box.lengths)
    pts = rng.uniform(0.0, 1.0, (n_points, 3)) * lengths
    size = np.where(packing.box.periodic, lengths, 10 * lengths.max() + 10 * packing.r.max())
    tree = cKDTree(packing.centers, boxsize=size)
    inside = np.zeros(n_points, bool)
    r = packing.r
    for i, nb in enumerate(tree.query_ball_point(pts, r.max())):
        if nb:
            d = np.abs(packing.centers[nb] - pts[i])
            d = np.minimum(d, size - d)
            inside[i] = np.any(np.sum(d * d, axis=1) < r[nb] ** 2)
    f = inside.mean()
    return float(f), float(np.sqrt(f * (1 - f) / n_points))
