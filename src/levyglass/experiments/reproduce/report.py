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


def _walls(sections):
    """What ext:walls measured, or None when the report has no ext:walls: ``by`` (alpha_exp
    by layout: {layout: {alpha: [value, error]}}), ``paper`` (the paper's R_S = 2 values,
    {alpha: value}), and the mean distance to the paper's R_S = 2 of our R_S = 2 slabs
    (``d_slab``) and of the periodic boxes (``d_box``)."""
    from .sections.extensions import WALLS_KEY

    for sec in sections:
        if WALLS_KEY in sec.numbers:
            by = sec.numbers[WALLS_KEY]
            paper = sec.numbers.get("paper's R_S = 2 alpha_exp", {})

            def dist(lays):
                d = [abs(by[lay][a][0] - v) for lay in lays for a, v in paper.items() if a in by[lay]]
                return float(np.mean(d)) if d else float("nan")

            return {"by": by, "paper": paper, "d_slab": dist([k for k in by if k == "slab, R_S = 2"]),
                    "d_box": dist([k for k in by if k.startswith("periodic")])}
    return None


def _walls_text(w) -> str:
    """What ext:walls measured, in one sentence of numbers, and what follows from them."""
    by, paper = w["by"], w["paper"]
    alphas = ", ".join(f"{a:g}" for a in sorted(next(iter(by.values()))))
    parts = "; ".join(f"{lay}: " + ", ".join(f"{v[0]:.2f}" for _, v in sorted(by[lay].items()))
                      for lay in by)
    pv = ", ".join(f"{paper[a]:.2f}" for a in sorted(paper))
    text = f"alpha_exp at alpha = {alphas} is {parts}; the paper's R_S = 2 gives {pv}. "
    if w["d_box"] < w["d_slab"]:
        return text + (f"Without walls the packing comes closer to the paper's R_S = 2 (mean |Δα_exp| "
                       f"{w['d_box']:.2f} against {w['d_slab']:.2f} for our R_S = 2 slabs): the paper's "
                       "R_S = 2 slabs do not seem to confine their disks as ours do (it does not say how its "
                       "walls meet the disks), which is the likely reason our R_S = 2 z differ from the paper's.")
    return text + (f"Our R_S = 2 slabs are as close to the paper's R_S = 2 as periodic boxes or closer "
                   f"(mean |Δα_exp| {w['d_slab']:.2f} against {w['d_box']:.2f}): the walls do not explain "
                   "a difference here.")


def _far_row(tid, r, paper, walls=None) -> str:
    """One z-table entry more than 3 sigma from the paper's, with the reason that fits it."""
    what = ", ".join(f"{k} = {r[k]:g}" for k in ("alpha", "rs", "mfp", "fill") if r.get(k) is not None)
    L_max = r.get("L_max", float("nan"))
    L_paper = r.get("rs", 6.0) * max(paper.r_max)
    head = f"{tid} ({what}): {r['ours']:.3f} ± {r['err']:.3f} against {r['paper']:.2f} ({r['diff_sigma']:+.1f}σ). "
    if r.get("rs") == 2.0 and walls is not None and walls["d_box"] < walls["d_slab"]:
        return head + ("At R_S = 2 our slab is not the paper's medium: its walls confine the largest disks, "
                       "and a packing without walls comes closer to the paper's R_S = 2 one (*R_S = 2 and "
                       "the walls* below, ext:walls).")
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
    from ..presets import SCALES

    paper = SCALES["paper"]
    walls = _walls(sections)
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
                out.append("  - " + _far_row(tid, r, paper, walls))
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
    if ae2 or walls is not None:
        far2 = [r for r in ae2 if abs(r["diff_sigma"]) > 3]
        text = "**R_S = 2 and the walls.** "
        if ae2:
            text += (f"At R_S = 2 our alpha_exp lie {np.mean([r['ours'] - r['paper'] for r in ae2]):+.3f} "
                     f"from the paper's on average ({len(far2)} of {len(ae2)} beyond 3σ, between "
                     f"{min(r['ours'] for r in ae2):.2f} and {max(r['ours'] for r in ae2):.2f} against "
                     f"the paper's {min(r['paper'] for r in ae2):.2f} to {max(r['paper'] for r in ae2):.2f}). ")
        text += ("A disk of a slab lies wholly between its walls, so at R_S = 2 the largest disks "
                 "(diameter up to L) fit only in a strip around x = L/2. ")
        if walls is not None:
            text += f"ext:walls measures it: {_walls_text(walls)}"
        else:
            text += "Run ext:walls to compare with periodic boxes."
        out.append(text)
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


def write_report(out: Path, sections, scale: Scale, checks, seconds: float, store_dirs, seed: int,
                 n_run: int | None = None, n_stored: int = 0):
    from ... import __version__
    from ..presets import SCALES

    paper = SCALES["paper"]
    lines = [f"# levyglass reproduction of Burioni, Ubaldi & Vezzani — scale `{scale.name}`", "",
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
    return atomic_write(out / "report.md", "\n".join(lines) + "\n")
