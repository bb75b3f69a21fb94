"""numba's on-disk cache of the package's kernels, kept in step with the sources.

Why this module exists: numba keys each cached kernel on its own source file only
(numba/numba#8396): a kernel whose callee, or a constant it reads, lives in another file
that changed is loaded from the cache with the old code compiled in.  The placement
kernel spans a dozen files, so an edit or an upgrade could run stale machine code,
silently.  :func:`refresh` (called on ``import levyglass``) hashes the package's sources;
when the hash differs from the one recorded at the last refresh, it removes the package's
cache files before any kernel is loaded, and records the new hash.  In the common case
(nothing changed) it reads the sources and one small file, without importing numba.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

from ._files import atomic_write

_PKG = Path(__file__).resolve().parent


def _sources(pkg: Path):
    return sorted(p for p in pkg.rglob("*.py") if "__pycache__" not in p.parts)


def _digest(files) -> str:
    h = hashlib.sha256()
    for p in files:
        h.update(str(p).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()


def _stamp_path(pkg: Path) -> Path:
    """Where the hash is recorded: beside numba's caches for this package (NUMBA_CACHE_DIR
    when set, else the package's own ``__pycache__`` if writable, else the user's cache)."""
    key = hashlib.sha1(str(pkg).encode()).hexdigest()[:12]
    name = f"levyglass-sources-{key}.sha256"
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env) / name
    own = pkg / "__pycache__"
    if os.access(own if own.is_dir() else pkg, os.W_OK):
        return own / name
    return Path(os.path.expanduser("~")) / ".cache" / "levyglass" / name


def _cache_dirs(files):
    """numba's cache folder for each source folder (numba's own locators, as it picks)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")  # numba < 0.59

    def probe():  # a function to locate caches with (locators read its first line)
        pass

    out = {}
    for p in files:
        if p.parent in out:
            continue
        for cls in impl._locator_classes:
            loc = cls.from_function(probe, str(p))
            if loc is not None:
                out[p.parent] = Path(loc.get_cache_path())
                break
    return out


def refresh(pkg: Path = _PKG) -> list[Path]:
    """Remove the cached kernels of package folder ``pkg`` if its sources changed since the
    last call (or none was recorded); returns the files removed."""
    files = _sources(pkg)
    want = _digest(files)
    stamp = _stamp_path(pkg)
    try:
        if stamp.read_text().strip() == want:
            return []
    except OSError:
        pass
    removed = []
    stems = {}
    for p in files:  # numba names a cache file after the module's last name
        stems.setdefault(p.parent, set()).add(p.parent.name if p.stem == "__init__" else p.stem)
    for folder, cache in _cache_dirs(files).items():
        if not cache.is_dir():
            continue
        for f in cache.iterdir():
            if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in stems[folder]:
                try:
                    f.unlink()
                    removed.append(f)
                except FileNotFoundError:  # another process removed it first
                    pass
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(stamp, want + "\n")
    except OSError:  # a read-only place: refresh again next time
        pass
    return removed


#: About how long compiling every kernel takes on a 2-core machine (minutes).
COMPILE_MINUTES = 3


_announcer = None


def announce_compiles(stream=None) -> None:
    """Say in one line on ``stream`` (stderr) when the process first compiles a kernel.

    A numba listener on its compile event: nothing is said when every kernel loads from
    the on-disk cache, or when a command stops on bad input before any kernel runs."""
    global _announcer
    if _announcer is not None:
        return
    from numba.core import event

    class _Announce(event.Listener):
        said = False

        def on_start(self, ev):
            if not self.said:
                self.said = True
                print("levyglass: compiling the numba kernels this call needs (once, then cached: "
                      f"seconds to a minute each, about {COMPILE_MINUTES} min for all of them; `make` "
                      "set-up or `python -m levyglass._warmup` compiles them ahead)",
                      file=stream or sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    _announcer = _Announce()
    event.register("numba:compile", _announcer)
