"""Shared fixtures of the test suite, and ``tests/`` on the import path so that test modules
import their helpers as ``helpers.<module>`` (never another test module).

The tests are grouped by area: ``geometry/``, ``transport/``, ``fitting/``, ``experiments/``,
``cli/``, ``package/`` (files, CF metadata, the map, the README, warm-up), ``golden/``.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
#: the repository: README.md, docs/, src/
ROOT = TESTS.parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

# A suite started in the background by a non-interactive shell (`make test &`, nohup, some CI
# runners) inherits SIGINT ignored, and so would every CLI process the Ctrl-C tests start:
# they would never see the Ctrl-C they test. Python's own handler here gives the children
# the default disposition, so they install theirs.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def three_disk_files(tmp_path_factory):
    """A directory with ``slab.h5`` (24 x 40, hard walls) and ``box.h5`` (30 x 40, periodic),
    three disks each, for commands that only need a valid packing file."""
    from helpers.cli_checks import write_three_disk_files

    return write_three_disk_files(tmp_path_factory.mktemp("three_disks"))
