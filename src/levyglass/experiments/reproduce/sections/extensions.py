"""Beyond the paper: how phi(L), epsilon(L) and z depend on the unstated number of
tries of the placement rule (``ext:attempts``); the paper's unstated geometric choices pinned
on its alpha_exp (``ext:pinning``), and z(alpha) with them (``ext:pinned``).
"""

from __future__ import annotations

import numpy as np

from ...presets import Series
from ._common import (_T_dataset, _fit_z, _log_slope, _transmit_series_of, _zdict,
                      geometry_series_dataset)
from ..output import _fig, _slug, _subplots
from ..contents import Table


def analyse_attempts(sec, res, scale, out, alpha):
    """ext:attempts: phi(L), epsilon(L) and z against the number of trials a disk."""
    fig, axes = _subplots(3, 3, size=(4.2, 3.4))
    t = Table(sec.preset.id, sec.preset.title)
    alphas = sorted({s.alpha for s in _transmit_series_of(sec.preset, scale, alpha)})
    for j, a in enumerate(alphas):
        for s in [x for x in _transmit_series_of(sec.preset, scale, alpha) if x.alpha == a]:
            strategy, attempts = s.rule(scale)
            rule = "free (saturated)" if strategy == "free" else f"{attempts:,} trials"
            g = geometry_series_dataset(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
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


#: The key of ext:pinning's result that the report quotes (see report._differences).
PINNING_KEY = "pinned reading"


def _reading(s, scale) -> str:
    strategy, attempts = s.rule(scale)
    rule = "free" if strategy == "free" else f"{attempts:,} trials"
    return f"{rule}, coverage {1.0 if s.coverage is None else s.coverage:g}"


def analyse_pinning(sec, res, scale, out, alpha):
    """ext:pinning: alpha_exp(alpha) at R_S = 6 for each reading of the paper's unstated
    geometric choices (trials a disk, coverage), against the paper's R_S = 6 alpha_exp; the
    reading with the smallest mean |alpha_exp - paper| is the pinned one."""
    from ....geometry.measures import fit_alpha_exp

    ser = [s for s in sec.preset.series(scale, alpha) if s.kind == "geometry"]
    readings = []
    for s in ser:
        if _reading(s, scale) not in readings:
            readings.append(_reading(s, scale))
    fig, axes = _subplots(2, 2, size=(4.8, 3.6))
    t = Table(sec.preset.id, sec.preset.title)
    by = {}
    for i, rd in enumerate(readings):
        A, AX, AXE = [], [], []
        for s in sorted((x for x in ser if _reading(x, scale) == rd), key=lambda x: x.alpha):
            g = geometry_series_dataset(res, s, scale)
            fr = fit_alpha_exp(g.L.values, g.phi.values)
            A.append(s.alpha), AX.append(fr.alpha_exp), AXE.append(fr.alpha_exp_err)
            t.add({"alpha": s.alpha, "reading": rd}, sec.preset.paper.get(s.alpha), fr.alpha_exp,
                  fr.alpha_exp_err, phi_L_max=float(g.phi[-1]), L_max=float(g.L[-1]))
            sec.data[f"phi_{_slug(s.label())}"] = g
        pa = [(a, x) for a, x in zip(A, AX) if a in sec.preset.paper]
        d = float(np.mean([abs(x - sec.preset.paper[a]) for a, x in pa])) if pa else float("nan")
        by[rd] = {"mean |alpha_exp - paper|": d, "alpha": A, "alpha_exp": AX, "alpha_exp_err": AXE}
        style = dict(color=f"C{i}", marker="os^v<>"[i % 6], ms=4, ls="-" if "coverage 1," in rd + "," else "--")
        axes[0].errorbar(A, AX, AXE, label=f"{rd}: mean |Δ| = {d:.3f}", **style)
        axes[1].plot(A, np.array(AX) - np.array([sec.preset.paper.get(a, np.nan) for a in A]), **style)
    pa = sorted(sec.preset.paper.items())
    axes[0].plot([a for a, _ in pa], [v for _, v in pa], "k*", ms=9, ls="none", label="paper, R_S = 6")
    axes[0].set(xlabel="α", ylabel="α_exp from φ(L) ∝ L^(α_exp − 1)", title="α_exp by reading")
    axes[0].legend(fontsize=6)
    axes[1].axhline(0.0, color="k", lw=0.7)
    axes[1].set(xlabel="α", ylabel="α_exp − paper's", title="distance to the paper's α_exp")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    best = min(by, key=lambda k: by[k]["mean |alpha_exp - paper|"])
    from ...presets import PINNED_ATTEMPTS

    sec.numbers[PINNING_KEY] = {"best": best, "by": {k: v["mean |alpha_exp - paper|"] for k, v in by.items()},
                                "pinned": f"{PINNED_ATTEMPTS:,} trials, coverage 1",
                                "L_max": float(max(s.sizes(scale)) * 6.0)}
    sec.notes.append(f"Nearest the paper's α_exp at this scale: {best} (mean |Δ| "
                     f"{by[best]['mean |alpha_exp - paper|']:.3f}); the pinned reading of ext:pinned is "
                     f"{PINNED_ATTEMPTS:,} trials, coverage 1"
                     + ("." if best == f"{PINNED_ATTEMPTS:,} trials, coverage 1" else
                        " — this scale's measurement picks another reading."))


def analyse_pinned(sec, res, scale, out, alpha):
    """ext:pinned: z(alpha) at the pinned reading beside the default one (fig:T_L_scale's
    series) and the paper's R_S = 6 z."""
    from ...presets import PINNED_ATTEMPTS

    fig, axes = _subplots(2, 2, size=(4.8, 3.6))
    t = Table(sec.preset.id, sec.preset.title)
    rows = {}
    for s in _transmit_series_of(sec.preset, scale, alpha):
        default = Series(**{**s.__dict__, "strategy": None, "attempts": None})
        for name, ss in (("pinned", s), ("default", default)):
            if name == "default" and not res.has(ss):
                continue  # the default reading is fig:T_L_scale's: not run with this preset
            ser = res.T_series(ss)
            fr = _fit_z(ser)
            rows.setdefault(name, []).append((s.alpha, fr.z, fr.z_err))
            if name == "pinned":
                t.add({"alpha": s.alpha, "reading": f"{PINNED_ATTEMPTS:,} trials"},
                      sec.preset.paper.get(s.alpha), fr.z, fr.z_err, L_max=float(ser["L"][-1]))
                axes[0].errorbar(ser["L"], ser["T"], ser["T_err"], fmt="o", ms=3, label=f"α = {s.alpha:g}")
                sec.data[f"T_{_slug(s.label())}"] = _T_dataset(ser, s)
    for name, st in (("pinned", dict(fmt="o", color="C0")), ("default", dict(fmt="s", color="C1", mfc="none"))):
        if name in rows:
            a, z, e = map(np.array, zip(*rows[name]))
            lab = f"{PINNED_ATTEMPTS:,} trials (pinned)" if name == "pinned" else f"{scale.attempts:,} trials (default)"
            axes[1].errorbar(a, z, e, label=lab, **st)
    pa = sorted(sec.preset.paper.items())
    axes[1].plot([a for a, _ in pa], [v for _, v in pa], "k*", ms=9, ls="none", label="paper, R_S = 6")
    axes[0].set(xscale="log", yscale="log", xlabel="L = 6 r_max (units of r_min)", ylabel="T(L)",
                title=f"T(L), {PINNED_ATTEMPTS:,} trials a disk")
    axes[0].legend(fontsize=6)
    axes[1].set(xlabel="α", ylabel="z from T(L) ∝ L^−(z−1)", title="z(α): pinned and default readings")
    axes[1].legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    if "pinned" in rows and "default" in rows:
        dz = {a: (zp - zd, float(np.hypot(ep, ed))) for (a, zp, ep), (_, zd, ed) in
              zip(sorted(rows["pinned"]), sorted(rows["default"]))}
        sec.numbers["z pinned - z default"] = {a: [v[0], v[1]] for a, v in dz.items()}


def analyse_annealed(sec, res, scale, out, alpha):
    """ext:annealed: T(L) of the glass and of its annealed walk (independent steps from the
    glass's own measured step law, the same slab and injection), z_quenched and z_annealed
    against alpha beside 1 + alpha/2 (independent Pareto steps) and the paper's ansatz
    2/(2 - alpha_eff), with alpha_eff from eq. VA_dlog over the slabs' sizes and measured
    (alpha_exp), and the time-resolved transmission of both
    at the largest slab."""
    from ....fitting.scaling import z_ansatz
    from ....geometry.measures import alpha_eff_window, fit_alpha_exp

    ser_all = sec.preset.series(scale, alpha)
    glass = sorted((s for s in ser_all if s.kind == "transmit"), key=lambda s: s.alpha)
    fig, axes = _subplots(3, 3, size=(4.6, 3.6))
    t = Table(sec.preset.id, sec.preset.title)
    A, ZQ, ZQE, ZA, ZAE, AX, AE = [], [], [], [], [], [], []
    for j, s in enumerate(glass):
        sa = Series(**{**s.__dict__, "kind": "annealed"})
        sq, sn = res.T_series(s), res.T_series(sa)
        fq, fa = _fit_z(sq), _fit_z(sn)
        g = geometry_series_dataset(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
        ax_fit = fit_alpha_exp(g.L.values, g.phi.values)
        sizes = s.sizes(scale)
        ae = float(alpha_eff_window(s.alpha, min(sizes), max(sizes)))  # eq. VA_dlog over the slabs
        col = f"C{j % 10}"
        axes[0].errorbar(sq["L"], sq["T"], sq["T_err"], fmt="o", ms=3, color=col, label=f"α = {s.alpha:g}")
        axes[0].errorbar(sn["L"], sn["T"], sn["T_err"], fmt="s", ms=3, mfc="none", color=col)
        d, de = fa.z - fq.z, float(np.hypot(fa.z_err, fq.z_err))
        t.add({"alpha": s.alpha}, None, fa.z - fq.z, de, z_quenched=fq.z, z_quenched_err=fq.z_err,
              z_annealed=fa.z, z_annealed_err=fa.z_err, one_plus_half_alpha=1 + s.alpha / 2,
              ansatz_alpha_exp=float(z_ansatz(ax_fit.alpha_exp)), alpha_exp=ax_fit.alpha_exp,
              alpha_eff=ae, ansatz_alpha_eff=float(z_ansatz(min(ae, 1.0))))
        AE.append(ae)
        A.append(s.alpha), ZQ.append(fq.z), ZQE.append(fq.z_err), ZA.append(fa.z), ZAE.append(fa.z_err)
        AX.append(ax_fit.alpha_exp)
        sec.data[f"T_{_slug(s.label())}"] = _T_dataset(sq, s)
        sec.data[f"T_annealed_{_slug(s.label())}"] = _T_dataset(sn, sa)
        # time-resolved transmission at the largest slab, per unit time
        L_max = s.sizes(scale)[-1]
        for tr, style in ((res.transmission(s, L_max), "-"), (res.transmission(sa, L_max), "--")):
            e = np.asarray(tr.time_edges)
            h = np.asarray(tr.time_hist_transmitted, dtype=float) / tr.n_rays / np.diff(e)
            m = h > 0
            c = np.sqrt(e[:-1] * e[1:])
            axes[2].plot(c[m], h[m], style, color=col, lw=0.8)
    A, ZQ, ZQE, ZA, ZAE, AX = map(np.array, (A, ZQ, ZQE, ZA, ZAE, AX))
    axes[0].set(xscale="log", yscale="log", xlabel="L = R_S r_max (units of r_min)", ylabel="T(L)",
                title="T(L): glass (filled) and annealed walk (open)")
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].errorbar(A, ZQ, ZQE, fmt="o", label="z quenched (the glass)")
    axes[1].errorbar(A, ZA, ZAE, fmt="s", mfc="none", label="z annealed (its steps, independent)")
    aa = np.linspace(0.0, 2.0, 100)
    axes[1].plot(aa, 1 + aa / 2, "k:", lw=0.8, label="1 + α/2 (Lévy walk)")
    axes[1].plot(A, z_ansatz(np.minimum(AX, 1.0)), "k^", ms=4, mfc="none", label="2/(2 − α_exp), ansatz")
    axes[1].plot(A, z_ansatz(np.minimum(np.array(AE), 1.0)), "kv", ms=4, mfc="none",
                 label="2/(2 − α_eff), ansatz (eq. VA_dlog)")
    axes[1].axhline(2.0, color="gray", lw=0.5)
    axes[1].set(xlabel="α", ylabel="z from T(L) ∝ L^−(z−1)", title="quenched against annealed")
    axes[1].legend(fontsize=6)
    axes[2].set(xscale="log", yscale="log", xlabel="exit time t (units of r_min; speed 1)",
                ylabel="T(L, t) per unit time", title="time-resolved T at the largest L (dashed: annealed)")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    sec.numbers[ANNEALED_KEY] = {f"{a:g}": [float(za - zq), float(np.hypot(ea, eq))]
                                 for a, zq, eq, za, ea in zip(A, ZQ, ZQE, ZA, ZAE)}
    sec.notes.append("'ours' is z_annealed − z_quenched ± the two fits' errors combined; the annealed "
                     "walk draws every step afresh from the step-length law its glass measured at the "
                     "same size (law from a tenth of the glass's rays a batch, cut-off included), so any "
                     "difference is the correlation of the glass's steps.")


#: The key of ext:annealed's result that the report quotes.
ANNEALED_KEY = "z annealed - z quenched"


#: The key of ext:levy_walk's result that the report quotes.
LEVY_KEY = "z - (1 + alpha/2) of the Lévy walk"


def analyse_levy_walk(sec, res, scale, out, alpha):
    """ext:levy_walk: z from T(L) of walkers with independent Pareto steps against
    1 + alpha/2 (T ~ L^-(alpha/2)), and of exponential steps against 2."""
    ser = sorted((s for s in sec.preset.series(scale, alpha) if s.kind == "levy"), key=lambda s: s.alpha)
    fig, axes = _subplots(2, 2, size=(4.8, 3.6))
    t = Table(sec.preset.id, sec.preset.title)
    got = {}
    from ....fitting.fits import fit_z

    for j, s in enumerate(ser):
        sq = res.T_series(s)
        # sizes where no walker got through (exponential steps: T ~ 1/L) cannot enter a
        # log-log fit; they are dropped, and the table says which range was fitted
        ok = (sq["transmitted"] > 0) & (sq["transmitted"] < sq["n_rays"])
        sq = {k: (v[ok] if isinstance(v, np.ndarray) and v.shape[:1] == ok.shape else v) for k, v in sq.items()}
        fr = fit_z(sq["L"], sq["transmitted"], sq["n_rays"])
        expected = 2.0 if s.law == "exponential" else 1.0 + s.alpha / 2.0
        law = "exponential" if s.law == "exponential" else f"Pareto α = {s.alpha:g}"
        t.add({"law": law, "alpha": s.alpha}, None, fr.z, fr.z_err, expected=expected,
              diff_from_expected_sigma=(fr.z - expected) / fr.z_err if fr.z_err > 0 else None,
              chi2_red=fr.chi2_red, L_min=float(sq["L"][0]), L_max=float(sq["L"][-1]))
        got[f"{s.alpha:g}"] = [float(fr.z - expected), float(fr.z_err)]
        h = axes[0].errorbar(sq["L"], sq["T"], sq["T_err"], fmt="os^v"[j % 4], ms=4,
                             label=f"{law}: z = {fr.z:.3f} ± {fr.z_err:.3f}")
        axes[0].plot(sq["L"], fr.predict(sq["L"]), "-", lw=0.8, color=h[0].get_color())
        axes[1].errorbar([s.alpha], [fr.z], [fr.z_err], fmt="os^v"[j % 4], color=h[0].get_color())
        sec.data[f"T_{_slug(s.label())}"] = _T_dataset(sq, s)
    aa = np.linspace(0.0, 2.0, 50)
    axes[1].plot(aa, 1 + aa / 2, "k:", lw=0.8, label="1 + α/2")
    axes[1].axhline(2.0, color="gray", lw=0.5)
    axes[0].set(xscale="log", yscale="log", xlabel="slab thickness L (units of the shortest step)",
                ylabel="T(L)", title="Lévy walks in a slab")
    axes[0].legend(fontsize=6)
    axes[1].set(xlabel="α (2: exponential steps)", ylabel="z from T(L) ∝ L^−(z−1)",
                title="z against 1 + α/2")
    axes[1].legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    sec.numbers[LEVY_KEY] = got
    sec.notes.append("'ours' is z from the fit of T(L) over every size; 'expected' is 1 + α/2 for Pareto "
                     "steps and 2 for exponential ones; diff_from_expected_sigma is their difference in "
                     "the fit's standard errors.")


#: The key of ext:3d's result that the report quotes.
THREE_D_KEY = "z 3D - z 2D"


def analyse_three_d(sec, res, scale, out, alpha):
    """ext:3d: z(alpha) of spheres in a 3D slab from T(L), beside the 2D z of the same rule
    (fig:T_L_scale's series, when the reproduction ran it), the paper's ansatz
    2/(2 - alpha_eff) with alpha_eff over the slabs' sizes (the same in any d: with
    beta = alpha + d - 1 the d cancels) and measured (alpha_exp from phi(L) of the spheres),
    and 1 + alpha/2."""
    from ....fitting.scaling import z_ansatz
    from ....geometry.measures import alpha_eff_window, fit_alpha_exp

    glass = sorted((s for s in sec.preset.series(scale, alpha) if s.kind == "transmit"),
                   key=lambda s: s.alpha)
    fig, axes = _subplots(3, 3, size=(4.6, 3.6))
    t = Table(sec.preset.id, sec.preset.title)
    A, Z3, E3, Z2, E2, AX, AE = [], [], [], [], [], [], []
    for j, s in enumerate(glass):
        ser = res.T_series(s)
        fr = _fit_z(ser)
        g = geometry_series_dataset(res, Series(**{**s.__dict__, "kind": "geometry"}), scale)
        ax_fit = fit_alpha_exp(g.L.values, g.phi.values)
        sizes = s.sizes(scale)
        ae = float(alpha_eff_window(s.alpha, min(sizes), max(sizes), d=3))
        flat = Series(kind="transmit", alpha=s.alpha)  # fig:T_L_scale's 2D series
        z2 = e2 = float("nan")
        if res.has(flat):
            f2 = _fit_z(res.T_series(flat))
            z2, e2 = f2.z, f2.z_err
        col = f"C{j % 10}"
        axes[0].errorbar(ser["L"], ser["T"], ser["T_err"], fmt="o", ms=3, color=col, label=f"α = {s.alpha:g}")
        axes[2].plot(g.L.values, g.phi.values, "o-", ms=3, color=col)
        t.add({"alpha": s.alpha}, None, fr.z, fr.z_err, z_2d=z2, z_2d_err=e2,
              ansatz_alpha_eff=float(z_ansatz(min(ae, 1.0))), alpha_eff=ae,
              ansatz_alpha_exp=float(z_ansatz(min(ax_fit.alpha_exp, 1.0))), alpha_exp=ax_fit.alpha_exp,
              alpha_exp_err=ax_fit.alpha_exp_err, one_plus_half_alpha=1 + s.alpha / 2,
              L_max=float(ser["L"][-1]))
        A.append(s.alpha), Z3.append(fr.z), E3.append(fr.z_err), Z2.append(z2), E2.append(e2)
        AX.append(ax_fit.alpha_exp), AE.append(ae)
        sec.data[f"T_{_slug(s.label())}"] = _T_dataset(ser, s)
        sec.data[f"phi_{_slug(s.label())}"] = g
    A, Z3, E3, Z2, E2, AX, AE = map(np.array, (A, Z3, E3, Z2, E2, AX, AE))
    axes[0].set(xscale="log", yscale="log", xlabel="L = 6 r_max (units of r_min)", ylabel="T(L)",
                title="T(L) of 3D slabs of spheres")
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].errorbar(A, Z3, E3, fmt="o", label="z, 3D (spheres)")
    if np.any(np.isfinite(Z2)):
        axes[1].errorbar(A, Z2, E2, fmt="s", mfc="none", label="z, 2D (disks, fig:T_L_scale)")
    aa = np.linspace(0.0, 2.0, 100)
    axes[1].plot(aa, 1 + aa / 2, "k:", lw=0.8, label="1 + α/2 (Lévy walk)")
    axes[1].plot(A, z_ansatz(np.minimum(AE, 1.0)), "kv", ms=4, mfc="none", label="2/(2 − α_eff), ansatz")
    axes[1].plot(A, z_ansatz(np.minimum(AX, 1.0)), "k^", ms=4, mfc="none", label="2/(2 − α_exp), ansatz")
    axes[1].axhline(2.0, color="gray", lw=0.5)
    axes[1].set(xlabel="α", ylabel="z from T(L) ∝ L^−(z−1)", title="z(α) in 3D and 2D")
    axes[1].legend(fontsize=6)
    axes[2].set(xscale="log", yscale="log", xlabel="L (units of r_min)", ylabel="φ(L) = 1 − f",
                title="turbid fraction of the 3D slabs")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    sec.numbers["z 3D"] = {f"{a:g}": [float(z), float(e)] for a, z, e in zip(A, Z3, E3)}
    sec.numbers["z 3D - ansatz 2/(2 - alpha_eff)"] = {
        f"{a:g}": float(z - z_ansatz(min(ae, 1.0))) for a, z, ae in zip(A, Z3, AE)}
    sec.numbers["alpha_exp 3D"] = {f"{a:g}": float(x) for a, x in zip(A, AX)}
    if np.any(np.isfinite(Z2)):
        sec.numbers[THREE_D_KEY] = {f"{a:g}": [float(z3 - z2), float(np.hypot(e3, e2))]
                                    for a, z3, e3, z2, e2 in zip(A, Z3, E3, Z2, E2) if np.isfinite(z2)}
    sec.notes.append("'ours' is z of the 3D slabs ± its fit error; z_2d is the 2D z of the same rule "
                     "at the 2D sizes (fig:T_L_scale), so the two series reach different L. "
                     f"The 3D slabs are {', '.join(f'{6 * r:g}' for r in glass[0].sizes(scale))} thick "
                     "(R_S = 6, Ly = Lz = 2 Lx) when the 2D ones reach "
                     f"{6 * max(scale.r_max):g}.")


#: The readings of ext:choices, each the default with one choice changed: (name, Series
#: fields).  The first is the default itself (the paper's rule as levyglass reads it).
CHOICES = (("default: isotropic injection, 10,000 trials, coverage 1", {}),
           ("lambertian injection", {"injection": "lambertian"}),
           ("normal injection", {"injection": "normal"}),
           ("1,000 trials a disk", {"attempts": 1_000}),
           ("100,000 trials a disk", {"attempts": 100_000}),
           ("coverage 2", {"coverage": 2.0}))


def _choice_of(s) -> str:
    for name, var in CHOICES[1:]:
        if all(getattr(s, k) == v for k, v in var.items()):
            return name
    return CHOICES[0][0]


def analyse_choices(sec, res, scale, out, alpha):
    """ext:choices: z over three sizes around one mid size for each of the paper's unstated
    choices changed alone (injection rule, trials a disk, coverage), its difference from the
    default reading; and the fit's weighting on the default's whole T(L) series."""
    from ....fitting.fits import fit_power_law

    ser = _transmit_series_of(sec.preset, scale, alpha)
    alphas = sorted({s.alpha for s in ser})
    names = [n for n, _ in CHOICES]
    t = Table(sec.preset.id, sec.preset.title)
    tw = Table(f"{sec.preset.id} weighting", "The fit's weighting, on the default's whole T(L) series")
    fig, axes = _subplots(1, 1, size=(6.4, 3.8))
    ax = axes[0]
    for j, a in enumerate(alphas):
        fits = {}
        for s in (x for x in ser if x.alpha == a):
            tser = res.T_series(s)
            fits[_choice_of(s)] = (_fit_z(tser), tser, s)
        base, _, _ = fits[names[0]]
        sizes = fits[names[0]][2].sizes(scale)
        rows = []
        for i, name in enumerate(names):
            if name not in fits:
                continue
            fr, tser, s = fits[name]
            dz = fr.z - base.z
            dz_err = float(np.hypot(fr.z_err, base.z_err)) if i else 0.0
            t.add({"alpha": a, "choice": name}, None, fr.z, fr.z_err, dz=dz, dz_err=dz_err,
                  L_min=float(tser["L"][0]), L_max=float(tser["L"][-1]),
                  T_L_max=float(tser["T"][-1]))
            sec.numbers[f"alpha={a:g}: {name}"] = {**_zdict(fr), "dz": dz, "dz_err": dz_err}
            sec.data[f"T_{_slug(s.label())}"] = _T_dataset(tser, s)
            rows.append((i, dz, dz_err))
        # the weighting: the default reading over the scale's whole series (fig:T_L_scale's)
        whole = Series(kind="transmit", alpha=a)
        if res.has(whole):
            w = res.T_series(whole)
            fw = _fit_z(w)
            fu = fit_power_law(w["L"], w["T"])
            zu = 1.0 - fu.exponent
            name = "unweighted fit, whole series (default: weighted)"
            tw.add({"alpha": a, "fit": name}, None, zu, fu.exponent_err, dz=zu - fw.z,
                   z_weighted=fw.z, z_weighted_err=fw.z_err, L_min=float(w["L"][0]),
                   L_max=float(w["L"][-1]))
            sec.numbers[f"alpha={a:g}: {name}"] = {"z": zu, "z_err": fu.exponent_err,
                                                    "z_weighted": fw.z, "dz": zu - fw.z}
            rows.append((len(names), zu - fw.z, fu.exponent_err))
        x = np.array([r[0] for r in rows]) + (j - (len(alphas) - 1) / 2) * 0.18
        ax.errorbar(x, [r[1] for r in rows], [r[2] for r in rows], fmt="os^v"[j % 4], ms=5,
                    capsize=2, label=f"α = {a:g} (default z = {base.z:.3f} ± {base.z_err:.3f}, "
                                     f"r_max {sizes[0]:g}–{sizes[-1]:g})")
    ax.axhline(0.0, color="k", lw=0.7)
    labels = ["default", "lambertian", "normal", "10³ trials", "10⁵ trials", "coverage 2",
              "unweighted\nwhole-range fit"]
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set(ylabel="z − z(default)", title="One unstated choice at a time: the change in z")
    ax.legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    if tw.rows:
        sec.tables.append(tw)
    big = [r for r in t.rows if r["choice"] != names[0] and r.get("dz_err")
           and abs(r["dz"]) > 3 * r["dz_err"]]
    sec.notes.append(
        "Each reading changes one choice of the default and keeps the rest; z is the weighted fit "
        "over the three sizes of the table (L_min to L_max). The injection readings use the default "
        "readings' packings (only the rays differ), the trials and coverage readings their own "
        "packings (one sample: their dz also holds the packing-to-packing spread, which the error "
        "does not). " + ("More than 3 sigma from the default: " + "; ".join(
            f"alpha = {r['alpha']:g}, {r['choice']}: dz = {r['dz']:+.3f} ± {r['dz_err']:.3f}"
            for r in big) + "." if big else "No reading moves z by more than 3 sigma."))
