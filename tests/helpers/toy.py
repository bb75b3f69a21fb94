"""The ``toy`` task kind: a cheap task for the tests of sweeps and stores and for the overhead
benchmark (``bench/bench_sweep.py``), registered with
:func:`levyglass.experiments.tasks.register_kind` when this module is imported.

A toy task draws ``n`` uniform numbers and records their count, sum, sum of squares and a
``bins``-bin histogram; ``sleep`` seconds of idle time and ``spin`` rounds of CPU work can be
added (neither changes the result).  A sweep sends :func:`run_toy` to its workers by
reference, so a worker imports this module (``tests/`` must be on its path) and registers the
kind there too.
"""

from __future__ import annotations

import time

import numpy as np

from levyglass import _cf
from levyglass._validation import check_int, check_real
from levyglass.experiments.tasks import Task, make_key, register_kind

__all__ = ["toy_task", "run_toy", "VARIABLES"]

#: CF units and long names of a toy result
VARIABLES = {
    "count": ("1", "uniform numbers drawn"),
    "sum": ("1", "sum of the numbers"),
    "sum_sq": ("1", "sum of the squared numbers"),
    "hist": ("1", "numbers per bin of [0, 1)"),
    "bin": ("1", "bin index"),
}


def toy_task(*, sample: int, n: int = 1000, bins: int = 8, sleep: float = 0.0, spin: int = 0,
             batch: int = 0) -> Task:
    """One toy task (see the module docstring)."""
    params = {"n": check_int("n", n, lo=1), "bins": check_int("bins", bins, lo=1),
              "sleep": check_real("sleep", sleep, lo=0.0), "spin": check_int("spin", spin, lo=0),
              "sample": check_int("sample", sample, lo=0), "batch": check_int("batch", batch, lo=0)}
    return Task("toy", make_key("toy", {"n": n, "bins": bins, "sample": sample, "batch": batch}), params)


def run_toy(params: dict, seed: int, key: str):
    """Run one toy task: ``xarray.Dataset`` of ``count``, ``sum``, ``sum_sq``, ``hist``."""
    import xarray as xr

    rng = np.random.default_rng(seed)
    if params.get("sleep"):
        time.sleep(params["sleep"])
    acc = 0.0
    if params.get("spin"):
        a = np.random.default_rng(0).random(20_000)
        for _ in range(params["spin"]):
            acc += float(np.sort(a)[0])
    u = rng.random(params["n"])
    hist, _ = np.histogram(u, bins=params["bins"], range=(0.0, 1.0))
    return xr.Dataset({
        "count": ((), np.int64(u.size)),
        "sum": ((), np.float64(u.sum())),
        "sum_sq": ((), np.float64((u * u).sum())),
        "hist": (("bin",), hist.astype(np.int64)),
    })


_cf.PARAMETERS.setdefault("sleep", ("1", "seconds a toy task sleeps"))
_cf.PARAMETERS.setdefault("spin", ("1", "busy loops of a toy task"))
register_kind("toy", run_toy, builder=toy_task, variables=VARIABLES)
