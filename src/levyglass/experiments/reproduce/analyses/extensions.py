"""Beyond the paper: how phi(L), epsilon(L) and z depend on the unstated number of
tries of the placement rule (``ext:attempts``), and what the walls of an R_S = 2 slab do to
its packing (``ext:walls``).
"""

from __future__ import annotations

import numpy as np

from ...presets import Series
from ._common import _T_dataset, _fit_z, _log_slope, _transmit_series_of, an_geometry_series
from ..output import _fig, _slug, _subplots
from ..sections import Table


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


#: The key of ext:walls' numbers that the report quotes for R_S = 2 (see report._walls_text).
WALLS_KEY = "alpha_exp by layout"


def _layout(s) -> str:
    return f"{s.box()}, R_S = {s.rs:g}"


def _an_walls(sec, res, scale, out, alpha):
    """ext:walls: phi(L) and alpha_exp in slabs at R_S = 2 and 4 and in periodic boxes at
    R_S = 2.5, beside the paper's R_S = 2 alpha_exp."""
    from ....geometry.measures import fit_alpha_exp

    ser = [s for s in sec.preset.series(scale, alpha) if s.kind == "geometry"]
    alphas = sorted({s.alpha for s in ser})
    layouts = sorted({(s.box(), s.rs) for s in ser}, key=lambda b: (b[0] != "slab", b[1]))
    fig, axes = _subplots(len(alphas) + 1, 2, size=(4.8, 3.6))
    for ax in axes[len(alphas) + 1:]:
        ax.set_visible(False)  # a spare panel of the grid
    axes = list(axes[:len(alphas) + 1])
    t = Table(sec.preset.id, sec.preset.title)
    by = {}
    for j, a in enumerate(alphas):
        for i, (box, rs) in enumerate(layouts):
            s = next(x for x in ser if x.alpha == a and x.box() == box and x.rs == rs)
            g = an_geometry_series(res, s, scale)
            fr = fit_alpha_exp(g.L.values, g.phi.values)
            lay = _layout(s)
            by.setdefault(lay, {})[a] = [fr.alpha_exp, fr.alpha_exp_err]
            style = dict(color=f"C{i}", marker="os^"[i % 3], ms=3, ls="--" if box == "periodic" else "-")
            axes[j].plot(g.L, g.phi, label=f"{lay}: α_exp = {fr.alpha_exp:.2f}", **style)
            axes[-1].errorbar([a], [fr.alpha_exp], [fr.alpha_exp_err], fmt="os^"[i % 3], color=f"C{i}",
                              label=lay if j == 0 else None)
            t.add({"alpha": a, "layout": lay}, sec.preset.paper.get(a) if (box, rs) == ("slab", 2.0) else None,
                  fr.alpha_exp, fr.alpha_exp_err, phi_L_min=float(g.phi[0]), phi_L_max=float(g.phi[-1]),
                  L_min=float(g.L[0]), L_max=float(g.L[-1]))
            g.attrs.update(boundary=box)
            sec.data[f"phi_{_slug(s.label())}"] = g
        axes[j].set(xscale="log", yscale="log", xlabel="L = R_S · r_max", ylabel="φ(L) = 1 − f",
                    title=f"α = {a:g}")
        axes[j].legend(fontsize=6)
    pa = [(a, v) for a, v in sorted(sec.preset.paper.items()) if a in alphas]
    if pa:
        axes[-1].plot([a for a, _ in pa], [v for _, v in pa], "k*", ms=8, label="paper, R_S = 2")
    axes[-1].set(xlabel="α", ylabel="α_exp from φ ∝ L^(α_exp − 1)", title="α_exp by layout")
    axes[-1].legend(fontsize=6)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    sec.tables.append(t)
    sec.numbers[WALLS_KEY] = by
    sec.numbers["paper's R_S = 2 alpha_exp"] = {a: v for a, v in pa}
    sec.notes.append("In a slab a disk lies wholly between the walls, so at R_S = 2 the largest disks "
                     "(diameter up to L) fit only in a strip around x = L/2; a periodic box has no walls "
                     "(its period must exceed 2 r_max, hence R_S = 2.5). 'paper' is the paper's R_S = 2 "
                     "alpha_exp (tab:alpha_exp_2_4_6).")
