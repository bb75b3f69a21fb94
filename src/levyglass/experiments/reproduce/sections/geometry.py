"""Sec. III of the paper: the turbid fraction phi(L), V/A, alpha_eff(L), epsilon(L) and
the fitted alpha_exp (with its table for R_S = 2, 4, 6).
"""

from __future__ import annotations

import numpy as np

from ._common import _geometry_series_of, _log_slope, _va_all_radii, geometry_series_dataset
from ..output import _fig, _slug, _subplots
from ..contents import Table


def analyse_phi(sec, res, scale, out, alpha):
    from ....geometry.measures import fit_alpha_exp

    fig, (ax,) = _subplots()
    for s in _geometry_series_of(sec.preset, scale, alpha):
        ds = geometry_series_dataset(res, s, scale)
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


def analyse_va(sec, res, scale, out, alpha):
    from ....geometry.measures import va_analytic, va_asymptotic

    fig, (ax,) = _subplots(size=(6, 4.5))
    worst = 0.0
    placed_over = 0.0
    for i, s in enumerate(_geometry_series_of(sec.preset, scale, alpha)):
        ds = geometry_series_dataset(res, s, scale)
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


def analyse_alpha_eff_curves(sec, res, scale, out, alpha):
    from ....geometry.measures import alpha_eff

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
        sec.numbers[f"alpha_eff(alpha={a}) at r_max = 1000 (L = 6 r_max = 6000)"] = float(alpha_eff(a, 1000.0))


def analyse_epsilon(sec, res, scale, out, alpha):
    fig, (ax,) = _subplots()
    for s in _geometry_series_of(sec.preset, scale, alpha):
        ds = geometry_series_dataset(res, s, scale)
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
    from ....geometry.measures import alpha_eff_window, fit_alpha_exp

    ds = geometry_series_dataset(res, s, scale)
    fr = fit_alpha_exp(ds.L.values, ds.phi.values)
    sizes = s.sizes(scale)
    ae = float(alpha_eff_window(s.alpha, min(sizes), max(sizes)))
    return fr, ae, ds


def analyse_alpha_exp(sec, res, scale, out, alpha):
    fig, axes = _subplots(2, 2)
    A, AX, AXE, AE = [], [], [], []
    for s in _geometry_series_of(sec.preset, scale, alpha):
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


def analyse_alpha_exp_table(sec, res, scale, out, alpha):
    t = Table(sec.preset.id, sec.preset.title)
    for s in _geometry_series_of(sec.preset, scale, alpha):
        fr, ae, _ = _alpha_exp_and_eff(res, s, scale)
        t.add({"rs": s.rs, "alpha": s.alpha}, sec.preset.paper.get((s.rs, s.alpha)),
              fr.alpha_exp, fr.alpha_exp_err, alpha_eff_formula=ae)
    sec.tables.append(t)
    sec.notes.append("'ours' is alpha_exp from the fit phi ~ L^(alpha_exp - 1) on the packings of each R_S; "
                     "alpha_eff_formula is eq. VA_dlog averaged over the same r_max range.")
