"""What an analysis produces: a report section with numbers, tables (CSV beside the
paper's values), figures and notes, and the result of the whole run.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..._files import atomic_path
from ..presets import Preset


@dataclass
class Table:
    id: str
    title: str
    rows: list = field(default_factory=list)  # dicts: params..., paper, ours, err, diff_sigma

    def add(self, params: dict, paper, ours, err, **extra):
        d = dict(params)
        d.update(paper=paper, ours=ours, err=err,
                 diff_sigma=(ours - paper) / err if (paper is not None and err and err > 0
                                                     and np.isfinite(ours)) else None)
        d.update(extra)
        self.rows.append(d)

    def write_csv(self, path: Path):
        keys = []
        for r in self.rows:
            for k in r:
                if k not in keys:
                    keys.append(k)
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            for r in self.rows:
                w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})

    def markdown(self) -> str:
        pk = [k for k in self.rows[0] if k not in ("paper", "ours", "err", "diff_sigma")] if self.rows else []
        head = "| " + " | ".join(pk + ["paper", "ours", "± err", "Δ/σ"]) + " |"
        sep = "|" + "---|" * (len(pk) + 4)
        lines = [head, sep]
        for r in self.rows:
            def fmt(v, nd=3):
                if v is None or (isinstance(v, float) and not np.isfinite(v)):
                    return "–"
                return f"{v:.{nd}g}" if isinstance(v, float) else str(v)
            cells = [fmt(r[k]) for k in pk]
            cells += [fmt(r["paper"]), f"{r['ours']:.3f}" if np.isfinite(r["ours"]) else "–",
                      f"{r['err']:.3f}" if r["err"] is not None and np.isfinite(r["err"]) else "–",
                      f"{r['diff_sigma']:+.1f}" if r["diff_sigma"] is not None else "–"]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


@dataclass
class Section:
    preset: Preset
    figures: list = field(default_factory=list)  # (filename, caption)
    tables: list = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    data: dict = field(default_factory=dict)     # name -> xarray.Dataset


@dataclass
class ReproduceResult:
    """What :func:`reproduce` made: the output directory, report path and sections."""

    out: Path
    report: Path
    sections: list
    checks: dict
    seconds: float
