"""A spatial index over disks whose radii span three decades (1 ... 1500).

Why this module exists: a single grid sized to r_max would put millions of small disks
in one cell, while one sized to r_min would list a big disk in millions of cells.  The
index here stores a disk only in the cells its *boundary circle* crosses (about
2*pi*r/cell of them) and marks each cell that a disk covers entirely in ``cover``.
That is all two questions need:

* a ray moving through the turbid region can only enter a disk by crossing its boundary,
  so walking the cells along a segment (Amanatides-Woo) and testing the listed disks finds
  the first disk hit;
* a point lies inside a disk iff its cell is covered, or a disk listed in its cell
  contains it.

The cells are a :class:`~levyglass.geometry.box.CellGrid`: ``cx`` by ``cy`` with
``nx * cx == lx`` and ``ny * cy == ly`` exactly, so the periodic wrap is exact.  Disk
centres lie in the box; a disk near a periodic edge is listed in the wrapped cells, and a
kernel takes the image of the centre nearest to the cell it is looking at (see
:func:`levyglass.geometry.box.image_shift`).

The arrays are CSR: the disks listed in cell ``c = iy * nx + ix`` are
``items[start[c]:start[c + 1]]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .box import Box, CellGrid, cell_grid, classify_cell, image_shift, n_cells
from .budget import check_budget, index_cell

__all__ = ["DiskIndex", "build_index", "point_in_disk"]


class DiskIndex(NamedTuple):
    """Boundary-cell index of a set of disks (see the module docstring); a record a kernel
    takes as it is.

    Attributes
    ----------
    grid : CellGrid
        The cells over the box (``grid.shape == (nx, ny)``, ``grid.size == (cx, cy)``).
    start : ndarray of int64, shape (nx * ny + 1,)
    items : ndarray of int32
        Disk ids, CSR by cell.
    cover : ndarray of int32, shape (nx * ny,)
        Id of a disk containing the whole cell, or -1.
    """

    grid: CellGrid
    start: np.ndarray
    items: np.ndarray
    cover: np.ndarray

    @property
    def nbytes(self) -> int:
        return int(self.start.nbytes + self.items.nbytes + self.cover.nbytes)


@njit(cache=True, nogil=True)
def _cell_range(x, y, r, grid):
    nx, ny = grid.shape
    cx, cy = grid.size
    periodic_x = grid.box.periodic[0]
    ix0 = int(np.floor((x - r) / cx))
    ix1 = int(np.floor((x + r) / cx))
    if not periodic_x:
        if ix0 < 0:
            ix0 = 0
        if ix1 > nx - 1:
            ix1 = nx - 1
    iy0 = int(np.floor((y - r) / cy))
    iy1 = int(np.floor((y + r) / cy))
    return ix0, ix1, iy0, iy1


@njit(cache=True, nogil=True)
def _count(x, y, r, grid, tol, counts, cover):
    nx, ny = grid.shape
    cx, cy = grid.size
    n = x.shape[0]
    for i in range(n):
        ix0, ix1, iy0, iy1 = _cell_range(x[i], y[i], r[i], grid)
        for iy in range(iy0, iy1 + 1):
            jy = iy % ny
            for ix in range(ix0, ix1 + 1):
                jx = ix % nx
                k = classify_cell(x[i], y[i], r[i], ix, iy, cx, cy, tol)
                if k == 1:
                    counts[jy * nx + jx] += 1
                elif k == 2:
                    cover[jy * nx + jx] = i


@njit(cache=True, nogil=True)
def _fill(x, y, r, grid, tol, start, fillpos, items):
    nx, ny = grid.shape
    cx, cy = grid.size
    n = x.shape[0]
    for i in range(n):
        ix0, ix1, iy0, iy1 = _cell_range(x[i], y[i], r[i], grid)
        for iy in range(iy0, iy1 + 1):
            jy = iy % ny
            for ix in range(ix0, ix1 + 1):
                jx = ix % nx
                if classify_cell(x[i], y[i], r[i], ix, iy, cx, cy, tol) == 1:
                    c = jy * nx + jx
                    items[start[c] + fillpos[c]] = i
                    fillpos[c] += 1


def build_index(centers, r, box: Box, cell: float | None = None) -> DiskIndex:
    """Build the boundary-cell index of disks of centres ``centers`` and radii ``r`` in
    ``box``.

    Parameters
    ----------
    centers : array_like of float64, shape (n, 2)
        Centres, inside the box.
    r : array_like of float64, shape (n,)
        Radii.
    box : Box
        A 2D box; y is periodic, x as the box says.
    cell : float, optional
        Target cell size; by default :func:`levyglass.geometry.budget.index_cell`.
    """
    centers = np.asarray(centers, dtype=np.float64)
    if len(box.lengths) != 2 or centers.ndim != 2 or centers.shape[1] != 2:
        raise ValueError(f"build_index: centers must be (n, 2) in a 2D box, got shape "
                         f"{centers.shape} in a box of {len(box.lengths)} dimensions")
    x = np.ascontiguousarray(centers[:, 0])
    y = np.ascontiguousarray(centers[:, 1])
    r = np.ascontiguousarray(r, dtype=np.float64)
    grid = cell_grid(box, index_cell(box.lengths) if cell is None else cell)
    lx, ly = box.lengths
    ncell = n_cells(grid)
    check_budget("lx, ly", f"{lx:g} x {ly:g}", 28.0 * ncell + 40.0 * r.size,
                 f"a spatial index of {ncell:.3g} cells")
    # A tolerance far above rounding (coordinates up to ~1e5) but far below any gap that
    # matters: listing a disk in one cell too many costs a test, never a wrong answer.
    tol = 1e-9 * max(1.0, lx, ly)
    counts = np.zeros(ncell, dtype=np.int64)
    cover = np.full(ncell, -1, dtype=np.int32)
    _count(x, y, r, grid, tol, counts, cover)
    start = np.zeros(ncell + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    del counts
    items = np.empty(int(start[-1]), dtype=np.int32)
    fillpos = np.zeros(ncell, dtype=np.int32)
    _fill(x, y, r, grid, tol, start, fillpos, items)
    return DiskIndex(grid, start, items, cover)


@njit(cache=True, nogil=True)
def point_in_disk(px, py, centers, r, index):
    """Id of a disk of ``centers`` (n, 2) and radii ``r`` containing the point (px, py)
    (any periodic image), or -1; ``index`` is their :class:`DiskIndex`.

    A point exactly on a boundary counts as outside.
    """
    start, items, cover = index.start, index.items, index.cover
    nx, ny = index.grid.shape
    cx, cy = index.grid.size
    lx, ly = index.grid.box.lengths
    periodic_x = index.grid.box.periodic[0]
    ix = int(np.floor(px / cx))
    iy = int(np.floor(py / cy))
    jx = ix % nx if periodic_x else min(max(ix, 0), nx - 1)
    jy = iy % ny
    c = jy * nx + jx
    if cover[c] >= 0:
        return cover[c]
    perx = lx if periodic_x else 0.0
    for k in range(start[c], start[c + 1]):
        j = items[k]
        xj = centers[j, 0]
        yj = centers[j, 1]
        dx = xj + image_shift(xj, px, perx) - px
        dy = yj + image_shift(yj, py, ly) - py
        if dx * dx + dy * dy < r[j] * r[j]:
            return j
    return -1
