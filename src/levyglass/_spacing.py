"""Log-spaced grids whose values do not depend on the machine.

Why this module exists: numpy's ``logspace`` and ``geomspace`` go through its array power,
which takes CPU-specific SIMD paths (AVX-512 or not) whose last bits differ between
machines.  Histogram edges and sampling times enter the tallies of a run, and a seed must
fix a run on any machine, so these grids are computed point by point with the C
library's ``pow`` (Python's ``**`` on floats), as the numba kernels do.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["logspace", "geomspace"]


def logspace(lo: float, hi: float, num: int) -> np.ndarray:
    """``num`` points ``10**e`` for ``e`` evenly spaced from ``lo`` to ``hi`` (both
    included), as :func:`numpy.logspace`."""
    lo = float(lo)
    hi = float(hi)
    if num <= 1:
        return np.array([10.0 ** lo][:num])
    step = (hi - lo) / (num - 1)
    out = np.array([10.0 ** (lo + i * step) for i in range(num)])
    out[-1] = 10.0 ** hi
    return out


def geomspace(start: float, stop: float, num: int) -> np.ndarray:
    """``num`` points in geometric progression from ``start`` to ``stop`` (both exactly),
    as :func:`numpy.geomspace` for positive ends (the same construction: :func:`logspace`
    between the decimal logarithms, so equal to numpy's wherever numpy uses the C library;
    task keys hash these times, so stores written before keep their keys)."""
    start = float(start)
    stop = float(stop)
    if num <= 1:
        return np.array([start][:num])
    out = logspace(math.log10(start), math.log10(stop), num)
    out[0] = start
    out[-1] = stop
    return out
