"""Physics checks of transmit/spread/steps against exact results and an independent
simulation (tests/helpers/naive.py).  Tolerances are 4 standard errors of the samples themselves."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

import levyglass as lg
from levyglass.geometry.packing import Packing

from helpers.naive import empty_slab_transmission, rejection_packing


def _slab(seed=1, lx=40.0, ly=60.0):
    radii = [10.0, 8.0, 6.0] + [4.0] * 8 + [2.0] * 30 + [1.0] * 150
    x, y, r = rejection_packing(400, radii, lx, ly, "slab", seed=seed)
    return Packing.from_arrays(x, y, r, lx, ly, "slab")


def _box(seed=2, lx=60.0, ly=60.0):
    radii = [10.0, 8.0, 6.0] + [4.0] * 8 + [2.0] * 30 + [1.0] * 150
    x, y, r = rejection_packing(400, radii, lx, ly, "periodic", seed=seed)
    return Packing.from_arrays(x, y, r, lx, ly, "periodic")


SLAB = _slab()
BOX = _box()


def close(a, ea, b, eb, k=4.0):
    return abs(a - b) <= k * math.hypot(ea, eb)


def test_empty_slab_matches_independent_simulation():
    n = 200_000
    for lx in (0.5, 5.0):
        p = Packing.from_arrays([], [], [], lx, 10.0, "slab")
        t = lg.transmit(p, n, mfp=1.0, seed=11)
        assert t.transmitted + t.reflected + t.lost == n and t.lost == 0
        tn = empty_slab_transmission(lx, 1.0, n, seed=12) / n
        en = math.sqrt(tn * (1 - tn) / n)
        assert close(t.transmission, t.transmission_error, tn, en), (lx, t.transmission, tn)


def test_transmission_goes_to_one_for_thin_slabs():
    ts = []
    for lx in (1e-3, 1e-2, 1e-1, 1.0):
        p = Packing.from_arrays([], [], [], lx, 10.0, "slab")
        ts.append(lg.transmit(p, 50_000, mfp=1.0, seed=3).transmission)
    assert ts[0] > 0.995
    assert ts[0] >= ts[1] >= ts[2] > ts[3]
    # ballistic limit: huge mfp, every ray crosses
    t = lg.transmit(SLAB, 20_000, mfp=1e9, seed=4)
    assert t.transmitted == 20_000 and t.scatterings == 0


def test_every_ray_ends_in_a_packing():
    t = lg.transmit(SLAB, 30_000, mfp=1.0, seed=5)
    assert t.lost == 0
    assert t.transmitted + t.reflected == 30_000
    assert t.time_hist_transmitted.sum() + t.time_underflow[0] + t.time_overflow[0] == t.transmitted
    assert t.time_hist_reflected.sum() + t.time_underflow[1] + t.time_overflow[1] == t.reflected
    assert t.crossings > 0 and t.scatterings > 0
    # transmitted rays need at least lx of path
    lo = np.nonzero(t.time_hist_transmitted)[0][0]
    assert t.time_edges[lo + 1] >= SLAB.lx
    assert t.time_sum_transmitted / t.transmitted > SLAB.lx


def test_empty_box_msd_is_persistent_random_walk():
    p = Packing.from_arrays([], [], [], 40.0, 40.0, "periodic")
    lam = 1.5
    times = np.array([0.0, 0.3, 1.0, 3.0, 10.0, 30.0])
    s = lg.spread(p, 30_000, times, mfp=lam, seed=6)
    exact = 2 * lam * times - 2 * lam ** 2 * (1 - np.exp(-times / lam))
    assert s.lost == 0 and np.all(s.samples == 30_000)
    assert s.msd[0] == 0.0
    err = s.msd_error
    assert np.all(np.abs(s.msd[1:] - exact[1:]) <= 4 * err[1:]), (s.msd, exact, err)
    # r <= t (speed 1) and P(r, t) counts every walker
    assert s.r_dropped == 0 and np.all(s.p_rt.sum(axis=1) == 30_000)
    assert np.all(s.density[2] >= 0)


def test_mean_step_in_periodic_packing_is_mfp_over_turbid_fraction():
    """Uniform position x direction is invariant (speed 1, isotropic scattering), so the
    turbid share of the path is phi and <l> = lambda / phi."""
    lam = 1.0
    st = lg.steps(BOX, 400, mfp=lam, seed=7, duration=3000.0)
    phi = BOX.turbid_fraction
    assert 0.3 < phi < 0.9
    assert close(st.mean, st.mean_error, lam / phi, 0.0, k=5), (st.mean, lam / phi)
    assert st.counts.sum() + st.underflow + st.overflow == st.n
    # in an empty box the steps are exactly Exp(lambda)
    e = Packing.from_arrays([], [], [], 40.0, 40.0, "periodic")
    st = lg.steps(e, 200, mfp=2.0, seed=8, duration=2000.0)
    assert close(st.mean, st.mean_error, 2.0, 0.0)
    ref = np.exp(-st.edges[:-1] / 2.0) - np.exp(-st.edges[1:] / 2.0)
    expct = st.n * ref
    big = expct > 100
    assert np.all(np.abs(st.counts[big] - expct[big]) < 5 * np.sqrt(expct[big]))


def test_disks_lengthen_steps_in_slab():
    st = lg.transmit(SLAB, 20_000, mfp=1.0, seed=9).steps
    assert st.mean > 1.0
    # a step can be much longer than any exponential draw would make it only by crossing disks
    assert st.counts[st.edges[1:] > 15].sum() > 0


def test_transmission_unchanged_by_shift_in_y():
    n = 60_000
    a = lg.transmit(SLAB, n, mfp=1.0, seed=21)
    b = lg.transmit(SLAB.shifted(17.3), n, mfp=1.0, seed=22)
    assert close(a.transmission, a.transmission_error, b.transmission, b.transmission_error)
    # the same seed on the shifted packing gives a different, statistically equal run
    c = lg.transmit(SLAB.shifted(SLAB.ly / 3), n, mfp=1.0, seed=21)
    assert close(a.transmission, a.transmission_error, c.transmission, c.transmission_error)


def _hex_slab(columns=9, rows=2000, R=1.0, gap=1e-4, y0=0.0):
    """Triangular lattice of equal disks, surfaces 1e-4 apart, touching both walls."""
    a = 2 * R + gap
    h = a * math.sqrt(3) / 2
    xs, ys = [], []
    for i in range(columns):
        for j in range(rows):
            xs.append(R + i * h)
            ys.append((j + 0.5 * (i % 2)) * a)
    lx = 2 * R + (columns - 1) * h
    ly = rows * a
    x = np.array(xs)
    x[x + R > lx] = lx - R  # exact wall contact despite rounding
    return Packing.from_arrays(x, np.array(ys), np.full(len(xs), R), lx, ly, "slab")


def test_close_packed_gaps_walls_and_large_coordinates():
    p = _hex_slab()
    assert p.ly > 4.0e3 and (p.x - p.r).min() == 0.0 and (p.x + p.r).max() == p.lx
    assert p.overlaps()[0] == 0
    for inj in ("isotropic", "normal", "lambertian"):
        t = lg.transmit(p, 20_000, mfp=1.0, seed=13, injection=inj)
        assert t.lost == 0 and t.transmitted + t.reflected == 20_000
        assert t.crossings > t.scatterings  # almost every step crosses disks
    big = _hex_slab(columns=5, rows=20_000)  # y up to 4e4
    assert big.ly > 4.0e4
    t = lg.transmit(big, 10_000, mfp=0.3, seed=14)
    assert t.lost == 0 and t.transmitted + t.reflected == 10_000


def test_lost_rays_are_reported(caplog):
    with caplog.at_level(logging.WARNING):
        t = lg.transmit(SLAB, 2000, mfp=0.05, seed=15, max_steps=3)
    assert t.lost > 0
    assert t.transmitted + t.reflected + t.lost == 2000
    assert "lost" in caplog.text


def test_ziggurat_exponential_is_exponential():
    from numba import njit
    from scipy import stats

    from levyglass.rng import stream_states
    from levyglass.transport.kernels import _zexp

    @njit
    def draw(st, n):
        s0, s1, s2, s3 = st[0], st[1], st[2], st[3]
        out = np.empty(n)
        for i in range(n):
            e, s0, s1, s2, s3 = _zexp(s0, s1, s2, s3)
            out[i] = e
        return out

    x = draw(stream_states(3, "zig", 1)[0], 1_000_000)
    assert stats.kstest(x, "expon").pvalue > 1e-4
    # the tail beyond the last layer (7.697) and the mean
    n_tail = int((x > 7.8).sum())
    exp_tail = x.size * math.exp(-7.8)
    assert abs(n_tail - exp_tail) < 5 * math.sqrt(exp_tail)
    assert abs(x.mean() - 1.0) < 4 / math.sqrt(x.size)


@pytest.fixture(scope="module")
def packed():
    """Packings from the geometry engine (close-packing prescription: gaps down to 1e-4)."""
    try:
        slab = lg.pack(1.0, 10, seed=1, method="close")
        box = lg.pack(1.0, 10, seed=2, method="close", boundary="periodic")
    except (ImportError, NotImplementedError) as e:  # pragma: no cover - geometry not built
        pytest.skip(f"levyglass.pack not available: {e}")
    return slab, box


def test_on_packings_from_pack(packed):
    slab, box = packed
    assert slab.overlaps()[0] == 0
    n = 40_000
    t = lg.transmit(slab, n, mfp=1.0, seed=31)
    assert t.lost == 0 and t.transmitted + t.reflected == n
    u = lg.transmit(slab.shifted(0.37 * slab.ly), n, mfp=1.0, seed=32)
    assert close(t.transmission, t.transmission_error, u.transmission, u.transmission_error)
    st = lg.steps(box, 300, mfp=1.0, seed=33, duration=2000.0)
    phi = box.turbid_fraction
    assert close(st.mean, st.mean_error, 1.0 / phi, 0.0, k=5), (st.mean, 1 / phi)
    s = lg.spread(box, 2000, [1.0, 10.0, 100.0], mfp=1.0, seed=34)
    assert s.lost == 0 and np.all(np.diff(s.msd) > 0)


@pytest.mark.slow
def test_slow_empty_slab_and_box_high_statistics():
    """The exact checks again with 10-50x the rays (run with -m slow)."""
    n = 2_000_000
    for lx in (0.3, 3.0, 30.0):
        p = Packing.from_arrays([], [], [], lx, 10.0, "slab")
        t = lg.transmit(p, n, mfp=1.0, seed=41)
        tn = empty_slab_transmission(lx, 1.0, n, seed=42) / n
        assert close(t.transmission, t.transmission_error, tn, math.sqrt(tn * (1 - tn) / n))
    p = Packing.from_arrays([], [], [], 200.0, 200.0, "periodic")
    times = np.array([0.5, 2.0, 8.0, 32.0, 128.0])
    s = lg.spread(p, 300_000, times, mfp=1.0, seed=43)
    exact = 2 * times - 2 * (1 - np.exp(-times))
    assert np.all(np.abs(s.msd - exact) <= 4 * s.msd_error)
