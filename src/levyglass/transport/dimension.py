"""The steps of a walker that depend on the dimension, by name, for the walker loops.

Why this module exists: the loops of :mod:`levyglass.transport.kernels` (rays through a
slab, walkers in a periodic box, recorded paths) are written once.  They call the functions
below, never a 2D routine: each is resolved at compile time from the dimension of its
records (the length of the :class:`~levyglass.geometry.box.CellGrid`'s tuples in a
:class:`~levyglass.transport.records.RayCells`, or of a position tuple) to the module of
that dimension in :data:`STEPS` -- :mod:`levyglass.transport.plane` for d = 2 (disks),
:mod:`levyglass.transport.space` for d = 3 (spheres).  The loops and their tallies are the
same in both.

The interface (positions, directions and their reciprocals are d-tuples of float64; the
random state is four uint64 ``s0 .. s3``, returned advanced; ``cells`` a ``RayCells``):

* ``first_hit(position, direction, inverse, tlim, left, cells)`` -> ``(k, tin, tout, hit)``;
* ``advance(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset)``
  -> ``(position, l, status, ncross, npath)``: one step using up ``s`` of turbid path,
  disks crossed along their chords, stopped at a slab's walls;
* ``entry_point(cells, state)`` -> ``(position, state)``: uniform on the face x = 0;
* ``injected_direction(cells, mode, state)``, ``scattered_direction(cells, state)`` ->
  ``(direction, inverse, state)``;
* ``turbid_point(cells, disks, state)`` -> ``(position, state)``: uniform where no disk is;
* ``origin(cells)``; ``wrap_slab(cells, p)``, ``wrap_box(cells, p)``;
  ``unwrap(cells, p, offset, slab)`` -> ``(p, offset)``;
* ``moved(v, length, u)``, ``displaced_norm2(v, length, u)``,
  ``record_point(path, npath, p, offset)``.

The resolutions are inlined into the loops (numba ``overload`` with ``inline="always"``),
so a loop compiles to the code it had when it called the 2D routines by hand; the three
that draw by rejection (``injected_direction``, ``scattered_direction``, ``turbid_point``)
are compiled as functions of their own instead (their loops, inlined twice over, trip
numba's SSA check).
"""

from __future__ import annotations

from numba.core import types
from numba.core.errors import TypingError
from numba.extending import overload

from . import plane, space

__all__ = ["STEPS", "first_hit", "advance", "entry_point", "injected_direction",
           "scattered_direction", "turbid_point", "origin", "wrap_slab", "wrap_box", "unwrap",
           "moved", "displaced_norm2", "record_point"]

#: The module of each dimension's steps.
STEPS = {2: plane, 3: space}
#: How the steps not inlined are compiled: as the loops that call them.
_JIT = {"nogil": True, "error_model": "numpy", "_nrt": False}


def _dimension(t):
    """The dimension of a numba type: a d-tuple, or a record holding a grid, a box or
    lengths."""
    if isinstance(t, types.BaseNamedTuple):
        fields = dict(zip(t.fields, t.types))
        for name in ("grid", "box", "lengths", "shape"):
            if name in fields:
                return _dimension(fields[name])
        return None
    if isinstance(t, types.BaseTuple):
        return len(t)
    return None


def _steps(t, name):
    d = _dimension(t)
    if d not in STEPS:
        raise TypingError(f"levyglass.transport.dimension.{name}: no steps for dimension {d} "
                          f"(known: {sorted(STEPS)})")
    return getattr(STEPS[d], name)


def _interface(name, doc):
    def stub(*args):
        raise NotImplementedError(f"{name} is called from compiled code only")

    stub.__name__ = stub.__qualname__ = name
    stub.__doc__ = doc
    return stub


first_hit = _interface("first_hit", "First disk entered along a segment (see the module).")
advance = _interface("advance", "One step through the turbid region and the disks.")
entry_point = _interface("entry_point", "A point uniform on a slab's entry face.")
injected_direction = _interface("injected_direction", "The first direction into a slab.")
scattered_direction = _interface("scattered_direction", "An isotropic direction.")
turbid_point = _interface("turbid_point", "A point uniform in the turbid region.")
origin = _interface("origin", "The zero vector.")
wrap_slab = _interface("wrap_slab", "A position with its periodic axes wrapped (slab).")
wrap_box = _interface("wrap_box", "A position wrapped into a periodic box.")
unwrap = _interface("unwrap", "A position wrapped, and the offset that undoes it.")
moved = _interface("moved", "vector + length * direction.")
displaced_norm2 = _interface("displaced_norm2", "|vector + length * direction|^2.")
record_point = _interface("record_point", "Write position + offset into a path.")


@overload(first_hit, inline="always")
def _first_hit(position, direction, inverse, tlim, left, cells):
    f = _steps(cells, "first_hit")

    def impl(position, direction, inverse, tlim, left, cells):
        return f(position, direction, inverse, tlim, left, cells)

    return impl


@overload(advance, inline="always")
def _advance(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset):
    f = _steps(cells, "advance")

    def impl(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset):
        return f(cells, position, direction, inverse, s, slab, max_cross, path, npath, offset)

    return impl


@overload(entry_point, inline="always")
def _entry_point(cells, s0, s1, s2, s3):
    f = _steps(cells, "entry_point")

    def impl(cells, s0, s1, s2, s3):
        return f(cells, s0, s1, s2, s3)

    return impl


@overload(injected_direction, jit_options=_JIT)
def _injected_direction(cells, mode, s0, s1, s2, s3):
    f = _steps(cells, "injected_direction")

    def impl(cells, mode, s0, s1, s2, s3):
        return f(cells, mode, s0, s1, s2, s3)

    return impl


@overload(scattered_direction, jit_options=_JIT)
def _scattered_direction(cells, s0, s1, s2, s3):
    f = _steps(cells, "scattered_direction")

    def impl(cells, s0, s1, s2, s3):
        return f(cells, s0, s1, s2, s3)

    return impl


@overload(turbid_point, jit_options=_JIT)
def _turbid_point(cells, disks, s0, s1, s2, s3):
    f = _steps(cells, "turbid_point")

    def impl(cells, disks, s0, s1, s2, s3):
        return f(cells, disks, s0, s1, s2, s3)

    return impl


@overload(origin, inline="always")
def _origin(cells):
    f = _steps(cells, "origin")

    def impl(cells):
        return f(cells)

    return impl


@overload(wrap_slab, inline="always")
def _wrap_slab(cells, position):
    f = _steps(cells, "wrap_slab")

    def impl(cells, position):
        return f(cells, position)

    return impl


@overload(wrap_box, inline="always")
def _wrap_box(cells, position):
    f = _steps(cells, "wrap_box")

    def impl(cells, position):
        return f(cells, position)

    return impl


@overload(unwrap, inline="always")
def _unwrap(cells, position, offset, slab):
    f = _steps(cells, "unwrap")

    def impl(cells, position, offset, slab):
        return f(cells, position, offset, slab)

    return impl


@overload(moved, inline="always")
def _moved(vector, length, direction):
    f = _steps(vector, "moved")

    def impl(vector, length, direction):
        return f(vector, length, direction)

    return impl


@overload(displaced_norm2, inline="always")
def _displaced_norm2(vector, length, direction):
    f = _steps(vector, "displaced_norm2")

    def impl(vector, length, direction):
        return f(vector, length, direction)

    return impl


@overload(record_point, inline="always")
def _record_point(path, npath, position, offset):
    f = _steps(position, "record_point")

    def impl(path, npath, position, offset):
        return f(path, npath, position, offset)

    return impl
