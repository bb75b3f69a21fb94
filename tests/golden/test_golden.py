"""Golden digests: packings and transport results bit for bit as recorded (tests/golden).

A refactor must keep them; a change that alters results on purpose regenerates
``tests/golden/digests.json`` with ``python tests/golden/make.py`` and says why in its commit.
They hold on any x86-64 machine: nothing on the way goes through numpy's CPU-specific
SIMD paths for powers and logarithms (radii, histogram edges and sampling times use the C
library element by element, as the numba kernels do).
"""

import json
from pathlib import Path

import pytest

from golden.make import compute

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def digests():
    return compute()


def _recorded():
    return json.loads((HERE / "digests.json").read_text())


@pytest.mark.parametrize("part", ["packings", "transport"])
def test_golden_digests(digests, part):
    want = _recorded()[part]
    got = digests[part]
    assert set(got) == set(want)
    bad = sorted(k for k in want if got[k] != want[k])
    assert not bad, f"results changed for {bad}"


def test_transport_digests_do_not_depend_on_threads(digests):
    t = digests["transport"]
    for k in t:
        if k.endswith("-w1"):
            assert t[k] == t[k[:-1] + "2"], k
