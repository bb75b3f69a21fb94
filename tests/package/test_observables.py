"""Every observable has all its places: the checklist table of CONTRIBUTING.md against the code.

The table has one row per observable (kernel entry, tally slots, function, result class,
task kind, CLI command).  These tests read it, so that after a rename only the table needs
editing, and fail when an observable of the package has no row or a row names a place that
does not exist, or the function or result class is not exported, not warmed up, or not in
the README's table of files.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONTRIBUTING = ROOT / "CONTRIBUTING.md"
README = ROOT / "README.md"
COLUMNS = ["observable", "kernel entry", "tally slots", "function", "result class", "task kind",
           "CLI command"]
NONE = "—"


def _rows() -> dict[str, dict[str, str]]:
    lines = CONTRIBUTING.read_text(encoding="utf-8").splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("| observable |"))
    names = [c.strip() for c in lines[head].strip("|").split("|")]
    assert names == COLUMNS, f"CONTRIBUTING.md: the checklist's columns are {names}, not {COLUMNS}"
    rows = {}
    for line in lines[head + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip().strip("`").strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == len(COLUMNS), f"CONTRIBUTING.md: row {line!r} has {len(cells)} cells"
        row = dict(zip(COLUMNS, cells))
        for col, v in row.items():
            assert v, f"CONTRIBUTING.md: {row['observable']} has no {col!r}"
            assert v != NONE or col == "task kind", f"CONTRIBUTING.md: {row['observable']}: {col!r} is {NONE}"
        rows[row["observable"]] = row
    return rows


ROWS = _rows()


def _resolve(dotted: str):
    module, _, name = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as e:
        raise AssertionError(f"CONTRIBUTING.md names {dotted}, which does not exist ({e})") from None


def test_every_observable_of_the_package_has_a_row():
    import levyglass.transport.results as results

    classes = {f"{results.__name__}.{n}" for n in results.__all__
               if inspect.isclass(getattr(results, n)) and hasattr(getattr(results, n), "to_dataset")}
    listed = {r["result class"] for r in ROWS.values()}
    assert classes <= listed, f"result classes without a row in CONTRIBUTING.md: {sorted(classes - listed)}"
    import levyglass.transport.observables as obs

    functions = {f"{obs.__name__}.{r['observable']}" for r in ROWS.values()}
    assert functions == {r["function"] for r in ROWS.values()}, "a row's function is not named after it"
    assert all(r["observable"] in obs.__all__ for r in ROWS.values())


@pytest.mark.parametrize("name", sorted(ROWS))
def test_every_place_of_an_observable_exists(name):
    import levyglass
    from levyglass import _warmup
    from levyglass.cli import cli
    from levyglass.experiments import tasks

    row = ROWS[name]
    # kernel entry and its tally slots
    kernels = []
    for entry in row["kernel entry"].split():
        fn = _resolve(entry)
        assert hasattr(fn, "py_func"), f"{entry} is not a numba kernel"
        kernels.append(entry.rpartition(".")[0])
    for slot in row["tally slots"].split():
        assert any(isinstance(getattr(importlib.import_module(m), slot, None), int) for m in kernels), \
            f"{name}: tally slot {slot} is not defined beside its kernel"
    # the function and the result class, exported as levyglass.<name>
    fn, cls = _resolve(row["function"]), _resolve(row["result class"])
    for obj, dotted in ((fn, row["function"]), (cls, row["result class"])):
        short = dotted.rpartition(".")[2]
        assert levyglass._LAZY.get(short) == dotted.rpartition(".")[0], \
            f"levyglass._LAZY does not export {short} from its module"
    for method in ("to_dataset", "from_dataset", "merge"):
        assert callable(getattr(cls, method, None)), f"{row['result class']} has no {method}"
    # warmed up, and its file described in the README's table
    assert re.search(rf"\blg\.{name}\(", inspect.getsource(_warmup.warm_up)), \
        f"_warmup.warm_up does not call lg.{name}"
    readme = README.read_text(encoding="utf-8")
    assert re.search(rf"^\| `{cls.__name__}\.to_dataset\(\)`, `levyglass {row['CLI command']} -o` \|",
                     readme, flags=re.M), f"README's 'Results as data' table has no row for {cls.__name__}"
    # the task kind, built and run
    kind = row["task kind"]
    if kind != NONE:
        assert kind in tasks.KINDS, f"no task kind {kind!r} in experiments.tasks.KINDS"
        assert kind in tasks._BUILDERS, f"no task builder for {kind!r} in experiments.tasks._BUILDERS"
    # the CLI command, in a module named after it
    command = row["CLI command"]
    assert command in cli.commands, f"no `levyglass {command}` command"
    module = cli.commands[command].callback.__module__
    assert module == f"levyglass.commands.{command}", f"`levyglass {command}` lives in {module}"
