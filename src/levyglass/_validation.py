"""Argument checks shared by the public API.

Every public function validates its input here, before any kernel runs, so that a bad
value is reported as a ``ValueError`` naming the parameter and the allowed range.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

__all__ = [
    "format_duration",
    "check_real",
    "check_int",
    "check_choice",
    "check_output_path",
]


def check_real(name: str, value, *, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    """Return ``value`` as a finite float inside the interval, or raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    lo_s = "(" if lo_open else "["
    hi_s = ")" if hi_open else "]"
    rng = f"{lo_s}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{hi_s}"
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{name} must be in {rng}, got {value!r}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{name} must be in {rng}, got {value!r}")
    return v


def check_int(name: str, value, *, lo=None, hi=None) -> int:
    """Return ``value`` as an int inside ``[lo, hi]``; floats that are whole (1e5) are accepted."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, Integral):
        v = int(value)
    elif isinstance(value, Real) and math.isfinite(float(value)) and float(value).is_integer():
        v = int(value)
    else:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    rng = f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{name} must be an integer in {rng}, got {value!r}")
    return v


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``, or raise ``ValueError`` listing them."""
    if value not in choices:
        opts = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {opts}, got {value!r}")
    return value


def check_output_path(path, name: str = "output", *, directory: bool = False):
    """Check, before any work is done, that ``path`` can be written.

    A file path needs an existing, writable parent directory and must not be a directory;
    with ``directory=True`` the path is a directory that may not exist yet (it is created
    later), so its nearest existing ancestor must be a writable directory and the path
    itself may not be a file.  Returns ``Path(path)``; raises ``ValueError`` naming it.
    """
    import os
    from pathlib import Path

    p = Path(path)
    if str(path) == "":
        raise ValueError(f"{name}: an empty path")
    if directory:
        if p.exists() and not p.is_dir():
            raise ValueError(f"{name} {p}: exists and is not a directory")
        anc = p
        while not anc.exists():
            if anc.parent == anc:
                break
            anc = anc.parent
        if not anc.is_dir():
            raise ValueError(f"{name} {p}: {anc} is not a directory")
        if not os.access(anc, os.W_OK | os.X_OK):
            raise ValueError(f"{name} {p}: directory {anc} is not writable")
        return p
    from ._files import not_replaceable

    try:
        max_name = os.pathconf(p.parent if str(p.parent) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        max_name = 255
    if len(p.name.encode("utf-8", "surrogateescape")) > max_name:
        raise ValueError(f"{name} {p}: the file name is longer than {max_name} bytes")
    why = not_replaceable(p)
    if why:
        raise ValueError(f"{name} {p}: {why}; levyglass writes only regular files")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"{name} {p}: directory {parent} does not exist")
    if not parent.is_dir():
        raise ValueError(f"{name} {p}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {p}: directory {parent} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{name} {p}: the file is not writable")
    return p


def check_not_input(out, inputs, name: str = "--out") -> None:
    """Refuse an output path that is one of the command's inputs (the same file, by
    ``os.path.samefile`` or resolved path): writing it would destroy what is being read."""
    import os
    from pathlib import Path

    if out is None:
        return
    o = Path(out)
    for i in inputs:
        if i is None:
            continue
        q = Path(i)
        same = False
        try:
            same = o.exists() and q.exists() and os.path.samefile(o, q)
        except OSError:
            same = False
        if same or o.resolve() == q.resolve():
            raise ValueError(f"{name} {o}: is the command's input {q}; write the output elsewhere")


def format_duration(seconds: float) -> str:
    """A duration for people: ``42 s``, ``12 min``, ``3.1 h``, ``4.2 days``, ``3.0 years``."""
    if not math.isfinite(seconds):
        return "forever"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    if seconds < 730 * 86400:
        return f"{seconds / 86400:.1f} days"
    return f"{seconds / (365 * 86400):.1f} years"
