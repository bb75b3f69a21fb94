"""Benchmarks of the packing engine (issue: Lévy packings; figures go to BENCHMARKS.md).

Why this script exists: speed and memory are reported here, never by tests.  Every case
prints one JSON line: the median over ``--repeat`` runs of the kernel time, disks placed
per second, filling fraction, peak RSS of the process and the machine load (``uptime``)
at the time, because this 2-core machine is shared and timings are noisy.

    python bench/bench_pack.py target [--literal] # alpha 1, r_max 200, coverage 1: free, trials
                                                 # (and trials drawn one by one)
    python bench/bench_pack.py ratio --repeat 5  # the target case, free / trials / trials drawn
                                                 # one by one in turn: speed-ups on one host state
    python bench/bench_pack.py scaling           # free: time vs n over r_max = 25 .. 400
    python bench/bench_pack.py big --alpha 1.0   # r_max 1500 slab (each case in its own process)
    python bench/bench_pack.py one --alpha 2.8 --r-max 1500 --strategy free [--fill 0.7]
    (--strategy: free, trials (the cover sampler), trials-pixels (the pixel sampler) or
    trials-literal)
    python bench/bench_pack.py samplers --repeat 3   # the target case, trials with the cover
                                                     # and the pixel sampler in turn
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys


def _load():
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return None


def run_one(alpha, r_max, strategy, seed, attempts, coverage, method="random", fill=None):
    from levyglass import pack

    import time

    c0 = time.process_time()
    if strategy in ("trials-literal", "trials-pixels"):
        # the paper's rule drawing every trial (the reference the skip-ahead is tested
        # against), or skipping only the trials in full pixel tiles (the sampler before the
        # cover)
        import numpy as np
        from levyglass.geometry.placement import place_radii
        from levyglass.geometry.radii import n_for_coverage
        from levyglass.geometry.radii import radii

        lx = 6.0 * r_max
        ly = 4.0 * lx
        rad = radii(n_for_coverage(r_max, alpha, coverage * lx * ly), r_max, alpha)
        t0 = time.perf_counter()
        kw = dict(literal=True) if strategy == "trials-literal" else dict(sampler="pixels")
        x, y, r, s = place_radii(rad, lx, ly, "slab", strategy="trials", attempts=attempts,
                                 seed=seed, **kw)
        s["seconds_total"] = time.perf_counter() - t0
        filling = float(np.pi * np.sum(r * r) / (lx * ly))
    else:
        p = pack(alpha, r_max, strategy=strategy, seed=seed, attempts=attempts, coverage=coverage,
                 method=method, fill=fill)
        s = p.stats
        filling = p.filling_fraction
    cpu = time.process_time() - c0
    return dict(seconds=s["seconds"], seconds_total=s["seconds_total"], cpu_seconds=cpu,
                placed=s["placed"], skipped=s["skipped"], n_radii=s["n_radii"], trials=s["trials"],
                full_tests=s["full_tests"], bb_calls=s["bb_calls"], room_boxes=s["room_boxes"],
                filling=filling)


def case(alpha, r_max, strategy, repeat, attempts=10_000, coverage=1.0, method="random", fill=None):
    runs = []
    loads = []
    for i in range(repeat):
        loads.append(_load())
        runs.append(run_one(alpha, r_max, strategy, 1 + i, attempts, coverage, method, fill))
    med = statistics.median(r["seconds"] for r in runs)
    out = dict(alpha=alpha, r_max=r_max, strategy=strategy, method=method, fill=fill, repeat=repeat,
               seconds_median=med, seconds_all=[r["seconds"] for r in runs],
               seconds_total_median=statistics.median(r["seconds_total"] for r in runs),
               cpu_seconds_median=statistics.median(r["cpu_seconds"] for r in runs),
               ns_per_trial=1e9 * statistics.median(r["seconds"] / r["trials"] for r in runs),
               full_test_fraction=statistics.median(r["full_tests"] / r["trials"] for r in runs),
               n_radii=runs[0]["n_radii"], placed_median=statistics.median(r["placed"] for r in runs),
               placed_per_s=statistics.median(r["placed"] / r["seconds"] for r in runs),
               filling_median=statistics.median(r["filling"] for r in runs),
               trials_median=statistics.median(r["trials"] for r in runs),
               peak_rss_gb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
               load1=loads, cpus=os.cpu_count())
    print(json.dumps(out), flush=True)
    return out


def ratio(repeat, attempts=10_000):
    """The target case (alpha 1, r_max 200, coverage 1) with free, trials and the literal
    rule run in turn, ``repeat`` rounds: this host's speed drifts by up to 2x over minutes,
    so a speed-up is the median of the rounds' own ratios (each round on one host state).
    The literal rule is compiled code of the paper's rule (the issue's reference)."""
    rounds = []
    for i in range(repeat):
        load = _load()
        row = {s: run_one(1.0, 200.0, s, 1 + i, attempts, 1.0)
               for s in ("free", "trials", "trials-literal")}
        rnd = dict(round=i, load1=load, **{f"{s}_s": row[s]["seconds"] for s in row},
                   **{f"{s}_filling": row[s]["filling"] for s in row})
        rnd["literal_over_free"] = row["trials-literal"]["seconds"] / row["free"]["seconds"]
        rnd["trials_over_free"] = row["trials"]["seconds"] / row["free"]["seconds"]
        rounds.append(rnd)
        print(json.dumps(rnd), flush=True)
    med = {k: statistics.median(r[k] for r in rounds)
           for k in rounds[0] if k not in ("round", "load1")}
    print(json.dumps(dict(case="ratio", repeat=repeat, medians=med, cpus=os.cpu_count())),
          flush=True)


def samplers(repeat, attempts=10_000, r_max=200.0, alpha=1.0):
    """"trials" with the cover sampler (default) and the pixel sampler in turn, ``repeat``
    rounds (seed 1 + round for both): per round the time ratio pixels / cover, and the
    filling of both (same law: they agree within the seeds' spread)."""
    rounds = []
    for i in range(repeat):
        load = _load()
        row = {s: run_one(alpha, r_max, s, 1 + i, attempts, 1.0) for s in ("trials", "trials-pixels")}
        rnd = dict(round=i, load1=load, cover_s=row["trials"]["seconds"],
                   pixels_s=row["trials-pixels"]["seconds"],
                   pixels_over_cover=row["trials-pixels"]["seconds"] / row["trials"]["seconds"],
                   cover_filling=row["trials"]["filling"], pixels_filling=row["trials-pixels"]["filling"],
                   cover_placed=row["trials"]["placed"], pixels_placed=row["trials-pixels"]["placed"])
        rounds.append(rnd)
        print(json.dumps(rnd), flush=True)
    med = {k: statistics.median(r[k] for r in rounds) for k in rounds[0]
           if k not in ("round", "load1")}
    print(json.dumps(dict(case="samplers", alpha=alpha, r_max=r_max, repeat=repeat, medians=med,
                          cpus=os.cpu_count())), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["target", "ratio", "samplers", "scaling", "big", "one", "warm"])
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--r-max", type=float, default=200.0)
    ap.add_argument("--strategy", default="free")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--attempts", type=int, default=10_000)
    ap.add_argument("--method", default="random")
    ap.add_argument("--fill", type=float, default=None)
    ap.add_argument("--literal", action="store_true",
                    help="target: also time the trials drawn one by one (the paper's rule as written)")
    ap.add_argument("--sizes", type=float, nargs="+", default=[25.0, 50.0, 100.0, 200.0, 400.0],
                    help="r_max values of the scaling case")
    a = ap.parse_args(argv)
    # compile (or load the numba cache) outside the timed runs
    run_one(1.0, 3.0, "free", 0, 100, 1.0)
    run_one(1.0, 3.0, "trials", 0, 100, 1.0)
    if a.what == "warm":
        return
    if a.what == "target":
        case(1.0, 200.0, "free", a.repeat)
        case(1.0, 200.0, "trials", a.repeat, attempts=a.attempts)
        if a.literal:
            case(1.0, 200.0, "trials-literal", a.repeat, attempts=a.attempts)
    elif a.what == "ratio":
        ratio(a.repeat, attempts=a.attempts)
    elif a.what == "samplers":
        samplers(a.repeat, attempts=a.attempts, r_max=a.r_max, alpha=a.alpha)
    elif a.what == "scaling":
        for rm in a.sizes:
            case(a.alpha, rm, a.strategy, a.repeat)
    elif a.what == "one":
        case(a.alpha, a.r_max, a.strategy, a.repeat, attempts=a.attempts, method=a.method, fill=a.fill)
    elif a.what == "big":
        # one process per case so that peak RSS is that case's own
        subprocess.run([sys.executable, __file__, "one", "--alpha", str(a.alpha), "--r-max", "1500",
                        "--strategy", a.strategy, "--repeat", "1"], check=True)


if __name__ == "__main__":
    main()
