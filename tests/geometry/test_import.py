"""``levyglass import``: packings from other tools (CSV, NPZ, HDF5 x, y, r), checked on the way in."""

from __future__ import annotations

import json

import numpy as np
import pytest

import levyglass as lg
from levyglass.cli import main
from levyglass.geometry.importing import import_packing
from levyglass.geometry.packing import load_packing


@pytest.fixture(scope="module")
def ref():
    return lg.pack(1.0, 8.0, seed=11)


def _csv(path, p, *, box=True, extra=False):
    lines = []
    if box:
        lines += [f"# lx = {p.lx!r}", f"# ly = {p.ly!r}", f"# boundary = {p.boundary}"]
    lines.append("id,r,y,x" if extra else "x,y,r")
    for i, (x, y, r) in enumerate(zip(p.x.tolist(), p.y.tolist(), p.r.tolist())):
        lines.append(f"{i},{r!r},{y!r},{x!r}" if extra else f"{x!r},{y!r},{r!r}")
    path.write_text("\n".join(lines) + "\n")
    return path


def _same(a, b):
    return (np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y) and np.array_equal(a.r, b.r)
            and a.lx == b.lx and a.ly == b.ly and a.boundary == b.boundary)


def test_csv_roundtrip_is_exact(tmp_path, ref):
    p = import_packing(_csv(tmp_path / "a.csv", ref))
    assert _same(p, ref)
    q = import_packing(_csv(tmp_path / "b.csv", ref, box=False, extra=True), lx=ref.lx, ly=ref.ly)
    assert _same(q, ref)
    assert p.params["format"] == "csv" and p.seed is None


def test_npz_and_hdf5(tmp_path, ref):
    import h5py

    np.savez(tmp_path / "a.npz", x=ref.x, y=ref.y, r=ref.r, lx=ref.lx, ly=ref.ly)
    assert _same(import_packing(tmp_path / "a.npz"), ref)
    with h5py.File(tmp_path / "a.h5", "w") as h:
        for k in "xyr":
            h[k] = getattr(ref, k)
        h.attrs["lx"] = ref.lx
        h.attrs["ly"] = ref.ly
    assert _same(import_packing(tmp_path / "a.h5"), ref)


def test_npz_with_objects_is_not_unpickled(tmp_path):
    np.savez(tmp_path / "o.npz", x=np.array([object()], dtype=object), y=[1.0], r=[1.0])
    with pytest.raises(ValueError, match="o.npz.*object arrays are refused") as e:
        import_packing(tmp_path / "o.npz", lx=10, ly=10)
    assert "allow_pickle" not in str(e.value)  # numpy's hint to unpickle is not passed on
    np.save(tmp_path / "o.npy", np.array([object()], dtype=object))
    with pytest.raises(ValueError, match="object arrays are refused") as e:
        import_packing(tmp_path / "o.npy", lx=10, ly=10, fmt="npz")
    assert "allow_pickle" not in str(e.value)


def test_import_refuses_overlaps_and_missing_box(tmp_path):
    f = tmp_path / "o.csv"
    f.write_text("x,y,r\n5,10,3\n7,10,2\n")
    with pytest.raises(ValueError, match=r"o\.csv: disks overlap.*disks 0 .* and 1 "):
        import_packing(f, lx=24, ly=40)
    with pytest.raises(ValueError, match=r"lx is neither in the file nor given"):
        import_packing(f)
    g = tmp_path / "g.csv"
    g.write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="no column 'r'"):
        import_packing(g, lx=24, ly=40)


def test_periodic_centres_are_wrapped(tmp_path):
    f = tmp_path / "w.csv"
    f.write_text("x,y,r\n-1,45,1\n10,10,2\n")
    p = import_packing(f, lx=20, ly=40, boundary="periodic")
    assert p.x.tolist() == [19.0, 10.0] and p.y.tolist() == [5.0, 10.0]


def test_cli_import_then_transmit(tmp_path, ref, capsys):
    src = _csv(tmp_path / "a.csv", ref)
    out = tmp_path / "a.h5"
    assert main(["import", str(src), "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_disks"] == ref.n and s["packing"] == str(out)
    p = load_packing(out)
    assert _same(p, ref) and p.params["imported_from"] == str(src)
    assert main(["transmit", str(out), "--rays", "100", "--seed", "1", "--threads", "1"]) == 0


def test_cli_import_bad_file_one_line(tmp_path, capsys):
    f = tmp_path / "o.csv"
    f.write_text("x,y,r\n5,10,3\n7,10,2\n")
    rc = main(["import", str(f), "-o", str(tmp_path / "o.h5"), "--lx", "24", "--ly", "40"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "overlap" in err
    assert not (tmp_path / "o.h5").exists()
