"""``report.md``: every section beside the paper, and prose written from the
configuration and the results (so no sentence can go stale).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..._files import atomic_write
from ..presets import Scale
from ..._provenance import provenance_line
from .sections.extensions import ANNEALED_KEY, LEVY_KEY, PINNING_KEY, THREE_D_KEY
from .sections.transmission import LAMBDA_KEY
from .output import _jsonable, _slug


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

    from ...transport.observables import transmit

    return inspect.signature(transmit).parameters["injection"].default


def _far_row(tid, r, paper) -> str:
    """One z-table entry more than 3 sigma from the paper's, with the reason that fits it."""
    what = ", ".join(f"{k} = {r[k]:g}" for k in ("alpha", "rs", "mfp", "fill") if r.get(k) is not None)
    L_max = r.get("L_max", float("nan"))
    # the paper's largest slab: R_S r_max = 6 * 1500 at maximal filling, L = 1.2 10^4 at
    # fixed filling (Sec. V: "the maximum size L = 1.2 10^4")
    L_paper = 1.2e4 if r.get("fill") is not None else r.get("rs", 6.0) * max(paper.r_max)
    head = f"{tid} ({what}): {r['ours']:.3f} ± {r['err']:.3f} against {r['paper']:.2f} ({r['diff_sigma']:+.1f}σ). "
    if r["ours"] < r["paper"] and L_max < L_paper:
        return head + (f"Below the paper's; our fit reaches L = {L_max:g}, the paper's {L_paper:g}: the "
                       "headline scale (docs/paper) measures what the larger sizes change"
                       + ("; at λ > 1 the bullet on λ measures the slab's boundary layer too."
                          if (r.get("mfp") or 1.0) > 1.0 else "."))
    if r["ours"] > r["paper"] and L_max < L_paper:
        return head + (f"Above the paper's although our sizes are smaller (L ≤ {L_max:g}): not explained "
                       "by size; compare the z(L) figures and the packing rule (ext:attempts).")
    tail = "At the paper's sizes: not explained by size."
    zl, el, mid = r.get("z_last_window"), r.get("z_last_window_err"), r.get("last_window_L_mid")
    if zl is not None and el and mid:
        n = (zl - r["paper"]) / el
        tail = (f"At the paper's sizes the whole-range fit is not the paper's; z(L) of the last window "
                f"(L ≈ {mid:.3g}) is {zl:.3f} ± {el:.3f}, {zl - r['paper']:+.3f} from it ({n:+.1f}σ)"
                + (": the paper's value reads as the large-L z(L)." if abs(n) <= 3 else
                   ": not the large-L z(L) either."))
    return head + tail


def _paper_rs_pairs(alphas):
    """(paper z at R_S = 2, paper z at R_S = 6) for each alpha (tab:z_d2r)."""
    from ..presets import PAPER_TABLES

    tab = PAPER_TABLES["tab:z_d2r"]
    return [(tab[(a, 2.0)], tab[(a, 6.0)]) for a in alphas if (a, 2.0) in tab and (a, 6.0) in tab]


def _lambda_text(sections) -> str | None:
    """The *Where we differ* bullet on λ: tab:z_mfp_max's differences from λ = 1, then the
    same with an extrapolation length in the fit (measured, never assumed)."""
    rows = [r for s in sections for t in s.tables if t.id == "tab:z_mfp_max" for r in t.rows]
    z = {(r["alpha"], r["mfp"]): r for r in rows}
    lams = sorted({m for _, m in z}, reverse=True)
    if 1.0 not in lams or len(lams) < 2:
        return None
    others = [m for m in lams if m != 1.0]

    def diffs(get):
        out = {}
        for m in others:
            for a in sorted({a for a, _ in z}):
                g, g1 = get(a, m), get(a, 1.0)
                if g is not None and g1 is not None:
                    out.setdefault(m, []).append((a, g[0] - g1[0], math.hypot(g[1], g1[1])))
        return out

    def fmt(d):
        return "; ".join(f"z(λ = {m:g}) − z(λ = 1): " + ", ".join(
            f"α = {a:g}: {v:+.3f} ± {e:.3f}" for a, v, e in vals) for m, vals in d.items())

    def beyond(vals):
        return [a for a, v, e in vals if e > 0 and abs(v) > 3 * e]

    plain = diffs(lambda a, m: (z[a, m]["ours"], z[a, m]["err"]) if (a, m) in z else None)
    r0 = rows[0]
    text = (f"**λ (tab:z_mfp_max).** The paper finds z independent of λ at large L. Our fits at large L "
            f"(L = {r0['L_min']:g} … {r0['L_max']:g}): {fmt(plain)}.")
    ext = next((s.numbers[LAMBDA_KEY] for s in sections if LAMBDA_KEY in s.numbers), None)
    if not ext:
        return text
    zx = {(float(a), float(m)): v for a, by in ext.items() for m, v in by.items()}
    shifted = diffs(lambda a, m: (zx[a, m]["z"], zx[a, m]["z_err"]) if (a, m) in zx else None)
    le = "; ".join(", ".join(
        f"{zx[a, m]['L_e']:.0f} ± {zx[a, m]['L_e_err']:.0f}" for a in sorted({a for a, mm in zx if mm == m}))
        + f" at λ = {m:g}" for m in lams if any(mm == m for _, mm in zx))
    lo, hi = next(iter(zx.values()))["L_range"]
    text += (f" With an extrapolation length in the fit, T = A (L + L_e)^−(z−1) over every size "
             f"(L = {lo:g} … {hi:g}), L_e is {le} (α = "
             f"{', '.join(f'{a:g}' for a in sorted({a for a, _ in zx}))}), and {fmt(shifted)}.")
    big = max(others)
    if big > 1.0 and big in plain and big in shifted:
        before, after = beyond(plain[big]), beyond(shifted[big])
        ratio = [zx[a, big]["L_e"] / big for a, _, _ in shifted[big]]
        grow = np.median([e2 / e1 for (_, _, e1), (_, _, e2) in zip(plain[big], shifted[big]) if e1 > 0])
        span = (f"{min(ratio):.0f}" if f"{min(ratio):.0f}" == f"{max(ratio):.0f}"
                else f"{min(ratio):.0f}–{max(ratio):.0f}")
        if before and not after:
            text += (f" The drop of the power-law fits at λ = {big:g} is the slab's boundary layer "
                     f"(L_e ≈ {span} λ, which our sizes are not far above): "
                     f"with it in the fit, z at λ = {big:g} agrees with λ = 1 within 3σ at every α, "
                     f"as the paper finds, with error bars {grow:.1f} times those of the power law "
                     "(one more parameter).")
        elif after:
            text += (f" The extrapolation length does not remove the difference at α = "
                     f"{', '.join(f'{a:g}' for a in after)} (beyond 3σ with it in the fit).")
        else:
            text += f" Either way, z at λ = {big:g} agrees with λ = 1 within 3σ."
    return text


def _differences(sections, scale: Scale, checks) -> list[str]:
    """The 'where we differ' bullets, every number and setting from the configuration and
    the results (so that they cannot go stale)."""
    from ..presets import SCALES

    paper = SCALES["paper"]
    out = []
    tabs = [t for s in sections for t in s.tables if t.id.startswith("tab:z")]
    if any(t.id == "tab:z_d2r" for t in tabs):  # fig:T_L_scale's column repeats its R_S = 6 entries
        tabs = [t for t in tabs if t.id != "tab:z_d2r (R_S = 6 column)"]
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
                   + ("; whether the sizes explain the difference is measured at the paper's sizes by "
                      "`levyglass reproduce --scale headline` (docs/paper), not assumed here."
                      if smaller else "."))
        win = [r for _, r in big if r.get("z_last_window") is not None and r.get("z_last_window_err")]
        if win and not smaller:
            near = [r for r in win if abs(r["z_last_window"] - r["paper"]) <= 3 * r["z_last_window_err"]]
            dw = np.mean([r["z_last_window"] - r["paper"] for r in win])
            out.append(f"**Whole range or large L.** The last z(L) window (around L ≈ "
                       f"{np.median([r['last_window_L_mid'] for r in win]):.3g}) lies within 3σ of the paper's "
                       f"value for {len(near)} of {len(win)} entries ({dw:+.3f} on average, against "
                       f"{np.mean([r['ours'] - r['paper'] for r in win]):+.3f} for the fit over the whole range"
                       + ("): the paper's numbers read as large-L values of z(L), not as fits over its "
                          "whole range (the paper does not say which they are)."
                          if len(near) >= 0.75 * len(win) else
                          "): neither the whole-range fit nor the large-L z(L) gives the paper's numbers."))
        far = [(tid, r) for tid, r in big if abs(r["diff_sigma"]) > 3]
        if far:
            out.append("**Entries beyond 3σ**, each with its reason:")
            for tid, r in far:
                out.append("  - " + _far_row(tid, r, paper))
    lam = _lambda_text(sections)
    if lam:
        out.append(lam)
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
    ae2 = [r for s in sections for t in s.tables if t.id == "tab:alpha_exp_2_4_6" for r in t.rows
           if r.get("rs") == 2.0 and r.get("diff_sigma") is not None]
    if ae2:
        far2 = [r for r in ae2 if abs(r["diff_sigma"]) > 3]
        z2 = {r["alpha"]: r["ours"] for s in sections for t in s.tables if t.id == "tab:z_d2r"
              for r in t.rows if r.get("rs") == 2.0}
        z6 = {r["alpha"]: r["ours"] for s in sections for t in s.tables if t.id == "tab:z_d2r"
              for r in t.rows if r.get("rs") == 6.0}
        both = sorted(set(z2) & set(z6))
        text = (f"**R_S = 2.** The largest disk is as wide as the slab (its centre range is the line "
                f"x = L/2, where it is placed as the paper's rule does). Our R_S = 2 alpha_exp lie "
                f"{np.mean([r['ours'] - r['paper'] for r in ae2]):+.3f} from the paper's on average "
                f"({len(far2)} of {len(ae2)} beyond 3σ).")
        if both:
            text += (f" Our z at R_S = 2 minus z at R_S = 6: "
                     f"{np.mean([z2[a] - z6[a] for a in both]):+.3f} on average over α = "
                     f"{', '.join(f'{a:g}' for a in both)} (the paper: "
                     f"{np.mean([paper_z2 - paper_z6 for paper_z2, paper_z6 in _paper_rs_pairs(both)]):+.3f}).")
        out.append(text)
    pin = next((s.numbers[PINNING_KEY] for s in sections if PINNING_KEY in s.numbers), None)
    if pin is not None:
        parts = "; ".join(f"{k}: {v:.3f}" for k, v in pin["by"].items())
        out.append(f"**Unstated geometric choices, pinned on φ(L).** The paper states neither its trials a "
                   f"disk nor how many radii it offers; its α_exp (tab:alpha_exp_2_4_6, R_S = 6) do not "
                   f"depend on the rays, so ext:pinning measures them for each reading (fits up to "
                   f"L = {pin['L_max']:g}; mean |α_exp − paper's|: {parts}). Nearest: {pin['best']}; "
                   f"the pinned reading (ext:pinned) is {pin['pinned']}.")
    dz = next((s.numbers["z pinned - z default"] for s in sections if "z pinned - z default" in s.numbers), None)
    if dz:
        m = np.mean([v[0] for v in dz.values()])
        out.append(f"**z with the pinned choices.** z(pinned) − z(default) is {m:+.3f} on average over "
                   f"α = {', '.join(f'{a:g}' for a in sorted(dz))} ("
                   + ", ".join(f"{a:g}: {v[0]:+.3f} ± {v[1]:.3f}" for a, v in sorted(dz.items())) + ").")
    ann = next((s.numbers[ANNEALED_KEY] for s in sections if ANNEALED_KEY in s.numbers), None)
    if ann:
        far = {a: v for a, v in ann.items() if v[1] > 0 and abs(v[0]) > 3 * v[1]}
        out.append("**Quenched against annealed (ext:annealed).** z_annealed − z_quenched: "
                   + ", ".join(f"α = {a}: {v[0]:+.3f} ± {v[1]:.3f}" for a, v in ann.items())
                   + f"; {len(far)} of {len(ann)} beyond 3σ"
                   + (f" (α = {', '.join(far)}): there the glass's correlated steps and independent "
                      "steps from the same law cross the slab differently." if far else
                      ": within the errors, independent steps from the glass's law cross the slab "
                      "as the glass does."))
    lv = next((s.numbers[LEVY_KEY] for s in sections if LEVY_KEY in s.numbers), None)
    if lv:
        far = [a for a, v in lv.items() if v[1] > 0 and abs(v[0]) > 3 * v[1]]
        out.append("**The Lévy-walk control (ext:levy_walk).** z − (1 + α/2) of independent Pareto steps "
                   "(α = 2: exponential steps, against z = 2): "
                   + ", ".join(f"α = {a}: {v[0]:+.3f} ± {v[1]:.3f}" for a, v in lv.items())
                   + (f"; beyond 3σ at α = {', '.join(far)}." if far else "; every one within 3σ."))
    z3 = next((s.numbers["z 3D"] for s in sections if "z 3D" in s.numbers), None)
    if z3:
        sec3 = next(s for s in sections if "z 3D" in s.numbers)
        a = sorted(z3, key=float)
        zs = [z3[k][0] for k in a]
        rising = all(y2 > y1 for y1, y2 in zip(zs, zs[1:]))
        below = [k for k in a if z3[k][0] + 3 * z3[k][1] < 2.0]
        ans = sec3.numbers.get("z 3D - ansatz 2/(2 - alpha_eff)", {})
        text = ("**Three dimensions (ext:3d).** z of spheres in 3D slabs: "
                + ", ".join(f"α = {k}: {z3[k][0]:.3f} ± {z3[k][1]:.3f}" for k in a)
                + f". It {'rises' if rising else 'does not rise monotonically'} with α, and lies "
                  f"more than 3σ below 2 (superdiffusive) at {len(below)} of {len(a)} α"
                + (f" ({', '.join(below)})" if below else "") + ".")
        if ans:
            text += (" z − 2/(2 − α_eff): " + ", ".join(f"{k}: {ans[k]:+.3f}" for k in a if k in ans) + ".")
        d2 = sec3.numbers.get(THREE_D_KEY)
        if d2:
            text += (" z(3D) − z(2D) of the same rule: "
                     + ", ".join(f"{k}: {v[0]:+.3f} ± {v[1]:.3f}" for k, v in d2.items())
                     + " (the 3D slabs are thinner than the 2D ones, so part of it is the size).")
        out.append(text)
    inj = _transmit_injection()
    ch = [r for s in sections for t in s.tables if t.id == "ext:choices" for r in t.rows]
    chw = [r for s in sections for t in s.tables if t.id == "ext:choices weighting" for r in t.rows]
    text = (f"**Unstated choices.** Rays enter at x = 0 by the rule `{inj}` (uniform in angle over the "
            "inward half-plane when isotropic); the paper does not state its rule. ")
    if ch:
        def dz(r):
            return (f"α = {r['alpha']:g}: {r['dz']:+.3f} ± {r['dz_err']:.3f}"
                    + (" (beyond 3σ)" if r["dz_err"] and abs(r["dz"]) > 3 * r["dz_err"] else ""))

        groups = {}
        for r in ch[1:]:
            if not str(r["choice"]).startswith("default"):
                groups.setdefault(r["choice"], []).append(dz(r))
        lo, hi = ch[0]["L_min"], ch[0]["L_max"]
        text += (f"`ext:choices` measures what each unstated choice changed alone does to z over "
                 f"L = {lo:g} … {hi:g}: " + "; ".join(f"{k}: " + ", ".join(v) for k, v in groups.items())
                 + ".")
        if chw:
            text += (" The fit's weighting (unweighted least squares in log-log against binomial weights, "
                     "the whole series): " + ", ".join(f"α = {r['alpha']:g}: {r['dz']:+.3f}" for r in chw)
                     + ".")
    else:
        text += ("`transmit(..., injection=...)` offers the others; `ext:choices` measures the "
                 "difference (not run here).")
    out.append(text)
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


def write_report(out: Path, sections, scale: Scale, checks, seconds: float, store_dirs, seed: int,
                 n_run: int | None = None, n_stored: int = 0):
    from ... import __version__
    from ..presets import SCALES

    paper = SCALES["paper"]
    lines = [f"# levyglass reproduction of Burioni, Ubaldi & Vezzani — scale `{scale.name}`", "",
             provenance_line(), "",
             f"levyglass {__version__}; root seed {seed}; {len(sections)} presets; "
             f"{seconds / 60:.1f} min wall time"
             + (f" ({n_run} tasks run, {n_stored} read from the stores of earlier runs)" if n_stored else
                (f" ({n_run} tasks)" if n_run is not None else ""))
             + "; results " + ("stores " if len(store_dirs) > 1 else "store ")
             + ", ".join(f"`{Path(d).relative_to(out)}`" for d in store_dirs) + ".", "",
             f"Sizes: r_max ∈ {list(scale.r_max)} (L = R_S·r_max), {scale.rays:,} rays per size, "
             f"{scale.samples} packing sample(s) per size. The paper: r_max up to {max(paper.r_max):g}, "
             f"{paper.rays:,} rays.", "",
             f"Packing: {_rule_text(scale)} (`strategy={scale.strategy!r}`"
             + (f", `attempts={scale.attempts}`" if scale.strategy == "trials" else "") + ").", "",
             *([f"**At this scale the slabs are smaller than the paper's** (r_max ≤ {max(scale.r_max):g} "
                f"against {max(paper.r_max):g}); *Where we differ* says what that does and does not explain.", ""]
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
    return atomic_write(out / "report.md", "\n".join(lines) + "\n")
