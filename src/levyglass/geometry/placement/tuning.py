"""The placement algorithm's constants: tolerances, the grid's cell side and bytes a
cell, trials before the free-region cells, slacks and rejection counts (units of r_min).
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


#: Side of the placement grid's cells for "free" (units of r_min): the fastest of 1, 1.25,
#: 1.5 and 2 at alpha = 1 and 2.8 (wider cells list more disks a cell, narrower ones hold
#: more cells a disk).  Re-measure with bench/pair_pack.py, two trees differing in it.
_CELL = 1.5


#: Bytes a cell of the placement grid and its free-region cells (the grid's cell cap is
#: :data:`levyglass.geometry.index.GRID_BYTES` over this: :func:`_grid`).
BYTES_PER_CELL = 33


#: Room boxes are computed for rb = r - _CACHE_SLACK * (excess radius of the room).
_CACHE_SLACK = 1.0


#: The same for "trials", whose rooms outlive more radii (most of its disks are skipped, not
#: placed in them): a wider slack rebuilds a room's boxes less often, at the price of looser
#: boxes.  3 is the fastest of those tried at alpha = 1 (bench/pair_pack.py --strategy trials).
_CACHE_SLACK_TRIALS = 3.0


#: The overlap test visits only the cells its circle meets when the radius exceeds this
#: many cells.
_RING_CELLS = 4.0


_BIG = 1e300


_EPS_LO = 1e-4


_EPS_HI = 0.25
