"""Output helpers of the analyses: CF attributes of the written datasets, talk-ready
figures (saved through :func:`levyglass.plots.polish`) and file-name slugs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..._files import atomic_path


#: CF metadata of the variables the report writes: name -> (long_name, units).  Lengths are
#: in units of r_min (the smallest radius), times in units of r_min / c.
_CF = {
    "L": ("slab thickness L = R_S r_max", "r_min"), "r_max": ("largest disk radius", "r_min"),
    "alpha": ("Levy exponent alpha of the radii (beta = alpha + 1)", "1"),
    "t": ("time (path length)", "r_min / c"), "window": ("index of the L window", "1"),
    "L_mid": ("middle L of the window", "r_min"), "L_first": ("first L of the window", "r_min"),
    "L_last": ("last L of the window", "r_min"),
    "f": ("filling fraction f = V_D / V", "1"), "phi": ("turbid fraction phi = 1 - f", "1"),
    "phi_err": ("standard error of phi over packing samples", "1"),
    "va": ("V/A of the disks placed (sum r^2 / 2 sum r)", "r_min"),
    "va_all_radii": ("V/A of every radius of eq. (1) tried", "r_min"),
    "eps": ("mean turbid thickness epsilon (eq. eps)", "r_min"),
    "placed": ("disks placed", "1"), "skipped": ("disks skipped (no room found)", "1"),
    "T": ("total transmission T = transmitted / rays", "1"),
    "T_err": ("binomial standard error of T", "1"),
    "transmitted": ("rays transmitted", "1"), "n_rays": ("rays sent", "1"),
    "z": ("dynamical exponent z", "1"), "z_err": ("standard error of z", "1"),
    "chi2": ("chi-square of the fit", "1"), "dof": ("degrees of freedom of the fit", "1"),
    "alpha_exp": ("alpha_exp from phi ~ L^(alpha_exp - 1)", "1"),
    "alpha_exp_err": ("standard error of alpha_exp", "1"),
    "alpha_eff": ("alpha_eff of eq. VA_dlog over the same range", "1"),
    "msd": ("mean square displacement", "r_min2"), "msd_error": ("standard error of the msd", "r_min2"),
}


def _describe(ds):
    """Give every variable and coordinate of ``ds`` its CF ``long_name`` and ``units``."""
    for name in list(ds.variables):
        if name in _CF and "units" not in ds[name].attrs:
            ln, u = _CF[name]
            ds[name].attrs.update(long_name=ln, units=u)
    return ds


def _fig(fig, path):
    import matplotlib.pyplot as plt

    from ...plots import polish

    polish(fig)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, format=Path(path).suffix[1:])
    plt.close(fig)


def _subplots(n=1, ncols=1, size=(5.2, 3.8)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows), squeeze=False)
    return fig, axes.ravel()


def _slug(text):
    """A file-name-safe form of a preset id or series label."""
    import re

    return re.sub(r"[^A-Za-z0-9.-]+", "_", str(text)).strip("_")


def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        return None if not np.isfinite(v) else round(float(v), 5)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    return v
