"""Presets: one per figure and table of the paper, named by its LaTeX label.

Why this module exists: the paper is the specification, and every number it quotes should
be one command away.  A :class:`Preset` holds what the paper did (its alpha lists, r_max
series, R_S, lambda, f_fix, ray counts and its quoted values) and says, for a chosen
:class:`Scale`, which independent tasks to run.  What to compute from the results and how
to draw it lives in :mod:`levyglass.experiments.reproduce`; this module knows no kernels.

Scales
------
``quick``
    The whole set in about 25 minutes on one core of a 2-core machine (BENCHMARKS.md):
    r_max up to 80 (L = R_S r_max up to 480), 10^4 rays per size.  Sizes are a decade below
    the paper's; the headline scale measures what the paper's sizes change.
``standard``
    r_max up to 320 (453 for the geometry scans), 10^5 rays, two packing samples per size:
    about two hours on a 2-core machine for the presets of its committed report (BENCHMARKS.md).
``paper``
    The paper's own sizes (r_max = 10 ... 1500) and counts (5 10^6 rays): meant for a cluster.
``headline``
    The paper's headline column at the paper's sizes: z(alpha), z(L) and phi(L) at maximal
    filling, R_S = 6, lambda = 1, alpha = 0.4 ... 1.8, r_max = 10 ... 1500 (L = 60 ... 9000,
    the paper's eleven sizes), 10^6 rays a size in batches of 10^5, with the pinned reading
    (ext:pinned) and the annealed walk (ext:annealed) beside it.  It runs only its own
    presets (:attr:`Scale.presets`); its store resumes, so it can run in parts.

Overrides
---------
Any field of a :class:`Scale` can be overridden by keyword (``rays=20000``,
``r_max=(10, 20, 40)``) through :func:`get_scale`, and every preset takes an ``alpha`` list
override through :meth:`Preset.points`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from .._spacing import geomspace
from .._validation import check_choice

__all__ = ["Scale", "SCALES", "get_scale", "Preset", "PRESETS", "preset_ids", "get_preset",
           "Series", "PAPER_TABLES", "PINNED_ATTEMPTS"]


#: Most tasks one series of a reproduction may have (samples x batches x sizes).
MAX_SERIES_TASKS = 20_000


@dataclass(frozen=True)
class Scale:
    """How big a reproduction is.

    Attributes
    ----------
    name : str
    r_max : tuple of float
        The r_max series of every size scan (L = R_S r_max).
    r_max_small_mfp : tuple of float
        The series used at lambda = 0.1 (ten times more scatterings per length).
    rays : int
        Rays per size and packing sample.
    rays_small_mfp : int
        Rays per size at lambda = 0.1.
    samples : int
        Independent packing samples per size.
    batches : int
        Ray batches per sample (tasks are one batch on one sample).
    walkers : int
        Walkers for P(r, t) and the mean square displacement.
    spread_r_max : float
        r_max of the periodic boxes for P(r, t) (the paper: L = 6000, r_max = 1000).
    spread_t_max : float
        Largest observation time for P(r, t).
    geometry_r_max : tuple of float
        The r_max series of the geometry scans (phi(L), V/A, epsilon): packings alone are
        cheap, so they reach further than the transport scans (to show where the paper's
        packing fails at alpha <~ 0.4, L_D ~ 650).
    geometry_alphas : tuple of float
        alpha values of the geometry scans (phi(L), V/A, epsilon).
    alpha_series : tuple of float
        alpha values of the z(alpha) scans (0.4 ... 1.8 in the paper).
    seed : int
        The pinned root seed.
    strategy : {"trials", "free"}
        Placement strategy of :func:`levyglass.pack`: "trials" is the paper's rule (the
        default), "free" its saturated limit.
    attempts : int
        Uniform trials per disk under the paper's rule (the paper does not state its
        number; 10**4 is levyglass's choice).
    large_fit_points : int
        Sizes used by the "large L" fits of tab:z_mfp_max and tab:z_tutti_casi (the largest
        ones); 0 means all sizes, which quick scale needs to keep every error under 0.05.
    presets : tuple of str
        The preset ids a reproduction at this scale runs when none are named (``--only``);
        empty: every preset.
    """

    name: str
    r_max: tuple
    r_max_small_mfp: tuple
    rays: int
    rays_small_mfp: int
    samples: int
    batches: int
    walkers: int
    spread_r_max: float
    spread_t_max: float
    geometry_alphas: tuple
    geometry_r_max: tuple = ()
    alpha_series: tuple = (0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)
    seed: int = 20130101
    strategy: str = "trials"
    attempts: int = 10_000
    large_fit_points: int = 0
    presets: tuple = ()

    def __post_init__(self):
        # every field is checked on construction, so a bad override (API keyword, CLI
        # --set) is refused with the same message, naming the field and its range
        from .._validation import check_int, check_real

        def series(name, lo, lo_open=False):
            v = getattr(self, name)
            if isinstance(v, (str, bytes)) or not isinstance(v, (tuple, list)):
                raise ValueError(f"{name} must be a list of numbers, got {v!r}")
            if not v:
                raise ValueError(f"{name} must list at least one value")
            for x in v:
                check_real(name, x, lo=lo, lo_open=lo_open)
            if len(set(v)) != len(v):
                raise ValueError(f"{name} values must be distinct, got {list(v)}")
            if isinstance(v, list):
                object.__setattr__(self, name, tuple(v))

        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")
        series("r_max", 1.0)
        series("r_max_small_mfp", 1.0)
        series("geometry_alphas", 0.0, lo_open=True)
        series("alpha_series", 0.0, lo_open=True)
        for name in ("rays", "rays_small_mfp", "samples", "batches", "walkers"):
            check_int(name, getattr(self, name), lo=1)
        from ..geometry.params import MAX_ATTEMPTS

        check_int("attempts", self.attempts, lo=1, hi=MAX_ATTEMPTS)  # pack's own range
        per_series = int(self.samples) * int(self.batches) * max(len(self.r_max),
                                                                len(self.r_max_small_mfp))
        if per_series > MAX_SERIES_TASKS:
            raise ValueError(f"samples={self.samples!r} and batches={self.batches!r} give "
                             f"{per_series} tasks a series, more than {MAX_SERIES_TASKS}")
        check_int("seed", self.seed, lo=0)
        check_int("large_fit_points", self.large_fit_points, lo=0)
        check_real("spread_r_max", self.spread_r_max, lo=1.0)
        check_real("spread_t_max", self.spread_t_max, lo=0.0, lo_open=True)
        check_choice("strategy", self.strategy, ("trials", "free"))
        if isinstance(self.presets, (str, bytes)) or not isinstance(self.presets, (tuple, list)):
            raise ValueError(f"presets must be a list of preset ids, got {self.presets!r}")
        for pid in self.presets:
            if not isinstance(pid, str):
                raise ValueError(f"presets must be a list of preset ids, got {self.presets!r}")
        if isinstance(self.presets, list):
            object.__setattr__(self, "presets", tuple(self.presets))

    def to_dict(self) -> dict:
        return {f.name: (list(getattr(self, f.name)) if isinstance(getattr(self, f.name), tuple)
                         else getattr(self, f.name)) for f in fields(self)}


#: The paper's r_max series (§II: "from r_max = 10 to r_max = 1500"), L = 6 r_max.
_PAPER_R_MAX = (10, 20, 40, 60, 100, 150, 250, 400, 600, 1000, 1500)

SCALES = {
    "quick": Scale(
        name="quick",
        r_max=(10, 14, 20, 28, 40, 57, 80),
        r_max_small_mfp=(10, 14, 20, 28, 40, 57, 80),
        rays=10_000, rays_small_mfp=30_000, samples=1, batches=1, walkers=2_000,
        spread_r_max=40, spread_t_max=4_000.0,
        geometry_alphas=(0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8),
        geometry_r_max=(10, 14, 20, 28, 40, 57, 80, 113, 160),
    ),
    "standard": Scale(
        name="standard",
        r_max=(10, 14, 20, 28, 40, 57, 80, 113, 160, 226, 320),
        r_max_small_mfp=(10, 14, 20, 28, 40, 57, 80, 113, 160, 226, 320),
        rays=100_000, rays_small_mfp=100_000, samples=2, batches=1, walkers=10_000,
        spread_r_max=200, spread_t_max=40_000.0,
        geometry_alphas=(0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 1.9),
        geometry_r_max=(10, 14, 20, 28, 40, 57, 80, 113, 160, 226, 320, 453),
        large_fit_points=6,
    ),
    "paper": Scale(
        name="paper",
        r_max=_PAPER_R_MAX, r_max_small_mfp=_PAPER_R_MAX,
        rays=5_000_000, rays_small_mfp=5_000_000, samples=1, batches=20, walkers=100_000,
        spread_r_max=1000, spread_t_max=1e6,
        geometry_alphas=(0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3,
                         1.4, 1.5, 1.6, 1.7, 1.8, 1.9),
        large_fit_points=6,
    ),
    "headline": Scale(
        name="headline",
        r_max=_PAPER_R_MAX, r_max_small_mfp=_PAPER_R_MAX,
        # P(r, t) in the paper's box of fig:prt_T_t and fig:prt_lambda (L = 6000): 2 10^4
        # walkers to a path length of 10^5 (l(t) ~ 10^3), 2 10^9 scatterings at lambda = 1
        rays=1_000_000, rays_small_mfp=1_000_000, samples=1, batches=10, walkers=20_000,
        spread_r_max=1000, spread_t_max=1e5,
        geometry_alphas=(0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8),
        large_fit_points=6,
        presets=("fig:T_L_scale", "fig:z_L_fmax", "fig:z_alpha_eff", "fig:alpha_eff_exp",
                 "fig:prt_T_t", "fig:prt_lambda", "ext:pinned", "ext:choices", "ext:annealed",
                 "ext:levy_walk"),
    ),
}


def get_scale(name: str = "quick", /, **overrides) -> Scale:
    """The named scale with keyword overrides (any :class:`Scale` field but its name)."""
    if "name" in overrides:
        raise ValueError("name: a scale's name is not an override; choose the scale with --scale "
                         f"({', '.join(SCALES)})")
    name = check_choice("scale", name, tuple(SCALES))
    s = SCALES[name]
    if not overrides:
        return s
    known = {f.name for f in fields(Scale)} - {"name"}
    bad = set(overrides) - known
    if bad:
        raise ValueError(f"unknown scale override(s) {sorted(bad)}; known: {sorted(known)}")
    conv = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    if "r_max" in conv and "geometry_r_max" not in conv:
        conv["geometry_r_max"] = ()  # the geometry scans follow an overridden r_max series
    return replace(s, **conv)


@dataclass(frozen=True)
class Series:
    """One size scan: the same packing rule and dynamics at every r_max of the scale.

    ``kind`` is ``"transmit"`` (slabs), ``"geometry"`` (packing statistics only) or
    ``"spread"`` (a single periodic box, observed at log-spaced times).  ``boundary``
    overrides the kind's box (slabs for transmit and geometry, periodic for spread).
    """

    kind: str
    alpha: float
    rs: float = 6.0
    mfp: float = 1.0
    fill: float | None = None
    method: str = "random"
    r_max: tuple | None = None   # None: the scale's series
    aspect: float = 4.0
    strategy: str | None = None  # None: the scale's packing rule (the paper's, by default)
    attempts: int | None = None  # None: the scale's number of trials a disk
    boundary: str | None = None  # None: the kind's (periodic for spread, else slab)
    coverage: float | None = None  # None: pack's (1: the radii's area equals the box's)
    law: str | None = None  # kind "levy": the step law ("pareto" of exponent alpha, "exponential")
    dim: int = 2  # 3: spheres in a 3D slab or box (Ly = Lz = aspect Lx)
    injection: str | None = None  # kind "transmit": the first direction's rule (None: transmit's)

    def box(self) -> str:
        """The boundary of this series' packings: "slab" or "periodic"."""
        return self.boundary or ("periodic" if self.kind == "spread" else "slab")

    def label(self) -> str:
        if self.kind == "levy":
            return ("Lévy walk, exponential steps (mean 1)" if self.law == "exponential"
                    else f"Lévy walk, Pareto steps alpha={self.alpha:g} (l_min = 1)")
        s = f"alpha={self.alpha:g}, R_S={self.rs:g}, lambda={self.mfp:g}"
        if self.dim == 3:
            s = f"3D spheres, {s}, aspect {self.aspect:g}"
        if self.boundary is not None and self.boundary != ("periodic" if self.kind == "spread" else "slab"):
            s += f", {self.boundary}"
        if self.fill is not None:
            s += f", f={self.fill:g}"
        if self.method != "random":
            s += f", {self.method}"
        if self.strategy == "free":
            s += ", free"
        elif self.attempts is not None:
            s += f", {self.attempts:.0e} trials".replace("e+0", "e")
        if self.coverage is not None:
            s += f", coverage {self.coverage:g}"
        if self.injection is not None:
            s += f", {self.injection} injection"
        return s

    def rule(self, scale: Scale) -> tuple:
        """(strategy, attempts) of this series' packings at ``scale``."""
        strategy = self.strategy or scale.strategy
        return strategy, (self.attempts or scale.attempts) if strategy == "trials" else None

    def sizes(self, scale: Scale) -> tuple:
        if self.r_max is not None:
            return tuple(self.r_max)
        if self.kind == "transmit" and self.mfp < 0.5:
            return tuple(scale.r_max_small_mfp)
        if self.kind == "geometry" and scale.geometry_r_max:
            return tuple(scale.geometry_r_max)
        return tuple(scale.r_max)

    def pack_params(self, r_max: float, scale: Scale) -> dict:
        """The :func:`levyglass.pack` keywords of this series at one size.  Every R_S uses
        the same number of radii rule (coverage 1 at maximal filling, f at fixed filling)."""
        strategy, attempts = self.rule(scale)
        p = {"alpha": float(self.alpha), "r_max": float(r_max), "rs": float(self.rs),
             "aspect": float(self.aspect), "boundary": self.box(),
             "method": self.method, "strategy": strategy}
        if attempts is not None:
            p["attempts"] = int(attempts)
        if self.fill is not None:
            p["fill"] = float(self.fill)
        if self.coverage is not None:
            p["coverage"] = float(self.coverage)
        if self.dim != 2:  # only then: a 2D series keeps its task keys and seeds
            p["dim"] = int(self.dim)
        return p

    def spread_r_max(self, scale: Scale) -> float:
        """r_max of this series' periodic box (kind "spread"): the scale's, or in 3D the
        largest of the series' own sizes when it has them."""
        if self.dim == 3 and self.r_max:
            return float(self.r_max[-1])
        return float(scale.spread_r_max)


@dataclass(frozen=True)
class Preset:
    """One figure or table of the paper.

    Attributes
    ----------
    id : str
        The paper's label, e.g. ``"tab:z_d2r"``.
    kind : {"figure", "table"}
    title : str
    what : str
        What the paper shows there (from its caption).
    analysis : str
        Name of the analysis in :mod:`levyglass.experiments.reproduce`.
    spec : dict
        The paper's parameters (alpha lists, R_S, lambda, f_fix ...).  ``rs_by_kind``
        overrides ``rs`` for one kind of series (the R_S = 2 slabs whose z rescales the
        R_S = 2.2 periodic box of fig:res_d2r_fig).
    paper : dict
        The paper's quoted values, keyed by parameter tuples, for tables.
    """

    id: str
    kind: str
    title: str
    what: str
    analysis: str
    spec: dict = field(default_factory=dict)
    paper: dict = field(default_factory=dict)

    def series(self, scale: Scale, alpha=None) -> list[Series]:
        """The size scans this preset needs at ``scale`` (``alpha`` overrides the alpha list)."""
        sp = self.spec
        alphas = tuple(alpha) if alpha is not None else tuple(
            sp.get("alphas") or (scale.alpha_series if sp.get("alpha_series") else
                                 scale.geometry_alphas if sp.get("geometry_alphas") else ()))
        out: list[Series] = []
        for kind in sp.get("kinds", ("transmit",)):
            for a in alphas:
                # (R_S, boundary) pairs: "layouts", or every R_S in the kind's box
                rss = sp.get("rs_by_kind", {}).get(kind, sp.get("rs", (6.0,)))
                for rs, boundary in sp.get("layouts") or [(rs, None) for rs in rss]:
                    pairs = sp.get("mfp_fill") or [(m, f) for m in sp.get("mfp", (1.0,))
                                                    for f in sp.get("fill", (None,))]
                    if kind == "geometry":
                        pairs = sorted({(1.0, f) for _, f in pairs}, key=str)
                    for mfp, fill in pairs:
                        for strategy, attempts in sp.get("rules", ((None, None),)):
                            for method in sp.get("methods", ("random",)):
                                for coverage in sp.get("coverages", (None,)):
                                    # "variants": one choice changed at a time
                                    for var in sp.get("variants", ({},)):
                                        base = dict(kind=kind, alpha=float(a), rs=float(rs),
                                                    mfp=float(mfp), fill=fill, method=method,
                                                    r_max=sp.get("r_max", {}).get(scale.name),
                                                    strategy=strategy, attempts=attempts,
                                                    boundary=boundary, coverage=coverage,
                                                    law=sp.get("law", {}).get(float(a)),
                                                    dim=int(sp.get("dim", 2)),
                                                    aspect=float(sp.get("aspect", 4.0)))
                                        out.append(Series(**{**base, **var}))
        return out


def _t(rows, cols, values):
    """Paper table values as {(row, col): value}, skipping the '-' entries (None)."""
    out = {}
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            v = values[i][j]
            if v is not None:
                out[(r, c)] = v
    return out


_A8 = (0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)

#: The sizes r_max of the 3D study at each scale (ext:3d): a 3D slab of R_S = 6 and aspect
#: 2 at r_max holds about 0.4 (6 r_max)^3 ... spheres, so the series stop well below the 2D
#: ones (r_max = 20 is about 10^5 spheres, 100 about 10^7).
THREE_D_SIZES = {"quick": (4, 6, 9, 13, 20), "standard": (5, 8, 12, 20, 30, 45),
                 "headline": (5, 8, 12, 20, 30, 45, 70, 100), "paper": (5, 8, 12, 20, 30, 45, 70, 100)}

#: The paper's tables, keyed (row parameter, column parameter) -> quoted value.
PAPER_TABLES = {
    # Table tab:z_mfp_max: z at maximal filling, R_S = 6, for three lambda.
    "tab:z_mfp_max": _t((0.8, 1.0, 1.2), (10.0, 1.0, 0.1),
                        [[1.61, 1.64, 1.64], [1.76, 1.78, 1.79], [1.89, 1.90, 1.97]]),
    # Table tab:alpha_exp_2_4_6: alpha_eff for R_S = 2, 4, 6 (rows R_S, columns alpha).
    "tab:alpha_exp_2_4_6": _t((2.0, 4.0, 6.0), _A8, [
        [0.54, 0.62, 0.74, 0.85, 0.92, 0.95, 0.98, 0.99],
        [0.53, 0.66, 0.78, 0.86, 0.96, 0.98, 0.99, 1.00],
        [0.56, 0.64, 0.76, 0.85, 0.93, 0.97, 0.98, 1.00]]),
    # Table tab:z_d2r: z at maximal filling, lambda = 1 (rows alpha, columns R_S).
    "tab:z_d2r": _t(_A8, (2.0, 4.0, 6.0), [
        [1.43, 1.36, 1.41], [1.49, 1.52, 1.55], [1.55, 1.65, 1.65], [1.67, 1.77, 1.76],
        [1.72, 1.90, 1.91], [1.70, 1.94, 1.93], [1.72, 1.96, 1.96], [1.75, 1.98, 2.00]]),
    # Table tab:z_tutti_casi: z at fixed filling, R_S = 6 (rows (lambda, alpha), columns f).
    "tab:z_tutti_casi": _t(
        ((10.0, 0.8), (10.0, 1.0), (10.0, 1.2), (1.0, 0.8), (1.0, 1.0), (1.0, 1.2),
         (0.1, 0.8), (0.1, 1.0), (0.1, 1.2)), (0.7, 0.5),
        [[1.86, None], [1.94, None], [1.97, None], [1.92, 1.97], [1.95, 1.97], [1.94, 1.96],
         [1.97, None], [1.96, None], [2.00, None]]),
    # Table tab:z_d2r_f_fix: z at f = 0.7, lambda = 1 (rows alpha, columns R_S).
    "tab:z_d2r_f_fix": _t((0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6), (2.0, 4.0, 6.0), [
        [1.89, 1.94, None], [1.82, 1.91, None], [1.82, 1.98, 1.92], [1.84, 1.92, 1.95],
        [1.80, 1.98, 1.94], [1.75, None, None], [1.80, None, None]]),
}

_PRESETS = [
    # ------------------------------------------------------------------ §II: packings
    Preset("fig:drop_n_roll", "figure", "Turbid fraction for three packing prescriptions",
           "phi(L) at optimized filling for random packing, the dense (close) packing "
           "prescription and drop-and-roll, alpha = 0.4.", "phi_methods",
           spec={"kinds": ("geometry",), "alphas": (0.4,), "methods": ("random", "close", "roll")}),
    Preset("fig:single_step", "figure", "A trajectory: steps s in the turbid region, l = s + s_bar",
           "One ray's steps through disks: the extracted s is covered outside disks only.",
           "single_step", spec={"alphas": (1.0,), "r_max": {"quick": (20,), "standard": (20,),
                                                             "paper": (20,)}, "kinds": ()}),
    Preset("fig:sistema", "figure", "A Lévy glass and the dynamics on it",
           "(a) a packing with L_x = L_y = 10^3, r_max = 250, alpha = 0.4, N = 4 10^3; "
           "(b) ray paths on it with periodic copies.", "sistema", spec={"kinds": ()}),
    # ------------------------------------------------------------------ §III: geometry
    Preset("fig:ff", "figure", "Turbid fraction phi(L)",
           "phi(L) for alpha = 0.1, 0.6, 1.2, 1.8 at maximal filling.", "phi",
           spec={"kinds": ("geometry",), "alphas": (0.1, 0.6, 1.2, 1.8)}),
    Preset("fig:V_A_asymptotic", "figure", "V/A(L): sampled, analytic and asymptotic",
           "V/A from packings vs eq. analyt_finite and its L -> inf limit, 0.05 <= alpha <= 1.9.",
           "va", spec={"kinds": ("geometry",), "geometry_alphas": True}),
    Preset("tab:alpha_eff", "figure", "1 - alpha_eff(L), the log-slope of V/A (a figure, "
           "though labelled tab:)",
           "1 - alpha_eff(L) for 0 < alpha < 1 (top) and 1 < alpha < 2 (bottom).",
           "alpha_eff_curves", spec={"kinds": ()}),
    Preset("fig:epsilon_L", "figure", "Mean turbid thickness epsilon(L) (eq. eps)",
           "epsilon(L) for 0.1 <= alpha <= 1.8; diverges for alpha < 0.5, ~0.4 above.",
           "epsilon", spec={"kinds": ("geometry",), "geometry_alphas": True}),
    Preset("fig:alpha_eff_exp", "figure", "alpha_exp from phi(L) fits vs alpha_eff",
           "Fits phi ~ L^(alpha_exp - 1); inset alpha_exp vs alpha_eff.", "alpha_exp",
           spec={"kinds": ("geometry",), "geometry_alphas": True}),
    Preset("tab:alpha_exp_2_4_6", "table", "alpha_eff for R_S = 2, 4, 6",
           "The effective exponent for three truncations: equal across R_S.", "alpha_exp_table",
           spec={"kinds": ("geometry",), "alpha_series": True, "rs": (2.0, 4.0, 6.0)},
           paper=PAPER_TABLES["tab:alpha_exp_2_4_6"]),
    # ------------------------------------------------------------------ §IV: transport
    Preset("fig:t_tot_vs_ff_a02", "figure", "alpha = 0.2: T(L) and 1 - f(L), two regimes",
           "For alpha = 0.2 the packing fails beyond L_D ~ 650: T(L) has z = 1.47 below and "
           "approaches 2 above; 1 - f(L) stops decreasing.", "t_and_phi",
           spec={"alphas": (0.2,), "kinds": ("transmit", "geometry"),
                 "r_max": {"quick": (10, 14, 20, 28, 40, 57, 80, 113, 160),
                           "standard": (10, 14, 20, 28, 40, 57, 80, 113, 160, 226, 320),
                           "paper": (10, 20, 40, 60, 100, 150, 250, 400, 600, 1000, 1500)}}),
    Preset("fig:t_tot_vs_ff_a06", "figure", "alpha = 0.6: T(L) and 1 - f(L)",
           "A single power law in T(L) and a power-law decrease of 1 - f(L).", "t_and_phi",
           spec={"alphas": (0.6,), "kinds": ("transmit", "geometry")}),
    Preset("fig:T_L_scale", "figure", "T(L) and z(alpha) at maximal filling",
           "T(L) for 0.4 <= alpha < 2, R_S = 6, lambda = 1; inset z(alpha).", "T_L_scale",
           spec={"alpha_series": True}),
    Preset("fig:prt_T_t", "figure", "Scaling of T(L, t) and of P(r, t)",
           "(a) collapse of T(L, t) for alpha = 1.2 with l(t) = t^(1/z), eta = 1 - 2z; "
           "(b) collapse of P(r, t), alpha = 0.8, L = 6 10^3.", "collapse",
           spec={"alphas": (1.2, 0.8), "kinds": ("transmit", "spread"),
                 "t_alpha": 1.2, "prt_alpha": 0.8}),
    Preset("fig:z_L_fmax", "figure", "z(L) at maximal filling",
           "z(L) from fits on consecutive L windows, lambda = 1, 0.6 <= alpha <= 1.8, with "
           "z = 2/(2 - alpha) and z = 2.", "z_L", spec={"alphas": (0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8)}),
    Preset("fig:z_alpha_eff", "figure", "z against alpha_eff and alpha",
           "z(alpha_eff) follows the deterministic-fractal ansatz z = 2/(2 - alpha); "
           "z(alpha) does not.", "z_alpha_eff",
           spec={"alpha_series": True, "kinds": ("transmit", "geometry")}),
    Preset("tab:z_mfp_max", "table", "z for three scattering mean free paths",
           "z at maximal filling, R_S = 6, alpha = 0.8, 1.0, 1.2 and lambda = 10, 1, 0.1.",
           "z_mfp_table", spec={"alphas": (0.8, 1.0, 1.2), "mfp": (10.0, 1.0, 0.1)},
           paper=PAPER_TABLES["tab:z_mfp_max"]),
    Preset("fig:ps_3lambda", "figure", "T(L) for lambda = 0.1, 10 and the step-length distribution",
           "(top) T(L), alpha = 1; (bottom) p_s(s) for lambda = 0.1, 1, 10 at L = 6 10^3.",
           "ps_3lambda", spec={"alphas": (1.0,), "mfp": (10.0, 1.0, 0.1)}),
    Preset("fig:prt_lambda", "figure", "P(r, t) scaling for lambda = 0.1 and 10",
           "Collapse of P(r, t), alpha = 1.2, L = 6 10^3, lambda = 0.1 (top) and 10 (bottom).",
           "prt_lambda", spec={"alphas": (1.2,), "kinds": ("spread", "transmit"), "mfp": (0.1, 10.0)}),
    Preset("tab:z_d2r", "table", "z for R_S = 2, 4, 6 at maximal filling",
           "z at maximal filling, lambda = 1, 0.4 <= alpha <= 1.8 for three truncations.",
           "z_rs_table", spec={"alpha_series": True, "rs": (2.0, 4.0, 6.0)},
           paper=PAPER_TABLES["tab:z_d2r"]),
    Preset("fig:res_d2r_fig", "figure", "P(r, t) scaling at R_S = 2",
           "Collapse of P(r, t) for R_S = 2, L = 2000, alpha = 1.0: spikes from the largest disk.",
           "prt_rs2", spec={"alphas": (1.0,), "kinds": ("spread", "transmit"), "rs": (2.2,),
                            "rs_by_kind": {"transmit": (2.0,)}}),
    # ------------------------------------------------------------------ §V: fixed filling
    Preset("fig:z_L_fix", "figure", "z(L) at fixed filling f = 0.7",
           "z(L) for lambda = 10, 1, 0.1 and alpha = 0.8, 1.0, 1.2 at f_fix = 0.7.", "z_L_fix",
           spec={"alphas": (0.8, 1.0, 1.2), "mfp": (10.0, 1.0, 0.1), "fill": (0.7,)}),
    Preset("tab:z_tutti_casi", "table", "z at fixed filling f = 0.7 and 0.5",
           "z at the largest size for f_fix = 0.7 (three lambda) and 0.5 (lambda = 1).",
           "z_fix_table", spec={"alphas": (0.8, 1.0, 1.2),
                                 "mfp_fill": ((10.0, 0.7), (1.0, 0.7), (0.1, 0.7), (1.0, 0.5))},
           paper=PAPER_TABLES["tab:z_tutti_casi"]),
    Preset("fig:crossing_lengths", "figure", "From ballistic to superdiffusive to diffusive",
           "The paper's sketch of z growing with L toward 2; here drawn from our z(L) at f = 0.7.",
           "crossing", spec={"alphas": (1.0,), "mfp": (10.0, 1.0, 0.1), "fill": (0.7,)}),
    Preset("tab:z_d2r_f_fix", "table", "z for R_S = 2, 4, 6 at fixed filling f = 0.7",
           "z at f_fix = 0.7, lambda = 1, for three truncations.", "z_rs_fix_table",
           spec={"alphas": (0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6), "rs": (2.0, 4.0, 6.0), "fill": (0.7,)},
           paper=PAPER_TABLES["tab:z_d2r_f_fix"]),
]

#: Beyond the paper: presets that measure what the paper could not state.
_EXTENSIONS = [
    Preset("ext:attempts", "figure", "The unstated parameter: trials per disk",
           "Not in the paper, which does not state its number of trials: phi(L), epsilon(L) and z "
           "at alpha = 0.2, 0.6, 1.0 (R_S = 6, lambda = 1) for 10^3, 10^4 and 10^5 uniform trials "
           "a disk and for the saturated limit (strategy free).", "attempts",
           spec={"alphas": (0.2, 0.6, 1.0), "kinds": ("transmit", "geometry"),
                 "rules": (("trials", 1_000), ("trials", 10_000), ("trials", 100_000), ("free", None))}),
]

#: The trials a disk of the pinned reading makes: of 10^3, 10^4 and 10^5 (coverage 1 and 2),
#: the number whose alpha_exp(alpha) lies nearest the paper's R_S = 6 column of
#: tab:alpha_exp_2_4_6 (``ext:pinning`` measures it at every scale and says when its
#: measurement picks another).
PINNED_ATTEMPTS = 1_000

_EXTENSIONS += [
    Preset("ext:pinning", "table", "The paper's unstated geometric choices, pinned on phi(L)",
           "Not in the paper: alpha_exp from phi(L) at R_S = 6, 0.4 <= alpha <= 1.8, for 10^3, 10^4 "
           "and 10^5 trials a disk and for 1 and 2 times the box's area in radii (coverage), beside "
           "the paper's alpha_exp (tab:alpha_exp_2_4_6, R_S = 6): the reading nearest the paper's is "
           "the pinned one.", "pinning",
           spec={"kinds": ("geometry",), "alpha_series": True,
                 "rules": (("trials", 1_000), ("trials", 10_000), ("trials", 100_000)),
                 "coverages": (None, 2.0)},
           paper={a: v for (rs, a), v in PAPER_TABLES["tab:alpha_exp_2_4_6"].items() if rs == 6.0}),
    Preset("ext:pinned", "figure", "z(alpha) with the pinned geometric choices",
           "Not in the paper: T(L) and z(alpha) at maximal filling, R_S = 6, lambda = 1 with the "
           f"trials a disk pinned on phi(L) ({PINNED_ATTEMPTS:,}; ext:pinning), beside the default "
           "reading (fig:T_L_scale) and the paper's R_S = 6 column of tab:z_d2r.", "pinned",
           spec={"alpha_series": True, "kinds": ("transmit", "geometry"),
                 "rules": (("trials", PINNED_ATTEMPTS),)},
           paper={a: v for (a, rs), v in PAPER_TABLES["tab:z_d2r"].items() if rs == 6.0}),
    Preset("ext:choices", "table", "The paper's unstated choices, one at a time, at one mid size",
           "Not in the paper: z over r_max = 250, 320, 400 (the headline scale; L about 1900) at "
           "alpha = 0.6 and 1.2, R_S = 6, lambda = 1, for the default reading and for each unstated "
           "choice changed alone: the injection rule (lambertian, normal), 10^3 and 10^5 trials a disk, "
           "coverage 2; and the fit's weighting (unweighted against weighted over the whole series).",
           "choices",
           spec={"alphas": (0.6, 1.2), "kinds": ("transmit",),
                 "variants": ({}, {"injection": "lambertian"}, {"injection": "normal"},
                              {"attempts": 1_000}, {"attempts": 100_000}, {"coverage": 2.0}),
                 "r_max": {"quick": (20, 28, 40), "standard": (80, 113, 160),
                           "headline": (250, 320, 400), "paper": (250, 320, 400)}}),
    Preset("ext:3d", "table", "Three dimensions: z(alpha) of spheres in a slab",
           "Not in the paper (its sec. IV expects the phenomenology to hold in 3D): spheres of "
           "eq. (1) with beta = alpha + 2, maximal filling by volume, R_S = 6, Ly = Lz = 2 Lx, "
           "lambda = 1, 0.4 <= alpha <= 1.8: z from T(L) beside the 2D z of fig:T_L_scale, the "
           "paper's ansatz 2/(2 - alpha_eff), phi(L) and alpha_exp.", "three_d",
           spec={"alpha_series": True, "kinds": ("transmit", "geometry"), "dim": 3, "aspect": 2.0,
                 "r_max": THREE_D_SIZES}),
    Preset("ext:3d_collapse", "figure", "Three dimensions: T(L, t) and P(r, t) of spheres",
           "Not in the paper: the collapse of T(L, t) at alpha = 1.2 (slabs of ext:3d) and of P(r, t) "
           "with the MSD at alpha = 0.8 in a periodic box of spheres (Lx = 6 r_max, Ly = Lz = 2 Lx), as "
           "fig:prt_T_t in 2D.",
           "collapse",
           spec={"alphas": (1.2, 0.8), "kinds": ("transmit", "spread"), "t_alpha": 1.2,
                 "prt_alpha": 0.8, "dim": 3, "aspect": 2.0, "r_max": THREE_D_SIZES}),
    Preset("ext:levy_walk", "table", "The control of the control: a Lévy walk in a slab",
           "Not in the paper: the annealed walker with steps from a Pareto law p(l) = alpha / "
           "l^(1+alpha) (l >= 1) for alpha = 0.5, 1, 1.5 and from an exponential law (alpha = 2 in "
           "the table: ordinary diffusion), in slabs L = 120 ... 3e4: z from T(L) against 1 + alpha/2 "
           "(T ~ L^-(alpha/2)) and 2.", "levy_walk",
           spec={"kinds": ("levy",), "alphas": (0.5, 1.0, 1.5, 2.0),
                 "law": {0.5: "pareto", 1.0: "pareto", 1.5: "pareto", 2.0: "exponential"},
                 "r_max": {n: (20, 50, 170, 500, 1700, 5000) for n in ("quick", "standard", "headline",
                                                                       "paper")}}),
    Preset("ext:annealed", "table", "Quenched against annealed: the glass beside a Lévy walk",
           "Not in the paper: T(L) of the glass (maximal filling, R_S = 6, lambda = 1) and of an "
           "annealed walk whose steps are drawn independently from the glass's own measured step "
           "law, for 0.4 <= alpha <= 1.8; z_quenched and z_annealed against alpha beside 1 + alpha/2 "
           "and 2/(2 - alpha_eff) (eq. VA_dlog, and measured as alpha_exp); the time-resolved "
           "transmission of both.", "annealed",
           spec={"alpha_series": True, "kinds": ("transmit", "annealed", "geometry")}),
]

PRESETS = {p.id: p for p in _PRESETS + _EXTENSIONS}


def preset_ids() -> list[str]:
    """All preset ids: the paper's figures and tables in its order, then the extensions."""
    return [p.id for p in _PRESETS + _EXTENSIONS]


def get_preset(pid: str) -> Preset:
    """The preset with this id, or a ValueError listing the ids."""
    if pid not in PRESETS:
        raise ValueError(f"unknown preset id {pid!r}; known: {', '.join(preset_ids())}")
    return PRESETS[pid]


def log_times(t_max: float, n: int = 12, t_min: float = 10.0) -> list[float]:
    """Log-spaced observation times for P(r, t) and the mean square displacement."""
    return [float(v) for v in geomspace(t_min, t_max, n)]
