"""Compile every numba kernel once, ahead of the first command (``python -m levyglass._warmup``).

Why this module exists: the kernels are compiled on first use and cached on disk
(``cache=True``); compiling them all takes a minute or two, which a newcomer's first command
would otherwise spend in silence.  ``make run`` / ``make test`` run this module at set-up, and
the CLI and the public API say in one line on stderr when a call compiles
(:func:`levyglass._jitcache.announce_compiles`).
"""

from __future__ import annotations

import sys
import time

from ._jitcache import COMPILE_MINUTES

__all__ = ["warm_up"]

def warm_up() -> float:
    """Run every kernel on tiny inputs (compiling and caching it); return the seconds spent."""
    import levyglass as lg

    t0 = time.perf_counter()
    for strategy in ("trials", "free"):
        for method in ("random", "close", "roll"):
            lg.pack(1.0, 6.0, rs=4, aspect=2, method=method, strategy=strategy, seed=1,
                    **({"attempts": 50} if strategy == "trials" else {}))
    slab = lg.pack(1.0, 6.0, rs=4, aspect=2, seed=1)
    box = lg.pack(1.0, 6.0, rs=4, aspect=1, boundary="periodic", seed=1)
    slab.validate()
    lg.transmit(slab, 200, seed=1)
    lg.spread(box, 50, times=[5.0, 20.0], seed=1)
    lg.steps(slab, 50, seed=1)
    lg.trajectories(slab, 2, seed=1)
    lg.annealed(24.0, 50, lg.StepLaw.pareto(1.0), seed=1)
    # spheres: the 3D placement, index, overlap check and walker steps
    slab3 = lg.pack(1.0, 3.0, rs=6, aspect=2, dim=3, attempts=50, seed=1)
    box3 = lg.pack(1.0, 3.0, rs=6, aspect=1, dim=3, boundary="periodic", attempts=50, seed=1)
    slab3.validate()
    lg.transmit(slab3, 100, seed=1)
    lg.spread(box3, 20, times=[5.0, 20.0], seed=1)
    lg.steps(box3, 20, duration=20.0, seed=1)
    lg.trajectories(slab3, 2, seed=1)
    return time.perf_counter() - t0


def main() -> int:
    print(f"levyglass: compiling the numba kernels once (about {COMPILE_MINUTES} min) ...",
          file=sys.stderr, flush=True)
    from . import _jitcache

    _jitcache.announce_compiles()
    _jitcache._announcer.said = True  # this line above says it already
    secs = warm_up()
    print(f"levyglass: kernels compiled and cached in {secs:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
