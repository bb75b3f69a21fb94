"""The records the transport kernels take, and the codes they share.

Why this module exists: the walker loops of :mod:`levyglass.transport.kernels` used to take
28 and 32 loose arguments (the grid, the table, the bins, every tally array).  They take
these few records instead, each a :class:`typing.NamedTuple` defined at module level (numba
passes a record to a compiled function as its fields, one argument each: no copy, nothing
reference-counted in the ``_nrt=False`` kernels; its cache names the type by the class).
Nothing here depends on the dimension: a 2D and a 3D :class:`RayCells` differ in the
types of their tuples only (:mod:`levyglass.transport.dimension`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..geometry.box import CellGrid
from ..geometry.index import DiskIndex

__all__ = ["RayCells", "Disks", "Walk", "LogBins", "SlabTallies", "SpreadTallies", "Sampling",
           "INJ_ISOTROPIC", "INJ_LAMBERTIAN", "INJ_NORMAL",
           "ST_SCATTER", "ST_FAR_WALL", "ST_ENTRY_WALL", "ST_STUCK"]

#: Codes of the first direction of a ray entering a slab (``transmit(injection=...)``).
INJ_ISOTROPIC = 0
INJ_LAMBERTIAN = 1
INJ_NORMAL = 2

#: What ended a step (returned by ``advance``): a scattering in the turbid region, the wall
#: x = lx (transmission), the wall x = 0 (reflection), too many disks crossed in one step.
ST_SCATTER = 0
ST_FAR_WALL = 1
ST_ENTRY_WALL = 2
ST_STUCK = 3


class RayCells(NamedTuple):
    """What a ray walks: the cells of a boundary-cell index and, in the index's CSR order,
    the disks listed in them.

    ``grid``: the :class:`~levyglass.geometry.box.CellGrid` (its box says which axes are
    periodic); ``inverse_size``: ``1 / grid.size`` per axis; ``start``: CSR starts, the
    entries of cell ``c`` are ``start[c] ... start[c + 1] - 1``; ``table``: per entry the
    disk's centre, moved to the periodic image nearest to the cell, and its squared radius
    (``d + 1`` float64 an entry, flat; :func:`levyglass.transport.plane.cell_table`)."""

    grid: CellGrid
    inverse_size: tuple
    start: np.ndarray
    table: np.ndarray


class Disks(NamedTuple):
    """The disks themselves, for what the table cannot answer (is a point inside a disk?):
    ``centers`` (n, d), ``radius`` (n,) and their ``index``
    (:class:`~levyglass.geometry.index.DiskIndex`)."""

    centers: np.ndarray
    radius: np.ndarray
    index: DiskIndex


class Walk(NamedTuple):
    """The settings of a walk: ``mfp`` the scattering mean free path λ; ``injection`` an
    ``INJ_*`` code; ``max_steps`` the scatterings after which a walker is lost;
    ``max_cross`` the disks one step may cross before its walker is lost; ``path`` a
    (k, d) buffer the points of a path are recorded in (0 rows: nothing recorded);
    ``stop`` an int64 flag (one element) the loops poll: set non-zero from another thread
    (Ctrl-C), it ends them early, their tallies then partial and discarded."""

    mfp: float
    injection: int
    max_steps: int
    max_cross: int
    path: np.ndarray
    stop: np.ndarray = np.zeros(1, dtype=np.int64)


class LogBins(NamedTuple):
    """Log-spaced histogram bins: ``edges`` (n_bins + 1), ``log_lo`` = log(edges[0]),
    ``per_log`` bins per unit of log, ``n_bins``."""

    log_lo: float
    per_log: float
    n_bins: int
    edges: np.ndarray


class SlabTallies(NamedTuple):
    """What rays through a slab add to (never reset): ``counts`` (int64, the ``C_*`` slots
    of :mod:`levyglass.transport.kernels`), ``sums`` (float64, the ``F_*`` slots), the
    exit-time histograms ``time_transmitted`` and ``time_reflected`` and the step-length
    histogram ``steps`` (int64, n_bins + 2: underflow, bins, overflow)."""

    counts: np.ndarray
    sums: np.ndarray
    time_transmitted: np.ndarray
    time_reflected: np.ndarray
    steps: np.ndarray


class Sampling(NamedTuple):
    """When and how walkers in a periodic box are observed: ``times`` (increasing, >= 0)
    and the edges ``r_edges`` of the distance histogram P(r, t)."""

    times: np.ndarray
    r_edges: np.ndarray


class SpreadTallies(NamedTuple):
    """What walkers in a periodic box add to: ``counts`` and ``sums`` (as
    :class:`SlabTallies`), per sampling time the walkers sampled (``samples``), the sums of
    r^2 and r^4 (``sum_r2``, ``sum_r4``) and the histogram of r (``r_hist``, (n_times,
    len(r_edges) - 1)), and the step-length histogram ``steps``."""

    counts: np.ndarray
    sums: np.ndarray
    samples: np.ndarray
    sum_r2: np.ndarray
    sum_r4: np.ndarray
    r_hist: np.ndarray
    steps: np.ndarray
