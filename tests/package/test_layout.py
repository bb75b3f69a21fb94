"""The map of the package, docs/layout.md, against the file tree and the imports.

The page lists every module of ``src/levyglass`` in a table under its layer, layers bottom
first.  These tests read the page (so that after a rename only the page needs editing) and
fail when a module is missing from it, listed but absent, listed twice, or imports from a
layer after its own (imports inside functions included).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
LAYOUT = ROOT / "docs" / "layout.md"
README = ROOT / "README.md"

_ROW = re.compile(r"^\|\s*`(levyglass/[^`]+\.py)`\s*\|\s*\S")


def _layers() -> dict[str, list[str]]:
    """{layer heading: [module paths, as in the page]}, in the page's order."""
    layers: dict[str, list[str]] = {}
    current = None
    for line in LAYOUT.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            current = line[3:].strip()
            layers[current] = []
        m = _ROW.match(line)
        if m:
            assert current is not None, f"{line!r} is listed before the first layer heading"
            layers[current].append(m.group(1))
    return layers


def _on_disk() -> set[str]:
    return {p.relative_to(SRC).as_posix() for p in (SRC / "levyglass").rglob("*.py")
            if "__pycache__" not in p.parts}


def _module_name(path: str) -> str:
    parts = path.removesuffix(".py").split("/")
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _lazy_names() -> dict[str, str]:
    """``levyglass._LAZY``, read from the source (name -> owning module)."""
    tree = ast.parse((SRC / "levyglass" / "__init__.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "_LAZY" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("levyglass/__init__.py has no _LAZY")


def _imports(path: str, modules: set[str], lazy: dict[str, str]):
    """(line, imported levyglass module) of every import in the module at ``path``."""
    name = _module_name(path)
    package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
    tree = ast.parse((SRC / path).read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "levyglass":
                    yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "levyglass":
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in modules:  # from . import module
                    yield node.lineno, sub
                elif target == "levyglass" and a.name in lazy:  # from levyglass import pack
                    yield node.lineno, lazy[a.name]
                else:
                    yield node.lineno, target


def test_every_module_is_on_the_map_and_every_listed_module_exists():
    listed = [p for mods in _layers().values() for p in mods]
    twice = sorted({p for p in listed if listed.count(p) > 1})
    assert not twice, f"listed twice in docs/layout.md: {twice}"
    disk = _on_disk()
    missing = sorted(disk - set(listed))
    absent = sorted(set(listed) - disk)
    assert not missing, f"modules missing from docs/layout.md: {missing}"
    assert not absent, f"docs/layout.md lists modules that do not exist: {absent}"


def test_imports_go_one_way_down_the_layers():
    layers = _layers()
    layer_of = {_module_name(p): i for i, mods in enumerate(layers.values()) for p in mods}
    names = list(layers)
    lazy = _lazy_names()
    wrong = []
    for mods in layers.values():
        for path in mods:
            src = _module_name(path)
            for line, target in _imports(path, set(layer_of), lazy):
                while target not in layer_of and "." in target:  # a name inside a module
                    target = target.rpartition(".")[0]
                assert target in layer_of, f"{path}:{line} imports {target}, which is not on the map"
                if layer_of[target] > layer_of[src]:
                    wrong.append(f"{path}:{line} ({names[layer_of[src]]}) imports {target} "
                                 f"({names[layer_of[target]]})")
    assert not wrong, "imports against the layers of docs/layout.md:\n" + "\n".join(wrong)


def test_the_readme_links_the_map():
    text = README.read_text(encoding="utf-8")
    assert "(docs/layout.md)" in text
    assert "Imports go one way" in LAYOUT.read_text(encoding="utf-8")
