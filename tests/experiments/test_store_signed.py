"""Keyed checksums of a store's result files: a file the run did not write is not done."""

from __future__ import annotations

import os
import shutil
import stat

import pytest

from levyglass.experiments.store import KEY_FILE, SIG_SUFFIX, Store
from levyglass.experiments.tasks import execute, resolve_params
from levyglass.rng import derive_seed

from helpers.toy import toy_task


def _fill(store, tasks, root=7):
    for t in tasks:
        s = derive_seed(root, t.key)
        ds, _ = execute(t.kind, t.key, resolve_params(t, root), s)
        store.write(t, ds, seed=s)


@pytest.fixture
def tasks():
    return [toy_task(sample=s, batch=0) for s in range(4)]


def test_a_new_store_has_a_private_key_and_signs_its_files(tmp_path, tasks):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    key = tmp_path / "s" / KEY_FILE
    assert key.is_file() and stat.S_IMODE(key.stat().st_mode) == 0o600
    _fill(st, tasks[:2])
    f = st.task_path(tasks[0].key)
    assert f.with_name(f.name + SIG_SUFFIX).is_file()
    assert st.done_keys() == {t.key for t in tasks[:2]}


def test_a_planted_copied_or_edited_file_is_not_done(tmp_path, tasks):
    a = Store.open(tmp_path / "a", {"seed": 7}, tasks=tasks)
    b = Store.open(tmp_path / "b", {"seed": 7}, tasks=tasks)  # same config, its own key
    _fill(a, tasks[:3])
    _fill(b, tasks[3:])
    # a file and its signature copied from another store with the same configuration
    src = b.task_path(tasks[3].key)
    shutil.copy(src, a.task_path(tasks[3].key))
    shutil.copy(src.with_name(src.name + SIG_SUFFIX), a.task_path(tasks[3].key).with_name(src.name + SIG_SUFFIX))
    # a signature removed, and a file edited in place after it was signed
    f1 = a.task_path(tasks[1].key)
    os.unlink(f1.with_name(f1.name + SIG_SUFFIX))
    f2 = a.task_path(tasks[2].key)
    data = bytearray(f2.read_bytes())
    data[-1] ^= 1
    f2.write_bytes(bytes(data))
    with pytest.warns(RuntimeWarning, match="not signed with this store's key"):
        done = Store.open(tmp_path / "a", {"seed": 7}, tasks=tasks).done_keys()
    assert done == {tasks[0].key}


def test_a_store_without_a_key_is_adopted_once_by_a_writer(tmp_path, tasks):
    st = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    _fill(st, tasks[:2])
    # what a store made before keyed checksums looks like
    os.unlink(tmp_path / "s" / KEY_FILE)
    for t in tasks[:2]:
        f = st.task_path(t.key)
        os.unlink(f.with_name(f.name + SIG_SUFFIX))
    assert Store.load(tmp_path / "s").done_keys() == {t.key for t in tasks[:2]}  # read as it is
    assert not (tmp_path / "s" / KEY_FILE).exists()
    again = Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)  # a run: makes the key, signs
    assert (tmp_path / "s" / KEY_FILE).is_file()
    assert again.done_keys() == {t.key for t in tasks[:2]}
    f = again.task_path(tasks[0].key)
    assert f.with_name(f.name + SIG_SUFFIX).is_file()


def test_a_damaged_key_is_refused(tmp_path, tasks):
    Store.open(tmp_path / "s", {"seed": 7}, tasks=tasks)
    (tmp_path / "s" / KEY_FILE).write_text("not hex\n")
    with pytest.raises(ValueError, match=r"\.key: the store's key is unreadable"):
        Store.load(tmp_path / "s")
