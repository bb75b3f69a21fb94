"""Old code against new, run at the same time, one per core (issue: Lévy packings).

Why this script exists: this 2-core VM's speed drifts by up to 2x over minutes and a single
run by +-20 %, so runs of two versions one after the other compare host states as much as
code.  Here both versions pack the same case at once, each in its own process (one per core,
each with its own numba cache), for ``--pairs`` rounds; the figure is the median of the
rounds' ratios new / old.  OLD and NEW are source trees (``src`` folders), for example a
``git worktree`` of the old commit:

    git worktree add /tmp/old d28710d
    python bench/pair_pack.py /tmp/old/src src --alpha 1.0 --r-max 200 --pairs 3

Each run is ``place_radii`` on the radii of the slab case (L_x = 6 r_max, L_y = 4 L_x,
coverage 1, seed 1, strategy free unless ``--strategy``: free, trials, or trials-literal, the
paper's rule drawing every trial); a warm-up compiles both first.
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
import json, sys
import numpy as np
from levyglass.geometry import placement as P
from levyglass.geometry.radii import n_for_coverage, radii
a, rm, strategy = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
literal = strategy == "trials-literal"  # the paper's rule, every trial drawn
kw = dict(strategy="trials", literal=True) if literal else dict(strategy=strategy)
lx = 6.0 * rm
ly = 4.0 * lx
P.place_radii(radii(100, 3.0, a), 18.0, 72.0, "slab", seed=1, **kw)  # compile
rad = radii(n_for_coverage(rm, a, lx * ly), rm, a)
x, y, r, st = P.place_radii(rad, lx, ly, "slab", seed=1, **kw)
print(json.dumps(dict(seconds=st["seconds"], placed=st["placed"],
                      filling=float(np.pi * np.sum(r * r) / (lx * ly)))))
"""


def _start(src, cache, alpha, r_max, strategy):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src), NUMBA_CACHE_DIR=cache)
    return subprocess.Popen([sys.executable, "-c", _CHILD, str(alpha), str(r_max), strategy],
                            env=env, stdout=subprocess.PIPE, text=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=200.0)
    ap.add_argument("--strategy", default="free")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--caches", nargs=2, metavar=("OLD_CACHE", "NEW_CACHE"),
                    help="numba cache folders to keep between runs (default: fresh temporary ones)")
    a = ap.parse_args(argv)
    caches = a.caches or [tempfile.mkdtemp(prefix="levyglass-pair-") for _ in range(2)]
    for src, cache in zip((a.old, a.new), caches):  # compile each version, one at a time
        p = _start(src, cache, a.alpha, 3.0, a.strategy)
        p.communicate()
    if a.pairs == 0:  # compile only (into --caches, for a later run)
        return 0
    ratios = []
    for i in range(a.pairs):
        procs = [_start(src, cache, a.alpha, a.r_max, a.strategy)
                 for src, cache in zip((a.old, a.new), caches)]
        old, new = (json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs)
        ratios.append(new["seconds"] / old["seconds"])
        print(json.dumps(dict(pair=i, old=old, new=new, new_over_old=ratios[-1])), flush=True)
    print(json.dumps(dict(alpha=a.alpha, r_max=a.r_max, strategy=a.strategy, pairs=a.pairs,
                          median_new_over_old=statistics.median(ratios))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
