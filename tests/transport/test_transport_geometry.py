"""The ray/disk machinery of the transport kernels against brute force (tests/helpers/naive.py):
which disks a straight segment crosses and with which chords, including tangent and
near-tangent rays, the periodic wraps, close gaps and large coordinates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from levyglass.geometry.index import point_in_disk
from levyglass.geometry.packing import Packing
from levyglass.transport.plane import disk_table, trace_segment

from helpers.naive import rejection_packing, segment_disks

SETTINGS = settings(deadline=None, max_examples=150, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


def _packing(boundary, seed, lx=60.0, ly=48.0, radii=None, gap=0.0, origin=0.0):
    if radii is None:
        radii = [12.0, 9.0, 7.0] + [4.0] * 6 + [2.0] * 15 + [1.0] * 40
    x, y, r = rejection_packing(300, radii, lx, ly, boundary, seed=seed, gap=gap)
    return Packing.from_arrays(x, y, r, lx, ly, boundary)


PACKINGS = {
    "slab": _packing("slab", 1),
    "periodic": _packing("periodic", 2),
    "narrow": _packing("periodic", 3, lx=30.0, ly=27.0, radii=[6.0, 5.0, 3.0] + [1.0] * 20),
}


def trace(p, px, py, ux, uy, length, m=4096):
    oj = np.empty(m, dtype=np.int64)
    ot = np.empty((m, 2))
    n = trace_segment((px, py), (ux, uy), length, disk_table(p.centers, p.r), p.index, oj, ot)
    assert n <= m
    return [(ot[i, 0], ot[i, 1], int(oj[i])) for i in range(n)]


def outside(p, px, py):
    return point_in_disk(px, py, p.centers, p.r, p.index) < 0


def compare(p, px, py, ux, uy, length, tol=1e-7):
    got = trace(p, px, py, ux, uy, length)
    ref = segment_disks(px, py, ux, uy, length, p.x, p.y, p.r, p.lx, p.ly, p.periodic_x)
    # every clear crossing of the reference is found, with its chord
    used = set()
    for t1, t2, j, d in ref:
        marginal = d < 1e-9 * p.r[j] ** 2 or abs(t1 - length) < tol or t1 < tol
        hit = [i for i, (a, b, jj) in enumerate(got) if jj == j and abs(a - t1) < tol * max(1, t1)]
        if marginal and not hit:
            continue
        assert hit, f"missed disk {j} at t={t1} (d={d}); got {got}"
        a, b, _ = got[hit[0]]
        assert abs((b - a) - (t2 - t1)) < tol * max(1.0, t2), (b - a, t2 - t1)
        used.add(hit[0])
    # and nothing else, except marginal (tangent) ones
    for i, (a, b, j) in enumerate(got):
        if i in used:
            continue
        assert b - a < 1e-4, f"spurious crossing of disk {j} at t={a}, chord {b - a}"
    # crossings are ordered and do not overlap
    for (a0, b0, _), (a1, b1, _) in zip(got, got[1:]):
        assert a1 >= b0 - 1e-9
    return got, ref


angles = st.floats(0.0, 2 * math.pi, allow_nan=False)


@pytest.mark.parametrize("name", sorted(PACKINGS))
@SETTINGS
@given(fx=st.floats(0, 1), fy=st.floats(0, 1), theta=angles, length=st.floats(0.0, 200.0))
def test_segment_matches_brute_force(name, fx, fy, theta, length):
    p = PACKINGS[name]
    px, py = fx * p.lx * (1 - 1e-12), fy * p.ly * (1 - 1e-12)
    if not outside(p, px, py):
        return
    compare(p, px, py, math.cos(theta), math.sin(theta), length)


@pytest.mark.parametrize("name", sorted(PACKINGS))
@SETTINGS
@given(fx=st.floats(0, 1), fy=st.floats(0, 1), j=st.integers(0, 10**6), side=st.sampled_from([-1, 1]),
       eps=st.sampled_from([0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6]))
def test_tangent_and_near_tangent(name, fx, fy, j, side, eps):
    """Rays aimed exactly (or within eps) at the tangent of a chosen disk."""
    p = PACKINGS[name]
    px, py = fx * p.lx * (1 - 1e-12), fy * p.ly * (1 - 1e-12)
    if not outside(p, px, py):
        return
    j = j % p.n
    # nearest image of the centre
    cx_ = p.x[j] + (p.lx * round((px - p.x[j]) / p.lx) if p.periodic_x else 0.0)
    cy_ = p.y[j] + p.ly * round((py - p.y[j]) / p.ly)
    dx, dy = cx_ - px, cy_ - py
    dist = math.hypot(dx, dy)
    if dist <= p.r[j] * (1 + 1e-9):
        return
    a = math.atan2(dy, dx) + side * (math.asin(p.r[j] / dist) + eps)
    compare(p, px, py, math.cos(a), math.sin(a), dist * 2)


def test_y_wrap_long_segment_crosses_every_image():
    """A vertical segment many periods long crosses the same disk once per period."""
    p = Packing.from_arrays([10.0], [3.0], [2.0], 20.0, 10.0, "slab")
    got = trace(p, 10.5, 0.0, 0.0, 1.0, 95.0)
    ref = segment_disks(10.5, 0.0, 0.0, 1.0, 95.0, p.x, p.y, p.r, p.lx, p.ly, False)
    assert len(got) == len(ref) == 10
    chord = 2 * math.sqrt(4 - 0.25)
    for (a, b, j), (t1, t2, jj, _) in zip(got, ref):
        assert j == jj == 0
        assert abs(a - t1) < 1e-9 and abs(b - a - chord) < 1e-9
    # and downwards, starting across the y = 0 seam
    got = trace(p, 10.5, 9.99, 0.0, -1.0, 26.0)
    ref = segment_disks(10.5, 9.99, 0.0, -1.0, 26.0, p.x, p.y, p.r, p.lx, p.ly, False)
    assert [g[2] for g in got] == [r_[2] for r_ in ref] and len(got) == 3


def test_close_gaps_and_large_coordinates():
    """Disks 1e-4 apart in a row at x ~ 4e4: a ray along the row crosses each exactly once."""
    n = 40
    r = 1.0
    gap = 1e-4
    x = 4.0e4 - 100 + np.arange(n) * (2 * r + gap)
    y = np.full(n, 20.0)
    p = Packing.from_arrays(x, y, np.full(n, r), 4.0e4, 4.0e4 / 8, "slab")
    for off in (0.0, 0.3, 0.999, -0.7):
        py = 20.0 + off
        got = trace(p, x[0] - 5, py, 1.0, 0.0, 200.0)
        assert [g[2] for g in got] == list(range(n))
        chord = 2 * math.sqrt(r * r - off * off)
        assert np.allclose([b - a for a, b, _ in got], chord, atol=1e-8)
        gaps = [got[i + 1][0] - got[i][1] for i in range(n - 1)]
        assert min(gaps) > 0


def test_mean_chord_isotropic_lines():
    """Isotropic uniform lines hitting a disk have mean chord pi R / 2 (Cauchy)."""
    rng = np.random.default_rng(7)
    R = 3.0
    p = Packing.from_arrays([29.0], [0.5], [R], 60.0, 40.0, "periodic")  # straddles both seams? y seam
    ch = []
    for _ in range(4000):
        th = rng.uniform(0, 2 * np.pi)
        d = rng.uniform(-R, R)
        ux, uy = math.cos(th), math.sin(th)
        # start 10 R before the closest point, offset d perpendicular
        qx = 29.0 + d * -uy - 10 * R * ux
        qy = 0.5 + d * ux - 10 * R * uy
        qx, qy = qx % 60.0, qy % 40.0
        got = trace(p, qx, qy, ux, uy, 20 * R)
        assert len(got) <= 1
        ch.append(got[0][1] - got[0][0] if got else 0.0)
    ch = np.array(ch)
    se = ch.std(ddof=1) / math.sqrt(ch.size)
    assert abs(ch.mean() - math.pi * R / 2) < 4 * se
    # and every chord is the exact one for its offset: 2 sqrt(R^2 - d^2) <= 2R
    assert ch.max() <= 2 * R + 1e-9
