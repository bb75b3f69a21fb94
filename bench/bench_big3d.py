"""The 3D targets at full size: pack alpha = 1, R_S = 6, aspect 2, r_max = 100 under the
paper's rule (about 1.5e7 radii), save it, then send 10^6 rays through it on both cores.

    python bench/bench_big3d.py [FILE]            # packs into FILE (default /tmp/big3d_a1_r100.h5)
    python bench/bench_big3d.py FILE --rays-only  # the rays through an existing FILE

Prints wall and CPU seconds and the peak RSS of each part.
"""

from __future__ import annotations

import argparse
import resource
import time

import levyglass as lg


def _rss() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file", nargs="?", default="/tmp/big3d_a1_r100.h5")
    ap.add_argument("--rays-only", action="store_true")
    ap.add_argument("--rays", type=float, default=1e6)
    a = ap.parse_args()
    if not a.rays_only:
        t, c = time.time(), time.process_time()
        p = lg.pack(1.0, 100.0, rs=6, aspect=2, dim=3, seed=1)
        st = p.stats
        print(f"packed: {st.get('placed')} placed, {st.get('skipped')} skipped, f = {p.filling_fraction:.5f}; "
              f"wall {time.time() - t:.1f} s, CPU {time.process_time() - c:.1f} s, peak RSS {_rss():.2f} GB",
              flush=True)
        print("kernel: " + ", ".join(f"{k} {st.get(k)}" for k in
                                     ("n_radii", "trials", "drawn", "tests", "rebuilds", "lists", "seconds")),
              flush=True)
        p.save(a.file)
    t = time.time()
    p = lg.load_packing(a.file)
    tl = time.time() - t
    t, c = time.time(), time.process_time()
    s = lg.transmit(p, int(a.rays), seed=2, workers=2).summary()
    print(f"{int(a.rays):.0e} rays on 2 threads through {p.n} spheres: wall {time.time() - t:.1f} s "
          f"(grid included; reading {tl:.1f} s), CPU {time.process_time() - c:.1f} s, "
          f"T = {s['transmission']:.6f} ± {s['transmission_error']:.6f}, lost {s['lost']}, "
          f"{s['scatterings']} scatterings, peak RSS {_rss():.2f} GB", flush=True)


if __name__ == "__main__":
    main()
