"""Bad, big and foreign input: refused in one line, at once, never silently wrong (issue #15).

Every case of the issue, then hypothesis fuzzing of every CLI command and API entry point
with generated bad values: the API raises ``ValueError`` naming the parameter; the CLI
prints one line ``levyglass: error: ...`` on stderr, exits with status 2, shows no
traceback and writes nothing.  Last, a full disk (ENOSPC on write) and a second run on a
store in use both leave the store intact with a clear message.
"""

from __future__ import annotations

import errno
import json
import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import levyglass as lg
from levyglass.cli import main
from levyglass.experiments.presets import preset_ids
from levyglass.geometry.packing import Packing, load_packing

from helpers.cli_checks import assert_one_line_error, run_cli
from helpers.toy import toy_task

# hypothesis also draws string constants of the code under test, the preset ids among them:
# a text made of valid ids is no bad input
_PRESET_IDS = set(preset_ids())


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small slab and a small periodic box saved as levyglass packings."""
    from helpers.cli_checks import write_three_disk_files

    return write_three_disk_files(tmp_path_factory.mktemp("bad"))


# ------------------------------------------------------------------ sizes
def test_huge_pack_is_refused_at_once():
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"r_max=10000000\.0 is too large"):
        lg.pack(alpha=1.0, r_max=1e7)
    with pytest.raises(ValueError, match=r"^n=.*too large"):
        lg.pack(alpha=1.0, r_max=20, n=10**12)
    with pytest.raises(ValueError, match=r"^n=.*too large.*limit"):
        lg.radii(10**13, 10.0, 1.0)
    assert time.perf_counter() - t0 < 5.0


def test_memory_limit_names_estimate_and_limit(monkeypatch):
    # a packing that fits the kernels' ids but not a 1 GB limit: the message gives both
    from levyglass.geometry.budget import _fmt, pack_bytes
    from levyglass.geometry.radii import n_for_coverage

    monkeypatch.setenv("LEVYGLASS_MEMORY_LIMIT", "1e9")
    lx = 6.0 * 1500
    est = _fmt(pack_bytes(n_for_coverage(1500.0, 1.0, lx * 4 * lx), lx, 4 * lx, "trials"))
    # the estimate against the peak measured for this call (BENCHMARKS.md): 4.73 GB
    assert est.endswith(" GB") and 4.3 < float(est.split()[0]) < 5.2
    with pytest.raises(ValueError, match=r"r_max=1500\.0 is too large: a packing of 6\.97e\+06 radii.*"
                                         rf"needs about {est}, more than the limit of 1 GB"):
        lg.pack(alpha=1.0, r_max=1500)


def test_paper_sizes_pass_the_budget():
    from levyglass.geometry.params import resolve_pack_params

    # r_max up to 1500 at maximal filling, 2000 at fixed filling, both strategies
    for alpha in (0.1, 1.0, 1.8, 2.8):
        for strategy in ("trials", "free"):
            resolve_pack_params(alpha, 1500, strategy=strategy)
            resolve_pack_params(alpha, 2000, fill=0.6, strategy=strategy)
            resolve_pack_params(alpha, 1000, boundary="periodic", rs=6, aspect=1, strategy=strategy)


def test_huge_pack_cli(capsys, tmp_path):
    t0 = time.perf_counter()
    rc, out, err = run_cli(capsys, "pack", "--alpha", 1, "--r-max", 1e7, "-o", tmp_path / "x.h5")
    assert_one_line_error(rc, err, "--r-max", "too large")
    assert time.perf_counter() - t0 < 5.0
    assert list(tmp_path.iterdir()) == []


def test_huge_transport_requests_are_refused(files):
    p = load_packing(files / "slab.h5")
    with pytest.raises(ValueError, match="n_rays"):
        lg.transmit(p, 10**15, seed=1)
    with pytest.raises(ValueError, match="time_bins"):
        lg.transmit(p, 10, seed=1, time_bins=10**12)
    b = load_packing(files / "box.h5")
    with pytest.raises(ValueError, match="r_bins"):
        lg.spread(b, 10, [1.0], seed=1, r_bins=10**12)


# ------------------------------------------------------------------ one validation layer
@pytest.mark.parametrize("item,words", [("rays=abc", ["rays", "integer", "'abc'"]),
                                        ("rays=-5", ["rays", "[1, inf]"]),
                                        ("samples=0", ["samples", "[1, inf]"]),
                                        ("bogus=1", ["bogus", "known", "rays"]),
                                        ("r_max=1e7", ["r_max", "too large"]),
                                        ("strategy=best", ["strategy", "'trials'"]),
                                        ("r_max=abc", ["r_max", "real number"]),
                                        ("norvalue", ["KEY=VALUE"])])
def test_reproduce_set_is_checked(capsys, item, words):
    rc, out, err = run_cli(capsys, "reproduce", "--set", item, "--show-config")
    assert_one_line_error(rc, err, *words)
    assert out == ""


@pytest.mark.parametrize("item", ["rays=1e30", "rays_small_mfp=1e30", "walkers=1e30"])
def test_reproduce_refuses_huge_counts_before_building_tasks(capsys, item):
    """Tallies that cannot fit memory are refused at once, not after the scale's geometry
    tasks are built (minutes at quick scale on a busy host)."""
    t0 = time.perf_counter()
    rc, out, err = run_cli(capsys, "reproduce", "--set", item, "--show-config")
    assert_one_line_error(rc, err, item.split("=")[0], "too large")
    assert time.perf_counter() - t0 < 10.0 and out == ""


def test_reproduce_set_takes_json_lists(capsys):
    rc, out, err = run_cli(capsys, "reproduce", "--set", "r_max=[10,20]", "--only", "fig:ff",
                           "--show-config")
    assert rc == 0, err
    assert json.loads(out)["scale"]["r_max"] == [10, 20]
    rc, out2, _ = run_cli(capsys, "reproduce", "--set", "r_max=10,20", "--only", "fig:ff",
                          "--show-config")
    assert out2 == out


def test_api_and_cli_give_the_same_message(capsys):
    from levyglass.experiments.presets import get_scale

    with pytest.raises(ValueError) as e:
        get_scale("quick", rays=-5)
    rc, _, err = run_cli(capsys, "reproduce", "--set", "rays=-5", "--show-config")
    assert err.strip() == f"levyglass: error: {e.value}"


def _write(path, text):
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


@pytest.mark.parametrize("content,words", [
    ('{"groups": [{"kind": "transmit", "grid": {"alpha": [1.0]}, '
     '"fixed": {"r_max": 10, "n_rays": 100}}]}', ["cfg.json", "group 0", "mfp"]),
    ('{"groups": [{"kind": "transmit", "grid": {"alpha": [1.0]}, '
     '"fixed": {"r_max": 10, "n_rays": 100, "mfp": 1, "colour": 2}}]}',
     ["cfg.json", "colour", "valid", "packing", "r_max", "mfp"]),
    ('{"groups": [{"kind": "geometry", "grid": {"alpha": [1.0]}, "fixed": {"r_max": 1e7}}]}',
     ["cfg.json", "r_max", "too large"]),
    ('{"groups": [{"kind": "geometry", "grid": {"alpha": ["x"]}, "fixed": {"r_max": 10}}]}',
     ["cfg.json", "alpha", "real number"]),
    ('{"groups": [{"kind": "geometry", "grid": {"alpha": [1]}, "fixed": {"r_max": 10}, '
     '"samples": 0}]}', ["cfg.json", "samples"]),
    ('[1, 2]', ["cfg.json", "JSON object"]),
    ('{"groups": 5}', ["cfg.json", "groups"]),
    ('{"groups": [7]}', ["cfg.json", "group 0"]),
    ('{"seed": -1, "groups": []}', ["cfg.json", "seed"]),
    ('{"groups": [', ["cfg.json", "not valid JSON"]),
    (b"\x89HDF\r\n\x1a\n\x00\x00\xff\xfe", ["cfg.json", "not a sweep configuration"]),
    (b"\xff\xfe{}", ["cfg.json", "UTF-8"]),
])
def test_sweep_config_is_checked(capsys, tmp_path, content, words):
    cfg = _write(tmp_path / "cfg.json", content)
    out = tmp_path / "store"
    rc, _, err = run_cli(capsys, "sweep", cfg, "--out", out)
    assert_one_line_error(rc, err, *words)
    assert not out.exists()


def test_sweep_on_a_packing_file_names_it(capsys, files, tmp_path):
    rc, _, err = run_cli(capsys, "sweep", files / "slab.h5", "--out", tmp_path / "s")
    assert_one_line_error(rc, err, "slab.h5", "not a sweep configuration")
    assert "codec" not in err


# ------------------------------------------------------------------ overlaps
def test_from_arrays_refuses_overlaps():
    x, y, r = [5.0, 8.0, 15.0], [10.0, 10.0, 30.0], [3.0, 2.0, 2.0]
    with pytest.raises(ValueError, match=r"overlap.*disks 0 .* and 1 "):
        Packing.from_arrays(x, y, r, 24.0, 40.0)
    p = Packing.from_arrays(x, y, r, 24.0, 40.0, check_overlaps=False)  # the expert's way
    assert p.overlaps()[0] == 1
    with pytest.raises(ValueError, match="overlap"):
        p.validate()


def test_overlap_across_the_periodic_seam():
    with pytest.raises(ValueError, match="overlap"):
        Packing.from_arrays([5.0, 5.0], [0.5, 39.0], [1.0, 1.0], 24.0, 40.0)


def test_own_packings_load_without_the_check(files, monkeypatch):
    # the checksum lets load_packing trust the disks: the overlap check is not run
    calls = []
    monkeypatch.setattr(Packing, "overlaps", lambda self, max_pairs=1000: calls.append(1) or (0, None))
    load_packing(files / "slab.h5")
    assert calls == []


def test_a_changed_packing_file_is_refused(files, tmp_path):
    import shutil

    import h5py

    f = tmp_path / "edited.h5"
    shutil.copy(files / "slab.h5", f)
    with h5py.File(f, "r+") as h:
        h["x"][1] = 7.0  # onto disk 0
        h["y"][1] = 10.0
    with pytest.raises(ValueError, match="checksum.*levyglass import"):
        load_packing(f)
    with h5py.File(f, "r+") as h:  # an old file without a checksum: checked for overlaps
        del h.attrs["checksum"]
    with pytest.raises(ValueError, match="overlap"):
        load_packing(f)


def test_packings_from_pack_are_unchanged_by_the_check():
    p = lg.pack(1.0, 8.0, seed=3)
    q = Packing.from_arrays(p.x, p.y, p.r, p.lx, p.ly, p.boundary)
    assert np.array_equal(p.x, q.x) and np.array_equal(p.y, q.y)


# ------------------------------------------------------------------ foreign files, paths
def test_foreign_hdf5_points_to_import(tmp_path):
    import h5py

    f = tmp_path / "other.h5"
    with h5py.File(f, "w") as h:
        for k in "xyr":
            h[k] = np.ones(3)
    with pytest.raises(ValueError, match=r"not a levyglass packing.*levyglass import"):
        load_packing(f)


def test_output_in_a_missing_directory_is_refused_before_packing(capsys, tmp_path):
    t0 = time.perf_counter()
    rc, _, err = run_cli(capsys, "pack", "--alpha", 1, "--r-max", 400, "-o", tmp_path / "nodir" / "x.h5")
    assert_one_line_error(rc, err, "nodir", "does not exist")
    assert "o_flags" not in err and "synchronously" not in err
    assert time.perf_counter() - t0 < 3.0


@pytest.mark.parametrize("cmd", [["transmit", "{slab}", "--rays", 10],
                                 ["spread", "{box}", "--walkers", 10, "--times", "1,2"],
                                 ["steps", "{slab}", "--rays", 10]])
def test_transport_outputs_checked_first(capsys, files, tmp_path, cmd):
    argv = [str(a).format(slab=files / "slab.h5", box=files / "box.h5") for a in cmd]
    rc, out, err = run_cli(capsys, *argv, "-o", tmp_path / "missing" / "t.nc", "--seed", 1)
    assert_one_line_error(rc, err, "missing", "does not exist")
    rc, out, err = run_cli(capsys, *argv, "-o", tmp_path, "--seed", 1)
    assert_one_line_error(rc, err, "is a directory")


def test_store_dir_that_is_a_file(capsys, tmp_path):
    cfg = _write(tmp_path / "cfg.json", '{"groups": [{"kind": "toy", "grid": {"n": [10]}}]}')
    rc, _, err = run_cli(capsys, "sweep", cfg, "--out", cfg)
    assert_one_line_error(rc, err, "cfg.json")


def test_packing_save_reports_a_full_disk(monkeypatch, tmp_path):
    import os

    p = Packing.from_arrays([5.0], [10.0], [3.0], 24.0, 40.0)

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)  # levyglass._files syncs every file it writes
    with pytest.raises(ValueError, match=r"p\.h5: cannot write the packing \(No space left on device\)"):
        p.save(tmp_path / "p.h5")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ seeds
def test_fresh_seeds_survive_json_and_floats():
    from levyglass.rng import resolve_seed

    for _ in range(200):
        s = resolve_seed(None)
        assert 0 <= s < 2**53 and int(float(s)) == s
    assert resolve_seed(np.random.default_rng(1)) < 2**53
    assert resolve_seed(2**100) == 2**100  # old seeds still work as given


def test_seeds_recorded_by_every_transport_command(capsys, files):
    for cmd in (["transmit", files / "slab.h5", "--rays", 50],
                ["spread", files / "box.h5", "--walkers", 50, "--times", "1,5"],
                ["steps", files / "slab.h5", "--rays", 50],
                ["steps", files / "box.h5", "--rays", 20, "--duration", 20]):
        rc, out, err = run_cli(capsys, *cmd, "--json", "--threads", 1)
        assert rc == 0, err
        d = json.loads(out)
        seed = d["seed"]
        assert isinstance(seed, int) and 0 <= seed < 2**53
        assert float(seed) == seed  # what jq or a spreadsheet shows is the seed
        rc, out2, _ = run_cli(capsys, *cmd, "--json", "--threads", 1, "--seed", seed)
        d2 = json.loads(out2)
        for k in ("seconds", "packing"):
            d.pop(k, None), d2.pop(k, None)
        assert d2 == d


# ------------------------------------------------------------------ fuzzing
_NOT_NUMBERS = st.sampled_from(["abc", "", "1,2", "[1]", "nan", "inf", "-inf", "1e400", "0x10",
                                "--", "None", "1 2", "ü", "1e", "."])
_BAD_POSITIVE = st.one_of(_NOT_NUMBERS, st.sampled_from(["0", "-1", "-1e-300", "-5"]))
_BAD_COUNT = st.one_of(_BAD_POSITIVE, st.sampled_from(["2.5", "1e20", "0.1", "1e30"]))
_TOO_BIG = st.sampled_from(["1e30", "1e300"])
_BAD_TIMES = st.sampled_from(["abc", "", "nan", "inf", "-inf", "1e400", "None", "ü", "1e", ".", "2,1",
                              "-1", "log:0:1:3", "lin:1:2:0", "log:a", "1,1", "1,,x"])


def _not(*valid):
    return st.text(max_size=8).filter(lambda t: t.strip().lower() not in valid)

#: (command line template, option, strategy of bad values) for every command that takes values
_CASES = [
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--alpha", _BAD_POSITIVE),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--r-max",
     st.one_of(_BAD_POSITIVE, st.sampled_from(["0.5", "1e7", "1e300"]))),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--rs",
     st.one_of(_BAD_POSITIVE, _TOO_BIG, st.sampled_from(["1.5"]))),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--fill",
     st.one_of(_BAD_POSITIVE, _TOO_BIG, st.sampled_from(["1", "1.5"]))),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--attempts", _BAD_COUNT),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--n", _BAD_COUNT),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--boundary", _not("slab", "periodic")),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--method",
     _not("random", "close", "roll")),
    (["pack", "--alpha", "1", "--r-max", "10", "-o", "{out}/p.h5"], "--strategy", _not("trials", "free")),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--rays", _BAD_COUNT),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--mfp", _BAD_POSITIVE),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--max-steps", _BAD_COUNT),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--seed",
     st.one_of(_NOT_NUMBERS, st.sampled_from(["-1", "2.5"]))),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--threads", _BAD_COUNT),
    (["transmit", "{slab}", "--rays", "10", "-o", "{out}/t.nc"], "--injection",
     _not("isotropic", "lambertian", "normal")),
    (["transmit", "{box}", "--rays", "10", "-o", "{out}/t.nc"], "--mfp", st.just("1")),
    (["spread", "{box}", "--walkers", "10", "--times", "1,2", "-o", "{out}/s.nc"], "--walkers", _BAD_COUNT),
    (["spread", "{box}", "--walkers", "10", "--times", "1,2", "-o", "{out}/s.nc"], "--times",
     _BAD_TIMES),
    (["spread", "{box}", "--walkers", "10", "--times", "1,2", "-o", "{out}/s.nc"], "--r-bins", _BAD_COUNT),
    (["spread", "{slab}", "--walkers", "10", "--times", "1,2", "-o", "{out}/s.nc"], "--mfp", st.just("1")),
    (["steps", "{slab}", "--rays", "10", "-o", "{out}/st.nc"], "--rays", _BAD_COUNT),
    (["steps", "{box}", "--rays", "10", "-o", "{out}/st.nc"], "--duration", _BAD_POSITIVE),
    (["geometry", "--alpha", "1", "--r-max", "10", "-o", "{out}/g.nc"], "--alpha", _BAD_POSITIVE),
    (["geometry", "--alpha", "1", "--r-max", "10", "-o", "{out}/g.nc"], "--samples", _BAD_COUNT),
    (["geometry", "--alpha", "1", "--r-max", "10", "-o", "{out}/g.nc"], "--r-max",
     st.one_of(_BAD_POSITIVE, st.sampled_from(["0.5", "1e7"]))),
    (["plot", "trajectory", "{slab}", "-o", "{out}/t.png"], "--rays", _BAD_COUNT),
    (["plot", "trajectory", "{slab}", "-o", "{out}/t.png"], "--max-points", _BAD_COUNT),
    (["import", "{csv}", "-o", "{out}/i.h5"], "--lx", _BAD_POSITIVE),
    (["import", "{csv}", "-o", "{out}/i.h5"], "--boundary", _not("slab", "periodic")),
    (["import", "{csv}", "-o", "{out}/i.h5", "--lx", "24"], "--format", _not("csv", "npz", "hdf5")),
    (["reproduce", "--show-config"], "--set",
     st.builds(lambda k, v: f"{k}={v}",
               st.sampled_from(["rays", "samples", "batches", "walkers", "rays_small_mfp",
                                "attempts", "strategy", "nokey"]),
               _BAD_COUNT)),
    (["reproduce", "--show-config"], "--only", st.text(min_size=1, max_size=10).filter(
        lambda s: s.strip(", ") != "" and not set(s.replace(",", " ").split()) <= _PRESET_IDS)),
    (["status"], "", st.just("{out}/nostore")),
    (["sweep", "{slab}", "--out", "{out}/store"], "--seed", st.sampled_from(["-1", "abc"])),
    (["plot", "packing", "{slab}", "-o", "{out}/p.png"], "", st.just("")),
]


@pytest.fixture(scope="module")
def fuzz_files(files):
    csv = files / "disks.csv"
    csv.write_text("x,y,r\n5,10,3\n15,20,2.5\n")
    return files


def _fill(a, fuzz_files, out):
    s = str(a)
    for k, v in (("{slab}", fuzz_files / "slab.h5"), ("{box}", fuzz_files / "box.h5"),
                 ("{csv}", fuzz_files / "disks.csv"), ("{out}", out)):
        s = s.replace(k, str(v))
    return s


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_fuzz_cli(capsys, fuzz_files, tmp_path_factory, data):
    template, opt, values = data.draw(st.sampled_from(_CASES))
    value = data.draw(values)
    out = tmp_path_factory.mktemp("fuzz")
    argv = [_fill(a, fuzz_files, out) for a in template]
    if template[0] == "plot" and template[1] == "packing":
        argv[2] = str(fuzz_files / "disks.csv")  # not a packing
    elif opt == "":
        argv.append(_fill(value, fuzz_files, out))
    else:
        if opt in argv:  # replace the template's own value
            i = argv.index(opt)
            del argv[i:i + 2]
        # opt=value: keep click from reading a value such as "-1" as an option
        argv.append(f"{opt}={_fill(value, fuzz_files, out)}")
    t0 = time.perf_counter()
    capsys.readouterr()
    rc = main(argv)
    _, err = capsys.readouterr()
    assert time.perf_counter() - t0 < 20.0, argv
    assert_one_line_error(rc, err)
    assert list(out.iterdir()) == [], (argv, list(out.iterdir()))


_API = {
    "radii": (lambda v: lg.radii(v, 10.0, 1.0), "n"),
    "pack.alpha": (lambda v: lg.pack(v, 10.0), "alpha"),
    "pack.r_max": (lambda v: lg.pack(1.0, v), "r_max"),
    "pack.rs": (lambda v: lg.pack(1.0, 10.0, rs=v), "rs"),
    "pack.aspect": (lambda v: lg.pack(1.0, 10.0, aspect=v), "aspect"),
    "pack.n": (lambda v: lg.pack(1.0, 10.0, n=v), "n"),
    "pack.fill": (lambda v: lg.pack(1.0, 10.0, fill=v), "fill"),
    "pack.attempts": (lambda v: lg.pack(1.0, 10.0, attempts=v), "attempts"),
    "pack.seed": (lambda v: lg.pack(1.0, 10.0, seed=v), "seed"),
    "from_arrays.lx": (lambda v: Packing.from_arrays([1.0], [1.0], [0.5], v, 10.0), "lx"),
}

_BAD_VALUES = st.one_of(st.sampled_from([0, -1, -2.5, float("nan"), float("inf"), -float("inf"),
                                         "1", None, [1], True, 1e300, 10**20, 2.5e-300, -10**30]),
                        st.floats(max_value=0.0), st.text(max_size=4))


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(name=st.sampled_from(sorted(_API)), value=_BAD_VALUES)
def test_fuzz_api(name, value):
    # a bad value is a ValueError naming the parameter; a value that is in fact valid
    # (alpha = 1e300, fill = 2.5e-300, a seed of 10**20) runs; nothing else may escape
    fn, param = _API[name]
    try:
        fn(value)
    except ValueError as e:
        assert f"{param}" in str(e), (name, value, str(e))
    except Exception as e:  # noqa: BLE001
        pytest.fail(f"{name}({value!r}) raised {type(e).__name__}: {e}")


def test_fuzz_transport_api(files):
    p = load_packing(files / "slab.h5")
    b = load_packing(files / "box.h5")
    common = [0, -1, float("nan"), float("inf"), "x", None, [3]]
    counts = common + [2.5, 10**30]
    for fn, param, bad in [
        (lambda v: lg.transmit(p, v, seed=1), "n_rays", counts),
        (lambda v: lg.transmit(p, 10, mfp=v, seed=1), "mfp", common),
        (lambda v: lg.transmit(p, 10, max_steps=v, seed=1), "max_steps", counts),
        (lambda v: lg.transmit(p, 10, seed=1, workers=v), "workers",
         [0, -1, float("nan"), float("inf"), "x", [3], 2.5]),
        (lambda v: lg.transmit(p, 10, seed=v), "seed", [-1, "x", 2.5, [3]]),
        (lambda v: lg.transmit(p, 10, seed=1, injection=v), "injection", ["x", None, 3]),
        (lambda v: lg.spread(b, v, [1.0], seed=1), "n_walkers", counts),
        (lambda v: lg.spread(b, 10, [v], seed=1), "times", [-1, float("nan"), float("inf"), "x"]),
        (lambda v: lg.spread(b, 10, [1.0], seed=1, r_bins=v), "r_bins",
         [v for v in counts if v is not None]),
        (lambda v: lg.steps(p, v, seed=1), "n_rays", counts),
        (lambda v: lg.trajectories(p, 1, max_points=v, seed=1), "max_points", counts),
    ]:
        for v in bad:
            try:
                fn(v)
            except ValueError as e:
                assert param in str(e), (param, v, str(e))
            else:
                pytest.fail(f"{param}={v!r} was accepted")
    with pytest.raises(ValueError, match="packing"):
        lg.transmit(b, 10, seed=1)  # a periodic box is not a slab


# ------------------------------------------------------------------ stores: full disk, in use
def _toy_cfg(tmp_path):
    return _write(tmp_path / "toy.json",
                  '{"seed": 3, "groups": [{"kind": "toy", "grid": {"n": [10, 20, 30]}}]}')


def test_full_disk_leaves_the_store_intact(monkeypatch, tmp_path):
    from levyglass.experiments import store as S
    from levyglass.experiments.store import Store
    from levyglass.experiments.tasks import execute, tasks_from_config

    tasks = tasks_from_config({"groups": [{"kind": "toy", "grid": {"n": [10, 20, 30]}}]})
    st_ = Store.open(tmp_path / "s", {"x": 1, "seed": 3}, tasks=tasks)
    ds, _ = execute("toy", tasks[0].key, tasks[0].params, 5)
    st_.write(tasks[0], ds, seed=5)
    real_fsync = S.os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(S.os, "fsync", full)
    ds1, _ = execute("toy", tasks[1].key, tasks[1].params, 6)
    with pytest.raises(ValueError, match=r"No space left on device.*1 results stored so far are intact"):
        st_.write(tasks[1], ds1, seed=6)
    monkeypatch.setattr(S.os, "fsync", real_fsync)
    again = Store.load(tmp_path / "s")
    assert again.done_keys() == {tasks[0].key}
    assert not [f for f in (tmp_path / "s").rglob("*") if ".tmp-" in f.name]
    assert int(again.read(tasks[0].key)["count"]) == 10
    assert toy_task(sample=0, n=10).key == tasks[0].key


def test_second_run_on_a_store_in_use_is_refused(capsys, tmp_path):
    from levyglass.experiments.store import Store
    from levyglass.experiments.sweep import resolved_config
    from levyglass.experiments.tasks import tasks_from_config

    cfg = _toy_cfg(tmp_path)
    c = json.loads(cfg.read_text())
    c.pop("seed")
    tasks = tasks_from_config(c)
    store = Store.open(tmp_path / "s", resolved_config(tasks, c, 3), tasks=tasks)
    with store.lock():  # a first run holds the store
        before = {p.name: p.read_bytes() for p in (tmp_path / "s").rglob("*") if p.is_file()}
        rc, _, err = run_cli(capsys, "sweep", cfg, "--out", tmp_path / "s", "--workers", 1)
        after = {p.name: p.read_bytes() for p in (tmp_path / "s").rglob("*") if p.is_file()}
    assert_one_line_error(rc, err, "in use by another levyglass sweep")
    assert after == before
    assert Store.load(tmp_path / "s").done_keys() == set()


def test_reproduce_on_a_store_in_use_is_refused(capsys, tmp_path):
    import levyglass.experiments.reproduce as rp
    from levyglass.experiments.store import Store

    out = tmp_path / "r"
    calls = []

    # hold the store's lock the moment the reproduction opens it, as a first run would
    real_open = Store.open

    def open_then_hold(path, *a, **kw):
        s = real_open(path, *a, **kw)
        cm = Store.load(path).lock()
        cm.__enter__()
        calls.append(cm)
        return s

    import pytest as _pt

    mp = _pt.MonkeyPatch()
    mp.setattr(Store, "open", staticmethod(open_then_hold))
    try:
        rc, _, err = run_cli(capsys, "reproduce", "--only", "fig:ff", "--set", "r_max=10",
                             "--set", "geometry_alphas=1.0", "--out", out, "--workers", 1)
    finally:
        mp.undo()
        for cm in calls:
            cm.__exit__(None, None, None)
    assert_one_line_error(rc, err, "in use by another levyglass sweep")
    assert Store.load(next(out.glob("store/*"))).done_keys() == set()
    assert rp is not None and math.isfinite(1.0)
