"""Transport through 3D packings (spheres) against exact results and independent
computations: the persistent walk's MSD, Cauchy's mean chord, brute-force chords, a plain
numpy walk through an empty slab, Exp(lambda) steps, the turbid-fraction law of the mean
step, threads, paths that stay out of spheres but along chords, and bad input.
Tolerances are 4 standard errors of the samples themselves."""

from __future__ import annotations

import math

import numpy as np
import pytest

import levyglass as lg
from levyglass.geometry.box import make_box
from levyglass.geometry.index import point_in_sphere
from levyglass.geometry.packing import Packing
from levyglass.transport.space import disk_table, trace_segment

from helpers.spheres import rejection_spheres
from helpers.naive import empty_slab_transmission_3d, segment_spheres


def _packing(boundary, lengths=(30.0, 36.0, 33.0), seed=2):
    periodic_x = boundary == "periodic"
    radii = [7.0, 6.0, 5.0] + [3.0] * 12 + [2.0] * 40 + [1.0] * 250
    c, r = rejection_spheres(sorted(radii, reverse=True), lengths, periodic_x, n_try=300, seed=seed)
    return Packing.from_centers(c, r, make_box(lengths, (periodic_x, True, True)))


def _empty(boundary, lengths):
    return Packing.from_centers(np.empty((0, 3)), np.empty(0),
                                make_box(lengths, (boundary == "periodic", True, True)))


SLAB = _packing("slab")
BOX = _packing("periodic", seed=3)


def close(a, ea, b, eb, k=4.0):
    return abs(a - b) <= k * math.hypot(ea, eb)


def _trace(p, q, u, length, m=64):
    oj = np.empty(m, dtype=np.int64)
    ot = np.empty((m, 2))
    n = trace_segment(q, u, length, disk_table(p.centers, p.r), p.index, oj, ot)
    return [(ot[i, 0], ot[i, 1], int(oj[i])) for i in range(min(n, m))]


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def test_packings_are_what_the_tests_need():
    for p in (SLAB, BOX):
        assert p.dim == 3 and p.overlaps()[0] == 0
        assert 0.15 < p.filling_fraction < 0.6, p.filling_fraction


# ---------------------------------------------------------------------------- chords
def test_mean_chord_of_isotropic_lines_is_four_thirds_r():
    """Isotropic uniform lines through a sphere: mean chord 4V/S = 4R/3 (Cauchy), and each
    chord the exact 2 sqrt(R^2 - d^2) of its offset d.  The sphere straddles the y and z
    seams, so images are exercised."""
    rng = np.random.default_rng(7)
    R = 3.0
    lengths = (40.0, 30.0, 30.0)
    centre = np.array([20.0, 0.5, 29.0])  # across the y and z seams
    p = Packing.from_centers(centre[None, :], np.array([R]),
                             make_box(lengths, (True, True, True)))
    ch = []
    for _ in range(3000):
        u = _unit(rng)
        # offset uniform in the disk of radius R perpendicular to u
        e1 = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        rho = R * math.sqrt(rng.random())
        phi = rng.uniform(0, 2 * math.pi)
        off = rho * (math.cos(phi) * e1 + math.sin(phi) * e2)
        q = (centre + off - 3 * R * u) % np.array(lengths)
        got = _trace(p, q, u, 6 * R)
        assert len(got) == 1
        c = got[0][1] - got[0][0]
        assert abs(c - 2 * math.sqrt(R * R - rho * rho)) < 1e-8
        ch.append(c)
    ch = np.array(ch)
    se = ch.std(ddof=1) / math.sqrt(ch.size)
    assert abs(ch.mean() - 4 * R / 3) < 4 * se, (ch.mean(), 4 * R / 3, se)


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_segments_match_brute_force(boundary):
    """Every chord of long random segments (several periods, wrapped images) against a
    brute force over all spheres and images."""
    p = SLAB if boundary == "slab" else BOX
    rng = np.random.default_rng(11)
    L = np.array(p.box.lengths)
    total = 0
    for _ in range(12):
        q = rng.random(3) * L
        if boundary == "slab":
            q[0] = rng.uniform(0.1, L[0] - 0.1)
        # start in the turbid region (a chord from inside is not a crossing)
        if point_in_sphere(q[0], q[1], q[2], p.centers, p.r, p.index) >= 0:
            continue
        u = _unit(rng)
        length = 80.0 if boundary == "periodic" else 200.0
        if boundary == "slab":  # along y and z only, so it stays inside the slab
            u[0] = 0.0
            u /= np.linalg.norm(u)
        got = _trace(p, q, u, length, m=400)
        ref = segment_spheres(q, u, length, p.centers, p.r, p.box.lengths, boundary == "periodic")
        assert len(got) == len(ref)
        for (a, b, j), (ra, rb, rj) in zip(got, ref):
            assert j == rj and abs(a - ra) < 1e-8 and abs(b - rb) < 1e-8
        total += len(got)
    assert total > 20


# ---------------------------------------------------------------------------- slabs
@pytest.mark.parametrize("injection", ["isotropic", "lambertian", "normal"])
def test_empty_slab_matches_a_plain_numpy_walk(injection):
    n = 100_000
    lx = 3.0
    p = _empty("slab", (lx, 10.0, 10.0))
    t = lg.transmit(p, n, mfp=1.0, seed=11, injection=injection)
    assert t.transmitted + t.reflected == n and t.lost == 0
    tn = empty_slab_transmission_3d(lx, 1.0, n, 12, injection) / n
    en = math.sqrt(tn * (1 - tn) / n)
    assert close(t.transmission, t.transmission_error, tn, en), (injection, t.transmission, tn)


def test_ballistic_limit_and_every_ray_ends():
    t = lg.transmit(SLAB, 5000, mfp=1e9, seed=4, injection="normal")
    assert t.transmitted == 5000 and t.scatterings == 0
    # a ray along +x crosses spheres on straight chords: its exit time is exactly lx
    assert t.crossings > 0
    assert abs(t.time_sum_transmitted - 5000 * SLAB.lx) < 1e-9 * 5000 * SLAB.lx
    t = lg.transmit(SLAB, 20_000, mfp=1.0, seed=5)
    assert t.lost == 0 and t.transmitted + t.reflected == 20_000
    assert t.time_hist_transmitted.sum() + t.time_underflow[0] + t.time_overflow[0] == t.transmitted
    assert t.time_hist_reflected.sum() + t.time_underflow[1] + t.time_overflow[1] == t.reflected
    assert t.crossings > 0 and t.scatterings > 0
    assert t.time_sum_transmitted / t.transmitted > SLAB.lx
    # spheres lengthen steps beyond Exp(1) (a step crosses them along chords)
    assert t.steps.mean > 1.0


def test_lost_rays_are_counted():
    t = lg.transmit(SLAB, 2000, mfp=0.05, seed=6, max_steps=3)
    assert t.lost > 0 and t.transmitted + t.reflected + t.lost == 2000


def test_same_seed_same_rays_on_any_number_of_threads():
    n = 3 * 1024 + 17
    a = lg.transmit(SLAB, n, mfp=1.5, seed=9, workers=1)
    b = lg.transmit(SLAB, n, mfp=1.5, seed=9, workers=2)
    for f in ("transmitted", "reflected", "lost", "scatterings", "crossings", "step_count",
              "time_sum_transmitted", "time_sum_reflected", "step_sum", "step_sum2"):
        assert getattr(a, f) == getattr(b, f), f
    assert np.array_equal(a.time_hist_transmitted, b.time_hist_transmitted)
    assert np.array_equal(a.step_hist, b.step_hist)
    times = np.array([1.0, 10.0, 50.0])
    s1 = lg.spread(BOX, 2100, times, seed=3, workers=1)
    s2 = lg.spread(BOX, 2100, times, seed=3, workers=2)
    assert np.array_equal(s1.sum_r2, s2.sum_r2) and np.array_equal(s1.p_rt, s2.p_rt)


# ---------------------------------------------------------------------------- periodic boxes
def test_empty_box_msd_is_persistent_random_walk():
    """<r^2>(t) = 2 lambda t - 2 lambda^2 (1 - e^(-t/lambda)) for exponential flights at
    speed 1 with isotropic turns, in any dimension."""
    p = _empty("periodic", (30.0, 30.0, 30.0))
    lam = 1.5
    n = 30_000
    times = np.array([0.0, 0.3, 1.0, 3.0, 10.0, 30.0])
    s = lg.spread(p, n, times, mfp=lam, seed=6)
    exact = 2 * lam * times - 2 * lam ** 2 * (1 - np.exp(-times / lam))
    assert s.lost == 0 and np.all(s.samples == n) and s.msd[0] == 0.0
    assert np.all(np.abs(s.msd[1:] - exact[1:]) <= 4 * s.msd_error[1:]), (s.msd, exact)
    # r <= t (speed 1), P(r, t) counts every walker
    assert s.r_dropped == 0 and np.all(s.p_rt.sum(axis=1) == n)
    # before its first turn a walker is at r = t exactly: P(r = t) = e^(-t/lambda)
    t0 = 0.3
    s = lg.spread(p, n, [t0], mfp=lam, seed=7, r_bins=[0.0, t0 * (1 - 1e-9), t0 * (1 + 1e-9)])
    pe = math.exp(-t0 / lam)
    assert s.r_dropped == 0
    assert close(s.p_rt[0, 1] / n, math.sqrt(pe * (1 - pe) / n), pe, 0.0), (s.p_rt, pe)


def test_empty_box_steps_are_exponential():
    p = _empty("periodic", (30.0, 30.0, 30.0))
    st = lg.steps(p, 200, mfp=2.0, seed=8, duration=2000.0)
    assert close(st.mean, st.mean_error, 2.0, 0.0)
    ref = np.exp(-st.edges[:-1] / 2.0) - np.exp(-st.edges[1:] / 2.0)
    expct = st.n * ref
    big = expct > 100
    assert np.all(np.abs(st.counts[big] - expct[big]) < 5 * np.sqrt(expct[big]))


def test_mean_step_in_periodic_packing_is_mfp_over_turbid_fraction():
    """Uniform position x direction is invariant (speed 1, isotropic scattering), so the
    turbid share of the path is phi and <l> = lambda / phi."""
    st = lg.steps(BOX, 300, mfp=1.0, seed=7, duration=2000.0)
    phi = BOX.turbid_fraction
    assert close(st.mean, st.mean_error, 1.0 / phi, 0.0, k=5), (st.mean, 1.0 / phi)
    assert st.counts.sum() + st.underflow + st.overflow == st.n


# ---------------------------------------------------------------------------- paths
def _surface_distance(q, p):
    """Signed distance of point q to the nearest sphere surface (minimum image, brute
    force; negative inside) and that sphere."""
    L = np.array(p.box.lengths)
    d = q[None, :] - p.centers
    for a in range(0 if p.periodic_x else 1, 3):
        d[:, a] -= L[a] * np.round(d[:, a] / L[a])
    s = np.sqrt(np.sum(d * d, axis=1)) - p.r
    j = int(np.argmin(s))
    return s[j], j


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_paths_stay_out_of_spheres_but_along_chords(boundary):
    p = SLAB if boundary == "slab" else BOX
    paths = lg.trajectories(p, 4, mfp=2.0, seed=13, max_points=3000)
    L = np.array(p.box.lengths)
    chords = scatterings = 0
    for path in paths:
        assert path.shape[1] == 3 and len(path) >= 2
        on = []
        for q in path:
            s, j = _surface_distance(q, p)
            assert s > -1e-8  # never inside a sphere
            on.append(s < 1e-8)
            if s >= 1e-8:  # a scattering point (or the start or the exit)
                w = q % L if p.periodic_x else np.array([q[0], q[1] % L[1], q[2] % L[2]])
                assert point_in_sphere(w[0], w[1], w[2], p.centers, p.r, p.index) == -1
                scatterings += 1
        for a, b, oa, ob in zip(path[:-1], path[1:], on[:-1], on[1:]):
            m = 0.5 * (a + b)
            s, j = _surface_distance(m, p)
            if s < 0:  # a chord: both ends on that sphere
                assert oa and ob
                assert abs(_surface_distance(a, p)[0]) < 1e-8 and abs(_surface_distance(b, p)[0]) < 1e-8
                chords += 1
    assert chords > 5 and scatterings > 20
    if boundary == "slab":
        assert all(abs(path[0, 0]) == 0.0 for path in paths)


# ---------------------------------------------------------------------------- bad input
def test_period_too_small_is_refused_naming_it():
    c = np.array([[10.0, 10.0, 6.0]])
    p = Packing.from_centers(c, np.array([5.0]), make_box((20.0, 30.0, 12.0), (False, True, True)))
    with pytest.raises(ValueError, match="lz"):
        lg.transmit(p, 10, seed=1)
    with pytest.raises(ValueError, match="periodic"):
        lg.spread(SLAB, 10, [1.0], seed=1)


# ---------------------------------------------------------------------------- files and CLI
def test_cli_and_cf_files_of_a_3d_packing(tmp_path, capsys):
    import json

    import xarray as xr

    from levyglass.cli import main
    from levyglass.transport.results import Spread, Transmission

    slab = SLAB.save(tmp_path / "slab3.h5")
    box = BOX.save(tmp_path / "box3.h5")
    out = tmp_path / "t.nc"
    assert main(["transmit", str(slab), "--rays", "3000", "--seed", "3", "--json", "-o", str(out)]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["dim"] == 3 and j["lz"] == SLAB.lz
    assert j["n_rays"] == 3000 and j["transmitted"] + j["reflected"] + j["lost"] == 3000
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        ds = ds.load()
    assert ds.attrs["lz"] == SLAB.lz and ds.attrs["dim"] == 3
    t = Transmission.from_dataset(ds)
    ref = lg.transmit(SLAB, 3000, seed=3)  # the CLI's defaults
    assert t.transmitted == ref.transmitted == j["transmitted"] and t.params["lz"] == SLAB.lz
    out = tmp_path / "s.nc"
    assert main(["spread", str(box), "--walkers", "300", "--times", "1,10,30", "--seed", "1",
                 "--json", "-o", str(out)]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["dim"] == 3 and len(j["msd"]) == 3 and np.all(np.diff(j["msd"]) > 0)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        s = Spread.from_dataset(ds.load())
    assert np.allclose(s.msd, j["msd"]) and s.params["dim"] == 3
    assert main(["steps", str(box), "--rays", "50", "--duration", "200", "--seed", "1", "--json"]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["n_steps"] > 0 and j["mean"] > 1.0 and j["dim"] == 3
    assert main(["transmit", str(slab), "--rays", "500", "--seed", "3"]) == 0
    assert "sphere crossings" in capsys.readouterr().out
