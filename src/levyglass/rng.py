"""Random streams that do not depend on threads or workers.

Why this module exists: numba's ``np.random`` inside ``prange`` keeps one state per
thread, so results would change with the number of threads.  levyglass instead gives
every *chunk of work* (a batch of rays, a packing) its own xoshiro256** stream, seeded
from ``numpy.random.SeedSequence(seed, spawn_key=key)``.  A chunk always sees the same
numbers, whichever thread runs it, so a seed fixes every result.

The kernels here are tiny ``@njit`` functions operating on a ``uint64[4]`` state view.
"""

from __future__ import annotations

import hashlib
import secrets

import numpy as np
from numba import njit, uint64

__all__ = [
    "resolve_seed",
    "derive_seed",
    "key_to_ints",
    "stream_states",
    "next_u64",
    "next_double",
]

_MASK32 = (1 << 32) - 1
#: 2**-53: a 53-bit integer times this is a double uniform on [0, 1).
INV_2_53 = 1.0 / 9007199254740992.0


#: Fresh seeds (and seeds drawn from a Generator) are below 2**53: every JSON reader,
#: spreadsheet and netCDF attribute keeps them exactly (a float64 holds every integer up
#: to 2**53).
FRESH_SEED_BITS = 53


def resolve_seed(seed) -> int:
    """Turn ``seed`` (None, int or Generator) into a non-negative int that is recorded.

    ``None`` draws 53 bits of fresh OS entropy; the drawn value is returned so that the run
    can be repeated exactly from its output file (and from what ``jq`` or a spreadsheet
    shows of it: it is below 2**53).  A Generator gives a draw below 2**53 too.  An integer
    is used as given (any size; old files with 128-bit seeds still repeat).
    """
    if seed is None:
        return secrets.randbits(FRESH_SEED_BITS)
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**FRESH_SEED_BITS))
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be None, a non-negative integer or a numpy Generator, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def derive_seed(root_seed: int, key) -> int:
    """The seed of the task ``key`` under ``root_seed``: the top 53 bits of
    ``SeedSequence(root_seed, spawn_key=key_to_ints(key))``.

    The one derivation of a seed from another: a sweep's tasks, the packings its tasks
    build (key :func:`levyglass.experiments.tasks.packing_key`) and ``levyglass geometry``
    all use it, so the same root seed and key give the same packing everywhere.  Below
    2**53, like every seed levyglass records (exact in JSON, spreadsheets and netCDF)."""
    ss = np.random.SeedSequence(int(root_seed), spawn_key=key_to_ints(key))
    return int(ss.generate_state(1, dtype=np.uint64)[0]) >> (64 - FRESH_SEED_BITS)


def key_to_ints(key) -> tuple[int, ...]:
    """A stable tuple of 32-bit ints for a task key (str, int or tuple of those).

    Uses SHA-256, never Python's salted ``hash``, so keys are stable across processes.
    """
    if isinstance(key, (tuple, list)):
        out: list[int] = []
        for k in key:
            out.extend(key_to_ints(k))
        return tuple(out)
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        k = int(key)
        if k < 0:
            raise ValueError("integer keys must be non-negative")
        parts = []
        while True:
            parts.append(k & _MASK32)
            k >>= 32
            if k == 0:
                break
        return tuple(parts)
    h = hashlib.sha256(str(key).encode("utf-8")).digest()
    return tuple(int.from_bytes(h[i : i + 4], "little") for i in range(0, 16, 4))


def stream_states(seed: int, key, n: int) -> np.ndarray:
    """``(n, 4)`` uint64 xoshiro256** states for chunks ``0..n-1`` of task ``key``.

    Chunk ``i`` is seeded from ``SeedSequence(seed, spawn_key=key_to_ints(key) + (i,))``.
    """
    base = key_to_ints(key)
    out = np.empty((n, 4), dtype=np.uint64)
    for i in range(n):
        ss = np.random.SeedSequence(seed, spawn_key=base + (i,))
        st = ss.generate_state(4, dtype=np.uint64)
        if not st.any():  # the all-zero state is the one forbidden state
            st[0] = 1
        out[i] = st
    return out


@njit(cache=True, nogil=True, inline="always")
def _rotl(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True, nogil=True, inline="always")
def xoshiro_step(s0, s1, s2, s3):
    """One xoshiro256** step on a state held in locals: (bits, s0, s1, s2, s3).

    The same stream as :func:`next_u64`; for hot loops, which keep the state in registers
    and write it back to its array once."""
    result = _rotl(s1 * uint64(5), 7) * uint64(9)
    t = s1 << uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    return result, s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def store_state(s, s0, s1, s2, s3):
    """Write a state held in locals (see :func:`xoshiro_step`) back to its array."""
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3


@njit(cache=True, nogil=True, inline="always")
def bits_to_double(bits):
    """A double uniform on [0, 1) from the top 53 of 64 random bits."""
    return float(bits >> uint64(11)) * INV_2_53


@njit(cache=True, nogil=True, _nrt=False)
def next_u64(s):
    """Advance the xoshiro256** state ``s`` (uint64[4]) and return 64 random bits.

    These three are compiled without reference counting: a caller's hot loop would
    otherwise incref and decref ``s`` at every draw."""
    result = _rotl(s[1] * uint64(5), 7) * uint64(9)
    t = s[1] << uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@njit(cache=True, nogil=True, _nrt=False)
def next_double(s):
    """A double uniform on [0, 1) with 53 random bits."""
    return float(next_u64(s) >> uint64(11)) * INV_2_53

