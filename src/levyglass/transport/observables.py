"""Transport observables: transmission through slabs, spreading in periodic boxes, step
lengths and trajectories (paper §II, §IV; Figs. 2, 3b, 9-16).

Why this module exists: it is the public face of the ray kernels.  It validates input,
splits the rays into fixed chunks that each own a random stream (so a seed fixes the
result whatever the number of threads), runs the chunks on threads over the ``nogil``
kernels of :mod:`levyglass.transport.kernels`, reduces the per-chunk tallies in chunk
order, and wraps them in the mergeable result objects of
:mod:`levyglass.transport.results` (re-exported here).  Each public function (``transmit``,
``spread``, ``steps``, ``trajectories``) checks its arguments once -- a packing may be given
as a :class:`~levyglass.geometry.packing.Packing` or as the path of a packing file -- and
calls a private implementation.

Conventions: lengths and times in units of r_min (speed 1, so time = path length).
Every function takes a 2D packing (disks) or a 3D one (spheres; z periodic like y) and
computes the same observables in either.
Injection (``transmit``): at x = 0, y (and z) uniform on the face; by default the first
direction is **uniform in angle over the inward half plane** in 2D and **uniform in solid
angle over the inward hemisphere** in 3D ("isotropic"); "lambertian" (cosine-weighted)
and "normal" (along +x) are options.  Later directions are isotropic (uniform on the
circle, on the sphere).  Histograms are int64 on log-spaced bins with explicit underflow
and overflow counts.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import weakref
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .._spacing import logspace
from .._validation import check_choice, check_int, check_real, format_duration
from ..geometry.box import cell_grid
from ..geometry.budget import check_budget, index_cell
from ..geometry.index import DiskIndex, build_index
from ..geometry.packing import Packing, load_packing
from ..rng import resolve_seed, stream_states
from .kernels import (C_CROSS, C_LOST, C_NCOUNT, C_RDROP, C_REFLECTED, C_SCATTER, C_STEPS,
                      C_TRANSMITTED, F_NSUM, F_STEP_SUM, F_STEP_SUM2, F_TIME_R, F_TIME_T,
                      path_chunk, spread_chunk, transmit_chunk)
from .dimension import STEPS
from .plane import ray_cells
from .records import (INJ_ISOTROPIC, INJ_LAMBERTIAN, INJ_NORMAL, Disks, LogBins, RayCells,
                      Sampling, SlabTallies, SpreadTallies, Walk)
from .results import Spread, StepLengths, Transmission

__all__ = ["transmit", "Transmission", "spread", "Spread", "steps", "StepLengths",
           "trajectories", "INJECTIONS", "RAY_CHUNK", "WALKER_CHUNK"]  # result classes re-exported

log = logging.getLogger(__name__)

INJECTIONS = {"isotropic": INJ_ISOTROPIC, "lambertian": INJ_LAMBERTIAN, "normal": INJ_NORMAL}
#: Rays per chunk (one random stream each); fixed, so results do not depend on threads.
RAY_CHUNK = 1024
#: Walkers per chunk for ``spread``.
WALKER_CHUNK = 1024
#: Default bound on scatterings per ray; a ray that reaches it is reported as lost.
MAX_STEPS = 10**9
#: Bound on disk crossings within one step (a walker stuck in a loop is reported as lost).
MAX_CROSS = 10**7
#: Default bound on the points of one recorded path (``trajectories``, ``transmit(record=)``).
MAX_POINTS = 100_000
#: Default log-spaced ranges (decades) and bins per decade.
TIME_RANGE = (-2.0, 10.0)
STEP_RANGE = (-4.0, 6.0)
BINS_PER_DECADE = 10
_NOREC = np.empty((0, 2), dtype=np.float64)


def _workers(workers) -> int:
    if workers is None:
        from numba import config

        return max(1, int(config.NUMBA_NUM_THREADS))
    return check_int("workers", workers, lo=1)


def _log_edges(name, bins, default_range):
    """Log-spaced edges from an int (bins per decade on the default range) or an array of
    log-spaced edges."""
    if bins is None:
        bins = BINS_PER_DECADE
    if np.ndim(bins) == 0:
        per = check_int(name, bins, lo=1)
        lo, hi = default_range
        n = int(round((hi - lo) * per))
        _check_memory(name, bins, 8.0 * (n + 1) * 4, f"{n} histogram bins")
        return logspace(lo, hi, n + 1)
    try:
        e = np.asarray(bins, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an int or a sequence of bin edges, got {bins!r}") from None
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or e[0] <= 0 or np.any(np.diff(e) <= 0):
        raise ValueError(f"{name} must be an int (bins per decade) or >= 2 positive, strictly "
                         "increasing, log-spaced edges")
    le = np.log(e)  # only checked to 1e-6
    d = np.diff(le)
    if not np.allclose(d, d[0], rtol=1e-6, atol=0):
        raise ValueError(f"{name} edges must be log-spaced (equal ratios)")
    return e


def _check_memory(name, value, estimate, what):
    check_budget(name, value, estimate, what)


def _chunk_bytes(n, chunk, width):
    """Bytes of the per-chunk tallies of ``n`` rays or walkers: ``width`` int64/float64
    slots a chunk (padded to cache lines) and a random state."""
    nch = -(-int(n) // chunk)
    return float(nch) * (8.0 * (width + 8 * 8) + 32.0 + 200.0)


def check_run_size(n, *, walkers=False, n_times=1, name=None):
    """Refuse (``ValueError`` naming ``name``) a run of ``n`` rays, or walkers observed at
    ``n_times`` times, whose tallies cannot fit memory; for sweeps, before any task runs."""
    nb_t = int(round((TIME_RANGE[1] - TIME_RANGE[0]) * BINS_PER_DECADE)) + 1
    nb_l = int(round((STEP_RANGE[1] - STEP_RANGE[0]) * BINS_PER_DECADE)) + 1
    if walkers:
        width = C_NCOUNT + F_NSUM + nb_l + n_times * (100 + 10)
        est = _chunk_bytes(n, WALKER_CHUNK, width)
    else:
        est = _chunk_bytes(n, RAY_CHUNK, C_NCOUNT + F_NSUM + 2 * nb_t + nb_l + 8)
    what = f"the tallies of {n} {'walkers' if walkers else 'rays'}"
    _check_memory(name or ("n_walkers" if walkers else "n_rays"), n, est, what)


def _log_bins(edges):
    """The :class:`~levyglass.transport.records.LogBins` of log-spaced ``edges``."""
    lo = math.log(float(edges[0]))
    nb = edges.size - 1
    inv = nb / (math.log(float(edges[-1])) - lo)
    return LogBins(lo, inv, int(nb), edges)


def _run(fn, n_chunks, workers, sizes=None, desc=None, stop=None):
    """Call ``fn(i)`` for every chunk on ``workers`` threads (fn releases the GIL);
    chunks are handed out one at a time, in order.  The kernel is compiled (or loaded)
    once: numba serialises compilation.  With ``desc``, a progress bar (tqdm, on a
    terminal only) counts ``sizes[i]`` rays or walkers as chunk i ends.

    With ``stop`` (the one-element flag of the kernels' :class:`~.records.Walk`), the
    chunks run on threads of their own while this thread waits, so that Ctrl-C
    (``KeyboardInterrupt``) is taken at once: it sets the flag, the kernels return within
    a few thousand steps, and the interrupt is raised again once they have."""
    if desc is not None:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(np.sum(sizes)), desc=desc, unit="ray" if desc == "rays" else "walker",
                   unit_scale=True, disable=None, mininterval=1.0)
        inner = fn

        def fn(i):
            inner(i)
            bar.update(int(sizes[i]))  # tqdm serialises updates with its own lock

        try:
            _run(fn, n_chunks, workers, stop=stop)
        finally:
            bar.close()
        return
    nxt = itertools.count()  # next() is atomic under the GIL

    def work():
        while True:
            i = next(nxt)
            if i >= n_chunks or (stop is not None and stop[0]):
                return
            fn(i)

    nthreads = max(1, min(workers, n_chunks))
    if stop is None:
        if nthreads == 1:
            work()
            return
        with ThreadPoolExecutor(max_workers=nthreads - 1) as ex:
            futs = [ex.submit(work) for _ in range(nthreads - 1)]
            work()
            for f in futs:
                f.result()
        return
    ex = ThreadPoolExecutor(max_workers=nthreads)
    futs = [ex.submit(work) for _ in range(nthreads)]
    try:
        for f in futs:
            while True:
                try:
                    f.result(timeout=0.2)
                    break
                except TimeoutError:
                    continue
    except BaseException:
        stop[0] = 1
        for f in futs:  # the kernels see the flag within a few thousand steps
            try:
                f.result()
            except BaseException:  # noqa: BLE001 - the first error is the one raised
                pass
        raise
    finally:
        ex.shutdown(wait=True)


def _rows(nch, width, dtype):
    """Zeroed per-chunk tally rows, each padded to whole 64-byte lines plus one spare line,
    so that chunks running on different threads never share a cache line."""
    pad = (width + 7) // 8 * 8 + 8
    return np.zeros((nch, pad), dtype=dtype)[:, :width]


#: Cell size of the grid the ray kernels walk (units of r_min).  Wider than the index's
#: default (2): the per-cell disk tables are contiguous, so a few more candidates a cell
#: cost less than the extra cells and the larger memory footprint of a finer grid.
TRANSPORT_CELL = 3.0
#: The same for 3D packings (spheres).  Measured (bench/bench_transport3d.py --tile 3 on the
#: alpha = 1, r_max = 20 slab, 1.9e6 spheres; rays per CPU-second, one thread, loaded host,
#: 2026-12-23): cells of 3: 17.4-18.2k, 4: 19.6-20.3k, 5: 19.4k, 6: 21.4k -- flat from 4 on,
#: and cells of 4 hold the grid in 400 MB instead of 632 MB.
TRANSPORT_CELL_3D = 4.0

_GRIDS = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class _Grid:
    """What the ray kernels walk, for one packing: ``rays`` the
    :class:`~levyglass.transport.records.RayCells` of a boundary-cell index (built with
    target cell ``cell``, ``None`` for the packing's own), and ``disks`` the
    :class:`~levyglass.transport.records.Disks` with that index (its ``items`` and
    ``cover`` to draw starting points in a periodic box; empty for slabs, whose own index
    arrays are then not kept)."""

    rays: RayCells
    disks: Disks
    cell: float | None


_NOINT = np.empty(0, dtype=np.int32)


def _own_cells(packing):
    """``(cx, cy)`` (``(cx, cy, cz)`` in 3D) of the packing's own index (from its shape,
    without building it)."""
    box = packing.box
    return cell_grid(box, index_cell(box.lengths)).size


def _grid(packing) -> _Grid:
    """The ray kernels' grid for ``packing`` (built once per packing): the packing's own
    index, or one with cells of :data:`TRANSPORT_CELL` when that is coarser and the
    periods allow it (see :func:`_check_periods`; the packing's own index is then not
    built)."""
    g = _GRIDS.get(packing)
    if g is not None:
        return g
    ix = None
    used = None
    d = packing.dim
    lengths = packing.box.lengths
    cell = max(TRANSPORT_CELL if d == 2 else TRANSPORT_CELL_3D, index_cell(lengths))
    if packing.n and cell > 1.0001 * max(_own_cells(packing)):
        need = 2.0 * float(packing.r.max()) + 2.0 * math.sqrt(d) * cell * 1.01
        if min(lengths[1:]) > need and (not packing.periodic_x or packing.lx > need):
            ix = build_index(packing.centers, packing.r, packing.box, cell=cell)
            used = cell
    if ix is None:
        ix = packing.index
    steps = STEPS[d]
    rays = ray_cells(ix, steps.cell_table(steps.disk_table(packing.centers, packing.r), ix))
    items, cover = (ix.items, ix.cover) if packing.periodic_x else (_NOINT, _NOINT)
    disks = Disks(packing.centers, packing.r, DiskIndex(ix.grid, rays.start, items, cover))
    g = _Grid(rays=rays, disks=disks, cell=used)
    _GRIDS[packing] = g
    return g


def _chunks(n, size):
    nch = (n + size - 1) // size
    sizes = np.full(nch, size, dtype=np.int64)
    sizes[-1] = n - size * (nch - 1)
    return sizes


def _check_packing(packing, boundary, what):
    """``packing`` checked for ``what``: a :class:`~levyglass.geometry.packing.Packing`, or
    the path of a packing file (read with :func:`~levyglass.geometry.packing.load_packing`),
    of the given ``boundary`` (``None``: either) whose periods the kernels can walk."""
    if isinstance(packing, (str, os.PathLike)):
        packing = load_packing(packing)
    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a levyglass Packing or the path of a packing file, "
                         f"got {type(packing).__name__}")
    if boundary is not None and packing.boundary != boundary:
        need = "a slab (boundary='slab')" if boundary == "slab" else "a periodic box (boundary='periodic')"
        raise ValueError(f"packing: {what} needs {need}, got boundary={packing.boundary!r}")
    _check_periods(packing)
    return packing


def _check_periods(packing):
    """The kernels take, for a listed disk (sphere), the periodic image nearest to the
    cell; that is the right one when every period (ly, lz in 3D, lx in a periodic box)
    exceeds 2 r_max plus two cell diagonals."""
    if packing.n == 0:
        return
    # the cells of the packing's own index (not built here: the rays may not need it)
    need = 2.0 * float(packing.r.max()) + 2.0 * math.hypot(*_own_cells(packing))
    periods = [("ly", packing.ly)] + ([("lz", packing.lz)] if packing.dim == 3 else [])
    periods += [("lx", packing.lx)] if packing.periodic_x else []
    for name, per in periods:
        if per <= need:
            raise ValueError(f"packing: the period {name} = {per:g} must exceed 2 r_max + 2 cell "
                             f"diagonals = {need:g} for transport (periodic images)")


def _check_mfp(mfp) -> float:
    return check_real("mfp", mfp, lo=0.0, lo_open=True)


def _check_injection(injection) -> str:
    return check_choice("injection", injection, tuple(INJECTIONS))


def _packing_params(packing):
    """The packing's part of a result's parameters (``lz`` and ``dim`` for a 3D one;
    ``n_disks`` counts spheres there)."""
    out = dict(packing=dict(packing.params), packing_seed=packing.seed, n_disks=packing.n,
               lx=packing.lx, ly=packing.ly, boundary=packing.boundary)
    if packing.dim == 3:
        out.update(lz=packing.lz, dim=3)
    return out


def transmit(packing, n_rays, *, mfp=1.0, seed=None, workers=None, injection="isotropic",
             max_steps=MAX_STEPS, time_bins=None, step_bins=None, record=0,
             key="transmit", progress=False) -> Transmission:
    """Send ``n_rays`` rays through a slab and tally where and when they leave (paper §IV).

    A ray enters at x = 0 with y uniform in [0, ly) (3D: and z in [0, lz)) and a first
    direction set by ``injection``; each step draws s ~ Exp(mean ``mfp``), moves straight
    consuming s only in the turbid region (disks or spheres are crossed ballistically
    along their exact chords, l = s + s̄), then scatters isotropically (uniform on the
    circle; on the sphere in 3D).  It is transmitted at x = lx, reflected at x = 0 (exact
    crossing); periodic in y (and z).

    Parameters
    ----------
    packing : Packing or path
        A slab (``boundary="slab"``), 2D or 3D, or the path of a packing file
        (:meth:`Packing.save`).
    n_rays : int
        Number of rays (>= 1; whole floats such as 1e5 accepted).
    mfp : float
        Scattering mean free path λ (> 0, units of r_min).
    seed : None, int or Generator
        Root seed (None: fresh entropy, recorded in the result).
    workers : int, optional
        Threads (default: numba's thread count, i.e. all cores or ``NUMBA_NUM_THREADS``).
        The result does not depend on it.
    injection : {"isotropic", "lambertian", "normal"}
        First direction: uniform in angle over the inward half plane in 2D, uniform in
        solid angle over the inward hemisphere in 3D (default, cos(theta) uniform in
        (0, 1]); cosine-weighted (3D: cos(theta) = sqrt(U)); or along +x.
    max_steps : int
        Scatterings after which a ray is abandoned and counted in ``lost`` (a warning is
        logged).
    time_bins, step_bins : int or array_like, optional
        Bins per decade on the default ranges (times 1e-2..1e10, steps 1e-4..1e6) or
        explicit log-spaced edges.
    record : int
        Also record the full paths of the first ``record`` rays (``result.paths``, list of
        (k, d) arrays; at most ``max_points`` = 100000 points each).
    key : str or tuple
        Stream key: runs with the same seed and different keys are independent.
    progress : bool
        Show a progress bar with an ETA (tqdm, on a terminal only); the result is the same.

    Returns
    -------
    Transmission
    """
    packing = _check_packing(packing, "slab", "transmit")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = _check_mfp(mfp)
    injection = _check_injection(injection)
    max_steps = check_int("max_steps", max_steps, lo=1, hi=2**62)
    record = check_int("record", record, lo=0)
    workers = _workers(workers)
    tedges = _log_edges("time_bins", time_bins, TIME_RANGE)
    ledges = _log_edges("step_bins", step_bins, STEP_RANGE)
    record = min(record, n_rays)
    if record:
        _check_trajectory_memory(record, MAX_POINTS, "record")
    seed = resolve_seed(seed)
    res = _transmit(packing, n_rays, mfp, seed, workers, injection, max_steps, tedges, ledges,
                    key, progress)
    if record:
        res.paths = _trajectories(packing, record, mfp, seed, MAX_POINTS, injection, (key, "paths"))
    return res


def _transmit(packing, n_rays, mfp, seed, workers, injection, max_steps, tedges, ledges, key,
              progress) -> Transmission:
    """:func:`transmit` on checked arguments (``seed`` resolved, ``tedges``/``ledges`` the
    bin edges): run the chunks and reduce their tallies in chunk order."""
    _check_memory("n_rays", n_rays, _chunk_bytes(n_rays, RAY_CHUNK, C_NCOUNT + F_NSUM
                                                  + 2 * tedges.size + ledges.size + 8),
                  f"the tallies of {n_rays} rays")
    g = _grid(packing)
    time_bins = _log_bins(tedges)
    step_bins = _log_bins(ledges)
    sizes = _chunks(n_rays, RAY_CHUNK)
    nch = sizes.size
    states = stream_states(seed, key, nch)
    counts = _rows(nch, C_NCOUNT, np.int64)
    sums = _rows(nch, F_NSUM, np.float64)
    time_transmitted = _rows(nch, time_bins.n_bins + 2, np.int64)
    time_reflected = _rows(nch, time_bins.n_bins + 2, np.int64)
    step_hist = _rows(nch, step_bins.n_bins + 2, np.int64)
    walk = Walk(mfp, INJECTIONS[injection], max_steps, MAX_CROSS, _NOREC, np.zeros(1, np.int64))

    def fn(i):
        transmit_chunk(states[i], int(sizes[i]), g.rays, walk, time_bins, step_bins,
                       SlabTallies(counts[i], sums[i], time_transmitted[i], time_reflected[i],
                                   step_hist[i]))

    _run(fn, nch, workers, sizes, "rays" if progress else None, stop=walk.stop)
    params = dict(injection=injection, max_steps=max_steps, max_cross=MAX_CROSS, key=key,
                  chunk=RAY_CHUNK, **_packing_params(packing))
    res = _slab_result(n_rays, counts, sums, time_transmitted, time_reflected, step_hist, tedges,
                       ledges, mfp, seed, params)
    if res.lost:
        log.warning("transmit: %d of %d rays lost (max_steps=%d or stuck); they count as "
                    "neither transmitted nor reflected", res.lost, n_rays, max_steps)
    return res


def _slab_result(n_rays, counts, sums, time_transmitted, time_reflected, step_hist, tedges, ledges,
                 mfp, seed, params) -> Transmission:
    """The :class:`Transmission` of per-chunk slab tallies (rows of ``counts`` by the ``C_*``
    slots, ``sums`` by ``F_*``, histograms with under- and overflow bins), reduced in chunk
    order: the one reduction of :func:`transmit` and :func:`levyglass.annealed`."""
    c = counts.sum(axis=0)
    f = np.zeros(F_NSUM)
    for row in sums:  # fixed order
        f += row
    tt = time_transmitted.sum(axis=0)
    tr = time_reflected.sum(axis=0)
    lt = step_hist.sum(axis=0)
    return Transmission(
        n_rays=n_rays, transmitted=int(c[C_TRANSMITTED]), reflected=int(c[C_REFLECTED]),
        lost=int(c[C_LOST]), scatterings=int(c[C_SCATTER]), crossings=int(c[C_CROSS]),
        time_edges=tedges, time_hist_transmitted=tt[1:-1].copy(),
        time_hist_reflected=tr[1:-1].copy(),
        time_underflow=np.array([tt[0], tr[0]], dtype=np.int64),
        time_overflow=np.array([tt[-1], tr[-1]], dtype=np.int64),
        time_sum_transmitted=float(f[F_TIME_T]), time_sum_reflected=float(f[F_TIME_R]),
        step_edges=ledges, step_hist=lt[1:-1].copy(), step_underflow=int(lt[0]),
        step_overflow=int(lt[-1]), step_count=int(c[C_STEPS]),
        step_sum=float(f[F_STEP_SUM]), step_sum2=float(f[F_STEP_SUM2]),
        mfp=mfp, seed=seed, params=params)


# ============================================================================ spreading
#: Scatterings a second on one core, for the work estimates of walks: the slowest of the
#: measured rates (2.0e6 a second for the glass of alpha = 1, r_max = 100; BENCHMARKS.md).
SCATTER_RATE = 2.0e6
#: The longest walk :func:`spread` and :func:`steps` take on (seconds of estimated work).
MAX_WALK_SECONDS = 7 * 86400.0


def check_walk_work(name, t_max, n_walkers, mfp, turbid, max_steps, workers, what):
    """Refuse a walk that cannot end: a path length ``t_max`` that needs more than
    ``max_steps`` scatterings a walker (about ``t_max * turbid / mfp`` of them: the steps
    use up Exp(mfp) of path in the turbid part of the box only), or more than
    :data:`MAX_WALK_SECONDS` of work on ``workers`` threads; say the estimate of a long
    one (``ValueError`` naming ``name``).  Returns the estimated seconds."""
    per = t_max * turbid / mfp
    if per > max_steps:
        raise ValueError(f"{name}: a path length of {t_max:.3g} takes about {per:.2g} scatterings a "
                         f"walker (t x turbid fraction / mfp), more than max_steps = {max_steps:.3g}; "
                         "every walker would be lost before it")
    seconds = n_walkers * per / (SCATTER_RATE * max(1, workers))
    if seconds > MAX_WALK_SECONDS:
        raise ValueError(f"{name}: {n_walkers} {what} to a path length of {t_max:.3g} is about "
                         f"{n_walkers * per:.2g} scatterings, {format_duration(seconds)} on {workers} "
                         f"thread(s); at most {format_duration(MAX_WALK_SECONDS)} of work are taken on")
    if seconds > 60:
        log.warning("%d %s to a path length of %.3g: about %.2g scatterings, %s on %d thread(s) "
                    "(Ctrl-C stops)", n_walkers, what, t_max, n_walkers * per, format_duration(seconds), workers)
    return seconds


def _check_times(times):
    try:
        t = np.atleast_1d(np.asarray(times, dtype=np.float64))
    except (TypeError, ValueError):
        raise ValueError(f"times must be a sequence of numbers, got {times!r}") from None
    if t.ndim != 1 or t.size < 1:
        raise ValueError("times must be a non-empty one-dimensional sequence")
    if not np.all(np.isfinite(t)) or t.min() < 0:
        raise ValueError("times must be finite and >= 0")
    if np.any(np.diff(t) <= 0):
        raise ValueError("times must be strictly increasing")
    return t


def _r_edges(r_bins, tmax):
    if r_bins is None:
        r_bins = 100
    if np.ndim(r_bins) == 0:
        n = check_int("r_bins", r_bins, lo=1)
        _check_memory("r_bins", r_bins, 8.0 * (n + 1) * 4, f"{n} radial bins")
        hi = max(tmax, 1e-3) * (1 + 1e-12)
        return np.concatenate([[0.0], logspace(-3, math.log10(hi), n)])
    try:
        e = np.asarray(r_bins, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"r_bins must be an int or a sequence of bin edges, got {r_bins!r}") from None
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or e[0] < 0 or np.any(np.diff(e) <= 0):
        raise ValueError("r_bins must be an int or >= 2 non-negative, strictly increasing edges")
    return e


def _walk(packing, n_walkers, times, mfp, seed, workers, r_edges, max_steps, key, step_edges,
          progress=False, name="n_walkers", time_name="times"):
    _check_memory(name, n_walkers,
                  _chunk_bytes(n_walkers, WALKER_CHUNK, C_NCOUNT + F_NSUM + step_edges.size
                               + times.size * (r_edges.size + 10)),
                  f"the tallies of {n_walkers} walkers at {times.size} times")
    check_walk_work(time_name, float(times[-1]), n_walkers, mfp, packing.turbid_fraction,
                    max_steps, workers, "walkers")
    g = _grid(packing)
    step_bins = _log_bins(step_edges)
    sizes = _chunks(n_walkers, WALKER_CHUNK)
    nch = sizes.size
    states = stream_states(seed, key, nch)
    nt_ = times.size
    nrb = r_edges.size - 1
    counts = _rows(nch, C_NCOUNT, np.int64)
    sums = _rows(nch, F_NSUM, np.float64)
    samples = _rows(nch, nt_, np.int64)
    m2 = _rows(nch, nt_, np.float64)
    m4 = _rows(nch, nt_, np.float64)
    prt = np.zeros((nch, nt_, nrb + 8), dtype=np.int64)[:, :, :nrb]
    step_hist = _rows(nch, step_bins.n_bins + 2, np.int64)
    walk = Walk(mfp, INJ_ISOTROPIC, max_steps, MAX_CROSS, _NOREC, np.zeros(1, np.int64))
    sampling = Sampling(times, r_edges)

    def fn(i):
        spread_chunk(states[i], int(sizes[i]), g.rays, g.disks, walk, sampling, step_bins,
                     SpreadTallies(counts[i], sums[i], samples[i], m2[i], m4[i], prt[i],
                                   step_hist[i]))

    _run(fn, nch, workers, sizes, "walkers" if progress else None, stop=walk.stop)
    s2 = np.zeros(nt_)
    s4 = np.zeros(nt_)
    f = np.zeros(F_NSUM)
    for i in range(nch):  # fixed order
        s2 += m2[i]
        s4 += m4[i]
        f += sums[i]
    return (counts.sum(axis=0), samples.sum(axis=0), s2, s4, prt.sum(axis=0),
            step_hist.sum(axis=0), f)


def spread(packing, n_walkers, times, *, mfp=1.0, seed=None, workers=None, r_bins=None,
           max_steps=MAX_STEPS, key="spread", progress=False) -> Spread:
    """Mean square displacement and P(r, t) of walkers in a periodic box (paper §IV.B).

    Walkers start uniformly in the turbid region with an isotropic direction and follow the
    transmission dynamics; their unwrapped displacement r is sampled at each of ``times``,
    mid-flight included (a step is one straight segment, also across disks).

    Parameters
    ----------
    packing : Packing or path
        A periodic box (``boundary="periodic"``), or the path of a packing file.
    n_walkers : int
        >= 1.
    times : array_like of float, shape (nt,)
        Sampling times, >= 0 and strictly increasing (time = path length, units of r_min).
    mfp : float
        λ (> 0).
    seed, workers, key, progress
        As for :func:`transmit`.
    r_bins : int or array_like, optional
        Number of radial bins (default 100: a first bin [0, 1e-3) then log-spaced up to
        max(times), which bounds r) or explicit edges.
    max_steps : int
        Scatterings after which a walker is abandoned (reported in ``lost``).

    Returns
    -------
    Spread
    """
    packing = _check_packing(packing, "periodic", "spread")
    n_walkers = check_int("n_walkers", n_walkers, lo=1)
    mfp = _check_mfp(mfp)
    times = _check_times(times)
    max_steps = check_int("max_steps", max_steps, lo=1, hi=2**62)
    workers = _workers(workers)
    if packing.turbid_fraction <= 0:
        raise ValueError("packing: no turbid region to start walkers in")
    r_edges = _r_edges(r_bins, float(times[-1]))
    return _spread(packing, n_walkers, times, mfp, resolve_seed(seed), workers, r_edges,
                   max_steps, key, progress)


def _spread(packing, n_walkers, times, mfp, seed, workers, r_edges, max_steps, key,
            progress) -> Spread:
    """:func:`spread` on checked arguments."""
    c, samples, s2, s4, prt, _, _ = _walk(packing, n_walkers, times, mfp, seed, workers, r_edges,
                                          max_steps, key, _log_edges("step_bins", None, STEP_RANGE),
                                          progress)
    params = dict(max_steps=max_steps, max_cross=MAX_CROSS, key=key, chunk=WALKER_CHUNK,
                  **_packing_params(packing))
    res = Spread(times=times, n_walkers=n_walkers, lost=int(c[C_LOST]),
                 scatterings=int(c[C_SCATTER]), samples=samples, sum_r2=s2, sum_r4=s4,
                 r_edges=r_edges, p_rt=prt, r_dropped=int(c[C_RDROP]), mfp=mfp, seed=seed,
                 params=params)
    if res.lost:
        log.warning("spread: %d of %d walkers lost (max_steps=%d or stuck)", res.lost,
                    n_walkers, max_steps)
    return res


# ============================================================================ steps
def steps(packing, n_rays, *, mfp=1.0, seed=None, workers=None, bins=None, duration=None,
          injection="isotropic", key="steps") -> StepLengths:
    """Distribution p_s(l) of the actual step l = s + s̄ (paper Fig. ps_3lambda).

    On a slab, rays are sent through as in :func:`transmit` and every complete
    scatter-to-scatter step is tallied.  In a periodic box, ``n_rays`` walkers start in
    the turbid region and walk for a path length ``duration`` (default ``1000 * mfp``).

    Parameters
    ----------
    packing : Packing or path
        A slab or a periodic box, or the path of a packing file.
    n_rays : int
        Rays (slab) or walkers (periodic box), >= 1.
    mfp, seed, workers, injection, key
        As for :func:`transmit` (``injection`` on a slab only).
    bins : int or array_like, optional
        Bins per decade on 1e-4..1e6 or explicit log-spaced edges.
    duration : float, optional
        Path length each walker walks in a periodic box (> 0).

    Returns
    -------
    StepLengths
        ``st.centers``, ``st.density``, ``st.mean``; ``st.to_dataset()`` gives the CF
        dataset (``step_length`` with ``step_length_bounds``, ``step_hist``, ...).

    Examples
    --------
    >>> st = lg.steps("pack.h5", 10_000, seed=5)              # doctest: +SKIP
    >>> st.to_dataset().to_netcdf("steps.nc")                 # doctest: +SKIP
    """
    packing = _check_packing(packing, None, "steps")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = _check_mfp(mfp)
    injection = _check_injection(injection)
    workers = _workers(workers)
    ledges = _log_edges("bins", bins, STEP_RANGE)
    if packing.boundary == "slab":
        if duration is not None:
            raise ValueError("duration: a walk's path length in a periodic box; rays through a "
                             "slab walk until they leave it (give no duration)")
        t = _transmit(packing, n_rays, mfp, resolve_seed(seed), workers, injection, MAX_STEPS,
                      _log_edges("time_bins", None, TIME_RANGE), ledges, key, False)
        return t.steps
    duration = 1000.0 * mfp if duration is None else check_real("duration", duration, lo=0.0,
                                                                   lo_open=True)
    seed = resolve_seed(seed)
    c, _, _, _, _, lh, f = _walk(packing, n_rays, np.array([duration]), mfp, seed, workers,
                                 np.array([0.0, duration * 2]), MAX_STEPS, key, ledges,
                                 name="n_rays", time_name="duration")
    st = StepLengths._from_full(ledges, lh, c[C_STEPS], f[F_STEP_SUM], f[F_STEP_SUM2])
    st.seed = seed
    st.mfp = mfp
    st.params = dict(duration=duration, max_steps=MAX_STEPS, max_cross=MAX_CROSS, key=key,
                     chunk=WALKER_CHUNK, **_packing_params(packing))
    return st


# ============================================================================ trajectories
def trajectories(packing, n_rays, *, mfp=1.0, seed=None, max_points=MAX_POINTS,
                 injection="isotropic", key="trajectories"):
    """Paths of a few rays (slab: injected at x = 0 until they leave) or walkers (periodic:
    from the turbid region until ``max_points``), like paper Fig. 3b.  ``packing`` is a
    :class:`Packing` or the path of a packing file.

    Returns
    -------
    list of ndarray, each (k, d)
        Unwrapped points (x, y) or (x, y, z): start, every disk (sphere) entry and exit,
        every scattering, the exit.
        A path is cut at ``max_points`` points.
    """
    packing = _check_packing(packing, None, "trajectories")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = _check_mfp(mfp)
    max_points = check_int("max_points", max_points, lo=2)
    injection = _check_injection(injection)
    _check_trajectory_memory(n_rays, max_points, "n_rays")
    return _trajectories(packing, n_rays, mfp, resolve_seed(seed), max_points, injection, key)


def _check_trajectory_memory(n_rays, max_points, name):
    _check_memory("max_points", max_points, 16.0 * max_points * 2,
                  f"a path buffer of {max_points} points")
    _check_memory(name, n_rays, 200.0 * n_rays, f"the states and lists of {n_rays} paths")


def _trajectories(packing, n_rays, mfp, seed, max_points, injection, key) -> list:
    """:func:`trajectories` on checked arguments."""
    g = _grid(packing)
    states = stream_states(seed, key, n_rays)
    slab = packing.boundary == "slab"
    out = []
    for i in range(n_rays):
        path = np.empty((max_points, packing.dim), dtype=np.float64)
        walk = Walk(mfp, INJECTIONS[injection], MAX_STEPS, MAX_CROSS, path)
        n = path_chunk(states[i], g.rays, g.disks, walk, slab)
        out.append(path[:n].copy())
    return out
