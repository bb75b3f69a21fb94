"""The analyses of ``levyglass reproduce``, one per preset, grouped by the paper's sections.

Each analysis reads stored results (never a kernel), fits, draws its figure and fills its
:class:`~levyglass.experiments.reproduce.sections.Section`: ``fn(sec, res, scale, out,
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

from .extensions import _an_annealed, _an_attempts, _an_pinned, _an_pinning
from .fixed_filling import _an_z_fix_table, _an_z_L_fix, _an_z_rs_fix_table
from .geometry import (_an_alpha_eff_curves, _an_alpha_exp, _an_alpha_exp_table, _an_epsilon, _an_phi,
                       _an_va)
from .packing import _an_phi_methods, _an_single_step, _an_sistema
from .spread import _an_collapse, _an_prt_lambda, _an_prt_rs2
from .transmission import (_an_crossing, _an_ps_3lambda, _an_t_and_phi, _an_T_L_scale, _an_z_alpha_eff,
                           _an_z_L, _an_z_mfp_table, _an_z_rs_table)

__all__ = ["ANALYSES", "analyse"]

#: Preset.analysis -> the function that analyses it.
ANALYSES = {
    # Sec. II
    "phi_methods": _an_phi_methods,
    "single_step": _an_single_step,
    "sistema": _an_sistema,
    # Sec. III
    "phi": _an_phi,
    "va": _an_va,
    "alpha_eff_curves": _an_alpha_eff_curves,
    "epsilon": _an_epsilon,
    "alpha_exp": _an_alpha_exp,
    "alpha_exp_table": _an_alpha_exp_table,
    # Sec. IV: transmission
    "t_and_phi": _an_t_and_phi,
    "T_L_scale": _an_T_L_scale,
    "z_L": _an_z_L,
    "z_alpha_eff": _an_z_alpha_eff,
    "crossing": _an_crossing,
    "z_mfp_table": _an_z_mfp_table,
    "z_rs_table": _an_z_rs_table,
    "ps_3lambda": _an_ps_3lambda,
    # Sec. IV: P(r, t)
    "collapse": _an_collapse,
    "prt_lambda": _an_prt_lambda,
    "prt_rs2": _an_prt_rs2,
    # Sec. V
    "z_L_fix": _an_z_L_fix,
    "z_fix_table": _an_z_fix_table,
    "z_rs_fix_table": _an_z_rs_fix_table,
    # beyond the paper
    "attempts": _an_attempts,
    "pinning": _an_pinning,
    "pinned": _an_pinned,
    "annealed": _an_annealed,
}


def analyse(sec, res, scale, out, alpha=None):
    """Run the preset's analysis (:data:`ANALYSES`) on stored results into ``sec``."""
    try:
        fn = ANALYSES[sec.preset.analysis]
    except KeyError:
        raise ValueError(f"preset {sec.preset.id}: no analysis named {sec.preset.analysis!r}; "
                         f"known: {sorted(ANALYSES)}") from None
    fn(sec, res, scale, out, alpha)
