"""Lévy-distributed disk radii, eq. (1) of the paper.

The radii are not random: eq. (1) lays them on the quantiles of the truncated power law
p(r) ~ r^-(1+beta) on [1, r_max], so a packing's randomness is all in where disks go.
Lengths are in units of r_min = 1 throughout levyglass.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange

from .._validation import check_int, check_real
from .budget import check_budget

__all__ = ["radii", "beta_of", "sum_r2", "sum_r2_closed", "n_for_coverage", "sum_r3",
           "sum_r3_closed", "n_for_volume"]


def beta_of(alpha: float, d: int = 2) -> float:
    """The radius exponent beta = alpha + d - 1 (paper §II)."""
    return float(alpha) + d - 1


def eq1_span(beta: float, r_max: float) -> float:
    """r_max^beta - 1 of eq. (1), with expm1 (precise when r_max is close to 1)."""
    return math.expm1(beta * math.log(r_max))


def eq1(k, kmax, r_max, span, beta):
    """Eq. (1): r_k = r_max [1 + (k / kmax)(r_max^beta - 1)]^(-1/beta), ``span`` =
    :func:`eq1_span`.  The one place the formula is written: :func:`radii` and the
    closed-form sums evaluate it through :func:`_eq1_fill`, the other numba kernels through
    :data:`_eq1_nb`."""
    return r_max * (1.0 + (k / kmax) * span) ** (-1.0 / beta)


#: :func:`eq1` and :func:`eq1_span` compiled for the kernels (inlined).
_eq1_nb = njit(cache=True, nogil=True, inline="always")(eq1)
_eq1_span_nb = njit(cache=True, nogil=True, inline="always")(eq1_span)


@njit(cache=True, nogil=True, parallel=True)
def _eq1_fill_threads(k0, kmax, r_max, beta, out):
    """``out[i] = r_{k0 + i}`` of eq. (1) on every core (see :func:`_eq1_fill`)."""
    span = _eq1_span_nb(beta, r_max)
    for i in prange(out.shape[0]):
        out[i] = _eq1_nb(float(k0 + i), kmax, r_max, span, beta)


@njit(cache=True, nogil=True)
def _eq1_fill_serial(k0, kmax, r_max, beta, out):
    """``out[i] = r_{k0 + i}`` of eq. (1) on one thread (the same values)."""
    span = _eq1_span_nb(beta, r_max)
    for i in range(out.shape[0]):
        out[i] = _eq1_nb(float(k0 + i), kmax, r_max, span, beta)


#: Below this many radii :func:`_eq1_fill` stays on one thread: waking the threads costs
#: more than the work (about a millisecond a call on a busy machine, and the closed-form
#: sums of a reproduction's plan make thousands of calls).
_THREADS_FROM = 200_000


def _eq1_fill(k0, kmax, r_max, beta, out):
    """``out[i] = r_{k0 + i}`` of eq. (1).  Element by element through the C library's
    ``pow`` (as every numba kernel here): numpy's array power takes CPU-specific SIMD
    paths whose last bits differ between machines, and a seed must fix a packing on any
    machine.  The same values on one thread or many."""
    fill = _eq1_fill_threads if out.shape[0] >= _THREADS_FROM else _eq1_fill_serial
    fill(k0, kmax, r_max, beta, out)


def check_beta_span(alpha: float, r_max: float, d: int = 2) -> None:
    """Refuse ``alpha`` and ``r_max`` for which r_max**beta overflows a float64 (eq. (1)
    would then give zeros and NaNs): beta ln(r_max) must stay <= 700."""
    beta = beta_of(alpha, d)
    if beta * math.log(r_max) > 700.0:
        raise ValueError(f"alpha must be <= {700.0 / math.log(r_max) - d + 1:.6g} for r_max={r_max!r} "
                         f"(r_max**(alpha + {d - 1}) overflows), got alpha={alpha!r}")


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
    check_beta_span(alpha, r_max, d)
    check_budget("n", n, 32.0 * n, f"{n:.3g} radii")
    beta = beta_of(alpha, d)
    if n == 1:
        return np.array([r_max])
    r = np.empty(n)
    _eq1_fill(0, float(n - 1), r_max, beta, r)
    r[0] = r_max
    r[-1] = 1.0
    return r


# ----------------------------------------------------------------------------- n for a coverage
@njit(cache=True, nogil=True, parallel=True)
def _sum_rd_kernel(n, r_max, beta, chunk, d):
    """sum_k r_k(n)^d of eq. (1) for d = 2 (areas) or 3 (volumes), in fixed chunks
    (deterministic whatever the threads)."""
    if n == 1:
        return r_max * r_max if d == 2 else r_max * r_max * r_max
    span = _eq1_span_nb(beta, r_max)
    kmax = float(n - 1)
    nch = (n + chunk - 1) // chunk
    part = np.zeros(nch)
    for c in prange(nch):
        k0 = c * chunk
        k1 = min(n, k0 + chunk)
        s = 0.0
        for k in range(k0, k1):
            if k == 0:
                t = r_max
            elif k == n - 1:
                t = 1.0
            else:
                t = _eq1_nb(k, kmax, r_max, span, beta)
            s += t * t if d == 2 else t * t * t
        part[c] = s
    tot = 0.0
    for c in range(nch):
        tot += part[c]
    return tot


def sum_r2(n: int, r_max: float, alpha: float) -> float:
    """``sum(radii(n, r_max, alpha) ** 2)`` without storing the radii (an exact loop over
    the ``n`` terms in fixed chunks; :func:`sum_r2_closed` is the closed form)."""
    return float(_sum_rd_kernel(int(n), float(r_max), beta_of(alpha), 1 << 20, 2))


#: Terms of eq. (1) summed exactly by :func:`sum_r2_closed` before its Euler-Maclaurin tail:
#: the remainder is of relative order K^-5 (3e-14 at 500; measured against 10^4 terms: within
#: 7e-16 at alpha = 0.4 ... 1.8, and the same n_for_coverage for 252 sizes, alpha = 0.05 ...
#: 2.8, r_max = 10 ... 1500, coverage 0.5 ... 2), far inside the 1e-11 band where the
#: decision is confirmed with the exact sum.
_EXACT_TERMS = 500
#: Relative distance from the target under which :func:`n_for_coverage` confirms its
#: decision with the exact sum (the closed form is good to ~1e-14 relative).
_CONFIRM_REL = 1e-11
#: Largest n for which that confirmation is made (beyond it no packing fits in memory).
_CONFIRM_MAX_N = 1 << 31


def sum_r2_closed(n: int, r_max: float, alpha: float) -> float:
    """``sum(radii(n, r_max, alpha) ** 2)`` in closed form, in O(1e3) operations for any ``n``.

    With r(k) = r_max (1 + a k)^(-1/beta), a = (r_max^beta - 1) / (n - 1), the first
    :data:`_EXACT_TERMS` terms are summed with numpy; the tail k = K .. n - 1 is
    Euler-Maclaurin: the exact integral of f(k) = r(k)^2 = r_max^2 (1 + a k)^(-p),
    p = 2 / beta, the end-point half-terms and the f' and f''' corrections (B2, B4).  The
    neglected remainder is of relative order K^-5.
    """
    n = int(n)
    r_max = float(r_max)
    beta = beta_of(alpha)
    if n <= 2 * _EXACT_TERMS:
        r = radii(n, r_max, alpha)
        return float(np.sum(r * r))
    span = eq1_span(beta, r_max)
    kmax = float(n - 1)
    K = _EXACT_TERMS
    head = np.empty(K)
    _eq1_fill(0, kmax, r_max, beta, head)
    head[0] = r_max
    s_head = float(np.sum(head * head))
    a = span / kmax
    p = 2.0 / beta
    c = r_max * r_max
    lk = math.log1p(a * K)
    ln_ = math.log1p(a * kmax)
    # integral of c (1 + a k)^-p from K to kmax
    q = 1.0 - p
    if a == 0.0:
        integral = c * (kmax - K)
    elif abs(q) < 1e-12:
        integral = c * (ln_ - lk) / a
    else:
        integral = c * math.exp(q * lk) * math.expm1(q * (ln_ - lk)) / (a * q)

    def f(lg1):  # f from log(1 + a k)
        return c * math.exp(-p * lg1)

    def d1(lg1):
        return -p * a * c * math.exp(-(p + 1.0) * lg1)

    def d3(lg1):
        return -p * (p + 1.0) * (p + 2.0) * a ** 3 * c * math.exp(-(p + 3.0) * lg1)

    # the last radius is set to exactly 1 in eq. (1)'s implementation
    f_end = 1.0
    tail = (integral + 0.5 * (f(lk) + f_end) + (d1(ln_) - d1(lk)) / 12.0
            - (d3(ln_) - d3(lk)) / 720.0)
    return s_head + tail


def _smallest_n(r_max: float, alpha: float, target: float, s) -> int:
    """Smallest n >= 2 with s(n) >= target (s increasing), by doubling then bisection."""
    lo, hi = 1, 2
    while s(hi) < target:
        lo, hi = hi, hi * 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if s(mid) >= target:
            hi = mid
        else:
            lo = mid
    return hi


def n_for_coverage(r_max: float, alpha: float, area: float) -> int:
    """The smallest ``n`` with ``sum(pi r_k(n)^2) >= area`` (radii of eq. (1), which
    depend on ``n``).

    Bisection on the closed-form sum (:func:`sum_r2_closed`): some 50 evaluations of
    O(1e3) operations each, whatever ``n``, so a size that cannot be packed is known at
    once.  Where the closed form lies within 1e-11 of the target at the answer, the
    decision is confirmed with the exact chunked sum (:func:`sum_r2`), the reference the
    package has always used.
    """
    r_max = check_real("r_max", r_max, lo=1.0)
    alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
    area = check_real("area", area, lo=0.0)
    check_beta_span(alpha, r_max)
    return _n_for_measure(float(r_max), float(alpha), float(area) / math.pi, 2)


@functools.lru_cache(maxsize=65536)
def _n_for_measure(r_max: float, alpha: float, target: float, d: int) -> int:
    """The smallest ``n`` with ``sum(r_k(n)^d) >= target`` (radii of eq. (1) in dimension
    ``d``) on checked arguments: bisection on the closed-form sum, confirmed with the exact
    chunked sum where the closed form lies within 1e-11 of the target.  Remembered (a
    reproduction's plan asks for the same few sizes thousands of times: every task checks
    its packing's memory)."""
    closed, exact = (sum_r2_closed, sum_r2) if d == 2 else (sum_r3_closed, sum_r3)
    if r_max ** d >= target:
        return 1
    n = _smallest_n(r_max, alpha, target, lambda m: closed(m, r_max, alpha))
    band = _CONFIRM_REL * target
    near = (abs(closed(n, r_max, alpha) - target) < band
            or (n > 2 and abs(closed(n - 1, r_max, alpha) - target) < band))
    if near and n <= _CONFIRM_MAX_N:
        while exact(n, r_max, alpha) < target:
            n += 1
        while n > 2 and exact(n - 1, r_max, alpha) >= target:
            n -= 1
    return int(n)


# ----------------------------------------------------------------------------- n for a volume (3D)
def sum_r3(n: int, r_max: float, alpha: float) -> float:
    """``sum(radii(n, r_max, alpha, d=3) ** 3)`` without storing the radii (an exact loop
    over the ``n`` terms in fixed chunks, beta = alpha + 2)."""
    return float(_sum_rd_kernel(int(n), float(r_max), beta_of(alpha, 3), 1 << 20, 3))


def sum_r3_closed(n: int, r_max: float, alpha: float) -> float:
    """``sum(radii(n, r_max, alpha, d=3) ** 3)`` in closed form (beta = alpha + 2): the
    first :data:`_EXACT_TERMS` terms exactly, the tail by Euler-Maclaurin on
    f(k) = r_max^3 (1 + a k)^(-3/beta) as :func:`sum_r2_closed` does for the squares."""
    n = int(n)
    r_max = float(r_max)
    beta = beta_of(alpha, 3)
    if n <= 2 * _EXACT_TERMS:
        r = radii(n, r_max, alpha, 3)
        return float(np.sum(r * r * r))
    span = eq1_span(beta, r_max)
    kmax = float(n - 1)
    K = _EXACT_TERMS
    head = np.empty(K)
    _eq1_fill(0, kmax, r_max, beta, head)
    head[0] = r_max
    s_head = float(np.sum(head * head * head))
    a = span / kmax
    p = 3.0 / beta
    c = r_max ** 3
    lk = math.log1p(a * K)
    ln_ = math.log1p(a * kmax)
    q = 1.0 - p
    if a == 0.0:
        integral = c * (kmax - K)
    elif abs(q) < 1e-12:
        integral = c * (ln_ - lk) / a
    else:
        integral = c * math.exp(q * lk) * math.expm1(q * (ln_ - lk)) / (a * q)

    def f(lg1):
        return c * math.exp(-p * lg1)

    def d1(lg1):
        return -p * a * c * math.exp(-(p + 1.0) * lg1)

    def d3(lg1):
        return -p * (p + 1.0) * (p + 2.0) * a ** 3 * c * math.exp(-(p + 3.0) * lg1)

    f_end = 1.0
    tail = (integral + 0.5 * (f(lk) + f_end) + (d1(ln_) - d1(lk)) / 12.0
            - (d3(ln_) - d3(lk)) / 720.0)
    return s_head + tail


def n_for_volume(r_max: float, alpha: float, volume: float) -> int:
    """The smallest ``n`` with ``sum(4/3 pi r_k(n)^3) >= volume`` (radii of eq. (1) with
    d = 3, beta = alpha + 2): the 3D count of :func:`n_for_coverage`, by the same
    bisection on the closed-form sum, confirmed with the exact sum near the target."""
    r_max = check_real("r_max", r_max, lo=1.0)
    alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
    volume = check_real("volume", volume, lo=0.0)
    check_beta_span(alpha, r_max, 3)
    return _n_for_measure(float(r_max), float(alpha), float(volume) / (4.0 * math.pi / 3.0), 3)


