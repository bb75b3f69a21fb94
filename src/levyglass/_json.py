"""JSON conversion of numpy values, shared by files, stores and the CLI's ``--json`` output."""

from __future__ import annotations

import numpy as np

__all__ = ["json_default", "json_default_str"]


def json_default(o):
    """``default=`` for :func:`json.dumps`: numpy scalars and arrays to Python; else TypeError."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def json_default_str(o):
    """Like :func:`json_default`, but anything else becomes its ``str`` (for printing)."""
    try:
        return json_default(o)
    except TypeError:
        return str(o)
