"""The geometric measurements of Lévy packings (paper §III): V/A, alpha_eff, epsilon, phi(L),
alpha_exp.

Why this module exists: the paper's central claim is that a *finite* Lévy packing behaves
as if its exponent were ``alpha_eff(L)`` rather than the nominal ``alpha``, and that the
measured turbid fraction ``phi(L) ∝ L^(alpha_exp - 1)`` tracks it.  This module computes
the analytic side (the continuous-distribution ratio V/A of eq. analyt_finite, its
asymptote eq. divergences, its logarithmic derivative eq. VA_dlog) and the measured side
(sampled V/A, epsilon of eq. eps, phi over a size series and the alpha_exp fit).

Conventions.  Lengths are in units of r_min = 1.  ``V`` is the *average* body volume
(area in 2d) and ``A`` the *average* body surface (perimeter in 2d), so in 2d
``V/A = <pi r^2> / <2 pi r> = sum r^2 / (2 sum r)`` and for spheres (d = 3)
``V/A = <4/3 pi r^3> / <4 pi r^2> = sum r^3 / (3 sum r^2)``.  A packing carries its
dimension (``Packing.dim``) and every measurement of a packing uses it; functions of plain
numbers take ``d`` (default 2).  With beta = alpha + d - 1 the integrands of eq.
v_a_continui are ``r^-alpha`` and ``r^-(1+alpha)`` in every d, so the analytic V/A of
spheres is 2/3 of that of disks and alpha_eff does not depend on d.  In the paper's eq. VA_dlog the
variable written ``L`` is the upper cut-off of the radius distribution: since
``L = R_S r_max``, ``d/d ln L = d/d ln r_max`` and the functions here take ``r_max``.

Numerics.  With ``l = ln r_max`` and ``h(x) = (e^x - 1)/x`` (h(0) = 1),

    V/A = (1/d) h((1 - alpha) l) / h(-alpha l),

which is exact at alpha = 1 (``h(0) = 1`` gives ``(1/2) ln r_max / (1 - 1/r_max)``), at
alpha -> 0 (``(r_max - 1) / (2 ln r_max)``) and at r_max = 1 (V/A = 1/d), with no 0/0.
Its log-derivative is

    1 - alpha_eff = (1 - alpha) q((1 - alpha) l) + alpha q(-alpha l),
    q(x) = d ln h / dx = 1/(1 - e^-x) - 1/x,

algebraically identical to eq. VA_dlog (the two -1/x pieces cancel), with ``q`` replaced
by its Taylor series ``1/2 + x/12 - x^3/720 + x^5/30240`` for ``|x| < 0.01``.  The paper's
written form has 0/0 at alpha = 1 (first term) and alpha = 0 (second term) and each of
its terms diverges at L = 1; at alpha = 1/2 its two terms combine to exactly 1/2 for
every L (``u/(u-1) - 1/(u-1)`` with ``u = sqrt(L)``).  The q form is smooth through all of
these points; ``alpha_eff(L = 1) = 1/2`` for every alpha.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_int
from ..fitting.fits import FitResult, fit_power_law
from .radii import radii

__all__ = [
    "va_analytic",
    "va_asymptotic",
    "alpha_eff",
    "alpha_eff_window",
    "va_sampled",
    "epsilon",
    "turbid_series",
    "fit_alpha_exp",
    "AlphaExpFit",
]


# ----------------------------------------------------------------------------- helpers
def _check_alpha(alpha):
    a = np.asarray(alpha, dtype=np.float64)
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"alpha must be finite and >= 0 (alpha -> 0 is the limit), got {alpha!r}")
    return a


def _check_rmax(r_max, name="r_max"):
    r = np.asarray(r_max, dtype=np.float64)
    if not np.all(np.isfinite(r)) or np.any(r < 1):
        raise ValueError(f"{name} must be finite and >= 1 (units of r_min), got {r_max!r}")
    return r


def _log_h(x):
    """ln h(x), h(x) = (e^x - 1)/x, h(0) = 1; stable for large |x|."""
    x = np.asarray(x, dtype=np.float64)
    out = np.zeros_like(x)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pos = x > 0
        neg = x < 0
        xp = x[pos]
        # e^x (1 - e^-x) / x
        out[pos] = xp + np.log(-np.expm1(-xp)) - np.log(xp)
        xn = x[neg]
        out[neg] = np.log(np.expm1(xn) / xn)
    return out


def _q(x):
    """q(x) = d ln h/dx = 1/(1 - e^-x) - 1/x, q(0) = 1/2 (series for |x| < 0.01)."""
    x = np.asarray(x, dtype=np.float64)
    out = np.empty_like(x)
    small = np.abs(x) < 1e-2
    xs = x[small]
    out[small] = 0.5 + xs / 12.0 - xs**3 / 720.0 + xs**5 / 30240.0
    xb = x[~small]
    with np.errstate(over="ignore", divide="ignore"):
        out[~small] = -1.0 / np.expm1(-xb) - 1.0 / xb
    return out


def _scalar_or_array(a):
    return float(a) if np.ndim(a) == 0 else a


# ----------------------------------------------------------------------------- analytic V/A
def va_analytic(r_max, alpha, d=2):
    """V/A of the continuous radius distribution p(r) ~ r^-(1+beta) on [1, r_max] (eq. analyt_finite).

    V/A = C_V/C_A (r_max^(1-alpha) - 1)/(r_max^(-alpha) - 1) (-alpha)/(1 - alpha),
    with beta = alpha + d - 1 and C_V/C_A = 1/d (1/2 for disks).

    Parameters
    ----------
    r_max : float or array_like
        Upper cut-off (>= 1, units of r_min); broadcast against ``alpha``.
    alpha : float or array_like
        Lévy exponent (>= 0; alpha = 1 and alpha -> 0 are the exact limits).
    d : int
        Dimension (1, 2 or 3).

    Returns
    -------
    float or ndarray
    """
    d = check_int("d", d, lo=1, hi=3)
    r = _check_rmax(r_max)
    a = _check_alpha(alpha)
    ell = np.log(r)
    out = np.exp(_log_h((1.0 - a) * ell) - _log_h(-a * ell)) / d
    return _scalar_or_array(out)


def va_asymptotic(r_max, alpha, d=2):
    """Leading large-r_max behaviour of eq. analyt_finite (eq. divergences).

    - alpha < 1: (1/d) alpha/(1 - alpha) r_max^(1 - alpha)  (the L^(1-alpha) growth),
    - alpha = 1: (1/d) ln r_max,
    - alpha > 1: (1/d) alpha/(alpha - 1)  (the constant C_V alpha / (C_A (alpha - 1))).

    At alpha = 0 the leading term is r_max/(2 ln r_max) (returned for alpha = 0).

    Parameters
    ----------
    r_max, alpha : float or array_like (broadcast)
    d : int

    Returns
    -------
    float or ndarray
    """
    d = check_int("d", d, lo=1, hi=3)
    r = _check_rmax(r_max)
    a = _check_alpha(alpha)
    r, a = np.broadcast_arrays(r, a)
    out = np.empty(r.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = (a < 1) & (a > 0)
        out[lo] = a[lo] / (1 - a[lo]) * r[lo] ** (1 - a[lo])
        z = a == 0
        out[z] = r[z] / np.log(r[z])
        one = a == 1
        out[one] = np.log(r[one])
        hi = a > 1
        out[hi] = a[hi] / (a[hi] - 1)
    return _scalar_or_array(out / d)


def alpha_eff(alpha, r_max, d=2):
    """Effective Lévy exponent of a finite packing (eq. VA_dlog), in any dimension d.

    1 - alpha_eff = d ln(V/A) / d ln r_max
                  = (1 - alpha)/(1 - r_max^(alpha - 1)) + alpha r_max^-alpha/(r_max^-alpha - 1),

    evaluated in the cancellation-free form of the module docstring (continuous through
    alpha = 0, 1/2, 1 and r_max = 1).  The paper writes L for r_max; the derivative with
    respect to ln L = ln(R_S r_max) is the same.

    Parameters
    ----------
    alpha : float or array_like (>= 0)
    r_max : float or array_like (>= 1), broadcast against alpha
    d : int
        Dimension (1, 2 or 3).  The value does not depend on it: with beta = alpha + d - 1
        the integrands of eq. v_a_continui are ``r^(d-1) p(r) ~ r^(-1-alpha)`` and
        ``r^d p(r) ~ r^(-alpha)`` in every d, so V/A changes with d only by the constant
        factor C_V/C_A = 1/d, which a log-derivative drops.  ``d`` is checked, so that a
        call for spheres says so.

    Returns
    -------
    float or ndarray
        alpha_eff: > alpha for alpha < 1/2, = 1/2 at alpha = 1/2, < alpha above; -> alpha
        (alpha < 1) or -> 1 (alpha > 1) as r_max -> infinity.
    """
    check_int("d", d, lo=1, hi=3)
    a = _check_alpha(alpha)
    r = _check_rmax(r_max)
    ell = np.log(r)
    one_minus = (1.0 - a) * _q((1.0 - a) * ell) + a * _q(-a * ell)
    return _scalar_or_array(1.0 - one_minus)


def alpha_eff_window(alpha, r_lo, r_hi, n=64, d=2):
    """alpha_eff averaged over a range of sizes: 1 minus the least-squares slope of
    ln V/A against ln r_max on ``n`` log-spaced points in [r_lo, r_hi].

    This is what a power-law fit of V/A over a size series measures, to compare with an
    alpha_exp fitted over the same series.  V/A is that of dimension ``d``
    (:func:`va_analytic`); the slope, like :func:`alpha_eff`, does not depend on d.
    """
    d = check_int("d", d, lo=1, hi=3)
    r_lo = float(_check_rmax(r_lo, "r_lo"))
    r_hi = float(_check_rmax(r_hi, "r_hi"))
    if not r_hi > r_lo:
        raise ValueError(f"r_hi must be > r_lo, got {r_lo}, {r_hi}")
    grid = np.geomspace(r_lo, r_hi, check_int("n", n, lo=2))
    slope = np.polyfit(np.log(grid), np.log(va_analytic(grid, float(alpha), d=d)), 1)[0]
    return float(1.0 - slope)


# ----------------------------------------------------------------------------- sampled
def _radii_of(r_or_packing):
    r = getattr(r_or_packing, "r", r_or_packing)
    r = np.asarray(r, dtype=np.float64)
    if r.ndim != 1 or r.size == 0:
        raise ValueError("need a non-empty one-dimensional array of radii (or a Packing)")
    if not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("radii must be finite and > 0")
    return r


def _dim_of(obj, d):
    """The dimension: a packing's own (``dim``), checked against an explicit ``d``; else
    ``d`` (default 2) for plain numbers."""
    pd = getattr(obj, "dim", None)
    if pd is not None:
        pd = int(pd)
        if d is not None and check_int("d", d, lo=1, hi=3) != pd:
            raise ValueError(f"d must be the packing's dimension {pd} (or None), got {d}")
        return pd
    return check_int("d", 2 if d is None else d, lo=1, hi=3)


def va_sampled(r, d=None):
    """V/A of a set of bodies: mean body volume over mean body surface.

    In 2d ``<pi r^2> / <2 pi r> = sum r^2 / (2 sum r)``, in 3d
    ``<4/3 pi r^3> / <4 pi r^2> = sum r^3 / (3 sum r^2)``; in general
    ``sum r^d / (d sum r^(d-1))``.

    Parameters
    ----------
    r : array_like or Packing
        Radii (or a packing, whose ``r`` and ``dim`` are used).
    d : int, optional
        Dimension (1, 2 or 3): a packing's own by default (an explicit ``d`` must agree
        with it), 2 for an array of radii.

    Returns
    -------
    float
    """
    d = _dim_of(r, d)
    r = _radii_of(r)
    return float(np.sum(r**d) / (d * np.sum(r ** (d - 1))))


def epsilon(packing, va=None):
    """Mean thickness of the turbid shell around a disk, eq. (eps): ``(1 - f)/f * V/A``.

    Parameters
    ----------
    packing : Packing or float
        A packing (its filling fraction by volume, radii and dimension are used: in 3d
        ``f = sum 4/3 pi r^3 / (lx ly lz)`` and ``V/A = sum r^3 / (3 sum r^2)``), or a
        filling fraction f in (0, 1] when ``va`` is given.
    va : float, optional
        V/A to use (default: :func:`va_sampled` of the packing, in its dimension).

    Returns
    -------
    float
    """
    if hasattr(packing, "filling_fraction"):
        f = float(packing.filling_fraction)
        if va is None:
            va = va_sampled(packing)
    else:
        f = float(packing)
        if va is None:
            raise ValueError("epsilon(f, va): give V/A when passing a filling fraction")
    if not (0 < f <= 1):
        raise ValueError(f"filling fraction must be in (0, 1], got {f}")
    return (1.0 - f) / f * float(va)


# ----------------------------------------------------------------------------- series
def _va_all_radii(p, alpha):
    """V/A of all n_radii radii of eq. (1) the packing drew from (placed or skipped), or NaN
    (in the packing's dimension: beta = alpha + d - 1)."""
    n = (getattr(p, "stats", None) or {}).get("n_radii")
    r_max = (getattr(p, "params", None) or {}).get("r_max")
    if alpha is None or not n or not r_max:
        return float("nan")
    d = int(getattr(p, "dim", 2))
    return va_sampled(radii(int(n), float(r_max), float(alpha), d=d), d=d)


def turbid_series(packings, alpha=None):
    """phi(L), f, V/A (sampled and analytic), epsilon, alpha_eff and n over a size series.

    Parameters
    ----------
    packings : iterable of Packing
        One or more packings per size, all of one dimension (disks or spheres); L is the
        slab thickness ``lx``.  Packings of equal ``lx`` are independent samples: their
        values are averaged and ``phi_err`` is the standard error of the mean (0 with a
        single sample).  phi is ``1 - f`` of the whole box, f the bodies' d-volume over
        the box's (``lx ly`` for disks, ``lx ly lz`` for spheres), as eq. (ff) defines it
        in any d; V/A, epsilon, ``va_radii`` and ``va_analytic`` are those of dimension d
        (beta = alpha + d - 1).
    alpha : float, optional
        The nominal alpha (default: ``packing.params["alpha"]``); needed for the
        analytic columns (NaN without it).

    Returns
    -------
    xarray.Dataset
        Dimension ``L`` (sorted) with variables ``phi``, ``phi_err``, ``f``, ``va`` (of the
        placed disks), ``va_radii`` (of all the eq.-(1) radii the packing drew from, placed
        or skipped, when ``stats["n_radii"]`` is known; else NaN), ``va_analytic``,
        ``epsilon``, ``alpha_eff``, ``n``, ``r_max``, ``n_samples``; attrs ``alpha``, ``rs``
        and ``dim``.
        At maximal filling the skipped disks are mostly small ones, so ``va`` exceeds
        ``va_radii``; epsilon uses ``va``, the disks actually in the box.
    """
    import xarray as xr

    packings = list(packings)
    if not packings:
        raise ValueError("turbid_series needs at least one packing")
    if alpha is None:
        alphas = {p.params.get("alpha") for p in packings if getattr(p, "params", None)}
        alphas.discard(None)
        alpha = alphas.pop() if len(alphas) == 1 else None
    dims = {int(getattr(p, "dim", 2)) for p in packings}
    if len(dims) != 1:
        raise ValueError(f"packings must all have one dimension, got dimensions {sorted(dims)}")
    dim = dims.pop()
    groups: dict[float, list] = {}
    for p in packings:
        groups.setdefault(float(p.lx), []).append(p)
    Ls = np.array(sorted(groups))
    cols = {k: [] for k in ("phi", "phi_err", "f", "va", "va_radii", "epsilon", "n", "r_max",
                            "n_samples")}
    for L in Ls:
        g = groups[L]
        phis = np.array([p.turbid_fraction for p in g])
        cols["phi"].append(phis.mean())
        cols["phi_err"].append(phis.std(ddof=1) / math.sqrt(len(g)) if len(g) > 1 else 0.0)
        cols["f"].append(np.mean([p.filling_fraction for p in g]))
        cols["va"].append(np.mean([va_sampled(p) for p in g]))
        cols["epsilon"].append(np.mean([epsilon(p) for p in g]))
        cols["n"].append(np.mean([p.n for p in g]))
        rm = [float(p.params.get("r_max", p.r.max())) if p.params else float(p.r.max()) for p in g]
        cols["r_max"].append(np.mean(rm))
        cols["n_samples"].append(len(g))
        cols["va_radii"].append(np.mean([_va_all_radii(p, alpha) for p in g]))
    r_max = np.array(cols["r_max"])
    if alpha is not None:
        va_a = np.asarray(va_analytic(r_max, alpha, d=dim), float)
        ae = np.asarray(alpha_eff(alpha, r_max, d=dim), float)
    else:
        va_a = np.full(Ls.size, np.nan)
        ae = np.full(Ls.size, np.nan)
    data = {k: ("L", np.asarray(v, float)) for k, v in cols.items()}
    data["va_analytic"] = ("L", va_a)
    data["alpha_eff"] = ("L", ae)
    ds = xr.Dataset(data, coords={"L": Ls})
    ds.attrs["alpha"] = float(alpha) if alpha is not None else float("nan")
    ds.attrs["rs"] = float(np.median(Ls / r_max))
    ds.attrs["dim"] = dim
    va_text = "sum r^2/(2 sum r)" if dim == 2 else f"sum r^{dim}/({dim} sum r^{dim - 1})"
    ds.attrs["description"] = (f"turbid fraction phi = 1 - f, sampled V/A = {va_text}, "
                               "epsilon = (1-f)/f V/A (eq. eps), alpha_eff at r_max (eq. VA_dlog)")
    for k, u in (("phi", "1"), ("va", "r_min"), ("va_analytic", "r_min"), ("epsilon", "r_min")):
        ds[k].attrs["units"] = u
    return ds


# ----------------------------------------------------------------------------- alpha_exp
class AlphaExpFit(FitResult):
    """Fit of ``phi ∝ L^(alpha_exp - 1)``: ``alpha_exp = 1 + exponent``."""

    @property
    def alpha_exp(self) -> float:
        return 1.0 + self.exponent

    @property
    def alpha_exp_err(self) -> float:
        return self.exponent_err

    @classmethod
    def _derived(cls):
        return ("alpha_exp", "alpha_exp_err")

    def __repr__(self) -> str:
        return (f"AlphaExpFit(alpha_exp={self.alpha_exp:.4f} ± {self.alpha_exp_err:.4f}, "
                f"L in [{self.x_range[0]:g}, {self.x_range[1]:g}], n_points={self.n_points})")


def fit_alpha_exp(L, phi, phi_err=None, *, scale_errors=True):
    """Fit ``phi(L) ∝ L^(alpha_exp - 1)`` (paper §III, Fig. alpha_eff_exp).

    Parameters
    ----------
    L, phi : array_like
        Sizes and turbid fractions (> 0).
    phi_err : array_like, optional
        Errors of phi (e.g. the sample standard error of :func:`turbid_series`); without
        them (or when any is 0) the fit is unweighted and the error comes from the scatter.

    Returns
    -------
    AlphaExpFit
        A :class:`~levyglass.fitting.fits.FitResult` with ``alpha_exp`` and ``alpha_exp_err``.
    """
    cls = AlphaExpFit
    if phi_err is not None:
        pe = np.asarray(phi_err, float)
        if pe.size and np.all(np.isfinite(pe)) and np.all(pe > 0):
            return fit_power_law(L, phi, pe, scale_errors=scale_errors, cls=cls)
    return fit_power_law(L, phi, None, cls=cls)
