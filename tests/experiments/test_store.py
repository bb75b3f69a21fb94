"""The results store and the task keys and seeds (no Dask here; see test_sweep.py)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from levyglass.experiments.store import Store, config_hash, safe_name
from levyglass.experiments.tasks import (
    Task, execute, packing_key, resolve_params, tasks_from_config, transmit_task,
)
from levyglass.rng import derive_seed

from helpers.toy import toy_task

TESTS = Path(__file__).resolve().parents[1]


def _sha(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def _fill(store, tasks, root=7):
    for t in tasks:
        s = derive_seed(root, t.key)
        ds, _ = execute(t.kind, t.key, resolve_params(t, root), s)
        store.write(t, ds, seed=s)


@pytest.fixture
def tasks():
    return [toy_task(sample=s, batch=b) for s in range(3) for b in range(2)]


# ---------------------------------------------------------------------------- keys and seeds
def test_seed_is_pinned_by_root_and_key():
    # a pinned value: changing how seeds are derived would silently change every result
    assert derive_seed(7, "toy/n=1000/bins=8/sample=0/batch=0") == 2741979963281167
    assert derive_seed(7, "a") != derive_seed(7, "b")
    assert derive_seed(7, "a") != derive_seed(8, "a")
    ss = np.random.SeedSequence(7, spawn_key=__import__("levyglass.rng", fromlist=["x"]).key_to_ints("a"))
    # the top 53 bits: every recorded seed stays exact in JSON, spreadsheets and netCDF
    assert derive_seed(7, "a") == int(ss.generate_state(1, dtype=np.uint64)[0]) >> 11 < 2**53


def test_keys_are_readable_and_whole_floats_normalised():
    a = transmit_task({"alpha": 1.0, "r_max": 50}, mfp=1, n_rays=1000, sample=3, batch=0)
    b = transmit_task({"alpha": 1, "r_max": 50.0}, mfp=1.0, n_rays=1000, sample=3, batch=0)
    assert a.key == "transmit/alpha=1/r_max=50/mfp=1/n_rays=1000/sample=3/batch=0"
    assert a.key == b.key


def test_batches_of_one_sample_share_the_packing_seed():
    pk = {"alpha": 1.0, "r_max": 20}
    t0 = transmit_task(pk, mfp=1, n_rays=10, sample=0, batch=0)
    t1 = transmit_task(pk, mfp=2, n_rays=10, sample=0, batch=1)
    t2 = transmit_task(pk, mfp=1, n_rays=10, sample=1, batch=0)
    s0, s1, s2 = (resolve_params(t, 5)["packing_seed"] for t in (t0, t1, t2))
    assert s0 == s1 != s2
    assert packing_key(pk, 0) == "packing/alpha=1/r_max=20/sample=0"
    assert derive_seed(5, t0.key) != derive_seed(5, t1.key)


def test_config_expansion_and_refusals():
    cfg = {"groups": [{"kind": "transmit", "grid": {"alpha": [0.5, 1.0], "r_max": [10, 20]},
                       "fixed": {"mfp": 1.0, "n_rays": 100}, "samples": 2, "batches": 3},
                      {"kind": "geometry", "grid": {"alpha": [1.0]}, "fixed": {"r_max": 10}, "samples": 2}]}
    ts = tasks_from_config(cfg)
    assert len(ts) == 2 * 2 * 2 * 3 + 2
    assert len({t.key for t in ts}) == len(ts)
    with pytest.raises(ValueError, match="unknown kind"):
        tasks_from_config({"groups": [{"kind": "nope"}]})
    with pytest.raises(ValueError, match="occurs twice"):
        tasks_from_config({"groups": [{"kind": "toy"}, {"kind": "toy"}]})
    with pytest.raises(ValueError, match="packing parameters only"):
        tasks_from_config({"groups": [{"kind": "geometry", "fixed": {"alpha": 1, "r_max": 5, "mfp": 1}}]})
    with pytest.raises(ValueError, match="unknown packing parameter"):
        transmit_task({"alpha": 1, "r_max": 5, "bogus": 1}, mfp=1, n_rays=1, sample=0)
    with pytest.raises(ValueError, match="unknown option"):
        tasks_from_config({"groups": [{"kind": "transmit", "fixed": {"alpha": 1, "r_max": 5, "mfp": 1,
                                                                       "n_rays": 1, "bogus": 2}}]})
    with pytest.raises(ValueError, match="unknown task kind"):
        Task("nope", "k", {})


def test_safe_names_are_distinct_and_short():
    keys = ["a/b", "a+b", "a%2Bb", "a_b", "a b", ".a", "x" * 400, "x" * 399 + "y"]
    names = [safe_name(k) for k in keys]
    assert len(set(names)) == len(names)
    assert all(len(n) <= 180 and "/" not in n and not n.startswith(".") for n in names)
    assert safe_name("transmit/alpha=1/r_max=50/sample=3") == "transmit+alpha=1+r_max=50+sample=3"


# ---------------------------------------------------------------------------- opening
def test_create_reopen_and_refuse(tmp_path, tasks):
    d = tmp_path / "s"
    st = Store.open(d, {"seed": 7, "a": 1}, tasks=tasks)
    meta = json.loads((d / "config.json").read_text())
    assert meta["config_hash"] == config_hash({"seed": 7, "a": 1}) and meta["config"]["seed"] == 7
    assert "levyglass_version" in meta
    _fill(st, tasks[:2])
    again = Store.open(d, {"a": 1, "seed": 7})  # key order does not matter
    assert again.done_keys() == {tasks[0].key, tasks[1].key}
    with pytest.raises(ValueError, match="holds a store made by a different configuration"):
        Store.open(d, {"seed": 8, "a": 1})
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a levyglass store"):
        Store.open(foreign, {"seed": 7})
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        Store.open(tmp_path / "file", {"seed": 7})
    with pytest.raises(ValueError, match="not a levyglass store"):
        Store.load(foreign)


# ---------------------------------------------------------------------------- writing
def test_atomic_write_leaves_nothing_on_failure(tmp_path, tasks, monkeypatch):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    t = tasks[0]
    ds, _ = execute(t.kind, t.key, t.params, 1)

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        st.write(t, ds, seed=1)
    monkeypatch.undo()
    assert list((tmp_path / "s" / "tasks").iterdir()) == []
    assert st.done_keys() == set()
    st.write(t, ds, seed=1)
    assert st.done_keys() == {t.key}


def test_task_file_attrs_and_roundtrip(tmp_path, tasks):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    _fill(st, tasks[:1])
    back = st.read(tasks[0].key)
    ref, _ = execute("toy", tasks[0].key, tasks[0].params, derive_seed(7, tasks[0].key))
    xr.testing.assert_identical(back.drop_attrs() if hasattr(back, "drop_attrs") else back, ref)
    assert back.attrs["key"] == tasks[0].key and back.attrs["kind"] == "toy"
    assert back.attrs["params"] == tasks[0].params
    assert back.attrs["seed"] == derive_seed(7, tasks[0].key) and back.attrs["format_version"] == 1
    assert back["count"].dtype == np.int64 and back["sum"].dtype == np.float64


def test_damaged_file_is_not_done_and_warns(tmp_path, tasks):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    _fill(st, tasks[:3])
    f = st.task_path(tasks[1].key)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])  # what a torn write would leave
    (f.parent / f".{f.name}.tmp-999999999").write_bytes(b"partial")  # leftover of a dead run
    with pytest.warns(RuntimeWarning, match="damaged task file"):
        done = st.done_keys()
    assert done == {tasks[0].key, tasks[2].key}
    assert not (f.parent / f".{f.name}.tmp-999999999").exists()
    _fill(st, [tasks[1]])  # rerun replaces it
    assert f.read_bytes() == data


def test_files_are_bit_identical_across_processes_and_time(tmp_path, tasks):
    """No timestamps in result files: a second process writing later gives the same bytes."""
    a = Store.open(tmp_path / "a", {"seed": 7}, tasks=tasks)
    _fill(a, tasks[:1])
    time.sleep(1.1)  # HDF5 object timestamps have one-second resolution
    code = ("import sys; sys.path.insert(0, sys.argv[2]); from levyglass.experiments.store import Store; "
            "from levyglass.experiments.tasks import *; from levyglass.rng import derive_seed; "
            "from helpers.toy import toy_task; "
            "ts=[toy_task(sample=s, batch=b) for s in range(3) for b in range(2)]; "
            "st=Store.open(sys.argv[1], {'seed': 7}, tasks=ts); t=ts[0]; s=derive_seed(7, t.key); "
            "st.write(t, execute(t.kind, t.key, t.params, s)[0], seed=s)")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "b"), str(TESTS)], check=True)
    assert _sha(a.task_path(tasks[0].key)) == _sha(tmp_path / "b" / "tasks" / a.task_path(tasks[0].key).name)


# ---------------------------------------------------------------------------- summaries
def test_status_and_merged_results(tmp_path, tasks):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    _fill(st, tasks[:4])
    s = st.status()
    assert (s["done"], s["total"], s["left"]) == (4, 6, 2)
    assert s["kinds"] == {"toy": {"done": 4, "total": 6, "left": 2}}
    cat = st.results("toy")
    assert cat.sizes["task"] == 4 and list(cat["sample"].values) == [0, 0, 1, 1]
    merged = st.results("toy", merge="batch")
    assert merged.sizes["task"] == 2
    for i, s_ in enumerate(merged["sample"].values):
        part = cat.where(cat["sample"] == s_, drop=True)
        assert merged["count"][i] == part["count"].sum()
        assert np.array_equal(merged["hist"][i].values, part["hist"].sum("task").values.astype(np.int64))
        assert merged["hist"].dtype == np.int64
        assert merged["sum"][i].item() == part["sum"].values[0] + part["sum"].values[1]
    assert st.results()["toy"].sizes["task"] == 4
    with pytest.raises(ValueError, match="no finished"):
        st.results("geometry")


def test_merging_refuses_different_bins(tmp_path):
    ts = [toy_task(sample=0, bins=4), toy_task(sample=1, bins=4), toy_task(sample=0, bins=5)]
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=ts)
    _fill(st, ts)
    four = st.results("toy", merge="sample", where={"bins": 4})
    assert four.sizes["task"] == 1 and four["count"].item() == 2 * 1000 and four["n_tasks"].item() == 2
    with pytest.raises(ValueError, match="cannot be concatenated"):
        st.results("toy")  # bins 4 and 5 side by side


def test_merge_takes_edges_equal_to_the_last_bits_and_refuses_other_bins():
    """Task files written on another machine may hold bin edges that differ in the last
    bit (numpy's SIMD powers): the same bins, so they merge; different bins do not."""
    from levyglass.experiments.store import _add

    edges = np.logspace(-2, 10, 13)

    def ds(e, h):
        return xr.Dataset({"hist": ("t", np.asarray(h))}, coords={"t_edges": ("t_bin", e)})

    a = ds(edges, [1] * 13)
    b = ds(edges * (1 + 2.2e-16), [2] * 13)
    s = _add(a, b, "two tasks")
    assert s["hist"].values.tolist() == [3] * 13
    assert np.array_equal(s["t_edges"].values, edges)
    with pytest.raises(ValueError, match="different coordinate 't_edges'"):
        _add(a, ds(edges * 1.001, [2] * 13), "two tasks")
