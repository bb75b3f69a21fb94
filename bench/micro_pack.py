"""Microbenchmarks of two packing kernels (issue: Lévy packings; figures in BENCHMARKS.md).

Why this script exists: a whole packing on this VM drifts by +-20 %, too much to see a 3 %
kernel change; these time one kernel in a numba loop, best of 5.

* ``_exact_max``: the closed-form maximum of phi over a unit box, 3 random disks around
  it, 2e5 boxes (prints ns a box and the sum of the maxima, a check that a change kept them);
* ``_bucket_of``: the radius bucket of 2e6 random keys in [1, 1.8] for the radii of the
  alpha = 1, r_max = 200 target case, from radius 50 000 on;
* ``_gather_cell``: the disks within reach 1.3 of 2e5 uncovered grid cells of the final
  target packing (seed 1), at random cells and in cell order (prints ns a gathering and the
  disks it returns).

    python bench/micro_pack.py
"""

import json
import time

import numpy as np
from numba import njit

from levyglass.geometry import placement as P
from levyglass.geometry.placement import free_radius as P_free_radius
from levyglass.geometry.placement import cells as P_cells
from levyglass.geometry.placement import grid as P_grid
from levyglass.geometry.placement import state as P_state
from levyglass.geometry.budget import placement_grid_shape
from levyglass.geometry.radii import n_for_coverage, radii


@njit
def _exact_loop(gx, gy, gr, lst):
    s = 0.0
    for i in range(gx.shape[0]):
        v = P_free_radius._exact_max(0.0, 0.0, 1.0, 1.0, gx[i], gy[i], gr[i], lst, 0, 3, -1e300)
        if v > -1e9:
            s += v
    return s


@njit
def _bucket_loop(keys, rad, gt, k0):
    s = 0
    for i in range(keys.shape[0]):
        s += P_cells._bucket_of(keys[i], rad, gt, k0)
    return s


@njit
def _index(g):
    nent = 0
    for i in range(g.x.shape[0]):
        nent = P_grid._insert(i, g.x[i], g.y[i], g.r[i], g, nent)
    return nent


@njit
def _gather_loop(cs, reach, g, sc):
    s = 0
    for c in cs:
        s += P_grid._gather_cell(c, reach, g, sc)
    return s


def _best(f, *args, n, rep=5):
    f(*(a[:2] if isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[0] == n else a
        for a in args))  # compile
    best, out = np.inf, None
    for _ in range(rep):
        t = time.perf_counter()
        out = f(*args)
        best = min(best, time.perf_counter() - t)
    return 1e9 * best / n, out


def main():
    rng = np.random.default_rng(3)
    n = 200_000
    gx, gy = rng.uniform(-1.5, 2.5, (2, n, 3))
    gr = rng.uniform(0.3, 1.5, (n, 3))
    ns, tot = _best(_exact_loop, gx, gy, gr, np.arange(3, dtype=np.int32), n=n)
    print(json.dumps(dict(kernel="_exact_max", ns_per_box=round(ns, 1), sum_of_maxima=tot)))
    lx = 1200.0
    rad = radii(n_for_coverage(200.0, 1.0, lx * 4 * lx), 200.0, 1.0)
    keys = np.random.default_rng(1).uniform(1.0, 1.8, 2_000_000)
    ns, _ = _best(_bucket_loop, keys, rad, P_cells.radius_guide(rad), 50_000, n=keys.size)
    print(json.dumps(dict(kernel="_bucket_of", ns_per_key=round(ns, 1), n_radii=rad.size)))
    ly = 4 * lx
    x, y, r, _ = P.place_radii(rad, lx, ly, "slab", seed=1)
    nx, ny = placement_grid_shape((lx, ly), 1.0)
    hc = P_grid.empty_cells(nx * ny)
    ent = np.empty(2 * int(np.sum(32 * r + 48)), np.int32)  # the kernel's bound on entries
    g = P_state.grid(x, y, r, hc, ent, nx, ny, lx, ly, False, itol=1e-9 * ly)
    _index(g)
    cells = np.flatnonzero(hc[0::4] < 0)
    cs = np.random.default_rng(1).choice(cells, 200_000).astype(np.int64)
    for order, cc in (("random", cs), ("sorted", np.sort(cs))):
        sc = P_state._scratch(np.full(x.size, -1, np.int32), 4096)
        ns, tot = _best(_gather_loop, cc, 1.3, g, sc, n=cc.size)
        print(json.dumps(dict(kernel="_gather_cell", cells=order, reach=1.3,
                              ns_per_gathering=round(ns, 1), disks_each=tot / cc.size)))


if __name__ == "__main__":
    main()
