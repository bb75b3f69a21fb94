"""Power-law fits with honest error bars (paper §III-V).

Why this module exists: every exponent the paper reports (alpha_exp from phi(L), z from
T(L) ∝ L^-(z-1), z(L) on windows of L) is the slope of a straight line in log-log
coordinates, and a reproduction is only as good as the error bar it puts on that slope.
All fits here are weighted least squares of ``ln y = ln A + b ln x`` with
``sigma_ln y = yerr / y`` (first-order error propagation, accurate while the relative
errors are small), errors taken from the covariance matrix of the normal equations.

Error scaling convention.  When the reduced chi-square ``chi2/dof`` exceeds 1, the data
scatter more than their error bars say (an imperfect power law, or underestimated
errors); the covariance is then multiplied by ``chi2/dof`` (the errors by its square
root), the convention of e.g. the Particle Data Group and of ``scipy.optimize.curve_fit``
with ``absolute_sigma=False``.  It is never scaled *down*: a fit that is better than its
error bars keeps the error bars it was given.  ``scale_errors=False`` turns this off (the
intervals then have exact frequentist coverage when the model is right).  Without any
``yerr`` the fit is unweighted and the errors come from the residual scatter
(covariance times ``chi2/dof`` with unit weights), as in ordinary regression.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import stats

__all__ = [
    "FitResult",
    "ZFit",
    "ZWindows",
    "ZExtrapolatedFit",
    "fit_power_law",
    "fit_z_extrapolated",
    "fit_z",
    "fit_z_samples",
    "samples_mean_sem",
    "binomial_T",
    "z_windows",
]


@dataclass
class FitResult:
    """A power-law fit ``y = prefactor * x**exponent``.

    Attributes
    ----------
    exponent, exponent_err : float
        Slope in log-log and its 1-sigma error.
    prefactor, prefactor_err : float
        ``A`` and its 1-sigma error (``A * sigma_lnA``).
    cov : ndarray, shape (2, 2)
        Covariance of ``(ln A, exponent)`` (after any scaling, see the module docstring).
    chi2 : float
        Chi-square of the fit in log space (with unit weights when no errors were given).
    dof : int
        Degrees of freedom, ``n_points - 2``.
    p_value : float
        Probability of a chi-square at least this large (NaN without errors or dof = 0).
    n_points : int
    x_range : tuple of float
        Smallest and largest x used.
    method : str
        How the fit was made (e.g. ``"wls-loglog"``, ``"ols-loglog"``).
    scale : float
        Factor applied to the errors (``sqrt(chi2/dof)`` when scaled, else 1).
    """

    exponent: float
    exponent_err: float
    prefactor: float
    prefactor_err: float
    cov: np.ndarray
    chi2: float
    dof: int
    p_value: float
    n_points: int
    x_range: tuple
    method: str
    scale: float = 1.0

    @property
    def chi2_red(self) -> float:
        """``chi2 / dof`` (NaN when dof = 0)."""
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def predict(self, x):
        """``prefactor * x**exponent``."""
        return self.prefactor * np.asarray(x, float) ** self.exponent

    def to_dict(self) -> dict:
        """A JSON-ready dict (cov as nested lists, x_range as a list, derived fields included)."""
        d = asdict(self)
        d["cov"] = np.asarray(self.cov).tolist()
        d["x_range"] = [float(v) for v in self.x_range]
        d["chi2_red"] = self.chi2_red
        for k, v in list(d.items()):
            if isinstance(v, (np.floating, np.integer)):
                d[k] = v.item()
        for name in self._derived():
            d[name] = getattr(self, name)
        return d

    @classmethod
    def _derived(cls) -> tuple:
        return ()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(exponent={self.exponent:.4f} ± {self.exponent_err:.4f}, "
                f"prefactor={self.prefactor:.4g}, x in [{self.x_range[0]:g}, {self.x_range[1]:g}], "
                f"n_points={self.n_points}, chi2_red={self.chi2_red:.3g})")


@dataclass
class ZFit(FitResult):
    """A fit of ``T(L) ∝ L^-(z-1)``: ``z = 1 - exponent``, ``z_err = exponent_err``."""

    @property
    def z(self) -> float:
        return 1.0 - self.exponent

    @property
    def z_err(self) -> float:
        return self.exponent_err

    @classmethod
    def _derived(cls) -> tuple:
        return ("z", "z_err")

    def __repr__(self) -> str:
        return (f"ZFit(z={self.z:.4f} ± {self.z_err:.4f}, L in [{self.x_range[0]:g}, {self.x_range[1]:g}], "
                f"n_points={self.n_points}, chi2_red={self.chi2_red:.3g}, method={self.method!r})")


# ----------------------------------------------------------------------------- checks
def _as_positive(name, a, allow_zero=False):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must hold finite values only")
    if allow_zero:
        if np.any(a < 0):
            raise ValueError(f"{name} must be >= 0")
    elif np.any(a <= 0):
        raise ValueError(f"{name} must be > 0 (a power-law fit works in log space)")
    return a


def _as_series(L, T, T_err):
    """Sizes, transmissions and their errors, each positive, of one length."""
    L = _as_positive("L", L)
    T = _as_positive("T", T)
    T_err = _as_positive("T_err", T_err)
    if not (L.size == T.size == T_err.size):
        raise ValueError("L, T and T_err must have the same length")
    return L, T, T_err


# ----------------------------------------------------------------------------- core fit
def fit_power_law(x, y, yerr=None, *, scale_errors=True, cls=FitResult) -> FitResult:
    """Fit ``y = A x^b`` by (weighted) least squares of ``ln y`` against ``ln x``.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positive data, ``n >= 2`` (``n >= 3`` for an error estimate without ``yerr``).
    yerr : array_like, shape (n,), optional
        1-sigma errors of ``y`` (> 0); ``sigma_ln y = yerr / y``.
    scale_errors : bool
        Multiply the covariance by ``chi2/dof`` when that exceeds 1 (module docstring).
    cls : type
        FitResult subclass to return (e.g. :class:`ZFit`).

    Returns
    -------
    FitResult
    """
    x = _as_positive("x", x)
    y = _as_positive("y", y)
    if x.size != y.size:
        raise ValueError(f"x and y must have the same length, got {x.size} and {y.size}")
    n = x.size
    if n < 2:
        raise ValueError(f"a power-law fit needs at least 2 points, got {n}")
    if np.unique(x).size < 2:
        raise ValueError("a power-law fit needs at least 2 distinct x values")
    lx, ly = np.log(x), np.log(y)
    if yerr is not None:
        if np.ndim(yerr) == 0:
            yerr = np.full(n, float(yerr))
        yerr = _as_positive("yerr", yerr)
        if yerr.size != n:
            raise ValueError(f"yerr must have the length of y ({n}), got {yerr.size}")
        sig = yerr / y
        method = "wls-loglog"
    else:
        if n < 3:
            raise ValueError("an unweighted fit needs at least 3 points to estimate its error")
        sig = np.ones(n)
        method = "ols-loglog"
    w = 1.0 / sig**2
    X = np.column_stack([np.ones(n), lx])
    XtW = X.T * w
    M = XtW @ X
    cov = np.linalg.inv(M)
    beta = cov @ (XtW @ ly)
    res = ly - X @ beta
    chi2 = float(np.sum(w * res**2))
    dof = n - 2
    scale = 1.0
    if yerr is None:
        # unit weights: the residual scatter is the error estimate
        s2 = chi2 / dof
        cov = cov * s2
        scale = math.sqrt(s2)
        p_value = float("nan")
    else:
        p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else float("nan")
        if scale_errors and dof > 0 and chi2 / dof > 1.0:
            cov = cov * (chi2 / dof)
            scale = math.sqrt(chi2 / dof)
    lnA, b = float(beta[0]), float(beta[1])
    A = math.exp(lnA)
    return cls(exponent=b, exponent_err=math.sqrt(cov[1, 1]), prefactor=A,
               prefactor_err=A * math.sqrt(cov[0, 0]), cov=cov, chi2=chi2, dof=dof,
               p_value=p_value, n_points=n, x_range=(float(x.min()), float(x.max())),
               method=method, scale=scale)


# ----------------------------------------------------------------------------- transmission
def binomial_T(transmitted, n_rays):
    """Transmission ``T = k / N`` and its binomial error ``sqrt(T (1 - T) / N)``.

    Parameters
    ----------
    transmitted : array_like
        Transmitted counts ``k`` (0 <= k <= N).
    n_rays : array_like or int
        Rays fired ``N`` at each point (broadcast).

    Returns
    -------
    T, T_err : ndarray
    """
    k = _as_positive("transmitted", np.atleast_1d(transmitted), allow_zero=True)
    N = np.broadcast_to(np.asarray(n_rays, dtype=np.float64), k.shape)
    if np.any(N <= 0) or not np.all(np.isfinite(N)):
        raise ValueError("n_rays must be > 0")
    if np.any(k > N):
        raise ValueError("transmitted counts cannot exceed n_rays")
    T = k / N
    return T, np.sqrt(T * (1.0 - T) / N)


def fit_z(L, transmitted, n_rays, *, scale_errors=True) -> ZFit:
    """Fit ``T(L) ∝ L^-(z-1)`` to transmitted counts with binomial errors (paper §IV A).

    Parameters
    ----------
    L : array_like, shape (n,)
        Slab thicknesses.
    transmitted : array_like, shape (n,)
        Rays transmitted at each L (each > 0 and < n_rays).
    n_rays : int or array_like
        Rays fired at each L.

    Returns
    -------
    ZFit
        With ``z`` and ``z_err``.
    """
    T, Terr = binomial_T(transmitted, n_rays)
    if np.any(T <= 0) or np.any(T >= 1):
        bad = np.flatnonzero((T <= 0) | (T >= 1))
        raise ValueError(f"fit_z needs 0 < T < 1 at every L (no rays or all rays transmitted at "
                         f"L index {bad.tolist()}): fire more rays or drop those points")
    fr = fit_power_law(L, T, Terr, scale_errors=scale_errors, cls=ZFit)
    fr.method = "wls-loglog-binomial"
    return fr


def samples_mean_sem(L, T_samples, *, floor=None):
    """Mean transmission over independent samples at each L and its standard error
    ``std(ddof=1) / sqrt(m)``, at least ``floor`` (one value per L) when given; NaN entries
    are ignored.  ``T_samples``: shape (m, n) or n 1-d arrays (ragged), as in
    :func:`fit_z_samples`.  Returns (mean, sem), each of shape (n,)."""
    L = _as_positive("L", L)
    if isinstance(T_samples, np.ndarray) and T_samples.ndim == 2:
        if T_samples.shape[1] != L.size:
            raise ValueError(f"T_samples must have shape (m, {L.size}), got {T_samples.shape}")
        cols = [T_samples[:, j] for j in range(L.size)]
    else:
        cols = list(T_samples)
        if len(cols) != L.size:
            # maybe a list of samples, each of length n
            arr = np.asarray(cols, dtype=float)
            if arr.ndim == 2 and arr.shape[1] == L.size:
                cols = [arr[:, j] for j in range(L.size)]
            else:
                raise ValueError(f"T_samples must hold one set of samples per L ({L.size})")
    mean = np.empty(L.size)
    sem = np.empty(L.size)
    for j, c in enumerate(cols):
        c = np.asarray(c, dtype=float)
        c = c[np.isfinite(c)]
        if c.size < 2:
            raise ValueError(f"fit_z_samples needs at least 2 samples at every L (L = {L[j]:g} has {c.size})")
        mean[j] = c.mean()
        sem[j] = c.std(ddof=1) / math.sqrt(c.size)
    if floor is not None:
        sem = np.maximum(sem, np.broadcast_to(np.asarray(floor, dtype=float), sem.shape))
    if np.any(sem <= 0):
        raise ValueError("the samples at some L are all equal: no error bar can be estimated")
    return mean, sem


def fit_z_samples(L, T_samples, *, scale_errors=True, floor=None) -> ZFit:
    """Fit ``T(L) ∝ L^-(z-1)`` over independent packing samples.

    At each L the transmission of the ``m >= 2`` samples is averaged and its standard
    error ``std(ddof=1) / sqrt(m)`` is the error bar, so sample-to-sample (quenched
    disorder) fluctuations are included, not only the ray statistics.  ``floor`` (one
    value per L, e.g. the counting error of all the rays at that L) is a lower bound of
    each error bar: the counting error is part of the samples' variance, and with few
    samples their scatter can come out far below it, or zero.

    Parameters
    ----------
    L : array_like, shape (n,)
    T_samples : array_like of shape (m, n), or a sequence of n 1-d arrays (ragged)
        Transmission of each sample at each L; NaN entries are ignored.

    Returns
    -------
    ZFit
    """
    L = _as_positive("L", L)
    mean, sem = samples_mean_sem(L, T_samples, floor=floor)
    fr = fit_power_law(L, mean, sem, scale_errors=scale_errors, cls=ZFit)
    fr.method = "wls-loglog-samples" if floor is None else "wls-loglog-samples-floored"
    return fr


# ----------------------------------------------------------------------------- windows
@dataclass
class ZWindows:
    """z(L) from fits on windows of consecutive L values (paper Figs. z_L_fmax, z_L_fix).

    Attributes
    ----------
    L_mid : ndarray
        ``(L_first + L_last) / 2`` of each window, as in the paper (60..400 -> 230).
    L_first, L_last : ndarray
    z, z_err : ndarray
    fits : list of ZFit
    """

    L_mid: np.ndarray
    L_first: np.ndarray
    L_last: np.ndarray
    z: np.ndarray
    z_err: np.ndarray
    fits: list = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.z.size)

    def to_dataset(self):
        """An ``xarray.Dataset`` over dimension ``window``."""
        import xarray as xr

        return xr.Dataset(
            {"z": ("window", self.z), "z_err": ("window", self.z_err),
             "L_first": ("window", self.L_first), "L_last": ("window", self.L_last),
             "chi2": ("window", np.array([f.chi2 for f in self.fits])),
             "dof": ("window", np.array([f.dof for f in self.fits]))},
            coords={"L_mid": ("window", self.L_mid)})

    def to_dict(self) -> dict:
        return {k: np.asarray(getattr(self, k)).tolist()
                for k in ("L_mid", "L_first", "L_last", "z", "z_err")}


def z_windows(L, T, T_err, width=3, step=1, *, scale_errors=True) -> ZWindows:
    """z(L) by fitting ``T ∝ L^-(z-1)`` on windows of ``width`` consecutive sizes.

    Parameters
    ----------
    L, T, T_err : array_like, shape (n,)
        Sizes (sorted here), transmissions and their errors.
    width : int
        Points per window (>= 2; with 2 points the fit is exact and the error is the
        propagated one).
    step : int
        Shift between windows: 1 for sliding windows, ``width - 1`` for windows that
        share their end points, ``width`` for disjoint ones.

    Returns
    -------
    ZWindows
    """
    from .._validation import check_int

    L, T, T_err = _as_series(L, T, T_err)
    width = check_int("width", width, lo=2)
    step = check_int("step", step, lo=1)
    if width > L.size:
        raise ValueError(f"width must be <= the number of sizes ({L.size}), got {width}")
    o = np.argsort(L)
    L, T, T_err = L[o], T[o], T_err[o]
    fits, lo_, hi_ = [], [], []
    for s in range(0, L.size - width + 1, step):
        sl = slice(s, s + width)
        fits.append(fit_power_law(L[sl], T[sl], T_err[sl], scale_errors=scale_errors, cls=ZFit))
        lo_.append(L[s])
        hi_.append(L[s + width - 1])
    lo_, hi_ = np.array(lo_), np.array(hi_)
    return ZWindows(L_mid=(lo_ + hi_) / 2.0, L_first=lo_, L_last=hi_,
                    z=np.array([f.z for f in fits]), z_err=np.array([f.z_err for f in fits]),
                    fits=fits)


# ----------------------------------------------------------------------------- extrapolation length
@dataclass
class ZExtrapolatedFit:
    """A fit of ``T(L) = A (L + L_e)^-(z-1)``: a power law in L shifted by an extrapolation
    length ``L_e >= 0`` (the boundary layer of a slab, where the first and last steps
    make T fall more slowly than the bulk's power law).

    Attributes
    ----------
    z, z_err : float
    L_e, L_e_err : float
        Extrapolation length (units of r_min) and its 1-sigma error.
    prefactor : float
        ``A``.
    cov : ndarray, shape (3, 3)
        Covariance of ``(ln A, z, L_e)`` (after any scaling, as in :func:`fit_power_law`).
    chi2, dof, p_value, n_points, x_range, scale, method
        As in :class:`FitResult`; ``dof = n_points - 3``.
    at_bound : bool
        Whether L_e ended on its bound 0 (then its error is one-sided and the z of the
        plain power law is the answer).
    """

    z: float
    z_err: float
    L_e: float
    L_e_err: float
    prefactor: float
    cov: np.ndarray
    chi2: float
    dof: int
    p_value: float
    n_points: int
    x_range: tuple
    scale: float
    method: str
    at_bound: bool

    @property
    def chi2_red(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def predict(self, L):
        """``A (L + L_e)^-(z-1)``."""
        return self.prefactor * (np.asarray(L, float) + self.L_e) ** (1.0 - self.z)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["cov"] = np.asarray(self.cov).tolist()
        d["x_range"] = [float(v) for v in self.x_range]
        d["chi2_red"] = self.chi2_red
        return d


def fit_z_extrapolated(L, T, T_err, *, scale_errors=True) -> ZExtrapolatedFit:
    """Fit ``T(L) = A (L + L_e)^-(z-1)`` by weighted least squares of ``ln T``
    (``sigma_ln T = T_err / T``), with ``L_e >= 0``.

    The plain power law is the case L_e = 0.  A slab's transmission has this form in
    diffusion theory (L_e twice the extrapolation length, a few transport mean free paths)
    and the experiments on Lévy glasses fit their slabs with it; a power-law fit of data
    with L_e > 0 over sizes L that are not far above L_e reads a z that is too small.

    Parameters
    ----------
    L, T, T_err : array_like, shape (n,)
        Sizes (n >= 4 distinct), transmissions in (0, 1] and their errors (> 0).
    scale_errors : bool
        Multiply the covariance by ``chi2/dof`` when that exceeds 1.

    Returns
    -------
    ZExtrapolatedFit
    """
    from scipy.optimize import least_squares

    L, T, T_err = _as_series(L, T, T_err)
    if np.unique(L).size < 4:
        raise ValueError(f"a fit with an extrapolation length needs at least 4 distinct sizes, "
                         f"got {np.unique(L).size}")
    lT, sig = np.log(T), T_err / T
    start = fit_power_law(L, T, T_err, scale_errors=False)
    hi_Le = 10.0 * float(L.max())

    def resid(p):
        return (lT - p[0] + (p[1] - 1.0) * np.log(L + p[2])) / sig

    best = None
    for le0 in (0.0, 0.1 * float(L.min()), float(L.min()), 3.0 * float(L.min())):
        z0 = min(max(1.0 - start.exponent, 1.0 + 1e-6), 3.999)
        ln0 = float(np.mean(lT + (z0 - 1.0) * np.log(L + le0)))
        r = least_squares(resid, [ln0, z0, le0], bounds=([-np.inf, 1.0, 0.0], [np.inf, 4.0, hi_Le]),
                          method="trf", x_scale=[1.0, 0.1, max(1.0, float(L.min()))])
        if best is None or r.cost < best.cost:
            best = r
    p = best.x
    J = best.jac
    chi2 = float(np.sum(best.fun ** 2))
    dof = L.size - 3
    try:
        cov = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.nan)
    scale = 1.0
    if scale_errors and dof > 0 and chi2 / dof > 1.0:
        cov = cov * (chi2 / dof)
        scale = math.sqrt(chi2 / dof)
    at_bound = bool(p[2] <= 1e-9 * max(1.0, float(L.min())))
    return ZExtrapolatedFit(
        z=float(p[1]), z_err=float(math.sqrt(cov[1, 1])) if np.isfinite(cov[1, 1]) else float("nan"),
        L_e=0.0 if at_bound else float(p[2]), L_e_err=float(math.sqrt(cov[2, 2])) if cov[2, 2] >= 0 else float("nan"),
        prefactor=float(math.exp(p[0])), cov=cov, chi2=chi2, dof=dof,
        p_value=float(stats.chi2.sf(chi2, dof)) if dof > 0 else float("nan"), n_points=int(L.size),
        x_range=(float(L.min()), float(L.max())), scale=scale, method="wls-log-extrapolated",
        at_bound=at_bound)
