"""The box and cell-grid records at the bottom of geometry, and the layering they allow:
geometry's modules import nothing above them and nothing inside a function."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from levyglass.geometry.box import Box, CellGrid, capped_cell, cell_grid, make_box, wrap

GEOMETRY = Path(__file__).resolve().parents[1] / "src" / "levyglass" / "geometry"


def test_make_box_checks_and_keeps_dimension():
    b = make_box((30, 120.0), (False, True))
    assert b == Box((30.0, 120.0), (False, True)) and len(b.lengths) == 2
    assert len(make_box((1, 2, 3), (True, True, True)).lengths) == 3
    with pytest.raises(ValueError, match="2 or 3"):
        make_box((1.0, 2.0, 3.0, 4.0), (True,) * 4)
    with pytest.raises(ValueError, match="one flag an axis"):
        make_box((1.0, 2.0), (True,))
    with pytest.raises(ValueError, match=r"lengths\[1\]"):
        make_box((1.0, -2.0), (False, True))


@pytest.mark.parametrize("lengths", [(10.0, 33.3), (7.0, 9.5, 12.25)])
def test_cell_grid_tiles_the_box_exactly(lengths):
    g = cell_grid(make_box(lengths, (False,) + (True,) * (len(lengths) - 1)), 2.0)
    assert isinstance(g, CellGrid) and len(g.shape) == len(lengths)
    for n, c, v in zip(g.shape, g.size, lengths):
        assert n == math.ceil(v / 2.0 - 1e-9) and c <= 2.0 + 1e-12
        assert abs(n * c - v) <= 1e-12 * v


def test_capped_cell_keeps_the_budget():
    lengths = (9000.0, 36000.0)
    c = capped_cell(lengths, 1.0, 16, 2e9)
    assert c > 1.0 and math.prod(lengths) / c**2 <= 2e9 / 16
    assert capped_cell((10.0, 10.0), 1.0, 16, 2e9) == 1.0


def test_wrap_into_period():
    assert wrap(-0.5, 10.0) == 9.5 and wrap(10.0, 10.0) == 0.0 and wrap(3.0, 10.0) == 3.0
    assert 0.0 <= wrap(-1e-18, 10.0) < 10.0


def _imports(path: Path):
    """(module-level relative imports, relative imports inside functions) of a file."""
    tree = ast.parse(path.read_text())
    top, inner = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            (top if node in tree.body else inner).append((node.level, node.module or ""))
    return top, inner


def test_geometry_has_no_deferred_package_imports():
    """No module of geometry imports a part of levyglass inside a function (the circle of
    deferred imports that held budget, index, radii and params together)."""
    bad = {}
    for p in sorted(GEOMETRY.rglob("*.py")):
        _, inner = _imports(p)
        if inner:
            bad[str(p.relative_to(GEOMETRY))] = inner
    assert not bad


def test_the_bottom_of_geometry_imports_nothing_above_it():
    top, _ = _imports(GEOMETRY / "box.py")
    assert top == []  # box imports nothing of the package
    top, _ = _imports(GEOMETRY / "budget.py")
    assert {m for _, m in top} == {"box"}
    for name in ("radii.py", "params.py"):  # below the index and the placement
        top, _ = _imports(GEOMETRY / name)
        assert not {m for _, m in top} & {"index", "packing", "placement", "placement.driver"}
