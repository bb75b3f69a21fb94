"""Self-describing files: the CF metadata of everything levyglass writes, the flat layout
still read, ``levyglass.open_store``, ``levyglass collect``, packings in xarray and
packings given as paths."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

import levyglass as lg
from levyglass.cli import main
from levyglass.experiments.store import Store
from levyglass.experiments.tasks import (
    accumulators, as_transport, derive_seed, execute, resolve_params, transmit_task,
)
from levyglass.geometry.packing import FORMAT_NAME


HERE = Path(__file__).parent
#: a results store written by the flat layout (two transmit tasks, a spread, a geometry)
FLAT_STORE = HERE / "data" / "flat_store"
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


from test_transport_api import BOX, SLAB  # noqa: E402  (the same two small packings)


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
        st = lg.steps(packing, 100, seed=4, mfp=2.0, duration=100.0)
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


# ---------------------------------------------------------------------------- the flat layout
def _flat_transmission(t):
    """A transmission dataset in the flat layout: loose edges, two time histograms,
    counts as attributes."""
    ds = xr.Dataset(
        {"time_edges": ("t_edge", t.time_edges),
         "time_hist_transmitted": ("t_bin", t.time_hist_transmitted),
         "time_hist_reflected": ("t_bin", t.time_hist_reflected),
         "time_underflow": ("side", t.time_underflow), "time_overflow": ("side", t.time_overflow),
         "step_edges": ("l_edge", t.step_edges), "step_hist": ("l_bin", t.step_hist)},
        coords={"t_bin": np.sqrt(t.time_edges[1:] * t.time_edges[:-1]),
                "l_bin": np.sqrt(t.step_edges[1:] * t.step_edges[:-1]),
                "side": ["transmitted", "reflected"]})
    for k in ("n_rays", "transmitted", "reflected", "lost", "scatterings", "crossings",
              "step_underflow", "step_overflow", "step_count"):
        ds.attrs[k] = int(getattr(t, k))
    for k in ("time_sum_transmitted", "time_sum_reflected", "step_sum", "step_sum2", "mfp"):
        ds.attrs[k] = float(getattr(t, k))
    ds.attrs.update(transmission=t.transmission, seed=json.dumps(t.seed), params=json.dumps(t.params),
                    kind="levyglass-transmission", levyglass_version="0.1.0")
    return ds


def _flat_spread(s):
    ds = xr.Dataset({"samples": ("time", s.samples), "sum_r2": ("time", s.sum_r2),
                     "sum_r4": ("time", s.sum_r4), "msd": ("time", s.msd),
                     "r_edges": ("r_edge", s.r_edges), "p_rt": (("time", "r_bin"), s.p_rt)},
                    coords={"time": s.times, "r_bin": 0.5 * (s.r_edges[1:] + s.r_edges[:-1])})
    for k in ("n_walkers", "lost", "scatterings", "r_dropped"):
        ds.attrs[k] = int(getattr(s, k))
    ds.attrs.update(mfp=s.mfp, seed=json.dumps(s.seed), params=json.dumps(s.params),
                    kind="levyglass-spread")
    return ds


def _flat_steps(st, mfp):
    return xr.Dataset({"edges": ("l_edge", st.edges), "counts": ("l_bin", st.counts),
                       "density": ("l_bin", st.density)}, coords={"l_bin": st.centers},
                      attrs=dict(n=st.n, underflow=st.underflow, overflow=st.overflow,
                                 total=st.total, total2=st.total2, mfp=mfp, seed=st.seed,
                                 kind="levyglass-steps"))


def test_flat_layout_still_loads(tmp_path):
    t = lg.transmit(SLAB, 1500, seed=8)
    b = lg.Transmission.from_dataset(_written(_flat_transmission(t), tmp_path, "flat-t.nc"))
    assert b.to_dataset().equals(t.to_dataset())
    assert b.seed == 8 and b.params == json.loads(json.dumps(t.params))
    s = lg.spread(BOX, 200, [2.0, 8.0], seed=9)
    s2 = lg.Spread.from_dataset(_written(_flat_spread(s), tmp_path, "flat-s.nc"))
    assert s2.to_dataset().equals(s.to_dataset()) and s2.seed == 9
    st = lg.steps(BOX, 50, seed=10, duration=50.0)
    st2 = lg.StepLengths.from_dataset(_written(_flat_steps(st, 1.0), tmp_path, "flat-st.nc"))
    assert np.array_equal(st2.counts, st.counts) and np.array_equal(st2.edges, st.edges)
    assert (st2.n, st2.total, st2.total2, st2.seed, st2.mfp) == (st.n, st.total, st.total2, 10, 1.0)
    with pytest.raises(ValueError, match="not a levyglass transmission"):
        lg.Transmission.from_dataset(s.to_dataset())
    with pytest.raises(ValueError, match="not a levyglass steps"):
        lg.StepLengths.from_dataset(t.to_dataset())


def _flat_store(tmp_path):
    d = tmp_path / "flat"
    shutil.copytree(FLAT_STORE, d)
    return d


def test_flat_store_loads_in_the_cf_layout(tmp_path):
    d = _flat_store(tmp_path)
    st = lg.open_store(d)
    assert isinstance(st, Store)
    res = st.results()
    assert set(res) == {"geometry", "spread", "transmit"}
    for kind, ds in res.items():
        assert_cf(ds, kind)
        assert ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["kind"] == kind
    tr = st.results("transmit")
    assert tr.sizes["task"] == 2
    assert set(tr.data_vars) == TRANSMISSION_VARS - {"transmission", "transmission_error"}
    assert TRANSMISSION_COORDS <= set(tr.coords)
    for i, key in enumerate(tr["key"].values):
        with xr.open_dataset(st.task_path(str(key)), engine="h5netcdf") as raw:
            assert np.array_equal(tr["time_hist"].isel(task=i).sel(side="reflected").values,
                                  raw["time_hist_reflected"].values)
            assert np.array_equal(_edges(tr, "time"), raw["time_edges"].values)
            assert tr["time_sum"].isel(task=i).sel(side="transmitted").item() == \
                raw["time_sum_transmitted"].item()
            old = as_transport(_raw_read(st, str(key)), "transmit", mfp=1.0)
            new = as_transport(st.read(str(key)), "transmit", mfp=1.0)
            assert new.to_dataset().equals(old.to_dataset())
    sp = st.results("spread")
    assert set(sp.data_vars) == SPREAD_VARS - {"msd", "msd_error"}
    assert sp["r_hist"].dims == ("task", "time", "r")
    geo = st.results("geometry")
    assert geo["filling_fraction"].attrs["units"] == "1" and geo["sum_r2"].attrs["units"] == "r_min^2"
    assert geo["alpha"].attrs["long_name"].startswith("Levy exponent")


def _raw_read(st, key):
    """A task file as the flat layout has it (no upgrade), for comparison."""
    with xr.open_dataset(st.task_path(key), engine="h5netcdf") as ds:
        out = ds.load()
    out.attrs["params"] = json.loads(out.attrs["params"])
    return out


def test_store_mixing_flat_and_cf_tasks_merges(tmp_path):
    d = _flat_store(tmp_path)
    st = Store.open(d, Store.load(d).config)
    old_key = [k for k in st.done_keys() if k.startswith("transmit/") and "/rs=4/" in k][0]
    pack = st.read(old_key).attrs["params"]["pack"]
    task = transmit_task(pack, mfp=1.0, n_rays=10000, sample=0, batch=1)
    seed = derive_seed(st.seed, task.key)
    ds, _ = execute(task.kind, task.key, resolve_params(task, st.seed), seed)
    st.write(task, ds, seed=seed)
    # the new task file itself is CF
    with xr.open_dataset(st.task_path(task.key), engine="h5netcdf") as f:
        f = f.load()
    assert_cf(f, "task file")
    assert f.attrs["Conventions"] == "CF-1.10" and f["time"].attrs["bounds"] == "time_bounds"
    assert set(f.data_vars) == TRANSMISSION_VARS - {"transmission", "transmission_error"}
    cat = st.results("transmit")
    assert cat.sizes["task"] == 3
    merged = st.results("transmit", merge="batch")
    assert merged.sizes["task"] == 2
    assert_cf(merged, "merged")
    i = [j for j, k in enumerate(merged["key"].values) if old_key in str(k)][0]
    assert int(merged["n_rays"][i]) == 10000 + 10000
    old = st.read(old_key)
    new = st.read(task.key)
    assert np.array_equal(merged["time_hist"][i].values, old["time_hist"].values + new["time_hist"].values)
    assert int(merged["n_tasks"][i]) == 2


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
def test_open_store_finds_the_one_store_in_a_directory(tmp_path):
    d = _flat_store(tmp_path)
    assert "open_store" in lg.__all__
    assert lg.open_store(tmp_path).path == d
    assert isinstance(lg.open_store(d).results("transmit"), xr.Dataset)
    shutil.copytree(FLAT_STORE, tmp_path / "other")
    with pytest.raises(ValueError, match="holds 2 stores"):
        lg.open_store(tmp_path)
    with pytest.raises(ValueError, match="not a levyglass store"):
        lg.open_store(tmp_path / "flat" / "tasks")


def test_collect_writes_one_group_per_kind(tmp_path, capsys):
    d = _flat_store(tmp_path)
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
        u, v = lg.steps(path, 60, seed=3, duration=50.0), lg.steps(pk, 60, seed=3, duration=50.0)
        assert np.array_equal(u.counts, v.counts) and u.total == v.total
    p1, p2 = lg.trajectories(slab, 2, seed=4), lg.trajectories(SLAB, 2, seed=4)
    assert all(np.array_equal(x, y) for x, y in zip(p1, p2))
    with pytest.raises(ValueError, match="no such packing file"):
        lg.transmit(tmp_path / "missing.h5", 10, seed=1)
    with pytest.raises(ValueError, match="spread needs a periodic box"):
        lg.spread(slab, 10, [1.0], seed=1)
    with pytest.raises(ValueError, match="packing must be a levyglass Packing or the path"):
        lg.steps(42, 10, seed=1)
