"""Where a packing spends its time, by numba function (Linux ``perf``; issue: Lévy packings).

Why this script exists: numba's JIT code has no symbols for ``perf``, so a profile shows only
addresses.  This script compiles the kernel afresh (into a temporary numba cache, so that
the LLVM module and its function addresses are at hand), runs the packing in a thread,
samples its own process with ``perf record`` for ``--seconds`` and attributes every sample
to the function whose code holds it.

    python bench/perf_pack.py --alpha 1.0 --r-max 200 --strategy free --seconds 6
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading

from _perf import jit_symbols, sample_self


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=200.0)
    ap.add_argument("--strategy", default="free")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--top", type=int, default=14)
    ap.add_argument("--delay", type=float, default=0.0,
                    help="seconds of the packing to let pass before sampling (to profile a phase)")
    a = ap.parse_args(argv)
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="levyglass-perf-")
    from levyglass.geometry import placement as P
    from levyglass.geometry.placement import kernel as P_kernel
    from levyglass.geometry.radii import n_for_coverage, radii

    lx = 6.0 * a.r_max
    ly = 4.0 * lx
    rad = radii(n_for_coverage(a.r_max, a.alpha, lx * ly), a.r_max, a.alpha)
    P.place_radii(rad[:100], lx / 10, ly / 10, "slab", strategy=a.strategy, seed=1)  # compile
    items = jit_symbols([P_kernel._pack_kernel])
    th = threading.Thread(target=P.place_radii, args=(rad, lx, ly, "slab"),
                          kwargs=dict(strategy=a.strategy, seed=1), daemon=True)
    th.start()
    if a.delay > 0:
        th.join(a.delay)
    cnt, tot = sample_self(a.seconds, items, r"placement\d+(_[a-z_]+)B",
                           os.environ["NUMBA_CACHE_DIR"], span=2_000_000)
    tot = max(1, tot)
    for name, c in cnt.most_common(a.top):
        print(f"{100.0 * c / tot:5.1f} %  {name}")
    print(f"({tot} samples; '?' is code outside the kernel's module)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
