"""``levyglass reproduce``: rerun the paper's figures and tables and write a report.

Why this package exists: it is the reason levyglass exists.  It turns the presets of
:mod:`levyglass.experiments.presets` into independent tasks, runs them as one sweep (Dask,
resumable store), then analyses the stored results -- power-law fits with honest errors,
z(L) windows, phi(L) and alpha_exp, collapses -- and writes ``report.md`` with every figure
as PNG, every table beside the paper's values, the data as netCDF and each table as CSV.

The analysis reads only stored results; it never calls a kernel.  Rerunning the same
command reuses the store (nothing is recomputed).  One module a step:

* :mod:`.plan` -- presets x scale -> tasks;
* :mod:`.stored` -- the stored results, read back by series;
* :mod:`.sections` -- the paper's section analyses, one a preset, and their registry;
* :mod:`.contents` -- what an analysis produces (numbers, tables, figures, notes);
* :mod:`.checks` -- the paper's headline statements and their named thresholds;
* :mod:`.report` -- ``report.md``, its prose written from the configuration;
* :mod:`.output` -- figure and dataset helpers (CF attributes, talk-ready figures);
* :mod:`.run` -- :func:`reproduce`, the whole pipeline.
"""

from __future__ import annotations

from .plan import build_tasks
from .run import reproduce
from .contents import ReproduceResult

__all__ = ["reproduce", "build_tasks", "ReproduceResult"]
