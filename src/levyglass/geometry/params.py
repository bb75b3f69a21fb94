"""Packing parameters: their allowed values, their one validation, a frozen record.

Why this module exists: :func:`levyglass.pack`, sweep configurations and the CLI all take
the same packing parameters.  They are checked here once (each bad value a ``ValueError``
naming the parameter and its range, and a packing too big for this machine refused before
anything is allocated), and travel as a :class:`PackParams`: frozen, with the box it
implies.  The placement kernels (:mod:`levyglass.geometry.placement`) take a
``PackParams`` and return arrays; :class:`~levyglass.geometry.packing.Packing` stores its
``to_dict()`` with the disks.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .._validation import check_choice, check_int, check_real
from .budget import MAX_DISKS, check_budget, pack_bytes, pack_bytes_3d
from .radii import check_beta_span, n_for_coverage, n_for_volume

__all__ = ["PackParams", "resolve_pack_params", "BOUNDARIES", "METHODS", "STRATEGIES",
           "DEFAULT_ATTEMPTS", "MAX_ATTEMPTS", "OVERLAP_TOL", "DIMS"]

#: The dimensions :func:`levyglass.pack` packs: disks (2) and spheres (3).
DIMS = (2, 3)

BOUNDARIES = ("slab", "periodic")
METHODS = ("random", "close", "roll")
#: "trials" (the default): the paper's rule, uniform trials with a cap of ``attempts`` per
#: disk; "free": the saturated limit of the same rule (attempts -> infinity), sampled exactly.
STRATEGIES = ("trials", "free")
#: The number of uniform trials a disk makes under the paper's rule.  The paper does not
#: state it; 10**4 is levyglass's choice, recorded in every packing's parameters.
DEFAULT_ATTEMPTS = 10_000
#: At most this many trials a disk (more would run for days; the saturated limit of the
#: rule is ``strategy="free"``).
MAX_ATTEMPTS = 10**9
#: Two disks overlap when their centres are closer than r_i + r_j - OVERLAP_TOL.
OVERLAP_TOL = 1e-9


def _check_ignored(strategy, attempts, n, coverage) -> None:
    """Refuse a parameter the packing would ignore (rather than drop it): ``attempts`` other
    than its default for a strategy that makes no trials, ``coverage`` beside ``n``."""
    if strategy != "trials" and attempts != DEFAULT_ATTEMPTS:
        raise ValueError(f"attempts is the number of uniform trials a disk of strategy 'trials'; "
                         f"strategy {strategy!r} makes none (leave attempts out), got attempts={attempts}")
    if n is not None and coverage != 1.0:
        raise ValueError(f"coverage sets the number of radii at maximal filling and n gives it: "
                         f"give n or coverage, not both (got n={n}, coverage={coverage})")


def _check_fields(alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy,
                  attempts, dim):
    """The checks of :meth:`PackParams.check` that do not depend on the box's shape, in the
    order their errors are raised; returns the fields validated."""
    alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
    r_max = check_real("r_max", r_max, lo=1.0)
    rs = check_real("rs", rs, lo=0.0, lo_open=True)
    aspect = check_real("aspect", aspect, lo=0.0, lo_open=True)
    boundary = check_choice("boundary", boundary, BOUNDARIES)
    method = check_choice("method", method, METHODS)
    strategy = check_choice("strategy", strategy, STRATEGIES)
    if dim == 3 and method != "random":
        raise ValueError(f"method must be 'random' in 3D (close and roll are 2D only), got {method!r}")
    if dim == 3 and strategy != "trials":
        raise ValueError(f"strategy must be 'trials' in 3D (the paper's rule; 'free' is 2D only), "
                         f"got {strategy!r}")
    if fill is not None:
        fill = check_real("fill", fill, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    if n is not None:
        n = check_int("n", n, lo=1)
    coverage = check_real("coverage", coverage, lo=0.0, lo_open=True)
    if fill is not None and (n is not None or coverage != 1.0):
        raise ValueError("fill sets the number of radii (paper §V); give fill, or n/coverage, not both")
    attempts = check_int("attempts", attempts, lo=1, hi=MAX_ATTEMPTS)
    _check_ignored(strategy, attempts, n, coverage)
    check_beta_span(alpha, r_max, dim)
    return alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy, attempts


@dataclass(frozen=True)
class PackParams:
    """The parameters of one packing, validated (build with :meth:`check`).

    Lengths in units of r_min = 1.  ``lx = rs * r_max`` is the slab thickness (the paper's
    L_x = R_S r_max), ``ly = aspect * lx`` the periodic width, and in 3D (``dim = 3``,
    spheres, beta = alpha + 2) ``lz = ly`` the second periodic width."""

    alpha: float
    r_max: float
    rs: float = 6.0
    aspect: float = 4.0
    boundary: str = "slab"
    fill: float | None = None
    method: str = "random"
    n: int | None = None
    coverage: float = 1.0
    strategy: str = "trials"
    attempts: int = DEFAULT_ATTEMPTS
    dim: int = 2

    @property
    def lx(self) -> float:
        return self.rs * self.r_max

    @property
    def ly(self) -> float:
        return self.aspect * self.lx

    @property
    def lz(self) -> float:
        """The second periodic width of a 3D box (``ly``); 3D only."""
        return self.ly

    @property
    def lengths(self) -> tuple:
        """The box's side per axis: ``(lx, ly)``, or ``(lx, ly, lz)`` in 3D."""
        return (self.lx, self.ly) if self.dim == 2 else (self.lx, self.ly, self.lz)

    @property
    def volume(self) -> float:
        """The box's area (2D) or volume (3D)."""
        return math.prod(self.lengths)

    def to_dict(self) -> dict:
        """The parameters as a plain dict (what a packing file records; ``dim`` only when
        it is 3, so that a 2D packing's record is the one it always was)."""
        d = asdict(self)
        if self.dim == 2:
            d.pop("dim")
        return d

    def n_radii(self) -> int:
        """The number of radii of eq. (1): ``n``, or the smallest whose disks cover
        ``coverage`` (maximal filling) or ``fill`` (paper Sec. V) of the box."""
        if self.n is not None:
            return self.n
        share = self.coverage if self.fill is None else self.fill
        if self.dim == 3:
            return n_for_volume(self.r_max, self.alpha, share * self.volume)
        return n_for_coverage(self.r_max, self.alpha, share * self.lx * self.ly)

    @classmethod
    def check(cls, alpha, r_max, *, rs=6.0, aspect=4.0, boundary="slab", fill=None, method="random",
              n=None, coverage=1.0, strategy="trials", attempts=DEFAULT_ATTEMPTS,
              dim=2, check_memory=True) -> "PackParams":
        """Validate :func:`levyglass.pack`'s parameters: the one validation of packing
        parameters, shared by :func:`~levyglass.pack`, the sweep configurations and the
        CLI.  With ``check_memory`` the number of radii is found in closed form
        (:func:`~levyglass.geometry.radii.n_for_coverage`) and a packing that would not fit
        in memory is refused (:mod:`levyglass.geometry.budget`) before anything is
        allocated.  ``dim=3`` packs spheres (beta = alpha + 2, N from the volume): the
        paper's rule only (``strategy="trials"``, ``method="random"``), every periodic
        length at least 2 r_max."""
        if isinstance(dim, bool) or dim not in DIMS:
            raise ValueError(f"dim must be one of 2, 3, got {dim!r}")
        dim = int(dim)
        if dim == 3:
            return cls._check_3d(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                                 method=method, n=n, coverage=coverage, strategy=strategy,
                                 attempts=attempts, check_memory=check_memory)
        alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy, attempts = _check_fields(
            alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy, attempts, dim)
        lx = rs * r_max
        ly = aspect * lx
        if not math.isfinite(lx * ly):
            raise ValueError(f"rs and aspect give a box lx * ly too large to represent "
                             f"(rs={rs}, aspect={aspect}, r_max={r_max})")
        if boundary == "slab" and 2 * r_max > lx:
            raise ValueError(f"rs must be >= 2 for a slab (the largest disk must fit), got {rs}")
        # a period must hold the largest disk with a few grid cells to spare (the kernels'
        # cell ranges then never wrap onto themselves)
        if boundary == "periodic" and lx < 2 * r_max + 4:
            raise ValueError(f"rs must be >= 2 + 4/r_max for a periodic box (lx >= 2 r_max + 4), got rs={rs}")
        if ly < 2 * r_max + 4:
            raise ValueError(f"aspect must be >= (2 r_max + 4)/(rs r_max) (the periodic width ly must be "
                             f">= 2 r_max + 4), got aspect={aspect}")
        p = cls(alpha=alpha, r_max=r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                method=method, n=n, coverage=coverage, strategy=strategy, attempts=attempts)
        if check_memory:
            p._check_memory()
        return p

    @classmethod
    def _check_3d(cls, alpha, r_max, *, rs, aspect, boundary, fill, method, n, coverage,
                  strategy, attempts, check_memory) -> "PackParams":
        """:meth:`check` for ``dim=3``."""
        alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy, attempts = _check_fields(
            alpha, r_max, rs, aspect, boundary, fill, method, n, coverage, strategy, attempts, 3)
        lx = rs * r_max
        ly = aspect * lx
        if not math.isfinite(lx * ly * ly):
            raise ValueError(f"rs and aspect give a box lx * ly * lz too large to represent "
                             f"(rs={rs}, aspect={aspect}, r_max={r_max})")
        if boundary == "slab" and 2 * r_max > lx:
            raise ValueError(f"rs must be >= 2 for a slab (the largest sphere must fit), got {rs}")
        if boundary == "periodic" and lx < 2 * r_max:
            raise ValueError(f"rs must be >= 2 for a periodic box (the period lx >= 2 r_max), got rs={rs}")
        if ly < 2 * r_max:
            raise ValueError(f"aspect must be >= 2/rs (the periodic widths ly = lz must be >= 2 r_max), "
                             f"got aspect={aspect}")
        p = cls(alpha=alpha, r_max=r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill,
                method=method, n=n, coverage=coverage, strategy=strategy, attempts=attempts, dim=3)
        if check_memory:
            p._check_memory()
        return p

    def _check_memory(self) -> None:
        n = self.n_radii()
        # the parameter that set the number of radii: n, else a coverage or fill away from
        # the usual, else r_max
        if self.n is not None:
            name, value = "n", self.n
        elif self.fill is None and self.coverage != 1.0:
            name, value = "coverage", self.coverage
        else:
            name, value = "r_max", self.r_max
        box = " x ".join(f"{v:.4g}" for v in self.lengths)
        what = (f"a packing of {n:.3g} radii in a {box} box "
                f"(r_max={self.r_max!r}, rs={self.rs!r}, aspect={self.aspect!r})")
        if n > MAX_DISKS:
            raise ValueError(f"{name}={value!r} is too large: {what} exceeds the {MAX_DISKS} disks "
                             "the packing kernels can number")
        if self.dim == 3:
            check_budget(name, value, pack_bytes_3d(n, self.lengths), what)
            return
        check_budget(name, value, pack_bytes(n, self.lx, self.ly, self.strategy), what)


def resolve_pack_params(alpha, r_max, **kw) -> tuple[dict, float, float]:
    """:meth:`PackParams.check` as ``(params dict, lx, ly)``."""
    p = PackParams.check(alpha, r_max, **kw)
    return p.to_dict(), p.lx, p.ly
