"""Tests of levyglass.plots and of the ``levyglass geometry`` / ``plot geometry`` commands."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from levyglass import plots  # noqa: E402
from levyglass.fitting.fits import fit_power_law, fit_z  # noqa: E402
from levyglass.fitting.scaling import collapse_time_transmission  # noqa: E402
from levyglass.geometry.measures import va_analytic  # noqa: E402
from levyglass.geometry.packing import Packing  # noqa: E402
from levyglass.geometry.radii import radii  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_ok(path):
    data = open(path, "rb").read()
    assert data[:8] == PNG_MAGIC and len(data) > 1000
    return data


def _lattice_packing(boundary="slab", lx=40.0, ly=80.0):
    """Non-overlapping disks on a grid, some touching the periodic edges."""
    xs, ys, rs = [], [], []
    for i, x in enumerate(np.arange(5.0, lx, 10.0)):
        for j, y in enumerate(np.arange(0.5, ly, 10.0)):
            xs.append(x if boundary == "slab" else x - 4.5)
            ys.append(y)
            rs.append(1.0 + (i + j) % 4)
    return Packing.from_arrays(xs, ys, rs, lx, ly, boundary=boundary)


# ----------------------------------------------------------------------------- packing
def test_periodic_images_counts():
    x = np.array([5.0, 20.0, 1.0])
    y = np.array([1.0, 50.0, 99.0])
    r = np.array([2.0, 3.0, 2.0])
    xi, yi, ri = plots.periodic_images(x, y, r, 50.0, 100.0, periodic_x=False)
    # disk 0 crosses y = 0 (image at y + 100), disk 2 crosses y = 100 (image at y - 100)
    assert sorted(yi.tolist()) == [-1.0, 101.0]
    xi, yi, ri = plots.periodic_images(x, y, r, 50.0, 100.0, periodic_x=True)
    # periodic box: disk 0 still only crosses y = 0 (1 image); disk 2 crosses x = 0 and
    # y = 100: x, y and corner images (3)
    assert ri.size == 4
    assert {(a, b) for a, b in zip(xi, yi)} == {(5.0, 101.0), (51.0, 99.0), (1.0, -1.0), (51.0, -1.0)}


@pytest.mark.parametrize("boundary", ["slab", "periodic"])
def test_plot_packing_png_and_artists(tmp_path, boundary):
    p = _lattice_packing(boundary)
    ax = plots.plot_packing(p)
    colls = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    xi, _, _ = plots.periodic_images(p.x, p.y, p.r, p.lx, p.ly, periodic_x=boundary == "periodic")
    assert len(colls) == 2  # the disks and their images
    assert len(colls[0].get_offsets()) == p.n
    assert len(colls[1].get_offsets()) == xi.size > 0
    assert len(ax.patches) == 1  # the box frame
    frame = ax.patches[0]
    assert (frame.get_width(), frame.get_height()) == (p.lx, p.ly)
    out = plots.save_figure(ax, tmp_path / "p.png")
    _png_ok(out)
    ax2 = plots.plot_packing(p, images=False)
    assert len(ax2.collections) == 1
    plt.close("all")


def test_plot_packing_many_disks_fast(tmp_path):
    import time

    rng = np.random.default_rng(0)
    n = 100_000
    r = radii(n, 20.0, 1.0) * 0.05
    p = Packing.from_arrays(rng.uniform(2, 118, n), rng.uniform(0, 480, n), r, 120.0, 480.0,
                            check_overlaps=False)  # drawing speed only: overlaps do not matter
    t0 = time.perf_counter()
    ax = plots.plot_packing(p)
    plots.save_figure(ax, tmp_path / "big.png", dpi=60)
    assert time.perf_counter() - t0 < 30
    _png_ok(tmp_path / "big.png")


# ----------------------------------------------------------------------------- curves
def test_analysis_plots_png(tmp_path):
    L = np.geomspace(60, 6000, 6)
    phi = 0.5 * L**-0.25
    fr = fit_power_law(L, phi, 0.01 * phi)
    ax = plots.plot_phi(L, phi, fit=fr, label="a=0.75")
    assert len(ax.lines) == 2  # markers + fit
    _png_ok(plots.save_figure(ax, tmp_path / "phi.png"))

    rm = L / 6
    ax = plots.plot_va(L, 0.8, sampled=va_analytic(rm, 0.8) * 1.01, rs=6.0)
    assert len(ax.lines) == 3  # analytic, asymptotic, sampled
    _png_ok(plots.save_figure(ax, tmp_path / "va.png"))

    ax = plots.plot_alpha_eff([0.2, 0.5, 0.8], (10, 1e4))
    assert len(ax.lines) == 6  # a curve and an asymptote each
    _png_ok(plots.save_figure(ax, tmp_path / "ae.png"))

    ax = plots.plot_epsilon(L, np.full(L.size, 0.4))
    assert len(ax.lines) == 2
    _png_ok(plots.save_figure(ax, tmp_path / "eps.png"))

    N = 10_000
    k = np.round(N * 0.9 * (L / 60) ** -0.7).astype(int)
    zf = fit_z(L, k, N)
    ax = plots.plot_T_L(L, k / N, np.sqrt(k) / N, fit=zf)
    assert any("z=" in t.get_text() for t in ax.get_legend().get_texts())
    _png_ok(plots.save_figure(ax, tmp_path / "T.png"))

    ax = plots.plot_z_L([230, 500, 1000], [1.6, 1.65, 1.7], [0.02, 0.02, 0.03], alpha=0.8)
    assert len(ax.lines) >= 3
    _png_ok(plots.save_figure(ax, tmp_path / "zL.png"))

    ax = plots.plot_z_alpha([0.6, 1.0, 1.4], [1.5, 1.75, 1.93], [0.02] * 3, alpha_eff=[0.58, 0.85, 0.97])
    assert len(ax.lines) >= 2 and len(ax.containers) == 2
    _png_ok(plots.save_figure(ax, tmp_path / "za.png"))
    plt.close("all")


def test_plot_collapse(tmp_path):
    edges = np.geomspace(1, 1e5, 41)
    t = np.sqrt(edges[1:] * edges[:-1])
    Ls = [50.0, 100.0, 200.0]
    hists = [1e6 * L ** (1 - 2 * 1.7) * (t / L**1.7) ** -1.5 * np.exp(-t / L**1.7) * np.diff(edges)
             for L in Ls]
    c = collapse_time_transmission(edges, hists, Ls, 1.7, n_rays=1e6)
    ax = plots.plot_collapse(c, xlabel="t / L^z", ylabel="L^(2z-1) T")
    assert len(ax.lines) == 3 and "z = 1.700" in ax.get_title()
    # the collapse carries Poisson errors (n_rays given): one shaded 1-sigma band a curve
    assert c.yerrs is not None and len(ax.collections) == 3
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    y0 = c.ys[0][c.ys[0] > 0]
    e0 = c.yerrs[0][c.ys[0] > 0]
    assert np.nanmax(band) == pytest.approx(y0.max() + e0[np.argmax(y0)])
    assert np.nanmin(band[np.isfinite(band)]) >= 0.5 * y0[e0 <= 0.5 * y0].min()
    _png_ok(plots.save_figure(ax, tmp_path / "c.png"))
    # without errors, no bands
    ax2 = plots.plot_collapse([(x, y, lab) for x, y, lab in zip(c.xs, c.ys, c.labels)])
    assert len(ax2.lines) == 3 and len(ax2.collections) == 0
    plt.close("all")


# ----------------------------------------------------------------------------- CLI
def _fake_pack(alpha, r_max, *, rs=6.0, aspect=4.0, seed=None, fill=None, **kw):
    """A stand-in for levyglass.pack: eq. (1) radii on a loose grid (no overlaps), fast."""
    lx = rs * r_max
    ly = aspect * lx
    rng = np.random.default_rng(seed)
    n = int(20 * r_max)
    r = radii(n, r_max, alpha)
    # place the disks in rows; keep those that fit
    x, y, keep = [], [], []
    cx, cy, row_h = 0.0, 0.0, 0.0
    for i, ri in enumerate(r):
        if cx + 2 * ri > lx:
            cx, cy, row_h = 0.0, cy + row_h, 0.0
        if cy + 2 * ri > ly:
            break
        x.append(cx + ri)
        y.append(cy + ri)
        keep.append(ri)
        cx += 2 * ri + rng.uniform(0.05, 0.2)
        row_h = max(row_h, 2 * ri + 0.1)
    return Packing.from_arrays(x, y, keep, lx, ly, params=dict(alpha=alpha, r_max=r_max, rs=rs),
                               seed=seed)


@pytest.fixture
def fake_pack(monkeypatch):
    import levyglass.geometry.packing as gp

    monkeypatch.setattr(gp, "pack", _fake_pack)
    return _fake_pack


def test_cli_geometry_json_and_plot(tmp_path, fake_pack, capsys):
    from levyglass.cli import main

    out = tmp_path / "series.nc"
    rc = main(["geometry", "--alpha", "0.8", "--r-max", "5", "10", "20", "--json", "-o", str(out)])
    assert rc == 0
    rep = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert rep["L"] == [30.0, 60.0, 120.0]
    # V/A columns: analytic from eq. analyt_finite at each r_max
    np.testing.assert_allclose(rep["va_analytic"], va_analytic(np.array([5.0, 10.0, 20.0]), 0.8))
    assert "alpha_exp" in rep and np.isfinite(rep["alpha_exp_err"])
    assert out.is_file()

    rc = main(["geometry", "--alpha", "0.8", "--r-max", "5", "--r-max", "10", "--r-max", "20"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "alpha_exp =" in text and "V/A" in text

    png = tmp_path / "g.png"
    rc = main(["plot", "geometry", str(out), "-o", str(png)])
    assert rc == 0
    _png_ok(png)


@pytest.mark.parametrize("argv,needle", [
    (["geometry", "--alpha", "-1", "--r-max", "10"], "--alpha"),
    (["geometry", "--alpha", "1", "--r-max", "0.5"], "--r-max"),
    (["geometry", "--alpha", "1"], "--r-max"),
    (["geometry", "--alpha", "1", "--r-max", "10", "10"], "distinct"),
    (["geometry", "--alpha", "1", "--r-max", "10", "--samples", "0"], "--samples"),
])
def test_cli_geometry_bad_input(argv, needle, fake_pack, capsys):
    from levyglass.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("levyglass: error:") and needle in err


def test_cli_plot_geometry_refuses_foreign_file(tmp_path, capsys):
    from levyglass.cli import main

    bad = tmp_path / "x.nc"
    bad.write_text("not netcdf")
    assert main(["plot", "geometry", str(bad), "-o", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert "x.nc" in err and len(err.strip().splitlines()) == 1
    assert main(["plot", "geometry", str(tmp_path / "missing.nc"), "-o", str(tmp_path / "o.png")]) == 2


def test_tex_labels_in_one_pass():
    from levyglass.plots import tex

    assert tex("alpha=0.4, R_S=6, lambda=1: z=1.29±0.02") == (
        r"$\alpha = 0.4$, $R_S = 6$, $\lambda = 1$: $z = 1.29 \pm 0.02$")
    assert tex("1 - alpha_eff") == r"$1-\alpha_{\rm eff}$"   # not alpha replaced inside it again
    assert tex("phi(L)") == r"$\varphi(L)$" and tex("$x$") == "$x$"


def test_polish_moves_shared_constants_to_the_title_and_plain_log_ticks():
    import matplotlib.pyplot as plt

    from levyglass.plots import polish

    fig, ax = plt.subplots()
    for a in (0.4, 0.8):
        ax.plot([300, 400, 450], [1, 2, 3], label=f"alpha={a:g}, R_S=6, lambda=1")
    ax.set(xscale="log", xlabel="L", ylabel="T(L)", title="T(L)")
    ax.legend()
    polish(fig)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == [r"$\alpha = 0.4$", r"$\alpha = 0.8$"]
    assert r"$R_S = 6$" in ax.get_title() and r"$\lambda = 1$" in ax.get_title()
    assert ax.get_xlabel() == r"$L$ ($r_{\min}$)"
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.xaxis.get_minorticklabels() if t.get_text()]
    # less than a decade: plain numbers at 2, 3, 4, 5 ... times a power of ten, short enough
    # never to run together
    assert labels and set(labels) <= {"200", "300", "400", "500", "600", "800"} and "300" in labels
    plt.close(fig)


def test_plot_packing_title_names_the_packing():
    import matplotlib.pyplot as plt

    from levyglass import pack
    from levyglass.plots import plot_packing

    p = pack(1.0, 6.0, rs=4, aspect=1.5, seed=3)
    ax = plot_packing(p)
    t = ax.get_title()
    assert r"$\alpha = 1$" in t and r"$r_{\max} = 6$" in t and f"$N = {p.n}$" in t
    assert f"$f = {p.filling_fraction:.3f}$" in t and "periodic images" in t
    plt.close(ax.figure)


def test_plot_packing_turns_and_takes_a_size(tmp_path, capsys):
    """landscape: y across and x up, the same disks; --size sets the figure in inches."""
    import matplotlib.pyplot as plt

    from levyglass import pack
    from levyglass.cli import main
    from levyglass.plots import plot_packing

    p = pack(1.0, 6.0, rs=4, aspect=3, seed=3)
    up = plot_packing(p)
    across = plot_packing(p, orientation="landscape", size=(9.0, 3.0))
    assert up.get_xlim() == pytest.approx(across.get_ylim())
    assert up.get_ylim() == pytest.approx(across.get_xlim())
    assert "y" in across.get_xlabel() and "x" in across.get_ylabel()
    assert tuple(across.figure.get_size_inches()) == pytest.approx((9.0, 3.0))
    a = np.asarray(up.collections[0].get_offsets())
    b = np.asarray(across.collections[0].get_offsets())
    np.testing.assert_array_equal(a[:, ::-1], b)
    plt.close("all")
    f = p.save(tmp_path / "p.h5")
    assert main(["plot", "packing", str(f), "-o", str(tmp_path / "a.png"), "--orientation", "landscape",
                 "--size", "8", "3"]) == 0
    assert main(["plot", "packing", str(f), "-o", str(tmp_path / "b.png"), "--size", "0", "3"]) == 2
    assert "--size" in capsys.readouterr().err
    with pytest.raises(ValueError, match="orientation"):
        plot_packing(p, orientation="sideways")


def test_draw_curves_leaves_out_the_points_too_noisy_to_draw():
    # bins of a few counts (error above half the value) are left out when asked, so that
    # the line does not zigzag between them; the others are drawn as they are
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    y = np.array([1.0, 0.5, 0.0, 0.2, 0.1])
    e = np.array([0.1, 0.2, 0.0, 0.05, 0.2])
    fig, ax = plt.subplots()
    plots.draw_curves(ax, [x], [y], [e], ["all"])
    plots.draw_curves(ax, [x], [y], [e], ["clean"], max_rel_err=0.5)
    a, b = ax.get_lines()
    assert list(a.get_xdata()) == [1.0, 2.0, 4.0, 5.0]  # only the zero left out (log axes)
    assert list(b.get_xdata()) == [1.0, 2.0, 4.0] and list(b.get_ydata()) == [1.0, 0.5, 0.2]
    plt.close(fig)
