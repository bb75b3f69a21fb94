"""Transport observables: transmission through slabs, spreading in periodic boxes, step
lengths and trajectories (paper §II, §IV; Figs. 2, 3b, 9-16).

Why this module exists: it is the public face of the ray kernels.  It validates input,
splits the rays into fixed chunks that each own a random stream (so a seed fixes the
result whatever the number of threads), runs the chunks on threads over the ``nogil``
kernels of :mod:`levyglass.transport.kernels`, reduces the per-chunk tallies in chunk
order, and wraps them in mergeable result objects with xarray round trips.

Conventions: lengths and times in units of r_min (speed 1, so time = path length).
Injection (``transmit``): at x = 0, y uniform in [0, ly); by default the first direction
is **uniform in angle over the inward half plane** ("isotropic"); "lambertian"
(cosine-weighted) and "normal" (along +x) are options.  Histograms are int64 on
log-spaced bins with explicit underflow and overflow counts.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import weakref
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .._validation import check_choice, check_int, check_real
from ..rng import resolve_seed, stream_states
from . import kernels as K

__all__ = ["transmit", "Transmission", "spread", "Spread", "steps", "StepLengths",
           "trajectories", "INJECTIONS", "RAY_CHUNK", "WALKER_CHUNK"]

log = logging.getLogger(__name__)

INJECTIONS = {"isotropic": K.INJ_ISOTROPIC, "lambertian": K.INJ_LAMBERTIAN,
              "normal": K.INJ_NORMAL}
#: Rays per chunk (one random stream each); fixed, so results do not depend on threads.
RAY_CHUNK = 1024
#: Walkers per chunk for ``spread``.
WALKER_CHUNK = 1024
#: Default bound on scatterings per ray; a ray that reaches it is reported as lost.
MAX_STEPS = 10**9
#: Bound on disk crossings within one step (a walker stuck in a loop is reported as lost).
MAX_CROSS = 10**7
#: Default log-spaced ranges (decades) and bins per decade.
TIME_RANGE = (-2.0, 10.0)
STEP_RANGE = (-4.0, 6.0)
BINS_PER_DECADE = 10
_NOREC = np.empty((0, 2), dtype=np.float64)


def _version() -> str:
    from .. import __version__

    return __version__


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
        return np.logspace(lo, hi, n + 1)
    try:
        e = np.asarray(bins, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an int or a sequence of bin edges, got {bins!r}") from None
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or e[0] <= 0 or np.any(np.diff(e) <= 0):
        raise ValueError(f"{name} must be an int (bins per decade) or >= 2 positive, strictly "
                         "increasing, log-spaced edges")
    le = np.log(e)
    d = np.diff(le)
    if not np.allclose(d, d[0], rtol=1e-6, atol=0):
        raise ValueError(f"{name} edges must be log-spaced (equal ratios)")
    return e


def _check_memory(name, value, estimate, what):
    from ..geometry.budget import check_budget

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
        width = K.C_NCOUNT + K.F_NSUM + nb_l + n_times * (100 + 10)
        est = _chunk_bytes(n, WALKER_CHUNK, width)
    else:
        est = _chunk_bytes(n, RAY_CHUNK, K.C_NCOUNT + K.F_NSUM + 2 * nb_t + nb_l + 8)
    what = f"the tallies of {n} {'walkers' if walkers else 'rays'}"
    _check_memory(name or ("n_walkers" if walkers else "n_rays"), n, est, what)


def _bin_params(edges):
    lo = float(np.log(edges[0]))
    nb = edges.size - 1
    inv = nb / (float(np.log(edges[-1])) - lo)
    return lo, inv, nb


def _run(fn, n_chunks, workers, sizes=None, desc=None):
    """Call ``fn(i)`` for every chunk on ``workers`` threads, this one included (fn
    releases the GIL); chunks are handed out one at a time, in order.  The kernel is
    compiled (or loaded) once: numba serialises compilation.  With ``desc``, a progress bar
    (tqdm, on a terminal only) counts ``sizes[i]`` rays or walkers as chunk i ends."""
    if desc is not None:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(np.sum(sizes)), desc=desc, unit="ray" if desc == "rays" else "walker",
                   unit_scale=True, disable=None, mininterval=1.0)
        inner = fn

        def fn(i):
            inner(i)
            bar.update(int(sizes[i]))  # tqdm serialises updates with its own lock

        try:
            _run(fn, n_chunks, workers)
        finally:
            bar.close()
        return
    if workers <= 1 or n_chunks <= 1:
        for i in range(n_chunks):
            fn(i)
        return
    nxt = itertools.count()  # next() is atomic under the GIL

    def work():
        while True:
            i = next(nxt)
            if i >= n_chunks:
                return
            fn(i)

    nthreads = min(workers, n_chunks)
    with ThreadPoolExecutor(max_workers=nthreads - 1) as ex:
        futs = [ex.submit(work) for _ in range(nthreads - 1)]
        work()
        for f in futs:
            f.result()


def _rows(nch, width, dtype):
    """Zeroed per-chunk tally rows, each padded to whole 64-byte lines plus one spare line,
    so that chunks running on different threads never share a cache line."""
    pad = (width + 7) // 8 * 8 + 8
    return np.zeros((nch, pad), dtype=dtype)[:, :width]


#: Cell size of the grid the ray kernels walk (units of r_min).  Wider than the index's
#: default (2): the per-cell disk tables are contiguous, so a few more candidates a cell
#: cost less than the extra cells and the larger memory footprint of a finer grid.
TRANSPORT_CELL = 3.0

_GRIDS = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class _Grid:
    """What the ray kernels walk: the grid of a boundary-cell index (built with target
    cell ``cell``, ``None`` for the packing's own), its per-cell disk table ``E``
    (:func:`kernels.cell_table`) and CSR ``start`` (int32 when it fits), and for periodic
    boxes the index's ``items`` and ``cover`` (to draw starting points; empty for slabs,
    whose own index arrays are then not kept)."""

    nx: int
    ny: int
    cx: float
    cy: float
    lx: float
    ly: float
    cell: float | None
    E: np.ndarray
    start: np.ndarray
    items: np.ndarray
    cover: np.ndarray


_NOINT = np.empty(0, dtype=np.int32)


def _grid(packing) -> _Grid:
    """The ray kernels' grid for ``packing`` (built once per packing index): the packing's
    own index, or one with cells of :data:`TRANSPORT_CELL` when that is coarser and the
    periods allow it (see :func:`_check_periods`)."""
    from ..geometry.index import build_index, default_cell

    base = packing.index
    g = _GRIDS.get(base)
    if g is not None:
        return g
    ix = base
    used = None
    cell = max(TRANSPORT_CELL, default_cell(packing.lx, packing.ly))
    if packing.n and cell > 1.0001 * max(base.cx, base.cy):
        need = 2.0 * float(packing.r.max()) + 2.0 * math.sqrt(2.0) * cell * 1.01
        if packing.ly > need and (not packing.periodic_x or packing.lx > need):
            ix = build_index(packing.x, packing.y, packing.r, packing.lx, packing.ly,
                             packing.periodic_x, cell=cell)
            used = cell
    E = K.cell_table(K.disk_table(packing), ix.start, ix.items, ix.nx, ix.ny, ix.cx, ix.cy,
                     ix.lx, ix.ly, ix.periodic_x)
    start = ix.start
    if start[-1] < 2**31 - 1:
        start = start.astype(np.int32)
    items, cover = (ix.items, ix.cover) if ix.periodic_x else (_NOINT, _NOINT)
    g = _Grid(nx=ix.nx, ny=ix.ny, cx=ix.cx, cy=ix.cy, lx=ix.lx, ly=ix.ly, cell=used, E=E,
              start=start, items=items, cover=cover)
    _GRIDS[base] = g
    return g


def _chunks(n, size):
    nch = (n + size - 1) // size
    sizes = np.full(nch, size, dtype=np.int64)
    sizes[-1] = n - size * (nch - 1)
    return sizes


def _check_packing(packing, boundary, what):
    from ..geometry.packing import Packing

    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a levyglass Packing, got {type(packing).__name__}")
    if packing.boundary != boundary:
        need = "a slab (boundary='slab')" if boundary == "slab" else "a periodic box (boundary='periodic')"
        raise ValueError(f"packing: {what} needs {need}, got boundary={packing.boundary!r}")
    _check_periods(packing)


def _check_periods(packing):
    """The kernels take, for a listed disk, the periodic image nearest to the cell; that is
    the right one when every period exceeds 2 r_max plus two cell diagonals."""
    if packing.n == 0:
        return
    ix = packing.index
    need = 2.0 * float(packing.r.max()) + 2.0 * math.hypot(ix.cx, ix.cy)
    periods = [("ly", packing.ly)] + ([("lx", packing.lx)] if packing.periodic_x else [])
    for name, per in periods:
        if per <= need:
            raise ValueError(f"packing: the period {name} = {per:g} must exceed 2 r_max + 2 cell "
                             f"diagonals = {need:g} for transport (periodic images)")


def _json(obj):
    from .._json import json_default_str

    return json.dumps(obj, sort_keys=True, default=json_default_str)


#: parameters that may differ between runs that are merged: the stream key, and the packing
#: sample (merging samples of one set of packing parameters is the disorder average)
_MERGE_FREE = ("key", "packing_seed", "n_disks")


def _merge_params(a: dict, b: dict, what: str) -> dict:
    pa = {k: v for k, v in a.items() if k not in _MERGE_FREE}
    pb = {k: v for k, v in b.items() if k not in _MERGE_FREE}
    if _json(pa) != _json(pb):
        diff = sorted(k for k in set(pa) | set(pb) if _json(pa.get(k)) != _json(pb.get(k)))
        raise ValueError(f"cannot merge {what} with different configurations ({', '.join(diff)})")
    out = dict(a)
    if _json(a.get("packing_seed")) != _json(b.get("packing_seed")):
        seeds = []
        for v in (a.get("packing_seed"), b.get("packing_seed")):
            seeds.extend(v if isinstance(v, list) else [v])
        out["packing_seed"] = seeds
        out.pop("n_disks", None)
    return out


# ============================================================================ step lengths
@dataclass(eq=False)
class StepLengths:
    """Histogram of the actual step lengths l = s + s̄ between consecutive scatterings
    (paper Fig. ps_3lambda).

    Attributes
    ----------
    edges : ndarray, shape (nb + 1,)
        Log-spaced bin edges (units of r_min).
    counts : ndarray of int64, shape (nb,)
    underflow, overflow : int
        Steps shorter than ``edges[0]`` / longer than ``edges[-1]``.
    n : int
        Number of steps tallied (including under/overflow).
    total, total2 : float
        Sum of l and of l^2 over the steps (exact mean, not binned).
    seed : int or None
        The root seed of the run (set by :func:`steps`; ``None`` after a merge of runs
        with different seeds).
    """

    edges: np.ndarray
    counts: np.ndarray
    underflow: int = 0
    overflow: int = 0
    n: int = 0
    total: float = 0.0
    total2: float = 0.0
    seed: int | None = None

    @property
    def density(self) -> np.ndarray:
        """p_s(l): counts / (n * bin width), normalised over all steps (shape (nb,))."""
        w = np.diff(self.edges)
        return self.counts / (max(self.n, 1) * w)

    @property
    def centers(self) -> np.ndarray:
        """Geometric bin centres, shape (nb,)."""
        return np.sqrt(self.edges[1:] * self.edges[:-1])

    @property
    def mean(self) -> float:
        """Mean step length <l> (nan if no step)."""
        return self.total / self.n if self.n else float("nan")

    @property
    def mean_error(self) -> float:
        """Standard error of :attr:`mean`."""
        if self.n < 2:
            return float("nan")
        var = (self.total2 - self.n * self.mean ** 2) / (self.n - 1)
        return math.sqrt(max(var, 0.0) / self.n)

    @classmethod
    def _from_full(cls, edges, full, n, total, total2):
        return cls(edges=edges, counts=full[1:-1].copy(), underflow=int(full[0]),
                   overflow=int(full[-1]), n=int(n), total=float(total), total2=float(total2))

    def merge(self, other: "StepLengths") -> "StepLengths":
        if not np.array_equal(self.edges, other.edges):
            raise ValueError("cannot merge step histograms with different edges")
        return StepLengths(self.edges, self.counts + other.counts, self.underflow + other.underflow,
                           self.overflow + other.overflow, self.n + other.n,
                           self.total + other.total, self.total2 + other.total2,
                           seed=self.seed if self.seed == other.seed else None)


# ============================================================================ transmission
@dataclass(eq=False)
class Transmission:
    """Tallies of a transmission run through a slab (paper §IV.A-B).

    Attributes
    ----------
    n_rays, transmitted, reflected, lost : int
        Rays injected; rays that reached x = lx; that came back to x = 0; that hit
        ``max_steps`` (or the crossing bound) and count as neither.
    scatterings : int
        Scattering events over all rays (int64).
    crossings : int
        Disk crossings over all rays.
    time_edges : ndarray, shape (nt + 1,)
        Log-spaced exit-time bins (time = path length, units of r_min).
    time_hist_transmitted, time_hist_reflected : ndarray of int64, shape (nt,)
    time_underflow, time_overflow : ndarray of int64, shape (2,)
        (transmitted, reflected) exit times below / above the bins.
    time_sum_transmitted, time_sum_reflected : float
        Sums of exit times (mean exit times without binning).
    step_edges : ndarray, shape (nl + 1,)
    step_hist : ndarray of int64, shape (nl,)
        Step lengths l between consecutive scatterings (the injection step and steps ending
        at a wall are not complete steps and are left out).
    step_underflow, step_overflow, step_count : int
    step_sum, step_sum2 : float
    mfp : float
    seed : int or tuple of int
        Root seed (a tuple after :meth:`merge`).
    params : dict
        Resolved configuration (injection, bounds, key, packing parameters).
    """

    n_rays: int
    transmitted: int
    reflected: int
    lost: int
    scatterings: int
    crossings: int
    time_edges: np.ndarray
    time_hist_transmitted: np.ndarray
    time_hist_reflected: np.ndarray
    time_underflow: np.ndarray
    time_overflow: np.ndarray
    time_sum_transmitted: float
    time_sum_reflected: float
    step_edges: np.ndarray
    step_hist: np.ndarray
    step_underflow: int
    step_overflow: int
    step_count: int
    step_sum: float
    step_sum2: float
    mfp: float
    seed: object
    params: dict = field(default_factory=dict)
    paths: list = field(default_factory=list)

    @property
    def transmission(self) -> float:
        """T = transmitted / n_rays."""
        return self.transmitted / self.n_rays

    @property
    def reflection(self) -> float:
        """R = reflected / n_rays."""
        return self.reflected / self.n_rays

    @property
    def transmission_error(self) -> float:
        """Binomial standard error sqrt(T (1 - T) / n_rays)."""
        t = self.transmission
        return math.sqrt(max(t * (1.0 - t), 0.0) / self.n_rays)

    @property
    def steps(self) -> StepLengths:
        """The step-length histogram as :class:`StepLengths`."""
        return StepLengths(self.step_edges, self.step_hist, self.step_underflow,
                           self.step_overflow, self.step_count, self.step_sum, self.step_sum2,
                           seed=self.seed if isinstance(self.seed, int) else None)

    @property
    def time_centers(self) -> np.ndarray:
        return np.sqrt(self.time_edges[1:] * self.time_edges[:-1])

    def __repr__(self) -> str:
        return (f"Transmission(n_rays={self.n_rays}, T={self.transmission:.6g} ± "
                f"{self.transmission_error:.2g}, reflected={self.reflected}, lost={self.lost}, "
                f"scatterings={self.scatterings}, mfp={self.mfp:g})")

    def summary(self) -> dict:
        """JSON-ready scalars."""
        return dict(n_rays=self.n_rays, transmitted=self.transmitted, reflected=self.reflected,
                    lost=self.lost, transmission=self.transmission,
                    transmission_error=self.transmission_error, scatterings=self.scatterings,
                    crossings=self.crossings, mfp=self.mfp, seed=self.seed,
                    mean_step=self.steps.mean,
                    mean_time_transmitted=(self.time_sum_transmitted / self.transmitted
                                           if self.transmitted else None),
                    mean_time_reflected=(self.time_sum_reflected / self.reflected
                                         if self.reflected else None))

    # ------------------------------------------------------------------ merging
    def merge(self, other: "Transmission") -> "Transmission":
        """Combine two runs on the same slab and configuration: counts add exactly."""
        if not isinstance(other, Transmission):
            raise ValueError("can only merge a Transmission with a Transmission")
        if not (np.array_equal(self.time_edges, other.time_edges)
                and np.array_equal(self.step_edges, other.step_edges)):
            raise ValueError("cannot merge transmissions with different bins")
        if self.mfp != other.mfp:
            raise ValueError(f"cannot merge transmissions with different mfp ({self.mfp} vs {other.mfp})")
        params = _merge_params(self.params, other.params, "transmissions")
        sa = self.seed if isinstance(self.seed, tuple) else (self.seed,)
        sb = other.seed if isinstance(other.seed, tuple) else (other.seed,)
        return Transmission(
            n_rays=self.n_rays + other.n_rays, transmitted=self.transmitted + other.transmitted,
            reflected=self.reflected + other.reflected, lost=self.lost + other.lost,
            scatterings=self.scatterings + other.scatterings,
            crossings=self.crossings + other.crossings, time_edges=self.time_edges,
            time_hist_transmitted=self.time_hist_transmitted + other.time_hist_transmitted,
            time_hist_reflected=self.time_hist_reflected + other.time_hist_reflected,
            time_underflow=self.time_underflow + other.time_underflow,
            time_overflow=self.time_overflow + other.time_overflow,
            time_sum_transmitted=self.time_sum_transmitted + other.time_sum_transmitted,
            time_sum_reflected=self.time_sum_reflected + other.time_sum_reflected,
            step_edges=self.step_edges, step_hist=self.step_hist + other.step_hist,
            step_underflow=self.step_underflow + other.step_underflow,
            step_overflow=self.step_overflow + other.step_overflow,
            step_count=self.step_count + other.step_count,
            step_sum=self.step_sum + other.step_sum, step_sum2=self.step_sum2 + other.step_sum2,
            mfp=self.mfp, seed=sa + sb, params=params)

    # ------------------------------------------------------------------ xarray
    _SCALARS = ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
                "step_underflow", "step_overflow", "step_count")
    _FLOATS = ("time_sum_transmitted", "time_sum_reflected", "step_sum", "step_sum2", "mfp")

    def to_dataset(self):
        """An ``xarray.Dataset`` with dims ``t_bin``, ``t_edge``, ``l_bin``, ``l_edge``,
        ``side`` (transmitted, reflected); attrs hold the configuration, seed and version."""
        import xarray as xr

        ds = xr.Dataset(
            {
                "time_edges": ("t_edge", self.time_edges),
                "time_hist_transmitted": ("t_bin", self.time_hist_transmitted),
                "time_hist_reflected": ("t_bin", self.time_hist_reflected),
                "time_underflow": ("side", self.time_underflow),
                "time_overflow": ("side", self.time_overflow),
                "step_edges": ("l_edge", self.step_edges),
                "step_hist": ("l_bin", self.step_hist),
            },
            coords={"t_bin": np.sqrt(self.time_edges[1:] * self.time_edges[:-1]),
                    "l_bin": np.sqrt(self.step_edges[1:] * self.step_edges[:-1]),
                    "side": ["transmitted", "reflected"]},
        )
        for k in self._SCALARS:
            ds.attrs[k] = int(getattr(self, k))
        for k in self._FLOATS:
            ds.attrs[k] = float(getattr(self, k))
        ds.attrs["transmission"] = self.transmission
        ds.attrs["transmission_error"] = self.transmission_error
        ds.attrs["seed"] = _json(self.seed)
        ds.attrs["params"] = _json(self.params)
        ds.attrs["kind"] = "levyglass-transmission"
        ds.attrs["levyglass_version"] = _version()
        return ds

    @classmethod
    def from_dataset(cls, ds) -> "Transmission":
        """Inverse of :meth:`to_dataset`."""
        if ds.attrs.get("kind") != "levyglass-transmission":
            raise ValueError("dataset is not a levyglass transmission (attrs['kind'])")
        seed = json.loads(ds.attrs["seed"])
        if isinstance(seed, list):
            seed = tuple(seed)
        kw = {k: int(ds.attrs[k]) for k in cls._SCALARS}
        kw.update({k: float(ds.attrs[k]) for k in cls._FLOATS})
        return cls(time_edges=np.asarray(ds["time_edges"].values, dtype=np.float64),
                   time_hist_transmitted=np.asarray(ds["time_hist_transmitted"].values, dtype=np.int64),
                   time_hist_reflected=np.asarray(ds["time_hist_reflected"].values, dtype=np.int64),
                   time_underflow=np.asarray(ds["time_underflow"].values, dtype=np.int64),
                   time_overflow=np.asarray(ds["time_overflow"].values, dtype=np.int64),
                   step_edges=np.asarray(ds["step_edges"].values, dtype=np.float64),
                   step_hist=np.asarray(ds["step_hist"].values, dtype=np.int64),
                   seed=seed, params=json.loads(ds.attrs["params"]), **kw)


def _packing_params(packing):
    return dict(packing=dict(packing.params), packing_seed=packing.seed, n_disks=packing.n,
                lx=packing.lx, ly=packing.ly, boundary=packing.boundary)


def transmit(packing, n_rays, *, mfp=1.0, seed=None, workers=None, injection="isotropic",
             max_steps=MAX_STEPS, time_bins=None, step_bins=None, record=0,
             key="transmit", progress=False) -> Transmission:
    """Send ``n_rays`` rays through a slab and tally where and when they leave (paper §IV).

    A ray enters at x = 0 with y uniform in [0, ly) and a first direction set by
    ``injection``; each step draws s ~ Exp(mean ``mfp``), moves straight consuming s only
    in the turbid region (disks are crossed ballistically, l = s + s̄), then scatters
    isotropically.  It is transmitted at x = lx, reflected at x = 0 (exact crossing);
    periodic in y.

    Parameters
    ----------
    packing : Packing
        A slab (``boundary="slab"``).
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
        First direction: uniform in angle over the inward half plane (default),
        cosine-weighted, or along +x.
    max_steps : int
        Scatterings after which a ray is abandoned and counted in ``lost`` (a warning is
        logged).
    time_bins, step_bins : int or array_like, optional
        Bins per decade on the default ranges (times 1e-2..1e10, steps 1e-4..1e6) or
        explicit log-spaced edges.
    record : int
        Also record the full paths of the first ``record`` rays (``result.paths``, list of
        (k, 2) arrays; at most ``max_points`` = 100000 points each).
    key : str or tuple
        Stream key: runs with the same seed and different keys are independent.
    progress : bool
        Show a progress bar with an ETA (tqdm, on a terminal only); the result is the same.

    Returns
    -------
    Transmission
    """
    _check_packing(packing, "slab", "transmit")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    injection = check_choice("injection", injection, tuple(INJECTIONS))
    max_steps = check_int("max_steps", max_steps, lo=1, hi=2**62)
    record = check_int("record", record, lo=0)
    workers = _workers(workers)
    tedges = _log_edges("time_bins", time_bins, TIME_RANGE)
    ledges = _log_edges("step_bins", step_bins, STEP_RANGE)
    _check_memory("n_rays", n_rays, _chunk_bytes(n_rays, RAY_CHUNK, K.C_NCOUNT + K.F_NSUM
                                                  + 2 * tedges.size + ledges.size + 8),
                  f"the tallies of {n_rays} rays")
    seed = resolve_seed(seed)
    g = _grid(packing)
    E = g.E
    tlo, tinv, tnb = _bin_params(tedges)
    llo, linv, lnb = _bin_params(ledges)
    sizes = _chunks(n_rays, RAY_CHUNK)
    nch = sizes.size
    states = stream_states(seed, key, nch)
    counts = _rows(nch, K.C_NCOUNT, np.int64)
    fsums = _rows(nch, K.F_NSUM, np.float64)
    th_t = _rows(nch, tnb + 2, np.int64)
    th_r = _rows(nch, tnb + 2, np.int64)
    lh = _rows(nch, lnb + 2, np.int64)
    inj = INJECTIONS[injection]

    def fn(i):
        K.transmit_chunk(states[i], int(sizes[i]), E, g.start,
                         g.nx, g.ny, g.cx, g.cy, g.lx, g.ly, mfp, inj, max_steps,
                         MAX_CROSS, tlo, tinv, tnb, tedges, llo, linv, lnb, ledges,
                         counts[i], fsums[i],
                         th_t[i], th_r[i], lh[i], _NOREC)

    _run(fn, nch, workers, sizes, "rays" if progress else None)
    c = counts.sum(axis=0)
    f = np.zeros(K.F_NSUM)
    for i in range(nch):  # fixed order
        f += fsums[i]
    tt = th_t.sum(axis=0)
    tr = th_r.sum(axis=0)
    lt = lh.sum(axis=0)
    params = dict(injection=injection, max_steps=max_steps, max_cross=MAX_CROSS, key=key,
                  chunk=RAY_CHUNK, **_packing_params(packing))
    res = Transmission(
        n_rays=n_rays, transmitted=int(c[K.C_TRANSMITTED]), reflected=int(c[K.C_REFLECTED]),
        lost=int(c[K.C_LOST]), scatterings=int(c[K.C_SCATTER]), crossings=int(c[K.C_CROSS]),
        time_edges=tedges, time_hist_transmitted=tt[1:-1].copy(),
        time_hist_reflected=tr[1:-1].copy(),
        time_underflow=np.array([tt[0], tr[0]], dtype=np.int64),
        time_overflow=np.array([tt[-1], tr[-1]], dtype=np.int64),
        time_sum_transmitted=float(f[K.F_TIME_T]), time_sum_reflected=float(f[K.F_TIME_R]),
        step_edges=ledges, step_hist=lt[1:-1].copy(), step_underflow=int(lt[0]),
        step_overflow=int(lt[-1]), step_count=int(c[K.C_STEPS]),
        step_sum=float(f[K.F_STEP_SUM]), step_sum2=float(f[K.F_STEP_SUM2]),
        mfp=mfp, seed=seed, params=params)
    if res.lost:
        log.warning("transmit: %d of %d rays lost (max_steps=%d or stuck); they count as "
                    "neither transmitted nor reflected", res.lost, n_rays, max_steps)
    if record:
        res.paths = trajectories(packing, min(record, n_rays), mfp=mfp, seed=seed,
                                 injection=injection, key=(key, "paths"))
    return res


# ============================================================================ spreading
@dataclass(eq=False)
class Spread:
    """Displacements of walkers in a periodic box at fixed times (paper §IV.B, eq. prt_scaling).

    Attributes
    ----------
    times : ndarray, shape (nt,)
        Sampling times (= path length, units of r_min).
    n_walkers, lost, scatterings : int
    samples : ndarray of int64, shape (nt,)
        Walkers sampled at each time (n_walkers unless some were lost).
    sum_r2, sum_r4 : ndarray of float64, shape (nt,)
        Sums of r^2 and r^4 over walkers (r = |unwrapped displacement|).
    r_edges : ndarray, shape (nr + 1,)
    p_rt : ndarray of int64, shape (nt, nr)
        Counts of r in each bin (last bin closed); ``r_dropped`` samples fell outside.
    mfp, seed, params
    """

    times: np.ndarray
    n_walkers: int
    lost: int
    scatterings: int
    samples: np.ndarray
    sum_r2: np.ndarray
    sum_r4: np.ndarray
    r_edges: np.ndarray
    p_rt: np.ndarray
    r_dropped: int
    mfp: float
    seed: object
    params: dict = field(default_factory=dict)

    @property
    def msd(self) -> np.ndarray:
        """Mean square displacement <r^2>(t), shape (nt,)."""
        return self.sum_r2 / np.maximum(self.samples, 1)

    @property
    def msd_error(self) -> np.ndarray:
        """Standard error of :attr:`msd` over walkers, shape (nt,)."""
        n = self.samples.astype(np.float64)
        m = self.msd
        var = (self.sum_r4 - n * m * m) / np.maximum(n - 1, 1)
        return np.sqrt(np.maximum(var, 0.0) / np.maximum(n, 1))

    @property
    def density(self) -> np.ndarray:
        """P(r, t) normalised per time over the radial bin widths, shape (nt, nr):
        the probability density of r = |displacement| (integrates to 1 over r)."""
        w = np.diff(self.r_edges)
        return self.p_rt / (np.maximum(self.samples, 1)[:, None] * w[None, :])

    def __repr__(self) -> str:
        return (f"Spread(n_walkers={self.n_walkers}, times={self.times.size}, lost={self.lost}, "
                f"mfp={self.mfp:g})")

    def merge(self, other: "Spread") -> "Spread":
        """Combine two runs with the same times, bins and configuration (counts add)."""
        if not (np.array_equal(self.times, other.times) and np.array_equal(self.r_edges, other.r_edges)):
            raise ValueError("cannot merge spreads with different times or r bins")
        if self.mfp != other.mfp:
            raise ValueError("cannot merge spreads with different mfp")
        params = _merge_params(self.params, other.params, "spreads")
        sa = self.seed if isinstance(self.seed, tuple) else (self.seed,)
        sb = other.seed if isinstance(other.seed, tuple) else (other.seed,)
        return Spread(self.times, self.n_walkers + other.n_walkers, self.lost + other.lost,
                      self.scatterings + other.scatterings, self.samples + other.samples,
                      self.sum_r2 + other.sum_r2, self.sum_r4 + other.sum_r4, self.r_edges,
                      self.p_rt + other.p_rt, self.r_dropped + other.r_dropped, self.mfp,
                      sa + sb, params)

    def to_dataset(self):
        """``xarray.Dataset`` with dims ``time``, ``r_bin``, ``r_edge``."""
        import xarray as xr

        ds = xr.Dataset(
            {"samples": ("time", self.samples), "sum_r2": ("time", self.sum_r2),
             "sum_r4": ("time", self.sum_r4), "msd": ("time", self.msd),
             "msd_error": ("time", self.msd_error), "r_edges": ("r_edge", self.r_edges),
             "p_rt": (("time", "r_bin"), self.p_rt)},
            coords={"time": self.times, "r_bin": 0.5 * (self.r_edges[1:] + self.r_edges[:-1])},
        )
        for k in ("n_walkers", "lost", "scatterings", "r_dropped"):
            ds.attrs[k] = int(getattr(self, k))
        ds.attrs["mfp"] = self.mfp
        ds.attrs["seed"] = _json(self.seed)
        ds.attrs["params"] = _json(self.params)
        ds.attrs["kind"] = "levyglass-spread"
        ds.attrs["levyglass_version"] = _version()
        return ds

    @classmethod
    def from_dataset(cls, ds) -> "Spread":
        if ds.attrs.get("kind") != "levyglass-spread":
            raise ValueError("dataset is not a levyglass spread (attrs['kind'])")
        seed = json.loads(ds.attrs["seed"])
        if isinstance(seed, list):
            seed = tuple(seed)
        return cls(times=np.asarray(ds["time"].values, dtype=np.float64),
                   n_walkers=int(ds.attrs["n_walkers"]), lost=int(ds.attrs["lost"]),
                   scatterings=int(ds.attrs["scatterings"]),
                   samples=np.asarray(ds["samples"].values, dtype=np.int64),
                   sum_r2=np.asarray(ds["sum_r2"].values, dtype=np.float64),
                   sum_r4=np.asarray(ds["sum_r4"].values, dtype=np.float64),
                   r_edges=np.asarray(ds["r_edges"].values, dtype=np.float64),
                   p_rt=np.asarray(ds["p_rt"].values, dtype=np.int64),
                   r_dropped=int(ds.attrs["r_dropped"]), mfp=float(ds.attrs["mfp"]), seed=seed,
                   params=json.loads(ds.attrs["params"]))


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
        return np.concatenate([[0.0], np.logspace(-3, np.log10(hi), n)])
    try:
        e = np.asarray(r_bins, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"r_bins must be an int or a sequence of bin edges, got {r_bins!r}") from None
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or e[0] < 0 or np.any(np.diff(e) <= 0):
        raise ValueError("r_bins must be an int or >= 2 non-negative, strictly increasing edges")
    return e


def _walk(packing, n_walkers, times, mfp, seed, workers, r_edges, max_steps, key, step_edges,
          progress=False, name="n_walkers"):
    _check_memory(name, n_walkers,
                  _chunk_bytes(n_walkers, WALKER_CHUNK, K.C_NCOUNT + K.F_NSUM + step_edges.size
                               + times.size * (r_edges.size + 10)),
                  f"the tallies of {n_walkers} walkers at {times.size} times")
    g = _grid(packing)
    E = g.E
    llo, linv, lnb = _bin_params(step_edges)
    sizes = _chunks(n_walkers, WALKER_CHUNK)
    nch = sizes.size
    states = stream_states(seed, key, nch)
    nt_ = times.size
    nrb = r_edges.size - 1
    counts = _rows(nch, K.C_NCOUNT, np.int64)
    fsums = _rows(nch, K.F_NSUM, np.float64)
    samples = _rows(nch, nt_, np.int64)
    m2 = _rows(nch, nt_, np.float64)
    m4 = _rows(nch, nt_, np.float64)
    prt = np.zeros((nch, nt_, nrb + 8), dtype=np.int64)[:, :, :nrb]
    lh = _rows(nch, lnb + 2, np.int64)

    def fn(i):
        K.spread_chunk(states[i], int(sizes[i]), E, packing.x, packing.y, packing.r, g.start,
                       g.items, g.cover, g.nx, g.ny, g.cx, g.cy, g.lx, g.ly, mfp,
                       max_steps, MAX_CROSS, times, r_edges, counts[i], samples[i], m2[i], m4[i],
                       prt[i], llo, linv, lnb, step_edges, lh[i], fsums[i], _NOREC)

    _run(fn, nch, workers, sizes, "walkers" if progress else None)
    s2 = np.zeros(nt_)
    s4 = np.zeros(nt_)
    f = np.zeros(K.F_NSUM)
    for i in range(nch):  # fixed order
        s2 += m2[i]
        s4 += m4[i]
        f += fsums[i]
    return (counts.sum(axis=0), samples.sum(axis=0), s2, s4, prt.sum(axis=0), lh.sum(axis=0), f)


def spread(packing, n_walkers, times, *, mfp=1.0, seed=None, workers=None, r_bins=None,
           max_steps=MAX_STEPS, key="spread", progress=False) -> Spread:
    """Mean square displacement and P(r, t) of walkers in a periodic box (paper §IV.B).

    Walkers start uniformly in the turbid region with an isotropic direction and follow the
    transmission dynamics; their unwrapped displacement r is sampled at each of ``times``,
    mid-flight included (a step is one straight segment, also across disks).

    Parameters
    ----------
    packing : Packing
        A periodic box (``boundary="periodic"``).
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
    _check_packing(packing, "periodic", "spread")
    n_walkers = check_int("n_walkers", n_walkers, lo=1)
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    times = _check_times(times)
    max_steps = check_int("max_steps", max_steps, lo=1, hi=2**62)
    workers = _workers(workers)
    if packing.turbid_fraction <= 0:
        raise ValueError("packing: no turbid region to start walkers in")
    r_edges = _r_edges(r_bins, float(times[-1]))
    seed = resolve_seed(seed)
    c, samples, s2, s4, prt, _, _ = _walk(packing, n_walkers, times, mfp, seed, workers, r_edges,
                                          max_steps, key, _log_edges("step_bins", None, STEP_RANGE),
                                          progress)
    params = dict(max_steps=max_steps, max_cross=MAX_CROSS, key=key, chunk=WALKER_CHUNK,
                  **_packing_params(packing))
    res = Spread(times=times, n_walkers=n_walkers, lost=int(c[K.C_LOST]),
                 scatterings=int(c[K.C_SCATTER]), samples=samples, sum_r2=s2, sum_r4=s4,
                 r_edges=r_edges, p_rt=prt, r_dropped=int(c[K.C_RDROP]), mfp=mfp, seed=seed,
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
    bins : int or array_like, optional
        Bins per decade on 1e-4..1e6 or explicit log-spaced edges.

    Returns
    -------
    StepLengths
    """
    from ..geometry.packing import Packing

    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a levyglass Packing, got {type(packing).__name__}")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    _check_periods(packing)
    if packing.boundary == "slab":
        t = transmit(packing, n_rays, mfp=mfp, seed=seed, workers=workers, injection=injection,
                     step_bins=bins, key=key)
        return t.steps
    duration = 1000.0 * mfp if duration is None else check_real("duration", duration, lo=0.0,
                                                                   lo_open=True)
    ledges = _log_edges("bins", bins, STEP_RANGE)
    seed = resolve_seed(seed)
    c, _, _, _, _, lh, f = _walk(packing, n_rays, np.array([duration]), mfp, seed,
                                 _workers(workers), np.array([0.0, duration * 2]), MAX_STEPS,
                                 key, ledges, name="n_rays")
    st = StepLengths._from_full(ledges, lh, c[K.C_STEPS], f[K.F_STEP_SUM], f[K.F_STEP_SUM2])
    st.seed = seed
    return st


# ============================================================================ trajectories
def trajectories(packing, n_rays, *, mfp=1.0, seed=None, max_points=100_000,
                 injection="isotropic", key="trajectories"):
    """Paths of a few rays (slab: injected at x = 0 until they leave) or walkers (periodic:
    from the turbid region until ``max_points``), like paper Fig. 3b.

    Returns
    -------
    list of ndarray, each (k, 2)
        Unwrapped points: start, every disk entry and exit, every scattering, the exit.
        A path is cut at ``max_points`` points.
    """
    from ..geometry.packing import Packing

    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a levyglass Packing, got {type(packing).__name__}")
    n_rays = check_int("n_rays", n_rays, lo=1)
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    max_points = check_int("max_points", max_points, lo=2)
    _check_periods(packing)
    injection = check_choice("injection", injection, tuple(INJECTIONS))
    _check_memory("max_points", max_points, 16.0 * max_points * 2,
                  f"a path buffer of {max_points} points")
    _check_memory("n_rays", n_rays, 200.0 * n_rays, f"the states and lists of {n_rays} paths")
    seed = resolve_seed(seed)
    g = _grid(packing)
    E = g.E
    states = stream_states(seed, key, n_rays)
    out = []
    for i in range(n_rays):
        rec = np.empty((max_points, 2), dtype=np.float64)
        n = K.path_chunk(states[i], E, packing.x, packing.y, packing.r, g.start, g.items,
                         g.cover, g.nx, g.ny, g.cx, g.cy, g.lx, g.ly,
                         packing.boundary == "slab", mfp, INJECTIONS[injection], MAX_CROSS, rec)
        out.append(rec[:n].copy())
    return out
