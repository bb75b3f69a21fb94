"""Speed of the transport kernels: scattering events per second, one core and all cores.

Why this script exists: BENCHMARKS.md reports the speed of ``levyglass.transmit`` on the
issue's standard packing (alpha = 1.0, r_max = 50, rs = 6, maximal filling, lambda = 1,
1e5 rays) and on r_max = 1500, and estimates the paper's largest run from a measured
fraction.  Each case prints one JSON line with the median of ``--repeat`` runs and the
machine load (``os.getloadavg``) so that figures taken on a shared machine can be judged:
besides wall-clock rates it reports scatterings per CPU-second of this process (all its
threads), which is what one core delivers when the machine is shared.

Packings come from ``levyglass.pack`` (cached as HDF5 under ``--cache``).  When the
geometry engine is not available yet, ``--fallback`` builds the packing with a simple
numba random-trial packer below (uniform trials largest first, ``--attempts`` per disk):
same radii (eq. 1), somewhat lower filling; the JSON line says which was used.

Examples
--------
    python bench/bench_transport.py --r-max 50 --rays 1e5 --workers 1 2 --repeat 5
    python bench/bench_transport.py --r-max 1500 --rays 2e4 --workers 2 --repeat 1
    python bench/bench_transport.py --r-max 150 --tile 10 --rays 2000 --workers 1 2 --repeat 3
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit


@njit(cache=True)
def _fallback_place(rad, lx, ly, attempts, g, cap, seed):
    """Random trials largest first; overlap test through a grid of bounding boxes."""
    np.random.seed(seed)
    gx = int(np.ceil(lx / g))
    gy = int(np.ceil(ly / g))
    cnt = np.zeros(gx * gy, dtype=np.int32)
    ids = np.empty((gx * gy, cap), dtype=np.int32)
    n = rad.shape[0]
    xs = np.empty(n)
    ys = np.empty(n)
    rs = np.empty(n)
    m = 0
    for k in range(n):
        r = rad[k]
        for _ in range(attempts):
            x = r + np.random.random() * (lx - 2 * r)
            y = np.random.random() * ly
            ix0 = int(np.floor((x - r) / g))
            ix1 = int(np.floor((x + r) / g))
            iy0 = int(np.floor((y - r) / g))
            iy1 = int(np.floor((y + r) / g))
            ok = True
            for iy in range(iy0, iy1 + 1):
                jy = iy % gy
                for ixx in range(max(ix0, 0), min(ix1, gx - 1) + 1):
                    c = jy * gx + ixx
                    if cnt[c] >= cap:
                        ok = False
                        break
                    for q in range(cnt[c]):
                        j = ids[c, q]
                        dx = x - xs[j]
                        dy = y - ys[j]
                        dy -= ly * np.floor(dy / ly + 0.5)
                        s = r + rs[j]
                        if dx * dx + dy * dy < s * s:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                xs[m] = x
                ys[m] = y
                rs[m] = r
                for iy in range(iy0, iy1 + 1):
                    jy = iy % gy
                    for ixx in range(max(ix0, 0), min(ix1, gx - 1) + 1):
                        c = jy * gx + ixx
                        ids[c, cnt[c]] = m
                        cnt[c] += 1
                m += 1
                break
    return xs[:m], ys[:m], rs[:m]


def fallback_pack(alpha, r_max, rs=6.0, aspect=4.0, attempts=2000, seed=1):
    from levyglass.geometry.packing import Packing
    from levyglass.geometry.radii import radii

    lx = rs * r_max
    ly = aspect * lx

    # n with sum(pi r^2) = lx * ly (coverage 1), from the continuous mean of r^2
    n = 1000
    while True:
        rr = radii(n, r_max, alpha)
        if np.pi * np.sum(rr * rr) >= lx * ly:
            break
        n = int(n * 1.5)
    x, y, r = _fallback_place(rr, lx, ly, attempts, 8.0, 64, seed)
    y = np.where(y >= ly, y - ly, y)
    y = np.where(y < 0, y + ly, y)
    return Packing.from_arrays(x, y, r, lx, ly, "slab",
                               params=dict(alpha=alpha, r_max=r_max, rs=rs, aspect=aspect,
                                           packer="bench-fallback", attempts=attempts),
                               seed=seed)


def tiled(p, k):
    """The slab ``p`` repeated k x k times (thickness k lx, width k ly): no overlaps, since a
    slab's disks lie inside [0, lx] and it is periodic in y.  Same disk density and memory
    footprint as a packing k times larger, but without its larger disks."""
    from levyglass.geometry.packing import Packing

    ox, oy = np.meshgrid(np.arange(k) * p.lx, np.arange(k) * p.ly, indexing="ij")
    x = (p.x[None, :] + ox.reshape(-1, 1)).ravel()
    y = (p.y[None, :] + oy.reshape(-1, 1)).ravel()
    r = np.tile(p.r, k * k)
    return Packing.from_arrays(x, y, r, k * p.lx, k * p.ly, "slab",
                               params=dict(p.params, tiled=k), seed=p.seed)


def get_packing(args):
    import levyglass as lg
    from levyglass.geometry.packing import load_packing

    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    tag = "fallback" if args.fallback else "pack"
    f = cache / f"{tag}-a{args.alpha:g}-r{args.r_max:g}-rs{args.rs:g}-s{args.pack_seed}.h5"
    if f.exists():
        return load_packing(f), tag, 0.0
    t0 = time.perf_counter()
    if args.fallback:
        p = fallback_pack(args.alpha, args.r_max, args.rs, seed=args.pack_seed,
                          attempts=args.attempts)
    else:
        p = lg.pack(args.alpha, args.r_max, rs=args.rs, seed=args.pack_seed)
    dt = time.perf_counter() - t0
    p.save(f)
    return p, tag, dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=50.0)
    ap.add_argument("--rs", type=float, default=6.0)
    ap.add_argument("--mfp", type=float, default=1.0)
    ap.add_argument("--rays", type=float, default=1e5)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pack-seed", type=int, default=1)
    ap.add_argument("--fallback", action="store_true", help="use the bench's own packer")
    ap.add_argument("--attempts", type=int, default=2000)
    ap.add_argument("--cache", default="/tmp/levyglass-bench-cache")
    ap.add_argument("--tile", type=int, default=1,
                    help="repeat the packing k x k times (speed at a larger footprint)")
    ap.add_argument("--target-rays", type=float, default=5e6,
                    help="extrapolate the time of a run of this many rays")
    args = ap.parse_args(argv)

    import levyglass as lg

    p, tag, pack_s = get_packing(args)
    if args.tile > 1:
        p = tiled(p, args.tile)
        tag += f"-tiled{args.tile}x{args.tile}"
    n = int(args.rays)
    lg.transmit(p, 10, mfp=args.mfp, seed=0, workers=1)  # compile / load the cache
    p.index  # build the index outside the timing (the rays' grid is built by transmit)
    from levyglass.transport.observables import _grid

    grid = _grid(p)
    for w in args.workers:
        times = []
        cpus = []
        res = None
        loads = []
        for rep in range(args.repeat):
            c0 = time.process_time()
            t0 = time.perf_counter()
            res = lg.transmit(p, n, mfp=args.mfp, seed=args.seed + rep, workers=w)
            times.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            loads.append(os.getloadavg()[0])
        med = statistics.median(times)
        sc = res.scatterings
        rate = sc / med
        out = dict(case=f"transmit alpha={args.alpha:g} r_max={args.r_max:g} rs={args.rs:g} "
                        f"mfp={args.mfp:g}", packing=tag, n_disks=p.n, lx=p.lx, ly=p.ly,
                   index_mb=round(p.index.nbytes / 2**20, 1),
                   grid_cell=round(grid.rays.grid.size[0], 3),
                   grid_mb=round((grid.rays.table.nbytes + grid.rays.start.nbytes) / 2**20, 1),
                   filling=round(p.filling_fraction, 4), pack_seconds=round(pack_s, 2),
                   rays=n, workers=w, repeat=args.repeat, median_s=round(med, 4),
                   times_s=[round(t, 4) for t in times], scatterings=sc,
                   scatterings_per_ray=round(sc / n, 2), crossings=res.crossings,
                   scatter_per_s=round(rate), scatter_per_s_per_worker=round(rate / w),
                   cpu_s=round(statistics.median(cpus), 4),
                   scatter_per_cpu_s=round(sc / statistics.median(cpus)),
                   scatter_per_cpu_s_best=round(sc / min(cpus)),
                   T=res.transmission, lost=res.lost,
                   est_target_s=round(med * args.target_rays / n, 1),
                   target_rays=args.target_rays, load1=round(statistics.median(loads), 2),
                   machine=f"{platform.node()} {os.cpu_count()} cpu, {platform.processor() or platform.machine()}",
                   python=sys.version.split()[0])
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
