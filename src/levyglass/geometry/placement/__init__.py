"""Placing Lévy-distributed disks, largest first: the packing engine behind :func:`pack`.

Why this package exists: the paper's packings (§II, §V) put disks one at a time, largest
first, each uniformly at random over where it fits.  Two strategies are implemented,
both as single serial numba kernels (``"trials"`` is the default) (one packing is one random stream, so the result
is bit-identical whatever the number of threads):

``"trials"`` (the paper's rule)
    Each disk tries up to ``attempts`` uniform positions; the first one free of overlap
    is kept, otherwise the disk is skipped.  A bitmap of pixels of ~r_min/5 marks those
    lying wholly within ``r_j + r_min`` of a placed centre (a sure overlap for any radius),
    in 8 x 8 tiles.  A tile whose 64 pixels are all marked is *full*; the open tiles are
    kept in a list (with counts by tile column).  The trials that would land in full tiles
    (95 % of the tail's) are never drawn: the number of them before the next trial in an
    open tile is geometric with the open fraction q of the centre region, and that trial is
    uniform over the open tiles (:func:`_skip_trials`).  The number of trials a disk uses
    and where it lands have exactly the law of the plain rule; ``literal=True`` draws every
    trial (same decisions as a plain implementation on the same stream; the tests compare
    both with it).  That is ``sampler="pixels"``, kept for the tests; by default
    (``sampler="cover"``) a disk makes its first trials so (``HEAD_TRIALS``, at most its
    attempts) only until a disk first fails them; from then on the free-region cells of
    ``"free"`` (below) are kept too, and their union S (whole live cells and room boxes)
    is a superset of where the current disk fits: a trial outside S is a sure failure, so
    with q = |S| / |D| (D the centre region) the number of failures before the next trial
    in S is geometric, counted, not drawn; that trial is drawn uniformly from S, fails if
    outside D or overlapping (S then refined from it as ``"free"`` does: rejections lead to
    room proofs, boxes, killed cells), and the next q is taken from the refined S.  A disk
    that finds no live cell left uses all its attempts.  While S is larger than D the
    trials are drawn over D instead.  Same law of trials and positions again
    (:func:`_free_disk` with ``att >= 0``; tests/test_trials_cover.py compares it with the
    literal rule over many seeds).

``"free"`` (the saturated limit of the same rule)
    Samples only from the part of the box where the current disk may still go, so the
    accepted position has exactly the distribution of ``"trials"`` with infinitely many
    attempts (uniform over the valid region), and a disk is skipped only when no room
    is left for it.  While rooms are large each disk first makes up to ``HEAD_TRIALS``
    uniform trials (as ``"trials"`` does); an accepted trial is uniform over the
    valid region too.  The first disk that fails them builds the free-region cells below
    from the packing so far, and every later disk uses them.  The box is cut in square-ish cells.  Each cell ``C`` carries a key,
    an upper bound of its *free radius* ``f*(C) = max_{p in C} phi(p)`` where
    ``phi(p) = min_j(|p - c_j| - r_j)`` (and the distance to the slab walls): a disk of
    radius ``r`` fits somewhere in ``C`` iff ``f*(C) > r``.  Cells whose key is ``<= r``
    are *dead* for the current radius; since radii only decrease, a dead cell waits in a
    bucket indexed by the first radius smaller than its key and is revived then.
    Placing a disk ``j`` lowers the key of the cells it covers once inflated by the
    current radius (single-disk bound ``maxdist(C, c_j) - r_j``).  Cells covered only by
    a union of disks are found when a sampled point is rejected there: a branch-and-bound
    over the cell computes ``f*(C)`` to within ``BB_TOL`` and either kills the cell with
    that sharp key or proves room (a point with ``phi > r``); the branch and bound resolves
    a box in closed form once at most three disks can be nearest in it (corners, crossings
    on the edges, the Apollonius point).  A cell with a room proof is then *boxed*: cut
    into quadtree boxes of about its room's excess radius ``lo - r`` that may hold room
    (disk lists pruned box by box), computed for a radius ``rb = r - (lo - r)`` so that
    they cover its room for the next disks too (``"trials"``, whose rooms outlive more radii:
    ``rb = r - max(3 (lo - r), 0.05)``, :data:`~.tuning._CACHE_FLOOR_TRIALS`); below a box
    where at most three disks can be nearest, the finest boxes over the room's bounding box
    (from its vertices, in closed form) are taken at once instead of descending further.  Sampling is uniform over the union of the
    whole live cells and the boxed cells' boxes (a cell drawn by its boxes' area through a
    Fenwick tree, then a box, then a point), followed by the exact overlap test, i.e.
    rejection sampling from a superset of the valid region, which is exact.  A placed disk
    kills the cells it covers and voids the room proofs within reach; the boxes it only
    touches still cover what is left of their rooms.  Boxes are rebuilt when the radius
    falls below their ``rb`` (cells wait in buckets by ``rb``), and refined a level, with a
    fresh room proof, when a cell's boxes keep failing; a disk is skipped only when no live
    cell is left (room narrower than ``BB_TOL``, or than boxes refined to 2**-40 of a cell,
    counts as none).  The pixels of ``"trials"`` (below) stay marked in phase B too: a cell
    whose pixels are all marked holds no point with ``phi >= r_min``, so it is dropped for
    good at the build or when its bucket revives it, without a draw or a branch and bound.
    The work per disk is bounded by the cells near it and those it draws, never by the
    number of live cells.

The overlap test uses a dynamic boundary-cell grid like :mod:`levyglass.geometry.index`:
per cell a ``cover`` id of a disk containing the whole cell (an instant reject for most
trials at high filling) and the list of disks whose boundary crosses the cell, its first
three in the cell's record (``cell_lists[4c]`` the cover, ``cell_lists[4c + 1 : 4c + 4]`` the list) and
the rest, rare, chained in ``chain``, so that a lookup touches one cache line and the reads
of a cell's disks do not wait for each other (:mod:`.grid`).  Two
disks overlap when their centres are closer than ``r_i + r_j - OVERLAP_TOL``; touching is
allowed.  Placing largest first, a disk that overlaps a new one covers its centre or crosses
its circle, so the test of a circle several cells wide visits only the cells the circle
meets (O(r) cells, not O(r**2)).

``method="close"`` then moves the new disk straight toward its nearest neighbour (nearest
surface) to a gap ``eps ~ U(1e-4, 1/4) r_min``, stopping at gap ``eps`` from any disk in
the way; ``method="roll"`` then rolls it around that neighbour, keeping the gap, until it
comes within ``eps`` of a second disk or a wall (paper Fig. 1).  Positions are computed
relative to the neighbour's centre so that gaps of 1e-4 survive rounding.

Where each part lives (one module a step of the algorithm, the kernel state passing
between them in the named records of :mod:`.state`; the slots of its counter arrays are
named in :mod:`.counters`):

* :mod:`.tuning` -- the algorithm's constants (tolerances, trials, slacks);
* :mod:`.counters` -- names of the kernel's counter slots and of the reported stats;
* :mod:`.state` -- the kernel state's records (grid, pixels, cells, boxes, scratch,
  counters, settings) and their constructors;
* :mod:`.grid` -- the overlap grid: boundary lists, the overlap test, gathering disks;
* :mod:`.pixels` -- the blocked-pixel bitmap and the counted trials of ``"trials"``;
* :mod:`.cells` -- the free-region cells: keys, radius buckets, the live list, the
  Fenwick tree and pool of boxed cells;
* :mod:`.free_radius` -- the branch and bound of a cell's free radius and its closed-form leaves;
* :mod:`.rooms` -- room boxes of a cell with a room proof;
* :mod:`.close_and_roll` -- ``method="close"`` and ``"roll"``;
* :mod:`.kernel` -- one disk's sampling and the disk loop (the numba kernel);
* :mod:`.driver` -- the Python layer: work records, :func:`place_radii`, :func:`place`;
* :mod:`.spheres` -- the 3D kernel (``pack(..., dim=3)``): spheres under the paper's rule,
  every trial drawn (``literal``) or the trials in voxels of sure overlap counted, its own
  sphere grid and voxel bitmap beside the 2D records.
"""

from __future__ import annotations

from .driver import SAMPLERS, place, place_radii
from .tuning import BB_TOL, HEAD_TRIALS

__all__ = ["place", "place_radii", "BB_TOL", "HEAD_TRIALS", "SAMPLERS"]
