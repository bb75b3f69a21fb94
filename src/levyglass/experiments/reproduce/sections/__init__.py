"""The analyses of ``levyglass reproduce``, one per preset, grouped by the paper's sections.

Each analysis reads stored results (never a kernel), fits, draws its figure and fills its
:class:`~levyglass.experiments.reproduce.contents.Section`: ``fn(sec, res, scale, out,
alpha)``.  A preset names its analysis (``Preset.analysis``); :data:`ANALYSES` is the one
map from those names to the functions (a test checks it against the presets).

* :mod:`.packing` -- Sec. II: packing prescriptions, a trajectory, a glass;
* :mod:`.geometry` -- Sec. III: phi(L), V/A, alpha_eff, epsilon(L), alpha_exp;
* :mod:`.transmission` -- Sec. IV: T(L) and z, z(L), z against alpha_eff, lambda and R_S;
* :mod:`.spread` -- Sec. IV: P(r, t) and its collapse;
* :mod:`.fixed_filling` -- Sec. V: fixed filling fraction;
* :mod:`.extensions` -- beyond the paper (``ext:`` presets).
"""

from __future__ import annotations

from .extensions import (analyse_annealed, analyse_attempts, analyse_choices, analyse_levy_walk,
                         analyse_pinned,
                         analyse_pinning, analyse_three_d)
from .fixed_filling import analyse_z_fix_table, analyse_z_L_fix, analyse_z_rs_fix_table
from .geometry import (analyse_alpha_eff_curves, analyse_alpha_exp, analyse_alpha_exp_table, analyse_epsilon, analyse_phi,
                       analyse_va)
from .packing import analyse_phi_methods, analyse_single_step, analyse_glass
from .spread import analyse_collapse, analyse_prt_lambda, analyse_prt_rs2
from .transmission import (analyse_crossing, analyse_ps_3lambda, analyse_t_and_phi, analyse_T_L_scale, analyse_z_alpha_eff,
                           analyse_z_L, analyse_z_mfp_table, analyse_z_rs_table)

__all__ = ["ANALYSES", "analyse"]

#: Preset.analysis -> the function that analyses it.
ANALYSES = {
    # Sec. II
    "phi_methods": analyse_phi_methods,
    "single_step": analyse_single_step,
    "sistema": analyse_glass,
    # Sec. III
    "phi": analyse_phi,
    "va": analyse_va,
    "alpha_eff_curves": analyse_alpha_eff_curves,
    "epsilon": analyse_epsilon,
    "alpha_exp": analyse_alpha_exp,
    "alpha_exp_table": analyse_alpha_exp_table,
    # Sec. IV: transmission
    "t_and_phi": analyse_t_and_phi,
    "T_L_scale": analyse_T_L_scale,
    "z_L": analyse_z_L,
    "z_alpha_eff": analyse_z_alpha_eff,
    "crossing": analyse_crossing,
    "z_mfp_table": analyse_z_mfp_table,
    "z_rs_table": analyse_z_rs_table,
    "ps_3lambda": analyse_ps_3lambda,
    # Sec. IV: P(r, t)
    "collapse": analyse_collapse,
    "prt_lambda": analyse_prt_lambda,
    "prt_rs2": analyse_prt_rs2,
    # Sec. V
    "z_L_fix": analyse_z_L_fix,
    "z_fix_table": analyse_z_fix_table,
    "z_rs_fix_table": analyse_z_rs_fix_table,
    # beyond the paper
    "attempts": analyse_attempts,
    "pinning": analyse_pinning,
    "pinned": analyse_pinned,
    "choices": analyse_choices,
    "annealed": analyse_annealed,
    "three_d": analyse_three_d,
    "levy_walk": analyse_levy_walk,
}


def analyse(sec, res, scale, out, alpha=None):
    """Run the preset's analysis (:data:`ANALYSES`) on stored results into ``sec``."""
    try:
        fn = ANALYSES[sec.preset.analysis]
    except KeyError:
        raise ValueError(f"preset {sec.preset.id}: no analysis named {sec.preset.analysis!r}; "
                         f"known: {sorted(ANALYSES)}") from None
    fn(sec, res, scale, out, alpha)
