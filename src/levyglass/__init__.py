"""levyglass: light transport in two-dimensional Lévy glasses.

Imports go one way, through the layers of docs/layout.md (foundation -> fitting -> geometry
-> transport -> plots -> experiments -> commands and CLI), and so do the data: parameters ->
radii -> packing -> spatial index -> transport kernels -> tallies -> fits -> report.  The
public API is re-exported here; heavy modules are imported on first use so that
``import levyglass`` stays fast.
"""

from __future__ import annotations

import importlib

from . import _jitcache

try:
    _jitcache.refresh()  # before any kernel is loaded: no stale machine code (numba#8396)
except Exception:  # pragma: no cover - the cache is an optimisation, never a failure
    pass

try:
    from importlib.metadata import version as _v

    __version__ = _v("levyglass")
except Exception:  # pragma: no cover
    __version__ = "0+unknown"

_LAZY = {
    # geometry
    "radii": "levyglass.geometry.radii",
    "beta_of": "levyglass.geometry.radii",
    "pack": "levyglass.geometry.packing",
    "Packing": "levyglass.geometry.packing",
    "load_packing": "levyglass.geometry.packing",
    "build_index": "levyglass.geometry.index",
    "va_analytic": "levyglass.geometry.measures",
    "alpha_eff": "levyglass.geometry.measures",
    "va_sampled": "levyglass.geometry.measures",
    "epsilon": "levyglass.geometry.measures",
    "turbid_series": "levyglass.geometry.measures",
    "fit_alpha_exp": "levyglass.geometry.measures",
    # transport
    "transmit": "levyglass.transport.observables",
    "Transmission": "levyglass.transport.results",
    "spread": "levyglass.transport.observables",
    "Spread": "levyglass.transport.results",
    "steps": "levyglass.transport.observables",
    "StepLengths": "levyglass.transport.results",
    "trajectories": "levyglass.transport.observables",
    "annealed": "levyglass.transport.annealed",
    "StepLaw": "levyglass.transport.annealed",
    # fitting
    "fit_power_law": "levyglass.fitting.fits",
    "fit_z": "levyglass.fitting.fits",
    "fit_z_extrapolated": "levyglass.fitting.fits",
    "z_windows": "levyglass.fitting.fits",
    # experiments
    "run_sweep": "levyglass.experiments.sweep",
    "open_store": "levyglass.experiments.store",
    "reproduce": "levyglass.experiments.reproduce",
    "PRESETS": "levyglass.experiments.presets",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'levyglass' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    if callable(value):
        # the first call that compiles a kernel says so on stderr, once, in Python as on
        # the command line (nothing when every kernel loads from the cache)
        from ._jitcache import announce_compiles

        announce_compiles()
    return value


def __dir__():
    return __all__
