"""Geometry: the box, Lévy radii, packings, the spatial index and the geometric measurements
(paper §II-III)."""

from .radii import beta_of, radii
from .packing import Packing, load_packing, pack

__all__ = ["radii", "beta_of", "Packing", "load_packing", "pack"]
