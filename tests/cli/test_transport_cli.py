"""The transport commands: transmit, spread, steps, plot trajectory; errors are one line, exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from levyglass.cli import main
from levyglass.geometry.packing import Packing
from levyglass.transport.results import Transmission

from helpers.cli_checks import assert_one_line_error, run_cli
from helpers.naive import rejection_packing


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("pk")
    radii = [6.0, 4.0] + [2.0] * 6 + [1.0] * 60
    x, y, r = rejection_packing(300, radii, 24.0, 40.0, "slab", seed=1)
    slab = Packing.from_arrays(x, y, r, 24.0, 40.0, "slab").save(d / "slab.h5")
    x, y, r = rejection_packing(300, radii, 30.0, 30.0, "periodic", seed=2)
    box = Packing.from_arrays(x, y, r, 30.0, 30.0, "periodic").save(d / "box.h5")
    return d, slab, box


def test_transmit_json_and_netcdf(files, capsys):
    d, slab, _ = files
    out = d / "t.nc"
    assert main(["transmit", str(slab), "--rays", "2e3", "--seed", "3", "--json", "-o", str(out)]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["n_rays"] == 2000 and j["transmitted"] + j["reflected"] + j["lost"] == 2000
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        t = Transmission.from_dataset(ds.load())
    assert t.transmitted == j["transmitted"] and t.seed == 3
    assert main(["transmit", str(slab), "--rays", "500", "--seed", "3"]) == 0
    assert "T = " in capsys.readouterr().out


def test_spread_and_steps(files, capsys):
    d, _, box = files
    assert main(["spread", str(box), "--walkers", "300", "--times", "1,10", "--times", "log:20:100:3",
                 "--seed", "1", "--json"]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(j["msd"]) == 5 and np.all(np.diff(j["msd"]) > 0)
    out = d / "st.nc"
    assert main(["steps", str(box), "--rays", "50", "--duration", "200", "--seed", "1", "--json",
                 "-o", str(out)]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["n_steps"] > 0 and j["mean"] > 1.0
    import xarray as xr

    from levyglass.transport.results import StepLengths

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.attrs["kind"] == "levyglass-steps" and "step_hist" in ds
        st = StepLengths.from_dataset(ds.load())
    assert st.n == j["n_steps"] and st.seed == 1 and st.mfp == 1.0


def test_plot_trajectory(files, capsys):
    d, slab, box = files
    png = d / "traj.png"
    assert main(["plot", "trajectory", str(slab), "-o", str(png), "--rays", "3", "--mfp", "2"]) == 0
    assert png.stat().st_size > 1000
    png2 = d / "traj2.png"
    assert main(["plot", "trajectory", str(box), "-o", str(png2), "--rays", "1", "--max-points", "300"]) == 0
    assert png2.exists()


@pytest.mark.parametrize("args, word", [
    (["transmit", "{slab}", "--rays", "0"], "--rays"),
    (["transmit", "{slab}", "--mfp", "-1"], "mfp"),
    (["transmit", "{box}", "--rays", "10"], "slab"),
    (["transmit", "{slab}", "--injection", "up"], "--injection"),
    (["spread", "{slab}", "--times", "1"], "periodic"),
    (["spread", "{box}", "--times", "5,1"], "--times"),
    (["spread", "{box}", "--times", "-1,1"], "--times"),
    (["spread", "{box}", "--times", "abc"], "--times"),
    (["transmit", "/nonexistent/p.h5"], "no such"),
])
def test_errors_one_line_exit_2(files, capsys, args, word):
    d, slab, box = files
    rc, _, err = run_cli(capsys, *[a.format(slab=slab, box=box) for a in args])
    assert_one_line_error(rc, err, word)
