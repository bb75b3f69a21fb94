"""Speed of 3D transport: rays per second through a packing of spheres, one and two threads.

Why this script exists: issue #26 asks for 10^6 rays through the 3D packing alpha = 1,
R_S = 6, aspect 2, r_max = 100 (lambda = 1) in at most 10 minutes on both cores.  This
script times :func:`levyglass.transmit` on a 3D slab and prints one JSON line per number
of workers: the median of ``--repeat`` runs, rays/s and scatterings/s, per CPU-second of
this process too (what one core delivers on a shared machine), the load average and the
time extrapolated to ``--target-rays``.  It is a benchmark, not a test.

The packing is, in order: the file ``--packing`` (any 3D slab written by
:meth:`Packing.save`); ``levyglass.pack(alpha, r_max, rs=, aspect=, dim=3)`` when that
exists (cached as HDF5 under ``--cache``); else (``--fallback``, or when ``pack`` knows no
``dim``) a simple numba packer below -- uniform trials, largest sphere first,
``--attempts`` each, radii p(r) ~ r^-(alpha+3) on [1, r_max] until their volume covers
the box -- at whatever r_max is asked (moderate sizes: it is O(n attempts)).

``--tile k`` repeats the packing k times along each axis (a slab's spheres lie inside
[0, lx], so the copies do not overlap): the sphere density and memory footprint of a
packing k times larger, without its larger spheres -- a stand-in for a size whose packing
is not at hand.

``--cell`` sets the side of the transport grid's cells (``TRANSPORT_CELL_3D``) to measure
what pays.

Examples
--------
    python bench/bench_transport3d.py --packing /tmp/a1_r100.h5 --rays 1e5 --workers 1 2
    python bench/bench_transport3d.py --r-max 30 --fallback --rays 1e5 --cell 2 3 4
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
def _fallback_place(rad, lx, ly, lz, attempts, g, seed):
    """Uniform trials largest first (slab in x, periodic in y and z), overlaps found
    through a grid of cells of side >= ``g`` listing the spheres whose bounding box meets
    them (chained lists)."""
    np.random.seed(seed)
    gx = max(1, int(lx // g))
    gy = max(1, int(ly // g))
    gz = max(1, int(lz // g))
    cx = lx / gx
    cy = ly / gy
    cz = lz / gz
    head = np.full(gx * gy * gz, -1, dtype=np.int64)
    n = rad.shape[0]
    cap = 64 * n + 1024
    nxt = np.empty(cap, dtype=np.int64)
    who = np.empty(cap, dtype=np.int64)
    used = 0
    cs = np.empty((n, 3))
    rs = np.empty(n)
    m = 0
    for k in range(n):
        r = rad[k]
        if 2 * r >= lx:
            continue
        for _ in range(attempts):
            x = r + np.random.random() * (lx - 2 * r)
            y = np.random.random() * ly
            z = np.random.random() * lz
            ix0 = max(int(np.floor((x - r) / cx)), 0)
            ix1 = min(int(np.floor((x + r) / cx)), gx - 1)
            iy0 = int(np.floor((y - r) / cy))
            iy1 = int(np.floor((y + r) / cy))
            iz0 = int(np.floor((z - r) / cz))
            iz1 = int(np.floor((z + r) / cz))
            ok = True
            for iz in range(iz0, iz1 + 1):
                for iy in range(iy0, iy1 + 1):
                    for ix in range(ix0, ix1 + 1):
                        c = ((iz % gz) * gy + iy % gy) * gx + ix
                        e = head[c]
                        while e >= 0:
                            j = who[e]
                            dx = x - cs[j, 0]
                            dy = y - cs[j, 1]
                            dy -= ly * np.floor(dy / ly + 0.5)
                            dz = z - cs[j, 2]
                            dz -= lz * np.floor(dz / lz + 0.5)
                            s = r + rs[j]
                            if dx * dx + dy * dy + dz * dz < s * s:
                                ok = False
                                break
                            e = nxt[e]
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if not ok:
                continue
            ncell = (ix1 - ix0 + 1) * (iy1 - iy0 + 1) * (iz1 - iz0 + 1)
            if used + ncell > cap:
                return cs[:m], rs[:m]
            cs[m, 0] = x
            cs[m, 1] = y - ly * np.floor(y / ly)
            cs[m, 2] = z - lz * np.floor(z / lz)
            rs[m] = r
            for iz in range(iz0, iz1 + 1):
                for iy in range(iy0, iy1 + 1):
                    for ix in range(ix0, ix1 + 1):
                        c = ((iz % gz) * gy + iy % gy) * gx + ix
                        who[used] = m
                        nxt[used] = head[c]
                        head[c] = used
                        used += 1
            m += 1
            break
    return cs[:m], rs[:m]


def fallback_pack(alpha, r_max, rs=6.0, aspect=2.0, attempts=200, seed=1):
    """A 3D slab by :func:`_fallback_place` (see the module docstring)."""
    from levyglass.geometry.box import make_box
    from levyglass.geometry.packing import Packing

    lx = rs * r_max
    ly = lz = aspect * lx
    rng = np.random.default_rng(seed)
    # p(r) ~ r^-(alpha + 3) on [1, r_max]: inverse CDF; n with sum(4/3 pi r^3) >= volume
    a = 1.0 - r_max ** (-(alpha + 2.0))
    out = []
    vol = 0.0
    while vol < lx * ly * lz:
        u = rng.random(100_000)
        r = (1.0 - a * u) ** (-1.0 / (alpha + 2.0))
        out.append(r)
        vol += float(np.sum(4.0 / 3.0 * np.pi * r ** 3))
    rad = np.sort(np.concatenate(out))[::-1].copy()
    c, r = _fallback_place(rad, lx, ly, lz, attempts, max(4.0, 2.0 * float(np.median(rad))), seed)
    return Packing.from_centers(c, r, make_box((lx, ly, lz), (False, True, True)),
                                params=dict(alpha=alpha, r_max=r_max, rs=rs, aspect=aspect,
                                            packer="bench-fallback-3d", attempts=attempts),
                                seed=seed)


def tiled(p, k):
    """The 3D slab ``p`` repeated ``k`` times along x, y and z."""
    from levyglass.geometry.box import make_box
    from levyglass.geometry.packing import Packing

    L = np.array(p.box.lengths)
    o = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) * L
    c = (p.centers[None, :, :] + o[:, None, :]).reshape(-1, 3)
    # copies of a valid slab are valid: the overlap check's index is not built
    return Packing.from_centers(c, np.tile(p.r, k ** 3), make_box(tuple(k * L), p.box.periodic),
                                params=dict(p.params, tiled=k), seed=p.seed, check_overlaps=False)


def get_packing(args):
    import inspect

    import levyglass as lg
    from levyglass.geometry.packing import load_packing

    if args.packing:
        return load_packing(args.packing), str(args.packing), 0.0
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    has_dim = "dim" in inspect.signature(lg.pack).parameters
    tag = "fallback3d" if (args.fallback or not has_dim) else "pack3d"
    f = cache / f"{tag}-a{args.alpha:g}-r{args.r_max:g}-rs{args.rs:g}-as{args.aspect:g}-s{args.pack_seed}.h5"
    if f.exists():
        return load_packing(f), tag, 0.0
    t0 = time.perf_counter()
    if tag == "pack3d":
        p = lg.pack(args.alpha, args.r_max, rs=args.rs, aspect=args.aspect, dim=3,
                    seed=args.pack_seed)
    else:
        p = fallback_pack(args.alpha, args.r_max, args.rs, args.aspect, args.attempts,
                          args.pack_seed)
    dt = time.perf_counter() - t0
    p.save(f)
    return p, tag, dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--packing", default=None, help="a 3D slab packing file")
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=100.0)
    ap.add_argument("--rs", type=float, default=6.0)
    ap.add_argument("--aspect", type=float, default=2.0)
    ap.add_argument("--mfp", type=float, default=1.0)
    ap.add_argument("--rays", type=float, default=1e5)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pack-seed", type=int, default=1)
    ap.add_argument("--fallback", action="store_true", help="use the bench's own packer")
    ap.add_argument("--attempts", type=int, default=200)
    ap.add_argument("--cache", default="/tmp/levyglass-bench-cache")
    ap.add_argument("--tile", type=int, default=1, help="repeat the packing k times an axis")
    ap.add_argument("--cell", type=float, nargs="+", default=[None],
                    help="transport cell sides to time (default: TRANSPORT_CELL_3D)")
    ap.add_argument("--target-rays", type=float, default=1e6,
                    help="extrapolate the time of a run of this many rays")
    args = ap.parse_args(argv)

    import levyglass as lg
    from levyglass.geometry.packing import Packing
    from levyglass.transport import observables

    p0, tag, pack_s = get_packing(args)
    if args.tile > 1:
        p0 = tiled(p0, args.tile)
        tag += f"-tiled{args.tile}^3"
    if p0.dim != 3 or p0.boundary != "slab":
        raise SystemExit(f"{tag}: a 3D slab is needed, got dim={p0.dim}, boundary={p0.boundary}")
    n = int(args.rays)
    default_cell = observables.TRANSPORT_CELL_3D
    for cell in args.cell:
        observables.TRANSPORT_CELL_3D = default_cell if cell is None else float(cell)
        # a fresh packing object: the rays' grid is cached per packing
        p = Packing.from_centers(p0.centers, p0.r, p0.box, params=p0.params, seed=p0.seed,
                                 check_overlaps=False)
        t0 = time.perf_counter()
        lg.transmit(p, 10, mfp=args.mfp, seed=0, workers=1)  # compile or load; build the grid
        grid_s = time.perf_counter() - t0
        grid = observables._grid(p)
        for w in args.workers:
            times, cpus, loads = [], [], []
            res = None
            for rep in range(args.repeat):
                c0 = time.process_time()
                t0 = time.perf_counter()
                res = lg.transmit(p, n, mfp=args.mfp, seed=args.seed + rep, workers=w)
                times.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
                loads.append(os.getloadavg()[0])
            med = statistics.median(times)
            cpu = statistics.median(cpus)
            sc = res.scatterings
            out = dict(case=f"transmit 3D alpha={args.alpha:g} r_max={p.params.get('r_max', args.r_max)} "
                            f"rs={args.rs:g} aspect={args.aspect:g} mfp={args.mfp:g}",
                       packing=tag, n_spheres=p.n, lengths=list(p.box.lengths),
                       filling=round(p.filling_fraction, 4), pack_seconds=round(pack_s, 2),
                       grid_cell=round(grid.rays.grid.size[0], 3), grid_seconds=round(grid_s, 2),
                       grid_mb=round((grid.rays.table.nbytes + grid.rays.start.nbytes) / 2**20, 1),
                       rays=n, workers=w, repeat=args.repeat, median_s=round(med, 3),
                       times_s=[round(t, 3) for t in times], rays_per_s=round(n / med),
                       rays_per_cpu_s=round(n / cpu), scatterings=sc,
                       scatterings_per_ray=round(sc / n, 2), crossings=res.crossings,
                       scatter_per_s=round(sc / med), T=res.transmission, lost=res.lost,
                       est_target_s=round(med * args.target_rays / n, 1),
                       target_rays=args.target_rays, load1=round(statistics.median(loads), 2),
                       machine=f"{platform.node()} {os.cpu_count()} cpu, "
                               f"{platform.processor() or platform.machine()}",
                       date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                       python=sys.version.split()[0])
            print(json.dumps(out), flush=True)
    observables.TRANSPORT_CELL_3D = default_cell


if __name__ == "__main__":
    main()
