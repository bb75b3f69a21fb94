"""Figures of 3D packings and runs: a section at a chosen depth, a rendered view of the slab,
ray paths projected onto two planes.

Why this module exists: a packing of spheres cannot be read from a scatter plot of centres.
It is seen three ways here, each drawn to scale in units of r_min:

* :func:`section_circles` / :func:`plot_section` -- the plane ``axis = depth`` cuts every
  sphere whose centre is closer than r to it (minimum image along a periodic axis) in a
  circle of radius ``sqrt(r^2 - h^2)``, h the centre's distance from the plane; the circles
  are drawn with their periodic images across the plane's periodic edges.  Spheres do not
  overlap, so neither do their circles, and the circles' area over the plane's is the
  section's area fraction, whose mean over uniform depths is the volume filling fraction
  (Delesse's principle; tested);
* :func:`render_packing` -- the largest spheres as shaded surfaces inside the slab's box
  edges: with pyvista (the optional extra ``levyglass[render]``) when it imports and
  ``backend`` allows, else with matplotlib's mplot3d; both write a PNG off screen;
* :func:`plot_paths3d` -- paths ``(k, 3)`` (unwrapped, as
  :func:`levyglass.transport.observables.trajectories` returns them) projected on the x-y
  and x-z planes, over the box and, optionally, the section of the packing through the
  middle of the dropped axis.

Like :mod:`levyglass.plots`, every function takes data, draws, and returns its Axes (or the
written path); none runs a kernel.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import plots
from .plots import _disks, new_axes, periodic_images, plt, save_figure  # Agg when headless
from matplotlib.patches import Rectangle  # noqa: E402

__all__ = ["AXIS_NAMES", "Section", "section_circles", "plot_section", "render_packing",
           "render_backend", "plot_paths3d"]

#: The axis names of a 3D box, in order (x the slab's thickness).
AXIS_NAMES = ("x", "y", "z")
_RENDER_BACKENDS = ("auto", "pyvista", "matplotlib")


class Section(NamedTuple):
    """The circles a plane cuts from the spheres of a packing.

    ``axis`` (0, 1, 2) is the plane's normal and ``depth`` its position along it; ``plane``
    the two in-plane axes, in order (x, y for ``axis = 2``; x, z for 1; y, z for 0) and
    ``lengths`` the box's sides along them.  ``u, v, rho`` are the circles' centres and
    radii, ``index`` the sphere each comes from, ``h`` the signed distance from the plane
    to the sphere's centre (the nearest image along a periodic axis)."""

    axis: int
    depth: float
    plane: tuple
    lengths: tuple
    periodic: tuple
    u: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    index: np.ndarray
    h: np.ndarray

    @property
    def n(self) -> int:
        """Number of spheres the plane cuts."""
        return int(self.rho.size)

    @property
    def area_fraction(self) -> float:
        """Part of the plane inside the spheres: sum of pi rho^2 over the plane's area."""
        return float(math.pi * np.sum(self.rho ** 2) / (self.lengths[0] * self.lengths[1]))


def _axis_index(axis) -> int:
    if isinstance(axis, str) and axis.lower() in AXIS_NAMES:
        return AXIS_NAMES.index(axis.lower())
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= int(axis) < 3:
        return int(axis)
    raise ValueError(f"axis must be one of 'x', 'y', 'z' (or 0, 1, 2), got {axis!r}")


def _check_3d(packing, what):
    dim = int(getattr(packing, "dim", 2))
    if dim != 3:
        raise ValueError(f"{what} needs a 3D packing (spheres); this one holds {dim}D disks")


def section_circles(packing, depth, axis="z") -> Section:
    """The circles the plane ``axis = depth`` cuts from a 3D packing's spheres.

    Parameters
    ----------
    packing : Packing
        A 3D packing (``dim == 3``).
    depth : float
        The plane's position along ``axis``, in ``[0, L_axis]`` (units of r_min).
    axis : {"x", "y", "z"} or int

    Returns
    -------
    Section
        Sphere ``i`` is cut when its centre lies closer than ``r_i`` to the plane (along a
        periodic axis the nearest image counts, so a sphere that crosses the face z = 0 is
        cut by a plane near z = lz); the circle's radius is ``sqrt(r_i^2 - h_i^2)``.
    """
    _check_3d(packing, "a section")
    a = _axis_index(axis)
    lengths = tuple(float(v) for v in packing.box.lengths)
    periodic = tuple(bool(v) for v in packing.box.periodic)
    try:
        depth = float(depth)
    except (TypeError, ValueError):
        raise ValueError(f"depth must be a number, got {depth!r}") from None
    La = lengths[a]
    if not (math.isfinite(depth) and 0.0 <= depth <= La):
        raise ValueError(f"depth must be in [0, {La:g}] (the box along {AXIS_NAMES[a]}), "
                         f"got {depth:g}")
    c = np.asarray(packing.centers, float)
    r = np.asarray(packing.r, float)
    h = c[:, a] - depth
    if periodic[a]:
        h = h - La * np.round(h / La)
    cut = np.abs(h) < r
    p, q = (k for k in range(3) if k != a)
    idx = np.flatnonzero(cut)
    rho = np.sqrt(r[idx] ** 2 - h[idx] ** 2)
    return Section(a, depth, (AXIS_NAMES[p], AXIS_NAMES[q]), (lengths[p], lengths[q]),
                   (periodic[p], periodic[q]), c[idx, p].copy(), c[idx, q].copy(), rho, idx,
                   h[idx].copy())


def section_images(section: Section):
    """Copies of a section's circles across the plane's periodic edges: ``(u, v, rho)``.

    The second in-plane axis is always periodic (y or z); the first is periodic when it
    is y, or x in a periodic box."""
    return periodic_images(section.u, section.v, section.rho, *section.lengths,
                           periodic_x=section.periodic[0])


def plot_section(packing, depth=None, axis="z", ax=None, images=True, color="tab:blue",
                 image_color="tab:cyan", frame_color="k", title=None):
    """Draw the section of a 3D packing by the plane ``axis = depth``, to scale.

    Parameters
    ----------
    packing : Packing
        3D.
    depth : float, optional
        Position of the plane along ``axis`` (default: the middle of the box).
    axis : {"x", "y", "z"}
    ax : matplotlib Axes, optional
    images : bool
        Also draw the circles' periodic images across the plane's periodic edges (lighter,
        outside the frame).

    Returns
    -------
    Axes
        One EllipseCollection of the circles (``ax.collections[0]``, radii to scale), one of
        their images (when any), the frame as a Rectangle; equal aspect, axes in r_min, a
        title naming the plane, the counts and the section's area fraction.
    """
    _check_3d(packing, "a section")
    a = _axis_index(axis)
    if depth is None:
        depth = 0.5 * float(packing.box.lengths[a])
    s = section_circles(packing, depth, a)
    lu, lv = s.lengths
    ax = new_axes(ax, figsize=(4.5, 4.5 * max(0.25, min(4.0, lv / lu))))
    _disks(ax, s.u, s.v, s.rho, facecolors=color, edgecolors="none", linewidths=0.2)
    pad_u = pad_v = 0.0
    n_img = 0
    if images:
        ui, vi, ri = section_images(s)
        n_img = int(ri.size)
        if n_img:
            _disks(ax, ui, vi, ri, facecolors=image_color, edgecolors="none", alpha=0.6)
            pad_v = float(ri.max())
            pad_u = pad_v if s.periodic[0] else 0.0
    ax.add_patch(Rectangle((0.0, 0.0), lu, lv, fill=False, edgecolor=frame_color, linewidth=1.2,
                           zorder=3))
    ax.set_xlim(-pad_u - 0.01 * lu, lu + pad_u + 0.01 * lu)
    ax.set_ylim(-pad_v - 0.01 * lv, lv + pad_v + 0.01 * lv)
    ax.set_aspect("equal")
    ax.set_xlabel(rf"${s.plane[0]}$ ($r_{{\min}}$)")
    ax.set_ylabel(rf"${s.plane[1]}$ ($r_{{\min}}$)")
    if title is None:
        name = AXIS_NAMES[a]
        title = (rf"section ${name} = {s.depth:.4g}$ of $l_{name} = {packing.box.lengths[a]:g}$"
                 rf" ($r_{{\min}}$)" "\n"
                 rf"{s.n} of {packing.n} spheres cut, area fraction {s.area_fraction:.3f}"
                 rf" (volume $f = {packing.filling_fraction:.3f}$)")
        if n_img:
            title += "\nframe: the box; lighter: periodic images"
    ax.set_title(title, fontsize="medium")
    return ax


# ----------------------------------------------------------------------------- rendering
def render_backend(backend="auto") -> str:
    """The renderer :func:`render_packing` uses: ``"pyvista"`` when asked for (or ``"auto"``)
    and it imports, else ``"matplotlib"``.  Asking for pyvista without it is an error."""
    if backend not in _RENDER_BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(_RENDER_BACKENDS)}, got {backend!r}")
    if backend == "matplotlib":
        return backend
    try:
        import pyvista  # noqa: F401
    except ImportError:
        if backend == "pyvista":
            raise ValueError("backend 'pyvista' needs pyvista: pip install 'levyglass[render]'"
                             ) from None
        return "matplotlib"
    return "pyvista"


def _largest(packing, n_spheres):
    from ._validation import check_int

    n_spheres = check_int("n_spheres", n_spheres, lo=1)
    order = np.argsort(-np.asarray(packing.r), kind="stable")[:n_spheres]
    return order


def _render_title(packing, shown):
    params = getattr(packing, "params", {}) or {}
    head = []
    if "alpha" in params:
        head.append(f"alpha = {params['alpha']:g}")
    head.append(f"{packing.n} spheres, f = {packing.filling_fraction:.3f}")
    if shown < packing.n:
        head.append(f"the {shown} largest shown")
    lx, ly, lz = packing.box.lengths
    return ", ".join(head) + f"; box {lx:g} x {ly:g} x {lz:g} r_min"


def render_packing(packing, path, n_spheres=None, backend="auto", size=(1200, 900)):
    """Render a 3D packing: the largest spheres as shaded surfaces in the slab's box edges,
    coloured by radius, written off screen to ``path`` (PNG).

    Parameters
    ----------
    packing : Packing
        3D.
    path : str or Path
        Image file (``.png``; matplotlib also writes ``.pdf``/``.svg``).
    n_spheres : int, optional
        How many spheres, largest first (default: 3000 with pyvista, 250 with matplotlib,
        whose painter's algorithm is slow beyond that).
    backend : {"auto", "pyvista", "matplotlib"}
        ``"auto"``: pyvista when it imports.
    size : (int, int)
        Image size in pixels.

    Returns
    -------
    (Path, str)
        The written path and the backend used.
    """
    _check_3d(packing, "a rendered view")
    used = render_backend(backend)
    if n_spheres is None:
        n_spheres = 3000 if used == "pyvista" else 250
    order = _largest(packing, n_spheres)
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    if used == "pyvista":
        _render_pyvista(packing, order, path, size)
    else:
        _render_matplotlib(packing, order, path, size)
    return path, used


def _render_pyvista(packing, order, path, size):
    import pyvista as pv

    from ._files import atomic_path

    c = np.asarray(packing.centers, float)[order]
    r = np.asarray(packing.r, float)[order]
    lx, ly, lz = packing.box.lengths
    # one sphere mesh scaled and moved per body, merged into one (fast to draw)
    res = 24
    unit = pv.Sphere(radius=1.0, theta_resolution=res, phi_resolution=res)
    pts = np.asarray(unit.points)
    faces = np.asarray(unit.faces).reshape(-1, 4)
    n_pts = pts.shape[0]
    all_pts = (pts[None, :, :] * r[:, None, None] + c[:, None, :]).reshape(-1, 3)
    offs = (np.arange(r.size) * n_pts)[:, None, None]
    fc = faces[None, :, :].repeat(r.size, axis=0)
    fc[:, :, 1:] += offs
    mesh = pv.PolyData(all_pts, fc.reshape(-1))
    mesh["r (r_min)"] = np.repeat(r, n_pts)
    mesh = mesh.compute_normals(auto_orient_normals=False, split_vertices=False)
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    pl.set_background("white")
    pl.add_mesh(mesh, scalars="r (r_min)", cmap="viridis", smooth_shading=True,
                scalar_bar_args={"title": "r (r_min)", "color": "black", "vertical": True})
    pl.add_mesh(pv.Box(bounds=(0, lx, 0, ly, 0, lz)).outline(), color="black", line_width=2)
    pl.show_bounds(bounds=[0, lx, 0, ly, 0, lz], xtitle="x (r_min)", ytitle="y (r_min)",
                   ztitle="z (r_min)", color="black", location="outer", grid=False,
                   font_size=12, fmt="%.0f")
    pl.add_text(_render_title(packing, r.size), position="upper_edge", font_size=10,
                color="black")
    pl.camera_position = "iso"
    pl.camera.zoom(0.85)
    img = pl.screenshot(None, return_img=True)
    pl.close()
    with atomic_path(path) as tmp:
        plt.imsave(tmp, img, format=path.suffix[1:])


def _render_matplotlib(packing, order, path, size):
    from matplotlib import cm, colors

    c = np.asarray(packing.centers, float)[order]
    r = np.asarray(packing.r, float)[order]
    lx, ly, lz = packing.box.lengths
    dpi = 150
    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi))
    ax = fig.add_subplot(projection="3d")
    norm = colors.Normalize(vmin=float(r.min()), vmax=float(r.max()) if r.max() > r.min()
                            else float(r.min()) + 1.0)
    cmap = plt.get_cmap("viridis")
    # coarser meshes for small spheres: they cover few pixels
    for ci, ri in zip(c, r):
        k = int(np.clip(8 + 2 * ri, 8, 24))
        th = np.linspace(0.0, np.pi, k)
        ph = np.linspace(0.0, 2.0 * np.pi, 2 * k)
        st, ct = np.sin(th)[:, None], np.cos(th)[:, None]
        X = ci[0] + ri * st * np.cos(ph)[None, :]
        Y = ci[1] + ri * st * np.sin(ph)[None, :]
        Z = ci[2] + ri * ct * np.ones_like(ph)[None, :]
        ax.plot_surface(X, Y, Z, color=cmap(norm(ri)), shade=True, linewidth=0,
                        antialiased=False, rstride=1, cstride=1)
    # the box's twelve edges
    for e in _box_edges(lx, ly, lz):
        ax.plot(*e.T, color="k", lw=1.0)
    ax.set_xlim(0, lx)
    ax.set_ylim(0, ly)
    ax.set_zlim(0, lz)
    ax.set_box_aspect((lx, ly, lz))
    ax.set_xlabel(r"$x$ ($r_{\min}$)")
    ax.set_ylabel(r"$y$ ($r_{\min}$)")
    ax.set_zlabel(r"$z$ ($r_{\min}$)")
    ax.view_init(elev=22, azim=-58)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.1, label=r"$r$ ($r_{\min}$)")
    ax.set_title(plots.tex(_render_title(packing, r.size)).replace("r_min", r"$r_{\min}$"),
                 fontsize="medium")
    save_figure(fig, path, dpi=dpi)


def _box_edges(lx, ly, lz):
    """The 12 edges of the box ``[0, lx] x [0, ly] x [0, lz]`` as (2, 3) arrays."""
    corners = np.array([[i * lx, j * ly, k * lz] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    out = []
    for a in range(8):
        for b in range(a + 1, 8):
            if np.count_nonzero(corners[a] != corners[b]) == 1:
                out.append(corners[[a, b]])
    return out


# ----------------------------------------------------------------------------- paths
def plot_paths3d(trajectories, packing=None, axes=None, sections=True, lengths=None):
    """Ray paths of a 3D run projected on the x-y and x-z planes (two panels).

    Parameters
    ----------
    trajectories : list of ndarray, each (k, 3)
        Unwrapped points of each path (units of r_min), as
        :func:`levyglass.transport.observables.trajectories` returns them in 3D.
    packing : Packing, optional
        A 3D packing: its box is framed in each panel and, with ``sections``, its section
        through the middle of the dropped axis (z for the x-y panel, y for the x-z panel) is
        drawn behind the paths, to scale.
    axes : pair of matplotlib Axes, optional
    sections : bool
    lengths : (lx, ly, lz), optional
        The box to frame when no packing is given.

    Returns
    -------
    ndarray of two Axes
        Panel 0: x-y (z dropped); panel 1: x-z (y dropped).  Path ``i`` is the line
        labelled ``path i+1`` in both, its start a dot.
    """
    pts = []
    for t in trajectories:
        t = np.asarray(t, float)
        if t.ndim != 2 or t.shape[1] != 3:
            raise ValueError(f"trajectories must be arrays of shape (k, 3), got {t.shape}")
        if len(t):
            pts.append(t)
    if packing is not None:
        _check_3d(packing, "projected 3D paths")
        lengths = tuple(float(v) for v in packing.box.lengths)
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0))
    axes = np.asarray(axes).ravel()
    if axes.size != 2:
        raise ValueError(f"axes must be two Axes, got {axes.size}")
    for panel, (drop, (p, q)) in enumerate(((2, (0, 1)), (1, (0, 2)))):
        ax = axes[panel]
        if packing is not None and sections:
            s = section_circles(packing, 0.5 * lengths[drop], drop)
            _disks(ax, s.u, s.v, s.rho, facecolors="tab:blue", edgecolors="none", alpha=0.35)
        if lengths is not None:
            ax.add_patch(Rectangle((0.0, 0.0), lengths[p], lengths[q], fill=False, edgecolor="k",
                                   linewidth=1.2, zorder=3))
        for k, t in enumerate(pts):
            col = f"C{(k + 1) % 10}"
            ax.plot(t[:, p], t[:, q], "-", lw=0.8, color=col, zorder=4, label=f"path {k + 1}")
            ax.plot(t[:1, p], t[:1, q], "o", ms=4, color=col, zorder=5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(rf"${AXIS_NAMES[p]}$ ($r_{{\min}}$)")
        ax.set_ylabel(rf"${AXIS_NAMES[q]}$ ($r_{{\min}}$)")
        head = f"{AXIS_NAMES[p]}-{AXIS_NAMES[q]} projection ({AXIS_NAMES[drop]} dropped)"
        if packing is not None and sections:
            head += (f"\nbehind: section {AXIS_NAMES[drop]} = {0.5 * lengths[drop]:.4g} "
                     f"({packing.n} spheres)")
        ax.set_title(head, fontsize="medium")
        if 0 < len(pts) <= 10:
            ax.legend(fontsize="x-small", loc="best")
        ax.autoscale_view()
    return axes
