"""Sec. IV of the paper: P(r, t), the time-resolved transmission and their collapses,
rescaled with the z of the T(L) fit of the same (alpha, lambda, R_S).
"""

from __future__ import annotations

import numpy as np

from ._common import _fit_z, _transmit_series_of, _zdict
from ..output import _fig, _slug, _subplots


def analyse_collapse(sec, res, scale, out, alpha):
    from ....fitting.scaling import collapse_time_transmission, fit_z_collapse
    from ....plots import draw_curves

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
    from ....fitting.scaling import collapse_prt, fit_z_collapse
    from ....plots import draw_curves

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
    draw_curves(ax, c.xs, c.ys, c.yerrs, c.labels, fmt="-", lw=0.7)
    ax.set(xscale="log", yscale="log", xlabel="r / t^(1/z)", ylabel="t^(1/z) P(r, t)",
           title=f"P(r,t) {ss.label()}\nz = {z:.2f} ± {z_err:.2f} {src}, collapse {c.quality:.3g}")
    ax.title.set_fontsize(7)
    ax.legend(fontsize=5, ncol=2)
    # mean square displacement exponent at late times: msd ~ t^(2/z)
    msd = np.asarray(spr.msd)
    tt = np.asarray(spr.times)
    m = tt >= tt.max() / 30
    if m.sum() >= 3:
        from ....fitting.fits import fit_power_law

        f = fit_power_law(tt[m], msd[m], np.asarray(spr.msd_error)[m])
        sec.numbers[f"{tag}MSD exponent 2/z at late times ({ss.label()})"] = [f.exponent, f.exponent_err]
    import xarray as xr

    sec.data[f"spread_{_slug(ss.label())}"] = xr.Dataset(
        {"msd": ("t", msd), "msd_error": ("t", np.asarray(spr.msd_error))}, coords={"t": tt})
    return z


def analyse_prt_lambda(sec, res, scale, out, alpha):
    fig, axes = _subplots(2)
    for ax, ss in zip(axes, [x for x in sec.preset.series(scale, alpha) if x.kind == "spread"]):
        _prt_panel(sec, res, scale, ss, ax, alpha)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))


def analyse_prt_rs2(sec, res, scale, out, alpha):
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
