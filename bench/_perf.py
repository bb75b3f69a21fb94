"""Samples of this process by ``perf``, attributed to numba functions (for bench/perf_*.py).

Why this module exists: numba's JIT code has no symbols for ``perf``, so a profile shows only
addresses. :func:`jit_symbols` takes the function addresses from the LLVM modules of
compiled dispatchers (their numba cache must be fresh, so that the modules are at hand), and
:func:`sample_self` records this process's threads for some seconds and counts the samples
by the function whose code holds them (functions LLVM inlines count in their caller).
"""

from __future__ import annotations

import bisect
import collections
import os
import re
import subprocess


def jit_symbols(dispatchers):
    """(address, LLVM name) of every function defined in the final modules of the
    dispatchers' compiled overloads, sorted by address."""
    items = set()
    for disp in dispatchers:
        for cres in disp.overloads.values():
            lib = cres.library
            for f in lib._final_module.functions:
                if not f.is_declaration:
                    addr = lib._codegen._engine.get_function_address(f.name)
                    if addr:
                        items.add((addr, f.name))
    return sorted(items)


def sample_self(seconds, items, own, outdir, freq=999, span=200_000):
    """Record this process with ``perf record -F freq`` for ``seconds`` and count the
    samples by function: a name matching the regular expression ``own`` is shortened to its
    first group (the Python name), others to the name numba mangled, '?' for code outside
    ``items``.  Returns (Counter, samples)."""
    data = os.path.join(outdir, "perf.data")
    subprocess.run(["perf", "record", "-F", str(freq), "-p", str(os.getpid()), "-o", data, "--",
                    "sleep", str(seconds)], check=True, capture_output=True)
    out = subprocess.run(["perf", "script", "-i", data, "-F", "ip"], check=True,
                         capture_output=True, text=True).stdout.split()
    addrs = [x for x, _ in items]
    cnt = collections.Counter()
    for tok in out:
        ip = int(tok, 16)
        i = bisect.bisect_right(addrs, ip) - 1
        name = items[i][1] if i >= 0 and ip - addrs[i] < span else "?"
        m = re.search(own, name) or re.search(r"\d([A-Za-z_]+)B\d", name)
        cnt[m.group(1) if m else name[:50]] += 1
    return cnt, len(out)
