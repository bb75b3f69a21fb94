"""The paper's largest transmission point: 5·10⁶ rays through the α = 1, r_max = 1500 slab.

Why this script exists: issue 14 asks for the paper's largest point measured, with the
paper's packing rule (the default of ``levyglass.pack``) and all cores.  The packing is
built once and kept in PACKING (HDF5); the rays run on every core and the script prints
one JSON line: wall times, placed/skipped disks, filling, T ± error, scatterings per second
and the load average beside them (a busy host slows both).

    python bench/big_rays.py results/big_a1.h5 --rays 5e6 --threads 2
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

import levyglass as lg


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing", help="HDF5 file: read if it exists, else packed and written")
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=1500.0)
    ap.add_argument("--rays", type=float, default=5e6)
    ap.add_argument("--mfp", type=float, default=1.0)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    out = {"alpha": a.alpha, "r_max": a.r_max, "load_before": os.getloadavg()}
    path = Path(a.packing)
    if path.exists():
        p = lg.load_packing(path)
        out["pack_seconds"] = p.stats.get("seconds_total")
    else:
        t0 = time.perf_counter()
        p = lg.pack(a.alpha, a.r_max, seed=a.seed, progress=True)
        out["pack_seconds"] = time.perf_counter() - t0
        p.save(path)
    out.update(placed=p.stats["placed"], skipped=p.stats["skipped"], filling=p.filling_fraction,
               strategy=p.params.get("strategy"), attempts=p.params.get("attempts"),
               peak_rss_gb_after_pack=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6)
    t0 = time.perf_counter()
    t = lg.transmit(p, int(a.rays), mfp=a.mfp, seed=a.seed + 1, workers=a.threads)
    secs = time.perf_counter() - t0
    out.update(rays=int(a.rays), threads=a.threads, ray_seconds=secs, T=t.transmission,
               T_err=t.transmission_error, scatterings=int(t.scatterings),
               scatterings_per_s=t.scatterings / secs, load_after=os.getloadavg(),
               peak_rss_gb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
