"""How long Ctrl-C takes to end a run: a sweep whose two local workers are inside tasks
that will not return for a minute, and a `spread` walk of 10^9 scatterings.

    python bench/bench_interrupt.py --repeat 3

SIGINT goes to the run's whole process group, as a terminal's Ctrl-C does, two seconds
after the run has started working (for the sweep: after its workers joined, from the run
log; for the walk: ten seconds after its start, once its kernels are loaded -- a Ctrl-C
while numba compiles waits for the compilation to end).  Prints the seconds from the signal to the exit, and the exit status (130 expected).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = "import sys, helpers.toy; from levyglass.cli import main; sys.exit(main(sys.argv[1:]))"


def _interrupt(argv, ready, env):
    p = subprocess.Popen([sys.executable, "-c", CLI, *argv], start_new_session=True, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    t_end = time.monotonic() + 300
    while not ready() and time.monotonic() < t_end and p.poll() is None:
        time.sleep(0.1)
    time.sleep(2.0)
    t0 = time.monotonic()
    os.killpg(p.pid, signal.SIGINT)
    p.wait(120)
    took = time.monotonic() - t0
    err = p.stderr.read().decode()
    return took, p.returncode, "Traceback" in err


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")]))
    d = Path(tempfile.mkdtemp(prefix="lg-interrupt-"))
    try:
        cfg = {"seed": 3, "groups": [{"kind": "toy", "grid": {"n": [100]}, "fixed": {"sleep": 60.0},
                                      "samples": 4, "batches": 1}]}
        (d / "c.json").write_text(json.dumps(cfg))
        box = d / "box.h5"
        subprocess.run([sys.executable, "-c", CLI, "pack", "--alpha", "1", "--r-max", "5", "--boundary",
                        "periodic", "--aspect", "1", "--seed", "3", "-o", str(box)], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for what in ("sweep", "spread"):
            rows = []
            for i in range(a.repeat):
                if what == "sweep":
                    store = d / f"s{i}"
                    log = store / "runlog.jsonl"
                    argv = ["sweep", str(d / "c.json"), "--out", str(store), "--workers", "2"]
                    ready = lambda: log.is_file() and '"connected"' in log.read_text()  # noqa: E731
                else:
                    argv = ["spread", str(box), "--walkers", "8", "--times", "1e8", "--threads", "2",
                            "-o", str(d / f"o{i}.nc")]
                    t_ready = time.monotonic() + 8.0  # start-up and loading the cached kernels
                    ready = lambda: time.monotonic() > t_ready  # noqa: E731
                rows.append(_interrupt(argv, ready, env))
            secs = [r[0] for r in rows]
            print(f"{what}: Ctrl-C to exit {statistics.median(secs):.2f} s median "
                  f"({', '.join(f'{s:.2f}' for s in secs)}); exit {sorted({r[1] for r in rows})}; "
                  f"tracebacks {sum(r[2] for r in rows)}")
    finally:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main()
