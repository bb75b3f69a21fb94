"""Compile every numba kernel once, ahead of the first command (``python -m levyglass._warmup``).

Why this module exists: the kernels are compiled on first use and cached on disk
(``cache=True``); compiling them all takes a minute or two, which a newcomer's first command
would otherwise spend in silence.  ``make run`` / ``make test`` run this module at set-up, and
the CLI says in one line on stderr when a command compiles (:func:`announce_compiles`).
"""

from __future__ import annotations

import sys
import time

__all__ = ["announce_compiles", "warm_up", "COMPILE_MINUTES"]

#: About how long compiling every kernel takes on a 2-core machine (minutes).
COMPILE_MINUTES = 3


_announcer = None


def announce_compiles(stream=None) -> None:
    """Say in one line on ``stream`` (stderr) when the process first compiles a kernel.

    A numba listener on its compile event: nothing is said when every kernel loads from
    the on-disk cache, or when a command stops on bad input before any kernel runs."""
    global _announcer
    if _announcer is not None:
        return
    from numba.core import event

    class _Announce(event.Listener):
        said = False

        def on_start(self, ev):
            if not self.said:
                self.said = True
                print("levyglass: compiling the numba kernels this call needs (once, then cached: "
                      f"seconds to a minute each, about {COMPILE_MINUTES} min for all of them; `make` "
                      "set-up or `python -m levyglass._warmup` compiles them ahead)",
                      file=stream or sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    _announcer = _Announce()
    event.register("numba:compile", _announcer)


def warm_up() -> float:
    """Run every kernel on tiny inputs (compiling and caching it); return the seconds spent."""
    import levyglass as lg

    t0 = time.perf_counter()
    for strategy in ("trials", "free"):
        for method in ("random", "close", "roll"):
            lg.pack(1.0, 6.0, rs=4, aspect=2, method=method, strategy=strategy, attempts=50, seed=1)
    slab = lg.pack(1.0, 6.0, rs=4, aspect=2, seed=1)
    box = lg.pack(1.0, 6.0, rs=4, aspect=1, boundary="periodic", seed=1)
    slab.validate()
    lg.transmit(slab, 200, seed=1)
    lg.spread(box, 50, times=[5.0, 20.0], seed=1)
    lg.steps(slab, 50, seed=1)
    lg.trajectories(slab, 2, seed=1)
    lg.annealed(24.0, 50, lg.StepLaw.pareto(1.0), seed=1)
    return time.perf_counter() - t0


def main() -> int:
    print(f"levyglass: compiling the numba kernels once (about {COMPILE_MINUTES} min) ...",
          file=sys.stderr, flush=True)
    secs = warm_up()
    print(f"levyglass: kernels compiled and cached in {secs:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
