"""Transport results: the mergeable tallies of ``transmit``, ``spread`` and ``steps``.

Why this module exists: a run's result is a set of exact accumulators (int64 counts and
histograms, float64 sums) that add when runs are merged, and that round-trip through an
``xarray.Dataset`` (and so a netCDF file).  :class:`Transmission` (rays through a slab),
:class:`Spread` (walkers in a periodic box) and :class:`StepLengths` (the step-length
histogram) live here, apart from the code that computes them
(:mod:`levyglass.transport.observables`).

Conventions: lengths and times in units of r_min (speed 1, so time = path length).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Transmission", "Spread", "StepLengths"]


def _version() -> str:
    from .. import __version__

    return __version__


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
