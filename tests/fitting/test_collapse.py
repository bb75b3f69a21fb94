"""P(r, t) collapses on the package's own grids (issue 14, item 3).

The reproduction once reported z = 1.77358 +- 0.000 for three unrelated P(r, t) series: that
is tau / (2 delta), the ratio of the log-spacing of the observation times
(``presets.log_times``) to that of the r bins (``observables._r_edges``), where the rescaled
bins of every time land on those of the others and the point-by-point collapse measure has a
cusp whatever the data.  These tests build P(r, t) with a known z on exactly those grids --
P(r, t) = t^(-2/z) g(r / t^(1/z)) in 2d, g(rho) = exp(-rho^beta), binned exactly from its
CDF and drawn with multinomial noise from fixed seeds -- and check that the binned measure
used by :func:`collapse_prt` recovers z with an honest error, at the grid ratio and away from
it, and shows no minimum at the grid ratio for data with another z.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import gammainc

from levyglass.fitting.scaling import (collapse_prt, collapse_quality, collapse_quality_binned,
                                        fit_z_collapse)
from levyglass.experiments import presets as ps
from levyglass.transport.observables import _r_edges

T_MAX = ps.SCALES["quick"].spread_t_max
TIMES = np.array(ps.log_times(T_MAX))           # what spread tasks observe
EDGES = _r_edges(None, float(TIMES[-1]))        # what spread() bins r in (default r_bins)
TAU = math.log(TIMES[1] / TIMES[0])
DELTA = math.log(EDGES[2] / EDGES[1])
Z_GRID = TAU / (2 * DELTA)                      # 1.77358 at quick scale
N_WALKERS = 20_000


def _prt(z, seed, n_walkers=N_WALKERS, beta=2.0, times=TIMES, edges=EDGES):
    """Walkers per annulus at each time, l(t) = t^(1/z): the fraction within r of a 2d
    density exp(-(r/l)^beta) is the regularised incomplete gamma P(2/beta, (r/l)^beta)."""
    rng = np.random.default_rng(seed)
    rows = []
    for t in times:
        p = np.diff(gammainc(2.0 / beta, (edges / t ** (1.0 / z)) ** beta))
        rows.append(rng.multinomial(n_walkers, np.append(p, max(0.0, 1.0 - p.sum())))[:-1])
    return np.array(rows)


def test_the_grid_ratio_aligns_the_bins():
    # log-uniform grids, and at tau / (2 delta) every time's rescaled bins are its
    # predecessor's shifted by two: the coincidence behind the reported 1.77358
    assert np.allclose(np.diff(np.log(TIMES)), TAU) and np.allclose(np.diff(np.log(EDGES[1:])), DELTA)
    assert Z_GRID == pytest.approx(1.77358, abs=1e-5)
    a = EDGES[1:-2] / TIMES[0] ** (1 / Z_GRID)
    b = EDGES[3:] / TIMES[1] ** (1 / Z_GRID)
    np.testing.assert_allclose(a, b, rtol=1e-9)


@pytest.mark.parametrize("z_true, seed, beta", [(1.5, 1, 2.0), (Z_GRID, 2, 1.0), (1.95, 3, 2.0)])
def test_fit_recovers_the_true_z(z_true, seed, beta):
    counts = _prt(z_true, seed, beta=beta)
    fit = fit_z_collapse(collapse_prt, EDGES, counts, TIMES, counts=True, n_boot=12, seed=seed)
    assert fit.method == "bootstrap"
    # Poisson noise of 2 10^4 walkers per time: sigma_z ~ 0.002
    assert 0 < fit.z_err < 0.01
    assert abs(fit.z - z_true) < 4 * fit.z_err
    # a collapse perfect within noise: chi-square per degree of freedom ~ 1
    assert 0.5 < fit.quality < 1.3
    if abs(z_true - Z_GRID) > 0.1:
        assert abs(fit.z - Z_GRID) > 0.1


@pytest.mark.parametrize("z_true, seed", [(1.5, 4), (1.95, 5)])
def test_no_minimum_at_the_grid_ratio(z_true, seed):
    counts = _prt(z_true, seed)
    zs = Z_GRID + 0.002 * np.arange(-5, 6)
    cs = [collapse_prt(EDGES, counts, TIMES, z, counts=True) for z in zs]
    q = np.array([c.quality for c in cs])
    # monotone through the grid ratio (towards the true z) ...
    d = np.diff(q)
    assert np.all(d > 0) if z_true < Z_GRID else np.all(d < 0)
    # ... and no cusp there: the value at the grid ratio lies on the chord of its neighbours
    def dip(v):
        return ((v[4] + v[6]) / 2 - v[5]) / v[5]

    assert abs(dip(q)) < 2e-3
    # the point measure (bin centres compared by interpolation) has the cusp on these very
    # data: without the binned measure the tests above fail
    old = np.array([collapse_quality(c.xs, c.ys, c.yerrs) for c in cs])
    assert dip(old) > 5e-3


@pytest.mark.parametrize("z_true, seed", [(1.5, 6), (Z_GRID, 7), (1.95, 8)])
def test_quality_is_best_at_the_true_z(z_true, seed):
    counts = _prt(z_true, seed)
    good = collapse_prt(EDGES, counts, TIMES, z_true, counts=True).quality
    assert 0.5 < good < 1.3
    for dz in (-0.2, 0.2):
        assert collapse_prt(EDGES, counts, TIMES, z_true + dz, counts=True).quality > 3 * good


def test_other_binnings_give_the_same_z():
    # the same walkers binned on 61 and on 100 r bins, observed at 9 or 12 times
    edges = np.concatenate([[0.0], np.geomspace(0.01, 5000.0, 61)])
    times = np.array(ps.log_times(T_MAX, n=9))
    zs = []
    for ed, tt in ((EDGES, TIMES), (edges, times)):
        fit = fit_z_collapse(collapse_prt, ed, _prt(1.65, 9, times=tt, edges=ed), tt, counts=True,
                             error="curvature")
        zs.append((fit.z, fit.z_err))
        assert abs(fit.z - 1.65) < 4 * fit.z_err + 1e-3
    assert abs(zs[0][0] - zs[1][0]) < 4 * math.hypot(zs[0][1], zs[1][1]) + 1e-3


def test_binned_measure_properties():
    x = [EDGES / 3.0, EDGES / 5.0]
    m = np.diff(gammainc(1.0, (EDGES / 4.0) ** 2)) * 1e6
    # the same expected counts on both curves' bins: no disagreement beyond the spline's bias
    assert collapse_quality_binned([x[0], x[0]], [m, m]) < 1e-2
    # curves whose supports do not overlap: inf
    far = [EDGES[1:] * 1e-9, EDGES[1:] * 1e9]
    assert collapse_quality_binned(far, [m[1:], m[1:]]) == math.inf
    q, n = collapse_quality_binned(x, [m, m], return_count=True)
    assert n > 0 and q > 1
    # probabilities instead of counts: a relative measure, still smallest for a true collapse
    assert collapse_quality_binned([x[0], x[0]], [m / 1e6, m / 1e6], counts=False) < \
        collapse_quality_binned(x, [m / 1e6, m / 1e6], counts=False)
    with pytest.raises(ValueError):
        collapse_quality_binned([x[0]], [m])
    with pytest.raises(ValueError):
        collapse_quality_binned(x, [m[:-1], m])


# ----------------------------------------------------------------------------- reproduce
def test_prt_presets_run_their_T_series():
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("quick")
    for pid, rs, mfps in (("fig:res_d2r_fig", 2.0, {1.0}), ("fig:prt_lambda", 6.0, {0.1, 10.0}),
                          ("fig:prt_T_t", 6.0, {1.0})):
        tasks = build_tasks([pid], sc)
        tr = [t for t in tasks if t.kind == "transmit"]
        assert {t.params["pack"]["rs"] for t in tr} == {rs}
        assert {t.params["mfp"] for t in tr} == mfps
        assert all("fill" not in t.params["pack"] for t in tr)
    # and they are the tables' own tasks: nothing more to run in a full reproduction
    shared = {t.key for t in build_tasks(["tab:z_d2r"], sc)}
    assert {t.key for t in build_tasks(["fig:res_d2r_fig"], sc) if t.kind == "transmit"} <= shared
    shared = {t.key for t in build_tasks(["tab:z_mfp_max"], sc)}
    assert {t.key for t in build_tasks(["fig:prt_lambda"], sc) if t.kind == "transmit"} <= shared


class _FakeResults:
    """Stored results stand-in: T(L) with z_T for every slab series, P(r, t) with z_P."""

    def __init__(self, z_T, z_P, seed=0):
        self.z_T, self.z_P, self.seed = z_T, z_P, seed
        self.asked = []

    def T_series(self, s):
        self.asked.append(s)
        L = s.rs * np.array([10, 14, 20, 28, 40, 57, 80], float)
        n = np.full(L.size, 10_000)
        k = np.round(n * 0.5 * (L / L[0]) ** (1 - self.z_T)).astype(int)
        T = k / n
        return dict(L=L, T=T, T_err=np.sqrt(T * (1 - T) / n), transmitted=k, n_rays=n, samples=None)

    def spread(self, s):
        times = TIMES
        return SimpleNamespace(times=times, r_edges=EDGES, p_rt=_prt(self.z_P, self.seed, 5000),
                               msd=times ** (2 / self.z_P), msd_error=0.01 * times ** (2 / self.z_P))


def test_prt_panels_use_z_from_T(tmp_path, monkeypatch):
    from levyglass.experiments.reproduce.sections import spread
    from levyglass.experiments.reproduce.output import _slug
    from levyglass.experiments.reproduce.contents import Section

    titles = []
    save = spread._fig

    def _fig(fig, path):
        titles.extend(ax.get_title() for ax in fig.axes)
        save(fig, path)

    monkeypatch.setattr(spread, "_fig", _fig)
    sc = ps.get_scale("quick")
    sec = Section(ps.get_preset("fig:res_d2r_fig"))
    res = _FakeResults(z_T=1.9, z_P=1.6)
    spread.analyse_prt_rs2(sec, res, sc, tmp_path, None)
    # side by side: the collapse at the T(L) z, then at the z that minimises it
    assert len(titles) == 2 and "z = 1.90 ± " in titles[0] and "from T(L)" in titles[0]
    assert "minimising the collapse" in titles[1] and "z = 1.6" in titles[1]
    # and the late-time MSD gives its own z = 2 / slope (here MSD = t^(2/1.6))
    (k,) = [k for k in sec.numbers if k.startswith("z from the late-time MSD")]
    assert sec.numbers[k][0] == pytest.approx(1.6, abs=1e-6)
    # the R_S = 2.2 box is rescaled with z from the R_S = 2 slabs
    assert [(s.kind, s.rs, s.alpha, s.mfp, s.fill) for s in res.asked] == [("transmit", 2.0, 1.0, 1.0, None)]
    (k,) = [k for k in sec.numbers if k.startswith("z from T(L)")]
    zT = sec.numbers[k]
    assert zT["z"] == pytest.approx(1.9, abs=0.01) and zT["z_err"] > 0 and "R_S=2," in zT["series"]
    (k,) = [k for k in sec.numbers if k.startswith("P(r,t) collapse quality at z from T(L)")]
    q_T = sec.numbers[k]
    # secondary: the z minimising the collapse is P(r, t)'s own, and collapses better
    (k,) = [k for k in sec.numbers if k.startswith("z minimising the P(r,t) collapse")]
    z_c, e_c = sec.numbers[k]
    assert abs(z_c - 1.6) < max(4 * e_c, 0.02)
    assert sec.numbers[[k for k in sec.numbers if "at its minimum" in k][0]] < q_T
    assert (tmp_path / f"{_slug('fig:res_d2r_fig')}.png").stat().st_size > 1000


def test_prt_lambda_panels_take_z_from_their_own_lambda(tmp_path, monkeypatch):
    import levyglass.fitting.scaling as scaling
    from levyglass.experiments.reproduce.sections import spread
    from levyglass.experiments.reproduce.contents import Section

    fit = scaling.fit_z_collapse
    monkeypatch.setattr(scaling, "fit_z_collapse",
                        lambda *a, **k: fit(*a, **{**k, "error": "curvature"}))  # no bootstrap
    sec = Section(ps.get_preset("fig:prt_lambda"))
    res = _FakeResults(z_T=1.93, z_P=1.93)
    spread.analyse_prt_lambda(sec, res, ps.get_scale("quick"), tmp_path, None)
    assert sorted((s.kind, s.rs, s.alpha, s.mfp) for s in res.asked) == [
        ("transmit", 6.0, 1.2, 0.1), ("transmit", 6.0, 1.2, 10.0)]
    zs = {k: v for k, v in sec.numbers.items() if k.startswith("z from T(L)")}
    assert len(zs) == 2 and all(v["z"] == pytest.approx(1.93, abs=0.01) for v in zs.values())
    assert {v["series"] for v in zs.values()} == {s.label() for s in res.asked}
