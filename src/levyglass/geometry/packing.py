"""Packings of Lévy-distributed disks: the ``Packing`` container, its files, and ``pack``.

Why this module exists: everything downstream (rays, walkers, analysis, sweeps) takes a
``Packing``.  It holds the centres as one (n, d) float64 array, the radii and its
:class:`~levyglass.geometry.box.Box`, knows how it was made (parameters and seed), checks
itself, and round-trips through a self-describing HDF5 file that is never unpickled
(format version 2, a column a coordinate and the box per axis; version 1 files, the 2D
layout with ``lx``, ``ly``, ``boundary``, still load).  :func:`pack` validates its parameters once
(:class:`~levyglass.geometry.params.PackParams`), has
:func:`levyglass.geometry.placement.place` put the disks (arrays in, arrays and stats
out) and wraps them in a ``Packing``.
"""

from __future__ import annotations

import contextvars
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from numba import njit

from .. import __version__
from .._cf import CONVENTIONS, LENGTH
from .._files import atomic_path, os_reason
from .._json import json_default as _json_default
from .._validation import check_choice, check_output_path, check_real
from .box import Box, image_shift, make_box
from .budget import check_budget, index_bytes
from .index import DiskIndex, build_index
from .params import BOUNDARIES, DEFAULT_ATTEMPTS, OVERLAP_TOL, PackParams
from .placement.driver import place
from .placement.spheres import place_spheres
from .radii import radii
from ..rng import resolve_seed

__all__ = ["Packing", "load_packing", "pack", "FORMAT_NAME", "FORMAT_VERSION"]

FORMAT_NAME = "levyglass-packing"
#: 2: the box per axis (``dimension``, ``lengths``, ``periodic``) and a dataset a
#: coordinate (``x``, ``y``[, ``z``]); 1: 2D only, ``lx``, ``ly`` and ``boundary``.
FORMAT_VERSION = 2
#: The versions :func:`load_packing` reads.
READ_VERSIONS = (1, 2)
#: The name of the centre coordinate along each axis (datasets of the packing file).
AXES = ("x", "y", "z")


@njit(cache=True, nogil=True)
def _overlaps_kernel(centers, r, index, tol, out):
    """Write into ``out`` pairs (i, j), i < j, of overlapping disks of ``centers`` (n, 2)
    and radii ``r`` (their :class:`~levyglass.geometry.index.DiskIndex` ``index``); return
    how many (``out`` may be too short: the count is still exact)."""
    x = centers[:, 0]
    y = centers[:, 1]
    start, items, cover = index.start, index.items, index.cover
    nx, ny = index.grid.shape
    cx, cy = index.grid.size
    lx, ly = index.grid.box.lengths
    periodic_x = index.grid.box.periodic[0]
    n = x.shape[0]
    m = 0
    perx = lx if periodic_x else 0.0
    stamp = np.full(n, -1, dtype=np.int64)  # stamp[j] == i: pair (i, j) already looked at
    for i in range(n):
        ix0 = int(np.floor((x[i] - r[i]) / cx))
        ix1 = int(np.floor((x[i] + r[i]) / cx))
        if not periodic_x:
            ix0 = max(ix0, 0)
            ix1 = min(ix1, nx - 1)
        iy0 = int(np.floor((y[i] - r[i]) / cy))
        iy1 = int(np.floor((y[i] + r[i]) / cy))
        for iy in range(iy0, iy1 + 1):
            jy = iy % ny
            for ix in range(ix0, ix1 + 1):
                c = jy * nx + (ix % nx)
                # a disk covering a cell that disk i reaches is a candidate too
                jc = cover[c]
                for k in range(start[c] - 1, start[c + 1]):
                    j = jc if k < start[c] else items[k]
                    if j < 0 or j == i or stamp[j] == i:
                        continue
                    stamp[j] = i
                    if j < i:
                        continue  # counted when i was j
                    dx = x[j] + image_shift(x[j], x[i], perx) - x[i]
                    dy = y[j] + image_shift(y[j], y[i], ly) - y[i]
                    s = r[i] + r[j] - tol
                    if s > 0.0 and dx * dx + dy * dy < s * s:
                        if m < out.shape[0]:
                            out[m, 0] = i
                            out[m, 1] = j
                        m += 1
    return m


@njit(cache=True, nogil=True)
def _overlaps_kernel3(centers, r, index, tol, out):
    """:func:`_overlaps_kernel` for spheres: every pair closer than ``r_i + r_j - tol``
    (minimum image), found through the 3D index (a sphere overlapping sphere i covers a
    cell i reaches or crosses one)."""
    start, items, cover = index.start, index.items, index.cover
    nx, ny, nz = index.grid.shape
    cx, cy, cz = index.grid.size
    lx, ly, lz = index.grid.box.lengths
    periodic_x = index.grid.box.periodic[0]
    n = r.shape[0]
    m = 0
    perx = lx if periodic_x else 0.0
    stamp = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        xi = centers[i, 0]
        yi = centers[i, 1]
        zi = centers[i, 2]
        ix0 = int(np.floor((xi - r[i]) / cx))
        ix1 = int(np.floor((xi + r[i]) / cx))
        if not periodic_x:
            ix0 = max(ix0, 0)
            ix1 = min(ix1, nx - 1)
        iy0 = int(np.floor((yi - r[i]) / cy))
        iy1 = int(np.floor((yi + r[i]) / cy))
        iz0 = int(np.floor((zi - r[i]) / cz))
        iz1 = int(np.floor((zi + r[i]) / cz))
        for iz in range(iz0, iz1 + 1):
            jz = iz % nz
            for iy in range(iy0, iy1 + 1):
                jy = iy % ny
                for ix in range(ix0, ix1 + 1):
                    c = (jz * ny + jy) * nx + (ix % nx)
                    jc = cover[c]
                    for k in range(start[c] - 1, start[c + 1]):
                        j = jc if k < start[c] else items[k]
                        if j < 0 or j == i or stamp[j] == i:
                            continue
                        stamp[j] = i
                        if j < i:
                            continue
                        dx = centers[j, 0] + image_shift(centers[j, 0], xi, perx) - xi
                        dy = centers[j, 1] + image_shift(centers[j, 1], yi, ly) - yi
                        dz = centers[j, 2] + image_shift(centers[j, 2], zi, lz) - zi
                        s = r[i] + r[j] - tol
                        if s > 0.0 and dx * dx + dy * dy + dz * dz < s * s:
                            if m < out.shape[0]:
                                out[m, 0] = i
                                out[m, 1] = j
                            m += 1
    return m


@dataclass(eq=False)
class Packing:
    """Disks in a box: a slab (walls at x = 0 and x = lx, periodic in y) or a periodic box.

    Attributes
    ----------
    centers : ndarray of float64, shape (n, d)
        Centres (units of r_min), inside the box: ``0 <= centers[:, a] < box.lengths[a]``.
    r : ndarray of float64, shape (n,)
        Radii.
    box : Box
        Lengths per axis (``lengths[0]`` the slab thickness) and periodic axes: every axis
        but x in a slab, all of them in a periodic box.
    params : dict
        The resolved parameters the packing was built from (empty if built from arrays).
    seed : int or None
        The root seed it was built from.
    stats : dict
        Placement statistics (``placed``, ``skipped``, ``trials``, ``seconds``, ...).
    """

    centers: np.ndarray
    r: np.ndarray
    box: Box
    params: dict = field(default_factory=dict)
    seed: int | None = None
    stats: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(cls, x, y, r, lx, ly, boundary="slab", *, params=None, seed=None,
                    stats=None, check_overlaps=True) -> "Packing":
        """Build a 2D packing from arrays, checking shapes, finite values, containment and
        overlaps (see :meth:`from_centers`, of which this is the 2D form).

        In a slab every disk must satisfy ``0 <= x - r`` and ``x + r <= lx`` and
        ``0 <= y < ly``; in a periodic box ``0 <= x < lx`` and ``0 <= y < ly``.
        """
        boundary = check_choice("boundary", boundary, BOUNDARIES)
        lx = check_real("lx", lx, lo=0.0, lo_open=True)
        ly = check_real("ly", ly, lo=0.0, lo_open=True)
        cols = []
        for name, a in (("x", x), ("y", y)):
            a = np.array(a, dtype=np.float64, copy=True)
            if a.ndim != 1:
                raise ValueError(f"{name} must be one-dimensional, got shape {a.shape}")
            cols.append(a)
        if cols[0].shape != cols[1].shape:
            raise ValueError(f"x, y and r must have the same length, got {cols[0].size}, "
                             f"{cols[1].size}, {np.size(r)}")
        return cls.from_centers(np.column_stack(cols), r,
                                make_box((lx, ly), (boundary == "periodic", True)),
                                params=params, seed=seed, stats=stats,
                                check_overlaps=check_overlaps)

    @classmethod
    def from_centers(cls, centers, r, box: Box, *, params=None, seed=None, stats=None,
                     check_overlaps=True) -> "Packing":
        """Build a packing of disks (2D) or spheres (3D) from centres ``(n, d)``, radii and
        a :class:`~levyglass.geometry.box.Box` (every axis but x periodic), checking shapes,
        finite values, containment and overlaps.

        Along a periodic axis every centre must lie in ``[0, L)`` and no body may be wider
        than the period; along x in a slab every body must lie wholly between the walls,
        ``0 <= x - r`` and ``x + r <= lx``.  With ``check_overlaps`` (the default) no two
        bodies may overlap (closer than ``r_i + r_j - OVERLAP_TOL``, minimum image): the
        package's own index finds every pair in O(n), and the error says "overlap" and
        names a pair, so a bad packing never reaches a kernel.  ``check_overlaps=False``
        skips that (for experts who know the bodies are valid; :meth:`validate` checks
        later).  The index built for the check is kept (:attr:`index`).
        """
        d = len(box.lengths)
        if d not in (2, 3) or not all(box.periodic[1:]):
            raise ValueError(f"box must be 2D or 3D with every axis but x periodic, got {box!r}")
        names = AXES[:d]
        c = np.array(centers, dtype=np.float64, copy=True)
        if c.ndim != 2 or c.shape[1] != d:
            raise ValueError(f"centers must have shape (n, {d}), got {c.shape}")
        r = np.array(r, dtype=np.float64, copy=True)
        if r.ndim != 1:
            raise ValueError(f"r must be one-dimensional, got shape {r.shape}")
        for k in range(d):
            if not np.all(np.isfinite(c[:, k])):
                raise ValueError(f"{names[k]} must hold finite values only")
        if not np.all(np.isfinite(r)):
            raise ValueError("r must hold finite values only")
        if c.shape[0] != r.size:
            raise ValueError(f"{', '.join(names)} and r must have the same length, got "
                             f"{', '.join(str(c.shape[0]) for _ in names)}, {r.size}")
        body = "disk" if d == 2 else "sphere"
        if r.size and r.min() <= 0:
            raise ValueError(f"r must be > 0 for every {body}")
        lengths = box.lengths
        for k in range(1, d):
            L = lengths[k]
            if c.shape[0] and (c[:, k].min() < 0 or c[:, k].max() >= L):
                raise ValueError(f"every {names[k]} must be in [0, l{names[k]}) = [0, {L}); "
                                 "wrap centres first")
            if r.size and 2 * r.max() > L:
                raise ValueError(f"a {body} of diameter {2 * r.max()} does not fit the period "
                                 f"l{names[k]} = {L}")
        x, lx = c[:, 0], lengths[0]
        if not box.periodic[0]:
            if x.size and ((x - r).min() < 0 or (x + r).max() > lx):
                bad = int(np.argmax((x - r < 0) | (x + r > lx)))
                raise ValueError(
                    f"{body} {bad} (x={x[bad]}, r={r[bad]}) is not inside the slab: need "
                    f"0 <= x - r and x + r <= lx = {lx}")
        else:
            if x.size and (x.min() < 0 or x.max() >= lx):
                raise ValueError(f"every x must be in [0, lx) = [0, {lx}) in a periodic box")
            if r.size and 2 * r.max() > lx:
                raise ValueError(f"a {body} of diameter {2 * r.max()} does not fit the period lx = {lx}")
        p = cls(centers=c, r=r, box=box, params=dict(params or {}), seed=seed,
                stats=dict(stats or {}))
        if check_overlaps and not _BUILT_BY_PACK.get() and p.n > 1:
            check_budget(", ".join(names) + ", r", f"{p.n} {body}s",
                         index_bytes(r, *lengths[:2], lz=lengths[2] if d == 3 else None),
                         f"the overlap check's index of {p.n} {body}s")
            m, pairs = p.overlaps(max_pairs=1)
            if m:
                i, j = (int(v) for v in pairs[0])
                where = lambda q: ", ".join(f"{names[k]}={c[q, k]:.17g}" for k in range(d))  # noqa: E731
                raise ValueError(
                    f"{body}s overlap: {m} overlapping pair(s), e.g. {body}s {i} ({where(i)}, "
                    f"r={r[i]:.17g}) and {j} ({where(j)}, r={r[j]:.17g}); "
                    "check_overlaps=False skips this check")
        return p

    # ------------------------------------------------------------------ derived
    @property
    def n(self) -> int:
        """Number of disks."""
        return int(self.r.size)

    def __len__(self) -> int:
        return self.n

    @property
    def dim(self) -> int:
        """The dimension d (2: disks)."""
        return len(self.box.lengths)

    @property
    def boundary(self) -> str:
        """"periodic" when x is periodic too, else "slab"."""
        return "periodic" if self.box.periodic[0] else "slab"

    @property
    def periodic_x(self) -> bool:
        return bool(self.box.periodic[0])

    # read-only 2D views for the analysis, plotting and experiment layers
    @property
    def x(self) -> np.ndarray:
        """The centres' x (a read-only view of ``centers[:, 0]``)."""
        return _view(self.centers[:, 0])

    @property
    def y(self) -> np.ndarray:
        """The centres' y (a read-only view of ``centers[:, 1]``)."""
        return _view(self.centers[:, 1])

    @property
    def z(self) -> np.ndarray:
        """The centres' z in 3D (a read-only view of ``centers[:, 2]``)."""
        if self.dim != 3:
            raise AttributeError("a 2D packing has no z")
        return _view(self.centers[:, 2])

    @property
    def lx(self) -> float:
        """The slab thickness L_x (``box.lengths[0]``)."""
        return self.box.lengths[0]

    @property
    def ly(self) -> float:
        """The periodic width L_y (``box.lengths[1]``)."""
        return self.box.lengths[1]

    @property
    def lz(self) -> float:
        """The second periodic width L_z of a 3D box (``box.lengths[2]``)."""
        if self.dim != 3:
            raise AttributeError("a 2D packing has no lz")
        return self.box.lengths[2]

    @property
    def volume(self) -> float:
        """The box's d-volume: lx * ly in 2D, lx * ly * lz in 3D."""
        return float(math.prod(self.box.lengths))

    @property
    def body_volume(self) -> float:
        """The bodies' d-volume: sum of pi r^2 (disks) or 4/3 pi r^3 (spheres); they do not
        overlap, so this is the covered part of the box."""
        if self.dim == 2:
            return float(math.pi * np.sum(self.r * self.r))
        return float(4.0 / 3.0 * math.pi * np.sum(self.r ** 3))

    @property
    def area(self) -> float:
        """Box area lx * ly (2D; :attr:`volume` in any dimension)."""
        return self.lx * self.ly if self.dim == 2 else self.volume

    @property
    def disk_area(self) -> float:
        """Total disk area, sum of pi r^2 (2D; :attr:`body_volume` in any dimension)."""
        return self.body_volume

    @property
    def filling_fraction(self) -> float:
        """f = V_D / V, the bodies' volume over the box's (paper eq. 2; area in 2D)."""
        return self.body_volume / self.volume

    @property
    def turbid_fraction(self) -> float:
        """phi = 1 - f, the fraction of the box where rays scatter."""
        return 1.0 - self.filling_fraction

    @cached_property
    def index(self) -> DiskIndex:
        """The spatial index (built on first use; see :mod:`levyglass.geometry.index`)."""
        return build_index(self.centers, self.r, self.box)

    def overlaps(self, max_pairs: int = 1000) -> tuple[int, np.ndarray]:
        """Count overlapping pairs with the package's own index.

        Returns ``(count, pairs)`` with at most ``max_pairs`` pairs ``(i, j)``, ``i < j``.
        """
        ix = self.index
        out = np.empty((max_pairs, 2), dtype=np.int64)
        kernel = _overlaps_kernel if self.dim == 2 else _overlaps_kernel3
        m = kernel(np.ascontiguousarray(self.centers), self.r, ix, OVERLAP_TOL, out)
        return int(m), out[: min(m, max_pairs)]

    def validate(self) -> "Packing":
        """Check containment and that no two bodies overlap; raise ``ValueError`` if not."""
        Packing.from_centers(self.centers, self.r, self.box, check_overlaps=False)
        m, pairs = self.overlaps(max_pairs=5)
        if m:
            i, j = pairs[0]
            raise ValueError(f"disks overlap: {m} overlapping disk pair(s), e.g. disks {i} and {j}")
        return self

    def summary(self) -> dict:
        """A JSON-ready summary (counts, box, filling)."""
        out = {
            "n": self.n,
            "lx": self.lx,
            "ly": self.ly,
            **({"lz": self.lz, "dim": 3} if self.dim == 3 else {}),
            "boundary": self.boundary,
            "filling_fraction": self.filling_fraction,
            "turbid_fraction": self.turbid_fraction,
            "r_max": float(self.r.max()) if self.n else None,
            "r_min": float(self.r.min()) if self.n else None,
            "seed": self.seed,
        }
        out.update({k: v for k, v in self.stats.items()})
        return out

    def shifted(self, dy: float) -> "Packing":
        """The same packing translated by ``dy`` along the periodic y direction."""
        y = np.mod(self.y + dy, self.ly)
        y[y >= self.ly] = 0.0
        return Packing.from_arrays(self.x, y, self.r, self.lx, self.ly, self.boundary,
                                   params=self.params, seed=self.seed, stats=self.stats,
                                   check_overlaps=False)  # a translation keeps the gaps

    def __repr__(self) -> str:
        lz = f", lz={self.lz:g}" if self.dim == 3 else ""
        return (f"Packing(n={self.n}, lx={self.lx:g}, ly={self.ly:g}{lz}, boundary={self.boundary!r}, "
                f"filling_fraction={self.filling_fraction:.4f})")

    def checksum(self) -> str:
        """``"sha256:..."`` of the box, the boundary and the disks' float64 bytes: written
        into every file :meth:`save` makes, so that :func:`load_packing` can trust the
        disks without the overlap check (the same for a 2D packing in either file
        version)."""
        h = hashlib.sha256()
        h.update(json.dumps([*(float(v) for v in self.box.lengths), self.boundary, self.n]).encode())
        for a in (*(self.centers[:, k] for k in range(self.dim)), self.r):
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
        return "sha256:" + h.hexdigest()

    # ------------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write the packing to an HDF5 file (atomically: a temporary file is renamed).

        The file (format version 2) holds datasets ``x``, ``y`` (``z`` in 3D), ``r`` along
        the dimension ``disk`` (an HDF5 dimension scale in the netCDF-4 form, so
        ``xarray.open_dataset(path, engine="h5netcdf")`` reads them as variables of
        dimension ``disk``), each with ``units`` ("r_min") and ``long_name``, and
        attributes ``format``, ``format_version``, ``dimension``, ``lengths`` (one an
        axis), ``periodic`` (one 0/1 an axis), ``boundary``, ``n``, ``seed`` (decimal text),
        ``params`` (JSON), ``stats`` (JSON), ``checksum`` (:meth:`checksum`),
        ``levyglass_version``, ``Conventions`` and ``title``.  A path that cannot be
        written (missing directory, no permission, a full disk) is a ``ValueError`` naming
        it; nothing is left behind.
        """
        import h5py

        body = "disk" if self.dim == 2 else "sphere"
        long_names = {a: f"{a} of the {body} centre, 0 <= {a} < l{a}" for a in AXES}
        long_names["r"] = f"{body} radius"
        path = check_output_path(path, "packing file")
        try:
            with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
                f.attrs["format"] = FORMAT_NAME
                f.attrs["format_version"] = FORMAT_VERSION
                f.attrs["levyglass_version"] = __version__
                f.attrs["dimension"] = self.dim
                f.attrs["lengths"] = np.array(self.box.lengths, dtype=np.float64)
                f.attrs["periodic"] = np.array(self.box.periodic, dtype=np.int8)
                f.attrs["boundary"] = self.boundary
                f.attrs["n"] = self.n
                # decimal text: a fresh seed is 128 bits of OS entropy, too wide for int64
                f.attrs["seed"] = str(-1 if self.seed is None else int(self.seed))
                f.attrs["params"] = json.dumps(self.params, sort_keys=True, default=_json_default)
                f.attrs["stats"] = json.dumps(self.stats, sort_keys=True, default=_json_default)
                f.attrs["checksum"] = self.checksum()
                f.attrs["Conventions"] = CONVENTIONS
                f.attrs["title"] = f"levyglass packing: {body}s with Levy-distributed radii"
                # the netCDF-4 form of a dimension without a coordinate variable: readers
                # (xarray, ncdump) see x, y, r along a dimension named ``disk``
                disk = f.create_dataset("disk", shape=(self.n,), dtype="f4")
                disk.make_scale(f"This is a netCDF dimension but not a netCDF variable.{self.n:10d}")
                columns = {AXES[k]: np.ascontiguousarray(self.centers[:, k]) for k in range(self.dim)}
                for name, data in (*columns.items(), ("r", self.r)):
                    d = f.create_dataset(name, data=data)
                    d.dims[0].attach_scale(disk)
                    d.attrs["units"] = LENGTH
                    d.attrs["long_name"] = long_names[name]
                f.flush()
        except OSError as e:
            raise ValueError(f"{path}: cannot write the packing ({os_reason(e)})") from None
        return path


#: Set while :func:`pack` builds its result: the placement kernels place no overlapping
#: disks, so :meth:`Packing.from_arrays` does not check them again.
_BUILT_BY_PACK = contextvars.ContextVar("levyglass_built_by_pack", default=False)



def _view(a):
    v = a.view()
    v.flags.writeable = False
    return v


def _box_attrs(f, ver, path) -> Box:
    """The :class:`Box` of an open packing file of version ``ver`` (1: 2D, ``lx``, ``ly``,
    ``boundary``; 2: ``dimension``, ``lengths``, ``periodic``)."""
    if ver == 1:
        boundary = str(f.attrs["boundary"])
        if boundary not in BOUNDARIES:
            raise ValueError(f"{path}: inconsistent packing file (boundary {boundary!r})")
        return make_box((float(f.attrs["lx"]), float(f.attrs["ly"])), (boundary == "periodic", True))
    dim = int(f.attrs["dimension"])
    lengths = [float(v) for v in np.atleast_1d(f.attrs["lengths"])]
    periodic = [bool(v) for v in np.atleast_1d(f.attrs["periodic"])]
    if dim not in (2, 3) or len(lengths) != dim or len(periodic) != dim:
        raise ValueError(f"{path}: a packing of dimension {dim} (lengths {lengths}); this "
                         "levyglass reads 2D and 3D packings")
    if not all(periodic[1:]):
        raise ValueError(f"{path}: inconsistent packing file (every axis but x must be "
                         f"periodic, got periodic={periodic})")
    return make_box(lengths, periodic)


#: How another tool's packing is brought in (see :mod:`levyglass.geometry.importing`).
IMPORT_HINT = "bring it in with `levyglass import {path} -o pack.h5` (x, y, r columns in CSV, NPZ or HDF5)"


def load_packing(path) -> Packing:
    """Read a packing written by :meth:`Packing.save` (format version 2, or 1: the 2D
    layout before, with ``lx``, ``ly`` and ``boundary``).

    A file that is missing, not HDF5, of another format or version, truncated or
    inconsistent is refused with a ``ValueError`` naming the file.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such packing file")
    try:
        f = h5py.File(path, "r")
    except Exception as e:  # noqa: BLE001 - h5py raises OSError and friends
        raise ValueError(f"{path}: not a levyglass packing (not a readable HDF5 file: {e})") from None
    try:
        with f:
            fmt = f.attrs.get("format")
            if isinstance(fmt, bytes):
                fmt = fmt.decode()
            if fmt != FORMAT_NAME:
                what = "no format attribute" if fmt is None else f"format attribute is {fmt!r}"
                raise ValueError(f"{path}: not a levyglass packing ({what}); if it is a packing "
                                 f"from another tool, {IMPORT_HINT.format(path=path)}")
            ver = int(f.attrs.get("format_version", -1))
            if ver not in READ_VERSIONS:
                raise ValueError(f"{path}: packing format version {ver} is not supported (this is "
                                 f"{FORMAT_VERSION}; it reads {', '.join(map(str, READ_VERSIONS))})")
            try:
                box = _box_attrs(f, ver, path)
                n = int(f.attrs["n"])
                seed = int(f.attrs["seed"])
                params = json.loads(str(f.attrs["params"]))
                stats = json.loads(str(f.attrs["stats"]))
                checksum = f.attrs.get("checksum")
                if isinstance(checksum, bytes):
                    checksum = checksum.decode()
                cols = [np.asarray(f[a][...], dtype=np.float64) for a in AXES[:len(box.lengths)]]
                r = np.asarray(f["r"][...], dtype=np.float64)
            except (KeyError, OSError, TypeError, json.JSONDecodeError) as e:
                raise ValueError(f"{path}: damaged or incomplete packing file ({e})") from None
    except ValueError:
        raise
    except Exception as e:  # noqa: BLE001
        raise ValueError(f"{path}: damaged packing file ({e})") from None
    if not all(a.ndim == 1 and a.size == n for a in (*cols, r)):
        raise ValueError(f"{path}: inconsistent packing file (n = {n} but arrays of length "
                         f"{', '.join(str(a.size) for a in (*cols, r))})")
    try:
        p = Packing.from_centers(np.column_stack(cols), r, box, params=params,
                                 seed=None if seed < 0 else seed, stats=stats,
                                 check_overlaps=checksum is None)
    except ValueError as e:
        raise ValueError(f"{path}: inconsistent packing file ({e})") from None
    if checksum is not None and str(checksum) != p.checksum():
        raise ValueError(f"{path}: damaged packing file (its disks do not match the checksum "
                         f"levyglass wrote); if it was edited on purpose, {IMPORT_HINT.format(path=path)}")
    return p


def pack(alpha, r_max, *, rs=6.0, aspect=4.0, boundary="slab", fill=None, method="random",
         n=None, coverage=1.0, seed=None, strategy="trials", attempts=DEFAULT_ATTEMPTS,
         cell=None, progress=False, dim=2) -> Packing:
    """Pack Lévy-distributed disks (or spheres, ``dim=3``), largest first (paper §II, §V).

    Parameters
    ----------
    alpha : float
        Lévy exponent (> 0); radii follow eq. (1) with beta = alpha + 1.
    r_max : float
        Largest radius (>= 1, units of r_min).
    rs : float
        R_S = lx / r_max: >= 2 in a slab (the largest disk must fit); a periodic box needs
        lx >= 2 r_max + 4.
    aspect : float
        ly / lx, with ly >= 2 r_max + 4 (the periodic direction).
    boundary : {"slab", "periodic"}
    fill : float in (0, 1), optional
        Fixed filling (paper §V): the number of radii is the smallest ``n`` whose disks of
        eq. (1) (r_min = 1) have total area ``>= fill * lx * ly``, and all of them are placed
        by the usual rule; ``stats["skipped"]`` counts the disks that found no room (the
        filling fraction is then below ``fill`` by ``stats["skipped_area"] / (lx ly)``).
        ``None`` (default) is maximal filling.
    method : {"random", "close", "roll"}
        Plain random placement, the close-packing prescription (move toward the nearest
        neighbour to a gap drawn in (1e-4, 1/4) r_min) or drop-and-roll (then roll around
        that neighbour until touching a second disk).
    n : int, optional
        Number of radii; by default the smallest n for which sum(pi r_k^2) >=
        coverage * lx * ly (maximal filling) or fill * lx * ly (fixed filling).
    coverage : float
        See ``n`` (> 0); maximal filling only.
    seed : None, int or numpy Generator
        Root seed; recorded in the result.
    strategy : {"trials", "free"}
        "trials" (default) is the paper's rule: each disk makes up to ``attempts`` uniform
        trials and is skipped if none is free of overlap.  "free" is its saturated limit
        (infinitely many trials): each disk is placed uniformly over where it still fits
        and skipped only when no room is left; a different, denser medium, never the default.
    attempts : int
        Trials per disk for ``strategy="trials"`` (>= 1; default 10**4, a choice of
        levyglass: the paper does not state its number).
    dim : {2, 3}
        2: disks.  3: spheres under the same rule (:func:`_pack_3d`): radii of eq. (1) with
        beta = alpha + 2, a box lx x ly x lz with lz = ly (y and z periodic), N from the
        volume (sum 4/3 pi r^3 >= coverage lx ly lz, or fill lx ly lz); strategy "trials"
        and method "random" only.
    """
    if dim != 2:
        return _pack_3d(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                        method=method, n=n, coverage=coverage, seed=seed, strategy=strategy,
                        attempts=attempts, cell=cell, dim=dim, progress=progress)
    p = PackParams.check(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                         method=method, n=n, coverage=coverage, strategy=strategy, attempts=attempts)
    seed = resolve_seed(seed)
    x, y, r, stats = place(p, seed, cell=cell, progress=progress)
    token = _BUILT_BY_PACK.set(True)  # the kernels place no overlapping disks: no re-check
    try:
        out = Packing.from_arrays(x, y, r, p.lx, p.ly, p.boundary, params=p.to_dict(), seed=seed,
                                  stats=stats)
    finally:
        _BUILT_BY_PACK.reset(token)
    if p.fill is not None and out.filling_fraction < p.fill - FILL_SHORTFALL:
        import warnings

        warnings.warn(f"fill: requested f = {p.fill:g}, reached {out.filling_fraction:.4f}: "
                      f"{int(stats.get('skipped', 0))} disks found no room under the paper's rule",
                      FillNotReached, stacklevel=2)
    return out


def _pack_3d(alpha, r_max, *, rs, aspect, boundary, fill, method, n, coverage, seed, strategy,
             attempts, cell, dim, progress=False, report=None) -> Packing:
    """:func:`pack` for ``dim=3``: spheres placed largest first under the paper's rule by
    :func:`levyglass.geometry.placement.spheres.place_spheres` (its module docstring says
    how the trials that are sure failures are counted without being drawn)."""
    p = PackParams.check(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                         method=method, n=n, coverage=coverage, strategy=strategy,
                         attempts=attempts, dim=dim)
    seed = resolve_seed(seed)
    t0 = time.perf_counter()
    rad = radii(p.n_radii(), p.r_max, p.alpha, 3)
    centers, r, stats = place_spheres(rad, p.lengths, p.boundary, attempts=p.attempts, seed=seed,
                                      cell=cell, progress=progress, report=report)
    stats["seconds_total"] = time.perf_counter() - t0
    volume = 4.0 * math.pi / 3.0 * float(np.sum(r ** 3))
    if p.fill is not None:
        stats["fill_target"] = float(p.fill)
        stats["skipped_volume"] = 4.0 * math.pi / 3.0 * float(np.sum(rad ** 3)) - volume
    del rad
    out = Packing(centers=centers, r=r, box=make_box(p.lengths, (p.boundary == "periodic", True, True)),
                  params=p.to_dict(), seed=seed, stats=stats)
    reached = volume / p.volume
    if p.fill is not None and reached < p.fill - FILL_SHORTFALL:
        import warnings

        warnings.warn(f"fill: requested f = {p.fill:g}, reached {reached:.4f}: "
                      f"{int(stats.get('skipped', 0))} spheres found no room under the paper's rule",
                      FillNotReached, stacklevel=3)
    return out


#: How far below the requested fixed filling a packing may end before :func:`pack` warns
#: (:class:`FillNotReached`): the last disks that find no room are the smallest, so a
#: reachable f is met to within a few 1e-4.
FILL_SHORTFALL = 0.005


class FillNotReached(UserWarning):
    """A fixed filling (``pack(..., fill=f)``) that the packing could not reach: the
    message gives the requested and reached f and the disks skipped."""
