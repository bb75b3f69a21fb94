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

In 3D the bodies are spheres and everything holds with a sphere's boundary surface for the
circle: a sphere is listed in the cells its surface crosses (about ``4 pi r^2 / cell^2``
of them), a cell it contains wholly is marked in ``cover``, the cells are numbered
``c = (iz * ny + iy) * nx + ix``, and y and z are periodic.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .box import Box, CellGrid, cell_grid, classify_cell, classify_cell3, image_shift, n_cells
from .budget import check_budget, index_cell

__all__ = ["DiskIndex", "build_index", "point_in_disk", "point_in_sphere"]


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


@njit(cache=True, nogil=True)
def _cell_range3(x, y, z, r, grid):
    nx = grid.shape[0]
    cx, cy, cz = grid.size
    ix0 = int(np.floor((x - r) / cx))
    ix1 = int(np.floor((x + r) / cx))
    if not grid.box.periodic[0]:
        ix0 = max(ix0, 0)
        ix1 = min(ix1, nx - 1)
    iy0 = int(np.floor((y - r) / cy))
    iy1 = int(np.floor((y + r) / cy))
    iz0 = int(np.floor((z - r) / cz))
    iz1 = int(np.floor((z + r) / cz))
    return ix0, ix1, iy0, iy1, iz0, iz1


@njit(cache=True, nogil=True)
def _sweep3(centers, r, grid, tol, counts, cover, start, fillpos, items, fill):
    """Both passes of the 3D index: count the boundary cells of every sphere and mark the
    covered ones (``fill`` False), or write the sphere ids into ``items`` (``fill`` True)."""
    nx, ny, nz = grid.shape
    cx, cy, cz = grid.size
    for i in range(r.shape[0]):
        x = centers[i, 0]
        y = centers[i, 1]
        z = centers[i, 2]
        ix0, ix1, iy0, iy1, iz0, iz1 = _cell_range3(x, y, z, r[i], grid)
        for iz in range(iz0, iz1 + 1):
            jz = iz % nz
            for iy in range(iy0, iy1 + 1):
                jy = iy % ny
                for ix in range(ix0, ix1 + 1):
                    k = classify_cell3(x, y, z, r[i], ix, iy, iz, cx, cy, cz, tol)
                    if k == 0:
                        continue
                    c = (jz * ny + jy) * nx + (ix % nx)
                    if fill:
                        if k == 1:
                            items[start[c] + fillpos[c]] = i
                            fillpos[c] += 1
                    elif k == 1:
                        counts[c] += 1
                    else:
                        cover[c] = i


def build_index(centers, r, box: Box, cell: float | None = None) -> DiskIndex:
    """Build the boundary-cell index of disks (spheres in 3D) of centres ``centers`` and
    radii ``r`` in ``box``.

    Parameters
    ----------
    centers : array_like of float64, shape (n, d)
        Centres, inside the box.
    r : array_like of float64, shape (n,)
        Radii.
    box : Box
        A 2D or 3D box; every axis but x is periodic, x as the box says.
    cell : float, optional
        Target cell size; by default :func:`levyglass.geometry.budget.index_cell`.
    """
    centers = np.asarray(centers, dtype=np.float64)
    d = len(box.lengths)
    if d not in (2, 3) or centers.ndim != 2 or centers.shape[1] != d:
        raise ValueError(f"build_index: centers must be (n, {d}) in a {d}D box, got shape "
                         f"{centers.shape}")
    r = np.ascontiguousarray(r, dtype=np.float64)
    grid = cell_grid(box, index_cell(box.lengths) if cell is None else cell)
    ncell = n_cells(grid)
    check_budget(", ".join("lx ly lz".split()[:d]), " x ".join(f"{v:g}" for v in box.lengths),
                 28.0 * ncell + 40.0 * r.size, f"a spatial index of {ncell:.3g} cells")
    # A tolerance far above rounding (coordinates up to ~1e5) but far below any gap that
    # matters: listing a disk in one cell too many costs a test, never a wrong answer.
    tol = 1e-9 * max(1.0, *box.lengths)
    counts = np.zeros(ncell, dtype=np.int64)
    cover = np.full(ncell, -1, dtype=np.int32)
    if d == 2:
        x = np.ascontiguousarray(centers[:, 0])
        y = np.ascontiguousarray(centers[:, 1])
        _count(x, y, r, grid, tol, counts, cover)
    else:
        centers = np.ascontiguousarray(centers)
        _sweep3(centers, r, grid, tol, counts, cover, counts[:1], counts[:1].astype(np.int32),
                np.empty(0, np.int32), False)
    start = np.zeros(ncell + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    del counts
    items = np.empty(int(start[-1]), dtype=np.int32)
    fillpos = np.zeros(ncell, dtype=np.int32)
    if d == 2:
        _fill(x, y, r, grid, tol, start, fillpos, items)
    else:
        _sweep3(centers, r, grid, tol, start, cover, start, fillpos, items, True)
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


@njit(cache=True, nogil=True)
def point_in_sphere(px, py, pz, centers, r, index):
    """Id of a sphere of ``centers`` (n, 3) and radii ``r`` containing the point
    (px, py, pz) (any periodic image), or -1; ``index`` is their 3D :class:`DiskIndex`.
    A point exactly on a boundary counts as outside."""
    start, items, cover = index.start, index.items, index.cover
    nx, ny, nz = index.grid.shape
    cx, cy, cz = index.grid.size
    lx, ly, lz = index.grid.box.lengths
    periodic_x = index.grid.box.periodic[0]
    ix = int(np.floor(px / cx))
    jx = ix % nx if periodic_x else min(max(ix, 0), nx - 1)
    jy = int(np.floor(py / cy)) % ny
    jz = int(np.floor(pz / cz)) % nz
    c = (jz * ny + jy) * nx + jx
    if cover[c] >= 0:
        return cover[c]
    perx = lx if periodic_x else 0.0
    for k in range(start[c], start[c + 1]):
        j = items[k]
        dx = centers[j, 0] + image_shift(centers[j, 0], px, perx) - px
        dy = centers[j, 1] + image_shift(centers[j, 1], py, ly) - py
        dz = centers[j, 2] + image_shift(centers[j, 2], pz, lz) - pz
        if dx * dx + dy * dy + dz * dz < r[j] * r[j]:
            return j
    return -1
