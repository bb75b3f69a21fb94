"""Speed of the annealed walk against the glass it stands beside.

Why this script exists: an annealed step costs no geometry (no cell walk, no disk test), so
``levyglass.annealed`` should run far faster than ``levyglass.transmit`` through the glass
whose step law it draws from.  BENCHMARKS.md quotes the ratio.  One JSON line per case: the
median of ``--repeat`` runs of each, one thread, scatterings per second and seconds per
walker, with the machine load (``os.getloadavg``) so that a shared machine can be judged.

Example
-------
    python bench/bench_annealed.py --alpha 1.0 --r-max 100 --rays 2e4 --repeat 5
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import levyglass as lg
from levyglass.transport.annealed import StepLaw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=100.0)
    ap.add_argument("--rays", type=float, default=2e4)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    n = int(a.rays)
    p = lg.pack(a.alpha, a.r_max, seed=1)
    law = StepLaw.measured(lg.transmit(p, 10_000, seed=2, workers=1))
    lg.annealed(p.lx, 100, law, seed=3, workers=1)  # compile
    rows = {}
    for name, run in (("glass", lambda s: lg.transmit(p, n, seed=s, workers=1)),
                      ("annealed", lambda s: lg.annealed(p.lx, n, law, seed=s, workers=1))):
        secs, scat = [], []
        for r in range(a.repeat):
            t0 = time.perf_counter()
            res = run(10 + r)
            secs.append(time.perf_counter() - t0)
            scat.append(res.scatterings)
        med = statistics.median(secs)
        rows[name] = dict(seconds=med, scatterings=statistics.median(scat),
                          scatterings_per_s=statistics.median(s / t for s, t in zip(scat, secs)),
                          us_per_walker=1e6 * med / n)
    print(json.dumps(dict(case="annealed_vs_glass", alpha=a.alpha, r_max=a.r_max, lx=p.lx, rays=n,
                          repeat=a.repeat, threads=1, **{f"{k}_{q}": v for k, d in rows.items()
                                                         for q, v in d.items()},
                          speedup_per_walker=rows["glass"]["seconds"] / rows["annealed"]["seconds"],
                          speedup_per_scattering=rows["annealed"]["scatterings_per_s"]
                          / rows["glass"]["scatterings_per_s"],
                          load=os.getloadavg(), machine=platform.machine(), cpus=os.cpu_count())))


if __name__ == "__main__":
    main()
