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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Collapse",
    "CollapseFit",
    "collapse_quality",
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
        :func:`collapse_quality` of the curves.
    """

    xs: list
    ys: list
    yerrs: list | None
    labels: list
    z: float
    kind: str = "custom"
    quality: float = field(default=float("nan"))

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


def collapse_prt(r_edges, p_rt, times, z, counts=False, labels=None):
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
    xs, ys, es = [], [], []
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
        else:
            dens = p
        xs.append(r / ell)
        ys.append(ell * dens)
    labs = list(labels) if labels is not None else [f"t={v:g}" for v in times]
    c = Collapse(xs=xs, ys=ys, yerrs=es if counts else None, labels=labs, z=z, kind="prt")
    c.quality = collapse_quality(c.xs, c.ys, c.yerrs)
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
    _, count = collapse_quality(best.xs, best.ys, best.yerrs, return_count=True)
    n_points = sum(len(x) for x in best.xs)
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
        zs = []
        for _ in range(int(n_boot)):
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
