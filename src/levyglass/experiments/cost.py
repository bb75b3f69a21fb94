"""What a sweep costs: CPU seconds estimated from the tasks' parameters, before they run.

Why this module exists: a sweep of 10^4 tasks, or one task of 10^12 rays, should say what
it is about to take, and a sweep that cannot finish should be refused at once, not found
out after a day.  The estimates are closed-form in the parameters (no packing is built)
and calibrated on the run logs of this project's stores: every ``done`` event records a
task's CPU seconds (2 200 tasks of scales quick and headline, this 2-core VM).  Each
constant is the 90th percentile of measured over predicted, so an estimate is an upper
bound for nine tasks in ten; the spread is a factor of about 1.3 (one standard deviation
of the log).

* rays (``transmit``, and the glass and walker rays of ``annealed``): a ray through a slab
  of thickness L scatters about L / mfp times before it leaves (reflection dominates; the
  fit of the logs gives the power 0.95), and more often in glasses of larger alpha:
  ``TRANSMIT_SECONDS[dim] * n_rays * (L / mfp) * exp(alpha)``;
* packings (``geometry``, or the first transport task on a packing): the trials sampler
  costs in proportion to the box's area (volume in 3D): ``PACK_SECONDS[dim] * L^d *
  aspect^(d - 1) * exp(alpha)``, counted once per packing (a worker caches it);
* walkers (``spread``): ``n_walkers * t_max / mfp`` scatterings at
  :data:`~levyglass.transport.observables.SCATTER_RATE` a second;
* Lévy walks with no glass (``levy``): ``LEVY_SECONDS * n_rays * lx`` for unit exponential
  steps, ``LEVY_SECONDS * n_rays * lx^(alpha/2)`` for Pareto steps (the mean number of
  steps to leave a slab from its face).

:func:`check_work` refuses a task estimated above :data:`MAX_TASK_SECONDS` (the longest
walk the transport takes on) and a sweep above :data:`MAX_SWEEP_SECONDS` of CPU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .._validation import format_duration as format_seconds

__all__ = ["task_seconds", "work_estimate", "check_work", "WorkEstimate",
           "TRANSMIT_SECONDS", "PACK_SECONDS", "LEVY_SECONDS", "MAX_TASK_SECONDS",
           "MAX_SWEEP_SECONDS"]

#: CPU seconds a ray per unit of thickness over mean free path, times exp(alpha), by
#: dimension: 2D measured 1.02e-8 median, 1.20e-8 at the 90th percentile (602 transmit
#: tasks); 3D 3.7 and 7 times the 2D constant (median, 90th percentile of 80 transmit tasks
#: of the quick 3D study: a ray in 3D scatters more often before it leaves).
TRANSMIT_SECONDS = {2: 1.2e-8, 3: 8.4e-8}
#: CPU seconds a packing per unit of area (2D) or volume (3D), times exp(alpha): 2D from
#: 176 geometry tasks (2.2e-7 median, 2.8e-7 at the 90th percentile); 3D from the
#: alpha = 1, r_max = 20 and 100 slabs of BENCHMARKS.md (6.9e-7 at r_max = 100).
PACK_SECONDS = {2: 2.8e-7, 3: 1.0e-6}
#: CPU seconds a ray per step of a Lévy walk with no glass (6.7e-8 for exponential steps
#: at lx = 30 000, 4e-8 to 5e-8 for Pareto steps of alpha = 1 and 1.5).
LEVY_SECONDS = 1.0e-7
#: The longest task a sweep takes on (estimated CPU seconds): the same 7 days as the
#: longest walk of :func:`levyglass.spread`.
MAX_TASK_SECONDS = 7 * 86400.0
#: The most CPU a sweep takes on: 10 CPU-years (a year on a 10-core cluster).
MAX_SWEEP_SECONDS = 10 * 365 * 86400.0


def _pack_seconds(pack: dict) -> float:
    d = int(pack.get("dim", 2))
    lx = float(pack.get("rs", 6.0)) * float(pack["r_max"])
    return PACK_SECONDS[d] * lx ** d * float(pack.get("aspect", 4.0)) ** (d - 1) \
        * math.exp(float(pack["alpha"]))


def _ray_seconds(pack: dict, mfp: float) -> float:
    lx = float(pack.get("rs", 6.0)) * float(pack["r_max"])
    return TRANSMIT_SECONDS[int(pack.get("dim", 2))] * (lx / float(mfp)) \
        * math.exp(float(pack["alpha"]))


def task_seconds(task, *, with_packing: bool = True) -> float:
    """Estimated CPU seconds of one task (see the module docstring); ``with_packing``
    adds the cost of building its packing."""
    from ..transport.observables import SCATTER_RATE

    p = task.params
    if task.kind == "levy":
        # steps to leave a slab of thickness lx from its face: about lx (unit exponential
        # steps), lx^(alpha/2) (Pareto steps of l_min = 1, alpha < 2)
        power = 1.0 if p.get("law") != "pareto" else min(float(p.get("alpha") or 2.0), 2.0) / 2
        return LEVY_SECONDS * float(p["n_rays"]) * float(p["lx"]) ** power
    pack = p.get("pack")
    own = 0.0
    if task.kind == "transmit":
        own = float(p["n_rays"]) * _ray_seconds(pack, p["mfp"])
    elif task.kind == "annealed":
        own = (float(p["n_rays"]) + float(p["law_rays"])) * _ray_seconds(pack, p["mfp"])
    elif task.kind == "spread":
        own = float(p["n_walkers"]) * max(p["times"]) / float(p["mfp"]) / SCATTER_RATE
    elif pack is None:  # a kind registered by the user: its cost is not known here
        return 0.0
    return own + (_pack_seconds(pack) if with_packing and pack is not None else 0.0)


@dataclass
class WorkEstimate:
    """The estimated CPU seconds of a list of tasks, with each packing counted once."""

    seconds: float = 0.0
    by_kind: dict = field(default_factory=dict)
    n_packings: int = 0
    packing_seconds: float = 0.0
    largest_key: str | None = None
    largest_seconds: float = 0.0

    def wall(self, workers: int) -> float:
        """Wall seconds on ``workers`` workers, if they stay busy."""
        return self.seconds / max(1, int(workers))

    def describe(self, workers: int | None = None) -> str:
        """One line: ``about 3.1 CPU-hours (geometry 0.4, transmit 2.7), 1.6 h on 2 workers``."""
        kinds = ", ".join(f"{k} {format_seconds(v)}" for k, v in sorted(self.by_kind.items()) if v > 0)
        s = f"about {format_seconds(self.seconds)} of CPU"
        if kinds:
            s += f" ({kinds})"
        if workers:
            s += f", {format_seconds(self.wall(workers))} on {workers} worker(s)"
        return s


def work_estimate(tasks) -> WorkEstimate:
    """The :class:`WorkEstimate` of ``tasks``: a packing is charged to the first task on
    it (the ``geometry`` task, or the first transport task), as a worker that keeps the
    tasks on one packing together builds it once."""
    from .tasks import packing_key

    est = WorkEstimate()
    seen = set()
    for t in tasks:
        pack = t.params.get("pack")
        pk = None if pack is None else packing_key(pack, t.params.get("sample", 0))
        new = pk is not None and pk not in seen
        if new:
            seen.add(pk)
        s = task_seconds(t, with_packing=new)
        if new:
            est.n_packings += 1
            est.packing_seconds += _pack_seconds(pack)
        est.seconds += s
        est.by_kind[t.kind] = est.by_kind.get(t.kind, 0.0) + s
        alone = task_seconds(t)
        if alone > est.largest_seconds:
            est.largest_key, est.largest_seconds = t.key, alone
    return est


def check_work(tasks) -> WorkEstimate:
    """:func:`work_estimate`, refusing (``ValueError``) a task above
    :data:`MAX_TASK_SECONDS` or a sweep above :data:`MAX_SWEEP_SECONDS`, with the
    estimate."""
    est = work_estimate(tasks)
    if not est.largest_seconds <= MAX_TASK_SECONDS:
        raise ValueError(f"task {est.largest_key} would take about "
                         f"{format_seconds(est.largest_seconds)} of CPU; a task takes at most "
                         f"{format_seconds(MAX_TASK_SECONDS)} of CPU (split it: fewer rays or walkers "
                         "a batch, more batches)")
    if not est.seconds <= MAX_SWEEP_SECONDS:
        raise ValueError(f"the sweep would take {est.describe()}; a sweep takes at most "
                         f"{format_seconds(MAX_SWEEP_SECONDS)} of CPU")
    return est

