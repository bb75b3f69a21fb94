"""Where a 3D packing spends its time, by numba function (Linux ``perf``; issue #26).

Why this script exists: numba's JIT code has no symbols for ``perf``, so a profile shows only
addresses.  As ``bench/perf_pack.py`` does for disks, this script compiles the sphere kernel
afresh (into a temporary numba cache, so that the LLVM modules and their function addresses
are at hand), runs ``pack(alpha, r_max, dim=3)`` in a thread, samples its own process with
``perf record`` (every thread) for ``--seconds`` after ``--delay`` and attributes every
sample to the function whose code holds it.  Functions that LLVM inlines count in their
caller.

    python bench/perf_pack3d.py --r-max 60 --seconds 120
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
    ap.add_argument("--r-max", type=float, default=60.0)
    ap.add_argument("--rs", type=float, default=6.0)
    ap.add_argument("--aspect", type=float, default=2.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--delay", type=float, default=0.0,
                    help="seconds of the packing to let pass before sampling (to profile a phase)")
    ap.add_argument("--top", type=int, default=16)
    a = ap.parse_args(argv)
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="levyglass-perf3d-")
    import numba

    from levyglass.geometry.packing import pack
    from levyglass.geometry.placement import spheres

    pack(1.0, 3.0, dim=3, rs=6, aspect=2, seed=0, attempts=10)  # compile
    items = jit_symbols(getattr(spheres, n) for n in dir(spheres)
                        if isinstance(getattr(spheres, n), numba.core.registry.CPUDispatcher))
    done = threading.Event()

    def run():
        pack(a.alpha, a.r_max, rs=a.rs, aspect=a.aspect, dim=3, seed=1)
        done.set()

    th = threading.Thread(target=run, daemon=True)
    th.start()
    if a.delay > 0:
        th.join(a.delay)
    cnt, tot = sample_self(a.seconds, items, r"spheres\d*(_[A-Za-z_]+?)\d*B",
                           os.environ["NUMBA_CACHE_DIR"], freq=499)
    tot = max(1, tot)
    for name, c in cnt.most_common(a.top):
        print(f"{100.0 * c / tot:5.1f} %  {name}")
    print(f"({tot} samples over {a.seconds:g} s from {a.delay:g} s; the packing "
          f"{'finished' if done.is_set() else 'still ran'}; '?' is code outside the kernel's "
          "module)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
