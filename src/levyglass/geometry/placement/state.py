"""The placement kernel's state as a few named records (the overlap grid, the pixels, the
free-region cells, the boxed cells, the scratch of the branch and bound, the counters, the
run's settings) and their constructors.

Each record is a :class:`typing.NamedTuple` defined here, at module level (numba's cache
names its type by the class): numba passes it to a compiled function as its fields, one
argument each (no copy, no allocation, nothing reference-counted in the ``_nrt=False``
kernels), and reads a field at no cost.  numba has no ``_replace``: a record holding an
array that grows is built anew around the grown array (:func:`_regrown`, between calls of
:func:`_disks`).  Names in brackets are those the kernel's code gives the fields as local
variables.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..box import CellGrid, cell_grid, make_box
from ..params import OVERLAP_TOL
from .free_radius import _MAXD, _NFRAME, _bb_lst


class Grid(NamedTuple):
    """The overlap grid and the disks placed in it (fixed disks first).

    ``x``, ``y``, ``r`` (``ox``, ``oy``, ``orr``): the placed disks' centres and radii
    (strided columns of one table of four float64 a disk, the fourth the gathering stamp of
    :class:`Scratch`: a disk's reads touch one cache line);
    ``cell_lists``: per grid cell c, ``cell_lists[4c]`` a disk containing the whole cell
    (or -1) and ``cell_lists[4c + 1 : 4c + 4]`` the list of disks whose boundary crosses it,
    its first three in place and the rest (from the third) chained in ``chain``:
    ``chain[2e]`` the disk, ``chain[2e + 1]`` the next entry (grows; :mod:`.grid` for the
    layout); ``cells``: the :class:`~levyglass.geometry.box.CellGrid` (``shape`` (nx, ny),
    ``size`` (cx, cy) = (lx / nx, ly / ny), ``box`` the lengths (lx, ly) and periodic
    axes: y, and x too in a periodic box); ``tol``: the overlap tolerance
    (:data:`OVERLAP_TOL`); ``insert_tol``: the margin of the cells' classification when a
    disk is inserted (1e-9 of the box).
    """

    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    cell_lists: np.ndarray
    chain: np.ndarray
    cells: CellGrid
    tol: float
    insert_tol: float


class Pixels(NamedTuple):
    """The blocked-pixel bitmap: pixels wholly within ``r_j + r_min`` of a placed centre are
    marked, in tiles of 8 x 8 pixels.

    ``tiles``: one uint64 a tile, bit ``8 (row in tile) + column in tile``; ``full``: one bit
    a tile whose 64 pixels are marked; ``ntl``: the open (not full) tiles, first
    ``colnf[-1]`` entries; ``tpos``: a tile's place in ``ntl`` (-1 once full); ``colnf``:
    open tiles by tile column, then their total; ``nbx``, ``nby``: pixels a row and a column
    (multiples of 8); ``hx``, ``hy`` (``pxw``, ``pxh``): a pixel's sides; ``tc``
    (``tcount``): the uniform trials that landed in an open tile and those the bitmap could
    not reject; ``rmin``: the smallest radius to place; ``periodic``: rows wrap in x too.
    """

    tiles: np.ndarray
    full: np.ndarray
    ntl: np.ndarray
    tpos: np.ndarray
    colnf: np.ndarray
    nbx: int
    nby: int
    hx: float
    hy: float
    tc: np.ndarray
    rmin: float
    periodic: bool


class Cells(NamedTuple):
    """The free-region cells (one a grid cell) and their radius buckets.

    ``key``: an upper bound of a cell's free radius; ``alive``: the whole live cells, first
    ``nalive`` entries; ``apos``: a cell's place in ``alive`` (>= 0), -1 if neither whole
    nor boxed, ``-2 - slot`` if boxed; ``bhead``: per radius index the first cell of its
    bucket (cells to revive there); ``bnext``: the next cell of a bucket; ``inb``: whether a
    cell waits in a bucket; ``rej``: rejections in a cell since its last room proof or boxes;
    ``rad``: the radii to place (descending); ``gt``: the guide table of the buckets
    (:func:`radius_guide`).
    """

    key: np.ndarray
    alive: np.ndarray
    apos: np.ndarray
    bhead: np.ndarray
    bnext: np.ndarray
    inb: np.ndarray
    rej: np.ndarray
    rad: np.ndarray
    gt: np.ndarray


class Boxes(NamedTuple):
    """The boxed cells (sampled from their room boxes), by slot; the slot arrays grow.

    ``slot_weight`` (``sw``): a slot's weight (its boxes' area, in cells); ``weight_tree``
    (``fw``): their Fenwick tree (``weight_tree[0]`` a bound of its rounding);
    ``slot_cell``: a slot's cell (-1 if free); ``free_slots``: the free slots, a stack;
    ``slot_counts`` (``fst``): [free slots on the stack, boxed cells, slots ever used, tree
    updates since its last rebuild]; ``room_proved``, ``room_phi`` (``bbst``, ``blo``): a
    slot's room proof (1 if valid) and its phi; ``extra_depth`` (``xd``): the boxes' extra
    depth; ``pool_offset`` (``coff``): their header's offset in ``pool``; ``rb_bucket``,
    ``rb_radius`` (``rbl``, ``rbs``): the rb bucket the slot is listed in (-1 none) and the
    radius rb its boxes were computed for; ``rb_heads``: per radius index the first entry
    of its rb bucket; ``rb_entry_cell``, ``rb_entry_next`` (``ent_c``, ``ent_n``): rb-bucket
    entries (cell, next entry; grow); ``rb_entry_state`` (``est``): [free-entry list head,
    entries used]; ``pool``: per boxed cell a header ``count << 32 | cell``, then its boxes
    ``depth | ix << 5 | iy << 34`` (grows); ``pool_length`` (``pst``): [pool length];
    ``box_area``, ``box_side`` (``w4``, ``h4``): the area (in cells) and side (in cell
    sides) of a box of depth d.
    """

    slot_weight: np.ndarray
    weight_tree: np.ndarray
    slot_cell: np.ndarray
    free_slots: np.ndarray
    slot_counts: np.ndarray
    room_proved: np.ndarray
    room_phi: np.ndarray
    extra_depth: np.ndarray
    pool_offset: np.ndarray
    rb_bucket: np.ndarray
    rb_radius: np.ndarray
    rb_heads: np.ndarray
    rb_entry_cell: np.ndarray
    rb_entry_next: np.ndarray
    rb_entry_state: np.ndarray
    pool: np.ndarray
    pool_length: np.ndarray
    box_area: np.ndarray
    box_side: np.ndarray


class Heap(NamedTuple):
    """The max-heap of boxes of the branch and bound (:func:`_free_radius`), an entry a box:
    ``u`` its upper bound, ``x``, ``y`` its origin, ``w``, ``h`` its sides, ``d`` its depth,
    ``s``, ``n`` its disk list (start and length in the list buffer)
    (``hu, hx, hy, hw, hh, hd, hs, hn``)."""

    u: np.ndarray
    x: np.ndarray
    y: np.ndarray
    w: np.ndarray
    h: np.ndarray
    d: np.ndarray
    s: np.ndarray
    n: np.ndarray


class Stack(NamedTuple):
    """The depth-first stack of :func:`_room_boxes`, a frame a box: ``x``, ``y`` its origin,
    ``d`` its depth, ``s``, ``n`` its disk list (start and length in the list buffer)
    (``sx, sy, sd, ss, sn``)."""

    x: np.ndarray
    y: np.ndarray
    d: np.ndarray
    s: np.ndarray
    n: np.ndarray


class Scratch(NamedTuple):
    """Work buffers of the gathering, the branch and bound and the room boxes.

    ``gather_stamp``: per disk the stamp of the last gathering that listed it (float64, the
    fourth column of the disks' table behind :class:`Grid`'s ``x``, ``y``, ``r``);
    ``current_stamp`` (``gc``): [the current stamp]; ``gx``, ``gy``, ``gr``: the gathered disks (grow); ``lst``: the disk
    lists of the branch and bound and the room boxes (grows with them); ``stack``: the
    :class:`Stack`; ``heap``: the :class:`Heap`; ``leafx``, ``leafy``, ``leafd``: the room
    boxes of a cell as found (origin, depth; grow).
    """

    gather_stamp: np.ndarray
    current_stamp: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gr: np.ndarray
    lst: np.ndarray
    stack: Stack
    heap: Heap
    leafx: np.ndarray
    leafy: np.ndarray
    leafd: np.ndarray


class Counters(NamedTuple):
    """The kernel's counters, by the slots of :mod:`.counters`: ``stats`` (reported, and the
    progress read by the caller's thread), ``io`` (of the free-region cells, and the sizes a
    work array must grow to), ``fio`` (the trials and revivals of one :func:`_free_disk`)."""

    stats: np.ndarray
    io: np.ndarray
    fio: np.ndarray


class Run(NamedTuple):
    """The settings of one packing: ``free`` strategy "free" (else "trials"); ``method`` 0
    random, 1 close, 2 roll; ``attempts`` a disk's trials ("trials"); ``fill_area`` the disk
    area to stop at; ``head_trials`` the uniform trials before the free-region cells are
    built; ``literal`` every trial drawn; ``cover`` "trials" with the free-region cells as
    the cover of its trials (see :func:`place_radii`)."""

    free: bool
    method: int
    attempts: int
    fill_area: float
    head_trials: int
    literal: bool
    cover: bool


#: Entries of the branch and bound's heap.
_HCAP = 4096


@njit(cache=True, nogil=True)
def heap(cap=_HCAP):
    """An empty :class:`Heap` of ``cap`` entries."""
    return Heap(np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap),
                np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
                np.empty(cap, dtype=np.int64))


@njit(cache=True, nogil=True)
def stack():
    """An empty :class:`Stack` of :data:`_NFRAME` frames."""
    return Stack(np.empty(_NFRAME), np.empty(_NFRAME), np.empty(_NFRAME, dtype=np.int64),
                 np.empty(_NFRAME, dtype=np.int64), np.empty(_NFRAME, dtype=np.int64))


@njit(cache=True, nogil=True)
def _scratch(gather_stamp, gcap):
    """A :class:`Scratch` around ``gather_stamp`` for ``gcap`` gathered disks (64 room boxes)."""
    return Scratch(gather_stamp, np.zeros(1, dtype=np.int64), np.empty(gcap), np.empty(gcap),
                   np.empty(gcap), _bb_lst(gcap), stack(), heap(_HCAP), np.empty(64),
                   np.empty(64), np.empty(64, dtype=np.int64))


def grid(x, y, r, cell_lists, chain, nx, ny, lx, ly, periodic, itol=None):
    """A :class:`Grid` of nx x ny cells over the box lx x ly (``itol`` 1e-9 of the box by
    default, as the kernel's)."""
    lx = float(lx)
    ly = float(ly)
    if itol is None:
        itol = 1e-9 * max(1.0, lx, ly)
    box = make_box((lx, ly), (periodic, True))
    cells = CellGrid((int(nx), int(ny)), (lx / nx, ly / ny), box)
    return Grid(x, y, r, cell_lists, chain, cells, OVERLAP_TOL, float(itol))


def pixels(nbx, nby, lx, ly, rmin, periodic):
    """A :class:`Pixels` of nbx x nby pixels over the box lx x ly, nothing marked: every tile
    open, listed in order, counted by tile column."""
    ntile = (nbx >> 3) * (nby >> 3)
    colnf = np.full((nbx >> 3) + 1, nby >> 3, dtype=np.int64)
    colnf[-1] = ntile
    return Pixels(np.zeros(ntile, dtype=np.uint64), np.zeros((ntile + 7) // 8, dtype=np.uint8),
                  np.arange(ntile, dtype=np.int32), np.arange(ntile, dtype=np.int32), colnf,
                  int(nbx), int(nby), float(lx) / nbx, float(ly) / nby,
                  np.zeros(2, dtype=np.int64), float(rmin), bool(periodic))


@njit(cache=True, nogil=True)
def _boxes(rb_heads):
    """A :class:`Boxes` with no boxed cell around the rb buckets ``rb_heads``: 64 slots, 64 rb-bucket
    entries, a pool of 1024 (small starts: every growth path is taken in small packings too)."""
    scap = 1 << 6
    ecap = 1 << 6
    w4 = np.empty(_MAXD + 1)
    h4 = np.empty(_MAXD + 1)
    for d in range(_MAXD + 1):
        h4[d] = 0.5 ** d
        w4[d] = h4[d] * h4[d]
    return Boxes(np.zeros(scap), np.zeros(scap + 1), np.full(scap, -1, dtype=np.int32),
                 np.empty(scap, dtype=np.int32), np.zeros(4, dtype=np.int64),
                 np.zeros(scap, dtype=np.uint8), np.zeros(scap), np.zeros(scap, dtype=np.uint8),
                 np.zeros(scap, dtype=np.int64), np.full(scap, -1, dtype=np.int32), np.zeros(scap),
                 rb_heads, np.empty(ecap, dtype=np.int32), np.empty(ecap, dtype=np.int32),
                 np.array([-1, 0], dtype=np.int64), np.empty(1 << 10, dtype=np.int64),
                 np.zeros(1, dtype=np.int64), w4, h4)
