"""Lévy-distributed disk radii, eq. (1) of the paper.

The radii are not random: eq. (1) lays them on the quantiles of the truncated power law
p(r) ~ r^-(1+beta) on [1, r_max], so a packing's randomness is all in where disks go.
Lengths are in units of r_min = 1 throughout levyglass.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_int, check_real

__all__ = ["radii", "beta_of"]


def beta_of(alpha: float, d: int = 2) -> float:
    """The radius exponent beta = alpha + d - 1 (paper §II)."""
    return float(alpha) + d - 1


def radii(n: int, r_max: float, alpha: float, d: int = 2) -> np.ndarray:
    """The ``n`` radii of eq. (1), largest first.

    r_k = r_max [1 + (k / k_max)(r_max^beta - 1)]^(-1/beta),  k = 0 .. k_max = n - 1,
    with beta = alpha + d - 1.

    Parameters
    ----------
    n : int
        Number of disks, ``n >= 1``.
    r_max : float
        Largest radius (units of r_min), ``r_max >= 1``.
    alpha : float
        Lévy exponent, ``alpha > 0``.
    d : int
        Dimension (2 for disks).

    Returns
    -------
    ndarray of float64, shape (n,)
        Descending; ``r[0] == r_max`` and ``r[-1] == 1`` (for ``n >= 2``).
    """
    n = check_int("n", n, lo=1)
    r_max = check_real("r_max", r_max, lo=1.0)
    alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
    d = check_int("d", d, lo=1, hi=3)
    beta = beta_of(alpha, d)
    if n == 1:
        return np.array([r_max])
    k = np.arange(n, dtype=np.float64)
    kmax = float(n - 1)
    # r_max^beta - 1 computed with expm1 keeps precision when r_max is close to 1.
    span = np.expm1(beta * np.log(r_max))
    r = r_max * (1.0 + (k / kmax) * span) ** (-1.0 / beta)
    r[0] = r_max
    r[-1] = 1.0
    return r
