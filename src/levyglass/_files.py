"""Writing files so that a file at its final name is always complete.

Why this module exists: packings, task results, collected stores, series and reports are
all written the same way -- into a temporary file beside the target, flushed to disk, then
renamed over the target (``os.replace`` is atomic on POSIX), and the directory synced -- so
a killed run or a full disk never leaves a half-written file under a real name.  This is
the one implementation; :func:`os_reason` turns the ``OSError`` of a failed write into the
short reason the error messages quote.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "fsync_dir", "os_reason", "not_replaceable", "temporary_name",
           "TMP_MARK"]

#: What the temporary files' names contain (``.<name>.tmp-<pid>``): a store removes the
#: ones whose process is gone.
TMP_MARK = ".tmp-"


def os_reason(e: OSError) -> str:
    """A short reason for an OSError, from its errno (h5py's texts are long and raw)."""
    code = getattr(e, "errno", None)
    if code is None:
        text = str(e)
        for c, word in ((errno.ENOSPC, "No space left"), (errno.EACCES, "Permission denied"),
                        (errno.ENOENT, "No such file"), (errno.EROFS, "Read-only")):
            if word.lower() in text.lower():
                code = c
                break
    if code is not None:
        return os.strerror(code)
    return str(e).splitlines()[0][:200] if str(e) else type(e).__name__


def fsync_dir(path: Path) -> None:
    """Flush a directory's entries to disk (where the platform has directory fds)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


#: The longest file name (bytes) this module makes for a temporary file; longer final
#: names get a short hashed temporary name instead, so the temporary name never fails
#: where the final one would not.
_MAX_TMP_NAME = 240


def not_replaceable(path) -> str | None:
    """Why ``path`` must not be replaced by a written file, or None: it exists and is not a
    regular file (a directory, device, FIFO, socket, or a symbolic link, which a rename
    would replace by a file)."""
    import stat

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if stat.S_ISLNK(st.st_mode):
        return "is a symbolic link (give the file it points to)"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "not a regular file")
        return f"is {kind}, not a regular file"
    return None


def temporary_name(path: Path) -> Path:
    """The temporary file beside ``path`` (``.<name>.tmp-<pid>``, or a short hashed name
    when that would be too long)."""
    name = f".{path.name}{TMP_MARK}{os.getpid()}"
    if len(name.encode("utf-8", "surrogateescape")) > _MAX_TMP_NAME:
        import hashlib

        h = hashlib.sha256(path.name.encode("utf-8", "surrogateescape")).hexdigest()[:16]
        name = f".{h}{TMP_MARK}{os.getpid()}"
    return path.with_name(name)


@contextmanager
def atomic_path(path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write into; when the block ends without an
    error the file is synced to disk and renamed over ``path``, otherwise removed.  An
    existing ``path`` that is not a regular file (:func:`not_replaceable`) is never
    replaced: ``ValueError``.

    ``OSError`` passes through (callers say which file and why, with :func:`os_reason`)::

        with atomic_path(out) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    """
    path = Path(path)
    why = not_replaceable(path)
    if why:
        raise ValueError(f"{path}: {why}; levyglass writes only regular files")
    tmp = temporary_name(path)
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        why = not_replaceable(path)  # made meanwhile
        if why:
            raise ValueError(f"{path}: {why}; levyglass writes only regular files")
        os.replace(tmp, path)
        fsync_dir(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write(path, data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` through :func:`atomic_path`."""
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(raw)
    return path
