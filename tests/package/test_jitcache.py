"""The guard against stale numba caches (levyglass._jitcache): a source edit anywhere in a
package removes its cached kernels once, and nothing else."""

import os
import subprocess
import sys

from levyglass import _jitcache

_MOD = """
from numba import njit

SCALE = {scale}


@njit(cache=True)
def f(x):
    return SCALE * x
"""


def _compile(pkg, env):
    out = subprocess.run([sys.executable, "-c", "import mod; print(mod.f(2.0))"], cwd=pkg,
                         env=env, capture_output=True, text=True, check=True)
    return float(out.stdout)


def test_refresh_removes_caches_once_per_change(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "mod.py").write_text(_MOD.format(scale=3.0))
    (pkg / "other.py").write_text("X = 1\n")
    assert _compile(pkg, env) == 6.0
    cache = pkg / "__pycache__"
    cached = sorted(p.name for p in cache.iterdir() if p.suffix in (".nbi", ".nbc"))
    assert cached and all(n.startswith("mod.f-") for n in cached)
    foreign = cache / "notours.g-1.py311.nbi"  # a cache file of no module of the package
    foreign.write_bytes(b"")
    # no hash recorded yet (caches from before the guard): removed
    removed = _jitcache.refresh(pkg)
    assert sorted(p.name for p in removed) == cached
    assert foreign.exists()
    assert _jitcache.refresh(pkg) == []  # nothing changed since
    assert _compile(pkg, env) == 6.0
    assert _jitcache.refresh(pkg) == []  # compiling changes no source
    # an edit to any file of the package (here one the kernel does not even read) clears it
    (pkg / "other.py").write_text("X = 2\n")
    assert [p.name.startswith("mod.f-") for p in _jitcache.refresh(pkg)] == [True] * len(cached)
    (pkg / "mod.py").write_text(_MOD.format(scale=5.0))
    _jitcache.refresh(pkg)
    assert _compile(pkg, env) == 10.0
