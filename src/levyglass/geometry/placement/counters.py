"""Names of the placement kernel's counter slots (``stats``, ``io``, ``fio``) and of the
state slots ``ks``; :data:`REPORTED` are the counters a packing's stats carry.
"""

from __future__ import annotations


#: Slots of the kernel's ``stats`` array (int64), by name: the counters :func:`place_radii`
#: reports and, as of the last progress mark, the radius reached, the whole live cells, the
#: boxed cells and the pool's length and size (see :func:`_pack_kernel`).
S_NAMES = (
    "placed", "skipped", "tried", "trials", "bb_calls", "box_builds", "fill_reached",
    "room_boxes", "revivals", "full_tests", "cells_from", "pixel_tests", "box_rebuilds",
    "bb_kills", "progress", "redos", "live_cells", "boxed_cells", "pool_length", "pool_size",
    "buffer_grows", "pixel_kills", "tree_rebuilds", "cover_draws", "d_trials",
)


(S_PLACED, S_SKIPPED, S_TRIED, S_TRIALS, S_BB_CALLS, S_BOX_BUILDS, S_FILL_REACHED,
 S_ROOM_BOXES, S_REVIVALS, S_FULL_TESTS, S_CELLS_FROM, S_PIXEL_TESTS, S_BOX_REBUILDS,
 S_BB_KILLS, S_PROGRESS, S_REDOS, S_LIVE_CELLS, S_BOXED_CELLS, S_POOL_LENGTH, S_POOL_SIZE,
 S_BUFFER_GROWS, S_PIXEL_KILLS, S_TREE_REBUILDS, S_COVER_DRAWS, S_D_TRIALS) = range(len(S_NAMES))


#: Slots of the kernel's ``io`` array: counters of the free-region cells and the sizes a work
#: array must grow to (``leaf_need``, ``pool_need``).
IO_NAMES = (
    "bb_calls", "room_boxes", "box_builds", "leaf_need", "pool_need", "bb_kills", "pixel_kills",
    "tree_rebuilds", "cover_draws", "d_trials",
)


(IO_BB_CALLS, IO_ROOM_BOXES, IO_BOX_BUILDS, IO_LEAF_NEED, IO_POOL_NEED, IO_BB_KILLS,
 IO_PIXEL_KILLS, IO_TREE_REBUILDS, IO_COVER_DRAWS, IO_D_TRIALS) = range(len(IO_NAMES))


#: The ``io`` counters that stats report (the names in both), and their slots in each:
#: copied from ``io[_IO_OF_S[t]]`` to ``stats[_S_OF_IO[t]]`` at the end of a packing.
_IO_REPORTED = tuple(name for name in IO_NAMES if name in S_NAMES)
_S_OF_IO = tuple(S_NAMES.index(name) for name in _IO_REPORTED)
_IO_OF_S = tuple(IO_NAMES.index(name) for name in _IO_REPORTED)


#: Slots of ``fio``: the trials and revivals of one :func:`_free_disk` call.
FIO_NAMES = (
    "trials", "revivals",
)


(FIO_TRIALS, FIO_REVIVALS) = range(len(FIO_NAMES))


#: The counters :func:`place_radii` reports in a packing's stats.
REPORTED = ("placed", "skipped", "tried", "trials", "bb_calls", "box_builds", "room_boxes", "revivals",
            "full_tests", "cells_from", "pixel_tests", "box_rebuilds", "bb_kills", "redos",
            "buffer_grows", "pixel_kills", "tree_rebuilds", "cover_draws", "d_trials")


# the disk loop's state between calls of _disks (ks, int64; the disk area in fa[0])
_K, _M, _NENT, _PLACED, _SKIPPED, _TRIED, _TRIALS, _REACHED, _NREV, _PHASE_A, _NALIVE, _REDO, \
    _NEED, _USED = range(14)


_NKS = 14


#: Length of the kernel's stats array (see :func:`_pack_kernel`).
_NSTATS = len(S_NAMES)
