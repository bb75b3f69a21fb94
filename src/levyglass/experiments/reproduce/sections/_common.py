"""Helpers shared by the analyses: z fits of transmission series, geometry series from
the store, the z tables beside the paper's, break points and log slopes.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from ...presets import (Preset, Scale, Series)
from ..output import _fig, _slug, _subplots
from ..stored import Results
from ..contents import Section, Table

log = logging.getLogger(__name__)


def _fit_z(ser, lo=0):
    """z over sizes ser['L'][lo:], over samples when there are several, else binomial."""
    from ....fitting.fits import fit_z, fit_z_samples

    sl = slice(lo, None)
    if ser["samples"] is not None:
        # sizes where no ray got through cannot enter a log-log fit; the error bar of the
        # others is at least the counting error of all their rays (fit_z_samples' floor)
        keep = np.flatnonzero(ser["transmitted"] > 0)
        keep = keep[keep >= (lo if lo >= 0 else len(ser["L"]) + lo)]
        return fit_z_samples(ser["L"][keep], ser["samples"][keep].T, floor=ser["T_err"][keep])
    return fit_z(ser["L"][sl], ser["transmitted"][sl], ser["n_rays"][sl])


def _fit_z_extrapolated(ser):
    """z and the extrapolation length L_e from T = A (L + L_e)^-(z-1) over every size with
    rays through, with the error bars of :func:`_fit_z` (over samples when there are
    several, at least the counting error)."""
    from ....fitting.fits import fit_z_extrapolated, samples_mean_sem

    keep = np.flatnonzero(ser["transmitted"] > 0)
    L = ser["L"][keep]
    if ser["samples"] is not None:
        T, err = samples_mean_sem(L, ser["samples"][keep].T, floor=ser["T_err"][keep])
    else:
        T, err = ser["T"][keep], ser["T_err"][keep]
    return fit_z_extrapolated(L, T, err)


def _large_lo(n, scale: Scale):
    """First index of the 'large L' fits: the scale's ``large_fit_points`` largest sizes."""
    k = scale.large_fit_points
    return 0 if k <= 0 or k >= n else n - k


def _zdict(fr):
    return {"z": fr.z, "z_err": fr.z_err, "chi2_red": fr.chi2_red, "L_range": list(fr.x_range)}


def _transmit_series_of(p: Preset, scale, alpha=None):
    return [s for s in p.series(scale, alpha) if s.kind == "transmit"]


def transmission_series_panel(sec: Section, res: Results, scale, alpha, out: Path, large=False, title=None):
    """T(L) panel + z fits for every transmit series of the preset."""
    fig, (ax,) = _subplots()
    zs = {}
    for s in _transmit_series_of(sec.preset, scale, alpha):
        ser = res.T_series(s)
        lo = _large_lo(len(ser["L"]), scale) if large else 0
        fr = _fit_z(ser, lo)
        zs[s] = (fr, ser)
        h = ax.errorbar(ser["L"], ser["T"], ser["T_err"], fmt="o", ms=4, label=f"{s.label()}: z={fr.z:.2f}±{fr.z_err:.2f}")
        xx = np.geomspace(ser["L"][lo], ser["L"][-1], 50)
        ax.plot(xx, fr.predict(xx), "-", color=h[0].get_color(), lw=1)
        sec.numbers[s.label()] = _zdict(fr)
    ax.set(xscale="log", yscale="log", xlabel="L", ylabel="T(L)", title=title or sec.preset.title)
    ax.legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    return zs


def geometry_series_dataset(res: Results, s: Series, scale):
    sizes = s.sizes(scale)
    g = [res.geometry(s, r) for r in sizes]
    L = np.array([s.rs * r for r in sizes])
    import xarray as xr

    ds = xr.Dataset({k: ("L", np.array([x[k] for x in g], float))
                     for k in ("f", "phi", "va", "eps", "placed", "skipped", "phi_err")},
                    coords={"L": L, "r_max": ("L", np.array(sizes, float))})
    ds.attrs.update(alpha=s.alpha, rs=s.rs, method=s.method, fill=-1.0 if s.fill is None else s.fill)
    return ds


def _va_all_radii(s: Series, r_max: float) -> float:
    """V/A of every radius of eq. (1) that maximal filling of this size would try."""
    from ....geometry.measures import va_sampled
    from ....geometry.radii import n_for_coverage
    from ....geometry.radii import radii

    lx = s.rs * r_max
    n = n_for_coverage(r_max, s.alpha, lx * s.aspect * lx)
    return float(va_sampled(radii(n, r_max, s.alpha)))


def _geometry_series_of(p, scale, alpha=None):
    return [s for s in p.series(scale, alpha) if s.kind == "geometry"]


def _break_point(L, y, min_points=3):
    """Index k of the break of the best two-segment power law of y(L) (segments [0, k] and
    [k, n), each of at least ``min_points`` sizes): least squares in log-log."""
    x, v = np.log(np.asarray(L, float)), np.log(np.asarray(y, float))
    n = len(x)
    best, kb = math.inf, n // 2
    for k in range(min_points - 1, n - min_points + 1):
        r = 0.0
        for sl in (slice(0, k + 1), slice(k, n)):
            c = np.polyfit(x[sl], v[sl], 1)
            r += float(np.sum((np.polyval(c, x[sl]) - v[sl]) ** 2))
        if r < best:
            best, kb = r, k
    return kb


def _T_dataset(ser, s):
    import xarray as xr

    ds = xr.Dataset({"T": ("L", ser["T"]), "T_err": ("L", ser["T_err"]),
                     "transmitted": ("L", ser["transmitted"]), "n_rays": ("L", ser["n_rays"])},
                    coords={"L": ser["L"]})
    ds.attrs.update(alpha=s.alpha, rs=s.rs, mfp=s.mfp, fill=-1.0 if s.fill is None else s.fill)
    return ds


def _large_note(scale, why):
    if scale.large_fit_points <= 0:
        return (f"Fits over all sizes ({why}; at {scale.name} scale the largest sizes alone would "
                "leave errors above 0.05).")
    return f"Fits over the {scale.large_fit_points} largest sizes ({why})."


def _table_z(sec, res, scale, out, alpha, rowkey, colkey, large, group):
    """A z table beside the paper's, drawn as z against alpha: ours filled with error bars,
    the paper's open, one colour per column (the T(L) curves are in the data files)."""
    zs = {}
    for s in _transmit_series_of(sec.preset, scale, alpha):
        ser = res.T_series(s)
        fr = _fit_z(ser, _large_lo(len(ser["L"]), scale) if large else 0)
        zs[s] = (fr, ser)
        sec.numbers[s.label()] = _zdict(fr)
    t = Table(sec.preset.id, sec.preset.title)
    for s, (fr, ser) in zs.items():
        row, col = rowkey(s), colkey(s)
        t.add({"alpha": s.alpha, "rs": s.rs, "mfp": s.mfp, "fill": s.fill},
              sec.preset.paper.get((row, col)), fr.z, fr.z_err,
              L_min=float(fr.x_range[0]), L_max=float(fr.x_range[1]), chi2_red=fr.chi2_red)
    sec.tables.append(t)
    fig, (ax,) = _subplots(size=(5.6, 4.0))
    groups = {}
    for s_ in zs:
        groups.setdefault(group(s_), []).append(s_)
    for i, (name, ss) in enumerate(groups.items()):
        ss = sorted(ss, key=lambda s_: s_.alpha)
        a = np.array([s_.alpha for s_ in ss]) + 0.012 * (i - (len(groups) - 1) / 2)
        ax.errorbar(a, [zs[s_][0].z for s_ in ss], [zs[s_][0].z_err for s_ in ss], fmt="o-", ms=4,
                    color=f"C{i}", label=f"ours, {name}")
        pv = [sec.preset.paper.get((rowkey(s_), colkey(s_))) for s_ in ss]
        m = np.array([v is not None for v in pv])
        if m.any():
            ax.plot(a[m], [v for v in pv if v is not None], "s--", mfc="none", ms=6, lw=0.7,
                    color=f"C{i}", label=f"paper, {name}")
    ax.axhline(2, ls=":", color="k", lw=0.8)
    L_max = max(float(fr.x_range[1]) for fr, _ in zs.values())
    ax.set(xlabel="alpha", ylabel="z", title=f"{sec.preset.title}; ours up to L = {L_max:g}")
    ax.legend(fontsize=6, ncol=2)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, f"{sec.preset.what} Filled: ours (fits of T(L) ∝ L^-(z-1), ±1σ); "
                            "open: the paper's table; dotted: z = 2."))
    for s, (fr, ser) in zs.items():
        sec.data[f"T_{_slug(s.label())}"] = _T_dataset(ser, s)
    return t


def _log_slope(L, y):
    """Least-squares slope of log y against log L."""
    return float(np.polyfit(np.log(L), np.log(y), 1)[0])
