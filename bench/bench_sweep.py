"""Benchmark sweeps: speedup of 2 workers over 1, and the overhead per task.

Why this script exists: issue 5 asks that a sweep on 2 workers runs at least 1.8x as
fast as on 1 and that the per-task overhead is small against the work.  This measures
both with the real machinery (LocalCluster, run_sweep, the netCDF store):

* speedup: ``--tasks`` CPU-bound tasks on 1 and on 2 worker processes (both clusters
  started and warmed up outside the timing; runs on 1 and 2 workers alternate), median
  of ``--repeat`` runs into fresh stores;
* overhead: ``--empty`` empty ``toy`` tasks on 2 workers; per task, the wall time times
  the workers minus the time spent inside the tasks, divided by the task count (this is
  submission, scheduling, result transfer and the atomic netCDF write).

The machine's load (``/proc/loadavg``) is printed before and after: on a shared machine
other people's processes take cores and lower the speedup.

Usage::

    python bench/bench_sweep.py                 # 16 transmit tasks on 4 packings (default)
    python bench/bench_sweep.py --kind toy      # 16 CPU-bound toy tasks of --task-seconds
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

# the toy task kind lives with the tests (tests/helpers/toy.py); the workers of the local
# cluster get this path too (multiprocessing passes sys.path to the processes it spawns)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

log = logging.getLogger("bench_sweep")


def _load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:  # pragma: no cover
        return "n/a"


def _calibrate_spin(seconds: float) -> int:
    """Spin rounds of the toy task that take about ``seconds`` here (single thread)."""
    from helpers.toy import run_toy

    run_toy({"n": 1, "bins": 1, "sleep": 0.0, "spin": 20}, 0, "cal")  # warm up
    t0 = time.perf_counter()
    run_toy({"n": 1, "bins": 1, "sleep": 0.0, "spin": 500}, 0, "cal")
    per = (time.perf_counter() - t0) / 500
    return max(1, int(seconds / per))


def _cpu_tasks(kind: str, n: int, spin: int):
    from helpers.toy import toy_task
    from levyglass.experiments.tasks import transmit_task

    if kind == "toy":
        return [toy_task(sample=i, n=1000, spin=spin) for i in range(n)]
    # 4 packing samples x n/4 batches of 150 000 rays (about 1 s each here); a packing
    # (about 2 s to build) is built on the worker that its batches prefer
    return [transmit_task(PACK, mfp=1.0, n_rays=150_000, sample=i // max(1, n // 4), batch=i % max(1, n // 4))
            for i in range(n)]


#: a run is quiet when other processes and steal took under this share of the machine
QUIET = 0.05

PACK = {"alpha": 1.0, "r_max": 20.0, "strategy": "trials", "attempts": 1000}


def _cpu(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (0 if it is gone)."""
    import psutil

    try:
        t = psutil.Process(pid).cpu_times()
    except psutil.Error:
        return 0.0
    return t.user + t.system


def _driver_threads() -> dict:
    """CPU seconds per thread of this (the driver) process, by thread name."""
    import threading

    import psutil

    names = {t.native_id: t.name for t in threading.enumerate()}
    out: dict = {}
    for th in psutil.Process().threads():
        n = names.get(th.id, "other")
        n = n.split("-")[0] if n.startswith(("Thread", "Dask")) else n
        out[n] = out.get(n, 0.0) + th.user_time + th.system_time
    return out


def _machine_cpu() -> tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine so far, from ``/proc/stat``."""
    try:
        f = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):  # pragma: no cover
        return float("nan"), float("nan")
    tck = os.sysconf("SC_CLK_TCK")
    user, nice, system, idle, iowait, irq, softirq, steal = f[:8]
    return (user + nice + system + irq + softirq) / tck, steal / tck


def _cpu_snapshot(worker_pids: dict) -> dict:
    """CPU seconds so far: the driver (client, schedulers and nannies of the LocalClusters
    live here), its threads, the worker processes of each cluster and the whole machine."""
    busy, steal = _machine_cpu()
    return {"driver": _cpu(os.getpid()), "threads": _driver_threads(), "machine": busy, "steal": steal,
            "workers": {nw: sum(_cpu(p) for p in pids) for nw, pids in worker_pids.items()}}


def _cpu_delta(a: dict, b: dict) -> dict:
    ours = (b["driver"] - a["driver"]) + sum(b["workers"][nw] - a["workers"][nw] for nw in b["workers"])
    return {"driver": b["driver"] - a["driver"],
            # CPU of everything else on the machine (other users), and stolen by the hypervisor
            "others": (b["machine"] - a["machine"]) - ours, "steal": b["steal"] - a["steal"],
            "threads": {k: round(v - a["threads"].get(k, 0.0), 3) for k, v in b["threads"].items()
                        if v - a["threads"].get(k, 0.0) > 0.005},
            "workers": {nw: b["workers"][nw] - a["workers"][nw] for nw in b["workers"]}}


def _timed_sweep(client, tasks, root: Path, name: str, seed: int = 1) -> tuple[float, object]:
    from levyglass.experiments.sweep import run_sweep

    t0 = time.perf_counter()
    st = run_sweep(tasks, root / name, {"bench": name}, seed=seed, client=client, progress=False)
    return time.perf_counter() - t0, st


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kind", choices=("transmit", "toy"), default="transmit")
    ap.add_argument("--tasks", type=int, default=16)
    ap.add_argument("--task-seconds", type=float, default=1.5, help="toy: CPU seconds per task")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--empty", type=int, default=200, help="empty tasks for the overhead")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from distributed import Client

    from levyglass.experiments.sweep import local_cluster

    for name in ("distributed", "tornado", "bokeh"):  # after importing distributed, which sets them
        logging.getLogger(name).setLevel(logging.ERROR)

    from helpers.toy import toy_task

    spin = _calibrate_spin(args.task_seconds) if args.kind == "toy" else 0
    tasks = _cpu_tasks(args.kind, args.tasks, spin)
    out = {"machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} cores",
           "python": platform.python_version(), "kind": args.kind, "tasks": args.tasks,
           "load_before": _load()}
    log.info("load before: %s", out["load_before"])
    walls: dict[int, list[float]] = {}
    task_s: dict[int, float] = {}
    util: dict[int, list[float]] = {}
    cpu_share: dict[int, list[float]] = {}
    acct: dict[int, list[dict]] = {}
    worker_pids: dict[int, list[int]] = {}
    from levyglass.experiments.tasks import transmit_task

    with contextlib.ExitStack() as stack:
        root = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        clients = {}
        for nw in (1, 2):  # both clusters up at once (idle workers cost nothing)
            # the cluster run_sweep starts itself (its Dask settings included)
            cl = stack.enter_context(local_cluster(nw))
            clients[nw] = stack.enter_context(Client(cl))
            # warm-up on every worker: imports and JIT compilation (a small packing)
            warm = [toy_task(sample=i, n=10, spin=1) for i in range(2 * nw)]
            if args.kind == "transmit":
                warm += [transmit_task({**PACK, "r_max": 5.0}, mfp=1.0, n_rays=100, sample=i) for i in range(nw)]
            _timed_sweep(clients[nw], warm, root, f"warm{nw}")
            walls[nw], util[nw], cpu_share[nw], acct[nw] = [], [], [], []
            worker_pids[nw] = list(clients[nw].run(os.getpid).values())
        # 1 and 2 workers alternate, so that a change in the machine's load hits both alike
        for r in range(args.repeat):
            for nw in (1, 2):
                # a new root seed per repeat: new packings, none cached from the last run
                c0 = _cpu_snapshot(worker_pids)
                w, st = _timed_sweep(clients[nw], tasks, root, f"w{nw}r{r}", seed=100 + r)
                d = _cpu_delta(c0, _cpu_snapshot(worker_pids))
                done = [e for e in st.runlog() if e["event"] == "done"]
                task_s[nw] = sum(e["seconds"] for e in done)
                cpu = sum(e["cpu_seconds"] for e in done)
                thread_cpu = sum(e.get("thread_cpu_seconds", float("nan")) for e in done)
                built = sum(bool(e.get("packing_built")) for e in done)
                # CPU accounting of the run: in tasks, the rest of the busy workers' CPU
                # (their event loop, profiler, heartbeats, serialisation), the idle cluster's
                # workers, and the driver (client, store writes, schedulers, nannies)
                d.update(in_tasks=cpu, task_threads=thread_cpu, packings_built=built,
                         busy_workers_outside_tasks=d["workers"][nw] - cpu,
                         idle_workers=sum(v for k, v in d["workers"].items() if k != nw))
                acct[nw].append(d)
                walls[nw].append(w)
                # busy: fraction of worker time spent inside tasks (the machinery's share is
                # the rest); cpu share: CPU the tasks got over their wall time (below 1 when
                # other processes take the cores)
                util[nw].append(task_s[nw] / (w * nw))
                cpu_share[nw].append(cpu / task_s[nw])
                log.info("%d worker(s), run %d: %.2f s wall, %.2f s in tasks (workers busy %.1f%%, "
                         "tasks got %.0f%% of a core each), load %s", nw, r, w, task_s[nw],
                         100 * util[nw][-1], 100 * cpu_share[nw][-1], _load())
                log.info("    CPU s: in tasks %.2f (task threads %.2f; %d packings built), busy workers outside tasks %.2f, idle workers %.2f, "
                         "driver %.2f %s; other processes %.2f, steal %.2f", d["in_tasks"], thread_cpu, built,
                         d["busy_workers_outside_tasks"], d["idle_workers"], d["driver"], d["threads"],
                         d["others"], d["steal"])
        nw = 2
        empty = [toy_task(sample=i, n=1) for i in range(args.empty)]
        w, st = _timed_sweep(clients[nw], empty, root, "empty")
        done = [e for e in st.runlog() if e["event"] == "done"]
        inside = sum(e["seconds"] for e in done)
        out["encode_ms_per_task"] = 1e3 * sum(e["encode_seconds"] for e in done) / args.empty
        out["overhead_ms_per_task"] = 1e3 * (w * nw - inside) / args.empty
        out["empty_tasks_per_second"] = args.empty / w
        log.info("%d empty tasks on 2 workers: %.2f s, overhead %.1f ms/task of worker time "
                 "(of which %.1f ms encoding the netCDF file on the worker)",
                 args.empty, w, out["overhead_ms_per_task"], out["encode_ms_per_task"])
    m1, m2 = statistics.median(walls[1]), statistics.median(walls[2])
    out.update({"wall_1": walls[1], "wall_2": walls[2], "median_1": m1, "median_2": m2,
                "speedup": m1 / m2, "mean_task_seconds": task_s[1] / args.tasks,
                "workers_busy": {str(k): statistics.median(v) for k, v in util.items()},
                "task_cpu_share": {str(k): statistics.median(v) for k, v in cpu_share.items()},
                "cpu_accounting": {str(k): [{kk: vv for kk, vv in a.items() if kk != "workers"} for a in v]
                                   for k, v in acct.items()},
                "load_after": _load()})
    log.info("median %.2f s on 1 worker, %.2f s on 2: speedup %.2fx (target >= 1.8); load after: %s",
             m1, m2, m1 / m2, out["load_after"])
    # quiet pairs: repeats in which other processes and the hypervisor took under 5 % of the
    # machine during both runs -- on a shared machine the only fair comparison
    ncpu = os.cpu_count() or 1

    def quiet(nw, r):
        a = acct[nw][r]
        return (a["others"] + a["steal"]) / (walls[nw][r] * ncpu) < QUIET

    pairs = [r for r in range(args.repeat) if quiet(1, r) and quiet(2, r)]
    out["quiet_pairs"] = [[walls[1][r], walls[2][r]] for r in pairs]
    if pairs:
        out["speedup_quiet"] = statistics.median(walls[1][r] / walls[2][r] for r in pairs)
        # CPU a task's own thread needed, 2 workers over 1: above 1 when two busy cores slow
        # each other (shared caches, memory bandwidth, clock)
        out["task_cpu_2_over_1"] = statistics.median(acct[2][r]["task_threads"] / acct[1][r]["task_threads"]
                                                     for r in pairs)
        log.info("%d quiet pair(s) (others + steal < %.0f%% of the machine): speedup %.2fx; a task's own "
                 "CPU on 2 workers / on 1: %.2f", len(pairs), 100 * QUIET, out["speedup_quiet"],
                 out["task_cpu_2_over_1"])
    else:
        log.info("no quiet pair (others + steal < %.0f%% of the machine in both runs): rerun when the "
                 "machine is idle", 100 * QUIET)
    sys.stdout.write(json.dumps(out, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
