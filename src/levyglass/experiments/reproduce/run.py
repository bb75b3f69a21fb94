""":func:`reproduce`: plan, sweep (Dask, resumable store), analyses, checks and report."""

from __future__ import annotations

import hashlib
import json
import logging
import time
from pathlib import Path


from ..._files import atomic_path
from ..presets import get_preset, get_scale, preset_ids
from .analyses import analyse
from .checks import headline_checks
from .output import _describe, _slug
from .plan import build_tasks
from .report import write_report
from .results import Results
from .sections import ReproduceResult, Section

log = logging.getLogger(__name__)


def _store_dir(out: Path, scale_name: str, tasks) -> Path:
    """The store of these tasks under ``out``: ``store/<scale>-<first 10 hex of the sweep's
    task digest>`` (:func:`levyglass.experiments.sweep.tasks_digest`).  A store written
    under the earlier name (a digest of the task keys alone) is used where it exists."""
    from ..sweep import tasks_digest

    d = out / "store" / f"{scale_name}-{tasks_digest(tasks)[:10]}"
    legacy = out / "store" / (scale_name + "-" +
                              hashlib.sha256("\n".join(sorted(t.key for t in tasks)).encode()).hexdigest()[:10])
    return legacy if not d.exists() and (legacy / "config.json").is_file() else d


def reproduce(scale="quick", *, only=None, out="results", seed=None, client=None, scheduler=None,
              n_workers=None, progress=True, alpha=None, **overrides) -> ReproduceResult:
    """Run the presets at ``scale`` and write the report into ``out``.

    Parameters
    ----------
    scale : {"quick", "standard", "paper"}
    only : list of str, optional
        Preset ids (default: all, in the paper's order).
    out : path
        Output directory: ``report.md``, ``figures/``, ``tables/``, ``data/``, ``store/``.
    seed : int, optional
        Root seed (default: the scale's pinned seed).
    client, scheduler, n_workers
        Where the sweep runs (see :func:`levyglass.experiments.sweep.run_sweep`).
    alpha : list of float, optional
        Override the alpha list of every preset.
    **overrides
        Fields of :class:`~levyglass.experiments.presets.Scale` (``rays=...``, ``r_max=...``).
    """
    from ..sweep import run_sweep

    t0 = time.perf_counter()
    sc = get_scale(scale, **overrides)
    ids = list(only) if only else preset_ids()
    for pid in ids:
        get_preset(pid)
    seed = sc.seed if seed is None else int(seed)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    for d in ("figures", "tables", "data"):
        (out / d).mkdir(exist_ok=True)
    tasks = build_tasks(ids, sc, alpha=alpha)
    store_dir = _store_dir(out, sc.name, tasks)
    cfg = {"reproduce": {"scale": sc.to_dict(), "only": ids, "alpha": alpha}}
    log.info("%d presets, %d tasks -> %s", len(ids), len(tasks), store_dir)
    n_stored = 0
    if (store_dir / "config.json").is_file():  # a rerun: what the store holds is not run again
        from ..store import Store

        try:
            n_stored = len(Store.load(store_dir).done_keys() & {t.key for t in tasks})
        except ValueError:
            n_stored = 0
    store = run_sweep(tasks, store_dir, cfg, seed=seed, client=client, scheduler=scheduler,
                      n_workers=n_workers, progress=progress) if tasks else None
    res = Results(store, sc)
    sections = []
    for pid in ids:
        sec = Section(get_preset(pid))
        try:
            analyse(sec, res, sc, out / "figures", alpha)
        except Exception as e:  # noqa: BLE001 - one failed analysis must not lose the others
            log.exception("analysis of %s failed", pid)
            sec.notes.append(f"**analysis failed:** {type(e).__name__}: {e}")
        for t in sec.tables:
            t.write_csv(out / "tables" / f"{_slug(t.id)}.csv")
        for name, ds in sec.data.items():
            ds = _describe(ds.copy())
            ds.attrs.update(preset=pid, scale=sc.name, seed=seed, config=json.dumps(sc.to_dict()),
                            Conventions="CF-1.10")
            with atomic_path(out / "data" / f"{_slug(pid)}__{_slug(name)}.nc") as tmp:
                ds.to_netcdf(tmp, engine="h5netcdf")
        sections.append(sec)
    checks = headline_checks(sections)
    seconds = time.perf_counter() - t0
    report = write_report(out, sections, sc, checks, seconds, store_dir, seed,
                          n_run=len(tasks) - n_stored, n_stored=n_stored)
    log.info("report: %s (%.1f min)", report, seconds / 60)
    return ReproduceResult(out=out, report=report, sections=sections, checks=checks, seconds=seconds)
