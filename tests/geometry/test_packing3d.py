"""Packings of spheres (3D): the container, its index, overlap check and file, against
independent computations (brute force, scipy's cKDTree with minimum image)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from levyglass.geometry.box import make_box
from levyglass.geometry.index import build_index, point_in_sphere
from levyglass.geometry.packing import Packing, load_packing

from helpers.spheres import rejection_spheres


def _kdtree_pairs(centers, r, box):
    """Overlapping pairs by cKDTree (periodic axes through ``boxsize``; a slab's x is not
    periodic, so it gets a period far larger than the box)."""
    lengths = np.array(box.lengths)
    size = np.where(box.periodic, lengths, 10 * lengths.max() + 10 * r.max())
    t = cKDTree(centers, boxsize=size)
    pairs = t.query_pairs(2 * r.max())
    out = set()
    for i, j in pairs:
        d = np.abs(centers[i] - centers[j])
        d = np.minimum(d, size - d)
        if np.sum(d * d) < (r[i] + r[j] - 1e-9) ** 2:
            out.add((min(i, j), max(i, j)))
    return out


@pytest.fixture(scope="module", params=["slab", "periodic"])
def spheres(request):
    periodic_x = request.param == "periodic"
    lengths = (24.0, 30.0, 27.0)
    radii = np.sort(np.random.default_rng(1).uniform(1.0, 5.0, 400))[::-1]
    c, r = rejection_spheres(radii, lengths, periodic_x, n_try=200, seed=2)
    return c, r, make_box(lengths, (periodic_x, True, True))


def test_no_overlap_found_where_there_is_none(spheres):
    c, r, box = spheres
    p = Packing.from_centers(c, r, box)
    assert p.dim == 3 and p.n == len(r) > 100
    assert p.overlaps()[0] == 0 == len(_kdtree_pairs(c, r, box))


def test_overlaps_agree_with_kdtree(spheres):
    c, r, box = spheres
    rng = np.random.default_rng(3)
    c = c.copy()
    # push some spheres onto others, across the periodic faces too
    for i in rng.choice(len(r), 20, replace=False):
        j = rng.integers(len(r))
        c[i, 1:] = np.mod(c[j, 1:] + rng.normal(0, 1.0, 2), np.array(box.lengths[1:]))
    c[:, 1:] = np.where(c[:, 1:] >= np.array(box.lengths[1:]), 0.0, c[:, 1:])
    expect = _kdtree_pairs(c, r, box)
    assert len(expect) >= 10
    p = Packing.from_centers(c, r, box, check_overlaps=False)
    m, pairs = p.overlaps(max_pairs=10_000)
    assert m == len(expect)
    assert {tuple(int(v) for v in q) for q in pairs} == expect
    with pytest.raises(ValueError, match="spheres overlap"):
        Packing.from_centers(c, r, box)


def test_point_in_sphere_against_brute_force(spheres):
    c, r, box = spheres
    ix = build_index(c, r, box, cell=1.3)
    rng = np.random.default_rng(4)
    pts = rng.uniform(0, 1, (4000, 3)) * np.array(box.lengths)
    lengths = np.array(box.lengths)
    size = np.where(box.periodic, lengths, np.inf)
    inside = 0
    for q in pts:
        d = np.abs(c - q)
        d = np.minimum(d, np.where(np.isfinite(size), size - d, d))
        brute = np.flatnonzero(np.sum(d * d, axis=1) < r * r)
        got = point_in_sphere(q[0], q[1], q[2], c, r, ix)
        assert (got == -1) == (brute.size == 0)
        if brute.size:
            assert got in brute
            inside += 1
    assert inside > 200


def test_index_lists_every_boundary_crossing(spheres):
    """Each sphere is listed in a cell iff its surface passes through the cell (to the
    index's tolerance), and marks the cells it contains in ``cover``."""
    c, r, box = spheres
    ix = build_index(c, r, box, cell=2.0)
    nx, ny, nz = ix.grid.shape
    sx, sy, sz = ix.grid.size
    assert nx * sx == pytest.approx(box.lengths[0]) and nz * sz == pytest.approx(box.lengths[2])
    i = int(np.argmax(r))
    listed = {k for k in range(nx * ny * nz) if i in ix.items[ix.start[k]:ix.start[k + 1]]}
    covered = set(np.flatnonzero(ix.cover == i).tolist())
    lengths = np.array(box.lengths)
    for k in range(nx * ny * nz):
        gx, rest = k % nx, k // nx
        gy, gz = rest % ny, rest // ny
        lo = np.array([gx * sx, gy * sy, gz * sz])
        corners = lo + np.array([[a, b, e] for a in (0, sx) for b in (0, sy) for e in (0, sz)])
        d = corners - c[i]
        d[:, 1:] -= lengths[1:] * np.round(d[:, 1:] / lengths[1:])
        if box.periodic[0]:
            d[:, 0] -= lengths[0] * np.round(d[:, 0] / lengths[0])
        far = np.sqrt(np.sum(d * d, axis=1)).max()
        if far < r[i] - 1e-6:
            assert k in covered
        if k in covered:
            assert k not in listed
    assert len(listed) > 0


def test_file_round_trip(tmp_path, spheres):
    c, r, box = spheres
    p = Packing.from_centers(c, r, box, params={"dim": 3}, seed=7)
    q = load_packing(p.save(tmp_path / "s.h5"))
    assert q.dim == 3 and q.box == p.box and q.seed == 7
    np.testing.assert_array_equal(q.centers, p.centers)
    np.testing.assert_array_equal(q.r, p.r)
    assert q.checksum() == p.checksum()
    import xarray as xr

    ds = xr.open_dataset(tmp_path / "s.h5", engine="h5netcdf")
    assert set(ds.data_vars) >= {"x", "y", "z", "r"} and ds["z"].attrs["units"] == "r_min"


def test_filling_fraction_is_sphere_volume_over_box(spheres):
    c, r, box = spheres
    p = Packing.from_centers(c, r, box)
    assert p.filling_fraction == pytest.approx(np.sum(4 / 3 * np.pi * r ** 3) / np.prod(box.lengths))
    assert p.lz == box.lengths[2] and p.z.shape == (p.n,)


@pytest.mark.parametrize("bad, match", [
    (dict(shift=(0, 0, 40.0)), r"every z must be in \[0, lz\)"),
    (dict(shift=(-30.0, 0, 0)), "not inside the slab"),
    (dict(shape=2), r"centers must have shape \(n, 3\)"),
])
def test_bad_spheres_refused(spheres, bad, match):
    c, r, box = spheres
    if box.periodic[0] and "shift" in bad and bad["shift"][0]:
        pytest.skip("x is periodic")
    c = c.copy()
    if "shift" in bad:
        c[0] += np.array(bad["shift"])
    if "shape" in bad:
        c = c[:, :2]
    with pytest.raises(ValueError, match=match):
        Packing.from_centers(c, r, box)


def test_sphere_wider_than_a_period_refused():
    box = make_box((40.0, 9.0, 40.0), (False, True, True))
    with pytest.raises(ValueError, match="does not fit the period ly"):
        Packing.from_centers([[20.0, 1.0, 1.0]], [5.0], box)
