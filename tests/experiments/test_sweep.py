"""Sweeps on a real Dask cluster: resume, kill -9, determinism, refusals, a separate
scheduler and workers.  One module-scoped LocalCluster serves most tests."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from levyglass.cli import main
from levyglass.experiments.store import Store
from levyglass.experiments.sweep import SweepError, run_sweep
from levyglass.experiments.tasks import Task, tasks_from_config

from helpers.toy import toy_task

distributed = pytest.importorskip("distributed")

CFG = {"seed": 11, "groups": [{"kind": "toy", "grid": {"n": [200, 300]}, "fixed": {"sleep": 0.05},
                               "samples": 3, "batches": 2}]}


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as c:
        yield c


def _sweep_args(cfg=CFG):
    cfg = dict(cfg)
    seed = cfg.pop("seed")
    return tasks_from_config(cfg), cfg, seed


def _digests(d: Path) -> dict:
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in sorted((d / "tasks").glob("*.nc"))}


def _runs(store) -> dict:
    """run_id -> keys computed in that run, from the run log."""
    out: dict = {}
    for r in store.runlog():
        if r["event"] == "done":
            out.setdefault(r["run_id"], []).append(r["key"])
    return out


@pytest.fixture(scope="module")
def reference(client, tmp_path_factory):
    """CFG run once, uninterrupted, on the 2-worker cluster."""
    d = tmp_path_factory.mktemp("ref") / "store"
    tasks, cfg, seed = _sweep_args()
    run_sweep(tasks, d, cfg, seed=seed, client=client, progress=False)
    return d


def test_reference_run_is_complete(reference):
    st = Store.load(reference)
    s = st.status()
    assert (s["done"], s["total"], s["left"]) == (12, 12, 0)
    workers = {r["worker"] for r in st.runlog() if r["event"] == "done"}
    assert len(workers) == 2  # both workers took part
    merged = st.results("toy", merge="sample")
    assert merged.sizes["task"] == 2 and list(merged["count"].values) == [6 * 200, 6 * 300]


def test_status_command(reference, capsys):
    st = Store.load(reference)
    key = sorted(st.done_keys())[0]
    assert main(["status", str(reference)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{reference}: 12 of 12 tasks done, 0 left (root seed 11")
    assert out[1].split() == ["toy", "12", "done", "0", "left", "12", "total"]
    assert main(["status", "--json", str(reference)]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["kinds"]["toy"] == {"done": 12, "left": 0, "total": 12} and key.startswith("toy/")


def test_resume_skips_done_tasks(client, tmp_path, reference):
    tasks, cfg, seed = _sweep_args()
    d = tmp_path / "s"
    st = run_sweep(tasks, d, cfg, seed=seed, client=client, progress=False)
    gone = sorted(st.done_keys())[:3]
    for k in gone:
        st.task_path(k).unlink()
    st = run_sweep(tasks, d, cfg, seed=None, client=client, progress=False)  # seed=None: the store's
    runs = list(_runs(st).values())
    assert len(runs) == 2 and len(runs[0]) == 12 and sorted(runs[1]) == gone
    st = run_sweep(tasks, d, cfg, seed=seed, client=client, progress=False)
    assert len(_runs(st)) == 2  # nothing left to run: no new run
    assert _digests(d) == _digests(reference)


def test_one_and_two_workers_give_identical_files(tmp_path, reference):
    tasks, cfg, seed = _sweep_args()
    run_sweep(tasks, tmp_path / "one", cfg, seed=seed, n_workers=1, progress=False)
    assert _digests(tmp_path / "one") == _digests(reference)
    assert len(_digests(reference)) == 12


def test_different_configuration_is_refused(client, tmp_path):
    tasks, cfg, seed = _sweep_args()
    run_sweep(tasks[:2], tmp_path / "s", cfg, seed=seed, client=client, progress=False)
    with pytest.raises(ValueError, match="different configuration"):
        run_sweep(tasks[:2], tmp_path / "s", cfg, seed=seed + 1, client=client, progress=False)
    with pytest.raises(ValueError, match="different configuration"):
        run_sweep(tasks[:3], tmp_path / "s", cfg, seed=seed, client=client, progress=False)
    with pytest.raises(ValueError, match="occurs more than once"):
        run_sweep([tasks[0], tasks[0]], tmp_path / "t", cfg, seed=seed, client=client, progress=False)


def test_a_second_sweep_on_a_busy_store_is_refused(client, tmp_path):
    tasks, cfg, seed = _sweep_args()
    st = run_sweep(tasks[:1], tmp_path / "s", cfg, seed=seed, client=client, progress=False)
    with st.lock():  # as if another sweep were running on it
        with pytest.raises(ValueError, match="in use by another levyglass sweep .pid"):
            run_sweep(tasks[:1], tmp_path / "s", cfg, seed=seed, client=client, progress=False)
    run_sweep(tasks[:1], tmp_path / "s", cfg, seed=seed, client=client, progress=False)  # free again


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_within_seconds(tmp_path):
    tasks, cfg, seed = _sweep_args()
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="cannot reach the Dask scheduler"):
        run_sweep(tasks, tmp_path / "s", cfg, seed=seed, scheduler=f"tcp://127.0.0.1:{_free_port()}",
                  progress=False)
    assert time.monotonic() - t0 < 10
    for bad in ("localhost", "http://host", "tcp://", "tcp://host:99999", "ucx://host:8786",
                "tcp://host:8786/path"):
        with pytest.raises(ValueError, match="tcp://HOST:PORT or tls://HOST:PORT"):
            run_sweep(tasks, tmp_path / "t", cfg, seed=seed, scheduler=bad, progress=False)
    assert not (tmp_path / "t").exists()  # refused before any store is made


def test_cluster_options_are_checked_in_one_line(tmp_path, capsys):
    """--scheduler and the --tls-* files: a bad address, TLS files without tls://, some of
    them only, a missing one, tls:// without any: one line each, exit 2, no store made."""
    cfgfile = tmp_path / "c.json"
    cfgfile.write_text(json.dumps(CFG))
    pem = tmp_path / "x.pem"
    pem.write_text("not really a certificate\n")
    out = tmp_path / "s"
    cases = [
        (["--scheduler", "http://host"], "tcp://HOST:PORT or tls://HOST:PORT"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--tls-ca-file", str(pem), "--tls-cert", str(pem),
          "--tls-key", str(pem)], "need a tls:// --scheduler"),
        (["--scheduler", "tls://127.0.0.1:8786", "--tls-ca-file", str(pem)], "missing --tls-cert, --tls-key"),
        (["--scheduler", "tls://127.0.0.1:8786", "--tls-ca-file", str(pem), "--tls-cert", str(pem),
          "--tls-key", str(tmp_path / "none.key")], "--tls-key: .*none.key is not a readable file"),
        (["--scheduler", "tls://127.0.0.1:8786"], "give --tls-ca-file, --tls-cert and --tls-key"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers sizes the local cluster"),
    ]
    import re

    for args, match in cases:
        rc = main(["sweep", str(cfgfile), "--out", str(out), *args])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and re.search(match, err), (args, err)
        assert "Traceback" not in err
    assert not out.exists()


def test_cli_errors_are_one_line_exit_2(tmp_path, capsys):
    cfgfile = tmp_path / "c.json"
    cfgfile.write_text(json.dumps(CFG))
    rc = main(["-q", "sweep", str(cfgfile), "--out", str(tmp_path / "s"), "--scheduler",
               f"tcp://127.0.0.1:{_free_port()}"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("levyglass: error: cannot reach") and err.count("\n") == 1
    (tmp_path / "bad.json").write_text("{nope")
    assert main(["sweep", str(tmp_path / "bad.json"), "--out", str(tmp_path / "t")]) == 2
    assert main(["status", str(tmp_path / "nowhere")]) == 2
    assert "not a levyglass store" in capsys.readouterr().err


def test_failing_task_is_reported_and_retried(client, tmp_path):
    tasks = [toy_task(sample=0), Task("toy", "toy/broken", {"n": -1, "bins": 4, "sleep": 0.0, "spin": 0})]
    with pytest.raises(SweepError, match="1 of 2 task"):
        run_sweep(tasks, tmp_path / "s", {}, seed=1, client=client, progress=False)
    st = Store.load(tmp_path / "s")
    assert st.done_keys() == {tasks[0].key}
    assert any(r["event"] == "failed" and r["key"] == "toy/broken" for r in st.runlog())


def _wait(pred, timeout, what):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _env_with_tests() -> dict:
    """The environment with tests/ first on PYTHONPATH, for processes that run toy tasks."""
    tests = str(Path(__file__).resolve().parents[1])
    return dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH")) if p))


KILL_CFG = {"seed": 5, "groups": [{"kind": "toy", "fixed": {"n": 500, "sleep": 0.25}, "samples": 16}]}


def test_kill_9_loses_only_tasks_in_flight(client, tmp_path):
    cfgfile = tmp_path / "kill.json"
    cfgfile.write_text(json.dumps(KILL_CFG))
    d = tmp_path / "killed"
    # the CLI in a process of its own, with the toy kind registered (tests/ on its path)
    cli = "import sys, helpers.toy; from levyglass.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", cli, "-q", "sweep", str(cfgfile), "--out", str(d),
                             "--workers", "2"], start_new_session=True, env=_env_with_tests(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait(lambda: len(list((d / "tasks").glob("*.nc"))) >= 3 if (d / "tasks").is_dir() else False,
              60, "three results")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        try:  # the orphaned worker processes of its LocalCluster (they are ours)
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == -signal.SIGKILL
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no damaged file in the store
        st = Store.load(d)
        done = st.done_keys()
    assert 3 <= len(done) < 16, "kill landed too late to test anything"
    logged = {r["key"] for r in st.runlog() if r["event"] == "done"}
    assert logged <= done  # nothing that was reported finished was lost
    tasks, cfg, seed = _sweep_args(KILL_CFG)
    st = run_sweep(tasks, d, cfg, seed=seed, client=client, progress=False)  # the rerun completes
    assert len(st.done_keys()) == 16
    rerun = list(_runs(st).values())[-1]
    assert sorted(rerun) == sorted({t.key for t in tasks} - done)
    run_sweep(tasks, tmp_path / "whole", cfg, seed=seed, client=client, progress=False)
    assert _digests(d) == _digests(tmp_path / "whole")


def test_ctrl_c_ends_a_sweep_within_seconds(tmp_path):
    """SIGINT to the process group (what a terminal's Ctrl-C sends) while every worker is
    inside a task that will not return for a minute: the sweep ends in seconds, exit 130,
    with the finished results stored and no temporary file left."""
    cfg = {"seed": 3, "groups": [{"kind": "toy", "grid": {"n": [100]}, "fixed": {"sleep": 60.0},
                                  "samples": 4, "batches": 1}]}
    cfgfile = tmp_path / "long.json"
    cfgfile.write_text(json.dumps(cfg))
    d = tmp_path / "s"
    cli = "import sys, helpers.toy; from levyglass.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", cli, "-q", "sweep", str(cfgfile), "--out", str(d),
                             "--workers", "2"], start_new_session=True, env=_env_with_tests(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        # the workers are up once the run log says so; two seconds later they are in the tasks
        _wait(lambda: (d / "runlog.jsonl").is_file() and '"connected"' in (d / "runlog.jsonl").read_text(),
              120, "the workers to start")
        time.sleep(2.0)
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(30)
        took = time.monotonic() - t0
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    err = proc.stderr.read().decode()
    assert proc.returncode == 130, err
    assert took < 10, f"Ctrl-C took {took:.1f} s"
    assert "Traceback" not in err
    assert not [f for f in (d / "tasks").iterdir() if f.name.startswith(".")]


def test_separate_scheduler_and_two_worker_processes(tmp_path, reference):
    """A real `dask scheduler` and two `dask worker` processes on 127.0.0.1, via --scheduler."""
    bindir = Path(sys.executable).parent
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=_env_with_tests(),  # it unpickles the toy tasks
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen([str(bindir / "dask"), "worker", addr, "--nthreads", "1",
                                           "--no-nanny", "--no-dashboard", "--name", f"w{i}"],
                                          env=_env_with_tests(),  # they import helpers.toy
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with distributed.Client(addr, timeout=30) as c:  # wait for both, so that both take tasks
            c.wait_for_workers(2, timeout=60)
        cfgfile = tmp_path / "c.json"
        cfgfile.write_text(json.dumps(CFG))
        rc = main(["-q", "sweep", str(cfgfile), "--out", str(tmp_path / "s"), "--scheduler", addr])
        assert rc == 0
    finally:  # workers first, then the scheduler; each by its own pid
        for group in (procs[1:], procs[:1]):
            for p in group:
                p.terminate()
            for p in group:
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(5)
    st = Store.load(tmp_path / "s")
    assert len({r["worker"] for r in st.runlog() if r["event"] == "done"}) == 2
    assert _digests(tmp_path / "s") == _digests(reference)


PACK = {"alpha": 1.0, "r_max": 5.0, "strategy": "trials", "attempts": 1000}


def test_transmit_sweep_matches_the_direct_api(client, tmp_path):
    """Transmit tasks on workers give exactly what levyglass.pack + levyglass.transmit give
    here with the same seeds; batches of one sample share one packing, built on the worker."""
    import levyglass
    from levyglass.experiments.tasks import as_transport, geometry_task, resolve_params, transmit_task
    from levyglass.rng import derive_seed

    tasks = [transmit_task(PACK, mfp=1.0, n_rays=400, sample=s, batch=b) for s in range(2) for b in range(2)]
    tasks += [geometry_task(PACK, sample=s) for s in range(2)]
    st = run_sweep(tasks, tmp_path / "s", {"test": "transmit"}, seed=3, client=client, progress=False)
    merged = st.results("transmit", merge="batch")
    geo = st.results("geometry")
    assert merged.sizes["task"] == 2 and list(merged["n_rays"].values) == [800, 800]
    for i, s in enumerate(merged["sample"].values):
        ts = [t for t in tasks if t.kind == "transmit" and t.params["sample"] == s]
        pseed = resolve_params(ts[0], 3)["packing_seed"]
        packing = levyglass.pack(**PACK, seed=pseed)
        direct = [levyglass.transmit(packing, 400, mfp=1.0, seed=derive_seed(3, t.key), workers=1, key=t.key)
                  for t in ts]
        ref = direct[0].merge(direct[1])
        got = as_transport(merged.isel(task=i).drop_vars(["task"], errors="ignore"), "transmit", mfp=1.0)
        assert (got.transmitted, got.reflected, got.scatterings) == (ref.transmitted, ref.reflected, ref.scatterings)
        assert np.array_equal(got.time_hist_transmitted, ref.time_hist_transmitted)
        assert got.step_sum == ref.step_sum
        g = geo.where(geo["sample"] == s, drop=True)
        assert int(g["n"].item()) == packing.n and float(g["filling_fraction"].item()) == packing.filling_fraction
    built = [e["packing_built"] for e in st.runlog() if e["event"] == "done" and "packing_built" in e]
    # one packing per sample, preferred on one worker; the geometry task and the batches of a
    # sample share it (work stealing may rarely move one to the other worker, which packs again)
    assert len(built) == 6 and 2 <= sum(built) < 6


def test_tasks_of_one_packing_prefer_one_worker():
    from levyglass.experiments.sweep import _preferred_workers
    from levyglass.experiments.tasks import geometry_task, transmit_task

    ts = [transmit_task(PACK, mfp=m, n_rays=10, sample=s, batch=b) for s in range(3) for b in range(2)
          for m in (1.0, 2.0)] + [geometry_task(PACK, sample=1), toy_task(sample=0)]
    w = _preferred_workers(ts, ["a", "b"])
    by_sample = {}
    for t, x in zip(ts, w):
        if "pack" in t.params:
            by_sample.setdefault(t.params["sample"], set()).add(x)
    assert by_sample == {0: {"a"}, 1: {"b"}, 2: {"a"}}
    assert w[-1] is None and _preferred_workers(ts, ["a"]) == [None] * len(ts)


def test_local_cluster_polls_less():
    """The LocalCluster run_sweep starts has Dask's profiler off and its polls slowed down
    (they cost a tenth of a core on 2 cores); the workers keep the settings."""
    import dask

    from levyglass.experiments.sweep import LOCAL_CLUSTER_CONFIG, local_cluster

    def settings():
        import dask

        return {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG}

    assert dask.config.get("distributed.worker.profile.enabled") is True  # the default, untouched here
    with local_cluster(1) as cluster, distributed.Client(cluster) as c:
        assert list(c.run(settings).values()) == [LOCAL_CLUSTER_CONFIG]
        assert c.scheduler_info()["workers"] and all(
            w["nthreads"] == 1 for w in c.scheduler_info()["workers"].values())
        # only this machine can reach it, and there is no dashboard
        assert c.scheduler.address.startswith("tcp://127.0.0.1:")
        assert all(a.startswith("tcp://127.0.0.1:") for a in c.scheduler_info()["workers"])
        assert cluster.dashboard_link is None or "dashboard" not in str(cluster.dashboard_link)
        host, port = c.run_on_scheduler(lambda dask_scheduler: (dask_scheduler.http_server.address,
                                                                 dask_scheduler.http_server.port))
        assert host == "127.0.0.1" and port != 8787
        assert _get(f"http://127.0.0.1:{port}/status") == 404  # the dashboard's page is not served
    assert dask.config.get("distributed.worker.profile.enabled") is True


def _get(url):
    import urllib.error
    import urllib.request

    try:
        return urllib.request.urlopen(url, timeout=5).status
    except urllib.error.HTTPError as e:
        return e.code


def test_geometry_series_packs_what_a_sweep_packs():
    """One seed derivation: ``levyglass geometry`` (geometry_series) and a sweep's geometry
    task with the same root seed, parameters and sample build the same packing."""
    import levyglass
    from levyglass.commands.geometry import geometry_series
    from levyglass.experiments.tasks import geometry_task, packing_key, resolve_params

    ds, packs = geometry_series(1.0, [6.0, 8.0], samples=2, seed=11, rs=4.0, fill=None)
    keys = json.loads(ds.attrs["packing_keys"])
    assert keys[3] == packing_key({"alpha": 1.0, "r_max": 8, "rs": 4}, 1)
    for (rm, j), p in zip([(6, 0), (6, 1), (8, 0), (8, 1)], packs):
        params = resolve_params(geometry_task({"alpha": 1.0, "r_max": rm, "rs": 4.0}, sample=j), 11)
        q = levyglass.pack(**params["pack"], seed=params["packing_seed"])
        assert p.seed == q.seed
        np.testing.assert_array_equal(p.x, q.x)
        np.testing.assert_array_equal(p.r, q.r)
    assert packs[0].seed != packs[1].seed
