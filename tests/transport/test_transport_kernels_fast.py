"""The shortcuts the fast transport kernels take, against plain references: the
bit-level log used for histogram bins, and the per-cell disk table (periodic images)."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from levyglass.geometry.index import build_index
from levyglass.geometry.packing import Packing
from levyglass.transport import observables as O
from levyglass.transport.kernels import _approx_log, _logbin


@njit
def _logs(v):
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = _approx_log(v[i])
    return out


@njit
def _bins(v, lo, inv, nb, edges):
    out = np.empty(v.size, dtype=np.int64)
    for i in range(v.size):
        out[i] = _logbin(v[i], lo, inv, nb, edges)
    return out


def test_approx_log_accuracy():
    v = np.exp(np.random.default_rng(1).uniform(-20, 20, 200_000))
    v = np.concatenate([v, [1.0, 2.0, 0.5, np.nextafter(2.0, 0), np.nextafter(1.0, 2)]])
    assert np.abs(_logs(v) - np.log(v)).max() < 1e-3


def test_logbin_exact_at_edges():
    rng = np.random.default_rng(2)
    for lo_hi, per in ((O.STEP_RANGE, 10), (O.TIME_RANGE, 10), ((-1.0, 2.0), 7)):
        e = O._log_edges("b", per, lo_hi)
        lo, inv, nb, _ = O._log_bins(e)
        v = np.concatenate([np.exp(rng.uniform(np.log(e[0]) - 2, np.log(e[-1]) + 2, 100_000)),
                            e, np.nextafter(e, 0), np.nextafter(e, np.inf),
                            [0.0, -1.0, np.nan, np.inf]])
        ref = np.searchsorted(e, v, side="right")
        ref = np.where(v >= e[-1], nb + 1, ref)
        ref = np.where(np.isnan(v), 0, ref)
        assert np.array_equal(_bins(v, lo, inv, nb, e), ref)


def test_cell_table_images():
    # disks near the periodic edges are stored at the image nearest to each listing cell
    for boundary in ("slab", "periodic"):
        xe = 29.0 if boundary == "periodic" else 26.5  # across the x period, or not
        x = np.array([5.0, 20.0, xe, 15.0])
        y = np.array([0.5, 23.7, 12.0, 12.0])
        r = np.array([2.0, 1.5, 3.0, 1.0])
        p = Packing.from_arrays(x, y, r, 30.0, 24.0, boundary)
        g = O._grid(p)
        assert g.cell == O.TRANSPORT_CELL  # the rays' own grid, not the packing's index
        ix = build_index(p.centers, p.r, p.box, cell=g.cell)
        assert ix.grid == g.rays.grid
        (nx, ny), (cx, cy) = ix.grid.shape, ix.grid.size
        assert np.array_equal(ix.start, g.rays.start)
        E = g.rays.table.reshape(-1, 3)
        assert E.shape[0] == ix.items.size
        for c in range(nx * ny):
            jy, jx = divmod(c, nx)
            for k in range(ix.start[c], ix.start[c + 1]):
                j = ix.items[k]
                assert E[k, 2] == r[j] ** 2
                # the stored centre is an image of disk j, within half a period of the cell
                dy = E[k, 1] - y[j]
                assert abs(dy / p.ly - round(dy / p.ly)) < 1e-12
                assert abs(E[k, 1] - (jy + 0.5) * cy) <= 0.5 * p.ly
                dx = E[k, 0] - x[j]
                if boundary == "slab":
                    assert dx == 0.0
                else:
                    assert abs(dx / p.lx - round(dx / p.lx)) < 1e-12
                    assert abs(E[k, 0] - (jx + 0.5) * cx) <= 0.5 * p.lx


def test_the_walker_steps_resolve_by_dimension():
    """The loops call the steps by name (transport.dimension); a 2D record resolves to
    transport.plane, a 3D one to transport.space, a tuple of another length is refused
    at compile time naming its dimension."""
    from numba.core.errors import TypingError

    from levyglass.geometry.box import cell_grid, make_box
    from levyglass.transport import dimension, plane, space
    from levyglass.transport.records import RayCells

    @njit
    def zero(cells):
        return dimension.origin(cells)

    @njit
    def step(v, length, u):
        return dimension.moved(v, length, u)

    g2 = cell_grid(make_box((4.0, 6.0), (False, True)), 1.0)
    cells2 = RayCells(g2, (1.0, 1.0), np.zeros(25, dtype=np.int32), np.zeros(0))
    assert dimension.STEPS[2] is plane and dimension.STEPS[3] is space
    assert zero(cells2) == (0.0, 0.0)
    assert step((1.0, 2.0), 0.5, (1.0, -2.0)) == (1.5, 1.0)
    g3 = cell_grid(make_box((4.0, 4.0, 4.0), (False, True, True)), 1.0)
    cells3 = RayCells(g3, (1.0, 1.0, 1.0), np.zeros(65, dtype=np.int32), np.zeros(0))
    assert zero(cells3) == (0.0, 0.0, 0.0)
    assert step((1.0, 2.0, 3.0), 0.5, (1.0, -2.0, 4.0)) == (1.5, 1.0, 5.0)
    with pytest.raises(TypingError, match="dimension 4"):
        step((1.0, 2.0, 3.0, 4.0), 0.5, (1.0, -2.0, 4.0, 0.0))
