"""One meaning per name in the CLI: options, counts, choices, error words and JSON keys.

The help text of every command is read: ``-o, --out`` wherever a command writes, ``--threads``
for threads in one process (``transmit``, ``spread``, ``steps``), ``--workers`` only for Dask
worker processes (``sweep``, ``reproduce``), no ``--output``; the old spellings still work.
Counts accept ``1e5`` and refuse ``1.5``; enumerations are ``click.Choice`` over the
library's own constants; an API error names the option (``--rays``, not ``n_rays``); every
``--json`` uses the same keys (``packing``, ``n_disks``, ``n_rays``, ``n_steps``).
"""

from __future__ import annotations

import json

import click
import pytest

from levyglass.cli import cli, main
from levyglass.commands.options import Count, LazyChoice, cli_words

from helpers.cli_checks import assert_one_line_error


def _commands(group=cli, prefix=()):
    """(path, command) for every command of the CLI, subgroups included."""
    for name, cmd in sorted(group.commands.items()):
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))
        else:
            yield prefix + (name,), cmd


def _help(path, capsys):
    capsys.readouterr()
    assert main([*path, "--help"]) == 0
    return capsys.readouterr().out


ALL = {" ".join(p): c for p, c in _commands()}
#: Commands that write a file or a directory.
WRITERS = {"pack", "import", "geometry", "transmit", "spread", "steps", "sweep", "reproduce",
           "plot packing", "plot geometry", "plot trajectory", "plot section", "plot render",
           "collect", "annealed"}
THREADED = {"transmit", "spread", "steps", "annealed"}
DASK = {"sweep", "reproduce"}


@pytest.fixture(scope="module")
def files(three_disk_files):
    return three_disk_files


def test_the_command_list_is_known():
    # a new command must be sorted into the sets above (writer or not, threads or processes)
    assert set(ALL) >= (WRITERS - {"collect"}) | {"status", "presets"}
    unknown = set(ALL) - WRITERS - {"status", "presets"}
    assert unknown == set(), unknown


@pytest.mark.parametrize("name", sorted(ALL))
def test_help_names(name, capsys):
    text = _help(name.split(), capsys)
    assert "--output" not in text
    opts = {o for p in ALL[name].params if isinstance(p, click.Option) and not p.hidden for o in p.opts}
    if name in WRITERS:
        assert "-o, --out " in text and {"-o", "--out"} <= opts
    else:
        assert "--out" not in opts
    assert ("--threads" in text) == (name in THREADED)
    assert ("--workers" in text) == (name in DASK)
    if name in DASK:
        assert "Dask worker processes" in text


def test_hidden_old_names_still_work(files, tmp_path, capsys):
    out = tmp_path / "t.nc"
    capsys.readouterr()
    rc = main(["transmit", str(files / "slab.h5"), "--rays", "50", "--seed", "1", "--workers", "1",
               "--output", str(out), "--json"])
    o, err = capsys.readouterr()
    assert rc == 0, err
    assert out.is_file() and json.loads(o)["n_rays"] == 50
    notes = [line for line in err.splitlines() if line.startswith("levyglass: note:")]
    assert len(notes) == 1 and "--workers" in notes[0] and "--threads" in notes[0]
    rc = main(["transmit", str(files / "slab.h5"), "--rays", "50", "--workers", "1", "--threads", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "--threads" in err and "not both" in err


def test_out_is_required_where_it_was(capsys):
    capsys.readouterr()
    assert main(["pack", "--alpha", "1", "--r-max", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'--out'" in err


# ------------------------------------------------------------------ counts
@pytest.mark.parametrize("text, value", [("1e5", 100_000), ("100000", 100_000), ("1_000_000", 1_000_000),
                                         ("2.0", 2), (" 7 ", 7), (3, 3)])
def test_count_accepts(text, value):
    assert Count(min=1).convert(text, None, None) == value


@pytest.mark.parametrize("text", ["1.5", "1.5e0", "-3", "0", "1e-3", "nan", "inf", "abc", "", "0x10",
                                  "1e400"])
def test_count_refuses_with_the_range(text):
    with pytest.raises(click.BadParameter, match=r"must be an integer in \[1, inf\]"):
        Count(min=1).convert(text, None, None)


def test_count_refuses_above_its_maximum():
    assert Count(min=2, max=9).convert("9", None, None) == 9
    with pytest.raises(click.BadParameter, match=r"must be an integer in \[2, 9\], got '10'"):
        Count(min=2, max=9).convert("10", None, None)


def test_threads_and_workers_are_bounded(capsys):
    # a slip such as 1e20 threads or processes is refused, naming the option
    for name, flag in (("transmit", "--threads"), ("sweep", "--workers"), ("reproduce", "--workers")):
        (p,) = [p for p in ALL[name].params if flag in p.opts and not p.hidden]
        assert (p.type.min, p.type.max) == (1, 1024)
    capsys.readouterr()
    assert main(["reproduce", "--show-config", "--workers", "1e20"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'--workers'" in err and "[1, 1024]" in err


def test_counts_are_integers_everywhere():
    # every option counting something is a Count (none is FLOAT)
    counts = {"--rays", "--walkers", "--max-steps", "--r-bins", "--samples", "--attempts", "--n",
              "--max-points", "--threads", "--workers"}
    seen = set()
    for name, cmd in ALL.items():
        for p in cmd.params:
            for o in set(p.opts) & counts:
                assert isinstance(p.type, Count), (name, o, p.type)
                seen.add(o)
    assert seen == counts


def test_count_1e5_accepted_and_1_5_refused_by_the_cli(files, capsys):
    capsys.readouterr()
    rc = main(["transmit", str(files / "slab.h5"), "--rays", "2e2", "--max-steps", "1e5", "--seed", "1",
               "--threads", "1", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert json.loads(out)["n_rays"] == 200
    rc = main(["transmit", str(files / "slab.h5"), "--rays", "1.5"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "'--rays'" in err and "[1, inf]" in err


# ------------------------------------------------------------------ errors in the CLI's words
@pytest.mark.parametrize("argv, words, absent", [
    (["transmit", "{slab}", "--rays", "0"], ["--rays", "[1, inf]"], "n_rays"),
    (["transmit", "{slab}", "--rays", "1e15"], ["--rays=", "too large"], "n_rays"),
    (["spread", "{box}", "--walkers", "1e15", "--times", "1"], ["--walkers=", "too large"], "n_walkers"),
    (["transmit", "{slab}", "--max-steps", "1e20"], ["--max-steps must be"], "max_steps"),
    (["pack", "--alpha", "1", "--r-max", "5", "--rs", "1", "-o", "{tmp}/p.h5"], ["--rs must be >= 2"], None),
    (["pack", "--alpha", "1", "--r-max", "0.5", "-o", "{tmp}/p.h5"], ["--r-max must be in"], "r_max"),
    (["geometry", "--alpha", "1", "--r-max", "0.5"], ["--r-max must be in"], "r_max"),
    (["geometry", "--alpha", "1", "--r-max", "5", "--samples", "1e9"], ["--samples must be"], None),
    (["spread", "{box}", "--times", "5,1"], ["--times must be strictly increasing"], None),
])
def test_errors_name_the_option(files, tmp_path, capsys, argv, words, absent):
    argv = [a.format(slab=files / "slab.h5", box=files / "box.h5", tmp=tmp_path) for a in argv]
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    assert_one_line_error(rc, err, *words)
    if absent:
        assert absent not in err


def test_cli_words_maps_api_names_to_options():
    transmit, sweep, imp = ALL["transmit"], ALL["sweep"], ALL["import"]
    assert cli_words("n_rays must be an integer in [1, inf], got 0", transmit) == \
        "--rays must be an integer in [1, inf], got 0"
    assert cli_words("workers must be an integer in [1, inf], got 0", transmit).startswith("--threads ")
    assert cli_words("n_workers must be >= 1", sweep) == "--workers must be >= 1"
    assert cli_words("format must be one of 'csv'", imp) == "--format must be one of 'csv'"
    assert cli_words("r_max=1e7 is too large", ALL["pack"]) == "--r-max=1e7 is too large"
    # only the leading name, only the command's own options
    assert cli_words("aspect must be >= (2 r_max + 4)/(rs r_max)", ALL["pack"]) == \
        "--aspect must be >= (2 r_max + 4)/(rs r_max)"
    assert cli_words("strategy must be one of 'trials'", ALL["reproduce"]) == \
        "strategy must be one of 'trials'"
    assert cli_words("packing: no turbid region", ALL["spread"]) == "packing: no turbid region"


# ------------------------------------------------------------------ enumerations
def _choices(name, flag):
    (p,) = [p for p in ALL[name].params if flag in p.opts and not p.hidden]
    assert isinstance(p.type, click.Choice) and isinstance(p.type, LazyChoice)
    return tuple(p.type.choices)


def test_enumerations_are_choices_of_the_library_constants(capsys):
    from levyglass.experiments.presets import SCALES
    from levyglass.geometry.importing import FORMATS
    from levyglass.geometry.params import BOUNDARIES, METHODS, STRATEGIES
    from levyglass.transport.observables import INJECTIONS

    table = {("pack", "--boundary"): BOUNDARIES, ("pack", "--method"): METHODS,
             ("pack", "--strategy"): STRATEGIES, ("geometry", "--boundary"): BOUNDARIES,
             ("geometry", "--method"): METHODS, ("geometry", "--strategy"): STRATEGIES,
             ("import", "--boundary"): BOUNDARIES, ("import", "--format"): FORMATS,
             ("transmit", "--injection"): tuple(INJECTIONS), ("reproduce", "--scale"): tuple(SCALES)}
    for (name, flag), values in table.items():
        assert _choices(name, flag) == tuple(values), (name, flag)
        assert f"{flag} [{'|'.join(values)}]" in _help(name.split(), capsys), (name, flag)


def test_a_bad_choice_lists_the_choices(files, capsys):
    capsys.readouterr()
    rc = main(["transmit", str(files / "slab.h5"), "--injection", "up"])
    assert_one_line_error(rc, capsys.readouterr().err, "'--injection'", "'isotropic'", "'lambertian'", "'normal'")


# ------------------------------------------------------------------ R_S and seeds
def test_one_rs_definition(capsys):
    for name in ("pack", "geometry"):
        (p,) = [p for p in ALL[name].params if "--rs" in p.opts]
        assert p.help == "R_S: the slab thickness is Lx = R_S · r_max (the paper's definition)."


def test_every_seed_defaults_to_fresh():
    # a seed left out is drawn fresh (reproduce: the scale's pinned seed, by design)
    n = 0
    for name, cmd in ALL.items():
        for p in cmd.params:
            if "--seed" in p.opts:
                n += 1
                assert p.default is None, name
                assert ("fresh" in p.help) == (name != "reproduce"), name
    assert n >= 8


def test_geometry_draws_and_records_its_seed(capsys):
    seeds = []
    for _ in range(2):
        capsys.readouterr()
        assert main(["geometry", "--alpha", "1", "--r-max", "5", "--strategy", "free", "--json"]) == 0
        rep = json.loads(capsys.readouterr().out)
        assert isinstance(rep["seed"], int) and 0 <= rep["seed"] < 2**53
        seeds.append(rep["seed"])
        assert "n_disks" in rep and "n" not in rep
    assert seeds[0] != seeds[1]
    capsys.readouterr()
    assert main(["geometry", "--alpha", "1", "--r-max", "5", "--strategy", "free", "--seed",
                 str(seeds[0]), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["seed"] == seeds[0]
    assert main(["geometry", "--alpha", "1", "--r-max", "5", "--strategy", "free", "--seed", "12"]) == 0
    assert ", seed = 12" in capsys.readouterr().out


# ------------------------------------------------------------------ JSON keys
PACK_TOP = {"packing", "n_disks", "placed", "skipped", "n_radii", "filling_fraction", "turbid_fraction",
            "seconds", "fill_reached", "lx", "ly", "boundary", "seed", "alpha", "r_max", "rs", "aspect",
            "fill", "method", "strategy", "attempts", "coverage", "stats"}


def test_pack_json_keys(tmp_path, capsys):
    out = tmp_path / "p.h5"
    capsys.readouterr()
    assert main(["pack", "--alpha", "1", "--r-max", "5", "--seed", "1", "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s) == PACK_TOP
    assert s["packing"] == str(out) and s["n_disks"] == s["placed"] and s["seed"] == 1
    assert s["n_radii"] == s["placed"] + s["skipped"]
    assert isinstance(s["stats"], dict) and "trials" in s["stats"] and len(s["stats"]) >= 10
    assert not set(s["stats"]) & set(s)
    assert (s["alpha"], s["r_max"], s["rs"], s["aspect"], s["method"], s["strategy"]) == \
        (1.0, 5.0, 6.0, 4.0, "random", "trials")


def test_json_keys_of_the_transport_commands(files, capsys):
    for argv, n_key, n in [(["transmit", files / "slab.h5", "--rays", 40], "n_rays", 40),
                           (["spread", files / "box.h5", "--walkers", 30, "--times", "1,5"], "n_rays", 30),
                           (["steps", files / "slab.h5", "--rays", 20], "n_steps", None)]:
        capsys.readouterr()
        assert main([str(a) for a in argv] + ["--json", "--threads", "1", "--seed", "2"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["packing"] == str(argv[1])
        assert n_key in d and "n" not in d and "n_walkers" not in d and "file" not in d
        if n is not None:
            assert d[n_key] == n
