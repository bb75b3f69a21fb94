"""Two small packings that several test modules share: ``SLAB`` (30 x 40, hard walls) and
``BOX`` (40 x 40, periodic), 110 disks each from a rejection packing (helpers.naive)."""

from __future__ import annotations

from levyglass.geometry.packing import Packing

from helpers.naive import rejection_packing

__all__ = ["SLAB", "BOX"]

_RADII = [8.0, 6.0] + [3.0] * 8 + [1.0] * 100


def _slab():
    x, y, r = rejection_packing(300, _RADII, 30.0, 40.0, "slab", seed=3)
    return Packing.from_arrays(x, y, r, 30.0, 40.0, "slab")


def _box():
    x, y, r = rejection_packing(300, _RADII, 40.0, 40.0, "periodic", seed=4)
    return Packing.from_arrays(x, y, r, 40.0, 40.0, "periodic")


SLAB = _slab()
BOX = _box()
