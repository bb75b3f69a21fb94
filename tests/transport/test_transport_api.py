"""The transport API: determinism whatever the threads, exact merges, xarray round trips,
trajectories, and refusal of bad input."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import math

import numpy as np
import pytest

import levyglass as lg
from levyglass.geometry.packing import Packing
from levyglass.transport.observables import RAY_CHUNK

from helpers.naive import rejection_packing
from helpers.packings import BOX, SLAB

TESTS = Path(__file__).resolve().parents[1]


def _same_transmission(a, b):
    for k in ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
              "step_count", "step_sum", "time_sum_transmitted"):
        assert getattr(a, k) == getattr(b, k), k
    assert np.array_equal(a.time_hist_transmitted, b.time_hist_transmitted)
    assert np.array_equal(a.time_hist_reflected, b.time_hist_reflected)
    assert np.array_equal(a.step_hist, b.step_hist)


def test_seed_fixes_result_whatever_the_workers():
    n = 3 * RAY_CHUNK + 17
    a = lg.transmit(SLAB, n, seed=5, workers=1)
    b = lg.transmit(SLAB, n, seed=5, workers=2)
    c = lg.transmit(SLAB, n, seed=5, workers=7)
    _same_transmission(a, b)
    _same_transmission(a, c)
    d = lg.transmit(SLAB, n, seed=6, workers=2)
    assert d.scatterings != a.scatterings
    e = lg.transmit(SLAB, n, seed=5, key="other")
    assert e.scatterings != a.scatterings
    s1 = lg.spread(BOX, 2500, [1.0, 10.0, 50.0], seed=5, workers=1)
    s2 = lg.spread(BOX, 2500, [1.0, 10.0, 50.0], seed=5, workers=2)
    assert np.array_equal(s1.sum_r2, s2.sum_r2) and np.array_equal(s1.p_rt, s2.p_rt)


def test_progress_bar_changes_nothing():
    n = 3 * RAY_CHUNK + 17
    a = lg.transmit(SLAB, n, seed=5, workers=2)
    b = lg.transmit(SLAB, n, seed=5, workers=2, progress=True)
    _same_transmission(a, b)
    s1 = lg.spread(BOX, 2500, [1.0, 10.0], seed=5, workers=2)
    s2 = lg.spread(BOX, 2500, [1.0, 10.0], seed=5, workers=2, progress=True)
    assert np.array_equal(s1.sum_r2, s2.sum_r2) and np.array_equal(s1.p_rt, s2.p_rt)


_SUB = r"""
import json, sys
sys.path.insert(0, {here!r})
import numpy as np, levyglass as lg
from helpers.packings import SLAB, BOX
t = lg.transmit(SLAB, 9000, seed=77)
s = lg.spread(BOX, 1500, [2.0, 20.0], seed=77)
print(json.dumps([t.transmitted, t.scatterings, t.step_sum, t.time_hist_reflected.tolist(),
                  s.sum_r2.tolist(), s.p_rt.sum(axis=0).tolist()]))
"""


def test_same_result_with_one_or_two_numba_threads():
    outs = []
    for nt in ("1", "2"):
        env = dict(os.environ, NUMBA_NUM_THREADS=nt)
        r = subprocess.run([sys.executable, "-c", _SUB.format(here=str(TESTS))], env=env,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        outs.append(json.loads(r.stdout.strip().splitlines()[-1]))
    assert outs[0] == outs[1]


def test_merge_is_exact():
    a = lg.transmit(SLAB, 5000, seed=1)
    b = lg.transmit(SLAB, 7000, seed=2)
    m = a.merge(b)
    assert m.n_rays == 12000
    assert m.transmitted == a.transmitted + b.transmitted
    assert m.scatterings == a.scatterings + b.scatterings
    assert np.array_equal(m.time_hist_transmitted, a.time_hist_transmitted + b.time_hist_transmitted)
    assert np.array_equal(m.step_hist, a.step_hist + b.step_hist)
    assert m.seed == (1, 2)
    assert m.merge(a).seed == (1, 2, 1)
    with pytest.raises(ValueError, match="mfp"):
        a.merge(lg.transmit(SLAB, 10, seed=1, mfp=2.0))
    with pytest.raises(ValueError, match="bins"):
        a.merge(lg.transmit(SLAB, 10, seed=1, time_bins=5))
    s = lg.spread(BOX, 500, [1.0, 5.0], seed=1)
    u = lg.spread(BOX, 700, [1.0, 5.0], seed=2)
    v = s.merge(u)
    assert v.n_walkers == 1200 and np.array_equal(v.p_rt, s.p_rt + u.p_rt)
    assert np.array_equal(v.samples, s.samples + u.samples)
    with pytest.raises(ValueError, match="times"):
        s.merge(lg.spread(BOX, 10, [1.0, 6.0], seed=1))


def test_dataset_round_trip(tmp_path):
    a = lg.transmit(SLAB, 3000, seed=1)
    ds = a.to_dataset()
    assert set(ds.dims) == {"side", "time", "step_length", "nv"}
    assert ds.attrs["seed"] == "1" and "levyglass_version" in ds.attrs
    assert json.loads(ds.attrs["params"])["injection"] == "isotropic"
    f = tmp_path / "t.nc"
    ds.to_netcdf(f, engine="h5netcdf")
    import xarray as xr

    with xr.open_dataset(f, engine="h5netcdf") as d2:
        b = lg.Transmission.from_dataset(d2.load())
    _same_transmission(a, b)
    assert b.merge(a).transmitted == 2 * a.transmitted
    s = lg.spread(BOX, 300, [0.5, 3.0], seed=2)
    s2 = lg.Spread.from_dataset(s.to_dataset())
    assert np.array_equal(s2.msd, s.msd) and np.array_equal(s2.p_rt, s.p_rt)
    with pytest.raises(ValueError, match="not a levyglass transmission"):
        lg.Transmission.from_dataset(s.to_dataset())


def test_trajectories_are_continuous_paths():
    paths = lg.trajectories(SLAB, 4, seed=3)
    assert len(paths) == 4
    for p in paths:
        assert p.ndim == 2 and p.shape[1] == 2 and len(p) >= 2
        assert p[0, 0] == 0.0
        assert p[-1, 0] in (0.0, SLAB.lx)  # ends at a wall
        assert np.all((p[:, 0] >= -1e-9) & (p[:, 0] <= SLAB.lx + 1e-9))
    # same seed, same paths; periodic walkers too, unwrapped
    again = lg.trajectories(SLAB, 4, seed=3)
    assert all(np.array_equal(a, b) for a, b in zip(paths, again))
    w = lg.trajectories(BOX, 2, seed=3, max_points=500)
    assert all(len(p) == 500 for p in w)
    step = np.hypot(*np.diff(w[0], axis=0).T)
    assert step.max() < 200  # unwrapped: no jumps of a period
    t = lg.transmit(SLAB, 100, seed=3, record=2)
    assert len(t.paths) == 2


@pytest.mark.parametrize("call, match", [
    (lambda: lg.transmit(SLAB, 0), "n_rays"),
    (lambda: lg.transmit(SLAB, 10, mfp=0.0), "mfp"),
    (lambda: lg.transmit(SLAB, 10, mfp=-1.0), "mfp"),
    (lambda: lg.transmit(SLAB, 10, mfp=float("nan")), "mfp"),
    (lambda: lg.transmit(BOX, 10), "slab"),
    (lambda: lg.transmit(SLAB, 10, injection="sideways"), "injection"),
    (lambda: lg.transmit(SLAB, 10, workers=0), "workers"),
    (lambda: lg.transmit(SLAB, 10, time_bins=[1.0, 2.0, 5.0]), "log-spaced"),
    (lambda: lg.spread(SLAB, 10, [1.0]), "periodic"),
    (lambda: lg.spread(BOX, 0, [1.0]), "n_walkers"),
    (lambda: lg.spread(BOX, 10, [-1.0, 2.0]), "times"),
    (lambda: lg.spread(BOX, 10, [2.0, 1.0]), "times"),
    (lambda: lg.spread(BOX, 10, [1.0, 1.0]), "times"),
    (lambda: lg.spread(BOX, 10, [1.0], mfp=0), "mfp"),
    (lambda: lg.steps(SLAB, 0), "n_rays"),
    (lambda: lg.trajectories(SLAB, 0), "n_rays"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_walks_without_a_mean_free_path_merge():
    """Lévy walks of Pareto steps have no mean free path (mfp NaN): two of them merge, as
    the batches and samples of ext:levy_walk do; a NaN and a number do not."""
    from levyglass.transport.annealed import StepLaw

    law = StepLaw.pareto(1.0, 1.0)
    a = lg.annealed(20.0, 300, law, seed=1)
    b = lg.annealed(20.0, 400, law, seed=2)
    assert math.isnan(a.mfp) and math.isnan(b.mfp)
    m = a.merge(b)
    assert m.n_rays == 700 and m.transmitted == a.transmitted + b.transmitted
    c = dataclasses.replace(b, mfp=1.0)  # the same walk, said to have a mean free path
    with pytest.raises(ValueError, match="mfp"):
        a.merge(c)


def test_merge_across_packing_samples_but_not_configurations():
    radii = [8.0, 6.0] + [3.0] * 8 + [1.0] * 100
    x, y, r = rejection_packing(300, radii, 30.0, 40.0, "slab", seed=9)
    other = Packing.from_arrays(x, y, r, 30.0, 40.0, "slab", seed=9)
    a = lg.transmit(SLAB, 1000, seed=1)
    b = lg.transmit(other, 1000, seed=2)
    m = a.merge(b)  # two samples of the disorder: allowed, both seeds recorded
    assert m.n_rays == 2000 and m.params["packing_seed"] == [None, 9]
    with pytest.raises(ValueError, match="injection"):
        a.merge(lg.transmit(SLAB, 1000, seed=2, injection="normal"))
    thin = Packing.from_arrays([], [], [], 10.0, 40.0, "slab")
    with pytest.raises(ValueError, match="lx"):
        a.merge(lg.transmit(thin, 1000, seed=2))


def test_too_narrow_period_is_refused():
    p = Packing.from_arrays([10.0], [3.0], [4.5], 20.0, 10.0, "slab")  # ly = 10 < 2*4.5 + 2 diagonals
    with pytest.raises(ValueError, match="period ly"):
        lg.transmit(p, 10)
    q = Packing.from_arrays([5.0], [20.0], [4.0], 11.0, 40.0, "periodic")
    with pytest.raises(ValueError, match="period lx"):
        lg.spread(q, 10, [1.0])
