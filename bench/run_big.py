"""One big packing with a progress log every 30 s (issue: Lévy packings, the r_max = 1500 runs).

Why this script exists: the paper's largest slabs take minutes to half an hour; this runs the
packing kernel in a thread (it releases the GIL) and appends one JSON line every 30 s to LOG:
the radius reached, the RSS, the whole and boxed live cells of "free", its room-box pool, its
branch-and-bound calls and box builds; and a last line with the time, placed and skipped
disks, the filling and the peak RSS.  Slab (hard walls in x), L_x = 6 r_max, L_y = 4 L_x,
maximal filling (coverage 1), seed 1.

    python bench/run_big.py 2.8 1500 free results/big28.log
    python bench/run_big.py 1.0 1500 trials results/big10t.log         # the cover sampler
    python bench/run_big.py 1.0 1500 trials-pixels results/big10p.log  # the pixel sampler
    python bench/run_big.py 2.8 750 trials results/c23.log 2.3  # placement cells of 2.3 r_min
"""

import json
import resource
import sys
import threading
import time

import numpy as np

from levyglass.geometry import placement as P
from levyglass.geometry.placement import counters as C
from levyglass.geometry.placement import driver as P_driver
from levyglass.geometry.placement import kernel as P_kernel
from levyglass.geometry.box import grid_shape
from levyglass.geometry.budget import placement_cell, placement_grid_shape
from levyglass.geometry.radii import n_for_coverage, radii


def _rss_gb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1e6
    return float("nan")


def main(argv) -> int:
    alpha, r_max, strategy, path = float(argv[0]), float(argv[1]), argv[2], argv[3]
    log = open(path, "a")  # noqa: SIM115 - appended to while the kernel runs
    lx = 6.0 * r_max
    ly = 4.0 * lx
    t0 = time.perf_counter()
    n = n_for_coverage(r_max, alpha, lx * ly)
    rad = radii(n, r_max, alpha)
    sampler = "pixels" if strategy == "trials-pixels" else "cover"
    strategy = "trials" if strategy == "trials-pixels" else strategy
    if len(argv) > 4:  # a forced cell side (no cap)
        nx, ny = grid_shape((lx, ly), float(argv[4]))
    else:
        nx, ny = placement_grid_shape((lx, ly), placement_cell(strategy, sampler))
    # g: the grid record, the placed disks come out in it
    args, g, stats = P_driver._kernel_args(rad, None, lx, ly, "slab", nx, ny, strategy, "random",
                                           10_000, 1, None, P.HEAD_TRIALS, False, sampler)
    t1 = time.perf_counter()
    print(json.dumps({"event": "start", "strategy": strategy, "sampler": sampler, "n": n,
                      "grid": [nx, ny], "setup_s": t1 - t0}), file=log, flush=True)
    out = []
    th = threading.Thread(target=lambda: out.append(P_kernel._pack_kernel(*args)), daemon=True)
    th.start()
    while th.is_alive():
        th.join(30)
        print(json.dumps({"t": round(time.perf_counter() - t1, 1), "k": int(stats[C.S_PROGRESS]),
                          "frac": round(stats[C.S_PROGRESS] / n, 4), "rss_gb": _rss_gb(),
                          "whole": int(stats[C.S_LIVE_CELLS]), "boxed": int(stats[C.S_BOXED_CELLS]),
                          "pool": int(stats[C.S_POOL_LENGTH]),
                          "pool_cap": int(stats[C.S_POOL_SIZE]),
                          "bb": int(stats[C.S_BB_CALLS]), "builds": int(stats[C.S_BOX_BUILDS])}),
              file=log, flush=True)
    r = g.r[:out[0]]
    print(json.dumps({"event": "done", "seconds": time.perf_counter() - t1,
                      "placed": int(stats[C.S_PLACED]), "skipped": int(stats[C.S_SKIPPED]),
                      "fill": float(np.pi * np.sum(r * r) / (lx * ly)),
                      "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
                      "bb_calls": int(stats[C.S_BB_CALLS]),
                      "box_builds": int(stats[C.S_BOX_BUILDS]),
                      "room_boxes": int(stats[C.S_ROOM_BOXES]), "trials": int(stats[C.S_TRIALS]),
                      "redos": int(stats[C.S_REDOS]), "cells_from": int(stats[C.S_CELLS_FROM]),
                      "box_rebuilds": int(stats[C.S_BOX_REBUILDS]),
                      "tree_rebuilds": int(stats[C.S_TREE_REBUILDS]),
                      "cover_draws": int(stats[C.S_COVER_DRAWS]),
                      "d_trials": int(stats[C.S_D_TRIALS])}), file=log, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
