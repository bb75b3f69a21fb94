"""Outputs that cannot destroy (issue: second contact): ``-o`` writes only a regular file or
a new path; a device, FIFO, socket or symbolic link at the path is refused, and so is an
output that is the command's own input; replacing an existing file says so on stderr; the
temporary name never fails where the final name would not."""

import os
import stat

import numpy as np
import pytest

from helpers.cli_checks import assert_one_line_error, run_cli
from levyglass._files import atomic_write


def test_a_fifo_is_refused_and_left_alone(capsys, tmp_path, three_disk_files):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    rc, out, err = run_cli(capsys, "transmit", three_disk_files / "slab.h5", "--rays", "10", "-o", fifo)
    assert_one_line_error(rc, err, "--out", "FIFO")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_symlink_is_refused_and_left_alone(capsys, tmp_path, three_disk_files):
    target = tmp_path / "real.nc"
    target.write_text("keep")
    link = tmp_path / "link.nc"
    link.symlink_to(target)
    rc, out, err = run_cli(capsys, "transmit", three_disk_files / "slab.h5", "--rays", "10", "-o", link)
    assert_one_line_error(rc, err, "--out", "symbolic link")
    assert link.is_symlink() and target.read_text() == "keep"


def test_an_output_that_is_the_input_is_refused(capsys, tmp_path):
    f = tmp_path / "ok.npz"
    np.savez(f, x=np.array([5.0]), y=np.array([5.0]), r=np.array([2.0]), lx=20.0, ly=20.0)
    before = f.read_bytes()
    rc, out, err = run_cli(capsys, "import", f, "-o", f)
    assert_one_line_error(rc, err, "--out", "input")
    assert f.read_bytes() == before


def test_replacing_a_file_says_so(capsys, tmp_path, three_disk_files):
    out = tmp_path / "t.nc"
    out.write_text("old")
    rc, _, err = run_cli(capsys, "transmit", three_disk_files / "slab.h5", "--rays", "10", "--seed", "1",
                         "-o", out)
    assert rc == 0, err
    assert "replaced the file that was there" in err and out.read_bytes()[:4] == b"\x89HDF"


def test_a_long_name_is_written_and_a_too_long_one_refused_before_work(capsys, tmp_path, three_disk_files):
    name = "t" * 250 + ".nc"   # 253 bytes: the old temporary name (+ .tmp-pid) passed 255
    rc, _, err = run_cli(capsys, "transmit", three_disk_files / "slab.h5", "--rays", "10", "--seed", "1",
                         "-o", tmp_path / name)
    assert rc == 0, err
    assert (tmp_path / name).is_file()
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    rc, _, err = run_cli(capsys, "transmit", three_disk_files / "slab.h5", "--rays", "10",
                         "-o", tmp_path / ("u" * 300))
    assert_one_line_error(rc, err, "--out", "longer than")


def test_the_api_never_replaces_what_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="FIFO"):
        atomic_write(fifo, "x")
    d = tmp_path / "dir"
    d.mkdir()
    with pytest.raises(ValueError, match="directory"):
        atomic_write(d, "x")
