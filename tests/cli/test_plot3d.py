"""Pictures of 3D packings and runs (levyglass.plots3d and `plot section`, `plot render`,
`plot trajectory` on a 3D packing): each writes a PNG of sensible size that is not blank,
the section's circles are the analytic cuts of a known packing (periodic images
included), projected paths are the paths' own coordinates, and bad input is one line on
stderr with exit status 2."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from helpers.cli_checks import assert_one_line_error, run_cli  # noqa: E402
from helpers.spheres import sphere_packing  # noqa: E402
from levyglass import plots3d  # noqa: E402
from levyglass.geometry.box import make_box  # noqa: E402
from levyglass.geometry.packing import Packing  # noqa: E402
from levyglass.geometry.radii import radii  # noqa: E402

LENGTHS = (20.0, 30.0, 24.0)


def _known():
    """Five spheres placed by hand: two cut by z = 12, one across the face z = 0 (its image
    is cut by z = 23.5), one across y = 0 (an image across the y edge in the section)."""
    c = np.array([[5.0, 5.0, 12.0],     # cut by z = 12, rho = 3
                  [14.0, 20.0, 10.0],   # h = 2, r = 2.5: rho = 1.5
                  [10.0, 10.0, 0.5],    # r = 2: images across z; z = 23.5 -> h = 1, rho = sqrt(3)
                  [15.0, 1.0, 13.0],    # r = 2 crosses y = 0: h = 1, rho = sqrt(3), image y + 30
                  [4.0, 25.0, 20.0]])   # far from z = 12
    r = np.array([3.0, 2.5, 2.0, 2.0, 1.5])
    return Packing.from_centers(c, r, make_box(LENGTHS, (False, True, True)))


def _png(path, min_bytes=10_000):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > min_bytes, len(data)
    img = mpimg.imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 300, img.shape
    assert img[..., :3].std() > 0.05  # not a blank page
    return img


@pytest.fixture(scope="module")
def pack3d_file(tmp_path_factory):
    p = sphere_packing(radii(300, 4.0, 0.8, d=3), LENGTHS, seed=3, n_try=80,
                       params={"alpha": 0.8, "r_max": 4.0})
    path = tmp_path_factory.mktemp("p3") / "spheres.h5"
    p.save(path)
    return path, p


# ----------------------------------------------------------------------------- sections
def test_section_circles_are_the_analytic_cuts():
    p = _known()
    s = plots3d.section_circles(p, 12.0, "z")
    got = dict(zip(s.index.tolist(), s.rho.tolist()))
    assert got == pytest.approx({0: 3.0, 1: 1.5, 3: math.sqrt(3.0)})
    assert s.plane == ("x", "y") and s.lengths == (20.0, 30.0)
    np.testing.assert_array_equal(np.column_stack([s.u, s.v]), p.centers[s.index][:, :2])
    want_f = math.pi * (9 + 2.25 + 3) / (20 * 30)
    assert s.area_fraction == pytest.approx(want_f, rel=1e-14)
    # the sphere across z = 0 is cut by a plane near z = lz (minimum image)
    s2 = plots3d.section_circles(p, 23.5, "z")
    assert dict(zip(s2.index.tolist(), s2.rho.tolist())) == pytest.approx({2: math.sqrt(3.0)})
    # a plane normal to x (the slab's thickness, not periodic): x = 14.5 cuts 1 and 3
    s3 = plots3d.section_circles(p, 14.5, "x")
    assert s3.plane == ("y", "z")
    assert dict(zip(s3.index.tolist(), s3.rho.tolist())) == pytest.approx(
        {1: math.sqrt(6.0), 3: math.sqrt(3.75)})
    # images across the y edge: sphere 3 crosses y = 0, so a copy at y + 30
    ui, vi, ri = plots3d.section_images(s)
    assert (ui.tolist(), vi.tolist()) == ([15.0], [31.0]) and ri == pytest.approx([math.sqrt(3)])


def test_section_circles_against_brute_force(pack3d_file):
    """Every sphere and both periodic images along z, tested one by one."""
    _, p = pack3d_file
    for depth in (0.0, 3.7, 12.0, 23.99):
        s = plots3d.section_circles(p, depth, "z")
        want = {}
        for i, (c, r) in enumerate(zip(p.centers, p.r)):
            for k in (-1, 0, 1):
                h = c[2] + k * LENGTHS[2] - depth
                if abs(h) < r:
                    want[i] = math.sqrt(r * r - h * h)
        assert dict(zip(s.index.tolist(), s.rho.tolist())) == pytest.approx(want)


def test_plot_section_draws_the_circles_to_scale(tmp_path):
    p = _known()
    ax = plots3d.plot_section(p, 12.0, "z")
    colls = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert len(colls) == 2  # the circles and their one image
    # EllipseCollection widths are diameters in data units
    np.testing.assert_allclose(np.sort(colls[0].get_widths()),
                               np.sort(2 * np.array([3.0, 1.5, math.sqrt(3)])))
    np.testing.assert_allclose(colls[1].get_widths(), [2 * math.sqrt(3)])
    assert ax.get_aspect() == 1.0
    assert "r_{\\min}" in ax.get_xlabel() and "r_{\\min}" in ax.get_ylabel()
    assert "z = 12" in ax.get_title() and "3 of 5 spheres" in ax.get_title()
    out = plots3d.save_figure(ax, tmp_path / "s.png")
    _png(out)


def test_section_bad_input():
    p = _known()
    with pytest.raises(ValueError, match=r"depth must be in \[0, 24\]"):
        plots3d.section_circles(p, 30.0, "z")
    with pytest.raises(ValueError, match="axis"):
        plots3d.section_circles(p, 1.0, "w")
    p2 = Packing.from_arrays([5.0], [5.0], [1.0], 20.0, 30.0)
    with pytest.raises(ValueError, match="3D packing"):
        plots3d.section_circles(p2, 1.0)


# ----------------------------------------------------------------------------- render
def test_render_matplotlib_png(tmp_path, pack3d_file):
    _, p = pack3d_file
    path, used = plots3d.render_packing(p, tmp_path / "r.png", n_spheres=60, backend="matplotlib")
    assert used == "matplotlib"
    img = _png(path, min_bytes=30_000)
    # shaded spheres: many distinct colours, not a handful of scatter markers
    assert len(np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 500


def test_render_pyvista_png(tmp_path, pack3d_file):
    pytest.importorskip("pyvista")
    _, p = pack3d_file
    path, used = plots3d.render_packing(p, tmp_path / "r.png", n_spheres=100, backend="pyvista",
                                        size=(600, 450))
    assert used == "pyvista"
    _png(path, min_bytes=20_000)


def test_render_backend_choice():
    assert plots3d.render_backend("matplotlib") == "matplotlib"
    with pytest.raises(ValueError, match="backend"):
        plots3d.render_backend("povray")
    try:
        import pyvista  # noqa: F401
    except ImportError:
        assert plots3d.render_backend("auto") == "matplotlib"
        with pytest.raises(ValueError, match="pyvista"):
            plots3d.render_backend("pyvista")
    else:
        assert plots3d.render_backend("auto") == "pyvista"


# ----------------------------------------------------------------------------- paths
def _synthetic_paths(seed=0, k=3, n=40):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(n, 3)), axis=0) + [0.0, 15.0, 12.0] for _ in range(k)]


def test_paths_projected_on_two_planes(tmp_path, pack3d_file):
    _, p = pack3d_file
    paths = _synthetic_paths()
    axes = plots3d.plot_paths3d(paths, p)
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2))):
        lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("path")]
        assert len(lines) == 3
        for ln, t in zip(lines, paths):
            np.testing.assert_array_equal(ln.get_xdata(), t[:, i])
            np.testing.assert_array_equal(ln.get_ydata(), t[:, j])
        assert "r_{\\min}" in ax.get_xlabel() and "r_{\\min}" in ax.get_ylabel()
        assert ax.get_legend() is not None
        assert any(isinstance(c, EllipseCollection) for c in ax.collections)  # sections behind
    _png(plots3d.save_figure(axes[0], tmp_path / "t.png"))
    with pytest.raises(ValueError, match=r"\(k, 3\)"):
        plots3d.plot_paths3d([np.zeros((4, 2))])


# ----------------------------------------------------------------------------- CLI
def test_cli_plot_section(capsys, tmp_path, pack3d_file):
    f, _ = pack3d_file
    out = tmp_path / "sec.png"
    rc, so, err = run_cli(capsys, "plot", "section", f, "--depth", "7.5", "--axis", "y", "-o", out)
    assert rc == 0, err
    assert "wrote" in so
    _png(out)


def test_cli_plot_render(capsys, tmp_path, pack3d_file):
    f, _ = pack3d_file
    out = tmp_path / "ren.png"
    rc, so, err = run_cli(capsys, "plot", "render", f, "--spheres", "40", "--backend",
                          "matplotlib", "-o", out)
    assert rc == 0, err
    assert "(matplotlib)" in so
    _png(out, min_bytes=30_000)


def test_cli_plot_trajectory_projects_a_3d_run(capsys, tmp_path, pack3d_file, monkeypatch):
    # the 3D transport is not here yet: the paths come from a stand-in with its contract
    import levyglass.transport.observables as obs

    calls = {}

    def fake(packing, n_rays, **kw):
        calls["dim"] = packing.dim
        return _synthetic_paths(k=n_rays)

    monkeypatch.setattr(obs, "trajectories", fake)
    f, _ = pack3d_file
    out = tmp_path / "traj.png"
    rc, so, err = run_cli(capsys, "plot", "trajectory", f, "--rays", "2", "--seed", "1", "-o", out)
    assert rc == 0, err
    assert calls["dim"] == 3
    _png(out)


@pytest.mark.parametrize("argv,words", [
    (["section", "{f3}", "--depth", "100"], ["--depth", "[0, 24]"]),
    (["section", "{f3}", "--depth", "-1", "--axis", "x"], ["--depth", "[0, 20]"]),
    (["section", "{f2}"], ["3D packing", "plot packing"]),
    (["render", "{f2}"], ["3D packing"]),
])
def test_cli_bad_input_is_one_line(capsys, tmp_path, pack3d_file, three_disk_files, argv, words):
    f3, _ = pack3d_file
    f2 = three_disk_files / "slab.h5"
    argv = [a.format(f3=f3, f2=f2) for a in argv]
    rc, _, err = run_cli(capsys, "plot", *argv, "-o", tmp_path / "x.png")
    assert_one_line_error(rc, err, *words)
    assert not (tmp_path / "x.png").exists()


# ----------------------------------------------------------------------------- geometry --dim 3
def _fake_pack3(alpha, r_max, *, rs=6.0, aspect=4.0, seed=None, dim=2, **kw):
    """A stand-in for pack(dim=3) (another branch builds it): eq. (1) radii with
    beta = alpha + 2 placed by rejection in a slab lx = rs r_max, ly = lz = aspect lx."""
    assert dim == 3
    lx = rs * r_max
    lengths = (lx, aspect * lx, aspect * lx)
    n = 150
    return sphere_packing(radii(n, r_max, alpha, d=3), lengths, seed=seed % 2**32, n_try=40,
                          params={"alpha": alpha, "r_max": r_max, "rs": rs, "dim": 3},
                          stats={"n_radii": n})


def test_cli_geometry_dim3_series_and_plot(capsys, tmp_path, monkeypatch):
    import json

    import levyglass.geometry.packing as gp
    from levyglass.geometry.measures import va_analytic

    import levyglass.experiments.tasks as tasks

    monkeypatch.setattr(gp, "pack", _fake_pack3)
    names = tasks._pack_names()
    if "dim" not in names:  # packing keys know dim once PackParams has it (pack(dim=3))
        monkeypatch.setattr(tasks, "_pack_names", lambda: names + ["dim"])
    out = tmp_path / "s3.nc"
    rc, so, err = run_cli(capsys, "geometry", "--dim", "3", "--alpha", "0.8", "--r-max", "2", "3",
                          "4", "--rs", "4", "--aspect", "2", "--seed", "5", "--json", "-o", out)
    assert rc == 0, err
    rep = json.loads(so)
    assert rep["dim"] == 3 and rep["L"] == [8.0, 12.0, 16.0]
    np.testing.assert_allclose(rep["va_analytic"], va_analytic(np.array([2.0, 3.0, 4.0]), 0.8, d=3))
    assert "alpha_exp" in rep
    png = tmp_path / "g3.png"
    rc, _, err = run_cli(capsys, "plot", "geometry", out, "-o", png)
    assert rc == 0, err
    _png(png)


def test_cli_geometry_of_3d_packing_files(capsys, tmp_path, pack3d_file):
    import json

    f, p = pack3d_file
    rc, so, err = run_cli(capsys, "geometry", "--packing", f, "--json")
    assert rc == 0, err
    rep = json.loads(so)
    assert rep["dim"] == 3 and rep["alpha"] == 0.8 and rep["L"] == [LENGTHS[0]]
    assert rep["phi"] == pytest.approx([p.turbid_fraction])
    rc, so, err = run_cli(capsys, "geometry", "--packing", f)
    assert rc == 0 and "spheres (d = 3)" in so


def test_cli_geometry_dim3_needs_a_pack_that_takes_dim(capsys, monkeypatch):
    import levyglass.geometry.packing as gp

    monkeypatch.setattr(gp, "pack", lambda alpha, r_max, **kw: None)
    rc, _, err = run_cli(capsys, "geometry", "--dim", "3", "--alpha", "0.8", "--r-max", "2")
    assert_one_line_error(rc, err, "dim", "disks only")
