""":func:`reproduce`: plan, sweep (Dask, resumable store), analyses, checks and report."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path


from ..._files import atomic_path
from ..presets import get_preset, get_scale, preset_ids
from .sections import analyse
from .checks import headline_checks
from .output import _describe, _slug
from .plan import build_tasks
from .report import write_report
from .stored import Results
from .contents import ReproduceResult, Section

log = logging.getLogger(__name__)


def _store_dir(out: Path, scale_name: str, tasks) -> Path:
    """The store of these tasks under ``out``: ``store/<scale>-<first 10 hex of the sweep's
    task digest>`` (:func:`levyglass.experiments.sweep.tasks_digest`)."""
    from ..sweep import tasks_digest

    return out / "store" / f"{scale_name}-{tasks_digest(tasks)[:10]}"


def _earlier_stores(out: Path, seed: int, exclude: Path) -> list:
    """The stores under ``out/store`` made by earlier reproductions with the same root seed
    (any scale, preset list or override): a task's result depends only on its key (every
    parameter of the task) and the root seed, so a reproduction reads the tasks they hold
    there and runs only the ones no store holds.  A run can so go in parts (a shorter
    r_max series first, then the whole one)."""
    from ..store import Store

    found = []
    for d in sorted((out / "store").glob("*-*")):
        if d == exclude or not (d / "config.json").is_file():
            continue
        try:
            st = Store.load(d)
            st.config["sweep"]["reproduce"]
        except (ValueError, KeyError, TypeError):
            continue
        if st.seed == seed:
            found.append(st)
    return found


def reproduce(scale="quick", *, only=None, out="results", seed=None, client=None, scheduler=None,
              n_workers=None, progress=True, alpha=None, security=None,
              **overrides) -> ReproduceResult:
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
    client, scheduler, n_workers, security
        Where the sweep runs and how it connects (see
        :func:`levyglass.experiments.sweep.run_sweep`).
    alpha : list of float, optional
        Override the alpha list of every preset.
    **overrides
        Fields of :class:`~levyglass.experiments.presets.Scale` (``rays=...``, ``r_max=...``).
    """
    from ..sweep import run_sweep

    t0 = time.perf_counter()
    sc = get_scale(scale, **overrides)
    ids = list(only) if only else (list(sc.presets) or preset_ids())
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
    keys = {t.key for t in tasks}
    own = set()
    if (store_dir / "config.json").is_file():  # a rerun: what the store holds is not run again
        from ..store import Store, config_hash
        from ..sweep import resolved_config

        try:
            st = Store.load(store_dir)
            if st.hash != config_hash(resolved_config(tasks, cfg, seed)):
                # the same tasks under another configuration (a scale field that does not
                # change them, such as its preset list): that store is an earlier one, read
                # below, and this run writes beside it
                store_dir = store_dir.with_name(
                    f"{store_dir.name}-{config_hash(resolved_config(tasks, cfg, seed))[:6]}")
                if (store_dir / "config.json").is_file():
                    own = Store.load(store_dir).done_keys() & keys
            else:
                own = st.done_keys() & keys
        except ValueError:
            own = set()
    # tasks that stores of earlier reproductions (other preset lists) hold are read there
    earlier, held = [], set()
    for st in _earlier_stores(out, seed, store_dir):
        mine = (st.done_keys() & keys) - held
        if mine:
            earlier.append(st)
            held |= mine
    todo = [t for t in tasks if t.key not in held]
    n_stored = len(own | held)
    if held:
        log.info("%d tasks read from %s", len(held), ", ".join(str(st.path) for st in earlier))
    # the store is keyed by the whole task list (what earlier stores hold is skipped), so
    # that a rerun resumes it whatever the other stores hold by then
    store = run_sweep(tasks, store_dir, cfg, seed=seed, client=client, scheduler=scheduler,
                      n_workers=n_workers, progress=progress, security=security,
                      skip=held) if todo else None
    res = Results([st for st in (store, *earlier) if st is not None], sc)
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
    report = write_report(out, sections, sc, checks, seconds,
                          [store_dir] * bool(todo) + [st.path for st in earlier], seed,
                          n_run=len(tasks) - n_stored, n_stored=n_stored)
    log.info("report: %s (%.1f min)", report, seconds / 60)
    return ReproduceResult(out=out, report=report, sections=sections, checks=checks, seconds=seconds)
