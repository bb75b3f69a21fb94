"""Golden digests: SHA-256 of packings and transport results for a fixed matrix of cases.

Why this file exists: refactors of the packing and transport kernels must leave every
result bit for bit the same.  ``tests/golden/test_golden.py`` recomputes these digests and compares
them with ``digests.json``; a change that alters a result on purpose regenerates the file
with ``python tests/golden/make.py`` and says why in its commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
#: stats that measure time, not what was computed
_CLOCK = {"seconds", "seconds_total"}


def _h(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def packing_cases():
    """(name, pack keywords): disks: seeds x strategies x methods x boundaries, fixed filling;
    spheres: both boundaries, fixed filling."""
    out = []
    for seed in (1, 2):
        for strategy in ("trials", "free"):
            for method in ("random", "close", "roll"):
                for boundary in ("slab", "periodic"):
                    kw = dict(alpha=1.0, r_max=8.0, rs=4.0, aspect=2.0, boundary=boundary,
                              method=method, strategy=strategy, seed=seed)
                    if strategy == "trials":  # "free" makes no trials: pack() refuses attempts
                        kw["attempts"] = 2000
                    out.append((f"{strategy}-{method}-{boundary}-s{seed}", kw))
    out.append(("trials-fill0.7-s3", dict(alpha=0.8, r_max=12.0, fill=0.7, seed=3)))
    out.append(("trials-alpha2.8-s4", dict(alpha=2.8, r_max=10.0, seed=4)))
    # spheres (dim=3): both boundaries, maximal and fixed filling by volume
    for boundary in ("slab", "periodic"):
        out.append((f"3d-trials-{boundary}-s1", dict(alpha=1.0, r_max=8.0, rs=4.0, aspect=1.0, dim=3,
                                                     boundary=boundary, attempts=2000, seed=1)))
    out.append(("3d-trials-fill0.3-s3", dict(alpha=0.8, r_max=6.0, fill=0.3, dim=3, seed=3)))
    return out


def packing_digest(p) -> dict:
    stats = {k: v for k, v in sorted(p.stats.items()) if k not in _CLOCK}
    xyr = _h(p.x, p.y, p.r) if p.dim == 2 else _h(p.x, p.y, p.z, p.r)
    return {"xyr": xyr,
            "stats": hashlib.sha256(json.dumps(stats, sort_keys=True, default=str).encode()).hexdigest()}


def transport_cases():
    """(name, function, keywords) on one slab and one periodic packing of disks and of spheres,
    1 and 2 threads."""
    out = []
    for seed in (5, 6):
        for workers in (1, 2):
            out.append((f"transmit-s{seed}-w{workers}", "transmit",
                        dict(n_rays=3000, mfp=1.0, seed=seed, workers=workers)))
            out.append((f"spread-s{seed}-w{workers}", "spread",
                        dict(n_walkers=500, times=[10.0, 100.0], mfp=1.0, seed=seed, workers=workers)))
            out.append((f"transmit3d-s{seed}-w{workers}", "transmit3d",
                        dict(n_rays=2000, mfp=1.0, seed=seed, workers=workers)))
            out.append((f"spread3d-s{seed}-w{workers}", "spread3d",
                        dict(n_walkers=300, times=[10.0, 100.0], mfp=1.0, seed=seed, workers=workers)))
    return out


#: The tallies a transport digest hashes, in this order: attributes of the result objects
#: (:class:`levyglass.Transmission`, :class:`levyglass.Spread`).  Integer counts are hashed
#: as one int64 array, float sums as one float64 array, then each array as it is; the
#: dataset layout (variable names, attributes) does not enter, so renaming what
#: ``to_dataset`` writes leaves the digests as they are.
TRANSMISSION_TALLIES = (
    ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
     "step_underflow", "step_overflow", "step_count"),
    ("time_sum_transmitted", "time_sum_reflected", "step_sum", "step_sum2", "mfp"),
    ("time_edges", "time_hist_transmitted", "time_hist_reflected", "time_underflow",
     "time_overflow", "step_edges", "step_hist"),
)
SPREAD_TALLIES = (
    ("n_walkers", "lost", "scatterings", "r_dropped"),
    ("mfp",),
    ("times", "samples", "sum_r2", "sum_r4", "r_edges", "p_rt"),
)


def transport_digest(res) -> str:
    """SHA-256 of a transport result's tallies (:data:`TRANSMISSION_TALLIES` or
    :data:`SPREAD_TALLIES`, by the result's type), independent of any file layout."""
    ints, floats, arrays = (SPREAD_TALLIES if hasattr(res, "n_walkers") else TRANSMISSION_TALLIES)
    return _h(np.array([getattr(res, k) for k in ints], dtype=np.int64),
              np.array([getattr(res, k) for k in floats], dtype=np.float64),
              *(getattr(res, k) for k in arrays))


def compute() -> dict:
    import levyglass as lg

    out = {"packings": {}, "transport": {}}
    for name, kw in packing_cases():
        out["packings"][name] = packing_digest(lg.pack(**kw))
    slab = lg.pack(1.0, 10.0, rs=4.0, aspect=2.0, seed=7)
    box = lg.pack(1.0, 10.0, rs=4.0, aspect=1.0, boundary="periodic", seed=8)
    slab3 = lg.pack(1.0, 6.0, rs=4.0, aspect=1.0, dim=3, seed=9)
    box3 = lg.pack(1.0, 6.0, rs=4.0, aspect=1.0, dim=3, boundary="periodic", seed=10)
    run = {"transmit": (lg.transmit, slab), "spread": (lg.spread, box),
           "transmit3d": (lg.transmit, slab3), "spread3d": (lg.spread, box3)}
    for name, fn, kw in transport_cases():
        f, packing = run[fn]
        res = f(packing, **kw)
        out["transport"][name] = transport_digest(res)
    return out


if __name__ == "__main__":
    d = compute()
    (HERE / "digests.json").write_text(json.dumps(d, indent=1, sort_keys=True) + "\n")
    print(f"wrote {HERE / 'digests.json'}: {len(d['packings'])} packings, {len(d['transport'])} transport",
          file=sys.stderr)
