"""The box and the grid of cells over it: the two records every layer of levyglass takes.

Why this module exists: the packing, its spatial index, the placement kernels and the ray
kernels all work in one box (a slab with hard walls at x = 0 and x = Lx, or a fully
periodic box) and walk a grid of cells laid over it.  Before, each layer declared the same
loose ``nx, ny, cx, cy, lx, ly, periodic`` of its own; here they are one record each, with
one place for the rules every kernel needs (wrap into the box, the periodic image nearest
to a point), in any dimension:

* :class:`Box` -- the dimension (``len(lengths)``), the lengths per axis and which axes
  are periodic (freud's box with periodicity per axis, HOOMD's rule that the box keeps its
  wrap and minimum image);
* :class:`CellGrid` -- cells per axis and their sides over a :class:`Box`, with
  ``shape[a] * size[a] == lengths[a]`` (so the periodic wrap of a cell index is exact).

Both are :class:`typing.NamedTuple` (numba passes them to a kernel as their fields, the
tuples as ``UniTuple``: a 2D and a 3D grid are two types, and a kernel compiled for one is
specialised to it).  This module is the bottom of :mod:`levyglass.geometry`: it imports
nothing of the package.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["Box", "CellGrid", "DIMENSIONS", "make_box", "cell_grid", "grid_shape", "capped_cell",
           "n_cells", "classify_cell", "classify_cell3", "image_shift", "wrap"]

#: The dimensions levyglass knows.
DIMENSIONS = (2, 3)


class Box(NamedTuple):
    """A box ``[0, lengths[0]) x [0, lengths[1]) (x [0, lengths[2]))``.

    ``lengths``: the side per axis (units of r_min), ``lengths[0]`` the slab thickness
    L_x; ``periodic``: per axis, whether it wraps.  The paper's slab is
    ``Box((lx, ly), (False, True))`` (hard walls at x = 0, lx), its periodic box
    ``Box((lx, ly), (True, True))``.  The dimension is ``len(lengths)``."""

    lengths: tuple
    periodic: tuple


def make_box(lengths, periodic) -> Box:
    """A :class:`Box`, checked: 2 or 3 positive finite lengths and as many periodic flags
    (``ValueError`` naming what is wrong)."""
    try:
        lengths = tuple(float(v) for v in lengths)
        periodic = tuple(bool(v) for v in periodic)
    except (TypeError, ValueError):
        raise ValueError(f"box lengths must be numbers and periodic flags booleans, "
                         f"got {lengths!r}, {periodic!r}") from None
    if len(lengths) not in DIMENSIONS:
        raise ValueError(f"box lengths must have {DIMENSIONS[0]} or {DIMENSIONS[1]} entries "
                         f"(one an axis), got {len(lengths)}")
    if len(periodic) != len(lengths):
        raise ValueError(f"box periodic must have one flag an axis ({len(lengths)}), got {len(periodic)}")
    for a, v in enumerate(lengths):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"box lengths[{a}] must be finite and > 0, got {v!r}")
    return Box(lengths, periodic)


class CellGrid(NamedTuple):
    """A grid of cells over a :class:`Box`: ``shape[a]`` cells of side ``size[a]`` along
    axis ``a``, ``shape[a] * size[a] == box.lengths[a]``.  Cell ``(i0, i1)`` has the flat
    number ``i1 * shape[0] + i0`` (x fastest; in 3D ``(i2 * shape[1] + i1) * shape[0] + i0``),
    the order of every per-cell array built on the grid."""

    shape: tuple
    size: tuple
    box: Box


def grid_shape(lengths, cell: float) -> tuple:
    """Cells per axis of a grid of cells at most ``cell`` wide over a box of these
    ``lengths``."""
    return tuple(max(1, int(math.ceil(v / cell - 1e-9))) for v in lengths)


def capped_cell(lengths, cell: float, bytes_per_cell: float, budget: float) -> float:
    """``cell``, widened if need be so that a grid of cells of ``bytes_per_cell`` bytes over
    a box of these ``lengths`` stays within ``budget`` bytes."""
    max_cells = budget // bytes_per_cell
    volume = math.prod(lengths)
    d = len(lengths)
    if volume / math.prod((cell,) * d) > max_cells:
        side = volume / max_cells
        cell = (math.sqrt(side) if d == 2 else side ** (1.0 / 3.0)) * 1.0001
    return float(cell)


def cell_grid(box: Box, cell: float) -> CellGrid:
    """The :class:`CellGrid` of cells at most ``cell`` wide over ``box`` (``cell`` > 0)."""
    if not (cell > 0):
        raise ValueError(f"cell must be > 0, got {cell!r}")
    shape = grid_shape(box.lengths, cell)
    size = tuple(v / n for v, n in zip(box.lengths, shape))
    return CellGrid(shape, size, box)


def n_cells(grid: CellGrid) -> int:
    """The number of cells of ``grid``."""
    return math.prod(grid.shape)


@njit(cache=True, nogil=True, inline="always")
def image_shift(xc, xcell, period):
    """Shift to add to a centre coordinate ``xc`` so that it is the periodic image
    nearest to ``xcell`` (0 when ``period`` is 0, i.e. not periodic)."""
    if period == 0.0:
        return 0.0
    return period * np.floor((xcell - xc) / period + 0.5)


@njit(cache=True, nogil=True, inline="always")
def wrap(v, period):
    """``v`` brought into ``[0, period)`` (a periodic coordinate; exact at the top edge,
    which maps to 0)."""
    v -= np.floor(v / period) * period
    if v >= period:  # rounding
        v = 0.0
    return v


@njit(cache=True, nogil=True)
def classify_cell(x, y, r, ix, iy, cx, cy, tol):
    """Where the circle of centre (x, y) and radius r is against the ``cx`` by ``cy`` cell
    (ix, iy), to within ``tol``: 0 it misses the cell, 1 its boundary may cross it, 2 it
    covers it (the rule of every boundary-cell grid: the index's and the placement's)."""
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
def classify_cell3(x, y, z, r, ix, iy, iz, cx, cy, cz, tol):
    """:func:`classify_cell` in 3D: where the sphere of centre (x, y, z) and radius r is
    against the ``cx`` by ``cy`` by ``cz`` cell (ix, iy, iz), to within ``tol``: 0 it misses
    the cell, 1 its boundary may cross it, 2 it covers it."""
    x0 = ix * cx
    x1 = x0 + cx
    y0 = iy * cy
    y1 = y0 + cy
    z0 = iz * cz
    z1 = z0 + cz
    qx = min(max(x, x0), x1)
    qy = min(max(y, y0), y1)
    qz = min(max(z, z0), z1)
    dmin2 = (qx - x) ** 2 + (qy - y) ** 2 + (qz - z) ** 2
    fx = max(abs(x - x0), abs(x - x1))
    fy = max(abs(y - y0), abs(y - y1))
    fz = max(abs(z - z0), abs(z - z1))
    dmax2 = fx * fx + fy * fy + fz * fz
    rp = r + tol
    rm = r - tol
    if dmin2 > rp * rp:
        return 0
    if rm > 0.0 and dmax2 < rm * rm:
        return 2
    return 1
