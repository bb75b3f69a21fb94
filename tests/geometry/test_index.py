"""The boundary-cell index: point_in_disk against brute force, build_index invariants."""

import numpy as np
from hypothesis import given, settings, strategies as st

from levyglass.geometry.box import make_box
from levyglass.geometry.index import build_index, point_in_disk


def brute_inside(px, py, x, y, r, lx, ly, periodic_x):
    dx = np.abs(x - px)
    if periodic_x:
        dx = np.minimum(dx, lx - dx)
    dy = np.abs(y - py)
    dy = np.minimum(dy, ly - dy)
    return np.any(dx * dx + dy * dy < r * r)


@settings(deadline=None, max_examples=40)
@given(seed=st.integers(0, 2**31 - 1), periodic=st.booleans(), cell=st.sampled_from([None, 0.7, 3.0]))
def test_point_in_disk_matches_brute_force(seed, periodic, cell):
    rng = np.random.default_rng(seed)
    lx, ly = 40.0, 60.0
    n = 30
    r = rng.uniform(0.3, 6.0, n)
    if periodic:
        x = rng.uniform(0, lx, n)
    else:
        x = rng.uniform(r, lx - r)
    y = rng.uniform(0, ly, n)
    ix = build_index(np.column_stack((x, y)), r, make_box((lx, ly), (periodic, True)), cell=cell)
    pts = rng.uniform([0, 0], [lx, ly], (400, 2))
    # points near disk boundaries too, where mistakes would hide
    k = rng.integers(0, n, 200)
    th = rng.uniform(0, 2 * np.pi, 200)
    rho = r[k] * (1 + rng.normal(0, 1e-3, 200))
    px2 = x[k] + rho * np.cos(th)
    py2 = np.mod(y[k] + rho * np.sin(th), ly)
    ok = (px2 >= 0) & (px2 < lx)
    pts = np.vstack([pts, np.column_stack([px2[ok], py2[ok]])])
    for px, py in pts:
        j = point_in_disk(px, py, np.column_stack((x, y)), r, ix)
        want = brute_inside(px, py, x, y, r, lx, ly, periodic)
        assert (j >= 0) == want, (px, py)
        if j >= 0:
            assert brute_inside(px, py, x[j:j + 1], y[j:j + 1], r[j:j + 1], lx, ly, periodic)


def test_index_cells_tile_box_exactly():
    ix = build_index(np.array([[5.0, 5.0]]), np.array([1.0]), make_box((10.0, 33.3), (False, True)),
                     cell=2.0)
    (nx, ny), (cx, cy) = ix.grid.shape, ix.grid.size
    assert nx * cx == 10.0 and abs(ny * cy - 33.3) < 1e-12
    assert ix.start[-1] == ix.items.size
