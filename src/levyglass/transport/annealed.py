"""The annealed walk: a walker in a slab whose steps are drawn afresh, independently, from a
step-length law -- the glass's own (as measured) or an analytic one.

Why this module exists: in a Lévy glass the steps are correlated by the quenched geometry (a
ray that has just crossed a large disk is likely to cross it again on its way back); in a
Lévy walk every step is drawn anew.  Putting the glass beside a walk with the *same* step
law, in a slab of the same thickness, with the same injection and tallies, measures how much
the quenched geometry matters (Groth, Akhmerov & Beenakker, PRE 85, 021138, 2012).  For
independent steps with a tail p(l) ~ l^-(1+alpha), 0 < alpha < 2, T ~ L^-(alpha/2)
(z = 1 + alpha/2); an exponential law gives ordinary diffusion (z = 2).

The walk.  Speed 1 (a time is a path length).  A walker enters at x = 0 with a first
direction by the glass's ``injection`` rule, then repeats: draw l from the law, move l along
the direction; it is transmitted if it reaches x = lx and reflected if it comes back to
x = 0 (at the exact crossing, whose time is recorded), else it scatters isotropically.  Only
x matters in a slab with periodic width, so the walker carries x and the direction cosine.
Directions: isotropic in the plane (``dim=2``, as in the 2D glass) or on the sphere
(``dim=3``); injection "isotropic" is uniform in angle over the inward half plane (2D) or in
solid angle over the inward hemisphere (3D), "lambertian" cosine-weighted, "normal" along +x.

The laws (:class:`StepLaw`).  ``measured``: the glass's step histogram (its log bins, the
underflow bin from 0, cut-off included: nothing is drawn beyond the longest step the glass
made), drawn bin by bin with the counts' probabilities and log-uniformly within a bin;
``pareto``: p(l) = alpha l0^alpha / l^(1+alpha), l >= l0; ``exponential``: mean ``mean``.

Results are :class:`~levyglass.transport.results.Transmission` objects, exactly as
:func:`~levyglass.transport.observables.transmit` returns (T, R, exit-time histograms, the
histogram of the completed steps), so every fit, plot, file and store works on them
unchanged.  Random numbers: one xoshiro stream a chunk of walkers, keyed by (seed, key,
chunk), so a result does not depend on the number of threads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .._validation import check_choice, check_int, check_real
from ..rng import resolve_seed, stream_states
from .kernels import (C_LOST, C_NCOUNT, C_REFLECTED, C_SCATTER, C_STEPS, C_TRANSMITTED, F_NSUM,
                      F_STEP_SUM, F_STEP_SUM2, F_TIME_R, F_TIME_T, _logbin, _u01, _xo)
from .observables import (INJECTIONS, MAX_STEPS, RAY_CHUNK, STEP_RANGE, TIME_RANGE, _check_injection,
                          _check_memory, _chunk_bytes, _chunks, _log_bins, _log_edges, _rows, _run,
                          _slab_result, _workers)
from .plane import _inject, _iso
from .records import INJ_LAMBERTIAN, INJ_NORMAL
from .results import StepLengths, Transmission

__all__ = ["StepLaw", "annealed", "LAWS"]

LAW_MEASURED = 0
LAW_PARETO = 1
LAW_EXPONENTIAL = 2

#: The step laws by name (:class:`StepLaw`'s ``kind``).
LAWS = {"measured": LAW_MEASURED, "pareto": LAW_PARETO, "exponential": LAW_EXPONENTIAL}


@dataclass(frozen=True)
class StepLaw:
    """A step-length law for :func:`annealed` (lengths in units of r_min).

    Build with :meth:`measured`, :meth:`pareto` or :meth:`exponential`.  ``edges`` and
    ``cdf`` are the measured law's table (bin k is ``[edges[k], edges[k+1])``, drawn with
    probability ``cdf[k+1] - cdf[k]``); ``p0``, ``p1`` the analytic laws' parameters."""

    kind: str
    p0: float = 0.0
    p1: float = 0.0
    edges: np.ndarray = field(default_factory=lambda: np.zeros(2))
    cdf: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0]))
    mfp: float | None = None
    source: dict = field(default_factory=dict)

    @classmethod
    def pareto(cls, alpha, l_min=1.0) -> "StepLaw":
        """p(l) = alpha l_min^alpha / l^(1+alpha) for l >= l_min (0 < alpha)."""
        alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
        l_min = check_real("l_min", l_min, lo=0.0, lo_open=True)
        return cls("pareto", p0=l_min, p1=alpha, source={"alpha": alpha, "l_min": l_min})

    @classmethod
    def exponential(cls, mean=1.0) -> "StepLaw":
        """p(l) = exp(-l / mean) / mean (ordinary diffusion)."""
        mean = check_real("mean", mean, lo=0.0, lo_open=True)
        return cls("exponential", p0=mean, source={"mean": mean})

    @classmethod
    def measured(cls, steps) -> "StepLaw":
        """The law of the steps a glass made: a :class:`StepLengths` (``levyglass.steps``) or
        a :class:`Transmission` (its ``.steps``), with their bins; the underflow bin starts
        at 0, and an overflow (steps beyond the last edge) is refused (widen the bins)."""
        if isinstance(steps, Transmission):
            mfp = steps.mfp
            params = dict(steps.params)
            steps = steps.steps
        elif isinstance(steps, StepLengths):
            mfp = steps.mfp
            params = dict(steps.params)
        else:
            raise ValueError(f"steps must be a StepLengths or a Transmission, got {type(steps).__name__}")
        if steps.overflow:
            raise ValueError(f"steps: {steps.overflow} steps beyond the last bin edge "
                             f"{steps.edges[-1]:g}: measure them on wider bins")
        counts = np.concatenate([[steps.underflow], np.asarray(steps.counts, dtype=np.int64)])
        total = int(counts.sum())
        if total <= 0:
            raise ValueError("steps: no step was tallied, so there is no law to draw from")
        edges = np.concatenate([[0.0], np.asarray(steps.edges, dtype=np.float64)])
        cdf = np.concatenate([[0.0], np.cumsum(counts) / total])
        cdf[-1] = 1.0
        return cls("measured", edges=edges, cdf=cdf, mfp=mfp,
                   source={"n_steps": total, "mean": float(steps.total) / max(int(steps.n), 1),
                           **{k: params[k] for k in ("alpha", "r_max", "rs", "lx") if k in params}})

    @property
    def code(self) -> int:
        return LAWS[self.kind]

    def mean(self) -> float:
        """The law's mean step (inf for a Pareto tail with alpha <= 1)."""
        if self.kind == "pareto":
            return self.p1 * self.p0 / (self.p1 - 1.0) if self.p1 > 1.0 else float("inf")
        if self.kind == "exponential":
            return self.p0
        lo, hi = self.edges[:-1], self.edges[1:]
        w = np.diff(self.cdf)
        # log-uniform within a bin: mean (hi - lo) / ln(hi / lo); the bin from 0: hi / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            m = np.where(lo > 0, (hi - lo) / np.log(hi / np.where(lo > 0, lo, 1.0)), hi / 2)
        return float(np.sum(w * m))

    def describe(self) -> dict:
        """The law as plain attributes (recorded in every result's ``params``)."""
        return {"law": self.kind, **{f"law_{k}": v for k, v in self.source.items()}}


@njit(cache=True, nogil=True, inline="always")
def _draw(law, p0, p1, cdf, edges, s0, s1, s2, s3):
    """One step length from the law (see :class:`StepLaw`)."""
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    u = _u01(bits)
    if law == LAW_PARETO:
        return p0 * (1.0 - u) ** (-1.0 / p1), s0, s1, s2, s3
    if law == LAW_EXPONENTIAL:
        return -p0 * np.log1p(-u), s0, s1, s2, s3
    # the measured table: the bin by the cdf (binary search), then within it
    lo = 0
    hi = cdf.shape[0] - 1  # cdf[lo] <= u < cdf[hi]
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if cdf[mid] <= u:
            lo = mid
        else:
            hi = mid
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    v = _u01(bits)
    a = edges[lo]
    b = edges[lo + 1]
    if a > 0.0:
        return a * (b / a) ** v, s0, s1, s2, s3
    return b * v, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _first_cosine(dim, inj, s0, s1, s2, s3):
    """The direction cosine along +x of the first step (> 0)."""
    if dim == 2:
        ux, uy, s0, s1, s2, s3 = _inject(inj, s0, s1, s2, s3)
        return ux, s0, s1, s2, s3
    if inj == INJ_NORMAL:
        return 1.0, s0, s1, s2, s3
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    u = 1.0 - _u01(bits)  # (0, 1]
    if inj == INJ_LAMBERTIAN:
        return np.sqrt(u), s0, s1, s2, s3  # p(mu) = 2 mu on (0, 1]
    return u, s0, s1, s2, s3  # uniform in solid angle over the hemisphere: mu uniform


@njit(cache=True, nogil=True, inline="always")
def _cosine(dim, s0, s1, s2, s3):
    """The direction cosine along x of an isotropic direction (circle or sphere)."""
    if dim == 2:
        ux, uy, s0, s1, s2, s3 = _iso(s0, s1, s2, s3)
        return ux, s0, s1, s2, s3
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    return 2.0 * _u01(bits) - 1.0, s0, s1, s2, s3


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def annealed_chunk(state, n_rays, lx, dim, inj, law, p0, p1, cdf, law_edges, max_steps,
                   tlo, tinv, tnb, tedges, llo, linv, lnb, ledges,
                   counts, fsums, time_hist_transmitted, time_hist_reflected, step_hist):
    """Run ``n_rays`` annealed walkers through a slab of thickness ``lx`` from one xoshiro
    state (advanced in place); tallies as :func:`levyglass.transport.kernels.transmit_chunk`
    (``counts`` by the ``C_*`` slots, ``fsums`` by ``F_*``, histograms with under- and
    overflow bins)."""
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    n_t = 0
    n_r = 0
    n_lost = 0
    n_scatter = 0
    n_steps = 0
    step_sum = 0.0
    step_sum2 = 0.0
    t_sum_t = 0.0
    t_sum_r = 0.0
    for _ in range(n_rays):
        x = 0.0
        t = 0.0
        ux, s0, s1, s2, s3 = _first_cosine(dim, inj, s0, s1, s2, s3)
        k = 0
        while True:
            length, s0, s1, s2, s3 = _draw(law, p0, p1, cdf, law_edges, s0, s1, s2, s3)
            xn = x + length * ux
            if xn >= lx:
                t += (lx - x) / ux
                n_t += 1
                t_sum_t += t
                time_hist_transmitted[_logbin(t, tlo, tinv, tnb, tedges)] += 1
                break
            if xn <= 0.0:
                t += x / (-ux)
                n_r += 1
                t_sum_r += t
                time_hist_reflected[_logbin(t, tlo, tinv, tnb, tedges)] += 1
                break
            x = xn
            t += length
            n_steps += 1
            step_sum += length
            step_sum2 += length * length
            step_hist[_logbin(length, llo, linv, lnb, ledges)] += 1
            n_scatter += 1
            k += 1
            if k >= max_steps:
                n_lost += 1
                break
            ux, s0, s1, s2, s3 = _cosine(dim, s0, s1, s2, s3)
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3
    counts[C_TRANSMITTED] += n_t
    counts[C_REFLECTED] += n_r
    counts[C_LOST] += n_lost
    counts[C_SCATTER] += n_scatter
    counts[C_STEPS] += n_steps
    fsums[F_STEP_SUM] += step_sum
    fsums[F_STEP_SUM2] += step_sum2
    fsums[F_TIME_T] += t_sum_t
    fsums[F_TIME_R] += t_sum_r


def annealed(lx, n_rays, law, *, dim=2, injection="isotropic", seed=None, workers=None,
             max_steps=MAX_STEPS, time_bins=None, step_bins=None, key="annealed",
             progress=False) -> Transmission:
    """Send ``n_rays`` annealed walkers through a slab of thickness ``lx`` (see the module
    docstring): the glass beside a walk with independent steps.

    Parameters
    ----------
    lx : float
        Slab thickness L (> 0, units of r_min): a glass's ``R_S r_max``.
    n_rays : int
        Walkers (>= 1).
    law : StepLaw
        ``StepLaw.measured(levyglass.transmit(...))`` for the glass's own steps,
        ``StepLaw.pareto(alpha, l_min)`` or ``StepLaw.exponential(mean)``.
    dim : {2, 3}
        Directions isotropic in the plane (as in the 2D glass) or on the sphere.
    injection : {"isotropic", "lambertian", "normal"}
        First direction, as in :func:`levyglass.transmit` (3D: uniform in solid angle over
        the inward hemisphere, cosine-weighted, along +x).
    seed, workers, max_steps, time_bins, step_bins, key, progress
        As for :func:`levyglass.transmit`; the result does not depend on ``workers``.

    Returns
    -------
    Transmission
        ``crossings`` is 0 (there are no disks); ``params`` records the law.
    """
    lx = check_real("lx", lx, lo=0.0, lo_open=True)
    n_rays = check_int("n_rays", n_rays, lo=1)
    if not isinstance(law, StepLaw):
        raise ValueError(f"law must be a StepLaw (StepLaw.measured, .pareto, .exponential), got "
                         f"{type(law).__name__}")
    dim = check_int("dim", dim, lo=2, hi=3)
    injection = _check_injection(injection)
    max_steps = check_int("max_steps", max_steps, lo=1, hi=2**62)
    check_choice("law", law.kind, tuple(LAWS))
    workers = _workers(workers)
    tedges = _log_edges("time_bins", time_bins, TIME_RANGE)
    ledges = _log_edges("step_bins", step_bins, STEP_RANGE)
    seed = resolve_seed(seed)
    _check_memory("n_rays", n_rays, _chunk_bytes(n_rays, RAY_CHUNK, C_NCOUNT + F_NSUM
                                                  + 2 * tedges.size + ledges.size + 8),
                  f"the tallies of {n_rays} walkers")
    tb, lb = _log_bins(tedges), _log_bins(ledges)
    tlo, tinv, tnb = tb.log_lo, tb.per_log, tb.n_bins
    llo, linv, lnb = lb.log_lo, lb.per_log, lb.n_bins
    sizes = _chunks(n_rays, RAY_CHUNK)
    nch = sizes.size
    states = stream_states(seed, key, nch)
    counts = _rows(nch, C_NCOUNT, np.int64)
    fsums = _rows(nch, F_NSUM, np.float64)
    th_t = _rows(nch, tnb + 2, np.int64)
    th_r = _rows(nch, tnb + 2, np.int64)
    lh = _rows(nch, lnb + 2, np.int64)
    inj = INJECTIONS[injection]
    cdf = np.ascontiguousarray(law.cdf, dtype=np.float64)
    law_edges = np.ascontiguousarray(law.edges, dtype=np.float64)

    def fn(i):
        annealed_chunk(states[i], int(sizes[i]), lx, dim, inj, law.code, float(law.p0), float(law.p1),
                       cdf, law_edges, max_steps, tlo, tinv, tnb, tedges, llo, linv, lnb, ledges,
                       counts[i], fsums[i], th_t[i], th_r[i], lh[i])

    _run(fn, nch, workers, sizes, "walkers" if progress else None)
    params = dict(walk="annealed", lx=lx, dim=dim, injection=injection, max_steps=max_steps,
                  key=key if isinstance(key, str) else repr(key), chunk=RAY_CHUNK, **law.describe())
    return _slab_result(n_rays, counts, fsums, th_t, th_r, lh, tedges, ledges,
                        float("nan") if law.mfp is None else float(law.mfp), seed, params)
