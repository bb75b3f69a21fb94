"""One data convention everywhere (second contact, item 7): every option that is a length or
a time states its units in its help, and every transport command's --json gives the packing,
its number of bodies and the rays as integers."""

from __future__ import annotations

import json

import click
import pytest

from levyglass.cli import cli, main

#: option -> the unit its help must state
UNITS = {"--times": "r_min", "--duration": "r_min", "--mfp": "r_min", "--r-max": "r_min",
         "--depth": "r_min"}
#: --json keys -> type, for the commands that run rays or walkers
JSON_KEYS = {"packing": str, "n_disks": int, "n_rays": int}


def _commands(group=cli, prefix=()):
    for name, cmd in sorted(group.commands.items()):
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))
        else:
            yield " ".join(prefix + (name,)), cmd


def test_every_length_and_time_option_states_its_units():
    seen = set()
    for name, cmd in _commands():
        for p in cmd.params:
            for opt in getattr(p, "opts", []):
                if opt in UNITS:
                    seen.add(opt)
                    assert UNITS[opt] in (p.help or ""), (name, opt, p.help)
    assert seen >= {"--times", "--duration", "--mfp", "--r-max"}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from levyglass import pack

    d = tmp_path_factory.mktemp("conv")
    pack(1.0, 5.0, seed=1).save(d / "slab.h5")
    pack(1.0, 5.0, boundary="periodic", aspect=1.0, seed=2).save(d / "box.h5")
    return d


@pytest.mark.parametrize("argv", [
    ["transmit", "{slab}", "--rays", "30"],
    ["steps", "{slab}", "--rays", "20"],
    ["steps", "{box}", "--rays", "20", "--duration", "50"],
    ["spread", "{box}", "--walkers", "20", "--times", "1,5"],
])
def test_json_keys_and_integer_counts(files, capsys, argv):
    argv = [a.format(slab=files / "slab.h5", box=files / "box.h5") for a in argv]
    capsys.readouterr()
    assert main(argv + ["--json", "--threads", "1", "--seed", "3"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k, t in JSON_KEYS.items():
        assert isinstance(d.get(k), t) and not isinstance(d.get(k), bool), (argv[0], k, d.get(k))
    assert d["n_rays"] == int(argv[3])
