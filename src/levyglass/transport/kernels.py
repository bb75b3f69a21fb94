"""The walker loops of rays and walkers in Lévy packings (paper §II, Fig. 2), written once
for every dimension.

Why this module exists: the paper's runs need ~10^11 scattering events, so the walk is
compiled and kept tight.  The loops here take a few records (:mod:`.records`: the cells a
ray walks, the disks, the walk's settings, the bins, the tallies) and write plain tallies;
the Python side (:mod:`levyglass.transport.observables`) validates, builds the records,
splits work into chunks and reduces.  What depends on the dimension -- the first disk hit,
the advance through disks, drawing a direction, the walls and wraps -- they call by name
from :mod:`levyglass.transport.dimension`, which resolves it at compile time to the
dimension's module (:mod:`levyglass.transport.plane` in 2D).

The dynamics.  A walker at a scattering point draws ``s ~ Exp(mean mfp)`` and an
isotropic direction, then moves straight.  Only the path in the turbid region consumes
``s``; every disk met on the way is crossed ballistically along its chord (``l = s + s̄``).
So a step is one straight segment; it ends in the turbid region after ``s`` of turbid
path, or at a wall of a slab (x = 0 reflection, x = lx transmission).

Random numbers: each chunk of walkers owns a xoshiro256** state (see :mod:`levyglass.rng`);
the generator is inlined on local variables (the same stream as ``rng.next_u64``).
Exponentials come from a ziggurat (exact, no logarithm in ~99% of draws).

Speed notes: the kernels that loop run with ``_nrt=False`` (they allocate nothing), so no
reference counts are touched in the hot loop -- with them, atomic increments on shared
array headers cost a quarter of the time on one core and serialised two threads.  The
records are passed as their fields (no copy) and every step is inlined.  Tallies of the
slab loop live in locals and are written once per chunk; histogram bins come from a
bit-level log.  Measured alternatives that did not pay: a 4-wide vector test of padded
blocks of disks, a branch-free scalar test, float32 tables, fused multiply-adds.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir as llvmir
from numba import njit, types, uint64
from numba.core.extending import intrinsic

from ..rng import INV_2_53, bits_to_double, xoshiro_step
from .dimension import (advance, displaced_norm2, entry_point, injected_direction, moved,
                        origin, record_point, scattered_direction, turbid_point, unwrap,
                        wrap_box, wrap_slab)
from .records import ST_ENTRY_WALL, ST_FAR_WALL, ST_SCATTER, ST_STUCK

__all__ = [
    "C_TRANSMITTED", "C_REFLECTED", "C_LOST", "C_SCATTER", "C_CROSS", "C_STEPS", "C_RDROP",
    "C_NCOUNT", "F_STEP_SUM", "F_STEP_SUM2", "F_TIME_T", "F_TIME_R", "F_NSUM",
    "transmit_chunk", "spread_chunk", "path_chunk",
]

# slots of the per-chunk int64 counter array
C_TRANSMITTED = 0
C_REFLECTED = 1
C_LOST = 2
C_SCATTER = 3
C_CROSS = 4  # disk crossings
C_STEPS = 5  # completed scatter-to-scatter steps tallied in the step histogram
C_RDROP = 6  # spread samples with r outside the r_edges range
C_NCOUNT = 8

# slots of the per-chunk float64 sums
F_STEP_SUM = 0
F_STEP_SUM2 = 1
F_TIME_T = 2
F_TIME_R = 3
F_NSUM = 4

# ---------------------------------------------------------------------------- rng
# xoshiro256** on local state (the stream of levyglass.rng.next_u64) and [0, 1) from 53 bits
_xo = xoshiro_step
_u01 = bits_to_double


def _zig_tables():
    """Marsaglia-Tsang ziggurat tables for the unit exponential, 256 layers, with the
    magnitude drawn from 53 bits (``ke`` scaled by 2^53, ``we`` by 2^-53)."""
    de = 7.69711747013104972
    ve = 3.949659822581572e-3
    m = 2.0 ** 53
    ke = np.zeros(256, dtype=np.uint64)
    we = np.zeros(256)
    fe = np.zeros(256)
    q = ve / np.exp(-de)
    ke[0] = np.uint64((de / q) * m)
    ke[1] = 0
    we[0] = q / m
    we[255] = de / m
    fe[0] = 1.0
    fe[255] = np.exp(-de)
    tde = de
    for i in range(254, 0, -1):
        tde = -np.log(ve / tde + np.exp(-tde))
        ke[i + 1] = np.uint64((tde / de) * m)
        de = tde
        fe[i] = np.exp(-tde)
        we[i] = tde / m
    return ke, we, fe


_ZKE, _ZWE, _ZFE = _zig_tables()
_ZR = 7.69711747013104972


@njit(cache=True, nogil=True)
def _exp_tail(iz, jz, s0, s1, s2, s3):
    """The rare branch of the ziggurat (about 1% of draws)."""
    while True:
        if iz == 0:
            bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
            return _ZR - np.log((float(bits >> uint64(11)) + 1.0) * INV_2_53), s0, s1, s2, s3
        x = float(jz) * _ZWE[iz]
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        if _ZFE[iz] + _u01(bits) * (_ZFE[iz - 1] - _ZFE[iz]) < np.exp(-x):
            return x, s0, s1, s2, s3
        bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
        iz = int(bits & uint64(255))
        jz = bits >> uint64(11)
        if jz < _ZKE[iz]:
            return float(jz) * _ZWE[iz], s0, s1, s2, s3


@njit(cache=True, nogil=True, inline="always")
def _zexp(s0, s1, s2, s3):
    """A unit exponential by the ziggurat (exact; no logarithm in ~99% of draws): layer
    from the low 8 bits, magnitude from the top 53."""
    bits, s0, s1, s2, s3 = _xo(s0, s1, s2, s3)
    iz = int(bits & uint64(255))
    jz = bits >> uint64(11)
    if jz < _ZKE[iz]:
        return float(jz) * _ZWE[iz], s0, s1, s2, s3
    return _exp_tail(iz, jz, s0, s1, s2, s3)


@intrinsic
def _f64_bits(typingctx, x):
    """The bits of a float64 as an int64 (a bitcast)."""
    if not isinstance(x, types.Float) or x.bitwidth != 64:
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], llvmir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bits_f64(typingctx, b):
    """The float64 with the bits of an int64 (a bitcast)."""
    if not isinstance(b, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], llvmir.DoubleType())

    return types.float64(types.int64), codegen


_LN2 = 0.6931471805599453


@njit(cache=True, nogil=True, inline="always")
def _approx_log(v):
    """``log(v)`` to within 1e-3 for a positive normal float64, without a libm call: the
    exponent from the bits plus a cubic in the mantissa."""
    bits = _f64_bits(v)
    e = (bits >> 52) - 1023
    t = _bits_f64((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000) - 1.0
    return (e + t + t * (1.0 - t) * (0.42086454 - 0.15638611 * t)) * _LN2


@njit(cache=True, nogil=True, inline="always")
def _logbin(v, lo, inv, nb, edges):
    """Bin of ``v`` on the log-spaced ``edges`` (nb + 1 of them): 0 underflow, 1..nb the
    bins ``[edges[k-1], edges[k])``, nb + 1 overflow.  An approximate log
    (:func:`_approx_log`) gives the bin (almost always exactly, else to within one), then
    comparisons with ``edges`` make it exact."""
    if not (v >= edges[0]):
        return 0
    if v >= edges[nb]:
        return nb + 1
    k = int((_approx_log(v) - lo) * inv)
    if k < 0:
        k = 0
    elif k > nb - 1:
        k = nb - 1
    while v < edges[k]:
        k -= 1
    while v >= edges[k + 1]:
        k += 1
    return k + 1


# ---------------------------------------------------------------------------- slab rays
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def transmit_chunk(state, n_rays, cells, walk, time_bins, step_bins, tallies):
    """Run ``n_rays`` rays through a slab from one xoshiro state (``state``, uint64[4],
    advanced in place).

    ``cells`` (:class:`~.records.RayCells`) is what they walk, ``walk``
    (:class:`~.records.Walk`) their settings (its ``path`` of 0 rows: nothing recorded;
    the kernel allocates nothing, so it runs without reference counting).  Tallies
    (:class:`~.records.SlabTallies`, added to, never reset): the ``C_*`` counts and
    ``F_*`` sums, the exit-time histograms on ``time_bins`` and the step-length histogram
    on ``step_bins`` (:class:`~.records.LogBins`) of complete scatter-to-scatter steps
    (the injection step and a step cut by a wall are not complete and are left out).
    """
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    mfp = walk.mfp
    max_steps = walk.max_steps
    time_transmitted = tallies.time_transmitted
    time_reflected = tallies.time_reflected
    step_hist = tallies.steps
    # tallies in locals: no memory traffic (or false sharing) in the hot loop
    n_tr = 0
    n_re = 0
    n_lost = 0
    n_sc = 0
    n_cross = 0
    n_steps = 0
    f_l = 0.0
    f_l2 = 0.0
    f_tt = 0.0
    f_tr = 0.0
    offset = origin(cells)
    stop = walk.stop
    for ray in range(n_rays):
        if stop[0] != 0:  # Ctrl-C: the tallies are discarded
            break
        position, s0, s1, s2, s3 = entry_point(cells, s0, s1, s2, s3)
        direction, inverse, s0, s1, s2, s3 = injected_direction(cells, walk.injection,
                                                                s0, s1, s2, s3)
        t = 0.0
        nsc = 0
        while True:
            e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
            s = e * mfp
            position, l, st, nc, _ = advance(cells, position, direction, inverse, s, True,
                                             walk.max_cross, walk.path, 0, offset)
            n_cross += nc
            t += l
            if st == ST_FAR_WALL:
                n_tr += 1
                time_transmitted[_logbin(t, time_bins.log_lo, time_bins.per_log,
                                         time_bins.n_bins, time_bins.edges)] += 1
                f_tt += t
                break
            if st == ST_ENTRY_WALL:
                n_re += 1
                time_reflected[_logbin(t, time_bins.log_lo, time_bins.per_log,
                                       time_bins.n_bins, time_bins.edges)] += 1
                f_tr += t
                break
            if st == ST_STUCK:
                n_lost += 1
                break
            # scattering in the turbid region
            nsc += 1
            if nsc > 1:  # the injection step does not start at a scattering
                step_hist[_logbin(l, step_bins.log_lo, step_bins.per_log, step_bins.n_bins,
                                  step_bins.edges)] += 1
                n_steps += 1
                f_l += l
                f_l2 += l * l
            position = wrap_slab(cells, position)
            if nsc >= max_steps:
                n_lost += 1
                break
            direction, inverse, s0, s1, s2, s3 = scattered_direction(cells, s0, s1, s2, s3)
        n_sc += nsc
    counts = tallies.counts
    sums = tallies.sums
    counts[C_TRANSMITTED] += n_tr
    counts[C_REFLECTED] += n_re
    counts[C_LOST] += n_lost
    counts[C_SCATTER] += n_sc
    counts[C_CROSS] += n_cross
    counts[C_STEPS] += n_steps
    sums[F_STEP_SUM] += f_l
    sums[F_STEP_SUM2] += f_l2
    sums[F_TIME_T] += f_tt
    sums[F_TIME_R] += f_tr
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3


# ---------------------------------------------------------------------------- periodic walkers
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def spread_chunk(state, n_walkers, cells, disks, walk, sampling, step_bins, tallies):
    """Run ``n_walkers`` walkers in a periodic box, from points uniform in the turbid
    region (``disks``, :class:`~.records.Disks`), sampling unwrapped displacements at
    ``sampling.times`` (increasing, >= 0), mid-flight included (a step is one straight
    segment).

    Adds to ``tallies`` (:class:`~.records.SpreadTallies`): per time the walkers sampled,
    the sums of r^2 and r^4, the counts of r = |displacement| in ``[r_edges[k],
    r_edges[k+1])`` (the last bin closed; r beyond is dropped and counted in
    ``counts[C_RDROP]``), the step histogram on ``step_bins`` and the counts and sums.
    """
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    times = sampling.times
    r_edges = sampling.r_edges
    counts = tallies.counts
    sums = tallies.sums
    samples = tallies.samples
    sum_r2 = tallies.sum_r2
    sum_r4 = tallies.sum_r4
    r_hist = tallies.r_hist
    step_hist = tallies.steps
    mfp = walk.mfp
    max_steps = walk.max_steps
    ntimes = times.shape[0]
    nrb = r_edges.shape[0] - 1
    rhi = r_edges[nrb]
    stop = walk.stop
    for w in range(n_walkers):
        if stop[0] != 0:
            break
        position, s0, s1, s2, s3 = turbid_point(cells, disks, s0, s1, s2, s3)
        displacement = origin(cells)  # unwrapped, at the current scattering point
        t = 0.0
        k = 0
        nsc = 0
        lost = False
        while k < ntimes:
            direction, inverse, s0, s1, s2, s3 = scattered_direction(cells, s0, s1, s2, s3)
            e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
            s = e * mfp
            end, l, st, nc, _ = advance(cells, position, direction, inverse, s, False,
                                        walk.max_cross, walk.path, 0, displacement)
            counts[C_CROSS] += nc
            if st == ST_STUCK:
                lost = True
                break
            while k < ntimes and times[k] <= t + l:
                rr2 = displaced_norm2(displacement, times[k] - t, direction)
                samples[k] += 1
                sum_r2[k] += rr2
                sum_r4[k] += rr2 * rr2
                rad = np.sqrt(rr2)
                if rad >= r_edges[0] and rad <= rhi:
                    b = np.searchsorted(r_edges, rad, side="right") - 1
                    if b >= nrb:
                        b = nrb - 1
                    r_hist[k, b] += 1
                else:
                    counts[C_RDROP] += 1
                k += 1
            t += l
            displacement = moved(displacement, l, direction)
            position = wrap_box(cells, end)
            nsc += 1
            if nsc > 1:
                step_hist[_logbin(l, step_bins.log_lo, step_bins.per_log, step_bins.n_bins,
                                  step_bins.edges)] += 1
                counts[C_STEPS] += 1
                sums[F_STEP_SUM] += l
                sums[F_STEP_SUM2] += l * l
            if nsc >= max_steps and k < ntimes:
                lost = True
                break
            if (nsc & 1023) == 0 and stop[0] != 0:  # Ctrl-C, polled every 1024 steps
                break
        counts[C_SCATTER] += nsc
        if lost:
            counts[C_LOST] += 1
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3


@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def path_chunk(state, cells, disks, walk, slab):
    """Path of one walker (``slab``: injected ray until it leaves; periodic: walker from
    the turbid region) until it ends or ``walk.path`` (k, d) is full; unwrapped points.
    Returns the number of points."""
    s0 = state[0]
    s1 = state[1]
    s2 = state[2]
    s3 = state[3]
    path = walk.path
    nmax = path.shape[0]
    offset = origin(cells)
    if slab:
        position, s0, s1, s2, s3 = entry_point(cells, s0, s1, s2, s3)
        direction, inverse, s0, s1, s2, s3 = injected_direction(cells, walk.injection,
                                                                s0, s1, s2, s3)
    else:
        position, s0, s1, s2, s3 = turbid_point(cells, disks, s0, s1, s2, s3)
        direction, inverse, s0, s1, s2, s3 = scattered_direction(cells, s0, s1, s2, s3)
    npath = record_point(path, 0, position, offset)
    while npath < nmax:
        e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
        s = e * walk.mfp
        position, l, st, nc, npath = advance(cells, position, direction, inverse, s, slab,
                                             walk.max_cross, path, npath, offset)
        if npath < nmax:
            npath = record_point(path, npath, position, offset)
        if st != ST_SCATTER:
            break
        position, offset = unwrap(cells, position, offset, slab)
        direction, inverse, s0, s1, s2, s3 = scattered_direction(cells, s0, s1, s2, s3)
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3
    return npath
