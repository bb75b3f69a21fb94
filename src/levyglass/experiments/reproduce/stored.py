"""The stored results of a reproduction, read back by series (never recomputed here)."""

from __future__ import annotations

import math

import numpy as np

from ..presets import (Scale, Series)
from .plan import _series_tasks


class Results:
    """Read access to the stored results, by series and size (merged over batches).

    ``stores``: one store, or a list of them, each task read from the first that holds it
    (a reproduction reads the tasks that earlier reproductions stored where they are)."""

    def __init__(self, stores, scale: Scale):
        self.stores = list(stores) if isinstance(stores, (list, tuple)) else [stores]
        self.scale = scale
        self._cache = {}
        self._done = None

    def _read(self, key):
        if key not in self._cache:
            if self._done is None:
                self._done = [st.done_keys() for st in self.stores]
            st = next((st for st, done in zip(self.stores, self._done) if key in done), self.stores[0])
            self._cache[key] = st.read(key)
        return self._cache[key]

    def has(self, s: Series) -> bool:
        """Whether every task of series ``s`` is in one of the stores (a series that another
        preset runs may be absent when this one runs alone)."""
        if self._done is None:
            self._done = [st.done_keys() for st in self.stores]
        return all(any(t.key in done for done in self._done) for t in _series_tasks(s, self.scale))

    def transmission(self, s: Series, r_max: float, sample: int | None = None):
        """Merged Transmission at one size (all samples, or one)."""
        from ..tasks import as_transport

        acc = None
        for t in _series_tasks(Series(**{**s.__dict__, "r_max": (r_max,)}), self.scale):
            if sample is not None and t.params["sample"] != sample:
                continue
            tr = as_transport(self._read(t.key), "transmit", mfp=t.params.get("mfp", float("nan")))
            acc = tr if acc is None else acc.merge(tr)
        return acc

    def geometry(self, s: Series, r_max: float):
        """Sample-averaged geometry numbers at one size: f, phi, V/A, epsilon (+ errors)."""
        gs = Series(**{**s.__dict__, "kind": "geometry", "mfp": 1.0, "r_max": (r_max,)})
        rows = []
        for t in _series_tasks(gs, self.scale):
            ds = self._read(t.key)
            f = float(ds["filling_fraction"])
            va = float(ds["sum_r2"]) / (2.0 * float(ds["sum_r"]))
            rows.append((f, 1 - f, va, (1 - f) / f * va, int(ds["placed"]), int(ds["skipped"])))
        a = np.array(rows, float)
        m = a.mean(axis=0)
        e = a.std(axis=0, ddof=1) / math.sqrt(len(a)) if len(a) > 1 else np.full(a.shape[1], np.nan)
        return dict(f=m[0], phi=m[1], va=m[2], eps=m[3], placed=m[4], skipped=m[5],
                    phi_err=e[1], va_err=e[2], eps_err=e[3], n_samples=len(a))

    def spread(self, s: Series):
        from ..tasks import as_transport

        acc = None
        for t in _series_tasks(s, self.scale):
            sp = as_transport(self._read(t.key), "spread", mfp=t.params["mfp"])
            acc = sp if acc is None else acc.merge(sp)
        return acc

    def T_series(self, s: Series):
        """Arrays L, T, T_err, transmitted, n_rays over the series' sizes."""
        L, T, E, k, n, samp = [], [], [], [], [], []
        for r_max in s.sizes(self.scale):
            tr = self.transmission(s, r_max)
            L.append(s.rs * r_max)
            T.append(tr.transmission)
            E.append(tr.transmission_error)
            k.append(tr.transmitted)
            n.append(tr.n_rays)
            if self.scale.samples > 1:
                samp.append([self.transmission(s, r_max, sample=i).transmission
                             for i in range(self.scale.samples)])
        return dict(L=np.array(L), T=np.array(T), T_err=np.array(E), transmitted=np.array(k),
                    n_rays=np.array(n), samples=np.array(samp) if samp else None)
