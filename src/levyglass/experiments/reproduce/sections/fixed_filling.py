"""Sec. V of the paper: fixed filling fraction f -- z(L) and the z tables at f = 0.7, 0.5."""

from __future__ import annotations

from ._common import _large_note, _table_z
from .transmission import analyse_z_L


def analyse_z_L_fix(sec, res, scale, out, alpha):
    analyse_z_L(sec, res, scale, out, alpha, fill=True)


def analyse_z_fix_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: (s.mfp, s.alpha), lambda s: s.fill, large=True,
             group=lambda s: f"lambda={s.mfp:g}, f={s.fill:g}")
    sec.notes.append(_large_note(scale, "the paper quotes z at its largest size"))


def analyse_z_rs_fix_table(sec, res, scale, out, alpha):
    _table_z(sec, res, scale, out, alpha, lambda s: s.alpha, lambda s: s.rs, large=False,
             group=lambda s: f"R_S={s.rs:g}")
