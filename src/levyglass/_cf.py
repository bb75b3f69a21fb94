"""CF metadata: the units and long names of what levyglass writes, in one place.

Why this module exists: every file levyglass writes -- transport results, the task files
of a results store, a collected sweep, packings -- describes itself following the CF
conventions (https://cfconventions.org): every variable and coordinate carries ``units``
and ``long_name``, bin edges are CF ``bounds`` variables of shape ``(n, nv)`` with
``nv = 2`` (lower, upper), and the global attribute ``Conventions`` names the version.

Units: lengths and times are in units of r_min, the smallest disk radius (the paper's
unit; walkers move at speed 1, so a time is a path length), written ``units: "r_min"``
(``"r_min^2"`` for squares); counts, indices and other pure numbers have ``units: "1"``.
String labels (``side``, ``key``, ``method``, ...) have a ``long_name`` and no ``units``.
A bounds variable has the units of its coordinate: in memory it carries them, in a file
it inherits them (CF section 7.1; xarray leaves them out when it writes the file).
"""

from __future__ import annotations

import json

import numpy as np

__all__ = ["CONVENTIONS", "LENGTH", "NV", "PARAMETERS", "KIND_VARIABLES", "SERIES_VARIABLES", "attrs", "describe",
           "bounds", "edges_of", "run_attrs"]

CONVENTIONS = "CF-1.10"
#: The unit of lengths and times.
LENGTH = "r_min"
#: The dimension of a bounds variable: (lower, upper).
NV = "nv"

#: Run and packing parameters (attributes of results, coordinates along ``task`` in a
#: store's results): name -> (units or None for labels, long_name).
PARAMETERS = {
    "alpha": ("1", "Levy exponent alpha of the disk radii, p(r) ~ r^-(alpha+2)"),
    "r_max": (LENGTH, "largest disk radius r_max"),
    "rs": ("1", "box length over the largest radius, R_S = lx / r_max"),
    "aspect": ("1", "box aspect ratio ly / lx"),
    "boundary": (None, "boundary: slab (periodic in y) or periodic (in x and y)"),
    "fill": ("1", "target filling fraction (NaN: the radius count of the paper, eq. 1)"),
    "method": (None, "placement method: random, close or roll"),
    "strategy": (None, "placement strategy: trials (uniform trials a disk) or free (saturated)"),
    "attempts": ("1", "uniform trials a disk makes before it is skipped"),
    "n": ("1", "number of radii drawn"),
    "coverage": ("1", "disk-area coverage the number of radii aims at"),
    "mfp": (LENGTH, "scattering mean free path lambda"),
    "n_rays": ("1", "rays injected"),
    "n_walkers": ("1", "walkers started"),
    "injection": (None, "first direction of an injected ray: isotropic, lambertian or normal"),
    "max_steps": ("1", "scatterings after which a ray or walker counts as lost"),
    "max_cross": ("1", "disk crossings within one step after which a walker counts as lost"),
    "chunk": ("1", "rays or walkers per random stream"),
    "key": (None, "stream key (task key in a store)"),
    "packing_seed": ("1", "seed of the packing sample"),
    "n_disks": ("1", "disks (spheres in 3D) in the packing"),
    "lx": (LENGTH, "box length along x (slab thickness L)"),
    "ly": (LENGTH, "box length along y (the period)"),
    "lz": (LENGTH, "box length along z (the second period, 3D packings)"),
    "dim": ("1", "dimension of the packing: 2 (disks) or 3 (spheres)"),
    "sample": ("1", "packing sample index"),
    "batch": ("1", "batch index (rays or walkers on one packing sample)"),
    "n_tasks": ("1", "tasks summed into this entry"),
    "duration": (LENGTH, "path length each walker walks"),
    "bins": ("1", "histogram bins"),
}

#: The accumulators of the store's kinds that are not transport results: kind -> name ->
#: (units, long_name).  (Transport results describe themselves, see
#: :mod:`levyglass.transport.results`; a kind added with
#: :func:`levyglass.experiments.tasks.register_kind` adds its own.)
KIND_VARIABLES = {
    "geometry": {
        "n": ("1", "disks in the packing"),
        "placed": ("1", "disks placed"),
        "skipped": ("1", "radii skipped (no room found within the attempts)"),
        "filling_fraction": ("1", "filling fraction f (disk area over box area)"),
        "disk_area": (LENGTH + "^2", "area covered by disks"),
        "box_area": (LENGTH + "^2", "box area lx ly"),
        "sum_r": (LENGTH, "sum of the disk radii"),
        "sum_r2": (LENGTH + "^2", "sum of the squared disk radii"),
    },
}


#: The variables of a geometry series (``levyglass geometry -o``, paper §III).
SERIES_VARIABLES = {
    "L": (LENGTH, "slab thickness L = lx = R_S r_max"),
    "r_max": (LENGTH, "largest radius of the packing"),
    "phi": ("1", "turbid fraction phi = 1 - f"),
    "phi_err": ("1", "standard error of phi over the samples (0 with one sample)"),
    "f": ("1", "filling fraction f (bodies' volume over the box's)"),
    "va": (LENGTH, "V/A of the placed bodies (volume over surface)"),
    "va_radii": (LENGTH, "V/A of all radii of eq. (1), placed or not"),
    "va_analytic": (LENGTH, "V/A of eq. (1) in closed form"),
    "epsilon": (LENGTH, "mean turbid thickness epsilon = (1 - f) / f V/A"),
    "n": ("1", "bodies in the packing (mean over the samples)"),
    "n_samples": ("1", "packings at this size"),
    "alpha_eff": ("1", "effective Levy exponent alpha_eff at r_max (log-slope of V/A)"),
}


def attrs(units, long_name, **extra) -> dict:
    """``{"units": units, "long_name": long_name, **extra}`` (no ``units`` when None)."""
    out = {} if units is None else {"units": units}
    out["long_name"] = long_name
    out.update(extra)
    return out


def _is_label(values) -> bool:
    a = np.asarray(values)
    return a.dtype.kind in "USO"


def describe(ds, table: dict | None = None):
    """Give every variable and coordinate of ``ds`` that lacks them ``units`` and a
    ``long_name``, from ``table`` (name -> (units, long_name)), then :data:`PARAMETERS`,
    else a generic ``long_name`` (``units: "1"`` unless it holds strings); a bounds
    variable gets the units of its coordinate.  Returns ``ds`` (modified in place)."""
    table = dict(PARAMETERS, **(table or {}))
    parent = {str(v.attrs["bounds"]): name for name, v in ds.variables.items() if "bounds" in v.attrs}
    for name, var in ds.variables.items():
        a = var.attrs
        units, long_name = table.get(name, (None, None))
        if name in parent:  # a bounds variable: the units of its coordinate (CF 7.1)
            p = ds.variables[parent[name]].attrs
            units, long_name = p.get("units"), f"{p.get('long_name', parent[name])}, bin bounds"
        if long_name is None:
            units, long_name = (None if _is_label(var.values) else "1"), str(name).replace("_", " ")
        a.setdefault("long_name", long_name)
        if units is not None and not _is_label(var.values):
            a.setdefault("units", units)
    return ds


def bounds(name: str, edges, long_name: str, *, centres: str = "geometric", units=LENGTH) -> dict:
    """The coordinate ``name`` (bin centres, geometric or arithmetic) and its CF bounds
    variable ``name_bounds`` of shape ``(n, nv)`` from ``n + 1`` bin ``edges``, as
    ``{name: (dims, values, attrs)}`` entries for ``xarray.Dataset(coords=...)``."""
    e = np.asarray(edges, dtype=np.float64)
    c = np.sqrt(e[1:] * e[:-1]) if centres == "geometric" else 0.5 * (e[1:] + e[:-1])
    b = np.stack([e[:-1], e[1:]], axis=1)
    return {name: (name, c, attrs(units, f"{long_name}, {centres} bin centre",
                                  bounds=f"{name}_bounds")),
            f"{name}_bounds": ((name, NV), b, attrs(units, f"{long_name}, bin bounds"))}


def edges_of(ds, name: str) -> np.ndarray:
    """The ``n + 1`` bin edges of coordinate ``name`` from its CF bounds variable."""
    bname = ds[name].attrs.get("bounds") or ds[name].encoding.get("bounds") or f"{name}_bounds"
    if bname not in ds.variables:
        raise ValueError(f"dataset: coordinate {name!r} has no bounds variable {bname!r}")
    b = np.asarray(ds[bname].transpose(name, ...).values, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2 or not np.array_equal(b[1:, 0], b[:-1, 1]):
        raise ValueError(f"dataset: {bname} must hold contiguous (lower, upper) bin bounds")
    return np.concatenate([b[:, 0], b[-1:, 1]])


def _attr_value(v):
    """A parameter as a netCDF attribute: strings as they are, numbers as 0-d numpy arrays,
    integers beyond int64 (128-bit seeds) as decimal text, anything else as JSON."""
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return np.asarray(v, dtype=np.int64) if -2**63 <= int(v) < 2**63 else str(int(v))
    if isinstance(v, (float, np.floating)):
        return np.asarray(v, dtype=np.float64)
    from ._json import json_default_str

    return json.dumps(v, sort_keys=True, default=json_default_str)


def run_attrs(params: dict) -> dict:
    """The run's parameters as attributes, one each: the scalars of ``params`` and of the
    dicts in it (the packing's parameters), the top level first; ``None`` left out.

    Numbers are int64 or float64 (0-d numpy arrays, which netCDF writes as plain numbers),
    so a file's attribute types do not depend on the platform.  Tallies are variables,
    never attributes (:func:`levyglass.experiments.tasks.accumulators` drops attributes).
    """
    flat = {}
    for k, v in params.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if not isinstance(v2, dict):
                    flat.setdefault(k2, v2)
    for k, v in params.items():
        if not isinstance(v, dict):
            flat[k] = v
    return {k: _attr_value(v) for k, v in sorted(flat.items()) if v is not None}
