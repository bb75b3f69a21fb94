"""What the CLI tests share: running the CLI in this process, the one-line error check
(``levyglass: error: ...`` on stderr, exit status 2, no traceback) and two tiny packing
files (written once a session by the ``three_disk_files`` fixture of conftest.py)."""

from __future__ import annotations

import numpy as np

from levyglass.cli import main
from levyglass.geometry.packing import Packing


def run_cli(capsys, *argv):
    """Run the CLI in this process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, *words):
    """``err`` is one line ``levyglass: error: ...`` holding every word, and ``rc`` is 2."""
    assert rc == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), err
    assert lines[0].startswith("levyglass: error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, err)


def write_three_disk_files(d):
    """``d/slab.h5`` (24 x 40, hard walls) and ``d/box.h5`` (30 x 40, periodic): three disks
    each, for commands that only need a valid packing file."""
    x = np.array([5.0, 15.0, 10.0])
    y = np.array([10.0, 20.0, 32.0])
    r = np.array([3.0, 2.5, 1.5])
    Packing.from_arrays(x, y, r, 24.0, 40.0, "slab").save(d / "slab.h5")
    Packing.from_arrays(x, y, r, 30.0, 40.0, "periodic").save(d / "box.h5")
    return d
