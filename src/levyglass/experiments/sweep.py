"""Run a sweep of independent tasks on Dask and write each result to the store as it lands.

Why this module exists: the paper's study is thousands of independent runs, and its
paper-scale version needs more than one machine.  :func:`run_sweep` takes a task list,
submits only the tasks not yet in the store (so rerunning the same command resumes),
runs them on a ``LocalCluster`` sized to this machine or on any Dask cluster given by
address or client, and writes each result in this (the driver) process the moment it
arrives, so that a killed run loses at most the tasks in flight.

Determinism: every task's seed comes from (root seed, task key) and a task's result file
holds no time or host, so the same command gives bit-identical result files on one
worker or many, in any completion order, and after a resume.  Timings, hosts and worker
addresses go to ``runlog.jsonl``.

Data movement: tasks travel as (kind, key, params, seed) -- a few hundred bytes; packings
are built on the workers from their seeds (and cached there, see
:mod:`levyglass.experiments.tasks`), and all tasks on one packing loosely prefer one worker
so that it is built once; a result comes back as the finished netCDF file's bytes (a few
kilobytes of accumulators, encoded on the worker), which the driver only checks and writes.
No shared filesystem is needed.  A store is locked while a sweep writes to it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import time

from ..rng import derive_seed, resolve_seed
from .store import Store, _canonical, encode_result
from .tasks import KINDS, Task, execute, resolve_params

__all__ = ["run_sweep", "connect", "make_security", "local_cluster", "resolved_config", "SweepError", "CONNECT_TIMEOUT",
           "LOCAL_CLUSTER_CONFIG"]

log = logging.getLogger(__name__)

#: seconds to wait for a scheduler given by address before giving up
CONNECT_TIMEOUT = 5.0
#: seconds to wait for the first worker of a remote cluster
WORKER_TIMEOUT = 60.0


#: Dask settings of the LocalCluster that :func:`run_sweep` starts.  Dask's defaults poll
#: often, which costs a few per cent of a core in every process -- a core that the tasks need
#: when there is one worker per core (bench/bench_sweep.py measures the overhead):
#:
#: * the statistical profiler samples the task thread's stack every 10 ms (dashboard only);
#: * the event-loop health tick every 20 ms on the scheduler, every nanny and worker;
#: * the system monitor (CPU, memory, network, disk of every process) every 0.5 s;
#: * the nanny's memory check of its worker every 0.1 s (0.5 s is still quick enough to
#:   stop a worker that runs away with memory).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "200ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
}


class SweepError(RuntimeError):
    """Some tasks of a sweep failed (the others are stored; rerun to retry)."""


def tasks_digest(tasks) -> str:
    """SHA-256 over the canonical JSON of the task list (kind, key, params), in key order."""
    h = hashlib.sha256()
    for t in sorted(tasks, key=lambda t: t.key):
        h.update(_canonical(t.to_dict()).encode("utf-8"))
        h.update(b"\n")
    return h.hexdigest()


def resolved_config(tasks, config: dict, seed: int) -> dict:
    """The configuration a store is keyed by: the user's ``config``, the root ``seed``
    and the digest and count of the task list."""
    return {"sweep": config, "seed": int(seed), "n_tasks": len(tasks), "tasks_sha256": tasks_digest(tasks)}


#: The address schemes of a Dask scheduler levyglass connects to.
SCHEMES = ("tcp", "tls")


def _check_address(address: str) -> str:
    """``address`` if it is ``tcp://HOST[:PORT]`` or ``tls://HOST[:PORT]``, else a
    ``ValueError`` naming ``--scheduler``."""
    import urllib.parse

    ok = isinstance(address, str) and "://" in address
    if ok:
        scheme, rest = address.split("://", 1)
        try:
            u = urllib.parse.urlsplit("//" + rest)
            port = u.port
        except ValueError:
            ok = False
        else:
            ok = (scheme in SCHEMES and bool(u.hostname) and not u.path.strip("/")
                  and not u.query and not u.fragment and (port is None or 0 < port < 65536))
    if not ok:
        shown = address if isinstance(address, str) and len(address) <= 80 else "(that value)"
        raise ValueError(f"scheduler address must look like tcp://HOST:PORT or tls://HOST:PORT, "
                         f"got {shown!r}")
    return address


def make_security(scheduler=None, *, ca_file=None, cert=None, key=None):
    """The ``distributed.security.Security`` to reach ``scheduler`` with, or None.

    ``tls://`` addresses need TLS: the certificate files given here (a CA file, this
    client's certificate and its key, each a readable file; all three or none), else those
    of Dask's own configuration (``distributed.comm.tls.ca-file``, ``.client.cert``,
    ``.client.key``); ``tcp://`` takes none.  Bad input is a ``ValueError`` naming the
    option."""
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if all(v is None for v in given.values()):
        if scheduler is None or not str(scheduler).startswith("tls://"):
            return None
        import dask

        ca_file = dask.config.get("distributed.comm.tls.ca-file", None)
        cert = dask.config.get("distributed.comm.tls.client.cert", None)
        key = dask.config.get("distributed.comm.tls.client.key", None)
        if not (ca_file and cert):
            raise ValueError(f"scheduler {scheduler} is tls://: give --tls-ca-file, --tls-cert and "
                             "--tls-key (or set distributed.comm.tls.ca-file and .client.cert in "
                             "Dask's configuration)")
    else:
        missing = [k for k, v in given.items() if v is None]
        if missing:
            raise ValueError(f"TLS needs --tls-ca-file, --tls-cert and --tls-key together "
                             f"(missing {', '.join(missing)})")
        if scheduler is None or not str(scheduler).startswith("tls://"):
            raise ValueError("--tls-ca-file, --tls-cert and --tls-key need a tls:// --scheduler "
                             f"address, got {scheduler!r}")
        for opt, v in given.items():
            if not os.path.isfile(v) or not os.access(v, os.R_OK):
                raise ValueError(f"{opt}: {v} is not a readable file")
    from distributed.security import Security

    return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key,
                    require_encryption=True)


@contextlib.contextmanager
def _quiet_dask():
    """Keep Dask's INFO chatter out of levyglass's log unless it runs at debug level."""
    import distributed  # noqa: F401 - importing it sets its loggers' levels; override after

    loggers = [logging.getLogger(n) for n in ("distributed", "bokeh", "tornado")]
    old = [lg.level for lg in loggers]
    if not log.isEnabledFor(logging.DEBUG):
        for lg in loggers:
            lg.setLevel(max(logging.WARNING, lg.getEffectiveLevel()))
    try:
        yield
    finally:
        for lg, lv in zip(loggers, old):
            lg.setLevel(lv)


@contextlib.contextmanager
def connect(*, client=None, scheduler=None, n_workers=None, timeout: float = CONNECT_TIMEOUT,
            security=None):
    """Yield a ``distributed.Client``.

    * ``client`` given: use it (not closed afterwards);
    * ``scheduler="tcp://HOST:PORT"`` or ``"tls://HOST:PORT"``: connect to that scheduler
      (with ``security``, a ``distributed.security.Security``, for TLS: see
      :func:`make_security`; ``ValueError`` if it cannot be reached within ``timeout``
      seconds);
    * neither: start :func:`local_cluster` with ``n_workers`` (default: the number of
      cores) worker processes of 1 thread each, and close it afterwards.
    """
    from distributed import Client

    if client is not None and scheduler is not None:
        raise ValueError("give either client or scheduler, not both")
    if client is not None:
        yield client
        return
    if scheduler is not None:
        address = _check_address(scheduler)
        if n_workers is not None:
            log.warning("--workers is ignored with --scheduler: the cluster has its own workers")
        if security is None and address.startswith("tls://"):
            security = make_security(address)
        try:
            c = _client(address, timeout, security)
        except (OSError, TimeoutError) as e:
            raise ValueError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                             f"({type(e).__name__}); is `dask scheduler` running there?") from None
        try:
            yield c
        finally:
            c.close()
        return
    if n_workers is None:
        n_workers = os.cpu_count() or 1
    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
        raise ValueError(f"n_workers must be a positive integer, got {n_workers!r}")
    log.info("starting a LocalCluster with %d worker process(es), 1 thread each (a few seconds; "
             "Ctrl-C stops the run once they are up)", n_workers)
    with local_cluster(n_workers) as cluster:
        try:
            with Client(cluster, set_as_default=False) as c:
                yield c
        except KeyboardInterrupt:
            # Ctrl-C: the workers' tasks are numba kernels that do not return for a while
            # and a polite close waits for them; what they computed is not stored anyway
            _kill_workers(cluster)
            raise


def _kill_workers(cluster) -> None:
    """End the worker processes of a ``LocalCluster`` at once (SIGKILL), so that closing it
    does not wait for running tasks."""
    import signal

    for w in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(w, "pid", None)
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def _client(address, timeout, security):
    """A ``Client`` of the scheduler at ``address``."""
    from distributed import Client

    kw = {} if security is None else {"security": security}
    return Client(address, timeout=timeout, set_as_default=False, **kw)


def local_cluster(n_workers: int):
    """A ``LocalCluster`` of ``n_workers`` worker processes, 1 thread each, listening on
    127.0.0.1 only, no dashboard,
    with :data:`LOCAL_CLUSTER_CONFIG` (the settings are taken when the scheduler, nannies
    and workers are made, and the workers keep them when a nanny restarts one).
    Use it as a context manager."""
    import dask
    from distributed import LocalCluster

    import signal
    import threading

    # The worker processes start with SIGINT ignored (a disposition they keep across exec):
    # a terminal's Ctrl-C reaches the whole process group, and this process alone handles
    # it, killing the workers (:func:`connect`), instead of each worker printing a
    # traceback from wherever it was.  A Ctrl-C in the seconds the cluster takes to start is
    # therefore not seen (the CLI says so); the next one is.
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None,
                                   # no dashboard; its HTTP server (health, metrics) on a
                                   # free port of the loopback interface, not on 8787
                                   scheduler_kwargs={"dashboard": False,
                                                     "dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.ERROR)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    return cluster


def _wait_for_workers(client, timeout: float) -> None:
    if client.scheduler_info().get("workers"):
        return
    log.info("waiting up to %g s for a worker to join %s", timeout, client.scheduler.address)
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise ValueError(f"no Dask worker joined the scheduler at {client.scheduler.address} within "
                         f"{timeout:g} s; start some with `dask worker {client.scheduler.address}`") from None


def _check_worker_versions(client) -> None:
    from .. import __version__

    def version():
        import levyglass

        return levyglass.__version__

    try:
        versions = client.run(version)
    except Exception as e:  # noqa: BLE001 - levyglass missing on a worker
        raise ValueError(f"levyglass is not importable on every Dask worker ({e})") from None
    bad = {w: v for w, v in versions.items() if v != __version__}
    if bad:
        raise ValueError(f"Dask workers run another levyglass version than this ({__version__}): {bad}")


def _preferred_workers(todo, workers) -> list:
    """A preferred worker per task: the tasks of one packing (same packing parameters and
    sample, any batch) go to the same worker, packings dealt round-robin, so that each
    packing is built about once.  The preference is loose: Dask still moves tasks to idle
    workers (work stealing) and elsewhere if that worker leaves."""
    if len(workers) < 2:
        return [None] * len(todo)
    from .tasks import packing_key

    slot: dict[str, str] = {}
    out = []
    for t in todo:
        if "pack" not in t.params:
            out.append(None)
            continue
        pk = packing_key(t.params["pack"], t.params["sample"])
        if pk not in slot:
            slot[pk] = workers[len(slot) % len(workers)]
        out.append(slot[pk])
    return out


def _run_one(kind, key, params, seed, stamp, fn):
    """On a worker: run the task (``fn``, the kind's function) and encode its result file
    there (so the driver only writes bytes); return ``(netCDF bytes, run-log info)``."""
    ds, info = execute(kind, key, params, seed, fn)
    t0 = time.perf_counter()
    data = encode_result(kind, key, params, ds, seed=seed, **stamp)
    info["encode_seconds"] = time.perf_counter() - t0
    return data, info


def run_sweep(tasks, out_dir, config: dict | None = None, *, seed=None, client=None, scheduler=None,
              n_workers=None, progress: bool = True, worker_timeout: float = WORKER_TIMEOUT,
              locality: bool = True, security=None, skip=()) -> Store:
    """Run the tasks not yet done in the store ``out_dir`` and return the store.

    Parameters
    ----------
    tasks : sequence of Task
        Keys must be unique.
    out_dir : path
        The store directory (see :class:`levyglass.experiments.store.Store`).  A directory
        holding a store made by another configuration is refused.
    config : dict, optional
        The user's configuration (JSON-ready), recorded in the store; the store is keyed
        by it, the root seed and the task list.
    seed : None or int
        Root seed.  ``None`` reuses the seed of an existing store in ``out_dir`` (so that
        rerunning resumes) or draws a fresh one, recorded in ``config.json``.
    client : distributed.Client, optional
        Run on this client's cluster.
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` or ``"tls://HOST:PORT"`` of a running ``dask scheduler``.
    security : distributed.security.Security, optional
        TLS settings for a ``tls://`` scheduler (:func:`make_security`; by default those of
        Dask's configuration).
    n_workers : int, optional
        Size of the LocalCluster started when neither ``client`` nor ``scheduler`` is
        given (default: the number of cores).
    progress : bool
        Show a progress bar with an ETA on stderr.
    worker_timeout : float
        Seconds to wait for a first worker on a remote cluster.
    locality : bool
        Prefer one worker for all tasks on the same packing (loosely; see
        :func:`_preferred_workers`), so that it is built once rather than once per worker.
    skip : collection of str
        Keys of tasks not to run here (other stores hold them).  The store is still keyed
        by the whole task list, so a rerun resumes it whatever the other stores hold.

    Returns
    -------
    Store

    Raises
    ------
    ValueError
        Bad input: duplicate keys, a task or a sweep estimated beyond what is taken on
        (:func:`levyglass.experiments.cost.check_work`), a refused store, an unreachable
        scheduler.
    SweepError
        Some tasks raised; the others are stored, and a rerun retries the failed ones.
    """
    tasks = list(tasks)
    for t in tasks:
        if not isinstance(t, Task):
            raise ValueError(f"tasks must be Task objects, got {type(t).__name__}")
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"task key {dup} occurs more than once")
    from .cost import check_work

    skip = frozenset(skip)
    check_work([t for t in tasks if t.key not in skip])
    if scheduler is not None:
        _check_address(scheduler)
        if security is None and scheduler.startswith("tls://"):
            security = make_security(scheduler)
    elif security is not None:
        raise ValueError("security needs a tls:// scheduler")
    config = {} if config is None else config
    try:
        json.loads(_canonical(config))
    except (TypeError, ValueError) as e:
        raise ValueError(f"config must be JSON-ready ({e})") from None
    if seed is None:
        try:
            seed = Store.load(out_dir).seed
            log.info("reusing the root seed %s of the store in %s", seed, out_dir)
        except ValueError:
            seed = None
    seed = resolve_seed(seed)
    store = Store.open(out_dir, resolved_config(tasks, config, seed), tasks=tasks)
    with store.lock():
        return _run(store, tasks, seed, client=client, scheduler=scheduler, n_workers=n_workers,
                    progress=progress, worker_timeout=worker_timeout, locality=locality,
                    security=security, skip=skip)


def _run(store, tasks, seed, *, client, scheduler, n_workers, progress, worker_timeout, locality,
         security=None, skip=frozenset()):
    done = store.done_keys() | skip
    todo = [t for t in tasks if t.key not in done]
    log.info("%d of %d tasks done, %d to run (root seed %d)", len(tasks) - len(todo), len(tasks), len(todo), seed)
    if not todo:
        return store
    tag = store.hash[:10]
    run_id = f"{os.getpid()}-{time.time_ns()}"
    store.log_event("start", run_id=run_id, n_todo=len(todo), n_tasks=len(tasks), seed=seed,
                    scheduler=scheduler, n_workers=n_workers)
    t_start = time.perf_counter()
    failed: dict[str, str] = {}
    n_written = 0
    with _quiet_dask(), connect(client=client, scheduler=scheduler, n_workers=n_workers,
                                security=security) as c:
        if scheduler is not None or client is not None:
            _wait_for_workers(c, worker_timeout)
        _check_worker_versions(c)
        n_w = len(c.scheduler_info().get("workers", {}))
        from .cost import work_estimate

        est = work_estimate(todo)
        (log.warning if est.wall(n_w) > 600 else log.info)(
            "running %d tasks on %d worker(s) at %s: %s (Ctrl-C stops; a rerun resumes)",
            len(todo), n_w, c.scheduler.address, est.describe(n_w))
        store.log_event("connected", run_id=run_id, workers=n_w, scheduler=c.scheduler.address)
        by_dask_key = {}
        seeds = {}
        calls: dict = {}  # preferred worker -> the six argument lists of one client.map
        prefer = _preferred_workers(todo, sorted(c.scheduler_info().get("workers", {})) if locality else [])
        for t, w in zip(todo, prefer):
            s = derive_seed(seed, t.key)
            seeds[t.key] = s
            # the config hash in the Dask key keeps two sweeps on one cluster apart
            dk = f"levyglass-{tag}-{t.key}"
            by_dask_key[dk] = t
            args = calls.setdefault(w, ([], [], [], [], [], []))
            for lst, v in zip(args, (t.kind, t.key, resolve_params(t, seed), s, dk, KINDS[t.kind])):
                lst.append(v)
        stamp = {"root_seed": seed, "config_hash": store.hash}
        futures = []
        for w, args in calls.items():
            where = {} if w is None else {"workers": [w], "allow_other_workers": True}
            futures += c.map(_run_one, *args[:4], [stamp] * len(args[0]), args[5], key=args[4], pure=False,
                             **where)
        from distributed import as_completed
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc="sweep", unit="task",
                   disable=not progress, dynamic_ncols=True, smoothing=0.1)
        try:
            for fut in as_completed(futures, loop=c.loop):
                t = by_dask_key[fut.key]
                try:
                    data, info = fut.result()
                except Exception as e:  # noqa: BLE001 - a task's own error: record, go on
                    failed[t.key] = f"{type(e).__name__}: {e}"
                    log.error("task %s failed: %s", t.key, failed[t.key])
                    store.log_event("failed", run_id=run_id, key=t.key, error=failed[t.key])
                else:
                    store.write_bytes(t.key, data)
                    n_written += 1
                    store.log_event("done", run_id=run_id, key=t.key, kind=t.kind, **info)
                    log.debug("stored %s (%.2f s on %s)", t.key, info.get("seconds", float("nan")),
                              info.get("worker"))
                fut.release()
                bar.update(1)
        finally:
            bar.close()
            wall = time.perf_counter() - t_start
            try:
                store.log_event("end", run_id=run_id, written=n_written, failed=len(failed),
                                seconds=wall)
            except OSError as e:  # a full disk: keep the error that stopped the run
                log.warning("could not log the end of the run in %s: %s", store.path, e)
    log.info("stored %d task(s) in %.1f s%s", n_written, wall, f", {len(failed)} failed" if failed else "")
    if failed:
        first = next(iter(failed.items()))
        raise SweepError(f"{len(failed)} of {len(todo)} task(s) failed (the rest are stored; rerun to "
                         f"retry), e.g. {first[0]}: {first[1]}")
    return store
