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

Cells are ``cx`` by ``cy`` with ``nx * cx == lx`` and ``ny * cy == ly`` exactly, so the
periodic wrap is exact.  Disk centres lie in the box; a disk near a periodic edge is
listed in the wrapped cells, and a kernel takes the image of the centre nearest to the
cell it is looking at (see :func:`image_shift`).

The arrays are CSR: the disks listed in cell ``c = iy * nx + ix`` are
``items[start[c]:start[c + 1]]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["DiskIndex", "build_index", "default_cell", "capped_cell", "grid_shape", "image_shift",
           "point_in_disk"]

#: Cells narrower than this (units of r_min) only add entries; wider ones add tests.
DEFAULT_CELL = 2.0
#: Memory a grid of cells may take (bytes): the cell cap of this index and the rays' grid,
#: whose largest number of cells is this over their bytes a cell (:func:`capped_cell`; the
#: placement grid has its own budget, ``placement.tuning.GRID_BYTES``).
GRID_BYTES = 2_000_000_000
#: Bytes a cell of this index and of the ray kernels' cell table (start, cover, table).
INDEX_BYTES_PER_CELL = 16
#: Largest number of cells of this index.
MAX_CELLS = GRID_BYTES // INDEX_BYTES_PER_CELL


def capped_cell(lx: float, ly: float, cell: float, bytes_per_cell: float,
                budget: float = GRID_BYTES) -> float:
    """``cell``, widened if needed so that an ``lx`` x ``ly`` grid of cells of
    ``bytes_per_cell`` bytes stays within ``budget`` bytes (:data:`GRID_BYTES`)."""
    max_cells = budget // bytes_per_cell
    area = lx * ly
    if area / (cell * cell) > max_cells:
        cell = math.sqrt(area / max_cells) * 1.0001
    return float(cell)


def grid_shape(lx: float, ly: float, cell: float) -> tuple[int, int]:
    """Cells along x and y of a grid of (at least) ``cell``-wide cells over the box."""
    return max(1, int(math.ceil(lx / cell - 1e-9))), max(1, int(math.ceil(ly / cell - 1e-9)))


def default_cell(lx: float, ly: float) -> float:
    """The cell size used by default: :data:`DEFAULT_CELL`, widened so that the grid stays
    under :data:`MAX_CELLS` cells."""
    return capped_cell(lx, ly, DEFAULT_CELL, INDEX_BYTES_PER_CELL)


@dataclass(frozen=True, eq=False)
class DiskIndex:
    """Boundary-cell index of a set of disks (see the module docstring).

    Attributes
    ----------
    nx, ny : int
        Number of cells along x and y.
    cx, cy : float
        Cell sizes; ``nx * cx == lx`` and ``ny * cy == ly``.
    lx, ly : float
        Box size.
    periodic_x : bool
        True for a fully periodic box, False for a slab (hard walls at x = 0, lx).
    start : ndarray of int64, shape (nx * ny + 1,)
    items : ndarray of int32
        Disk ids, CSR by cell.
    cover : ndarray of int32, shape (nx * ny,)
        Id of a disk containing the whole cell, or -1.
    """

    nx: int
    ny: int
    cx: float
    cy: float
    lx: float
    ly: float
    periodic_x: bool
    start: np.ndarray
    items: np.ndarray
    cover: np.ndarray

    @property
    def nbytes(self) -> int:
        return int(self.start.nbytes + self.items.nbytes + self.cover.nbytes)

    def arrays(self):
        """The plain tuple a kernel takes: (start, items, cover, nx, ny, cx, cy, lx, ly, periodic_x)."""
        return (self.start, self.items, self.cover, self.nx, self.ny, self.cx, self.cy,
                self.lx, self.ly, self.periodic_x)


@njit(cache=True, nogil=True, inline="always")
def image_shift(xc, xcell, period):
    """Shift to add to a centre coordinate ``xc`` so that it is the periodic image
    nearest to ``xcell`` (0 when ``period`` is 0, i.e. not periodic)."""
    if period == 0.0:
        return 0.0
    return period * np.floor((xcell - xc) / period + 0.5)


@njit(cache=True, nogil=True)
def _cell_range(x, y, r, nx, ny, cx, cy, periodic_x):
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
def _classify(x, y, r, ix, iy, cx, cy, tol):
    """0: the circle misses the cell, 1: its boundary may cross it, 2: it covers it."""
    x0 = ix * cx
    x1 = x0 + cx
    y0 = iy * cy
    y1 = y0 + cy
    # nearest point of the rectangle to the centre
    qx = min(max(x, x0), x1)
    qy = min(max(y, y0), y1)
    dmin2 = (qx - x) ** 2 + (qy - y) ** 2
    # farthest corner
    fx = max(abs(x - x0), abs(x - x1))
    fy = max(abs(y - y0), abs(y - y1))
    dmax2 = fx * fx + fy * fy
    rp = r + tol
    rm = r - tol
    if dmin2 > rp * rp:
        return 0
    if rm > 0.0 and dmax2 < rm * rm:
        return 2
    return 1


@njit(cache=True, nogil=True)
def _count(x, y, r, nx, ny, cx, cy, periodic_x, tol, counts, cover):
    n = x.shape[0]
    for i in range(n):
        ix0, ix1, iy0, iy1 = _cell_range(x[i], y[i], r[i], nx, ny, cx, cy, periodic_x)
        for iy in range(iy0, iy1 + 1):
            jy = iy % ny
            for ix in range(ix0, ix1 + 1):
                jx = ix % nx
                k = _classify(x[i], y[i], r[i], ix, iy, cx, cy, tol)
                if k == 1:
                    counts[jy * nx + jx] += 1
                elif k == 2:
                    cover[jy * nx + jx] = i


@njit(cache=True, nogil=True)
def _fill(x, y, r, nx, ny, cx, cy, periodic_x, tol, start, fillpos, items):
    n = x.shape[0]
    for i in range(n):
        ix0, ix1, iy0, iy1 = _cell_range(x[i], y[i], r[i], nx, ny, cx, cy, periodic_x)
        for iy in range(iy0, iy1 + 1):
            jy = iy % ny
            for ix in range(ix0, ix1 + 1):
                jx = ix % nx
                if _classify(x[i], y[i], r[i], ix, iy, cx, cy, tol) == 1:
                    c = jy * nx + jx
                    items[start[c] + fillpos[c]] = i
                    fillpos[c] += 1


def build_index(x, y, r, lx, ly, periodic_x: bool, cell: float | None = None) -> DiskIndex:
    """Build the boundary-cell index of disks ``(x, y, r)`` in a ``lx`` by ``ly`` box.

    Parameters
    ----------
    x, y, r : array_like of float64, shape (n,)
        Centres (inside the box) and radii.
    lx, ly : float
        Box size; y is always periodic, x only if ``periodic_x``.
    cell : float, optional
        Target cell size; by default :func:`default_cell`.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    r = np.ascontiguousarray(r, dtype=np.float64)
    if cell is None:
        cell = default_cell(lx, ly)
    if not (cell > 0):
        raise ValueError(f"cell must be > 0, got {cell!r}")
    nx, ny = grid_shape(lx, ly, cell)
    ncell = nx * ny
    from .budget import check_budget

    check_budget("lx, ly", f"{lx:g} x {ly:g}", 28.0 * ncell + 40.0 * r.size,
                 f"a spatial index of {ncell:.3g} cells")
    cx = lx / nx
    cy = ly / ny
    # A tolerance far above rounding (coordinates up to ~1e5) but far below any gap that
    # matters: listing a disk in one cell too many costs a test, never a wrong answer.
    tol = 1e-9 * max(1.0, lx, ly)
    counts = np.zeros(ncell, dtype=np.int64)
    cover = np.full(ncell, -1, dtype=np.int32)
    _count(x, y, r, nx, ny, cx, cy, bool(periodic_x), tol, counts, cover)
    start = np.zeros(ncell + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    del counts
    items = np.empty(int(start[-1]), dtype=np.int32)
    fillpos = np.zeros(ncell, dtype=np.int32)
    _fill(x, y, r, nx, ny, cx, cy, bool(periodic_x), tol, start, fillpos, items)
    return DiskIndex(nx=nx, ny=ny, cx=cx, cy=cy, lx=float(lx), ly=float(ly),
                     periodic_x=bool(periodic_x), start=start, items=items, cover=cover)


@njit(cache=True, nogil=True)
def point_in_disk(px, py, x, y, r, start, items, cover, nx, ny, cx, cy, lx, ly, periodic_x):
    """Id of a disk containing point (px, py) (any periodic image), or -1.

    A point exactly on a boundary counts as outside.
    """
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
        dx = x[j] + image_shift(x[j], px, perx) - px
        dy = y[j] + image_shift(y[j], py, ly) - py
        if dx * dx + dy * dy < r[j] * r[j]:
            return j
    return -1
