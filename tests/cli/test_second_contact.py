"""Bad command lines of the second day (issue: second contact, item 3): each gets one line on
stderr naming the option, exit status 2, no traceback; the same range for the same parameter
everywhere."""

import pytest

from helpers.cli_checks import assert_one_line_error, run_cli

LONG_SEED = "9" * 5000


@pytest.mark.parametrize("argv,words", [
    (["reproduce", "--show-config", "--set", 'name="paper"'], ["name", "--scale"]),
    (["pack", "--alpha", "1", "--r-max", "10", "--coverage", "1e12", "-o", "{tmp}/x.h5"], ["--coverage", "too large"]),
    (["pack", "--alpha", "1", "--r-max", "10", "--seed", LONG_SEED, "-o", "{tmp}/x.h5"], ["--seed", "5000 characters"]),
    (["import", "/dev/zero", "-o", "{tmp}/y.h5"], ["/dev/zero", "not a regular file"]),
    (["pack", "--alpha", "1", "--r-max", "10", "--attempts", "0", "-o", "{tmp}/x.h5"], ["--attempts", "[1, 1000000000]"]),
    (["reproduce", "--show-config", "--set", "attempts=0"], ["attempts", "[1, 1000000000]"]),
    (["geometry", "--alpha", "1", "--r-max", "10", "--seed", "-3"], ["--seed", "[0, inf]"]),
])
def test_one_line_naming_the_option(capsys, tmp_path, argv, words):
    rc, out, err = run_cli(capsys, *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert_one_line_error(rc, err, *words)
    assert len(err) < 400  # a huge value is not echoed whole
    assert not list(tmp_path.iterdir())


def test_every_seed_option_is_the_same():
    import click

    from levyglass.cli import cli
    from levyglass.commands.options import SEED

    def commands(group, prefix=()):
        for name, cmd in group.commands.items():
            if isinstance(cmd, click.Group):
                yield from commands(cmd, prefix + (name,))
            else:
                yield prefix + (name,), cmd

    seen = 0
    for path, cmd in commands(cli):
        for p in cmd.params:
            if "--seed" in getattr(p, "opts", ()):
                assert p.type is SEED, path
                seen += 1
    assert seen >= 8


def test_a_huge_sweep_grid_is_refused_before_it_is_expanded(capsys, tmp_path):
    """A 1000 x 1000 grid: the task count comes from the grid's lengths, so the refusal is
    immediate (it once took over a minute of validating a million tasks)."""
    import json
    import time

    cfg = {"seed": 1, "groups": [{"kind": "transmit",
                                  "grid": {"alpha": [0.5 + 1e-4 * i for i in range(1000)],
                                           "r_max": [10 + i for i in range(1000)]},
                                  "fixed": {"n_rays": 100, "mfp": 1}}]}
    f = tmp_path / "big.json"
    f.write_text(json.dumps(cfg))
    t0 = time.monotonic()
    rc, out, err = run_cli(capsys, "sweep", str(f), "-o", str(tmp_path / "s"))
    assert time.monotonic() - t0 < 5
    assert_one_line_error(rc, err, "1000000 tasks", "at most 100000")
    assert not (tmp_path / "s").exists()


def test_geometry_files_are_cf_and_json_counts_are_integers(capsys, tmp_path):
    import json

    import xarray as xr

    out = tmp_path / "g.nc"
    rc, text, err = run_cli(capsys, "geometry", "--alpha", "1", "--r-max", "5", "8", "12",
                            "--attempts", "1000", "--coverage", "0.9", "--seed", "1", "--json",
                            "-o", str(out))
    assert rc == 0, err
    rep = json.loads(text)
    assert all(isinstance(v, int) for v in rep["n_disks"])
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.attrs["Conventions"].startswith("CF-")
    for v in ("L", "r_max", "phi", "f", "n", "va", "epsilon", "alpha_eff"):
        assert ds[v].attrs.get("long_name") and "units" in ds[v].attrs, v
    assert ds["L"].attrs["units"] == "r_min" and ds["alpha_eff"].attrs["units"] == "1"
    ds.close()
    # the options of pack are the options of geometry; with --packing files they are refused
    p = tmp_path / "p.h5"
    assert run_cli(capsys, "pack", "--alpha", "1", "--r-max", "5", "--seed", "1", "-o", str(p))[0] == 0
    rc, _, err = run_cli(capsys, "geometry", "--packing", str(p), "--attempts", "10")
    assert_one_line_error(rc, err, "--attempts", "ignored for --packing")


@pytest.mark.parametrize("argv,words", [
    (["--strategy", "free", "--attempts", "100"], ["--attempts", "--strategy free"]),
    (["--fill", "0.5", "--coverage", "2"], ["--coverage", "--fill"]),
    (["--n", "100", "--coverage", "2"], ["--coverage", "--n"]),
])
def test_pack_refuses_options_it_would_ignore(capsys, tmp_path, argv, words):
    rc, out, err = run_cli(capsys, "pack", "--alpha", "1", "--r-max", "5", *argv, "-o",
                           str(tmp_path / "x.h5"))
    assert_one_line_error(rc, err, *words)
    assert not list(tmp_path.iterdir())
