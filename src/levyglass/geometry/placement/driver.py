"""The Python layer of the placement: the grid's size, the work records, the progress bar,
:func:`place_radii` (radii in, disks and stats out) and :func:`place` (for :func:`pack`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...rng import stream_states
from ..budget import MAX_PIXELS, placement_cell, placement_grid_shape
from ..radii import radii
from .cells import radius_guide
from .grid import empty_cells
from .counters import REPORTED, S_FILL_REACHED, S_NAMES, S_PROGRESS, S_TRIED, _NSTATS
from .kernel import _pack_kernel
from .state import Cells, Run, grid, pixels
from .tuning import HEAD_TRIALS


_METHOD_CODE = {"random": 0, "close": 1, "roll": 2}


def _kernel_records(rad, fixed_r, lx, ly, nx, ny, periodic, free, head_trials):
    """The kernel's big work arrays, allocated (and initialised) by numpy, in their records:
    ``(g, pix, cl, rb_heads, gather_stamp)``, the overlap grid (room for every disk and the fixed ones
    ``fixed_r``), the pixels, the free-region cells, the rb buckets and the gathering stamps (see
    :func:`_pack_kernel`); ``free``: with the free-region cells ("free", or "trials" with
    the cover sampler)."""
    ncell = nx * ny
    n = rad.size
    # per cell a disk containing the whole cell and its first three boundary-list disks,
    # side by side (a lookup touches one cache line; grid module docstring)
    cell_lists = empty_cells(ncell)
    # chain entries of the boundary lists: room for every crossing of every disk, of which
    # only the cells with four disks or more use any (pages never touched take no memory;
    # the kernel grows it if need be)
    cmin = min(lx / nx, ly / ny)
    span = np.floor(2.0 * np.concatenate([rad, fixed_r]) / cmin)
    cap0 = max(1024, int(np.sum(np.minimum((span + 2.0) ** 2, 4.0 * (span + 3.0)))) + 1024)
    chain = np.empty(2 * cap0, dtype=np.int32)  # list entries (disk, next entry)
    n_out = n + fixed_r.size
    # the disks' x, y, r and gathering stamp side by side (strided views of one table of 4
    # a disk): the overlap test and the gathering read all of a disk, and at r_max = 1500
    # each read of a disk placed far away in time is a cache miss: one line, not four.
    # Zeroed by the system (calloc), so rows of disks never placed take no memory: the
    # gathering stamps start at 0, and the kernel's stamps at 1
    xyr = np.zeros((n_out, 4))
    gather_stamp = xyr[:, 3]
    g = grid(xyr[:, 0], xyr[:, 1], xyr[:, 2], cell_lists, chain, nx, ny, lx, ly, periodic)
    m = ncell if free else 1
    cl = Cells(np.empty(m), np.empty(m, dtype=np.int32), np.full(m, -1, dtype=np.int32),
               np.full(n + 1 if free else 1, -1, dtype=np.int32), np.full(m, -1, dtype=np.int32),
               np.zeros(m, dtype=np.uint8), np.zeros(m, dtype=np.uint8), rad,
               radius_guide(rad) if free else np.zeros(5, dtype=np.int64))
    rmin = float(rad[-1]) if n else 1.0
    if free and head_trials == 0:
        nbx = nby = 8
    else:
        # blocked-pixel bitmap: pixels of about r_min / 5 (at most MAX_PIXELS) in tiles of 8 x 8
        hpix = max(rmin / 5.0, math.sqrt(lx * ly / MAX_PIXELS))
        nbx = 8 * max(1, int(math.ceil(lx / (8.0 * hpix))))
        nby = 8 * max(1, int(math.ceil(ly / (8.0 * hpix))))
    pix = pixels(nbx, nby, lx, ly, rmin, periodic)
    rb_heads = np.full(n + 1 if free else 1, -1, dtype=np.int32)  # rb buckets of boxed cells
    return g, pix, cl, rb_heads, gather_stamp


def _kernel_args(rad, fixed, lx, ly, boundary, nx, ny, strategy, method, attempts, seed,
                 fill_area, head_trials, literal, sampler):
    """``(args, g, stats)``: the arguments of :func:`_pack_kernel` for :func:`place_radii`'s
    (validated) inputs, the grid record among them (the disks come out in it) and the
    stats array."""
    periodic = boundary == "periodic"
    free = strategy == "free"
    cells = _uses_cells(strategy, sampler, literal)
    cover = cells and not free
    if fixed is None:
        fixed_x = fixed_y = fixed_r = np.empty(0)
    else:
        fixed_x, fixed_y, fixed_r = (np.ascontiguousarray(a, dtype=np.float64) for a in fixed)
    stats = np.zeros(_NSTATS, dtype=np.int64)
    g, pix, cl, rb_heads, gather_stamp = _kernel_records(rad, fixed_r, float(lx), float(ly), nx,
                                                         ny, periodic, cells, head_trials)
    state = stream_states(int(seed), "placement", 1)[0].copy()
    fa = math.inf if fill_area is None else float(fill_area)
    run = Run(free, _METHOD_CODE[method], int(attempts), fa, int(head_trials), bool(literal),
              cover)
    return (rad, fixed_x, fixed_y, fixed_r, run, state, g, pix, cl, rb_heads, gather_stamp, stats), g, stats


#: Samplers of the trials of strategy "trials" (:func:`place_radii`).
SAMPLERS = ("cover", "pixels")


def _uses_cells(strategy, sampler, literal):
    """Whether the kernel keeps the free-region cells: "free", and "trials" with the cover
    sampler (not when every trial is drawn)."""
    return strategy == "free" or (sampler == "cover" and not literal)


def place_radii(rad, lx, ly, boundary="slab", *, strategy="free", method="random",
                attempts=10_000, seed=0, fill_area=None, cell=None, fixed=None,
                head_trials=HEAD_TRIALS, literal=False, sampler="cover", progress=False):
    """Place disks of the given radii (descending) in a box; the engine of :func:`place`.

    Parameters
    ----------
    rad : array_like of float64
        Radii, largest first.
    lx, ly : float
        Box; y is periodic, x too when ``boundary == "periodic"``.
    strategy, method, attempts : see :func:`levyglass.pack`.
    seed : int
        Root seed of the single random stream.
    fill_area : float, optional
        Stop once the disk area reaches this value.
    cell : float, optional
        Grid cell (units of r_min); by default 1.5 (:data:`budget.PLACEMENT_CELL`), 2 for
        "trials" with the pixel sampler or ``literal``, wider where the grid would pass the
        cell cap (:func:`budget.placement_grid_shape`).
    fixed : tuple of arrays (x, y, r), optional
        Disks already in the box (they come first in the result; for tests).
    head_trials : int
        "free", and "trials" with the cover sampler: uniform trials a disk makes (over the
        open pixel tiles; "trials": at most its attempts) before the free-region cells are
        built, which happens when a disk first fails them (0: build them at once).  Exact
        either way; see the module docstring.
    literal : bool
        "trials": draw every uniform trial one by one (the paper's rule as written, kept as
        the reference the tests compare with); ``sampler`` is then ignored.
    sampler : {"cover", "pixels"}
        "trials": how the sure failures are skipped, same law of trials and positions
        either way (module docstring).  "cover" (default): the trials outside the cover S
        of the valid region kept by the free-region cells (those of "free") are counted,
        a geometric number with q = |S|/|D|, and the others drawn from S.  "pixels": the
        trials in full pixel tiles are counted, the others drawn over the open tiles
        (:func:`_skip_trials`; every disk, as before the cover existed).
    progress : bool
        Show a progress bar (tqdm, on a terminal only) of the radii gone through.

    Returns
    -------
    (x, y, r, stats) : arrays of the disks in the box and a dict of counts.
    """
    rad = np.ascontiguousarray(rad, dtype=np.float64)
    if rad.ndim != 1:
        raise ValueError("rad must be one-dimensional")
    if rad.size > 1 and np.any(np.diff(rad) > 0):
        raise ValueError("rad must be in descending order")
    if rad.size and rad[-1] <= 0:
        raise ValueError("radii must be > 0")
    if rad.size > np.iinfo(np.int32).max - 1:
        raise ValueError("too many disks for int32 ids")
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {SAMPLERS}, not {sampler!r}")
    free = strategy == "free"
    if cell is None:
        cell = placement_cell(strategy, "pixels" if literal else sampler)
    nx, ny = placement_grid_shape((lx, ly), float(cell))
    args, g, stats = _kernel_args(rad, fixed, lx, ly, boundary, nx, ny, strategy, method,
                                  attempts, seed, fill_area, head_trials, literal, sampler)
    t0 = time.perf_counter()
    if progress:
        m = _with_progress(args, stats, rad.size)
    else:
        m = _pack_kernel(*args)
    secs = time.perf_counter() - t0
    st = {name: int(stats[S_NAMES.index(name)]) for name in REPORTED}
    st.update(fill_reached=bool(stats[S_FILL_REACHED]), seconds=secs, strategy=strategy,
              sampler=None if free else ("literal" if literal else sampler), method=method,
              n_radii=int(rad.size), cell=float(lx / nx), grid=[nx, ny])
    return g.x[:m].copy(), g.y[:m].copy(), g.r[:m].copy(), st


def _with_progress(args, stats, n):
    """Run the kernel (it releases the GIL) in a thread while this one shows its progress
    (``stats[S_PROGRESS]``, the radius reached) as a tqdm bar with an ETA."""
    import threading

    from tqdm.auto import tqdm

    out = []

    def run():
        try:
            out.append(_pack_kernel(*args))
        except BaseException as e:  # re-raised in the caller's thread
            out.append(e)

    th = threading.Thread(target=run, name="levyglass-pack", daemon=True)
    with tqdm(total=n, desc="packing", unit="disk", unit_scale=True, disable=None,
              mininterval=1.0) as bar:
        th.start()
        done = 0
        while th.is_alive():
            th.join(0.5)
            k = int(stats[S_PROGRESS])
            if k > done:
                bar.update(k - done)
                done = k
        bar.update(max(0, int(stats[S_TRIED]) - done))
    if isinstance(out[0], BaseException):
        raise out[0]
    return out[0]


def place(p, seed, *, cell=None, progress=False):
    """The disks :func:`levyglass.pack` asked for: ``p`` a validated
    :class:`~levyglass.geometry.params.PackParams`; returns ``(x, y, r, stats)``.
    ``progress`` shows a progress bar (on a terminal).

    The radii are those of eq. (1) for ``p.n_radii()`` disks.  At maximal filling that is
    the smallest ``n`` with sum(pi r_k^2) >= coverage * lx * ly; at fixed filling (paper
    §V: "we increment the number of disks until we reach the desired value of f", r_min =
    1) the smallest with sum(pi r_k^2) >= fill * lx * ly, and all of them are placed by
    the usual rule, so the filling fraction is ``fill`` less the area of the skipped disks."""
    t0 = time.perf_counter()
    rad = radii(p.n_radii(), p.r_max, p.alpha)
    x, y, r, st = place_radii(rad, p.lx, p.ly, p.boundary, strategy=p.strategy, method=p.method,
                              attempts=p.attempts, seed=seed, cell=cell, progress=progress)
    st["seconds_total"] = time.perf_counter() - t0
    if p.fill is not None:
        st["fill_target"] = float(p.fill)
        st["skipped_area"] = float(np.pi * (np.sum(rad * rad) - np.sum(r * r)))
    return x, y, r, st
