"""The plan of a reproduction: the presets' series at a scale, turned into sweep tasks."""

from __future__ import annotations

from ..presets import (Scale, Series, get_preset, log_times)


def _series_tasks(s: Series, scale: Scale):
    from ..tasks import annealed_task, geometry_task, levy_task, spread_task, transmit_task

    out = []
    for r_max in (s.sizes(scale) if s.kind != "spread" else ()):
        if s.kind == "levy":  # no glass: a slab of thickness R_S r_max
            per = max(1, scale.rays // scale.batches)
            for sample in range(scale.samples):
                for b in range(scale.batches):
                    out.append(levy_task(lx=s.rs * r_max, law=s.law or "pareto", n_rays=per,
                                         alpha=s.alpha if s.law != "exponential" else None,
                                         sample=sample, batch=b))
            continue
        pk = s.pack_params(r_max, scale)
        for sample in range(scale.samples):
            if s.kind == "geometry":
                out.append(geometry_task(pk, sample=sample))
            elif s.kind == "transmit":
                rays = scale.rays_small_mfp if s.mfp < 0.5 else scale.rays
                per = max(1, rays // scale.batches)
                opts = {} if s.injection is None else {"injection": s.injection}
                for b in range(scale.batches):
                    out.append(transmit_task(pk, mfp=s.mfp, n_rays=per, sample=sample, batch=b, **opts))
            elif s.kind == "annealed":
                # as many walkers as the glass has rays; its law from a tenth of them a batch
                per = max(1, scale.rays // scale.batches)
                for b in range(scale.batches):
                    out.append(annealed_task(pk, mfp=s.mfp, n_rays=per, law_rays=max(1000, per // 10),
                                             sample=sample, batch=b))
    if s.kind == "spread":
        pk = s.pack_params(s.spread_r_max(scale), scale)
        per = max(1, scale.walkers // scale.batches)
        for b in range(scale.batches):
            out.append(spread_task(pk, mfp=s.mfp, n_walkers=per, times=log_times(scale.spread_t_max),
                                   sample=0, batch=b))
    return out


def _check_counts(scale: Scale) -> None:
    """Refuse at once the rays and walkers of a task (a batch) whose tallies cannot fit
    memory, naming the scale's field: the tasks would refuse them too, but only after the
    geometry tasks before them were built, which at a large scale takes minutes."""
    from ...transport.observables import check_run_size

    for name in ("rays", "rays_small_mfp"):
        check_run_size(max(1, getattr(scale, name) // scale.batches), name=name)
    check_run_size(max(1, scale.walkers // scale.batches), walkers=True,
                   n_times=len(log_times(scale.spread_t_max)), name="walkers")


def build_tasks(ids, scale: Scale, alpha=None):
    """Unique tasks of the presets ``ids`` at ``scale``, most expensive first."""
    _check_counts(scale)
    tasks = {}
    for pid in ids:
        for s in get_preset(pid).series(scale, alpha=alpha):
            for t in _series_tasks(s, scale):
                tasks.setdefault(t.key, t)

    from ..tasks import packing_key

    from ..cost import work_estimate

    # tasks on one packing stay together (a worker builds it once), biggest groups first
    group = {}
    for t in tasks.values():
        g = packing_key(t.params["pack"], t.params["sample"]) if "pack" in t.params else t.key
        group.setdefault(g, []).append(t)
    gcost = {g: work_estimate(ts).seconds for g, ts in group.items()}
    return [t for g in sorted(group, key=lambda g: (-gcost[g], g))
            for t in sorted(group[g], key=lambda t: (t.kind != "geometry", t.key))]
