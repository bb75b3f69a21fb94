"""``levyglass reproduce``: rerun the paper's figures and tables and write a report.

Why this module exists: it is the reason levyglass exists.  It turns the presets of
:mod:`levyglass.experiments.presets` into independent tasks, runs them as one sweep (Dask,
resumable store), then analyses the stored results -- power-law fits with honest errors,
z(L) windows, phi(L) and alpha_exp, collapses -- and writes ``report.md`` with every figure
as PNG, every table beside the paper's values, the data as netCDF and each table as CSV.

The analysis reads only stored results; it never calls a kernel.  Rerunning the same
command reuses the store (nothing is recomputed).
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .presets import (Preset, Scale, Series, get_preset, get_scale, log_times,
                      preset_ids)

__all__ = ["reproduce", "build_tasks", "ReproduceResult"]

log = logging.getLogger(__name__)


# =============================================================================== tasks
def _series_tasks(s: Series, scale: Scale):
    from .tasks import geometry_task, spread_task, transmit_task

    out = []
    for r_max in (s.sizes(scale) if s.kind != "spread" else ()):
        pk = s.pack_params(r_max, scale)
        for sample in range(scale.samples):
            if s.kind == "geometry":
                out.append(geometry_task(pk, sample=sample))
            elif s.kind == "transmit":
                rays = scale.rays_small_mfp if s.mfp < 0.5 else scale.rays
                per = max(1, rays // scale.batches)
                for b in range(scale.batches):
                    out.append(transmit_task(pk, mfp=s.mfp, n_rays=per, sample=sample, batch=b))
    if s.kind == "spread":
        pk = s.pack_params(scale.spread_r_max, scale)
        per = max(1, scale.walkers // scale.batches)
        for b in range(scale.batches):
            out.append(spread_task(pk, mfp=s.mfp, n_walkers=per, times=log_times(scale.spread_t_max),
                                   sample=0, batch=b))
    return out


def build_tasks(ids, scale: Scale, alpha=None):
    """Unique tasks of the presets ``ids`` at ``scale``, most expensive first."""
    tasks = {}
    for pid in ids:
        for s in get_preset(pid).series(scale, alpha=alpha):
            for t in _series_tasks(s, scale):
                tasks.setdefault(t.key, t)

    from .tasks import packing_key

    def cost(t):
        p = t.params
        L = p["pack"]["rs"] * p["pack"]["r_max"]
        if t.kind == "transmit":
            return p["n_rays"] * L / p["mfp"] ** 0.5
        if t.kind == "spread":
            return p["n_walkers"] * max(p["times"]) / p["mfp"] ** 0.5
        return L * L * p["pack"]["aspect"] * 0.3

    # tasks on one packing stay together (a worker builds it once), biggest groups first
    group = {}
    for t in tasks.values():
        g = packing_key(t.params["pack"], t.params["sample"])
        group.setdefault(g, []).append(t)
    gcost = {g: sum(cost(t) for t in ts) for g, ts in group.items()}
    return [t for g in sorted(group, key=lambda g: (-gcost[g], g))
            for t in sorted(group[g], key=lambda t: (t.kind != "geometry", t.key))]


# =============================================================================== results access
class Results:
    """Read access to the stored results, by series and size (merged over batches)."""

    def __init__(self, store, scale: Scale):
        self.store = store
        self.scale = scale
        self._cache = {}

    def _read(self, key):
        if key not in self._cache:
            self._cache[key] = self.store.read(key)
        return self._cache[key]

    def transmission(self, s: Series, r_max: float, sample: int | None = None):
        """Merged Transmission at one size (all samples, or one)."""
        from .tasks import as_transport

        acc = None
        for t in _series_tasks(Series(**{**s.__dict__, "r_max": (r_max,)}), self.scale):
            if sample is not None and t.params["sample"] != sample:
                continue
            tr = as_transport(self._read(t.key), "transmit", mfp=t.params["mfp"])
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
        from .tasks import as_transport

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


def _fit_z(ser, lo=0):
    """z over sizes ser['L'][lo:], over samples when there are several, else binomial."""
    from ..analysis.fits import fit_z, fit_z_samples

    sl = slice(lo, None)
    if ser["samples"] is not None:
        return fit_z_samples(ser["L"][sl], ser["samples"][sl].T)
    return fit_z(ser["L"][sl], ser["transmitted"][sl], ser["n_rays"][sl])


def _large_lo(n, scale: Scale):
    """First index of the 'large L' fits: the scale's ``large_fit_points`` largest sizes."""
    k = scale.large_fit_points
    return 0 if k <= 0 or k >= n else n - k


# =============================================================================== report objects
@dataclass
class Table:
    id: str
    title: str
    rows: list = field(default_factory=list)  # dicts: params..., paper, ours, err, diff_sigma

    def add(self, params: dict, paper, ours, err, **extra):
        d = dict(params)
        d.update(paper=paper, ours=ours, err=err,
                 diff_sigma=(ours - paper) / err if (paper is not None and err and err > 0
                                                     and np.isfinite(ours)) else None)
        d.update(extra)
        self.rows.append(d)

    def write_csv(self, path: Path):
        keys = []
        for r in self.rows:
            for k in r:
                if k not in keys:
                    keys.append(k)
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            for r in self.rows:
                w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})

    def markdown(self) -> str:
        pk = [k for k in self.rows[0] if k not in ("paper", "ours", "err", "diff_sigma")] if self.rows else []
        head = "| " + " | ".join(pk + ["paper", "ours", "± err", "Δ/σ"]) + " |"
        sep = "|" + "---|" * (len(pk) + 4)
        lines = [head, sep]
        for r in self.rows:
            def fmt(v, nd=3):
                if v is None or (isinstance(v, float) and not np.isfinite(v)):
                    return "–"
                return f"{v:.{nd}g}" if isinstance(v, float) else str(v)
            cells = [fmt(r[k]) for k in pk]
            cells += [fmt(r["paper"]), f"{r['ours']:.3f}" if np.isfinite(r["ours"]) else "–",
                      f"{r['err']:.3f}" if r["err"] is not None and np.isfinite(r["err"]) else "–",
                      f"{r['diff_sigma']:+.1f}" if r["diff_sigma"] is not None else "–"]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


@dataclass
class Section:
    preset: Preset
    figures: list = field(default_factory=list)  # (filename, caption)
    tables: list = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    data: dict = field(default_factory=dict)     # name -> xarray.Dataset


@dataclass
class ReproduceResult:
    """What :func:`reproduce` made: the output directory, report path and sections."""

    out: Path
    report: Path
    sections: list
    checks: dict
    seconds: float


# =============================================================================== analyses
#: CF metadata of the variables the report writes: name -> (long_name, units).  Lengths are
#: in units of r_min (the smallest radius), times in units of r_min / c.
_CF = {
    "L": ("slab thickness L = R_S r_max", "r_min"), "r_max": ("largest disk radius", "r_min"),
    "alpha": ("Levy exponent alpha of the radii (beta = alpha + 1)", "1"),
    "t": ("time (path length)", "r_min / c"), "window": ("index of the L window", "1"),
    "L_mid": ("middle L of the window", "r_min"), "L_first": ("first L of the window", "r_min"),
    "L_last": ("last L of the window", "r_min"),
    "f": ("filling fraction f = V_D / V", "1"), "phi": ("turbid fraction phi = 1 - f", "1"),
    "phi_err": ("standard error of phi over packing samples", "1"),
    "va": ("V/A of the disks placed (sum r^2 / 2 sum r)", "r_min"),
    "va_all_radii": ("V/A of every radius of eq. (1) tried", "r_min"),
    "eps": ("mean turbid thickness epsilon (eq. eps)", "r_min"),
    "placed": ("disks placed", "1"), "skipped": ("disks skipped (no room found)", "1"),
    "T": ("total transmission T = transmitted / rays", "1"),
    "T_err": ("binomial standard error of T", "1"),
    "transmitted": ("rays transmitted", "1"), "n_rays": ("rays sent", "1"),
    "z": ("dynamical exponent z", "1"), "z_err": ("standard error of z", "1"),
    "chi2": ("chi-square of the fit", "1"), "dof": ("degrees of freedom of the fit", "1"),
    "alpha_exp": ("alpha_exp from phi ~ L^(alpha_exp - 1)", "1"),
    "alpha_exp_err": ("standard error of alpha_exp", "1"),
    "alpha_eff": ("alpha_eff of eq. VA_dlog over the same range", "1"),
    "msd": ("mean square displacement", "r_min2"), "msd_error": ("standard error of the msd", "r_min2"),
}


def _describe(ds):
    """Give every variable and coordinate of ``ds`` its CF ``long_name`` and ``units``."""
    for name in list(ds.variables):
        if name in _CF and "units" not in ds[name].attrs:
            ln, u = _CF[name]
            ds[name].attrs.update(long_name=ln, units=u)
    return ds


def _fig(fig, path):
    import matplotlib.pyplot as plt

    from ..plots import polish

    polish(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _subplots(n=1, ncols=1, size=(5.2, 3.8)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows), squeeze=False)
    return fig, axes.ravel()


def _zdict(fr):
    return {"z": fr.z, "z_err": fr.z_err, "chi2_red": fr.chi2_red, "L_range": list(fr.x_range)}


def _transmit_series_of(p: Preset, scale, alpha=None):
    return [s for s in p.series(scale, alpha) if s.kind == "transmit"]


def an_T_series(sec: Section, res: Results, scale, alpha, out: Path, large=False, title=None):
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


def an_geometry_series(res: Results, s: Series, scale):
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
    from ..geometry.analysis import va_sampled
    from ..geometry.placement import n_for_coverage
    from ..geometry.radii import radii

    lx = s.rs * r_max
    n = n_for_coverage(r_max, s.alpha, lx * s.aspect * lx)
    return float(va_sampled(radii(n, r_max, s.alpha)))


def _geo_series(p, scale, alpha=None):
    return [s for s in p.series(scale, alpha) if s.kind == "geometry"]


def analyse(sec: Section, res: Results, scale: Scale, out: Path, alpha=None):
    """Dispatch to the preset's analysis."""
    fn = globals()[f"_an_{sec.preset.analysis}"]
    fn(sec, res, scale, out, alpha)


def _slug(text):
    """A file-name-safe form of a preset id or series label."""
    import re

    return re.sub(r"[^A-Za-z0-9.-]+", "_", str(text)).strip("_")


def _an_phi_methods(sec, res, scale, out, alpha):
    fig, (ax,) = _subplots()
    for s in _geo_series(sec.preset, scale, alpha):
        ds = an_geometry_series(res, s, scale)
        ax.plot(ds.L, ds.phi, "o-", ms=4, label=s.method)
        sec.numbers[f"phi(L_max), {s.method}"] = float(ds.phi[-1])
        sec.data[f"phi_{s.method}"] = ds
    ax.set(xscale="log", yscale="log", xlabel="L", ylabel="phi(L) = 1 - f", title=sec.preset.title)
    ax.legend()
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    m = {k.split(", ")[1]: v for k, v in sec.numbers.items()}
    if {"random", "close", "roll"} <= set(m):
        sec.notes.append(f"At the largest size phi = {m['random']:.4f} (random), {m['close']:.4f} (close), "
                         f"{m['roll']:.4f} (drop and roll): the prescriptions differ little, as in the paper.")


def _an_single_step(sec, res, scale, out, alpha):
    from .. import trajectories
    from ..geometry.packing import pack

    p = pack(1.0, 10, rs=4, aspect=1.0, seed=scale.seed)
    paths = trajectories(p, 1, mfp=3.0, seed=scale.seed)
    fig, (ax,) = _subplots(size=(6, 3.5))
    from ..plots import plot_packing

    plot_packing(p, ax=ax, images=False)
    for path in paths:
        ax.plot(path[:, 0], path[:, 1], "-", color="k", lw=0.8)
    ax.set(xlim=(0, p.lx), ylim=(0, p.ly), aspect="equal", title=sec.preset.title)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, "A ray (black) through a small packing, lambda = 3: it flies straight through disks."))


def _an_sistema(sec, res, scale, out, alpha):
    from .. import trajectories
    from ..geometry.packing import pack
    from ..plots import plot_packing

    r_max = 250 if scale.name != "quick" else 100
    p = pack(0.4, r_max, rs=1000 / 250, aspect=1.0, seed=scale.seed)
    fig, axes = _subplots(2, 2, size=(4.5, 4.5))
    plot_packing(p, ax=axes[0])
    axes[0].set(title=f"(a) alpha=0.4, r_max={r_max:g}, N={p.n}")
    paths = trajectories(p, 3, mfp=max(1.0, r_max / 25), seed=scale.seed)
    plot_packing(p, ax=axes[1], images=True)
    for path in paths:
        axes[1].plot(path[:, 0], path[:, 1], "-", lw=0.6)
    axes[1].set(title="(b) rays, with periodic copies in y")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what + (" (quick scale: r_max = 100)" if scale.name == "quick" else "")))
    sec.numbers["filling_fraction"] = p.filling_fraction


def _an_phi(sec, res, scale, out, alpha):
    from ..geometry.analysis import fit_alpha_exp

    fig, (ax,) = _subplots()
    for s in _geo_series(sec.preset, scale, alpha):
        ds = an_geometry_series(res, s, scale)
        ax.plot(ds.L, ds.phi, "o-", ms=4, label=f"alpha={s.alpha:g}")
        sec.data[f"phi_a{s.alpha:g}"] = ds
        fr = fit_alpha_exp(ds.L.values, ds.phi.values)
        sec.numbers[f"alpha={s.alpha:g}: phi(L) range"] = [float(ds.phi.min()), float(ds.phi.max())]
        sec.numbers[f"alpha={s.alpha:g}: alpha_exp (whole range)"] = [fr.alpha_exp, fr.alpha_exp_err]
    ax.set(xscale="log", yscale="log", xlabel="L", ylabel="phi(L)", title=sec.preset.title)
    ax.legend()
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _an_va(sec, res, scale, out, alpha):
    from ..geometry.analysis import va_analytic, va_asymptotic

    fig, (ax,) = _subplots(size=(6, 4.5))
    worst = 0.0
    placed_over = 0.0
    for i, s in enumerate(_geo_series(sec.preset, scale, alpha)):
        ds = an_geometry_series(res, s, scale)
        sec.data[f"va_a{s.alpha:g}"] = ds
        r = ds.r_max.values
        h = ax.plot(r, ds.va, "s", ms=3, mfc="none")
        va_all = np.array([_va_all_radii(s, x) for x in r])
        ax.plot(r, va_all, "*", ms=5, color=h[0].get_color())
        ds["va_all_radii"] = ("L", va_all)
        rr = np.geomspace(1.5, r.max(), 100)
        ax.plot(rr, va_analytic(rr, s.alpha), "-", color=h[0].get_color(), lw=0.8, label=f"{s.alpha:g}")
        try:
            ax.plot(rr, va_asymptotic(rr, s.alpha), "--", color=h[0].get_color(), lw=0.5)
        except Exception:  # noqa: BLE001 - asymptote undefined at alpha = 1
            pass
        rel = np.abs(va_all / va_analytic(r, s.alpha) - 1)
        worst = max(worst, float(rel.max()))
        placed_over = max(placed_over, float(np.max(ds.va.values / va_all - 1)))
    ax.set(xscale="log", yscale="log", xlabel="r_max = L / R_S", ylabel="V/A", title=sec.preset.title)
    ax.legend(fontsize=6, ncol=2, title="alpha")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.numbers["max relative deviation of V/A of the eq.-1 radii from eq. analyt_finite"] = worst
    sec.numbers["max excess of V/A of the placed disks over all radii"] = placed_over
    sec.notes.append(f"Stars: V/A of all the radii of eq. 1; it agrees with eq. analyt_finite (solid) to "
                     f"{100 * worst:.1f}% at worst over all alpha and sizes (discreteness of eq. 1). Open "
                     f"squares: V/A of the disks actually placed, up to {100 * placed_over:.0f}% higher, "
                     "since the disks that find no room are the small ones. Dashed: the L -> inf limit.")


def _an_alpha_eff_curves(sec, res, scale, out, alpha):
    from ..geometry.analysis import alpha_eff

    fig, axes = _subplots(2)
    L = np.geomspace(10, 1e5, 200)
    for a in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
        axes[0].plot(L, 1 - alpha_eff(a, L / 6.0), label=f"{a:g}")
        axes[0].axhline(1 - a, ls="--", lw=0.4, color="gray")
    for a in (1.1, 1.3, 1.5, 1.7, 1.9):
        axes[1].plot(L, 1 - alpha_eff(a, L / 6.0), label=f"{a:g}")
    axes[1].axhline(0, ls="--", color="gray")
    for ax in axes:
        ax.set(xscale="log", xlabel="L (R_S = 6)", ylabel="1 - alpha_eff")
        ax.legend(fontsize=6, ncol=3)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    for a in (0.3, 0.5, 0.8, 1.2):
        sec.numbers[f"alpha_eff(alpha={a}, L=6000)"] = float(alpha_eff(a, 1000.0))


def _an_epsilon(sec, res, scale, out, alpha):
    fig, (ax,) = _subplots()
    for s in _geo_series(sec.preset, scale, alpha):
        ds = an_geometry_series(res, s, scale)
        sec.data[f"eps_a{s.alpha:g}"] = ds
        ax.plot(ds.L, ds.eps, "o-", ms=3, label=f"{s.alpha:g}")
        sec.numbers[f"alpha={s.alpha:g}: eps(L_min), eps(L_max)"] = [float(ds.eps[0]), float(ds.eps[-1])]
        k = max(3, len(ds.L) // 3)
        if len(ds.L) >= 2 * k - 1:
            sec.numbers[f"alpha={s.alpha:g}: log-slope of phi, lower and upper third of sizes"] = [
                _log_slope(ds.L.values[:k], ds.phi.values[:k]), _log_slope(ds.L.values[-k:], ds.phi.values[-k:])]
    ax.axhline(1.0, ls="--", color="k", lw=0.7)
    ax.text(ax.get_xlim()[0] * 1.05, 1.02, "λ = 1", fontsize=7, va="bottom")
    ax.set(xscale="log", yscale="log", xlabel="L", ylabel="epsilon(L)", title=sec.preset.title)
    ax.legend(fontsize=6, ncol=2, title="alpha")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _alpha_exp_and_eff(res, s, scale):
    from ..geometry.analysis import alpha_eff_window, fit_alpha_exp

    ds = an_geometry_series(res, s, scale)
    fr = fit_alpha_exp(ds.L.values, ds.phi.values)
    sizes = s.sizes(scale)
    ae = float(alpha_eff_window(s.alpha, min(sizes), max(sizes)))
    return fr, ae, ds


def _an_alpha_exp(sec, res, scale, out, alpha):
    fig, axes = _subplots(2, 2)
    A, AX, AXE, AE = [], [], [], []
    for s in _geo_series(sec.preset, scale, alpha):
        fr, ae, ds = _alpha_exp_and_eff(res, s, scale)
        axes[0].plot(ds.L, ds.phi, "o", ms=3)
        axes[0].plot(ds.L, fr.predict(ds.L.values), "-", lw=0.7)
        A.append(s.alpha), AX.append(fr.alpha_exp), AXE.append(fr.alpha_exp_err), AE.append(ae)
    axes[0].set(xscale="log", yscale="log", xlabel="L", ylabel="phi(L)", title="fits phi ~ L^(alpha_exp-1)")
    axes[1].errorbar(AE, AX, AXE, fmt="o", label="alpha_exp vs alpha_eff")
    axes[1].plot([0, 1.05], [0, 1.05], "k--", lw=0.7)
    axes[1].set(xlabel="alpha_eff (eq. VA_dlog, mean over the range)", ylabel="alpha_exp")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    import xarray as xr

    sec.data["alpha_exp"] = xr.Dataset({"alpha_exp": ("alpha", AX), "alpha_exp_err": ("alpha", AXE),
                                        "alpha_eff": ("alpha", AE)}, coords={"alpha": A})
    A, AX, AE = map(np.array, (A, AX, AE))
    ok = A >= 0.5
    if ok.sum() >= 2:
        d = np.abs(AX[ok] - AE[ok])
        sec.numbers["mean |alpha_exp - alpha_eff| for alpha >= 0.5"] = float(d.mean())
        sec.numbers["corr(alpha_exp, alpha_eff) for alpha >= 0.5"] = float(np.corrcoef(AX[ok], AE[ok])[0, 1])


def _an_alpha_exp_table(sec, res, scale, out, alpha):
    t = Table(sec.preset.id, sec.preset.title)
    for s in _geo_series(sec.preset, scale, alpha):
        fr, ae, _ = _alpha_exp_and_eff(res, s, scale)
        t.add({"rs": s.rs, "alpha": s.alpha}, sec.preset.paper.get((s.rs, s.alpha)),
              fr.alpha_exp, fr.alpha_exp_err, alpha_eff_formula=ae)
    sec.tables.append(t)
    sec.notes.append("'ours' is alpha_exp from the fit phi ~ L^(alpha_exp - 1) on the packings of each R_S; "
                     "alpha_eff_formula is eq. VA_dlog averaged over the same r_max range.")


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


def _an_t_and_phi(sec, res, scale, out, alpha):
    from ..analysis.fits import fit_z

    s = _transmit_series_of(sec.preset, scale, alpha)[0]
    ser = res.T_series(s)
    g = an_geometry_series(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
    fig, axes = _subplots(2)
    axes[0].errorbar(ser["L"], ser["T"], ser["T_err"], fmt="s", ms=4)
    n = len(ser["L"])
    if sec.preset.id.endswith("a02") and n >= 6:
        # two regimes, split where the turbid fraction bends: the break of the best
        # two-segment power law of phi(L) (each segment at least three sizes)
        k = _break_point(g.L.values, g.phi.values)
        fr1 = fit_z(ser["L"][: k + 1], ser["transmitted"][: k + 1], ser["n_rays"][: k + 1])
        fr2 = fit_z(ser["L"][k:], ser["transmitted"][k:], ser["n_rays"][k:])
        for fr, sl, side in ((fr1, slice(0, k + 1), "L ≤ L_D"), (fr2, slice(k, None), "L ≥ L_D")):
            xx = ser["L"][sl]
            axes[0].plot(xx, fr.predict(xx), "-", label=f"{side}: z={fr.z:.2f}±{fr.z_err:.2f}")
        sec.numbers["L_D (break of the two-segment power law of phi(L); the paper: ~650)"] = float(ser["L"][k])
        sec.numbers["z below L_D"] = _zdict(fr1)
        sec.numbers["z above L_D"] = _zdict(fr2)
        axes[1].axvline(ser["L"][k], ls="--", color="k", label=f"L_D = {ser['L'][k]:g}")
        axes[1].legend(fontsize=7)
    else:
        fr = _fit_z(ser)
        axes[0].plot(ser["L"], fr.predict(ser["L"]), "-", label=f"z={fr.z:.2f}±{fr.z_err:.2f}")
        sec.numbers["z"] = _zdict(fr)
    axes[0].set(xscale="log", yscale="log", xlabel="L", ylabel="T(L)", title=sec.preset.title)
    axes[0].legend(fontsize=7)
    axes[1].plot(g.L, g.phi, "*-")
    axes[1].set(xscale="log", yscale="log", xlabel="L", ylabel="1 - f(L)")
    sec.numbers["1 - f(L) at the sizes"] = [round(float(v), 5) for v in g.phi.values]
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.data["T"] = _T_dataset(ser, s)
    sec.data["geometry"] = g


def _T_dataset(ser, s):
    import xarray as xr

    ds = xr.Dataset({"T": ("L", ser["T"]), "T_err": ("L", ser["T_err"]),
                     "transmitted": ("L", ser["transmitted"]), "n_rays": ("L", ser["n_rays"])},
                    coords={"L": ser["L"]})
    ds.attrs.update(alpha=s.alpha, rs=s.rs, mfp=s.mfp, fill=-1.0 if s.fill is None else s.fill)
    return ds


def _an_T_L_scale(sec, res, scale, out, alpha):
    zs = an_T_series(sec, res, scale, alpha, out)
    a = np.array([s.alpha for s in zs])
    z = np.array([fr.z for fr, _ in zs.values()])
    ze = np.array([fr.z_err for fr, _ in zs.values()])
    fig, (ax,) = _subplots()
    ax.errorbar(a, z, ze, fmt="*", ms=7)
    ax.axhline(2, ls="--", color="k")
    ax.set(xlabel="alpha", ylabel="z", title="z(alpha), maximal filling, R_S = 6, lambda = 1")
    fn = f"{_slug(sec.preset.id)}_z_alpha.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, "Inset of Fig. T_L_scale: z(alpha)."))
    import xarray as xr

    sec.data["z_alpha"] = xr.Dataset({"z": ("alpha", z), "z_err": ("alpha", ze)}, coords={"alpha": a})
    sec.numbers["z(alpha)"] = {f"{x:g}": [float(y), float(e)] for x, y, e in zip(a, z, ze)}


def _an_collapse(sec, res, scale, out, alpha):
    from ..analysis.scaling import collapse_time_transmission, fit_z_collapse

    sp = sec.preset.spec
    fig, axes = _subplots(2, 2)
    # (a) T(L, t), alpha = 1.2
    s = [x for x in _transmit_series_of(sec.preset, scale) if x.alpha == sp["t_alpha"]][0]
    ser = res.T_series(s)
    fr = _fit_z(ser)
    trs = [res.transmission(s, r) for r in s.sizes(scale)]
    sel = slice(len(trs) // 2, None)   # the collapse holds "at least at large enough L"
    hists = [t.time_hist_transmitted for t in trs][sel]
    edges = [t.time_edges for t in trs][sel]
    Ls = ser["L"][sel]
    c = collapse_time_transmission(edges, hists, Ls, fr.z, n_rays=ser["n_rays"][sel])
    for x, y, lab in zip(c.xs, c.ys, c.labels):
        m = y > 0
        axes[0].plot(x[m], y[m], ".-", ms=2, lw=0.6, label=lab)
    axes[0].set(xscale="log", yscale="log", xlabel="t / L^z", ylabel="L^(2z-1) T(L, t)",
                title=f"(a) alpha={s.alpha:g}, z={fr.z:.2f} from T(L)")
    axes[0].legend(fontsize=6)
    sec.numbers["T(L,t) collapse quality at z from T(L)"] = c.quality
    try:
        cf = fit_z_collapse(collapse_time_transmission, edges, hists, Ls, n_rays=ser["n_rays"][sel])
        sec.numbers["z minimising the T(L,t) collapse"] = [cf.z, cf.z_err]
        sec.numbers["z from T(L)"] = [fr.z, fr.z_err]
    except Exception as e:  # noqa: BLE001
        sec.notes.append(f"collapse fit of T(L,t) failed: {e}")
    # (b) P(r, t), alpha = 0.8
    ss = [x for x in sec.preset.series(scale) if x.kind == "spread" and x.alpha == sp["prt_alpha"]][0]
    _prt_panel(sec, res, scale, ss, axes[1])
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _prt_z_series(sec, scale, ss, alpha=None):
    """The slab series whose T(L) fixes the z rescaling the periodic box ``ss``: same alpha,
    lambda, method, maximal filling, and the R_S nearest to the box's (R_S = 2 for 2.2)."""
    ts = [x for x in sec.preset.series(scale, alpha) if x.kind == "transmit" and x.fill is None
          and x.alpha == ss.alpha and x.mfp == ss.mfp and x.method == ss.method]
    return min(ts, key=lambda x: abs(x.rs - ss.rs)) if ts else None


def _prt_panel(sec, res, scale, ss, ax, alpha=None, tag=""):
    """P(r, t) of ``ss`` rescaled with l(t) = t^(1/z), z from the T(L) fit of the matching
    slab series (paper Figs. prt_T_t b, prt_lambda, res_d2r_fig); the z minimising the
    collapse is a secondary number."""
    from ..analysis.scaling import collapse_prt, fit_z_collapse

    spr = res.spread(ss)
    times = np.asarray(spr.times)
    keep = times >= 10 * max(1.0, ss.mfp)
    p_rt = np.asarray(spr.p_rt)[keep]
    times = times[keep]
    z = z_err = None
    ts = _prt_z_series(sec, scale, ss, alpha)
    if ts is None:
        sec.notes.append(f"P(r,t) {ss.label()}: no slab series at maximal filling to take z from")
    else:
        try:
            fr = _fit_z(res.T_series(ts))
            z, z_err = fr.z, fr.z_err
            sec.numbers[f"{tag}z from T(L) for P(r,t) ({ss.label()})"] = {
                **_zdict(fr), "series": ts.label()}
        except Exception as e:  # noqa: BLE001
            sec.notes.append(f"P(r,t) {ss.label()}: T(L) fit of {ts.label()} failed: {e}")
    try:
        cf = fit_z_collapse(collapse_prt, spr.r_edges, p_rt, times, counts=True, n_boot=20)
        sec.numbers[f"{tag}z minimising the P(r,t) collapse ({ss.label()})"] = [cf.z, cf.z_err]
        sec.numbers[f"{tag}P(r,t) collapse quality at its minimum ({ss.label()})"] = cf.quality
    except Exception as e:  # noqa: BLE001
        cf = None
        sec.notes.append(f"collapse fit of P(r,t) failed: {e}")
    if z is None:  # no T(L): fall back on the collapse's own z, and say so in the title
        z, z_err, src = (cf.z, cf.z_err, "minimising the collapse") if cf else (2.0, 0.0, "assumed")
    else:
        src = "from T(L)"
    c = collapse_prt(spr.r_edges, p_rt, times, z, counts=True)
    sec.numbers[f"{tag}P(r,t) collapse quality at z {src} ({ss.label()})"] = c.quality
    for x, y, lab in zip(c.xs, c.ys, c.labels):
        m = y > 0
        ax.plot(x[m], y[m], "-", lw=0.7, label=lab)
    ax.set(xscale="log", yscale="log", xlabel="r / t^(1/z)", ylabel="t^(1/z) P(r, t)",
           title=f"P(r,t) {ss.label()}\nz = {z:.2f} ± {z_err:.2f} {src}, collapse {c.quality:.3g}")
    ax.title.set_fontsize(7)
    ax.legend(fontsize=5, ncol=2)
    # mean square displacement exponent at late times: msd ~ t^(2/z)
    msd = np.asarray(spr.msd)
    tt = np.asarray(spr.times)
    m = tt >= tt.max() / 30
    if m.sum() >= 3:
        from ..analysis.fits import fit_power_law

        f = fit_power_law(tt[m], msd[m], np.asarray(spr.msd_error)[m])
        sec.numbers[f"{tag}MSD exponent 2/z at late times ({ss.label()})"] = [f.exponent, f.exponent_err]
    import xarray as xr

    sec.data[f"spread_{_slug(ss.label())}"] = xr.Dataset(
        {"msd": ("t", msd), "msd_error": ("t", np.asarray(spr.msd_error))}, coords={"t": tt})
    return z


def _an_z_L(sec, res, scale, out, alpha, fill=False):
    from ..analysis.fits import z_windows
    from ..analysis.scaling import z_ansatz

    fig, (ax,) = _subplots(size=(6, 4.2))
    for s in _transmit_series_of(sec.preset, scale, alpha):
        ser = res.T_series(s)
        w = z_windows(ser["L"], ser["T"], ser["T_err"], width=min(4, len(ser["L"])), step=1)
        ax.errorbar(w.L_mid, w.z, w.z_err, fmt="o-", ms=3, label=s.label())
        sec.numbers[f"z(L) {s.label()}"] = {f"{lm:g}": [float(z), float(e)] for lm, z, e in zip(w.L_mid, w.z, w.z_err)}
        if not fill:
            ax.axhline(z_ansatz(s.alpha), ls=":", lw=0.6)
        ds = w.to_dataset()
        ds.attrs.update(alpha=s.alpha, rs=s.rs, mfp=s.mfp, fill=-1.0 if s.fill is None else s.fill)
        sec.data[f"zL_{_slug(s.label())}"] = ds
        n = len(ser["L"])
        if n >= 5:  # z on the lower and the upper half of the sizes (sharing the middle one)
            from ..analysis.fits import fit_z

            h = n // 2
            lo = fit_z(ser["L"][: h + 1], ser["transmitted"][: h + 1], ser["n_rays"][: h + 1])
            hi = fit_z(ser["L"][h:], ser["transmitted"][h:], ser["n_rays"][h:])
            sec.numbers.setdefault("z growth", {})[s.label()] = [
                hi.z - lo.z, math.hypot(hi.z_err, lo.z_err)]
    ax.axhline(2, ls="--", color="k")
    ax.set(xscale="log", xlabel="L", ylabel="z(L)", title=sec.preset.title)
    ax.legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _an_z_L_fix(sec, res, scale, out, alpha):
    _an_z_L(sec, res, scale, out, alpha, fill=True)


def _an_crossing(sec, res, scale, out, alpha):
    _an_z_L(sec, res, scale, out, alpha, fill=True)
    sec.notes.append("The paper's Fig. crossing_lengths is a sketch; we draw it from measured z(L) at "
                     "f = 0.7, alpha = 1, for three lambda.")


def _an_z_alpha_eff(sec, res, scale, out, alpha):
    from ..analysis.scaling import z_ansatz, z_levy_lorentz

    A, Z, ZE, AX, AXE = [], [], [], [], []
    for s in _transmit_series_of(sec.preset, scale, alpha):
        fr = _fit_z(res.T_series(s))
        fx, _, _ = _alpha_exp_and_eff(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
        A.append(s.alpha), Z.append(fr.z), ZE.append(fr.z_err), AX.append(fx.alpha_exp), AXE.append(fx.alpha_exp_err)
    A, Z, ZE, AX = map(np.array, (A, Z, ZE, AX))
    fig, (ax,) = _subplots()
    ax.errorbar(A, Z, ZE, fmt="^", label="z(alpha)")
    ax.errorbar(AX, Z, ZE, xerr=AXE, fmt="o", label="z(alpha_exp)")
    aa = np.linspace(0.01, 2, 200)
    ax.plot(aa, z_ansatz(aa), "k--", lw=0.8, label="2/(2-alpha)")
    ax.plot(aa, z_levy_lorentz(aa), "k-", lw=0.8, label="1+alpha")
    ax.set(xlabel="alpha, alpha_exp", ylabel="z", title=sec.preset.title)
    ax.legend(fontsize=7)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    ok = AX < 1
    if ok.sum():
        dev_eff = float(np.mean(np.abs(Z[ok] - z_ansatz(AX[ok]))))
        dev_a = float(np.mean(np.abs(Z[A < 1] - z_ansatz(A[A < 1])))) if (A < 1).any() else float("nan")
        sec.numbers["mean |z - 2/(2-alpha_exp)| (alpha_exp < 1)"] = dev_eff
        sec.numbers["mean |z - 2/(2-alpha)| (alpha < 1)"] = dev_a
    import xarray as xr

    sec.data["z_alpha_eff"] = xr.Dataset({"z": ("alpha", Z), "z_err": ("alpha", ZE), "alpha_exp": ("alpha", AX)},
                                         coords={"alpha": A})


def _large_note(scale, why):
    if scale.large_fit_points <= 0:
        return (f"Fits over all sizes ({why}; at {scale.name} scale the largest sizes alone would "
                "leave errors above 0.05).")
    return f"Fits over the {scale.large_fit_points} largest sizes ({why})."


_COLNAME = {"rs": "R_S", "mfp": "lambda", "fill": "f"}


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


def _an_z_mfp_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.mfp, large=True,
             group=lambda s: f"lambda={s.mfp:g}")
    sec.notes.append(_large_note(scale, "'fits at large L', as the paper"))


def _an_z_rs_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.rs, large=False,
             group=lambda s: f"R_S={s.rs:g}")


def _an_z_fix_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: (s.mfp, s.alpha), lambda s: s.fill, large=True,
             group=lambda s: f"lambda={s.mfp:g}, f={s.fill:g}")
    sec.notes.append(_large_note(scale, "the paper quotes z at its largest size"))


def _an_z_rs_fix_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.rs, large=False,
             group=lambda s: f"R_S={s.rs:g}")


def _an_ps_3lambda(sec, res, scale, out, alpha):
    fig, axes = _subplots(2)
    for s in _transmit_series_of(sec.preset, scale, alpha):
        ser = res.T_series(s)
        if s.mfp != 1.0:
            fr = _fit_z(ser, _large_lo(len(ser["L"]), scale))
            axes[0].errorbar(ser["L"], ser["T"], ser["T_err"], fmt="o", ms=3, label=f"lambda={s.mfp:g}: z={fr.z:.2f}±{fr.z_err:.2f}")
            sec.numbers[f"z at large L, lambda={s.mfp:g}"] = _zdict(fr)
        tr = res.transmission(s, s.sizes(scale)[-1])
        e = np.asarray(tr.step_edges)
        h = np.asarray(tr.step_hist, float)
        c = np.sqrt(e[:-1] * e[1:])
        dens = h / (h.sum() * np.diff(e))
        m = dens > 0
        axes[1].plot(c[m], dens[m], "-", label=f"lambda={s.mfp:g}, L={s.rs * s.sizes(scale)[-1]:g}")
        sec.numbers[f"mean step l, lambda={s.mfp:g}"] = float((h * c).sum() / h.sum())
    ss = np.geomspace(1, 500, 20)
    axes[1].plot(ss, 0.5 * ss ** -(2.0), "k-.", lw=0.8, label="s^-(alpha+1)")
    axes[0].set(xscale="log", yscale="log", xlabel="L", ylabel="T(L)", title="alpha = 1")
    axes[0].legend(fontsize=6)
    axes[1].set(xscale="log", yscale="log", xlabel="step l = s + s_bar", ylabel="p_s(l)")
    axes[1].legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _an_prt_lambda(sec, res, scale, out, alpha):
    fig, axes = _subplots(2)
    for ax, ss in zip(axes, [x for x in sec.preset.series(scale, alpha) if x.kind == "spread"]):
        _prt_panel(sec, res, scale, ss, ax, alpha)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def _an_prt_rs2(sec, res, scale, out, alpha):
    fig, (ax,) = _subplots()
    ss = [x for x in sec.preset.series(scale, alpha) if x.kind == "spread"][0]
    _prt_panel(sec, res, scale, ss, ax, alpha)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    ts = _prt_z_series(sec, scale, ss, alpha)
    sec.notes.append("A periodic box cannot have R_S = 2 exactly (the largest disk would touch its own "
                     "image, and transport needs each period to exceed 2 r_max plus two index cells); "
                     f"the box has R_S = {ss.rs:g}"
                     + (f", rescaled with z from the T(L) of the R_S = {ts.rs:g} slabs." if ts else "."))


def _log_slope(L, y):
    """Least-squares slope of log y against log L."""
    return float(np.polyfit(np.log(L), np.log(y), 1)[0])


def _an_attempts(sec, res, scale, out, alpha):
    """ext:attempts: phi(L), epsilon(L) and z against the number of trials a disk."""
    fig, axes = _subplots(3, 3, size=(4.2, 3.4))
    t = Table(sec.preset.id, sec.preset.title)
    alphas = sorted({s.alpha for s in _transmit_series_of(sec.preset, scale, alpha)})
    for j, a in enumerate(alphas):
        for s in [x for x in _transmit_series_of(sec.preset, scale, alpha) if x.alpha == a]:
            strategy, attempts = s.rule(scale)
            rule = "free (saturated)" if strategy == "free" else f"{attempts:,} trials"
            g = an_geometry_series(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
            ser = res.T_series(s)
            fr = _fit_z(ser)
            # colour: the rule (black dashed: free); marker: alpha
            col = "k" if strategy == "free" else f"C{int(round(np.log10(attempts))) - 3}"
            style = dict(color=col, marker="os^"[j], ms=3, ls="--" if strategy == "free" else "-")
            axes[0].plot(g.L, g.phi, label=rule if j == 0 else None, **style)
            axes[1].plot(g.L, g.eps, label=f"α = {a:g}" if rule.startswith("1,000 ") else None, **style)
            x = np.log10(attempts) if attempts else 6.0
            axes[2].errorbar([x], [fr.z], [fr.z_err], fmt="os^"[j], color=col,
                             label=f"α = {a:g}" if rule.startswith("1,000 ") else None)
            t.add({"alpha": a, "rule": rule}, None, fr.z, fr.z_err,
                  phi_L_max=float(g.phi[-1]), eps_L_max=float(g.eps[-1]),
                  phi_slope_upper=_log_slope(g.L.values[-3:], g.phi.values[-3:]),
                  skipped_L_max=float(g.skipped[-1]))
            g.attrs.update(strategy=strategy, attempts=-1 if attempts is None else attempts)
            sec.data[f"geometry_{_slug(s.label())}"] = g
            sec.data[f"T_{_slug(s.label())}"] = _T_dataset(ser, s)
    axes[0].set(xscale="log", yscale="log", xlabel="L", ylabel="φ(L) = 1 − f",
                title="turbid fraction (colour: trials a disk)")
    axes[0].legend(fontsize=6)
    axes[1].set(xscale="log", yscale="log", xlabel="L", ylabel="ε(L)",
                title="mean turbid thickness (marker: α)")
    axes[1].legend(fontsize=6)
    axes[2].set(xlabel="log10(trials per disk)  (6: free, the saturated limit)", ylabel="z from T(L)",
                title="z against the number of trials")
    axes[2].legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    sec.notes.append("The paper does not state how many uniform trials a disk makes before it is skipped; "
                     f"levyglass uses {scale.attempts:,} by default. 'free' places every disk that fits "
                     "anywhere (the limit of infinitely many trials).")


# =============================================================================== checks
#: The thresholds of the headline checks, by name (what "holds" means in the report).
THRESHOLDS = {
    "z_alpha_corr": 0.8,          # Pearson r of z against alpha at maximal filling
    "z_below_2_sigmas": 2.0,      # z + this many sigma stays below 2 for alpha <= 1
    "z_approach_ratio": 0.6,      # (2 - z) at alpha >= 1.6 over (2 - z) at alpha = 1
    "z_fixed_fill_mean": 1.8,     # mean z at fixed filling, R_S >= 4
    "z_growth_sigmas": 2.0,       # growth of z(L) at fixed filling, in standard errors
    "alpha_exp_corr": 0.8,        # corr(alpha_exp, alpha_eff), alpha >= 0.5
    "alpha_exp_mean_diff": 0.15,  # mean |alpha_exp - alpha_eff|, alpha >= 0.5
    "eps_growth": 1.2,            # eps(L_max) / eps(L_min) at alpha <= 0.4 (the packing fails)
    "phi_flattening": 0.05,       # rise of the log-slope of phi(L) at alpha <= 0.4
    "two_regimes_sigmas": 2.0,    # z above L_D minus z below, in standard errors (alpha = 0.2)
}

#: alpha at or below which the paper's packing fails (Sec. III: "for alpha <~ 0.5").
FAILING_ALPHA = 0.4


def headline_checks(sections) -> dict:
    """The paper's headline statements, evaluated on what was run: {statement: (value, holds)}."""
    th = THRESHOLDS
    checks = {}
    by = {s.preset.id: s for s in sections}
    if "fig:T_L_scale" in by and "z(alpha)" in by["fig:T_L_scale"].numbers:
        za = {float(k): v for k, v in by["fig:T_L_scale"].numbers["z(alpha)"].items()}
        a = np.array(sorted(za))
        z = np.array([za[x][0] for x in a])
        e = np.array([za[x][1] for x in a])
        rho = float(np.corrcoef(a, z)[0, 1]) if len(a) > 2 else float("nan")
        checks["max filling: z rises with alpha (Pearson r of z vs alpha)"] = (rho, bool(rho > th["z_alpha_corr"]))
        low = a <= 1.0
        k = th["z_below_2_sigmas"]
        checks[f"max filling: z clearly below 2 for alpha <= 1 (max z + {k:g} sigma)"] = (
            float(np.max(z[low] + k * e[low])), bool(np.all(z[low] + k * e[low] < 2)))
        hi = a >= 1.6
        if hi.any() and np.any(a == 1.0):
            r = float((2 - z[hi].max()) / (2 - z[a == 1.0][0]))
            checks["max filling: z approaches 2 beyond alpha = 1 ((2 - z) at alpha >= 1.6 over (2 - z) at alpha = 1)"] = (
                r, bool(r < th["z_approach_ratio"]))
    for pid in ("tab:z_tutti_casi", "tab:z_d2r_f_fix"):
        if pid in by and by[pid].tables:
            rows = [r for r in by[pid].tables[0].rows if r.get("rs", 6.0) >= 4]
            zz = np.array([r["ours"] for r in rows])
            checks[f"{pid}: fixed filling z close to 2 (mean z, R_S >= 4)"] = (float(zz.mean()), bool(zz.mean() > th["z_fixed_fill_mean"]))
    if "fig:z_L_fix" in by and "z growth" in by["fig:z_L_fix"].numbers:
        g = by["fig:z_L_fix"].numbers["z growth"]
        d = np.array([v[0] for v in g.values()])
        e = np.array([v[1] for v in g.values()])
        w = 1 / e ** 2
        mean = float((w * d).sum() / w.sum())
        err = float(1 / math.sqrt(w.sum()))
        checks["fixed filling: z grows with L (weighted mean of z(upper half) - z(lower half))"] = (
            mean, bool(mean > 0))
        checks["fixed filling: ... that growth in standard errors"] = (
            mean / err, bool(mean / err > th["z_growth_sigmas"]))
    if "fig:alpha_eff_exp" in by:
        c = by["fig:alpha_eff_exp"].numbers.get("corr(alpha_exp, alpha_eff) for alpha >= 0.5")
        d = by["fig:alpha_eff_exp"].numbers.get("mean |alpha_exp - alpha_eff| for alpha >= 0.5")
        if c is not None:
            checks["alpha_exp tracks alpha_eff (correlation, alpha >= 0.5)"] = (c, bool(c > th["alpha_exp_corr"]))
            checks["alpha_exp tracks alpha_eff (mean |difference|)"] = (d, bool(d < th["alpha_exp_mean_diff"]))
    if "fig:epsilon_L" in by:
        # Sec. III: for alpha <~ 0.5 "the packing fails": epsilon(L) grows and phi(L) flattens
        num = by["fig:epsilon_L"].numbers
        low = {float(k.split("=")[1].split(":")[0]): v for k, v in num.items()
               if k.startswith("alpha=") and "eps(L_min)" in k}
        low = {a: v for a, v in low.items() if a <= FAILING_ALPHA}
        if low:
            g = float(np.mean([v[1] / v[0] for v in low.values()]))
            checks[f"packing fails at alpha <= {FAILING_ALPHA:g}: eps(L) grows "
                   "(eps(L_max) / eps(L_min), mean over those alpha)"] = (g, bool(g > th["eps_growth"]))
        fl = {float(k.split("=")[1].split(":")[0]): v for k, v in num.items()
              if k.startswith("alpha=") and "log-slope of phi" in k}
        fl = {a: v for a, v in fl.items() if a <= FAILING_ALPHA}
        if fl:
            d = float(np.mean([v[1] - v[0] for v in fl.values()]))
            checks[f"packing fails at alpha <= {FAILING_ALPHA:g}: phi(L) flattens (rise of d ln phi / "
                   "d ln L from the lower to the upper third of sizes, mean over those alpha)"] = (
                d, bool(d > th["phi_flattening"]))
    if "fig:t_tot_vs_ff_a02" in by and "z above L_D" in by["fig:t_tot_vs_ff_a02"].numbers:
        num = by["fig:t_tot_vs_ff_a02"].numbers
        lo, hi = num["z below L_D"], num["z above L_D"]
        sig = (hi["z"] - lo["z"]) / math.hypot(hi["z_err"], lo["z_err"])
        checks["alpha = 0.2: two regimes of T(L), z above L_D minus z below (standard errors)"] = (
            float(sig), bool(sig > th["two_regimes_sigmas"]))
    return checks


# =============================================================================== report
def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        return None if not np.isfinite(v) else round(float(v), 5)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    return v


def _sci(v) -> str:
    """5000000 -> '5·10⁶' (a power of ten times a mantissa, for prose)."""
    e = int(math.floor(math.log10(abs(v)))) if v else 0
    m = v / 10 ** e
    sup = str(e).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return (f"{m:g}·" if m != 1 else "") + f"10{sup}"


def _rule_text(scale: Scale) -> str:
    """The packing rule of ``scale`` in words."""
    if scale.strategy == "trials":
        return (f"the paper's rule: each disk makes up to {scale.attempts:,} uniform trials and is "
                "skipped if none is free of overlap")
    return ("strategy free, the saturated limit of the paper's rule: each disk is placed uniformly "
            "over where it still fits and skipped only when no room is left (not the paper's rule)")


def _transmit_injection() -> str:
    import inspect

    from ..transport.observables import transmit

    return inspect.signature(transmit).parameters["injection"].default


def _far_row(tid, r, paper) -> str:
    """One z-table entry more than 3 sigma from the paper's, with the reason that fits it."""
    what = ", ".join(f"{k} = {r[k]:g}" for k in ("alpha", "rs", "mfp", "fill") if r.get(k) is not None)
    L_max = r.get("L_max", float("nan"))
    L_paper = r.get("rs", 6.0) * max(paper.r_max)
    head = f"{tid} ({what}): {r['ours']:.3f} ± {r['err']:.3f} against {r['paper']:.2f} ({r['diff_sigma']:+.1f}σ). "
    if r["ours"] < r["paper"] and L_max < L_paper:
        return head + (f"Below the paper's: our fit reaches L = {L_max:g}, the paper's {L_paper:g}, and z(L) "
                       "grows with L (the z(L) figures), so a fit over smaller sizes gives a smaller z.")
    if r["ours"] > r["paper"] and L_max < L_paper:
        return head + (f"Above the paper's although our sizes are smaller (L ≤ {L_max:g}): not explained "
                       "by size; compare the z(L) figures and the packing rule (ext:attempts).")
    return head + "At the paper's sizes: not explained by size."


def _differences(sections, scale: Scale, checks) -> list[str]:
    """The 'where we differ' bullets, every number and setting from the configuration and
    the results (so that they cannot go stale)."""
    from .presets import SCALES

    paper = SCALES["paper"]
    out = []
    tabs = [t for s in sections for t in s.tables if t.id.startswith("tab:z")]
    big = []
    for t in tabs:
        for r in t.rows:
            if r["diff_sigma"] is not None:
                big.append((t.id, r))
    if big:
        d = np.array([r["ours"] - r["paper"] for _, r in big])
        sig = np.array([abs(r["diff_sigma"]) for _, r in big])
        smaller = max(scale.r_max) < max(paper.r_max)
        out.append(f"**Size.** Over {len(big)} entries of the z tables with a paper value, ours minus the paper's "
                   f"is {d.mean():+.3f} on average (median |Δ|/σ = {np.median(sig):.1f}; "
                   f"{int(np.sum(sig > 3))} entries beyond 3σ). Our slabs reach L = R_S·{max(scale.r_max):g} "
                   f"against the paper's R_S·{max(paper.r_max):g}"
                   + ("; z(L) grows with L (see the z(L) figures), so at smaller sizes z comes out smaller. "
                      "This is the main reason for the differences; it is not a statistical fluctuation."
                      if smaller else "."))
        far = [(tid, r) for tid, r in big if abs(r["diff_sigma"]) > 3]
        if far:
            out.append("**Entries beyond 3σ**, each with its reason:")
            for tid, r in far:
                out.append("  - " + _far_row(tid, r, paper))
    out.append(f"**Ray counts.** {scale.rays:,} rays per size ({scale.rays_small_mfp:,} at λ = 0.1) against "
               f"the paper's {_sci(paper.rays)}; our error bars are the fits' own "
               "(binomial errors per point, scaled by √(χ²/dof) when the points scatter more than that, "
               "which includes packing-to-packing fluctuations).")
    out.append(f"**Packing rule.** Disks are placed largest first by {_rule_text(scale)}. The paper does not "
               "state its number of trials; `ext:attempts` shows what φ(L), ε(L) and z do when it changes.")
    ae = [r for s in sections for t in s.tables if t.id == "tab:alpha_exp_2_4_6" for r in t.rows
          if r.get("rs", 0) >= 4 and r.get("paper") is not None]
    if ae:
        d_paper = np.mean([r["ours"] - r["paper"] for r in ae])
        d_form = np.mean([r["ours"] - r["alpha_eff_formula"] for r in ae])
        out.append(f"**alpha_exp.** At R_S = 4 and 6 our alpha_exp lie {d_paper:+.3f} from the paper's on "
                   f"average and {d_form:+.3f} from eq. VA_dlog's alpha_eff over our own sizes "
                   "(alpha_eff(L) grows with L for alpha > 1/2).")
    inj = _transmit_injection()
    out.append(f"**Injection rule.** Rays enter at x = 0 by the rule `{inj}` (uniform in angle over the "
               "inward half-plane when isotropic); the paper does not state its rule. "
               "`transmit(..., injection=...)` offers the others; this report does not measure the difference.")
    rs_box = sorted({ser.rs for s in sections for ser in s.preset.series(scale) if ser.kind == "spread"
                     and ser.rs < 3})
    if rs_box:
        out.append(f"**R_S = 2 in periodic boxes.** For P(r, t) at R_S = 2 the box has R_S = "
                   f"{', '.join(f'{v:g}' for v in rs_box)}: a period must exceed 2 r_max plus two index cells, "
                   "or the largest disk would touch its own image. Slabs at R_S = 2 use the same radius "
                   "rule as every other R_S.")
    failed = [k for k, (v, ok) in checks.items() if not ok]
    if failed:
        out.append("**Headline checks that did not hold at this scale:** " + "; ".join(failed) + ".")
    return out


def write_report(out: Path, sections, scale: Scale, checks, seconds: float, store_dir: Path, seed: int,
                 n_run: int | None = None, n_stored: int = 0):
    from .. import __version__
    from .presets import SCALES

    paper = SCALES["paper"]
    lines = [f"# levyglass reproduction of Burioni, Ubaldi & Vezzani — scale `{scale.name}`", "",
             f"levyglass {__version__}; root seed {seed}; {len(sections)} presets; "
             f"{seconds / 60:.1f} min wall time"
             + (f" ({n_run} tasks run, {n_stored} read from the store of an earlier run)" if n_stored else
                (f" ({n_run} tasks)" if n_run is not None else ""))
             + f"; results store `{store_dir.relative_to(out)}`.", "",
             f"Sizes: r_max ∈ {list(scale.r_max)} (L = R_S·r_max), {scale.rays:,} rays per size, "
             f"{scale.samples} packing sample(s) per size. The paper: r_max up to {max(paper.r_max):g}, "
             f"{paper.rays:,} rays.", "",
             f"Packing: {_rule_text(scale)} (`strategy={scale.strategy!r}`"
             + (f", `attempts={scale.attempts}`" if scale.strategy == "trials" else "") + ").", "",
             *(["**At this scale the sizes are smaller than the paper's; since z(L) grows with L, our z "
                "come out smaller than the paper's** (see *Where we differ*).", ""]
               if max(scale.r_max) < max(paper.r_max) else []),
             "## Headline checks", "", "| statement | value | holds |", "|---|---|---|"]
    for k, (v, ok) in checks.items():
        lines.append(f"| {k} | {v:.3f} | {'yes' if ok else 'no'} |")
    lines.append("")
    for sec in sections:
        p = sec.preset
        lines += [f"## `{p.id}` — {p.title}", "", f"*Paper:* {p.what}", ""]
        for fn, cap in sec.figures:
            lines += [f"![{p.id}](figures/{fn})", "", f"*{cap}*", ""]
        for t in sec.tables:
            lines += [t.markdown(), "", f"CSV: `tables/{_slug(t.id)}.csv`", ""]
        if sec.numbers:
            lines.append("<details><summary>numbers</summary>\n\n```json")
            lines.append(json.dumps(_jsonable(sec.numbers), indent=1, sort_keys=False))
            lines.append("```\n</details>\n")
        for n in sec.notes:
            lines += [f"- {n}"]
        lines.append("")
    lines += ["## Where we differ", ""]
    lines += [d if d.startswith("  - ") else f"- {d}" for d in _differences(sections, scale, checks)]
    lines.append("")
    path = out / "report.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return path


# =============================================================================== entry point
def reproduce(scale="quick", *, only=None, out="results", seed=None, client=None, scheduler=None,
              n_workers=None, progress=True, alpha=None, **overrides) -> ReproduceResult:
    """Run the presets at ``scale`` and write the report into ``out``.

    Parameters
    ----------
    scale : {"quick", "standard", "paper"}
    only : list of str, optional
        Preset ids (default: all, in the paper's order).
    out : path
        Output directory: ``report.md``, ``figures/``, ``tables/``, ``data/``, ``store/``.
    seed : int, optional
        Root seed (default: the scale's pinned seed).
    client, scheduler, n_workers
        Where the sweep runs (see :func:`levyglass.experiments.sweep.run_sweep`).
    alpha : list of float, optional
        Override the alpha list of every preset.
    **overrides
        Fields of :class:`~levyglass.experiments.presets.Scale` (``rays=...``, ``r_max=...``).
    """
    from .sweep import run_sweep

    t0 = time.perf_counter()
    sc = get_scale(scale, **overrides)
    ids = list(only) if only else preset_ids()
    for pid in ids:
        get_preset(pid)
    seed = sc.seed if seed is None else int(seed)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    for d in ("figures", "tables", "data"):
        (out / d).mkdir(exist_ok=True)
    tasks = build_tasks(ids, sc, alpha=alpha)
    digest = hashlib.sha256("\n".join(sorted(t.key for t in tasks)).encode()).hexdigest()[:10]
    store_dir = out / "store" / f"{sc.name}-{digest}"
    cfg = {"reproduce": {"scale": sc.to_dict(), "only": ids, "alpha": alpha}}
    log.info("%d presets, %d tasks -> %s", len(ids), len(tasks), store_dir)
    n_stored = 0
    if (store_dir / "config.json").is_file():  # a rerun: what the store holds is not run again
        from .store import Store

        try:
            n_stored = len(Store.load(store_dir).done_keys() & {t.key for t in tasks})
        except ValueError:
            n_stored = 0
    store = run_sweep(tasks, store_dir, cfg, seed=seed, client=client, scheduler=scheduler,
                      n_workers=n_workers, progress=progress) if tasks else None
    res = Results(store, sc)
    sections = []
    for pid in ids:
        sec = Section(get_preset(pid))
        try:
            analyse(sec, res, sc, out / "figures", alpha)
        except Exception as e:  # noqa: BLE001 - one failed analysis must not lose the others
            log.exception("analysis of %s failed", pid)
            sec.notes.append(f"**analysis failed:** {type(e).__name__}: {e}")
        for t in sec.tables:
            t.write_csv(out / "tables" / f"{_slug(t.id)}.csv")
        for name, ds in sec.data.items():
            ds = _describe(ds.copy())
            ds.attrs.update(preset=pid, scale=sc.name, seed=seed, config=json.dumps(sc.to_dict()),
                            Conventions="CF-1.10")
            ds.to_netcdf(out / "data" / f"{_slug(pid)}__{_slug(name)}.nc", engine="h5netcdf")
        sections.append(sec)
    checks = headline_checks(sections)
    seconds = time.perf_counter() - t0
    report = write_report(out, sections, sc, checks, seconds, store_dir, seed,
                          n_run=len(tasks) - n_stored, n_stored=n_stored)
    log.info("report: %s (%.1f min)", report, seconds / 60)
    return ReproduceResult(out=out, report=report, sections=sections, checks=checks, seconds=seconds)
