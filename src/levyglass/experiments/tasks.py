"""Tasks: the independent units of work a sweep is made of, and how each kind runs.

Why this module exists: the paper's study is thousands of independent runs (one packing
sample x one batch of rays or walkers).  A :class:`Task` names one of them with a stable,
human-readable key; this module says how the key is formed, which seeds the key gives,
and which function computes each kind of task on a Dask worker.

Seeds
-----
Nothing in a task depends on which worker runs it or when:

* the task seed is ``SeedSequence(root_seed, spawn_key=key_to_ints(task.key))``
  (:func:`levyglass.rng.derive_seed`);
* a task that needs a packing gets a *packing seed* from a key that leaves out the batch
  index and the transport parameters (``"packing/alpha=1/r_max=50/sample=3"``), so that all
  batches of one sample -- and a ``geometry`` task with the same packing parameters and
  sample -- see exactly the same packing.  The packing seed is written into the task's
  resolved parameters (``params["packing_seed"]``), so a stored result says how to rebuild
  its packing with ``levyglass.pack(**params["pack"], seed=params["packing_seed"])``.

Big data stays put
------------------
Packings are built on the worker from (parameters, seed) and cached per worker process
(:func:`cached_packing`, a small ``functools.lru_cache``), so batches of rays on the same
packing do not repack and a packing never travels through the scheduler.

Threads
-------
Dask workers run one task per thread (``threads_per_worker=1``); inside a task the numba
kernels are run serially: :func:`execute` calls ``numba.set_num_threads(1)`` (numba's
setting is per thread, and Dask does not set ``NUMBA_NUM_THREADS``) and the transport
calls get ``workers=1``.  Parallelism comes from running many tasks at once.

Kinds
-----
``KINDS`` maps a kind name to a function ``fn(params, seed, key) -> xarray.Dataset`` of
mergeable accumulators (counts, sums, sums of squares, histograms in int64/float64).  A
function may instead return ``(Dataset, info)``; ``info`` (e.g. seconds spent packing) goes
to the run log, never into the result.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import itertools
import json
import math
import os
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from ..rng import derive_seed

__all__ = [
    "Task",
    "KINDS",
    "register_kind",
    "format_value",
    "make_key",
    "packing_key",
    "resolve_params",
    "geometry_task",
    "transmit_task",
    "spread_task",
    "tasks_from_config",
    "check_pack",
    "cached_packing",
    "accumulators",
    "as_transport",
    "execute",
]

#: Most tasks one sweep may hold (each is a few hundred bytes in memory, a file on disk
#: and a validation of its parameters; the paper's whole study is about 3,500).  The count
#: is checked from the grid's lengths before any task is made.
MAX_TASKS = 100_000


@dataclass(frozen=True)
class Task:
    """One independent unit of work.

    Attributes
    ----------
    kind : str
        A key of :data:`KINDS` (``"geometry"``, ``"transmit"``, ``"spread"``, or a kind
        added with :func:`register_kind`).
    key : str
        Stable, human-readable and unique within a sweep, e.g.
        ``"transmit/alpha=1/r_max=50/mfp=1/n_rays=10000/sample=3/batch=0"``.  The key fixes
        the task's seed.
    params : dict
        JSON-ready parameters of the kind's function.
    """

    kind: str
    key: str
    params: dict = field(hash=False)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown task kind {self.kind!r}; known: {', '.join(sorted(KINDS))}")
        if not isinstance(self.key, str) or not self.key:
            raise ValueError(f"a task key must be a non-empty string, got {self.key!r}")
        try:
            json.dumps(self.params, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"task {self.key}: params must be JSON-ready ({e})") from None

    def to_dict(self) -> dict:
        """``{"kind", "key", "params"}``, JSON-ready."""
        return {"kind": self.kind, "key": self.key, "params": self.params}

    @classmethod
    def from_dict(cls, d: dict) -> "Task":
        """Inverse of :meth:`to_dict`."""
        return cls(kind=d["kind"], key=d["key"], params=d["params"])


# ---------------------------------------------------------------------------- keys and seeds
def format_value(v) -> str:
    """Format a parameter value for a key: whole floats as ints (``50.0 -> "50"``),
    other floats by ``repr`` (shortest round-trip), lists comma-joined."""
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if not math.isfinite(f):
            raise ValueError(f"parameter values must be finite, got {v!r}")
        return str(int(f)) if f.is_integer() and abs(f) < 2**53 else repr(f)
    if isinstance(v, (list, tuple)):
        return ",".join(format_value(x) for x in v)
    s = str(v)
    if "/" in s or "=" in s:
        raise ValueError(f"string parameter values may not contain '/' or '=', got {s!r}")
    return s


def make_key(kind: str, parts: dict) -> str:
    """``kind/name=value/...`` in the given order of ``parts``."""
    return "/".join([kind] + [f"{k}={format_value(v)}" for k, v in parts.items()])


def _pack_names() -> list[str]:
    """The packing parameters a task may set, in :func:`levyglass.pack`'s order: the fields
    of :class:`~levyglass.geometry.params.PackParams` and the grid's ``cell``."""
    import dataclasses

    from ..geometry.params import PackParams

    return [f.name for f in dataclasses.fields(PackParams)] + ["cell"]


def _ordered_pack(pack: dict) -> dict:
    names = _pack_names()
    unknown = set(pack) - set(names)
    if unknown:
        raise ValueError(f"unknown packing parameter(s) {sorted(unknown)}; known: {names}")
    return {k: pack[k] for k in names if k in pack}


@functools.lru_cache(maxsize=4096)
def _check_pack_json(pack_json: str) -> None:
    from ..geometry.params import PackParams

    pack = json.loads(pack_json)
    missing = [k for k in ("alpha", "r_max") if k not in pack]
    if missing:
        raise ValueError(f"packing parameter(s) {missing} missing; packing parameters: {_pack_names()}")
    PackParams.check(**pack)


def check_pack(pack: dict) -> dict:
    """Check packing parameters as :func:`levyglass.pack` does (types, ranges, unknown
    keys, and that the packing fits in memory: :mod:`levyglass.geometry.budget`), before any
    task runs; returns them in :func:`levyglass.pack`'s order, unchanged."""
    pack = _ordered_pack(pack)
    try:
        key = json.dumps(pack, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"packing parameters must be JSON numbers and strings ({e})") from None
    _check_pack_json(key)
    return pack


def packing_key(pack: dict, sample: int) -> str:
    """The key a packing seed comes from: the packing parameters and the sample index
    (no batch index, no transport parameters)."""
    return make_key("packing", {**_ordered_pack(pack), "sample": int(sample)})


def resolve_params(task: Task, root_seed: int) -> dict:
    """The parameters the task runs with: ``task.params`` plus ``packing_seed`` for kinds
    that build a packing."""
    params = dict(task.params)
    if "pack" in params:
        params["packing_seed"] = derive_seed(root_seed, packing_key(params["pack"], params["sample"]))
    return params


# ---------------------------------------------------------------------------- task builders
def _check_index(name, v):
    from .._validation import check_int

    return check_int(name, v, lo=0)


def geometry_task(pack: dict, *, sample: int) -> Task:
    """Pack one sample and record its statistics (see :func:`run_geometry`)."""
    pack = check_pack(pack)
    params = {"pack": pack, "sample": _check_index("sample", sample)}
    return Task("geometry", make_key("geometry", {**pack, "sample": sample}), params)


def transmit_task(pack: dict, *, mfp: float, n_rays: int, sample: int, batch: int = 0,
                  **options) -> Task:
    """``n_rays`` rays through packing sample ``sample`` (batch ``batch``) at mean free
    path ``mfp``; ``options`` go to :func:`levyglass.transmit` as keywords."""
    from .._validation import check_int, check_real

    pack = check_pack(pack)
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    n_rays = check_int("n_rays", n_rays, lo=1)
    from ..transport.observables import check_run_size

    check_run_size(n_rays)
    opts = dict(sorted(options.items()))
    _check_options("transmit", opts, {"packing", "n_rays", "mfp", "seed", "workers", "key"})
    params = {"pack": pack, "mfp": mfp, "n_rays": n_rays, "options": opts,
              "sample": _check_index("sample", sample), "batch": _check_index("batch", batch)}
    key = make_key("transmit", {**pack, "mfp": mfp, "n_rays": n_rays, **opts,
                                "sample": sample, "batch": batch})
    return Task("transmit", key, params)


def spread_task(pack: dict, *, mfp: float, n_walkers: int, times, sample: int, batch: int = 0,
                **options) -> Task:
    """``n_walkers`` walkers in a periodic packing sample, observed at ``times``."""
    from .._validation import check_int, check_real

    pack = check_pack({**pack, "boundary": "periodic"})
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    n_walkers = check_int("n_walkers", n_walkers, lo=1)
    times = [check_real("times", t, lo=0.0) for t in times]
    if not times:
        raise ValueError("times must list at least one time")
    from ..transport.observables import check_run_size

    check_run_size(n_walkers, walkers=True, n_times=len(times))
    opts = dict(sorted(options.items()))
    _check_options("spread", opts, {"packing", "n_walkers", "times", "mfp", "seed", "workers", "key"})
    params = {"pack": pack, "mfp": mfp, "n_walkers": n_walkers, "times": times, "options": opts,
              "sample": _check_index("sample", sample), "batch": _check_index("batch", batch)}
    th = hashlib.sha256(format_value(times).encode()).hexdigest()[:8]
    key = make_key("spread", {**pack, "mfp": mfp, "n_walkers": n_walkers, "times": f"{len(times)}t-{th}",
                              **opts, "sample": sample, "batch": batch})
    return Task("spread", key, params)


def annealed_task(pack: dict, *, mfp: float, n_rays: int, law_rays: int, sample: int,
                  batch: int = 0) -> Task:
    """The annealed walk beside packing sample ``sample``: ``law_rays`` rays through the
    glass measure its step law (:meth:`StepLaw.measured`), then ``n_rays`` walkers with
    independent steps from it cross a slab of the same thickness
    (:func:`levyglass.annealed`)."""
    from .._validation import check_int, check_real

    pack = check_pack(pack)
    if pack.get("boundary", "slab") != "slab":
        raise ValueError("annealed tasks need a slab (boundary 'slab'): the glass's steps and "
                         "its thickness come from it")
    mfp = check_real("mfp", mfp, lo=0.0, lo_open=True)
    n_rays = check_int("n_rays", n_rays, lo=1)
    law_rays = check_int("law_rays", law_rays, lo=1)
    from ..transport.observables import check_run_size

    check_run_size(n_rays)
    check_run_size(law_rays)
    params = {"pack": pack, "mfp": mfp, "n_rays": n_rays, "law_rays": law_rays,
              "sample": _check_index("sample", sample), "batch": _check_index("batch", batch)}
    key = make_key("annealed", {**pack, "mfp": mfp, "n_rays": n_rays, "law_rays": law_rays,
                                "sample": sample, "batch": batch})
    return Task("annealed", key, params)


def levy_task(*, lx: float, law: str, n_rays: int, alpha: float | None = None, sample: int = 0,
              batch: int = 0) -> Task:
    """A Lévy walk with no glass (:func:`levyglass.annealed` with an analytic law): Pareto
    steps of exponent ``alpha`` (l_min = 1) or exponential steps (mean 1) in a slab of
    thickness ``lx``."""
    from .._validation import check_choice, check_int, check_real

    lx = check_real("lx", lx, lo=0.0, lo_open=True)
    law = check_choice("law", law, ("pareto", "exponential"))
    n_rays = check_int("n_rays", n_rays, lo=1)
    params = {"lx": lx, "law": law, "n_rays": n_rays,
              "sample": _check_index("sample", sample), "batch": _check_index("batch", batch)}
    if law == "pareto":
        params["alpha"] = check_real("alpha", alpha, lo=0.0, lo_open=True)
    key = make_key("levy", {k: v for k, v in params.items()})
    return Task("levy", key, params)


def _check_options(fname: str, options: dict, fixed: set) -> None:
    """Refuse keywords that ``levyglass.<fname>`` does not take (when it is importable)."""
    try:
        import levyglass

        fn = getattr(levyglass, fname)
    except (ImportError, AttributeError):  # transport not built yet: checked when run
        return
    names = set(inspect.signature(fn).parameters) - fixed
    unknown = set(options) - names
    if unknown:
        own = {"transmit": ["mfp", "n_rays"], "spread": ["mfp", "n_walkers", "times"]}[fname]
        raise ValueError(f"unknown option(s) {sorted(unknown)} for {fname} tasks; valid: "
                         f"packing {_pack_names()}, {fname} {own + sorted(names)}")


def _build(gi, builder, pack, kw):
    """Call a task builder; a missing or unexpected keyword is a ValueError naming it."""
    sig = inspect.signature(builder)
    takes_pack = "pack" in sig.parameters
    required = [n for n, q in sig.parameters.items()
                if q.default is q.empty and q.kind in (q.KEYWORD_ONLY, q.POSITIONAL_OR_KEYWORD)
                and n != "pack"]
    missing = [n for n in required if n not in kw]
    if missing:
        raise ValueError(f"group {gi}: {builder.__name__.removesuffix('_task')} tasks need "
                         f"{missing} (in \"grid\" or \"fixed\")")
    if not any(q.kind == q.VAR_KEYWORD for q in sig.parameters.values()):
        extra = sorted(set(kw) - set(sig.parameters))
        if extra:
            raise ValueError(f"group {gi}: unknown parameter(s) {extra}; valid: "
                             f"{sorted(n for n in sig.parameters if n not in ('sample', 'batch'))}")
    return builder(pack, **kw) if takes_pack else builder(**kw)


#: kind -> the function that makes one of its tasks from a sweep group's parameters
_BUILDERS = {"geometry": geometry_task, "transmit": transmit_task, "spread": spread_task}


def tasks_from_config(config: dict) -> list[Task]:
    """Expand a sweep configuration into tasks.

    ``config`` is ``{"groups": [group, ...]}`` (or a single group); each group is ::

        {"kind": "transmit",
         "grid":  {"alpha": [0.5, 1.0], "r_max": [20, 50]},   # every combination
         "fixed": {"rs": 6, "mfp": 1.0, "n_rays": 10000},     # the same for all
         "samples": 4,                                        # packing samples
         "batches": 2}                                        # batches per sample

    Parameters of :func:`levyglass.pack` go to the packing; the others to the kind
    (``mfp``, ``n_rays``, ``n_walkers``, ``times`` and transport options).  Keys must come
    out unique; a repeated key is refused.
    """
    if not isinstance(config, dict):
        raise ValueError("a sweep configuration must be a JSON object")
    groups = config.get("groups", [config] if "kind" in config else None)
    if not groups:
        raise ValueError('a sweep configuration needs "groups": [{"kind": ..., "grid": {...}}, ...]')
    if not isinstance(groups, list):
        raise ValueError('"groups" must be a list of groups [{"kind": ..., "grid": {...}}, ...]')
    tasks: list[Task] = []
    seen: set[str] = set()
    for gi, g in enumerate(groups):
        if not isinstance(g, dict):
            raise ValueError(f"group {gi}: a group is a JSON object, got {type(g).__name__}")
        allowed = {"kind", "grid", "fixed", "samples", "batches"}
        extra = set(g) - allowed
        if extra:
            raise ValueError(f"group {gi}: unknown field(s) {sorted(extra)}; allowed: {sorted(allowed)}")
        kind = g.get("kind")
        if kind not in _BUILDERS:
            raise ValueError(f"group {gi}: unknown kind {kind!r}; known: {sorted(_BUILDERS)}")
        grid = g.get("grid", {}) or {}
        fixed = g.get("fixed", {}) or {}
        for what, d in (("grid", grid), ("fixed", fixed)):
            if not isinstance(d, dict):
                raise ValueError(f"group {gi}: {what!r} must be a JSON object of parameters")
        overlap = set(grid) & set(fixed)
        if overlap:
            raise ValueError(f"group {gi}: {sorted(overlap)} both in grid and fixed")
        for k, v in grid.items():
            if not isinstance(v, list) or not v:
                raise ValueError(f"group {gi}: grid[{k!r}] must be a non-empty list")
        from .._validation import check_int

        samples = check_int("samples", g.get("samples", 1), lo=1)
        batches = check_int("batches", g.get("batches", 1), lo=1)
        if kind == "geometry" and "batches" in g:
            raise ValueError(f"group {gi}: geometry tasks have no batches")
        n_tasks = math.prod(len(v) for v in grid.values()) * samples * (1 if kind == "geometry" else batches)
        if len(tasks) + n_tasks > MAX_TASKS:
            raise ValueError(f"group {gi}: {n_tasks} tasks (grid x samples x batches) is too many; "
                             f"a sweep holds at most {MAX_TASKS} tasks")
        try:
            _expand_group(gi, g, kind, grid, fixed, samples, batches, tasks, seen)
        except ValueError as e:
            msg = str(e)
            raise ValueError(msg if msg.startswith("group ") else f"group {gi}: {msg}") from None
    return tasks


def _expand_group(gi, g, kind, grid, fixed, samples, batches, tasks, seen):
    """Append the tasks of group ``gi`` to ``tasks`` (keys in ``seen`` must not repeat)."""
    names = list(grid)
    pack_names = set(_pack_names())
    builder = _BUILDERS[kind]
    takes_pack = "pack" in inspect.signature(builder).parameters
    for combo in itertools.product(*(grid[k] for k in names)):
        p = {**fixed, **dict(zip(names, combo))}
        for s in range(samples):
            for b in range(batches if kind != "geometry" else 1):
                if not takes_pack:  # a kind without a packing: every parameter is its own
                    t = _build(gi, builder, {}, dict(sample=s, batch=b, **p))
                else:
                    pk = {k: v for k, v in p.items() if k in pack_names}
                    rest = {k: v for k, v in p.items() if k not in pack_names}
                    if kind == "geometry":
                        if rest:
                            raise ValueError(f"group {gi}: geometry takes packing parameters only, "
                                             f"not {sorted(rest)}")
                        t = geometry_task(pk, sample=s)
                    else:
                        t = _build(gi, builder, pk, dict(sample=s, batch=b, **rest))
                if t.key in seen:
                    raise ValueError(f"task key {t.key} occurs twice in the configuration")
                seen.add(t.key)
                tasks.append(t)


# ---------------------------------------------------------------------------- running
def _cache_size() -> int:
    try:
        return max(1, int(os.environ.get("LEVYGLASS_PACKING_CACHE", "2")))
    except ValueError:
        return 2


@functools.lru_cache(maxsize=_cache_size())
def _cached_packing(pack_json: str, packing_seed: int):
    from ..geometry.packing import pack

    return pack(**json.loads(pack_json), seed=packing_seed)


def cached_packing(pack: dict, packing_seed: int):
    """The packing for (parameters, seed), built once per worker process.

    The cache holds the last ``LEVYGLASS_PACKING_CACHE`` packings (default 2; a paper-scale
    packing is over a gigabyte).  Returns ``(packing, built)`` with ``built`` True when it
    was packed now.
    """
    before = _cached_packing.cache_info().misses
    p = _cached_packing(json.dumps(pack, sort_keys=True), int(packing_seed))
    return p, _cached_packing.cache_info().misses > before


def run_geometry(params: dict, seed: int, key: str):
    """The ``geometry`` kind: pack one sample (through :func:`cached_packing`) and record n,
    placed, skipped, filling fraction, disk area and the sums of r and r^2.  Packing time
    goes to the run log."""
    import xarray as xr

    t0 = time.perf_counter()
    # the same cache as the transport kinds: a geometry task and the ray batches of the same
    # packing sample build it once per worker
    p, built = cached_packing(params["pack"], params["packing_seed"])
    seconds = time.perf_counter() - t0
    st = p.stats
    ds = xr.Dataset({
        "n": ((), np.int64(p.n)),
        "placed": ((), np.int64(st.get("placed", p.n))),
        "skipped": ((), np.int64(st.get("skipped", 0))),
        "filling_fraction": ((), np.float64(p.filling_fraction)),
        "disk_area": ((), np.float64(p.disk_area)),
        "box_area": ((), np.float64(p.area)),
        "sum_r": ((), np.float64(p.r.sum())),
        "sum_r2": ((), np.float64((p.r * p.r).sum())),
    })
    return ds, {"pack_seconds": seconds, "packing_built": built}


#: values of a transport dataset that are derived, not accumulated: dropped from results
DERIVED = frozenset({"msd", "msd_error", "transmission", "transmission_error", "reflection", "mfp"})
_TRANSPORT_FORMATS = {"transmit": "levyglass-transmission", "spread": "levyglass-spread"}


def accumulators(ds):
    """Reduce a transport dataset (``Transmission.to_dataset()``, ``Spread.to_dataset()``)
    to mergeable accumulators: its tallies are its variables (counts and sums as 0-d
    int64/float64 variables, histograms as arrays), ``*_edges`` variables become
    coordinates, and derived values (:data:`DERIVED`) and every attribute (the run's
    parameters, seed and version: the store records those itself) are dropped.  Summing
    two results is then exact.
    """
    out = ds.copy()
    edges = [v for v in out.data_vars if str(v).endswith("_edges")]
    out = out.set_coords(edges)
    out = out.drop_vars([v for v in out.data_vars if v in DERIVED])
    out.attrs = {}
    return out


def as_transport(ds, kind: str, *, mfp: float, seed=None, params: dict | None = None):
    """Rebuild a ``Transmission`` or ``Spread`` from stored (or merged) accumulators.

    Parameters
    ----------
    ds : xarray.Dataset
        One task's result (:meth:`Store.read`) or one entry of merged results.
    kind : {"transmit", "spread"}
    mfp : float
        The run's mean free path (``params["mfp"]``).
    """
    import levyglass

    if kind not in _TRANSPORT_FORMATS:
        raise ValueError(f"kind must be 'transmit' or 'spread', got {kind!r}")
    d = ds.reset_coords([c for c in ds.coords if str(c).endswith("_edges")])
    attrs = {"kind": _TRANSPORT_FORMATS[kind], "mfp": float(mfp),
             "seed": json.dumps(seed), "params": json.dumps(params or {}, sort_keys=True)}
    scalars = [v for v in d.data_vars if d[v].ndim == 0]
    for v in scalars:
        attrs[v] = d[v].item()
    d = d.drop_vars(scalars)
    d.attrs = attrs
    cls = levyglass.Transmission if kind == "transmit" else levyglass.Spread
    return cls.from_dataset(d)


def _run_transport(params, seed, key, fname, count_name):
    import levyglass

    t0 = time.perf_counter()
    packing, built = cached_packing(params["pack"], params["packing_seed"])
    t1 = time.perf_counter()
    fn = getattr(levyglass, fname)
    extra = (params["times"],) if fname == "spread" else ()
    res = fn(packing, params[count_name], *extra, mfp=params["mfp"], seed=seed, workers=1, key=key,
             **params.get("options", {}))
    t2 = time.perf_counter()
    return accumulators(res.to_dataset()), {"packing_built": built, "pack_seconds": t1 - t0, "run_seconds": t2 - t1}


def run_transmit(params: dict, seed: int, key: str):
    """The ``transmit`` kind: ``levyglass.transmit(packing, n_rays, mfp=, seed=, workers=1,
    key=)`` on the (cached) packing of this sample: ``Transmission.to_dataset()`` reduced
    to accumulators (:func:`accumulators`; :func:`as_transport` rebuilds the object)."""
    return _run_transport(params, seed, key, "transmit", "n_rays")


def run_spread(params: dict, seed: int, key: str):
    """The ``spread`` kind: ``levyglass.spread(packing, n_walkers, times, ...)`` on a
    periodic packing: ``Spread.to_dataset()`` reduced to accumulators."""
    return _run_transport(params, seed, key, "spread", "n_walkers")


def run_annealed(params: dict, seed: int, key: str):
    """The ``annealed`` kind: the glass's step law from ``law_rays`` rays through the
    (cached) packing, then :func:`levyglass.annealed` in a slab of its thickness, with the
    same seed and another stream key: ``Transmission.to_dataset()`` as accumulators."""
    from ..transport.annealed import StepLaw, annealed
    from ..transport.observables import transmit

    t0 = time.perf_counter()
    packing, built = cached_packing(params["pack"], params["packing_seed"])
    t1 = time.perf_counter()
    glass = transmit(packing, params["law_rays"], mfp=params["mfp"], seed=seed, workers=1,
                     key=(key, "law"))
    res = annealed(packing.lx, params["n_rays"], StepLaw.measured(glass), seed=seed, workers=1,
                   key=key)
    t2 = time.perf_counter()
    return accumulators(res.to_dataset()), {"packing_built": built, "pack_seconds": t1 - t0,
                                            "run_seconds": t2 - t1}


def run_levy(params: dict, seed: int, key: str):
    """The ``levy`` kind: :func:`levyglass.annealed` with a Pareto or exponential law."""
    from ..transport.annealed import StepLaw, annealed

    t0 = time.perf_counter()
    law = (StepLaw.pareto(params["alpha"], 1.0) if params["law"] == "pareto" else StepLaw.exponential(1.0))
    res = annealed(params["lx"], params["n_rays"], law, seed=seed, workers=1, key=key)
    return accumulators(res.to_dataset()), {"run_seconds": time.perf_counter() - t0}


#: kind -> fn(params, seed, key) -> Dataset or (Dataset, info)
KINDS = {"geometry": run_geometry, "transmit": run_transmit, "spread": run_spread,
         "annealed": run_annealed, "levy": run_levy}


def register_kind(name: str, fn, *, builder=None, variables: dict | None = None) -> None:
    """Add a task kind.

    Parameters
    ----------
    name : str
        The kind's name (``Task.kind``, the first part of its keys).
    fn : callable
        ``fn(params, seed, key) -> Dataset`` or ``(Dataset, info)``: runs one task.  It must
        be importable where the sweep runs (a module-level function; on a cluster of your
        own, on the scheduler and the workers): a sweep sends it by reference, so a worker
        imports its module, which may register the kind there too.
    builder : callable, optional
        Makes one task from a sweep group's parameters (keywords, ``sample`` and ``batch``
        among them), so that sweep files can name the kind.
    variables : dict, optional
        ``name -> (units, long_name)`` of the kind's result variables (CF, :mod:`levyglass._cf`).
    """
    if not callable(fn) or (builder is not None and not callable(builder)):
        raise ValueError("fn and builder must be callable")
    KINDS[name] = fn
    if builder is not None:
        _BUILDERS[name] = builder
    if variables is not None:
        from .._cf import KIND_VARIABLES

        KIND_VARIABLES[name] = dict(variables)


def execute(kind: str, key: str, params: dict, seed: int, fn=None):
    """Run one task where it lands (a Dask worker); return ``(Dataset, info)``.

    ``fn`` is the kind's function (default ``KINDS[kind]``); a sweep passes it along, so that
    kinds registered in the driver's process run on workers that never registered them.

    ``info`` holds wall and CPU time, host, process id and the Dask worker's address: it
    is for the run log only.
    """
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # pragma: no cover - numba without threading layer
        pass
    t0 = time.perf_counter()
    c0 = time.process_time()
    h0 = time.thread_time()
    out = (KINDS[kind] if fn is None else fn)(params, seed, key)
    ds, info = out if isinstance(out, tuple) else (out, {})
    info = dict(info)
    info["seconds"] = time.perf_counter() - t0
    # below `seconds`: the core was shared.  The process's CPU includes the worker's own
    # threads (event loop, heartbeats) meanwhile; the thread's is the task's alone (tasks
    # run serially in the calling thread, see above)
    info["cpu_seconds"] = time.process_time() - c0
    info["thread_cpu_seconds"] = time.thread_time() - h0
    info["worker_host"] = socket.gethostname()
    info["worker_pid"] = os.getpid()
    try:
        from distributed import get_worker

        info["worker"] = get_worker().address
    except (ImportError, ValueError):
        info["worker"] = None
    return ds, info
