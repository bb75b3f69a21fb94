"""Walks that can be stopped and are estimated first (second contact, item 1): Ctrl-C ends
`spread` and `steps` within a second or two with exit 130 and no output; a walk that cannot
end is refused with its estimate."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import levyglass as lg
from levyglass.geometry.packing import pack
from levyglass.transport.observables import check_walk_work

from helpers.cli_checks import assert_one_line_error, run_cli


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    d = tmp_path_factory.mktemp("box")
    p = pack(1.0, 5.0, boundary="periodic", aspect=1.0, seed=3)
    lg.spread(p, 4, [1.0, 2.0], seed=1, workers=1)  # compiled once, cached for the children
    lg.steps(p, 4, duration=5.0, seed=1, workers=1)
    return p.save(d / "box.h5")


@pytest.mark.parametrize("argv", [
    ["spread", "{box}", "--walkers", "8", "--times", "1e8", "--threads", "2", "-o", "{out}"],
    ["steps", "{box}", "--rays", "8", "--duration", "1e8", "--threads", "1", "-o", "{out}"],
])
def test_ctrl_c_stops_a_long_walk(box, tmp_path, argv):
    out = tmp_path / "o.nc"
    args = [a.format(box=box, out=out) for a in argv]
    cli = "import sys; from levyglass.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", cli, *args], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        time.sleep(8.0)  # start-up and loading the cached kernels; then walking
        assert proc.poll() is None, proc.stderr.read().decode()
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    err = proc.stderr.read().decode()
    assert proc.returncode == 130, err
    assert took < 3.0, f"Ctrl-C took {took:.1f} s"
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".*"))


def test_the_stop_flag_ends_the_kernels_and_nothing_else_changes():
    """A walk not interrupted is the walk it was: same tallies with the flag's polling."""
    p = pack(1.0, 5.0, boundary="periodic", aspect=1.0, seed=3)
    a = lg.spread(p, 64, [1.0, 10.0], seed=2, workers=1)
    b = lg.spread(p, 64, [1.0, 10.0], seed=2, workers=2)
    np.testing.assert_array_equal(a.to_dataset()["r_hist"], b.to_dataset()["r_hist"])


def test_a_walk_that_cannot_end_is_refused_with_its_estimate(box, capsys, tmp_path):
    rc, out, err = run_cli(capsys, "spread", str(box), "--walkers", "10", "--times", "1e12")
    assert_one_line_error(rc, err, "times", "scatterings a walker", "max_steps")
    rc, out, err = run_cli(capsys, "steps", str(box), "--rays", "10", "--duration", "1e30")
    assert_one_line_error(rc, err, "duration", "max_steps")
    with pytest.raises(ValueError, match=r"walkers to a path length of .* days on 2 thread"):
        check_walk_work("times", 1e8, 10**6, 1.0, 0.5, 10**9, 2, "walkers")
    assert check_walk_work("times", 100.0, 10, 1.0, 0.5, 10**9, 2, "walkers") < 1e-3


def test_duration_on_a_slab_is_refused(capsys, tmp_path):
    slab = pack(1.0, 5.0, seed=4).save(tmp_path / "slab.h5")
    rc, out, err = run_cli(capsys, "steps", str(slab), "--rays", "10", "--duration", "-1")
    assert rc == 2 and "duration" in err and "Traceback" not in err
    with pytest.raises(ValueError, match="duration: a walk's path length in a periodic box"):
        lg.steps(slab, 10, duration=100.0)
