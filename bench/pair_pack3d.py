"""Old code against new for 3D packings (``pack(..., dim=3)``), runs interleaved one at a time.

Why this script exists: the 3D kernel uses every core (its bitmap rebuilds and the overlap
tests of a batch of trials), so two versions cannot share the machine one core each as
``bench/pair_pack.py`` has them do for 2D. Here they take turns, old then new, for
``--pairs`` rounds, each run a fresh process on an otherwise quiet machine; the figure is the
median of the rounds' ratios new / old (wall time, and CPU time beside it). OLD and NEW are
source trees (``src`` folders), for example a ``git worktree`` of the old commit:

    git worktree add /tmp/old 4f0a97e
    python bench/pair_pack3d.py /tmp/old/src src --r-max 30 --pairs 3

Each run packs the slab α, R_S = 6, aspect 2, seed 1 under the paper's rule (10⁴ trials a
sphere); a warm-up compiles both versions first, each into its own numba cache. The packings
of both versions are checked to be the same (centres and radii hashed).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

_CHILD = r"""
import hashlib, json, resource, sys, time
import numpy as np
from levyglass.geometry.packing import pack
a, rm = float(sys.argv[1]), float(sys.argv[2])
t = time.perf_counter()
c0 = resource.getrusage(resource.RUSAGE_SELF)
p = pack(a, rm, dim=3, rs=6.0, aspect=2.0, seed=1)
wall = time.perf_counter() - t
c1 = resource.getrusage(resource.RUSAGE_SELF)
h = hashlib.sha256(np.ascontiguousarray(p.centers).tobytes() + p.r.tobytes()).hexdigest()[:16]
print(json.dumps(dict(wall_s=round(wall, 2), kernel_s=round(p.stats["seconds"], 2),
                      cpu_s=round(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime, 2),
                      placed=p.stats["placed"], drawn=p.stats["drawn"], digest=h,
                      peak_rss_gb=round(c1.ru_maxrss / 1e6, 2))))
"""


def _run(src, cache, alpha, r_max):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src), NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", _CHILD, str(alpha), str(r_max)], env=env,
                         stdout=subprocess.PIPE, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=30.0)
    ap.add_argument("--pairs", type=int, default=3)
    a = ap.parse_args(argv)
    caches = [tempfile.mkdtemp(prefix="levyglass-pair3d-") for _ in range(2)]
    for src, cache in zip((a.old, a.new), caches):  # compile each version
        _run(src, cache, a.alpha, 3.0)
    ratios, cpu = [], []
    for i in range(a.pairs):
        old = _run(a.old, caches[0], a.alpha, a.r_max)
        new = _run(a.new, caches[1], a.alpha, a.r_max)
        if old["digest"] != new["digest"]:
            print(json.dumps(dict(pair=i, warning="the two versions give different packings")),
                  flush=True)
        ratios.append(new["wall_s"] / old["wall_s"])
        cpu.append(new["cpu_s"] / old["cpu_s"])
        print(json.dumps(dict(pair=i, old=old, new=new, wall_new_over_old=round(ratios[-1], 3))),
              flush=True)
    print(json.dumps(dict(alpha=a.alpha, r_max=a.r_max, pairs=a.pairs,
                          median_wall_new_over_old=round(statistics.median(ratios), 3),
                          median_cpu_new_over_old=round(statistics.median(cpu), 3))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
