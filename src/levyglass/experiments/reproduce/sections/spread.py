"""Sec. IV of the paper: P(r, t), the time-resolved transmission and their collapses,
rescaled with the z of the T(L) fit of the same (alpha, lambda, R_S).
"""

from __future__ import annotations

import numpy as np

from ._common import _fit_z, _transmit_series_of, _zdict


def _ours(scale, boxes) -> str:
    """Our periodic boxes, for a caption that repeats the paper's sizes."""
    return ("Ours: " + "; ".join(f"{ss.label()}, L = R_S·r_max = {ss.rs * ss.spread_r_max(scale):g} "
                                f"(r_max = {ss.spread_r_max(scale):g})" for ss in boxes)
            + f", {scale.walkers:,} walkers.")
from ..output import _fig, _slug, _subplots


def analyse_collapse(sec, res, scale, out, alpha):
    from ....fitting.scaling import collapse_time_transmission, fit_z_collapse
    from ....plots import draw_curves

    sp = sec.preset.spec
    fig, axes = _subplots(3, 3)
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
    draw_curves(axes[0], c.xs, c.ys, c.yerrs, c.labels, fmt=".-", ms=2, lw=0.6)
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
    _prt_panel(sec, res, scale, ss, axes[1], ax_best=axes[2])
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, f"{sec.preset.what} {_ours(scale, [ss])}"))


def _prt_z_series(sec, scale, ss, alpha=None):
    """The slab series whose T(L) fixes the z rescaling the periodic box ``ss``: same alpha,
    lambda, method, maximal filling, and the R_S nearest to the box's (R_S = 2 for 2.2)."""
    ts = [x for x in sec.preset.series(scale, alpha) if x.kind == "transmit" and x.fill is None
          and x.alpha == ss.alpha and x.mfp == ss.mfp and x.method == ss.method]
    return min(ts, key=lambda x: abs(x.rs - ss.rs)) if ts else None


def _prt_panel(sec, res, scale, ss, ax, alpha=None, tag="", ax_best=None):
    """P(r, t) of ``ss`` rescaled with l(t) = t^(1/z), z from the T(L) fit of the matching
    slab series (paper Figs. prt_T_t b, prt_lambda, res_d2r_fig), fitted over the same
    large-L sizes as the z tables (tab:z_mfp_max); on ``ax_best`` the same curves at the z
    that minimises the collapse, each with its quality number (lower is better).  The
    late-time MSD slope gives a third z (MSD ~ t^(2/z))."""
    from ....fitting.scaling import collapse_prt, fit_z_collapse
    from ....plots import draw_curves
    from ._common import _large_lo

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
        ser = res.T_series(ts)
        fr = _fit_z(ser, _large_lo(len(ser["L"]), scale))
        z, z_err = fr.z, fr.z_err
        sec.numbers[f"{tag}z from T(L) for P(r,t) ({ss.label()})"] = {**_zdict(fr), "series": ts.label()}
    try:
        cf = fit_z_collapse(collapse_prt, spr.r_edges, p_rt, times, counts=True, n_boot=20)
        sec.numbers[f"{tag}z minimising the P(r,t) collapse ({ss.label()})"] = [cf.z, cf.z_err]
        sec.numbers[f"{tag}P(r,t) collapse quality at its minimum ({ss.label()})"] = cf.quality
    except (ValueError, RuntimeError, FloatingPointError) as e:
        cf = None
        sec.notes.append(f"collapse fit of P(r,t) failed: {e}")
    if z is None:  # no T(L): fall back on the collapse's own z, and say so in the title
        z, z_err, src = (cf.z, cf.z_err, "minimising the collapse") if cf else (2.0, 0.0, "assumed")
    else:
        src = "from T(L)"
    c = collapse_prt(spr.r_edges, p_rt, times, z, counts=True)
    sec.numbers[f"{tag}P(r,t) collapse quality at z {src} ({ss.label()})"] = c.quality
    panels = [(ax, c, z, z_err, src)]
    if ax_best is not None and cf is not None:
        panels.append((ax_best, collapse_prt(spr.r_edges, p_rt, times, cf.z, counts=True), cf.z, cf.z_err,
                       "minimising the collapse"))
    import matplotlib

    for a, cc, zz, ee, how in panels:
        # one colour a time, in order (more times than the default cycle has colours); bins
        # of fewer than about four walkers (error above half the value) not drawn
        a.set_prop_cycle(color=matplotlib.colormaps["viridis"](np.linspace(0.0, 0.92, len(cc.xs))))
        draw_curves(a, cc.xs, cc.ys, cc.yerrs, cc.labels, fmt="-", lw=0.7, max_rel_err=0.5)
        a.set(xscale="log", yscale="log", xlabel="r / t^(1/z)  (r, t in units of r_min)",
              ylabel="t^(1/z) P(r, t)",
              title=f"P(r,t) {ss.label()}\nz = {zz:.2f} ± {ee:.2f} {how}; collapse quality {cc.quality:.3g}")
        a.title.set_fontsize(7)
        a.legend(fontsize=5, ncol=2, title="t")
    # mean square displacement exponent at late times: msd ~ t^(2/z)
    msd = np.asarray(spr.msd)
    tt = np.asarray(spr.times)
    m = tt >= tt.max() / 30
    if m.sum() >= 3:
        from ....fitting.fits import fit_power_law

        f = fit_power_law(tt[m], msd[m], np.asarray(spr.msd_error)[m])
        sec.numbers[f"{tag}MSD exponent 2/z at late times ({ss.label()})"] = [f.exponent, f.exponent_err]
        z_msd = 2.0 / f.exponent
        sec.numbers[f"{tag}z from the late-time MSD, 2/slope ({ss.label()})"] = [
            z_msd, 2.0 * f.exponent_err / f.exponent ** 2]
        sec.notes.append(
            f"{ss.label()}: z = {z:.2f} ({src}), {cf.z:.2f} (best collapse), " if cf is not None else
            f"{ss.label()}: z = {z:.2f} ({src}), ")
        sec.notes[-1] += (f"{z_msd:.2f} from the MSD slope over t ≥ {tt.max() / 30:.3g} "
                          f"(t_max = {tt.max():.3g}, r_max = {ss.spread_r_max(scale):g}). The MSD is the second "
                          "moment of P(r, t); if P = l⁻¹ f(r/l) with l = t^(1/z) it grows as t^(2/z) only "
                          "while f's second moment is finite, and the flights across the largest disks "
                          "(up to 2 r_max) weigh on it far more than on the bulk of P that the collapse fits.")
    import xarray as xr

    sec.data[f"spread_{_slug(ss.label())}"] = xr.Dataset(
        {"msd": ("t", msd), "msd_error": ("t", np.asarray(spr.msd_error))}, coords={"t": tt})
    return z


def analyse_prt_lambda(sec, res, scale, out, alpha):
    fig, axes = _subplots(4, 2)
    boxes = [x for x in sec.preset.series(scale, alpha) if x.kind == "spread"]
    for i, ss in enumerate(boxes[:2]):
        _prt_panel(sec, res, scale, ss, axes[2 * i], alpha, ax_best=axes[2 * i + 1])
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, f"{sec.preset.what} {_ours(scale, boxes)}"))


def analyse_prt_rs2(sec, res, scale, out, alpha):
    fig, (ax, ax_best) = _subplots(2, 2)
    ss = [x for x in sec.preset.series(scale, alpha) if x.kind == "spread"][0]
    _prt_panel(sec, res, scale, ss, ax, alpha, ax_best=ax_best)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, f"{sec.preset.what} {_ours(scale, [ss])}"))
    ts = _prt_z_series(sec, scale, ss, alpha)
    sec.notes.append("A periodic box cannot have R_S = 2 exactly (the largest disk would touch its own "
                     "image, and transport needs each period to exceed 2 r_max plus two index cells); "
                     f"the box has R_S = {ss.rs:g}"
                     + (f", rescaled with z from the T(L) of the R_S = {ts.rs:g} slabs." if ts else "."))
