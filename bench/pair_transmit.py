"""Old transport code against new, run at the same time, one per core.

Why this script exists: this 2-core VM's speed drifts by up to 2x over minutes, so two
versions timed one after the other compare host states as much as code.  Here both
versions send the same rays through the same slab at once, each in its own process (one
per core, one thread each, each with its own numba cache), for ``--pairs`` rounds; the
figure is the median of the rounds' ratios new / old (as bench/pair_pack.py does for
packings).  OLD and NEW are source trees (``src`` folders), for example an export of the
old commit:

    mkdir /tmp/old && git archive 9bfac95 src | tar -x -C /tmp/old
    python bench/pair_transmit.py /tmp/old/src src --r-max 50 --rays 1e5 --pairs 5

Each child packs the slab itself (``pack(alpha, r_max, seed=1)``, the same disks in both
versions: the golden digests), compiles with a few rays, then times ``transmit`` of
``--rays`` rays (mfp 1, seed 2, ``workers=1``); both must report the same tallies.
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
import json, sys, time
import levyglass as lg
a, rm, n = float(sys.argv[1]), float(sys.argv[2]), int(float(sys.argv[3]))
p = lg.pack(a, rm, seed=1)
lg.transmit(p, 10, seed=0, workers=1)  # compile or load the cache, build the rays' grid
t0 = time.perf_counter()
t = lg.transmit(p, n, seed=2, workers=1)
s = time.perf_counter() - t0
print(json.dumps(dict(seconds=s, transmitted=t.transmitted, scatterings=t.scatterings,
                      crossings=t.crossings)))
"""


def _start(src, cache, alpha, r_max, rays):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src), NUMBA_CACHE_DIR=cache,
               NUMBA_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-c", _CHILD, str(alpha), str(r_max), str(rays)],
                            env=env, stdout=subprocess.PIPE, text=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=50.0)
    ap.add_argument("--rays", type=float, default=1e5)
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--caches", nargs=2, metavar=("OLD_CACHE", "NEW_CACHE"),
                    help="numba cache folders to keep between runs (default: fresh temporary ones)")
    a = ap.parse_args(argv)
    caches = a.caches or [tempfile.mkdtemp(prefix="levyglass-pair-") for _ in range(2)]
    for src, cache in zip((a.old, a.new), caches):  # compile each version, one at a time
        _start(src, cache, a.alpha, 5.0, 10).communicate()
    if a.pairs == 0:  # compile only (into --caches, for a later run)
        return 0
    ratios = []
    for i in range(a.pairs):
        procs = [_start(src, cache, a.alpha, a.r_max, a.rays)
                 for src, cache in zip((a.old, a.new), caches)]
        old, new = (json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs)
        if {k: v for k, v in old.items() if k != "seconds"} != {k: v for k, v in new.items() if k != "seconds"}:
            raise SystemExit(f"the two versions disagree: {old} against {new}")
        ratios.append(new["seconds"] / old["seconds"])
        print(json.dumps(dict(pair=i, old=old, new=new, new_over_old=ratios[-1])), flush=True)
    print(json.dumps(dict(alpha=a.alpha, r_max=a.r_max, rays=a.rays, pairs=a.pairs,
                          median_new_over_old=statistics.median(ratios))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
