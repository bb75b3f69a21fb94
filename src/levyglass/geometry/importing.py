"""Packings made by other tools: read x, y, r columns from CSV, NPZ or HDF5.

Why this module exists: a packing written by another program (a cKDTree script, a
molecular-dynamics code, a colleague's HDF5 file) should be usable by every levyglass
command, but only after the same checks as :meth:`Packing.from_arrays` (finite values,
containment, no overlaps) and without trusting anything in the file: NPZ files are read
with ``allow_pickle=False``, HDF5 datasets as plain numbers.  ``levyglass import FILE -o
pack.h5`` writes the result as a levyglass packing (with its checksum).

Formats
-------
CSV
    A header line naming the columns (``x,y,r`` in any order, other columns ignored, case
    does not matter), then one disk a line; ``#`` lines are comments.  Comment lines of
    the form ``# lx = 120`` / ``# ly = 480`` / ``# boundary = slab`` give the box.
NPZ
    Arrays ``x``, ``y``, ``r``; optional scalars ``lx``, ``ly``, ``boundary``.
HDF5
    Datasets ``x``, ``y``, ``r`` at the root; the box from root attributes ``lx``, ``ly``,
    ``boundary`` (options given on the command line win).

Centres are wrapped into the box along its periodic directions (y, and x in a periodic
box); a slab's disks must lie inside ``0 <= x - r``, ``x + r <= lx``.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np

from .._validation import check_choice, check_real
from .budget import check_budget
from .packing import Packing
from .params import BOUNDARIES

__all__ = ["import_packing", "FORMATS"]

FORMATS = ("csv", "npz", "hdf5")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_ZIP_MAGIC = b"PK\x03\x04"


def _detect(path: Path) -> str:
    with open(path, "rb") as f:
        head = f.read(8)
    if head.startswith(_HDF5_MAGIC):
        return "hdf5"
    if head.startswith(_ZIP_MAGIC):
        return "npz"
    return "csv"


def _scalar(v):
    a = np.asarray(v)
    if a.ndim != 0 and a.size != 1:
        return None
    v = a.reshape(()).item()
    return v.decode() if isinstance(v, bytes) else v


def _read_csv(path: Path):
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise ValueError(f"{path}: not a CSV file (binary data)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a CSV file (not UTF-8 text: byte {e.start})") from None
    meta = {}
    body = []
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = re.match(r"#\s*(lx|ly|boundary)\s*[=:]\s*(\S+)", s)
            if m:
                meta[m.group(1)] = m.group(2)
            continue
        body.append(s)
    if not body:
        raise ValueError(f"{path}: no header line naming the columns x, y, r")
    rows = csv.reader(io.StringIO("\n".join(body)))
    header = [h.strip().lower() for h in next(rows)]
    cols = {}
    for name in ("x", "y", "r"):
        if name not in header:
            raise ValueError(f"{path}: no column {name!r} in the header {header} (need x, y, r)")
        cols[name] = header.index(name)
    data = {k: [] for k in cols}
    for ln, row in enumerate(rows, start=2):
        for k, j in cols.items():
            try:
                data[k].append(float(row[j]))
            except (IndexError, ValueError):
                cell = row[j] if j < len(row) else ""
                raise ValueError(f"{path}: data line {ln}: column {k!r} is not a number ({cell!r})") from None
    for k in ("lx", "ly"):
        if k in meta:
            try:
                meta[k] = float(meta[k])
            except ValueError:
                raise ValueError(f"{path}: comment '# {k} = {meta[k]}' is not a number") from None
    return data["x"], data["y"], data["r"], meta


#: What a file of pickled objects is told (numpy's own message suggests unpickling it).
_NO_PICKLE = "object arrays are refused (loading them would run pickle); store numbers"


def _why(e) -> str:
    return _NO_PICKLE if "pickle" in str(e).lower() else str(e)


def _read_npz(path: Path):
    try:
        z = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - zipfile, ValueError, OSError
        raise ValueError(f"{path}: not a readable NPZ file ({_why(e)})") from None
    with z:
        if not hasattr(z, "files"):
            raise ValueError(f"{path}: not an NPZ archive of named arrays")
        missing = [k for k in ("x", "y", "r") if k not in z.files]
        if missing:
            raise ValueError(f"{path}: no array(s) {missing} (arrays: {z.files}; need x, y, r)")
        try:
            x, y, r = (np.asarray(z[k], dtype=np.float64) for k in ("x", "y", "r"))
            meta = {k: _scalar(z[k]) for k in ("lx", "ly", "boundary") if k in z.files}
        except ValueError as e:  # object arrays need pickle: refused
            raise ValueError(f"{path}: arrays must be numbers ({_why(e)})") from None
    return x, y, r, meta


def _read_hdf5(path: Path):
    import h5py

    try:
        f = h5py.File(path, "r")
    except Exception as e:  # noqa: BLE001
        raise ValueError(f"{path}: not a readable HDF5 file ({e})") from None
    with f:
        missing = [k for k in ("x", "y", "r") if not isinstance(f.get(k), h5py.Dataset)]
        if missing:
            raise ValueError(f"{path}: no dataset(s) {missing} at the root (found {sorted(f.keys())}; "
                             "need x, y, r)")
        try:
            x, y, r = (np.asarray(f[k][...], dtype=np.float64) for k in ("x", "y", "r"))
        except (TypeError, ValueError, OSError) as e:
            raise ValueError(f"{path}: datasets x, y, r must be numbers ({e})") from None
        meta = {k: _scalar(f.attrs[k]) for k in ("lx", "ly", "boundary") if k in f.attrs}
    return x, y, r, meta


def import_packing(path, *, lx=None, ly=None, boundary=None, fmt=None,
                   check_overlaps=True) -> Packing:
    """Read a packing written by another tool and check it like :meth:`Packing.from_arrays`.

    Parameters
    ----------
    path : str or Path
        CSV, NPZ or HDF5 file with x, y, r (see the module docstring).
    lx, ly : float, optional
        Box size; by default from the file's attributes (an error if neither gives it).
    boundary : {"slab", "periodic"}, optional
        Default: the file's attribute, else "slab".
    fmt : {"csv", "npz", "hdf5"}, optional
        Default: from the file's first bytes.
    check_overlaps : bool
        As for :meth:`Packing.from_arrays`.

    Returns
    -------
    Packing
        With ``params = {"imported_from": ..., "format": ...}`` and no seed.
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if not path.is_file():
        raise ValueError(f"{path}: not a regular file (a device, FIFO, socket or directory)")
    size = path.stat().st_size
    # parsed text and three float64 columns: a generous bound of the memory the read takes
    check_budget("file", str(path), 8.0 * size, f"reading {size} bytes")
    if fmt is None:
        fmt = _detect(path)
    fmt = check_choice("format", fmt, FORMATS)
    reader = {"csv": _read_csv, "npz": _read_npz, "hdf5": _read_hdf5}[fmt]
    x, y, r, meta = reader(path)
    if lx is None:
        lx = meta.get("lx")
    if ly is None:
        ly = meta.get("ly")
    if boundary is None:
        boundary = meta.get("boundary") or "slab"
    for name, v in (("lx", lx), ("ly", ly)):
        if v is None:
            raise ValueError(f"{path}: the box size {name} is neither in the file nor given "
                             f"(--{name})")
    try:
        lx = check_real("lx", lx, lo=0.0, lo_open=True)
        ly = check_real("ly", ly, lo=0.0, lo_open=True)
        boundary = check_choice("boundary", str(boundary), BOUNDARIES)
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if x.ndim == 1 and y.ndim == 1 and np.all(np.isfinite(y)):
            y = np.mod(y, ly)
            y[y >= ly] = 0.0
            if boundary == "periodic" and np.all(np.isfinite(x)):
                x = np.mod(x, lx)
                x[x >= lx] = 0.0
        p = Packing.from_arrays(x, y, r, lx, ly, boundary, check_overlaps=check_overlaps,
                                params={"imported_from": str(path), "format": fmt})
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return p
