"""Benchmark: 3D packings under the paper's rule (``pack(..., dim=3)``), wall time and peak RSS.

Usage: ``python bench/bench_pack3d.py [--r-max 100] [--repeat 1] [--alpha 1] [--rs 6]
[--aspect 2] [--seed 1]``.  Each run is a fresh process (the peak RSS is the process's own,
``ru_maxrss``); the numba kernels are compiled before the first run (``--repeat`` runs, their
median reported).  While a run goes, a JSON line on stderr every 30 s gives the radii
gone through, the CPU time and the peak RSS so far.  Prints one JSON line a run and one with the medians; ``cpu_s`` (user +
system time of the run's process) says what the wall time would be on an idle core.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

RUN = r"""
import json, resource, sys, time
from levyglass.geometry.packing import _pack_3d
a = json.loads(sys.argv[1])
def report(k, n, s):
    u = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({"radii_done": k, "n_radii": n, "kernel_s": round(s, 1),
                      "cpu_s": round(u.ru_utime + u.ru_stime, 1), "rss_gb": u.ru_maxrss / 1e6}),
          file=sys.stderr, flush=True)
t = time.perf_counter()
p = _pack_3d(a["alpha"], a["r_max"], rs=a["rs"], aspect=a["aspect"], boundary="slab", fill=None,
             method="random", n=None, coverage=1.0, seed=a["seed"], strategy="trials",
             attempts=a["attempts"], cell=None, dim=3, report=report)
wall = time.perf_counter() - t
print(json.dumps({"wall_s": wall, "kernel_s": p.stats["seconds"], "n_radii": p.stats["n_radii"],
                  "placed": p.stats["placed"], "skipped": p.stats["skipped"],
                  "trials": p.stats["trials"], "drawn": p.stats["drawn"],
                  "cpu_s": resource.getrusage(resource.RUSAGE_SELF).ru_utime
                  + resource.getrusage(resource.RUSAGE_SELF).ru_stime,
                  "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6}))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--r-max", type=float, default=100.0)
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--rs", type=float, default=6.0)
    ap.add_argument("--aspect", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--attempts", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    # compile first (a tiny packing), so that no run pays for it
    subprocess.run([sys.executable, "-c", "from levyglass.geometry.packing import pack; "
                    "pack(1.0, 3.0, dim=3, rs=6, aspect=2, seed=0, attempts=10)"], check=True)
    args = json.dumps({"alpha": a.alpha, "r_max": a.r_max, "rs": a.rs, "aspect": a.aspect,
                       "seed": a.seed, "attempts": a.attempts})
    rows = []
    for _ in range(a.repeat):
        out = subprocess.run([sys.executable, "-c", RUN, args], check=True, stdout=subprocess.PIPE,
                             text=True).stdout.strip().splitlines()[-1]
        print(out, flush=True)
        rows.append(json.loads(out))
    print(json.dumps({"median_wall_s": statistics.median(r["wall_s"] for r in rows),
                      "median_cpu_s": statistics.median(r["cpu_s"] for r in rows),
                      "median_peak_rss_gb": statistics.median(r["peak_rss_gb"] for r in rows),
                      "runs": len(rows), **json.loads(args)}))


if __name__ == "__main__":
    main()
