"""Data collapses of time-resolved transmission and P(r, t), and the z ansätze (paper §IV B-C).

Why this module exists: the paper checks its dynamical exponent z by collapsing curves
measured at different sizes or times onto one scaling function (Fig. prt_T_t), and it
compares z(alpha_eff) with two ansätze (Fig. z_alpha_eff).  A collapse judged by eye
cannot be reproduced; here it gets a number (:func:`collapse_quality`) and the z that
minimises it (:func:`fit_z_collapse`), with an error bar.

The two scaling forms:

* Time-resolved transmission (eq. scaling_Tlt): ``T(t, L) = L^eta f~(L / l(t))`` with
  ``l(t) = t^(1/z)`` and ``eta = 1 - 2z``.  Here ``T(t, L)`` is a probability *density* in
  t (transmitted rays per injected ray per unit time): integrating over t with
  ``t = L^z u`` gives ``T(L) = L^(eta + z) ∫ f~(u^(-1/z)) du ∝ L^(1-z)``, the total
  transmission, which is what fixes ``eta = 1 - 2z``.  Since ``L / l(t)`` is a function of
  ``u = t / L^z``, the collapse plots ``y = L^(2z-1) T(t, L)`` against ``x = t / L^z``.
* Spreading (eq. prt_scaling): ``P(r, t) = l(t)^-1 f(r / l(t))``, a density in r (so
  ``∫ P dr = 1``): plot ``y = t^(1/z) P(r, t)`` against ``x = r / t^(1/z)``.

The quality measure (Bhattacharjee & Seno, J. Phys. A 34, 6375 (2001); with error bars in
the normalisation of Houdayer & Hartmann, PRB 70, 014418 (2004)) works in log space: each
point of curve p that falls inside the x range of curve q is compared with q linearly
interpolated in (ln x, ln y); the measure is the mean squared difference of ln y over all
such (point, other curve) pairs, divided by the summed variances of the two ln y values
when errors are known.  With errors, a collapse that is perfect within noise scores about
1; without errors the measure is the bare mean squared log deviation.  Only overlapping
x ranges count, so a z that slides the curves apart (no overlap) scores ``inf``.

That point measure treats bin values as point values at bin centres, so its result depends on
how the bins of different curves fall on each other.  For P(r, t) on log-spaced times (step
tau in ln t) and log-spaced r bins (step delta in ln r), the rescaled bins of every time land
exactly on those of the others at z = tau / (k delta): there the interpolation vanishes, the
interpolated error bars are at their largest, and the measure has a cusp-like minimum
whatever the data (the reproduction once reported z = tau/(2 delta) = 1.774 for three unrelated
series).  :func:`collapse_prt` therefore judges its collapse with
:func:`collapse_quality_binned`, which never compares bin values with each other: it fits all
curves at once with one common scaling function and compares every bin's *count* with the
model's *integral over that bin's own rescaled interval*.  The model is the cumulative
distribution of x = r / l(t), a cubic spline in ln x with knots on a fixed lattice (not tied
to any curve's bins), so a curve's expected counts are ``N_t (G(ln x_b) - G(ln x_a))``,
linear in the spline coefficients and exact for every bin whatever its position.  The
measure is the Pearson chi-square per degree of freedom of that weighted least-squares fit
(Poisson variances from the model), over the bins of each curve that lie inside another
curve's support.  A linear model fitted to unbiased data has E[chi2] = dof whatever the
design, so when the curves collapse the measure is about 1 at any alignment of the bins, and
a wrong z shows up as excess chi-square from the overlapping bins only; the bin lattice plays
no role beyond the (small, smooth) bias of the spline.  Two details keep the measure smooth
in z, so that no alignment can give it a kink: bins enter the overlap with a C^1 taper in
their depth inside the other curve's support (instead of one by one), and a tiny P-spline
difference penalty ties a B-spline that the overlap has only begun to reach to its
neighbours (instead of letting it absorb one bin the moment it appears).  On the package's
own grids (tests/fitting/test_collapse.py) the relative dip of the measure at tau/(2 delta) is at most
3e-4 where the point measure dips by 1.4-2 %, and fits recover z at and away from that ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Collapse",
    "CollapseFit",
    "collapse_quality",
    "collapse_quality_binned",
    "collapse_time_transmission",
    "collapse_prt",
    "fit_z_collapse",
    "z_ansatz",
    "z_levy_lorentz",
]


# ----------------------------------------------------------------------------- ansätze
def z_ansatz(alpha):
    """Heuristic ansatz of deterministic Lévy fractals: ``z = 2/(2 - alpha)`` for alpha < 1,
    else 2 (Buonsante et al. 2011; paper Figs. z_L_fmax, z_alpha_eff)."""
    a = np.asarray(alpha, dtype=float)
    out = np.where(a < 1, 2.0 / (2.0 - np.minimum(a, 1.0)), 2.0)
    return float(out) if out.ndim == 0 else out


def z_levy_lorentz(alpha):
    """Exact 1d Lévy-Lorentz gas: ``z = 1 + alpha`` for alpha < 1, else 2."""
    a = np.asarray(alpha, dtype=float)
    out = np.where(a < 1, 1.0 + a, 2.0)
    return float(out) if out.ndim == 0 else out


# ----------------------------------------------------------------------------- collapse data
@dataclass
class Collapse:
    """Rescaled curves, ready to be judged or drawn.

    Attributes
    ----------
    xs, ys : list of ndarray
        Rescaled abscissae and ordinates, one array per curve (positive, finite).
    yerrs : list of ndarray or None
        1-sigma errors of ``ys`` (same rescaling), or None.
    labels : list of str
    z : float
        The exponent used for the rescaling.
    kind : str
        ``"transmission"``, ``"prt"`` or ``"custom"``.
    quality : float
        Collapse measure of the curves: :func:`collapse_quality_binned` when the bins are
        known (``x_edges``, ``masses``), else :func:`collapse_quality`.
    x_edges, masses : list of ndarray or None
        Binned data behind the curves (:func:`collapse_prt`): the rescaled bin edges of
        each curve and the walkers (``counted``) or probability in each bin.
    counted : bool
        Whether ``masses`` are counts (Poisson errors known).
    """

    xs: list
    ys: list
    yerrs: list | None
    labels: list
    z: float
    kind: str = "custom"
    quality: float = field(default=float("nan"))
    x_edges: list | None = None
    masses: list | None = None
    counted: bool = False

    @property
    def binned(self) -> bool:
        return self.x_edges is not None and self.masses is not None

    def measure(self, masses=None, return_count=False):
        """The collapse measure, optionally with other ``masses`` (bootstrap replicas)."""
        if self.binned:
            return collapse_quality_binned(self.x_edges, self.masses if masses is None else masses,
                                           counts=self.counted, return_count=return_count)
        return collapse_quality(self.xs, self.ys, self.yerrs, return_count=return_count)

    def to_dataset(self):
        """A long-format ``xarray.Dataset`` (dimension ``point``, with a ``curve`` index)."""
        import xarray as xr

        curve = np.concatenate([np.full(len(x), i) for i, x in enumerate(self.xs)])
        data = {"x": ("point", np.concatenate(self.xs)), "y": ("point", np.concatenate(self.ys)),
                "curve": ("point", curve)}
        if self.yerrs is not None:
            data["y_err"] = ("point", np.concatenate(self.yerrs))
        ds = xr.Dataset(data)
        ds.attrs.update(z=self.z, kind=self.kind, quality=self.quality,
                        labels=list(map(str, self.labels)))
        return ds


def _clean_curves(xs, ys, yerrs):
    if len(xs) != len(ys):
        raise ValueError(f"xs and ys must hold the same number of curves, got {len(xs)} and {len(ys)}")
    if yerrs is not None and len(yerrs) != len(xs):
        raise ValueError("yerrs must hold one array per curve")
    out = []
    for i in range(len(xs)):
        x = np.asarray(xs[i], float).ravel()
        y = np.asarray(ys[i], float).ravel()
        if x.shape != y.shape:
            raise ValueError(f"curve {i}: x and y have different lengths ({x.size}, {y.size})")
        e = None if yerrs is None else np.asarray(yerrs[i], float).ravel()
        if e is not None and e.shape != y.shape:
            raise ValueError(f"curve {i}: yerr has the wrong length")
        m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        if e is not None:
            m &= np.isfinite(e) & (e > 0)
        lx = np.log(x[m])
        ly = np.log(y[m])
        le = None if e is None else e[m] / y[m]
        o = np.argsort(lx)
        out.append((lx[o], ly[o], None if le is None else le[o]))
    return out


def collapse_quality(xs, ys, yerrs=None, *, min_overlap=2, return_count=False):
    """How well several curves lie on one: small is good (see the module docstring).

    Parameters
    ----------
    xs, ys : sequence of array_like
        One (x, y) array pair per curve; non-positive or non-finite points are ignored.
    yerrs : sequence of array_like, optional
        1-sigma errors of y; the measure is then a reduced chi-square (about 1 for a
        collapse that is perfect within noise).
    min_overlap : int
        A pair of curves contributes only when at least this many points of one fall
        inside the x range of the other.
    return_count : bool
        Also return the number of (point, other curve) comparisons.

    Returns
    -------
    float
        ``inf`` when no pair of curves overlaps.
    """
    curves = _clean_curves(xs, ys, yerrs)
    if len(curves) < 2:
        raise ValueError("a collapse needs at least two curves")
    total = 0.0
    count = 0
    for p, (lxp, lyp, lep) in enumerate(curves):
        for q, (lxq, lyq, leq) in enumerate(curves):
            if p == q or lxq.size < 2 or lxp.size == 0:
                continue
            m = (lxp >= lxq[0]) & (lxp <= lxq[-1])
            k = int(m.sum())
            if k < min_overlap:
                continue
            xi = lxp[m]
            yq = np.interp(xi, lxq, lyq)
            d2 = (lyp[m] - yq) ** 2
            if lep is not None:
                # error of the interpolated value: interpolate the (log) errors in quadrature
                j = np.clip(np.searchsorted(lxq, xi), 1, lxq.size - 1)
                w = (xi - lxq[j - 1]) / (lxq[j] - lxq[j - 1])
                var_q = (1 - w) ** 2 * leq[j - 1] ** 2 + w**2 * leq[j] ** 2
                d2 = d2 / (lep[m] ** 2 + var_q)
            total += float(d2.sum())
            count += k
    q = total / count if count else math.inf
    return (q, count) if return_count else q


#: knot spacing of the spline model, in units of the median bin width in ln x; not a whole
#: number, so that the knot lattice does not repeat with the bin lattice of aligned curves
KNOT_BINS = 1.5
#: difference penalty on the spline coefficients (P-spline), relative to the mean diagonal of
#: the data's normal matrix, and its order: it ties the coefficient of a B-spline that the
#: overlap has only begun to reach to its neighbours, so the fit changes smoothly with z
PENALTY = 1e-7
PENALTY_ORDER = 3
#: width of the taper by which bins enter the overlap, in knot spacings
TAPER = 2.0
#: iterations of the reweighted fit (variances from the previous model)
_IRLS = 3


def _binned_curves(x_edges, masses):
    """Per curve: ln edges (a, b) and masses of its support bins, and its total."""
    if len(x_edges) != len(masses):
        raise ValueError(f"x_edges and masses must hold the same number of curves, "
                         f"got {len(x_edges)} and {len(masses)}")
    out = []
    for i, (e, m) in enumerate(zip(x_edges, masses)):
        e = np.asarray(e, float).ravel()
        m = np.asarray(m, float).ravel()
        if e.size != m.size + 1:
            raise ValueError(f"curve {i}: {m.size} bins need {m.size + 1} edges, got {e.size}")
        if np.any(~np.isfinite(m)) or np.any(m < 0):
            raise ValueError(f"curve {i}: masses must be finite and >= 0")
        if np.any(np.diff(e) <= 0):
            raise ValueError(f"curve {i}: edges must increase")
        total = float(m.sum())
        ok = e[:-1] > 0                      # a bin starting at r = 0 has no ln x
        nz = np.flatnonzero((m > 0) & ok)
        if total <= 0 or nz.size == 0:
            out.append(None)
            continue
        # the support: first to last occupied bin (fixed in r, so the same at every z)
        j = np.arange(nz[0], nz[-1] + 1)
        out.append((np.log(e[j]), np.log(e[j + 1]), m[j], total))
    return out


def collapse_quality_binned(x_edges, masses, *, counts=True, knot_spacing=None, degree=3,
                            return_count=False):
    """Collapse measure of binned curves from one common bin-integrated model (module docstring).

    Parameters
    ----------
    x_edges : sequence of array_like
        Rescaled bin edges of each curve (e.g. ``r_edges / l(t)``); bins starting at 0 are
        left out.
    masses : sequence of array_like
        What each bin holds: walker counts (``counts`` True) or probabilities.  Each curve is
        normalised by its own sum, over all its bins.
    counts : bool
        With counts the measure is a Pearson chi-square per degree of freedom (Poisson
        variances from the model, floored at one walker): about 1 for a collapse perfect
        within noise.  Without, the masses are treated as counts in units of the smallest
        positive mass, and the measure is only relative.
    knot_spacing : float, optional
        Knot spacing of the spline in ln x; default :data:`KNOT_BINS` times the median
        bin width in ln x (bin widths in ln x do not change under rescaling, so neither
        does the default).
    degree : int
        Spline degree of the cumulative distribution.
    return_count : bool
        Also return the number of bins compared.

    Returns
    -------
    float
        ``inf`` when no bin of one curve lies inside another curve's support, or when the
        model has as many parameters as there are bins.
    """
    from scipy.interpolate import BSpline
    from scipy.linalg import eig_banded

    if len(x_edges) < 2:
        raise ValueError("a collapse needs at least two curves")
    curves = _binned_curves(x_edges, masses)
    if not counts:
        pos = [c[2][c[2] > 0].min() for c in curves if c is not None]
        unit = min(pos) if pos else 1.0
        curves = [None if c is None else (c[0], c[1], c[2] / unit, c[3] / unit) for c in curves]
    if knot_spacing is None:
        widths = np.concatenate([c[1] - c[0] for c in curves if c is not None])
        knot_spacing = KNOT_BINS * float(np.median(widths))
    h = float(knot_spacing)
    if not h > 0:
        raise ValueError(f"knot_spacing must be > 0, got {knot_spacing}")
    # a bin counts with weight omega = smoothstep(depth / (TAPER h)), its depth inside the
    # support of another curve: bins slide in and out of the overlap smoothly as z changes,
    # so the measure is continuous (and C^1) in z instead of jumping bin by bin
    width = TAPER * h
    sup = [(c[0][0], c[1][-1]) if c is not None else None for c in curves]
    ua, ub, n, tot, om = [], [], [], [], []
    for i, c in enumerate(curves):
        if c is None:
            continue
        a, b, m, total = c
        depth = np.full(a.size, -np.inf)
        for j, sj in enumerate(sup):
            if j != i and sj is not None:
                depth = np.maximum(depth, np.minimum(a - sj[0], sj[1] - b))
        x = np.clip(depth / width, 0.0, 1.0)
        w = x * x * (3.0 - 2.0 * x)
        use = w > 0
        if use.any():
            ua.append(a[use]), ub.append(b[use]), n.append(m[use]), om.append(w[use])
            tot.append(np.full(int(use.sum()), total))
    nfail = (math.inf, 0) if return_count else math.inf
    if len(ua) < 2:
        return nfail
    ua, ub, n, tot, om = map(np.concatenate, (ua, ub, n, tot, om))
    k = int(degree)
    lo, hi = float(ua.min()), float(ub.max())
    knots = h * np.arange(math.floor(lo / h) - k, math.ceil(hi / h) + k + 1)
    A = (BSpline.design_matrix(ub, knots, k) - BSpline.design_matrix(ua, knots, k)).tocsr()
    A = A[:, np.flatnonzero(np.diff(A.tocsc().indptr) > 0)]
    nnz_row = np.diff(A.indptr)
    A.data *= np.repeat(tot, nnz_row)
    # a row spans a few neighbouring B-splines, so A^T W A is banded: a banded eigensolver
    # gives its pseudo-inverse cheaply (null directions: the constant, i.e. the sum of all
    # B-splines, and stretches of ln x without bins)
    rows, cols = (A.T @ A).nonzero()
    ncol = A.shape[1]
    nd = min(PENALTY_ORDER, ncol - 1)
    band = max(int(np.max(np.abs(rows - cols))) if rows.size else 0, nd)
    D = np.diff(np.eye(ncol), nd, axis=0)
    DtD = D.T @ D
    v = np.maximum(n, 1.0)
    for _ in range(_IRLS):
        sw = np.sqrt(om / v)
        Aw = A.copy()
        Aw.data *= np.repeat(sw, nnz_row)
        M = (Aw.T @ Aw).toarray()
        M += (PENALTY * np.trace(M) / ncol) * DtD
        ab = np.zeros((band + 1, M.shape[0]))
        for d in range(band + 1):
            ab[band - d, d:] = np.diagonal(M, d)
        lam, V = eig_banded(ab)
        ok = lam > 1e-10 * lam[-1]
        V, lam = V[:, ok], lam[ok]
        coef = V @ ((V.T @ (Aw.T @ (n * sw))) / lam)
        mu = A @ coef
        v = np.maximum(mu, 1.0)
    # degrees of freedom: sum of omega (1 - leverage), leverages of the weighted fit (their
    # sum is the rank); with omega = 0 or 1 this is the usual bins - parameters
    lev = np.sum((Aw @ V) ** 2 / lam, axis=1)
    dof = float(np.sum(om * (1.0 - lev)))
    if not dof > 0.5:
        return nfail
    q = float(np.sum(om * (n - mu) ** 2 / v)) / dof
    return (q, int(n.size)) if return_count else q


def _edges_list(edges, n_curves, lengths, name):
    """One edge array per curve, from a shared 1-d array or a sequence of arrays."""
    if len(edges) and np.ndim(edges[0]) == 0:
        shared = np.asarray(edges, float)
        return [shared] * n_curves
    out = [np.asarray(x, float).ravel() for x in edges]
    if len(out) != n_curves:
        raise ValueError(f"{name}: give one edge array for all curves or one per curve")
    for i, (ed, n) in enumerate(zip(out, lengths)):
        if ed.size != n + 1:
            raise ValueError(f"{name}[{i}] must have {n + 1} edges, got {ed.size}")
    return out


def _centres(edges, log=True):
    if log and edges[0] > 0:
        return np.sqrt(edges[:-1] * edges[1:])
    return 0.5 * (edges[:-1] + edges[1:])


def collapse_time_transmission(t_edges, hists_by_L, L, z, n_rays=None, labels=None):
    """Rescale time-resolved transmission histograms for the collapse of eq. scaling_Tlt.

    ``x = t / L^z`` and ``y = L^(2z-1) T(t, L)``, with ``T(t, L)`` the transmitted
    probability density in t (module docstring).

    Parameters
    ----------
    t_edges : array_like
        Bin edges in t, shared by all L, or one edge array per L.
    hists_by_L : sequence of array_like
        One histogram per L.  With ``n_rays`` these are transmitted *counts* (Poisson
        errors are attached); without, they are transmitted fractions per bin (counts /
        rays injected, no errors).  Every histogram must be normalised by the rays
        *injected* at its L, not by those transmitted, or the L^(2z-1) factor is wrong.
    L : array_like
        Slab thickness of each histogram.
    z : float
        Trial dynamical exponent (> 0).
    n_rays : int or array_like, optional
        Rays injected at each L.
    labels : sequence of str, optional

    Returns
    -------
    Collapse
    """
    z = float(z)
    if not z > 0:
        raise ValueError(f"z must be > 0, got {z}")
    L = np.asarray(L, float).ravel()
    hists = [np.asarray(h, float).ravel() for h in hists_by_L]
    if len(hists) != L.size:
        raise ValueError(f"need one histogram per L: {len(hists)} histograms, {L.size} sizes")
    if np.any(~np.isfinite(L)) or np.any(L <= 0):
        raise ValueError("L must be finite and > 0")
    edges = _edges_list(t_edges, L.size, [h.size for h in hists], "t_edges")
    if n_rays is not None:
        N = np.broadcast_to(np.asarray(n_rays, float), L.shape)
        if np.any(N <= 0):
            raise ValueError("n_rays must be > 0")
    xs, ys, es = [], [], []
    for i, (h, ed) in enumerate(zip(hists, edges)):
        if ed.size != h.size + 1:
            raise ValueError(f"histogram {i} has {h.size} bins but {ed.size} edges")
        dt = np.diff(ed)
        if np.any(dt <= 0):
            raise ValueError("t_edges must increase")
        t = _centres(ed)
        fac = L[i] ** (2 * z - 1)
        if n_rays is not None:
            dens = h / (N[i] * dt)
            err = np.sqrt(h) / (N[i] * dt)
            es.append(fac * err)
        else:
            dens = h / dt
        xs.append(t / L[i] ** z)
        ys.append(fac * dens)
    labs = list(labels) if labels is not None else [f"L={v:g}" for v in L]
    c = Collapse(xs=xs, ys=ys, yerrs=es if n_rays is not None else None, labels=labs, z=z,
                 kind="transmission")
    c.quality = collapse_quality(c.xs, c.ys, c.yerrs)
    return c


def collapse_prt(r_edges, p_rt, times, z, counts=False, labels=None, measure=True):
    """Rescale P(r, t) for the collapse of eq. prt_scaling: ``x = r / t^(1/z)``, ``y = t^(1/z) P``.

    Parameters
    ----------
    r_edges : array_like
        Bin edges in r, shared by all times or one array per time.
    p_rt : sequence of array_like or 2-d array, shape (n_times, n_bins)
        P(r, t) as a density in r (``sum P dr = 1`` at each t), or raw walker counts per
        bin when ``counts`` is True (then each row is normalised to unit integral and
        Poisson errors are attached).
    times : array_like
        The time of each row (> 0).
    z : float
        Trial dynamical exponent (> 0).
    counts : bool
    labels : sequence of str, optional
    measure : bool
        Compute ``quality`` (:func:`collapse_quality_binned` on the bins); False leaves it
        NaN (the bootstrap of :func:`fit_z_collapse` judges replicas, not the data).

    Returns
    -------
    Collapse
    """
    z = float(z)
    if not z > 0:
        raise ValueError(f"z must be > 0, got {z}")
    times = np.asarray(times, float).ravel()
    rows = [np.asarray(p, float).ravel() for p in p_rt]
    if len(rows) != times.size:
        raise ValueError(f"need one row of P(r, t) per time: {len(rows)} rows, {times.size} times")
    if np.any(~np.isfinite(times)) or np.any(times <= 0):
        raise ValueError("times must be finite and > 0")
    edges = _edges_list(r_edges, times.size, [p.size for p in rows], "r_edges")
    xs, ys, es, xe, ms = [], [], [], [], []
    for i, (p, ed) in enumerate(zip(rows, edges)):
        if ed.size != p.size + 1:
            raise ValueError(f"row {i} has {p.size} bins but {ed.size} edges")
        dr = np.diff(ed)
        if np.any(dr <= 0):
            raise ValueError("r_edges must increase")
        r = _centres(ed, log=ed[0] > 0)
        ell = times[i] ** (1.0 / z)
        if counts:
            tot = p.sum()
            if tot <= 0:
                raise ValueError(f"row {i} holds no walkers")
            dens = p / (tot * dr)
            es.append(ell * np.sqrt(p) / (tot * dr))
            ms.append(p)
        else:
            dens = p
            ms.append(np.where(np.isfinite(p) & (p > 0), p, 0.0) * dr)
        xs.append(r / ell)
        ys.append(ell * dens)
        xe.append(ed / ell)
    labs = list(labels) if labels is not None else [f"t={v:.3g}" for v in times]
    c = Collapse(xs=xs, ys=ys, yerrs=es if counts else None, labels=labs, z=z, kind="prt",
                 x_edges=xe, masses=ms, counted=bool(counts))
    if measure:
        c.quality = c.measure()
    return c


# ----------------------------------------------------------------------------- fitting z
@dataclass
class CollapseFit:
    """The z that collapses a data set best.

    Attributes
    ----------
    z, z_err : float
    quality : float
        Collapse measure at ``z``.
    z_grid, quality_grid : ndarray
        The scan.
    n_compared : int
        Number of comparisons entering the measure at ``z``.
    method : str
        How ``z_err`` was found (``"curvature"`` or ``"bootstrap"``).
    collapse : Collapse
        The collapse at ``z``.
    """

    z: float
    z_err: float
    quality: float
    z_grid: np.ndarray
    quality_grid: np.ndarray
    n_compared: int
    method: str
    collapse: Collapse | None = None

    def to_dict(self) -> dict:
        return {"z": self.z, "z_err": self.z_err, "quality": self.quality,
                "n_compared": self.n_compared, "method": self.method,
                "z_grid": np.asarray(self.z_grid).tolist(),
                "quality_grid": np.asarray(self.quality_grid).tolist()}


def _minimise(qfun, lo, hi, n_grid):
    from scipy.optimize import minimize_scalar

    grid = np.linspace(lo, hi, n_grid)
    vals = np.array([qfun(z) for z in grid])
    if not np.any(np.isfinite(vals)):
        raise ValueError(f"no z in [{lo}, {hi}] makes the curves overlap: widen z_bounds")
    i = int(np.nanargmin(np.where(np.isfinite(vals), vals, np.inf)))
    a = grid[max(i - 1, 0)]
    b = grid[min(i + 1, n_grid - 1)]
    if b > a:
        res = minimize_scalar(qfun, bounds=(a, b), method="bounded",
                              options={"xatol": 1e-6 * max(1.0, abs(grid[i]))})
        zbest, qbest = (float(res.x), float(res.fun)) if res.fun <= vals[i] else (grid[i], vals[i])
    else:
        zbest, qbest = grid[i], vals[i]
    return float(zbest), float(qbest), grid, vals


def fit_z_collapse(collapse, *args, z_bounds=(1.0, 3.0), n_grid=41, error="auto",
                   n_boot=50, seed=0, **kwargs) -> CollapseFit:
    """The z minimising the collapse measure, with an error bar.

    Parameters
    ----------
    collapse : callable
        ``collapse(*args, z=z, **kwargs) -> Collapse``, e.g.
        :func:`collapse_time_transmission` or :func:`collapse_prt`.
    *args, **kwargs
        Passed to ``collapse``.
    z_bounds : (float, float)
        Range scanned on ``n_grid`` points, then refined by a bounded 1-d minimiser.
    error : {"auto", "curvature", "bootstrap"}
        ``"auto"`` (default) is the bootstrap when the collapse has error bars, else the
        curvature.  ``"curvature"``: treat ``N * Q(z) / Q_min`` as a chi-square with N the number of
        points compared (the residual scatter at the optimum taken as the noise level, as
        in a fit scaled by chi2/dof) and take the z interval where it rises by 1, from a
        parabola through the minimum.  ``"bootstrap"`` (needs error bars in the
        collapse): redraw every point as ``y * exp(N(0, sigma_ln y))`` ``n_boot`` times,
        refit, and take the standard deviation of z.  Points compared against several
        curves are not independent, so both are estimates; the bootstrap is the safer
        (on 40 synthetic Poisson data sets of 4 curves the bootstrap 1-sigma interval
        covered the true z 24 times, pull standard deviation 1.02, while the curvature
        interval covered it only 9 times: treat the curvature error as a lower bound).
        For binned P(r, t) counts (:func:`collapse_prt` with ``counts``) the measure is the
        binned chi-square per dof, the curvature error uses the number of bins compared, and
        the bootstrap redraws every bin as Poisson(count) (on 18 synthetic data sets of 12
        times x 2000 walkers on the quick grid, bootstrap pulls had rms 0.96, all |pull| < 2).
    n_boot, seed : int
        Bootstrap replicas and seed.

    Returns
    -------
    CollapseFit
    """
    lo, hi = map(float, z_bounds)
    if not (0 < lo < hi):
        raise ValueError(f"z_bounds must satisfy 0 < lo < hi, got {z_bounds}")
    if error not in ("auto", "curvature", "bootstrap"):
        raise ValueError(f"error must be 'auto', 'curvature' or 'bootstrap', got {error!r}")

    def build(z):
        return collapse(*args, z=z, **kwargs)

    def qfun(z):
        return build(z).quality

    zbest, qbest, grid, vals = _minimise(qfun, lo, hi, n_grid)
    best = build(zbest)
    _, count = best.measure(return_count=True)
    # binned measure: the chi-square has `count` bins; point measure: one term per point
    n_points = count if best.binned else sum(len(x) for x in best.xs)
    if error == "auto":
        error = "bootstrap" if best.yerrs is not None else "curvature"
    if error == "curvature":
        # parabola through Q at zbest +- h
        h = max((hi - lo) / (n_grid - 1) / 4.0, 1e-4)
        qm, qp = qfun(zbest - h), qfun(zbest + h)
        curv = (qp - 2 * qbest + qm) / h**2
        if not (np.isfinite(curv) and curv > 0 and qbest > 0):
            z_err = float("nan")
        else:
            # N (Q(z) - Q_min) / Q_min = 1  ->  dz = sqrt(2 Q_min / (N Q''))
            z_err = math.sqrt(2.0 * qbest / (n_points * curv))
    else:
        if best.yerrs is None:
            raise ValueError("error='bootstrap' needs a collapse with error bars (counts)")
        rng = np.random.default_rng(seed)
        lazy = collapse is collapse_prt
        zs = []
        for _ in range(int(n_boot)):
            if best.binned and best.counted:
                # binned counts: redraw every bin as Poisson(count) (its whole row with it)
                reps = [rng.poisson(np.asarray(m, float)).astype(float) for m in best.masses]

                def qb(z, reps=reps):
                    c = collapse(*args, z=z, **{**kwargs, "measure": False}) if lazy else build(z)
                    return c.measure(masses=reps)
            else:
                factors = [np.exp(rng.normal(0.0, np.where(y > 0, e / np.where(y > 0, y, 1), 0.0)))
                           for y, e in zip(best.ys, best.yerrs)]

                def qb(z, factors=factors):
                    c = build(z)
                    return collapse_quality(c.xs, [y * f for y, f in zip(c.ys, factors)], c.yerrs)

            zb, _, _, _ = _minimise(qb, max(lo, zbest - 0.25 * (hi - lo)),
                                    min(hi, zbest + 0.25 * (hi - lo)), max(11, n_grid // 3))
            zs.append(zb)
        z_err = float(np.std(zs, ddof=1))
    return CollapseFit(z=zbest, z_err=z_err, quality=qbest, z_grid=grid, quality_grid=vals,
                       n_compared=int(count), method=error, collapse=best)
