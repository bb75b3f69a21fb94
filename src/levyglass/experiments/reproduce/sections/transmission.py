"""Sec. IV of the paper: total transmission T(L) and the exponent z, z(L) on sliding
windows, z against alpha_eff, lambda and R_S, the crossing lengths, the packing failure
at alpha = 0.2 and 0.6.
"""

from __future__ import annotations

import math

import numpy as np

from ...presets import Series
from ._common import (_T_dataset, _break_point, _fit_z, _fit_z_extrapolated, _large_lo, _large_note,
                      _table_z, _transmit_series_of, _zdict, geometry_series_dataset, transmission_series_panel)
from .geometry import _alpha_exp_and_eff
from ..contents import Table
from ..output import _fig, _slug, _subplots


def analyse_t_and_phi(sec, res, scale, out, alpha):
    from ....fitting.fits import fit_z

    s = _transmit_series_of(sec.preset, scale, alpha)[0]
    ser = res.T_series(s)
    g = geometry_series_dataset(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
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
        sec.notes.append(f"L_D: the break of the best two-segment power law of φ(L) lies at L = {ser['L'][k]:g} "
                         f"here against the paper's ~650 (our sizes are L = {', '.join(f'{v:g}' for v in ser['L'])}: "
                         "the break can only fall on one of them).")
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


def analyse_T_L_scale(sec, res, scale, out, alpha):
    zs = transmission_series_panel(sec, res, scale, alpha, out)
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
    # beside the paper's R_S = 6 column of tab:z_d2r: the whole-range fit and z(L) of the
    # largest window of four sizes
    from ....fitting.fits import z_windows
    from ...presets import PAPER_TABLES

    paper = PAPER_TABLES["tab:z_d2r"]
    t = Table("tab:z_d2r (R_S = 6 column)", "z at maximal filling, R_S = 6, lambda = 1")
    for s, (fr, ser) in zs.items():
        w = z_windows(ser["L"], ser["T"], ser["T_err"], width=min(4, len(ser["L"])), step=1)
        t.add({"alpha": s.alpha, "rs": s.rs, "mfp": s.mfp}, paper.get((s.alpha, 6.0)), fr.z, fr.z_err,
              L_min=float(ser["L"][0]), L_max=float(ser["L"][-1]), z_last_window=float(w.z[-1]),
              z_last_window_err=float(w.z_err[-1]), last_window_L_mid=float(w.L_mid[-1]))
    sec.tables.append(t)


def analyse_z_L(sec, res, scale, out, alpha, fill=False):
    from ....fitting.fits import z_windows
    from ....fitting.scaling import z_ansatz

    fig, (ax,) = _subplots(size=(6, 4.2))
    series = _transmit_series_of(sec.preset, scale, alpha)
    fills = {s.fill for s in series}
    for s in series:
        ser = res.T_series(s)
        w = z_windows(ser["L"], ser["T"], ser["T_err"], width=min(4, len(ser["L"])), step=1)
        # a filling common to every line is in the title already
        lab = s.label().replace(f", f={s.fill:g}", "") if len(fills) == 1 and s.fill is not None else s.label()
        ax.errorbar(w.L_mid, w.z, w.z_err, fmt="o-", ms=3, label=lab)
        sec.numbers[f"z(L) {s.label()}"] = {f"{lm:g}": [float(z), float(e)] for lm, z, e in zip(w.L_mid, w.z, w.z_err)}
        if not fill:
            ax.axhline(z_ansatz(s.alpha), ls=":", lw=0.6)
        ds = w.to_dataset()
        ds.attrs.update(alpha=s.alpha, rs=s.rs, mfp=s.mfp, fill=-1.0 if s.fill is None else s.fill)
        sec.data[f"zL_{_slug(s.label())}"] = ds
        n = len(ser["L"])
        if n >= 5:  # z on the lower and the upper half of the sizes (sharing the middle one)
            from ....fitting.fits import fit_z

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


def analyse_z_alpha_eff(sec, res, scale, out, alpha):
    from ....fitting.scaling import z_ansatz, z_levy_lorentz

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


def analyse_crossing(sec, res, scale, out, alpha):
    analyse_z_L(sec, res, scale, out, alpha, fill=True)
    sec.notes.append("The paper's Fig. crossing_lengths is a sketch; we draw it from measured z(L) at "
                     "f = 0.7, alpha = 1, for three lambda.")


#: Section number of tab:z_mfp_max: by alpha, by lambda, z and L_e of the fits with an
#: extrapolation length (read by the report's *Where we differ*).
LAMBDA_KEY = "z with an extrapolation length, by alpha and lambda"


def analyse_z_mfp_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.mfp, large=True,
             group=lambda s: f"lambda={s.mfp:g}")
    sec.notes.append(_large_note(scale, "'fits at large L', as the paper"))
    # the same series with T = A (L + L_e)^-(z-1) over every size: the boundary layer of
    # a few mean free paths that a power law over sizes not far above it cannot hold
    t = Table("lambda: z with an extrapolation length",
              "z from T = A (L + L_e)^-(z-1) over every size, R_S = 6, maximal filling")
    by = {}
    for s in _transmit_series_of(sec.preset, scale, alpha):
        ser = res.T_series(s)
        if np.count_nonzero(ser["transmitted"] > 0) < 4:
            continue
        fe = _fit_z_extrapolated(ser)
        t.add({"alpha": s.alpha, "mfp": s.mfp}, sec.preset.paper.get((s.alpha, s.mfp)), fe.z, fe.z_err,
              L_e=fe.L_e, L_e_err=fe.L_e_err, L_min=fe.x_range[0], L_max=fe.x_range[1],
              chi2_red=fe.chi2_red)
        by.setdefault(f"{s.alpha:g}", {})[f"{s.mfp:g}"] = {
            "z": fe.z, "z_err": fe.z_err, "L_e": fe.L_e, "L_e_err": fe.L_e_err,
            "chi2_red": fe.chi2_red, "L_range": list(fe.x_range)}
    if t.rows:
        sec.tables.append(t)
        sec.numbers[LAMBDA_KEY] = by


def analyse_z_rs_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.rs, large=False,
             group=lambda s: f"R_S={s.rs:g}")


def analyse_ps_3lambda(sec, res, scale, out, alpha):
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
    L_ours = ", ".join(sorted({f"{s.rs * s.sizes(scale)[-1]:g}" for s in _transmit_series_of(sec.preset, scale, alpha)}))
    sec.figures.append((fn, f"{sec.preset.what} Ours: p_s at our largest slab, L = {L_ours}."))
