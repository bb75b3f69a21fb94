"""How many disks the placement grid's cells list (issue: the paper's largest point).

Why this script exists: a cell's record holds the first three disks of its boundary list
(``placement/grid.py``) and longer lists chain the rest; this counts, for one packing, the
cells each disk's boundary crosses (the grid's own classification) and prints one JSON
line: disks a cell and a cell a disk, the fraction of cells listing 0, 1, 2, ... disks and
the fraction of the entries that K = 1..4 slots would hold.

    python bench/list_lengths.py --alpha 2.8 --r-max 300 --cell 1.9
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from numba import njit

from levyglass.geometry import placement as P
from levyglass.geometry.box import classify_cell
from levyglass.geometry.radii import n_for_coverage, radii


@njit(cache=True)
def _counts(x, y, r, nx, ny, cx, cy, periodic, tol):
    c = np.zeros(nx * ny, np.int64)
    for i in range(x.size):
        ix0 = int(np.floor((x[i] - r[i]) / cx))
        ix1 = int(np.floor((x[i] + r[i]) / cx))
        if not periodic:
            ix0 = max(ix0, 0)
            ix1 = min(ix1, nx - 1)
        iy0 = int(np.floor((y[i] - r[i]) / cy))
        iy1 = int(np.floor((y[i] + r[i]) / cy))
        for iy in range(iy0, iy1 + 1):
            for ix in range(ix0, ix1 + 1):
                if classify_cell(x[i], y[i], r[i], ix, iy, cx, cy, tol) == 1:
                    c[(iy % ny) * nx + ix % nx] += 1
    return c


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=2.8)
    ap.add_argument("--r-max", type=float, default=300.0)
    ap.add_argument("--cell", type=float, default=None, help="placement cell (units of r_min)")
    a = ap.parse_args(argv)
    lx = 6.0 * a.r_max
    ly = 4.0 * lx
    rad = radii(n_for_coverage(a.r_max, a.alpha, lx * ly), a.r_max, a.alpha)
    x, y, r, st = P.place_radii(rad, lx, ly, "slab", strategy="trials", seed=1, cell=a.cell)
    nx, ny = st["grid"]
    c = _counts(x, y, r, nx, ny, lx / nx, ly / ny, False, 1e-9 * ly)
    tot = int(c.sum())
    print(json.dumps({
        "alpha": a.alpha, "r_max": a.r_max, "cell": st["cell"], "disks": int(x.size),
        "entries": tot, "cells_a_disk": tot / x.size, "disks_a_cell": tot / c.size,
        "cells_listing": [round(float(v), 5) for v in np.bincount(c) / c.size],
        "held_by_slots": {k: round(float(np.minimum(c, k).sum() / tot), 4) for k in (1, 2, 3, 4)},
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
