"""Self-describing files: the CF metadata of everything levyglass writes,
``levyglass.open_store``, ``levyglass collect``, packings in xarray and packings given as
paths."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
import xarray as xr

import levyglass as lg
from levyglass.cli import main
from levyglass.experiments.store import Store
from levyglass.experiments.tasks import (
    accumulators, as_transport, execute, resolve_params, transmit_task,
)
from levyglass.rng import derive_seed
from levyglass.geometry.packing import FORMAT_NAME, FORMAT_VERSION


UNITS = {"1", "r_min", "r_min^2", "r_min^4"}

TRANSMISSION_VARS = {"time_hist", "time_underflow", "time_overflow", "time_sum", "step_hist",
                     "step_underflow", "step_overflow", "step_count", "step_sum", "step_sum2",
                     "n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
                     "transmission", "transmission_error"}
TRANSMISSION_COORDS = {"side", "time", "time_bounds", "step_length", "step_length_bounds"}
SPREAD_VARS = {"samples", "sum_r2", "sum_r4", "r_hist", "n_walkers", "lost", "scatterings",
               "r_dropped", "msd", "msd_error"}
SPREAD_COORDS = {"time", "r", "r_bounds"}
STEP_VARS = {"step_hist", "step_underflow", "step_overflow", "step_count", "step_sum", "step_sum2"}
STEP_COORDS = {"step_length", "step_length_bounds"}


from helpers.packings import BOX, SLAB  # noqa: E402  (the same two small packings)


def assert_cf(ds, where=""):
    """Every variable and coordinate has a long_name, and units unless it holds labels (a
    bounds variable has its coordinate's units, or none in a file: it inherits them);
    every ``bounds`` names an (n, nv=2) variable of contiguous edges around the centres."""
    bounds = {v.attrs["bounds"]: name for name, v in ds.variables.items() if "bounds" in v.attrs}
    for name, v in ds.variables.items():
        assert isinstance(v.attrs.get("long_name"), str) and v.attrs["long_name"], (where, name)
        if name in bounds:
            assert v.attrs.get("units", ds[bounds[name]].attrs["units"]) == \
                ds[bounds[name]].attrs["units"], (where, name)
        elif v.dtype.kind not in "OUS":
            assert v.attrs.get("units") in UNITS, (where, name, v.attrs.get("units"))
        if "bounds" in v.attrs:
            b = ds[v.attrs["bounds"]]
            assert b.dims == (name, "nv") and b.shape == (ds.sizes[name], 2), (where, name)
            lo, hi = b.values[:, 0], b.values[:, 1]
            assert np.array_equal(lo[1:], hi[:-1]) and np.all(lo < hi), (where, name)
            assert np.all((lo <= v.values) & (v.values <= hi)), (where, name)


def _written(ds, tmp_path, name):
    f = tmp_path / name
    ds.to_netcdf(f, engine="h5netcdf")
    with xr.open_dataset(f, engine="h5netcdf") as back:
        return back.load()


def _edges(ds, name):
    b = ds[f"{name}_bounds"].values
    return np.concatenate([b[:, 0], b[-1:, 1]])


# ---------------------------------------------------------------------------- transport datasets
def test_transmission_dataset_is_cf(tmp_path):
    t = lg.transmit(SLAB, 2000, seed=3, mfp=1.5)
    ds = _written(t.to_dataset(), tmp_path, "t.nc")
    assert set(ds.data_vars) == TRANSMISSION_VARS and set(ds.coords) == TRANSMISSION_COORDS
    assert set(ds.dims) == {"side", "time", "step_length", "nv"}
    assert_cf(ds, "transmission")
    assert list(ds["side"].values) == ["transmitted", "reflected"]
    assert ds["time"].attrs["bounds"] == "time_bounds"
    assert ds["step_length"].attrs["bounds"] == "step_length_bounds"
    assert ds["time_hist"].dims == ("side", "time")
    assert np.array_equal(ds["time_hist"].sel(side="transmitted").values, t.time_hist_transmitted)
    assert np.array_equal(ds["time_hist"].sel(side="reflected").values, t.time_hist_reflected)
    assert np.array_equal(_edges(ds, "time"), t.time_edges)
    assert np.array_equal(_edges(ds, "step_length"), t.step_edges)
    assert ds["time_sum"].sel(side="transmitted").item() == t.time_sum_transmitted
    assert int(ds["transmitted"]) == t.transmitted and int(ds["n_rays"]) == 2000
    assert ds["time"].attrs["units"] == "r_min" and ds["time_hist"].attrs["units"] == "1"
    assert ds["step_sum2"].attrs["units"] == "r_min^2"
    # the run's parameters and seed as attributes
    a = ds.attrs
    assert a["Conventions"] == "CF-1.10" and a["kind"] == "levyglass-transmission"
    assert a["seed"] == "3" and a["mfp"] == 1.5 and a["injection"] == "isotropic"
    assert a["max_steps"] == 10**9 and a["boundary"] == "slab" and a["lx"] == 30.0
    assert a["n_disks"] == SLAB.n and json.loads(a["params"]) == json.loads(json.dumps(t.params))
    b = lg.Transmission.from_dataset(ds)
    for k in ("time_edges", "time_hist_transmitted", "time_hist_reflected", "time_underflow",
              "time_overflow", "step_edges", "step_hist"):
        assert np.array_equal(getattr(b, k), getattr(t, k)), k
    for k in ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
              "time_sum_transmitted", "time_sum_reflected", "step_underflow", "step_overflow",
              "step_count", "step_sum", "step_sum2", "mfp", "seed"):
        assert getattr(b, k) == getattr(t, k), k
    assert b.params == json.loads(json.dumps(t.params))


def test_spread_and_steps_datasets_are_cf(tmp_path):
    s = lg.spread(BOX, 300, [1.0, 5.0, 20.0], seed=2)
    ds = _written(s.to_dataset(), tmp_path, "s.nc")
    assert set(ds.data_vars) == SPREAD_VARS and set(ds.coords) == SPREAD_COORDS
    assert_cf(ds, "spread")
    assert ds["r"].attrs["bounds"] == "r_bounds" and ds["r_hist"].dims == ("time", "r")
    assert ds.attrs["kind"] == "levyglass-spread" and ds.attrs["seed"] == "2"
    assert np.array_equal(_edges(ds, "r"), s.r_edges)
    s2 = lg.Spread.from_dataset(ds)
    assert np.array_equal(s2.p_rt, s.p_rt) and np.array_equal(s2.r_edges, s.r_edges)
    assert np.array_equal(s2.msd, s.msd) and s2.seed == 2 and s2.lost == s.lost

    for packing in (SLAB, BOX):
        st = lg.steps(packing, 100, seed=4, mfp=2.0,
                      duration=100.0 if packing.boundary == "periodic" else None)
        d = _written(st.to_dataset(), tmp_path, f"st-{packing.boundary}.nc")
        assert set(d.data_vars) == STEP_VARS and set(d.coords) == STEP_COORDS
        assert_cf(d, "steps")
        assert d.attrs["kind"] == "levyglass-steps" and d.attrs["mfp"] == 2.0
        assert d.attrs["seed"] == "4" and d.attrs["boundary"] == packing.boundary
        back = lg.StepLengths.from_dataset(d)
        assert np.array_equal(back.counts, st.counts) and np.array_equal(back.edges, st.edges)
        assert (back.n, back.total, back.total2, back.seed, back.mfp) == \
            (st.n, st.total, st.total2, 4, 2.0)
    # one naming for step histograms: the transmission's part is the steps dataset
    t = lg.transmit(SLAB, 300, seed=6).to_dataset()
    sd = lg.transmit(SLAB, 300, seed=6).steps.to_dataset()
    for name in STEP_VARS | STEP_COORDS:
        assert t[name].equals(sd[name]) and t[name].attrs == sd[name].attrs, name


def test_steps_merge():
    a = lg.steps(SLAB, 200, seed=1)
    b = lg.steps(SLAB, 300, seed=2)
    m = a.merge(b)
    assert m.n == a.n + b.n and np.array_equal(m.counts, a.counts + b.counts) and m.seed is None
    with pytest.raises(ValueError, match="mfp"):
        a.merge(lg.steps(SLAB, 10, seed=1, mfp=3.0))


def test_accumulators_of_a_cf_dataset_round_trip():
    t = lg.transmit(SLAB, 800, seed=11)
    acc = accumulators(t.to_dataset())
    assert set(acc.data_vars) == TRANSMISSION_VARS - {"transmission", "transmission_error"}
    assert acc.attrs == {}
    back = as_transport(acc, "transmit", mfp=t.mfp, seed=11, params=t.params)
    assert back.to_dataset().equals(t.to_dataset())


def test_accumulators_take_tallies_from_variables_only():
    ds = lg.transmit(SLAB, 200, seed=12).to_dataset()
    ds.attrs.update(n_disks=7, lx=24.0, note="x")  # numbers in attributes are not tallies
    acc = accumulators(ds)
    assert set(acc.data_vars) == TRANSMISSION_VARS - {"transmission", "transmission_error"}
    assert acc.attrs == {}


# ---------------------------------------------------------------------------- open_store, collect
def _small_store(tmp_path, name="small"):
    """A results store of four small tasks (two transmit, a spread, a geometry), each run
    where it is (no Dask) and written as a sweep writes it."""
    from levyglass.experiments.sweep import resolved_config
    from levyglass.experiments.tasks import geometry_task, spread_task

    slab = {"alpha": 1.0, "r_max": 10, "rs": 4}
    tasks = [geometry_task(slab, sample=0),
             transmit_task(slab, mfp=1.0, n_rays=2000, sample=0),
             transmit_task({"alpha": 1.0, "r_max": 10, "rs": 6, "fill": 0.7}, mfp=1.0, n_rays=2000, sample=0),
             spread_task({"alpha": 1.2, "r_max": 10, "rs": 6}, mfp=0.5, n_walkers=300, times=[2.0, 8.0, 32.0],
                         sample=0)]
    root = 3
    st = Store.open(tmp_path / name, resolved_config(tasks, {"test": name}, root), tasks=tasks)
    for t in tasks:
        seed = derive_seed(root, t.key)
        ds, _ = execute(t.kind, t.key, resolve_params(t, root), seed)
        st.write(t, ds, seed=seed)
    return st.path


def test_a_store_reads_back_in_the_cf_layout(tmp_path):
    st = lg.open_store(_small_store(tmp_path))
    res = st.results()
    assert set(res) == {"geometry", "spread", "transmit"}
    for kind, ds in res.items():
        assert_cf(ds, kind)
        assert ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["kind"] == kind
    tr = st.results("transmit")
    assert tr.sizes["task"] == 2
    assert set(tr.data_vars) == TRANSMISSION_VARS - {"transmission", "transmission_error"}
    assert TRANSMISSION_COORDS <= set(tr.coords)
    for key in tr["key"].values:
        with xr.open_dataset(st.task_path(str(key)), engine="h5netcdf") as f:
            f = f.load()
        assert_cf(f, "task file")
        assert f.attrs["Conventions"] == "CF-1.10" and f["time"].attrs["bounds"] == "time_bounds"
    sp = st.results("spread")
    assert set(sp.data_vars) == SPREAD_VARS - {"msd", "msd_error"}
    assert sp["r_hist"].dims == ("task", "time", "r")
    geo = st.results("geometry")
    assert geo["filling_fraction"].attrs["units"] == "1" and geo["sum_r2"].attrs["units"] == "r_min^2"
    assert geo["alpha"].attrs["long_name"].startswith("Levy exponent")


def test_open_store_finds_the_one_store_in_a_directory(tmp_path):
    d = _small_store(tmp_path)
    assert "open_store" in lg.__all__
    assert lg.open_store(tmp_path).path == d
    assert isinstance(lg.open_store(d).results("transmit"), xr.Dataset)
    shutil.copytree(d, tmp_path / "other")
    with pytest.raises(ValueError, match="holds 2 stores"):
        lg.open_store(tmp_path)
    with pytest.raises(ValueError, match="not a levyglass store"):
        lg.open_store(d / "tasks")


def test_collect_writes_one_group_per_kind(tmp_path, capsys):
    d = _small_store(tmp_path)
    out = tmp_path / "results.nc"
    assert main(["collect", str(d), "-o", str(out)]) == 0
    assert "one group per kind" in capsys.readouterr().out
    with xr.open_datatree(out, engine="h5netcdf") as tree:
        assert set(tree.children) == {"geometry", "spread", "transmit"}
        assert tree.attrs["kinds"] == "geometry spread transmit"
        assert tree.attrs["Conventions"] == "CF-1.10"
        assert tree.attrs["config_hash"] == Store.load(d).hash
    ref = lg.open_store(d).results()
    for kind in ("geometry", "spread", "transmit"):
        with xr.open_dataset(out, group=kind, engine="h5netcdf") as g:
            g = g.load()
        assert_cf(g, kind)
        for name in ref[kind].data_vars:
            assert np.array_equal(g[name].values, ref[kind][name].values), (kind, name)
    assert main(["collect", str(d), "--out", str(tmp_path / "m.nc"), "--merge", "sample", "--json"]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["entries"] == {"geometry": 1, "spread": 1, "transmit": 2} and j["merge"] == "sample"
    assert main(["collect", str(tmp_path / "nowhere"), "-o", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("levyglass: error:") and "not a levyglass store" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "x.nc").exists()
    assert main(["collect", str(d), "-o", str(tmp_path / "no" / "dir" / "x.nc")]) == 2
    assert "--out" in capsys.readouterr().err


# ---------------------------------------------------------------------------- packings
def test_packing_file_opens_in_xarray_with_named_dimension(tmp_path):
    p = SLAB
    f = p.save(tmp_path / "p.h5")
    with xr.open_dataset(f, engine="h5netcdf") as ds:
        assert dict(ds.sizes) == {"disk": p.n}
        assert set(ds.data_vars) == {"x", "y", "r"} and not ds.coords
        assert_cf(ds, "packing")
        assert all(ds[k].attrs["units"] == "r_min" for k in "xyr")
        assert np.array_equal(ds["r"].values, p.r) and np.array_equal(ds["x"].values, p.x)
        assert ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["format"] == FORMAT_NAME
    q = lg.load_packing(f)
    assert np.array_equal(q.x, p.x) and np.array_equal(q.y, p.y) and np.array_equal(q.r, p.r)
    assert q.checksum() == p.checksum()


def test_packing_file_without_dimension_scales_loads(tmp_path):
    p = BOX
    f = tmp_path / "plain.h5"
    with h5py.File(f, "w") as h:  # the version 1 layout, without dimension scales
        h.attrs.update(format=FORMAT_NAME, format_version=1, levyglass_version="0.1.0",
                       lx=p.lx, ly=p.ly, boundary=p.boundary, n=p.n, seed="-1",
                       params=json.dumps(p.params), stats=json.dumps({}), checksum=p.checksum())
        for k in "xyr":
            h.create_dataset(k, data=getattr(p, k))
    q = lg.load_packing(f)
    assert np.array_equal(q.r, p.r) and q.boundary == "periodic" and q.seed is None


def test_transport_takes_a_packing_path(tmp_path):
    slab = SLAB.save(tmp_path / "slab.h5")
    box = BOX.save(tmp_path / "box.h5")
    a, b = lg.transmit(str(slab), 700, seed=1), lg.transmit(SLAB, 700, seed=1)
    assert a.to_dataset().equals(b.to_dataset())
    s1, s2 = lg.spread(box, 100, [1.0, 4.0], seed=2), lg.spread(BOX, 100, [1.0, 4.0], seed=2)
    assert np.array_equal(s1.p_rt, s2.p_rt) and np.array_equal(s1.sum_r2, s2.sum_r2)
    for pk, path in ((SLAB, slab), (BOX, box)):
        dur = 50.0 if pk.boundary == "periodic" else None  # a slab's rays walk until they leave
        u, v = lg.steps(path, 60, seed=3, duration=dur), lg.steps(pk, 60, seed=3, duration=dur)
        assert np.array_equal(u.counts, v.counts) and u.total == v.total
    p1, p2 = lg.trajectories(slab, 2, seed=4), lg.trajectories(SLAB, 2, seed=4)
    assert all(np.array_equal(x, y) for x, y in zip(p1, p2))
    with pytest.raises(ValueError, match="no such packing file"):
        lg.transmit(tmp_path / "missing.h5", 10, seed=1)
    with pytest.raises(ValueError, match="spread needs a periodic box"):
        lg.spread(slab, 10, [1.0], seed=1)
    with pytest.raises(ValueError, match="packing must be a levyglass Packing or the path"):
        lg.steps(42, 10, seed=1)
