"""Transport results: the mergeable tallies of ``transmit``, ``spread`` and ``steps``.

Why this module exists: a run's result is a set of exact accumulators (int64 counts and
histograms, float64 sums) that add when runs are merged, and that round-trip through a
self-describing ``xarray.Dataset`` (and so a netCDF file).  :class:`Transmission` (rays
through a slab), :class:`Spread` (walkers in a periodic box) and :class:`StepLengths` (the
step-length histogram) live here, apart from the code that computes them
(:mod:`levyglass.transport.observables`).

Datasets follow the CF conventions (:mod:`levyglass._cf`): every variable and coordinate
has ``units`` and ``long_name`` (lengths and times in units of r_min, counts ``"1"``),
histogram bins are coordinates whose ``bounds`` attribute names a ``(bin, nv)`` variable of
(lower, upper) edges, the two sides of a slab are one ``side`` dimension, and the run's
seed, version and parameters are global attributes:

``Transmission.to_dataset()`` (``kind: levyglass-transmission``)
    coordinates ``side`` ("transmitted", "reflected"), ``time`` + ``time_bounds``
    (exit-time bins), ``step_length`` + ``step_length_bounds``; data ``time_hist(side,
    time)``, ``time_underflow(side)``, ``time_overflow(side)``, ``time_sum(side)``, the
    step-length histogram (below), the counts ``n_rays``, ``transmitted``, ``reflected``,
    ``lost``, ``scatterings``, ``crossings`` and the derived ``transmission``,
    ``transmission_error``.
``Spread.to_dataset()`` (``kind: levyglass-spread``)
    coordinates ``time`` (sampling times), ``r`` + ``r_bounds`` (distance bins); data
    ``samples(time)``, ``sum_r2(time)``, ``sum_r4(time)``, ``r_hist(time, r)``, the counts
    ``n_walkers``, ``lost``, ``scatterings``, ``r_dropped`` and the derived ``msd``,
    ``msd_error``.
``StepLengths.to_dataset()`` (``kind: levyglass-steps``)
    the step-length histogram alone.
The step-length histogram, the same in all three: ``step_hist(step_length)``,
``step_underflow``, ``step_overflow``, ``step_count``, ``step_sum``, ``step_sum2``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from .. import _cf
from .._cf import LENGTH
from .._json import json_default_str

__all__ = ["Transmission", "Spread", "StepLengths", "SIDES"]

#: The sides of a slab a ray leaves by, in the order of the ``side`` dimension.
SIDES = ("transmitted", "reflected")
_KIND = {"transmission": "levyglass-transmission", "spread": "levyglass-spread",
         "steps": "levyglass-steps"}
_TITLE = {"transmission": "levyglass: rays through a slab (transmission, exit times, steps)",
          "spread": "levyglass: walkers in a periodic box (MSD and P(r, t))",
          "steps": "levyglass: step lengths between scatterings"}
_REFERENCES = ("R. Burioni, E. Ubaldi, A. Vezzani, Superdiffusion and transport in 2d systems "
               "with Levy-like quenched disorder")


def _json(obj):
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


# ============================================================================ dataset pieces
#: name -> (units, long_name) of every tally a dataset holds
_VARS = {
    # transmission
    "n_rays": ("1", "rays injected"),
    "transmitted": ("1", "rays transmitted (left the slab at x = L)"),
    "reflected": ("1", "rays reflected (left the slab at x = 0)"),
    "lost": ("1", "rays or walkers lost (max_steps scatterings or stuck), counted nowhere else"),
    "scatterings": ("1", "scattering events"),
    "crossings": ("1", "disk crossings (sphere crossings in 3D)"),
    "transmission": ("1", "transmission T = transmitted / n_rays"),
    "transmission_error": ("1", "binomial standard error of T, sqrt(T (1 - T) / n_rays)"),
    "time_hist": ("1", "rays leaving by each side, per exit-time bin"),
    "time_underflow": ("1", "rays leaving by each side before the first exit-time bin"),
    "time_overflow": ("1", "rays leaving by each side after the last exit-time bin"),
    "time_sum": (LENGTH, "sum of the exit times of the rays leaving by each side"),
    # step lengths
    "step_hist": ("1", "complete steps (scattering to scattering) per step-length bin"),
    "step_underflow": ("1", "steps shorter than the first step-length bin"),
    "step_overflow": ("1", "steps longer than the last step-length bin"),
    "step_count": ("1", "complete steps tallied, under- and overflow included"),
    "step_sum": (LENGTH, "sum of the step lengths l"),
    "step_sum2": (LENGTH + "^2", "sum of the squared step lengths l^2"),
    # spreading
    "n_walkers": ("1", "walkers started"),
    "r_dropped": ("1", "samples of r outside the distance bins"),
    "samples": ("1", "walkers sampled at each time"),
    "sum_r2": (LENGTH + "^2", "sum of r^2 over walkers, r = |unwrapped displacement|"),
    "sum_r4": (LENGTH + "^4", "sum of r^4 over walkers"),
    "msd": (LENGTH + "^2", "mean square displacement <r^2>(t)"),
    "msd_error": (LENGTH + "^2", "standard error of the mean square displacement"),
    "r_hist": ("1", "walkers per distance bin at each time (P(r, t) as counts)"),
}
_SIDE = {"side": ("side", list(SIDES), _cf.attrs(
    None, "side of the slab a ray leaves by: transmitted (x = L) or reflected (x = 0)"))}
_T_COUNTS = ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings")
_S_COUNTS = ("n_walkers", "lost", "scatterings", "r_dropped")
_STEP_COUNTS = ("step_underflow", "step_overflow", "step_count")
_STEP_SUMS = ("step_sum", "step_sum2")


def _v(name, dims, data, dtype):
    return (dims, np.asarray(data, dtype=dtype), _cf.attrs(*_VARS[name]))


def _step_part(edges, hist, underflow, overflow, count, total, total2):
    """Coordinates and data of a step-length histogram (the same in every dataset)."""
    coords = _cf.bounds("step_length", edges, "step length l = s + s_bar between scatterings")
    data = {"step_hist": _v("step_hist", "step_length", hist, np.int64)}
    for k, v in zip(_STEP_COUNTS, (underflow, overflow, count)):
        data[k] = _v(k, (), v, np.int64)
    for k, v in zip(_STEP_SUMS, (total, total2)):
        data[k] = _v(k, (), v, np.float64)
    return coords, data


def _dataset(coords, data, what, *, seed=None, mfp=None, params=None):
    import xarray as xr

    ds = xr.Dataset(data, coords=coords)
    params = params or {}
    core = {"Conventions": _cf.CONVENTIONS, "title": _TITLE[what], "kind": _KIND[what],
            "source": f"levyglass {__version__}", "references": _REFERENCES,
            "levyglass_version": __version__, "seed": _json(seed)}
    if mfp is not None:
        core["mfp"] = np.asarray(mfp, dtype=np.float64)  # as _cf.run_attrs writes numbers
    run = {k: v for k, v in _cf.run_attrs(params).items() if k not in core}
    ds.attrs.update(core)
    ds.attrs.update(run)
    ds.attrs["params"] = _json(params)
    return ds


def _check_kind(ds, what):
    if ds.attrs.get("kind") != _KIND[what]:
        raise ValueError(f"dataset is not a levyglass {what} (attrs['kind'] is "
                         f"{ds.attrs.get('kind')!r}, not {_KIND[what]!r})")


def _get(ds, name, *, default=None):
    """A scalar tally: a 0-d variable, or an attribute (datasets rebuilt by
    :func:`levyglass.experiments.tasks.as_transport`)."""
    if name in ds.variables and ds[name].ndim == 0:
        return ds[name].values.item()
    if name in ds.attrs:
        v = ds.attrs[name]
        return v.item() if isinstance(v, np.ndarray) else v
    if default is not None:
        return default
    raise ValueError(f"dataset lacks {name!r}")


def _arr(ds, name, dtype, *dims):
    if name not in ds.variables:
        raise ValueError(f"dataset lacks {name!r}")
    v = ds[name]
    return np.asarray((v.transpose(*dims) if dims else v).values, dtype=dtype)


def _seed(v):
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (bytes, np.bytes_)):
        v = v.decode()
    if isinstance(v, str):
        try:
            v = json.loads(v)
        except json.JSONDecodeError:
            raise ValueError(f"dataset: attrs['seed'] is not a seed ({v!r})") from None
    if isinstance(v, (list, tuple)):
        return tuple(int(x) if x is not None else None for x in v)
    return None if v is None else int(v)


def _params(ds) -> dict:
    v = ds.attrs.get("params", "{}")
    return dict(v) if isinstance(v, dict) else json.loads(v)


def _side(ds, name, dtype):
    """The (transmitted, reflected) entries of ``name(side, ...)``, in :data:`SIDES` order."""
    v = ds[name]
    if "side" in ds.coords:
        v = v.sel(side=list(SIDES))
    return np.asarray(v.transpose("side", ...).values, dtype=dtype)


def _transmission_fields(ds) -> dict:
    """The tallies of a transmission dataset as :class:`Transmission` keywords (without
    ``mfp``, ``seed``, ``params``)."""
    f = {k: int(_get(ds, k)) for k in _T_COUNTS + _STEP_COUNTS}
    f.update({k: float(_get(ds, k)) for k in _STEP_SUMS})
    if "time_hist" not in ds.variables:
        raise ValueError("dataset lacks 'time_hist'")
    th = _side(ds, "time_hist", np.int64)
    ts = _side(ds, "time_sum", np.float64)
    f.update(time_edges=_cf.edges_of(ds, "time"), time_hist_transmitted=th[0].copy(),
             time_hist_reflected=th[1].copy(), time_sum_transmitted=float(ts[0]),
             time_sum_reflected=float(ts[1]), step_edges=_cf.edges_of(ds, "step_length"),
             step_hist=_arr(ds, "step_hist", np.int64))
    f["time_underflow"] = _side(ds, "time_underflow", np.int64)
    f["time_overflow"] = _side(ds, "time_overflow", np.int64)
    return f


def _transmission_dataset(f, **attrs):
    """The CF dataset of transmission tallies ``f`` (:class:`Transmission` fields)."""
    coords = dict(_SIDE)
    coords.update(_cf.bounds("time", f["time_edges"], "exit time t (path length travelled)"))
    sc, sd = _step_part(f["step_edges"], f["step_hist"], f["step_underflow"], f["step_overflow"],
                        f["step_count"], f["step_sum"], f["step_sum2"])
    coords.update(sc)
    data = {
        "time_hist": _v("time_hist", ("side", "time"),
                        np.stack([f["time_hist_transmitted"], f["time_hist_reflected"]]), np.int64),
        "time_underflow": _v("time_underflow", "side", f["time_underflow"], np.int64),
        "time_overflow": _v("time_overflow", "side", f["time_overflow"], np.int64),
        "time_sum": _v("time_sum", "side", [f["time_sum_transmitted"], f["time_sum_reflected"]],
                       np.float64),
        **sd,
    }
    for k in _T_COUNTS:
        data[k] = _v(k, (), f[k], np.int64)
    n = max(int(f["n_rays"]), 1)
    t = f["transmitted"] / n
    data["transmission"] = _v("transmission", (), t, np.float64)
    data["transmission_error"] = _v("transmission_error", (), math.sqrt(max(t * (1 - t), 0.0) / n),
                                    np.float64)
    return _dataset(coords, data, "transmission", **attrs)


def _spread_fields(ds) -> dict:
    """The tallies of a spread dataset as :class:`Spread` keywords (without ``mfp``,
    ``seed``, ``params``)."""
    f = {k: int(_get(ds, k)) for k in _S_COUNTS}
    f.update(times=_arr(ds, "time", np.float64), samples=_arr(ds, "samples", np.int64),
             sum_r2=_arr(ds, "sum_r2", np.float64), sum_r4=_arr(ds, "sum_r4", np.float64),
             r_edges=_cf.edges_of(ds, "r"), p_rt=_arr(ds, "r_hist", np.int64, "time", "r"))
    return f


def _spread_dataset(f, **attrs):
    """The CF dataset of spread tallies ``f`` (:class:`Spread` fields)."""
    coords = {"time": ("time", np.asarray(f["times"], dtype=np.float64),
                       _cf.attrs(LENGTH, "time t (path length walked)"))}
    coords.update(_cf.bounds("r", f["r_edges"], "distance r from the starting point",
                             centres="arithmetic"))
    data = {"samples": _v("samples", "time", f["samples"], np.int64),
            "sum_r2": _v("sum_r2", "time", f["sum_r2"], np.float64),
            "sum_r4": _v("sum_r4", "time", f["sum_r4"], np.float64),
            "r_hist": _v("r_hist", ("time", "r"), f["p_rt"], np.int64)}
    for k in _S_COUNTS:
        data[k] = _v(k, (), f[k], np.int64)
    s = Spread(mfp=float("nan"), seed=None, **f)
    data["msd"] = _v("msd", "time", s.msd, np.float64)
    data["msd_error"] = _v("msd_error", "time", s.msd_error, np.float64)
    return _dataset(coords, data, "spread", **attrs)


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
    mfp : float or None
        The run's mean free path λ (``None`` when not known).
    params : dict
        The run's resolved configuration (as for :class:`Transmission`).

    In a dataset (:meth:`to_dataset`) these are ``step_length_bounds``, ``step_hist``,
    ``step_underflow``, ``step_overflow``, ``step_count``, ``step_sum`` and ``step_sum2``,
    as in :meth:`Transmission.to_dataset`.
    """

    edges: np.ndarray
    counts: np.ndarray
    underflow: int = 0
    overflow: int = 0
    n: int = 0
    total: float = 0.0
    total2: float = 0.0
    seed: int | None = None
    mfp: float | None = None
    params: dict = field(default_factory=dict)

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

    def __repr__(self) -> str:
        return (f"StepLengths(n={self.n}, mean={self.mean:.6g} ± {self.mean_error:.2g}, "
                f"bins={self.counts.size}, seed={self.seed})")

    @classmethod
    def _from_full(cls, edges, full, n, total, total2):
        return cls(edges=edges, counts=full[1:-1].copy(), underflow=int(full[0]),
                   overflow=int(full[-1]), n=int(n), total=float(total), total2=float(total2))

    def merge(self, other: "StepLengths") -> "StepLengths":
        """Combine two histograms with the same bins and configuration (counts add)."""
        if not isinstance(other, StepLengths):
            raise ValueError("can only merge StepLengths with StepLengths")
        if not np.array_equal(self.edges, other.edges):
            raise ValueError("cannot merge step histograms with different edges")
        if self.mfp is not None and other.mfp is not None and self.mfp != other.mfp:
            raise ValueError(f"cannot merge step histograms with different mfp ({self.mfp} vs {other.mfp})")
        return StepLengths(self.edges, self.counts + other.counts, self.underflow + other.underflow,
                           self.overflow + other.overflow, self.n + other.n,
                           self.total + other.total, self.total2 + other.total2,
                           seed=self.seed if self.seed == other.seed else None,
                           mfp=self.mfp if other.mfp is None else other.mfp,
                           params=_merge_params(self.params, other.params, "step histograms"))

    def to_dataset(self):
        """A CF ``xarray.Dataset``: coordinate ``step_length`` (geometric bin centres) with
        bounds ``step_length_bounds``, the histogram ``step_hist`` and its scalars (see the
        module docstring); attributes ``kind``, ``seed``, ``mfp``, ``params`` and the run's
        parameters one by one."""
        coords, data = _step_part(self.edges, self.counts, self.underflow, self.overflow,
                                  self.n, self.total, self.total2)
        return _dataset(coords, data, "steps", seed=self.seed, mfp=self.mfp, params=self.params)

    @classmethod
    def from_dataset(cls, ds) -> "StepLengths":
        """Inverse of :meth:`to_dataset`."""
        _check_kind(ds, "steps")
        kw = dict(edges=_cf.edges_of(ds, "step_length"), counts=_arr(ds, "step_hist", np.int64),
                  underflow=int(_get(ds, "step_underflow")),
                  overflow=int(_get(ds, "step_overflow")), n=int(_get(ds, "step_count")),
                  total=float(_get(ds, "step_sum")), total2=float(_get(ds, "step_sum2")))
        mfp = _get(ds, "mfp", default=float("nan"))
        seed = _seed(ds.attrs.get("seed"))
        return cls(**kw, seed=seed if not isinstance(seed, tuple) else None,
                   mfp=None if not math.isfinite(float(mfp)) else float(mfp), params=_params(ds))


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
                           seed=self.seed if isinstance(self.seed, int) else None,
                           mfp=self.mfp, params=self.params)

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
        if self.mfp != other.mfp and not (math.isnan(self.mfp) and math.isnan(other.mfp)):
            # NaN: walks with no mean free path (Lévy walks with Pareto steps) merge alike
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
    def to_dataset(self):
        """A CF ``xarray.Dataset`` of the tallies (layout in the module docstring):
        dims ``side`` (transmitted, reflected), ``time`` and ``step_length`` (bins, with
        ``time_bounds`` and ``step_length_bounds``) and ``nv``; attributes ``kind``,
        ``seed``, ``mfp``, ``params`` (JSON), the run's parameters one by one and the
        version."""
        f = {k: getattr(self, k) for k in _T_COUNTS + _STEP_COUNTS + _STEP_SUMS + (
            "time_edges", "time_hist_transmitted", "time_hist_reflected", "time_underflow",
            "time_overflow", "time_sum_transmitted", "time_sum_reflected", "step_edges",
            "step_hist")}
        return _transmission_dataset(f, seed=self.seed, mfp=self.mfp, params=self.params)

    @classmethod
    def from_dataset(cls, ds) -> "Transmission":
        """Inverse of :meth:`to_dataset`."""
        _check_kind(ds, "transmission")
        return cls(**_transmission_fields(ds), mfp=float(_get(ds, "mfp")),
                   seed=_seed(ds.attrs.get("seed")), params=_params(ds))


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
        """A CF ``xarray.Dataset`` of the tallies (layout in the module docstring): dims
        ``time`` (sampling times), ``r`` (distance bins, arithmetic centres, with
        ``r_bounds``) and ``nv``; attributes as for :meth:`Transmission.to_dataset`."""
        f = {k: getattr(self, k) for k in _S_COUNTS + ("times", "samples", "sum_r2", "sum_r4",
                                                       "r_edges", "p_rt")}
        return _spread_dataset(f, seed=self.seed, mfp=self.mfp, params=self.params)

    @classmethod
    def from_dataset(cls, ds) -> "Spread":
        """Inverse of :meth:`to_dataset`."""
        _check_kind(ds, "spread")
        return cls(**_spread_fields(ds), mfp=float(_get(ds, "mfp")),
                   seed=_seed(ds.attrs.get("seed")), params=_params(ds))
