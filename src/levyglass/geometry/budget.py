"""Memory budgets: what a call is about to allocate, estimated in closed form beforehand.

Why this module exists: a size that cannot fit this machine (``pack(alpha=1, r_max=1e7)``
asks for ~1.4e14 disks) must be refused at once with a ``ValueError`` naming the
parameter, the estimate and the limit, not after minutes of work or an out-of-memory kill.
Every entry point that allocates in proportion to its input (``radii``, ``pack``,
``Packing.from_arrays``, ``transmit``, ``spread``, ``steps``, ``trajectories`` and the
tasks of a sweep) asks here first.

The estimates are peaks of resident memory, not exact byte counts.  For the packing
kernels they are calibrated against measured peaks (one core, this 24 GB machine):

* ``strategy="trials"``, alpha = 1, r_max = 1500 (7.0e6 radii, 3.55e6 placed): 4.73 GB
  (``levyglass.pack``, the process's peak, with the checks after the kernel);
* ``strategy="trials"``, alpha = 2.8, r_max = 1500 (4.8e7 radii, 2.47e7 placed): 7.48 GB
  (the kernel alone, ``bench/run_big.py``).

The estimate is the grid cells (:data:`PLACEMENT_BYTES_PER_CELL` a cell: "trials" builds the
free-region cells as the cover of its trials; at most 9e7 cells), the blocked-pixel tiles
(~16 bytes a tile of 64 pixels, at most :data:`MAX_PIXELS` pixels) and
:data:`BYTES_PER_RADIUS` per radius of eq. (1): 4.73 and 8.6 GB for the two, the first
as measured, the second 15 % above the kernel's own peak (on the safe side: ``pack()``
adds its checks).

The grids' sizes live here too (their target cells and their caps in bytes), so that the
estimates need nothing above this module: it imports only :mod:`levyglass.geometry.box`,
and the index, the placement and the transport take their cells from here.

The limit is this machine's physical memory (``psutil``), or ``LEVYGLASS_MEMORY_LIMIT``
(bytes, e.g. ``8e9``) when set.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .box import capped_cell, grid_shape

__all__ = ["memory_limit", "check_budget", "pack_bytes", "index_bytes", "MAX_DISKS",
           "BYTES_PER_RADIUS", "INDEX_CELL", "INDEX_GRID_BYTES", "INDEX_BYTES_PER_CELL",
           "INDEX_MAX_CELLS", "index_cell", "PLACEMENT_CELL", "PLACEMENT_BYTES_PER_CELL",
           "PLACEMENT_GRID_BYTES", "MAX_PIXELS", "placement_cell", "placement_grid_shape",
           "SPHERE_CELL", "SPHERE_GRID_BYTES", "VOXEL", "VOXEL_BYTES", "BYTES_PER_RADIUS_3D",
           "sphere_grid_shape", "voxel_tiles", "pack_bytes_3d", "VOXEL_LIST_BYTES"]

#: Peak bytes per radius of eq. (1) in the packing kernels (radii, output, ids, chained
#: boundary lists, buckets): the alpha = 1 peak of the module docstring (94 there, 71 for
#: the alpha = 2.8 kernel alone).
BYTES_PER_RADIUS = 95.0
#: The packing kernels number disks with int32 ids.
MAX_DISKS = 2**31 - 2

#: Cells of the spatial index narrower than this (units of r_min) only add entries; wider
#: ones add tests.
INDEX_CELL = 2.0
#: Memory a grid of cells of the index, or of the rays, may take (bytes); the placement
#: grid has its own, :data:`PLACEMENT_GRID_BYTES`.
INDEX_GRID_BYTES = 2_000_000_000
#: Bytes a cell of the index and of the ray kernels' cell table (start, cover, table).
INDEX_BYTES_PER_CELL = 16
#: Largest number of cells of the index.
INDEX_MAX_CELLS = INDEX_GRID_BYTES // INDEX_BYTES_PER_CELL

#: Side of the placement grid's cells for "free", and for "trials" with the cover sampler
#: (units of r_min): the fastest of 1, 1.25, 1.5 and 2 at alpha = 1 and 2.8 (wider cells
#: list more disks a cell, narrower ones hold more cells a disk).  Re-measure with
#: bench/pair_pack.py, two trees differing in it.
PLACEMENT_CELL = 1.5
#: Bytes a cell of the placement grid and its free-region cells hold in memory: cover and
#: three list slots 16 (:mod:`.placement.grid`), key 8, position and bucket link 8, two flags.
PLACEMENT_BYTES_PER_CELL = 34
#: Memory the placement grid and its free-region cells may take (bytes): 9e7 cells, so
#: cells of 1.9 r_min at r_max = 1500 (slab 9000 x 36000).  Narrower cells are faster
#: where the cap binds (alpha = 2.8, r_max = 750: cells of 1.5 took 253 s, of 2.3 346 s,
#: with the lists chained from their first disk), and 9e7 cells keep the alpha = 2.8,
#: r_max = 1500 packing under 8 GB (BENCHMARKS.md).
PLACEMENT_GRID_BYTES = 3_060_000_000
#: Most pixels of the blocked-pixel bitmap (1 bit each, in tiles of 8 x 8 with an
#: open-tile list: ~16 bytes a tile); pixels are r_min / 5 wide where this allows.  Its
#: sure rejections carry the first phase of a large packing: at alpha = 2.8,
#: r_max = 1500, 3e9 pixels instead of 4e9 took that phase from 150 to 240 s.
MAX_PIXELS = 4.0e9


def index_cell(lengths) -> float:
    """The index's cell side by default: :data:`INDEX_CELL`, widened so that the grid over
    a box of these ``lengths`` stays under :data:`INDEX_MAX_CELLS` cells."""
    return capped_cell(lengths, INDEX_CELL, INDEX_BYTES_PER_CELL, INDEX_GRID_BYTES)


def placement_cell(strategy: str, sampler: str = "cover") -> float:
    """The placement grid's target cell side (units of r_min) for a strategy (and the
    sampler of "trials"), before the cap of :func:`placement_grid_shape`."""
    return PLACEMENT_CELL if strategy == "free" or sampler == "cover" else 2.0


def placement_grid_shape(lengths, cell: float) -> tuple:
    """Cells per axis of the placement grid for target ``cell``, within its cap
    (:data:`PLACEMENT_GRID_BYTES` over :data:`PLACEMENT_BYTES_PER_CELL`)."""
    return grid_shape(lengths, capped_cell(lengths, cell, PLACEMENT_BYTES_PER_CELL,
                                           PLACEMENT_GRID_BYTES))


def memory_limit() -> float:
    """Bytes a single call may allocate: ``LEVYGLASS_MEMORY_LIMIT`` if set, else the
    machine's physical memory."""
    env = os.environ.get("LEVYGLASS_MEMORY_LIMIT")
    if env:
        try:
            v = float(env)
        except ValueError:
            raise ValueError(f"LEVYGLASS_MEMORY_LIMIT must be a number of bytes, got {env!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"LEVYGLASS_MEMORY_LIMIT must be a positive number of bytes, got {env!r}")
        return v
    import psutil

    return float(psutil.virtual_memory().total)


def _fmt(b: float) -> str:
    for unit, k in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= k:
            return f"{b / k:.3g} {unit}"
    return f"{b:.3g} bytes"


def check_budget(name: str, value, estimate: float, what: str) -> float:
    """Raise ``ValueError`` if ``estimate`` bytes exceed :func:`memory_limit`.

    The message names the parameter ``name=value``, what would be allocated, the estimate
    and the limit."""
    limit = memory_limit()
    if not math.isfinite(estimate) or estimate > limit:
        src = "LEVYGLASS_MEMORY_LIMIT" if os.environ.get("LEVYGLASS_MEMORY_LIMIT") else "this machine's memory"
        raise ValueError(f"{name}={value!r} is too large: {what} needs about {_fmt(estimate)}, "
                         f"more than the limit of {_fmt(limit)} ({src})")
    return estimate


def pack_bytes(n_radii: float, lx: float, ly: float, strategy: str) -> float:
    """Peak bytes of the packing kernels for ``n_radii`` radii in an ``lx`` x ``ly`` box
    (see the module docstring for the calibration)."""
    nx, ny = placement_grid_shape((lx, ly), placement_cell(strategy))
    cells = float(nx) * float(ny)
    per_cell = PLACEMENT_BYTES_PER_CELL  # "trials" builds the free-region cells too, as its cover
    hpix = max(0.2, math.sqrt(lx * ly / MAX_PIXELS))
    tiles = math.ceil(lx / (8.0 * hpix)) * math.ceil(ly / (8.0 * hpix))
    return BYTES_PER_RADIUS * float(n_radii) + per_cell * cells + 16.2 * tiles


def index_bytes(r, lx: float, ly: float, cell: float | None = None, lz: float | None = None) -> float:
    """Bytes of the boundary-cell index (:mod:`levyglass.geometry.index`) and of the ray
    kernels' cell table for disks of radii ``r`` (spheres when ``lz`` is given): 16 bytes a
    cell (:data:`INDEX_BYTES_PER_CELL`), 32 an entry in 2D and 40 in 3D."""
    lengths = (lx, ly) if lz is None else (lx, ly, lz)
    c = index_cell(lengths) if cell is None else cell
    cells = math.prod(math.ceil(v / c) for v in lengths)
    per_cell = float(INDEX_BYTES_PER_CELL)
    r = np.asarray(r, dtype=np.float64)
    span = np.floor(2.0 * r / c) if r.size else np.zeros(0)
    if lz is None:
        entries = float(np.sum(np.minimum((span + 2.0) ** 2, 4.0 * (span + 3.0))))
        return per_cell * cells + 32.0 * entries + 64.0 * r.size
    # a sphere's surface crosses about 4 pi (r / c)^2 cells, at most its bounding cube
    entries = float(np.sum(np.minimum((span + 2.0) ** 3, 6.0 * (span + 3.0) ** 2)))
    return per_cell * cells + 40.0 * entries + 80.0 * r.size


# ----------------------------------------------------------------------------- 3D (spheres)
#: Side of the 3D placement grid's cells (units of r_min): a cell lists the spheres whose
#: boundary may cross it (:mod:`.placement.spheres`).
SPHERE_CELL = 2.0
#: Memory the 3D placement grid may take: 8 bytes a cell (list head and cover).
SPHERE_GRID_BYTES = 2_000_000_000
#: Side of the voxels of the 3D sure-failure bitmap (units of r_min), in tiles of 4 x 4 x 4.
VOXEL = 0.35
#: Memory the voxel bitmap may take (one bit a voxel).
VOXEL_BYTES = 2_500_000_000
#: Memory the list of open voxels may take (5 bytes a voxel: its tile and its bit): the 3D
#: kernel draws from it once the open voxels are fewer than it holds.
VOXEL_LIST_BYTES = 1_000_000_000
#: Peak bytes per radius of eq. (1) in 3D: the radii (8), the kernel's x, y, z, r (32), the
#: result's centres and radii (32), the grid's list entries (48, grown if need be) and
#: the packing built from them.
BYTES_PER_RADIUS_3D = 150.0


def sphere_grid_shape(lengths, cell: float) -> tuple:
    """Cells per axis of the 3D placement grid for target ``cell``, within
    :data:`SPHERE_GRID_BYTES`."""
    return grid_shape(lengths, capped_cell(lengths, cell, 8.0, SPHERE_GRID_BYTES))


def voxel_tiles(lengths, voxel: float) -> tuple:
    """Tiles of 4 x 4 x 4 voxels per axis of the 3D bitmap for target ``voxel``, within
    :data:`VOXEL_BYTES`."""
    return grid_shape(lengths, capped_cell(lengths, 4.0 * voxel, 8.0, VOXEL_BYTES))


def pack_bytes_3d(n_radii: float, lengths) -> float:
    """Peak bytes of the 3D packing kernel for ``n_radii`` radii in a box of ``lengths``:
    :data:`BYTES_PER_RADIUS_3D` a radius, the grid (8 bytes a cell), the bitmap (8 a
    tile, with its counts) and the list of open voxels."""
    cells = float(math.prod(sphere_grid_shape(lengths, SPHERE_CELL)))
    tiles = float(math.prod(voxel_tiles(lengths, VOXEL)))
    vlist = min(64.0 * tiles * 5.0 * 0.02, VOXEL_LIST_BYTES)
    return BYTES_PER_RADIUS_3D * float(n_radii) + 8.0 * cells + 10.1 * tiles + vlist
