"""The paper's headline statements, evaluated on what was run.

Each check compares a number measured from the sections with a named threshold of
:data:`THRESHOLDS`, so what "holds" means is written once and shown in the report.
"""

from __future__ import annotations

import math

import numpy as np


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
        if low.any():  # an alpha override may leave none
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
