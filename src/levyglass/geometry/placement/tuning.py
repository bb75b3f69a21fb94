"""The placement algorithm's constants: tolerances, trials before the free-region cells,
slacks and rejection counts (units of r_min; the grid's cell side and memory caps are in
:mod:`levyglass.geometry.budget`).

The kernels read these as compile-time constants.  numba's on-disk cache is keyed on the
source file of each kernel only, not on this one (numba/numba#8396 is still open), so
``import levyglass`` removes the package's cached kernels whenever any of its sources
changed (:mod:`levyglass._jitcache`): an edited constant takes effect in the next process.
"""

from __future__ import annotations


#: Precision of the branch-and-bound free radius of a cell (units of r_min).
BB_TOL = 1e-7


#: "free": uniform trials a disk makes while the rooms are large (phase A), before the
#: free-region cells are built.
HEAD_TRIALS = 2000


#: Cap of phi in a cell's branch and bound, and reach of the disks it gathers, beyond the
#: current radius (units of the cell's half-perimeter): only phi > r matters for a decision.
_REACH = 0.25


#: "trials" with the cover sampler: the Fenwick tree of the boxed cells is rebuilt when its
#: rounding bound exceeds this fraction of the cover's measure |S| (which sets q = |S|/|D|).
_Q_ROUND = 1e-9


#: Rejections in one cell before its free radius is computed exactly.
_BB_AFTER = 2


#: Rejections in one boxed cell (since its boxes were built) before they are refined.
_BOX_REJ = 32


#: The grid's cell side and the caps in bytes of the grid and the pixels are in
#: :mod:`levyglass.geometry.budget` (``PLACEMENT_CELL``, ``PLACEMENT_GRID_BYTES``,
#: ``MAX_PIXELS``): the memory estimates read them there.


#: Room boxes are computed for rb = r - _CACHE_SLACK * (excess radius of the room).
_CACHE_SLACK = 1.0


#: The same for "trials", whose rooms outlive more radii (most of its disks are skipped, not
#: placed in them): a wider slack rebuilds a room's boxes less often, at the price of looser
#: boxes.  3 is the fastest of those tried at alpha = 1 (bench/pair_pack.py --strategy trials).
_CACHE_SLACK_TRIALS = 3.0


#: "trials": the room boxes are computed for rb at least this far below the radius (units
#: of r_min), however small the room's excess radius e.  Rooms that have just opened are
#: narrow; with rb = r - slack * e alone their boxes are rebuilt each time the radius falls
#: by a few e, which at alpha = 2.8 (1.8e8 radii a unit of r at r_max = 1500) is every few
#: thousand disks.  Boxes for rb = r - floor are looser (they cover phi > r - floor) but
#: still a superset of where a disk fits, so the law is unchanged.  At alpha = 2.8,
#: r_max = 200 (single runs of place_radii, one per core, BENCHMARKS.md): floor 0, 1e-3,
#: 1e-2, 0.05, 0.15 took 23.1, 21.8, 20.1, 18.0, 24.0 s (rebuilds 4.5e5 down to 6e4 at 0.05; at 0.15 the
#: looser cover doubles the trials drawn from it); at alpha = 1, r_max = 300 0 and 0.05 are
#: equal (14.2, 14.5 s).
_CACHE_FLOOR_TRIALS = 0.05


#: The overlap test visits only the cells its circle meets when the radius exceeds this
#: many cells.
_RING_CELLS = 4.0


_BIG = 1e300


_EPS_LO = 1e-4


_EPS_HI = 0.25
