"""levyglass._files: the one atomic write (temporary file, fsync, rename) every writer uses."""

import os
import re
from pathlib import Path

import pytest

import levyglass as lg
from levyglass._files import TMP_MARK, atomic_path, atomic_write, os_reason

SRC = Path(lg.__file__).parent


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    assert atomic_write(p, "new ü") == p
    assert p.read_text(encoding="utf-8") == "new ü"
    atomic_write(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]


def test_failed_block_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError, match="half way"), atomic_path(p) as tmp:
        assert TMP_MARK in tmp.name and tmp.parent == tmp_path
        tmp.write_text("partial")
        raise RuntimeError("half way")
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]


def test_failed_rename_keeps_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "a.txt"
    p.write_text("old")

    def boom(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write(p, "new")
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]


def test_os_reason_is_short():
    assert os_reason(OSError(13, "Permission denied: very long h5py text")) == os.strerror(13)
    assert os_reason(OSError("Unable to create file (No space left on device)")) == os.strerror(28)
    assert os_reason(OSError("")) == "OSError"


def test_no_other_rename_in_the_package():
    """Every file levyglass writes goes through _files (one way to write atomically)."""
    offenders = []
    for f in SRC.rglob("*.py"):
        if f.name == "_files.py":
            continue
        text = f.read_text(encoding="utf-8")
        # a rename, a hand-made temporary name, or a netCDF written straight to its name
        # (examples in docstrings and in-memory netCDF aside)
        if re.search(r"^(?!\s*>>>).*(\bos\.replace\(|\.tmp-\{|\.to_netcdf\((?!tmp\b|\w+=))",
                     text, re.M):
            offenders.append(str(f.relative_to(SRC)))
    assert offenders == []
