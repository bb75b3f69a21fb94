"""Figures of levyglass, drawn from data (matplotlib, Agg backend).

Why this module exists: the paper is mostly figures, and the reproduction report, the CLI's
``levyglass plot ...`` commands and the notebooks all need the same pictures.  Every function
here takes plain arrays (or a :class:`~levyglass.geometry.packing.Packing`, or an
``xarray.Dataset`` written by the analysis code), draws on an existing ``Axes`` if one is
given, and returns the ``Axes``.  No function here runs a simulation kernel: plots come from
data that was computed (and can be saved) elsewhere.

The backend is forced to Agg when this module is imported without a display, so plotting
works on headless machines and in tests.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

if not os.environ.get("DISPLAY") and matplotlib.get_backend().lower() not in ("agg", "pdf", "svg"):
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from ._files import atomic_path  # noqa: E402

__all__ = [
    "new_axes",
    "save_figure",
    "polish",
    "tex",
    "periodic_images",
    "plot_packing",
    "draw_curves",
    "plot_phi",
    "plot_va",
    "plot_alpha_eff",
    "plot_epsilon",
    "plot_T_L",
    "plot_z_L",
    "plot_z_alpha",
    "plot_collapse",
]


# ----------------------------------------------------------------------------- helpers
def new_axes(ax=None, figsize=(5.0, 4.0)):
    """Return ``ax`` or, when it is ``None``, the axes of a new figure of ``figsize``."""
    if ax is not None:
        return ax
    fig, ax = plt.subplots(figsize=figsize)
    return ax


def save_figure(ax_or_fig, path, dpi=150):
    """Save the figure holding ``ax_or_fig`` (an Axes or a Figure) to ``path``; close it.

    Returns the path.
    """
    fig = ax_or_fig.figure if hasattr(ax_or_fig, "figure") and not isinstance(ax_or_fig, plt.Figure) else ax_or_fig
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")  # as matplotlib names it
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=path.suffix[1:])
    plt.close(fig)
    return path


# ASCII names of the analysis code -> mathtext, longest first (applied to labels, titles,
# legend entries).  Lengths are in units of r_min and times in units of r_min / c.
_TEX = [
    ("t^(1/z) P(r, t)", r"$t^{1/z}P(r,t)$"), ("r / t^(1/z)", r"$r\,/\,t^{1/z}$"),
    ("L^(2z-1) T(L, t)", r"$L^{2z-1}\,T(L,t)$"), ("t / L^z", r"$t\,/\,L^{z}$"),
    ("step l = s + s_bar", r"step length $l = s + \bar s$ ($r_{\min}$)"), ("p_s(l)", r"$p_s(l)$"),
    ("s^-(alpha+1)", r"$s^{-(\alpha+1)}$"), ("phi ~ L^(alpha_exp-1)", r"$\varphi \sim L^{\alpha_{\rm exp}-1}$"),
    ("phi(L) = 1 - f", r"$\varphi(L) = 1-f$"), ("1 - f(L)", r"$1-f(L)$"), ("phi(L)", r"$\varphi(L)$"),
    ("1 - alpha_eff", r"$1-\alpha_{\rm eff}$"), ("alpha_eff", r"$\alpha_{\rm eff}$"),
    ("alpha_exp", r"$\alpha_{\rm exp}$"), ("epsilon(L)", r"$\varepsilon(L)$"),
    ("z(alpha)", r"$z(\alpha)$"), ("2/(2-alpha)", r"$2/(2-\alpha)$"), ("1+alpha", r"$1+\alpha$"),
    ("r_max = L / R_S", r"$r_{\max} = L/R_S$ ($r_{\min}$)"), ("L (R_S = 6)", r"$L$ ($r_{\min}$; $R_S = 6$)"),
    ("r_max", r"$r_{\max}$"), ("R_S", r"$R_S$"), ("alpha", r"$\alpha$"), ("lambda", r"$\lambda$"),
    ("epsilon", r"$\varepsilon$"), ("z(L)", r"$z(L)$"), ("T(L)", r"$T(L)$"), ("L_D", r"$L_D$"),
]
#: axis labels that get their unit
_UNITS = {"L": r"$L$ ($r_{\min}$)", "t": r"$t$ ($r_{\min}/c$)", "r": r"$r$ ($r_{\min}$)",
          "V/A": r"$V/A$ ($r_{\min}$)", "z": r"$z$"}


_SYM = {"alpha": r"\alpha", "lambda": r"\lambda", "R_S": "R_S", "r_max": r"r_{\max}", "f": "f",
        "z": "z", "L": "L", "eps": r"\varepsilon", "phi": r"\varphi"}


def _tex_re():
    import re

    keys = sorted((a for a, _ in _TEX), key=len, reverse=True)
    kv = r"\b(" + "|".join(sorted(_SYM, key=len, reverse=True)) + r")\s*=\s*([-+0-9.eE]+(?:±[0-9.eE]+)?)"
    return re.compile(kv + "|" + "|".join(re.escape(k) for k in keys))


_TEX_RE = _tex_re()


def tex(text: str) -> str:
    """An ASCII label of the analysis code (``alpha=0.8``, ``phi(L)``) in mathtext
    (``$\\alpha = 0.8$``, ``$\\varphi(L)$``), in one pass (nothing is replaced twice)."""
    if not text or "$" in text:
        return text
    table = dict(_TEX)

    def sub(m):
        if m.group(1):
            value = m.group(2).replace("±", r" \pm ")
            return f"${_SYM[m.group(1)]} = {value}$"
        return table[m.group(0)]
    return _TEX_RE.sub(sub, text)


def _log_formatter(ax, axis):
    """Plain log ticks: powers of ten, and 2 and 5 times them only when the axis spans less
    than about a decade and a half (no run-together minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogFormatterSciNotation, NullFormatter

    lo, hi = (ax.get_xlim() if axis == "x" else ax.get_ylim())
    span = np.log10(hi / lo) if lo > 0 and hi > 0 else 10.0
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_formatter(LogFormatterSciNotation())
    if span > 1.5:
        target.set_minor_formatter(NullFormatter())
        return

    def plain(v):
        return f"{v:g}" if 1e-3 <= abs(v) < 1e5 else rf"${v:.0e}$".replace("e+0", "e").replace("e-0", "e-")

    def minor(v, _pos):
        e = np.floor(np.log10(v) + 1e-9)
        m = round(v / 10 ** e, 6)
        if m not in (2.0, 5.0) and not (span < 0.7 and m in (3.0, 4.0, 6.0, 8.0)):
            return ""
        return plain(v)
    # a narrow axis: plain numbers (30, 40, 0.2), short enough not to run together
    target.set_major_formatter(FuncFormatter(lambda v, _pos: plain(v)))
    target.set_minor_formatter(FuncFormatter(minor))


def _common_parts(labels):
    """The ``key=value`` parts shared by every label (comma-separated), in order."""
    parts = [[x.strip() for x in str(lab).split(":")[0].split(",")] for lab in labels]
    if len(parts) < 2:
        return []
    return [x for x in parts[0] if "=" in x and all(x in q for q in parts[1:])]


def polish(fig):
    """Make a figure ready for a talk: mathtext names, units on lengths and times, plain
    log ticks, and legends that show only what varies (the shared constants go to the title).
    Returns the figure."""
    for ax in fig.axes:
        xl, yl = ax.get_xlabel(), ax.get_ylabel()
        ax.set_xlabel(_UNITS.get(xl, tex(xl)))
        ax.set_ylabel(_UNITS.get(yl, tex(yl)))
        title = ax.get_title()
        leg = ax.get_legend()
        if leg is not None:
            texts = [t.get_text() for t in leg.get_texts()]
            common = _common_parts(texts)
            for t in leg.get_texts():
                s_ = t.get_text()
                if common:
                    head, _, tail = s_.partition(":")
                    keep = [x.strip() for x in head.split(",") if x.strip() not in common]
                    s_ = ", ".join(keep) + (":" + tail if tail else "")
                t.set_text(tex(s_.strip()))
            if common:
                extra = ", ".join(common)
                title = f"{title} ({extra})" if title else extra
            if leg.get_title().get_text():
                leg.set_title(tex(leg.get_title().get_text()))
        ax.set_title(tex(title), fontsize="medium")
        for axis in ("x", "y"):
            if (ax.get_xscale() if axis == "x" else ax.get_yscale()) == "log":
                _log_formatter(ax, axis)
    return fig


def periodic_images(x, y, r, lx, ly, periodic_x=False):
    """Copies of the disks that cross a periodic boundary, shifted by one period.

    A disk crossing ``y = 0`` (``y - r < 0``) reappears at ``y + ly``, one crossing
    ``y = ly`` at ``y - ly``; with ``periodic_x`` the same holds in x, and disks near a
    corner get the diagonal image as well.

    Returns
    -------
    xi, yi, ri : ndarray
        Centres and radii of the images (the originals are not included).
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    r = np.asarray(r, float)
    shifts_y = [(-ly, y + r > ly), (ly, y - r < 0)]
    if periodic_x:
        shifts_x = [(-lx, x + r > lx), (lx, x - r < 0), (0.0, np.ones_like(x, bool))]
    else:
        shifts_x = [(0.0, np.ones_like(x, bool))]
    xs, ys, rs = [], [], []
    for sx, mx in shifts_x:
        for sy, my in shifts_y + [(0.0, np.ones_like(y, bool))]:
            if sx == 0.0 and sy == 0.0:
                continue
            m = mx & my
            if m.any():
                xs.append(x[m] + sx)
                ys.append(y[m] + sy)
                rs.append(r[m])
    if not xs:
        e = np.empty(0)
        return e, e.copy(), e.copy()
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(rs)


def _disks(ax, x, y, r, **kw):
    """Add one EllipseCollection of circles (data units) to ``ax``; return it."""
    d = 2.0 * np.asarray(r, float)
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy",
                             offsets=np.column_stack([x, y]), offset_transform=ax.transData, **kw)
    ax.add_collection(coll)
    return coll


# ----------------------------------------------------------------------------- geometry
def plot_packing(packing, ax=None, images=True, color="tab:blue", image_color="tab:cyan",
                 edgecolor="none", frame_color="k", title=None, orientation="portrait", size=None):
    """Draw a packing like the paper's Fig. 3a: disks, their periodic images, the box frame.

    Parameters
    ----------
    packing : Packing
        Anything with ``x, y, r, lx, ly`` arrays/floats and ``boundary``.
    ax : matplotlib Axes, optional
    images : bool
        Also draw the periodic images of disks that cross a periodic boundary (y for a
        slab; x and y for a periodic box), in ``image_color``, outside the frame.
    color, image_color, edgecolor, frame_color : matplotlib colours
    title : str, optional
    orientation : {"portrait", "landscape"}
        "portrait" draws x across and y up (the slab's periodic direction upright);
        "landscape" turns it a quarter: y across, x up (a 1:4 slab fits a slide).
    size : (width, height) in inches, optional
        The figure's size when ``ax`` is not given (default: from the box's shape).

    Returns
    -------
    Axes
        With one collection for the disks, one for the images (if any and ``images``),
        and one Rectangle patch for the box frame.
    """
    if orientation not in ("portrait", "landscape"):
        raise ValueError(f"orientation must be 'portrait' or 'landscape', got {orientation!r}")
    turn = orientation == "landscape"
    shape = packing.ly / packing.lx
    if size is None:
        k = max(0.25, min(4.0, shape))
        size = (4.0 * k, 4.0) if turn else (4.0, 4.0 * k)
    ax = new_axes(ax, figsize=tuple(size))
    x, y, r = packing.x, packing.y, packing.r
    lx, ly = float(packing.lx), float(packing.ly)
    periodic_x = getattr(packing, "boundary", "slab") == "periodic"

    def at(a, b):  # (across, up): x, y in portrait; y, x in landscape (a quarter turn)
        return (b, a) if turn else (a, b)

    _disks(ax, *at(x, y), r, facecolors=color, edgecolors=edgecolor, linewidths=0.2)
    pad_x = pad_y = 0.0
    if images:
        xi, yi, ri = periodic_images(x, y, r, lx, ly, periodic_x=periodic_x)
        if ri.size:
            _disks(ax, *at(xi, yi), ri, facecolors=image_color, edgecolors=edgecolor,
                   linewidths=0.2, alpha=0.6)
            pad_y = float(ri.max())
            pad_x = pad_y if periodic_x else 0.0
    ax.add_patch(Rectangle((0.0, 0.0), *at(lx, ly), fill=False, edgecolor=frame_color,
                           linewidth=1.2, zorder=3))
    xlim = (-pad_x - 0.01 * lx, lx + pad_x + 0.01 * lx)
    ylim = (-pad_y - 0.01 * ly, ly + pad_y + 0.01 * ly)
    ax.set_xlim(*at(xlim, ylim)[0])
    ax.set_ylim(*at(xlim, ylim)[1])
    ax.set_aspect("equal")
    labels = at(r"$x$ ($r_{\min}$)", r"$y$ ($r_{\min}$)")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    if title is None:
        params = getattr(packing, "params", {}) or {}
        f = np.pi * np.sum(np.asarray(r) ** 2) / (lx * ly)
        head = []
        if "alpha" in params:
            head.append(rf"$\alpha = {params['alpha']:g}$")
        r_max = params.get("r_max", float(np.max(r)) if len(r) else 0.0)
        head.append(rf"$r_{{\max}} = {r_max:g}$")
        head += [f"$N = {len(r)}$", f"$f = {f:.3f}$"]
        title = ", ".join(head)
        if images and pad_y > 0:
            walls = "x and y" if periodic_x else "y"
            title += f"\nframe: the box; lighter: periodic images across {walls}"
    ax.set_title(title, fontsize="medium")
    return ax


def _loglog_markers(ax, x, y, yerr=None, label=None, marker="o", **kw):
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if yerr is None:
        return ax.loglog(x, y, marker=marker, linestyle="none", label=label, **kw)[0]
    ax.set_xscale("log")
    ax.set_yscale("log")
    return ax.errorbar(x, y, yerr=np.asarray(yerr, float), marker=marker, linestyle="none",
                       label=label, capsize=2, **kw)


def plot_phi(L, phi, ax=None, label=None, fit=None, phi_err=None):
    """Turbid fraction phi(L) in log-log (paper Fig. ff), with an optional power-law fit.

    Parameters
    ----------
    L : array_like or xarray.Dataset
        System sizes; or a Dataset from :func:`levyglass.geometry.measures.turbid_series`
        (then ``phi`` may be ``None``).
    phi : array_like or None
    fit : FitResult, optional
        A fit phi = prefactor * L^exponent, drawn as a solid line over its x range and
        labelled with alpha_exp = 1 + exponent.
    """
    ax = new_axes(ax)
    L, phi = _from_dataset(L, phi, "phi")
    _loglog_markers(ax, L, phi, phi_err, label=label)
    if fit is not None:
        _draw_fit(ax, fit, label=rf"$\alpha_{{exp}}={1 + fit.exponent:.3f}\pm{fit.exponent_err:.3f}$")
    ax.set_xlabel("L")
    ax.set_ylabel(r"$\phi(L) = 1 - f$")
    if label is not None or fit is not None:
        ax.legend(fontsize="small")
    return ax


def plot_va(r_max, alpha, ax=None, sampled=None, rs=None, label=None, color=None, n_curve=200,
            d=2):
    """V/A against size (paper Fig. V_A_asymptotic): analytic solid, asymptotic dashed,
    sampled values as markers.

    Parameters
    ----------
    r_max : array_like
        Largest radii (or, when ``rs`` is given, sizes L = rs * r_max: the x axis is then L).
    alpha : float
    sampled : array_like, optional
        Sampled V/A at the same points (e.g. ``va_sampled`` of each packing).
    rs : float, optional
        R_S; when given, ``r_max`` is read as L and divided by ``rs``.
    d : int
        Dimension of the analytic curves (2 disks, 3 spheres).
    """
    from .geometry.measures import va_analytic, va_asymptotic

    ax = new_axes(ax)
    xs = np.asarray(r_max, float)
    scale = 1.0 if rs is None else float(rs)
    rm = xs / scale
    grid = np.geomspace(max(rm.min(), 1.0 + 1e-9), rm.max(), n_curve)
    line, = ax.loglog(grid * scale, va_analytic(grid, alpha, d=d), "-", color=color,
                      label=label if label is not None else rf"$\alpha={alpha:g}$")
    c = line.get_color()
    ax.loglog(grid * scale, va_asymptotic(grid, alpha, d=d), "--", color=c,
              label="asymptotic" if label is None else None)
    if sampled is not None:
        ax.loglog(xs, np.asarray(sampled, float), "s", color=c, mfc="none", label="sampled")
    ax.set_xlabel("L" if rs is not None else r"$r_{max}$")
    ax.set_ylabel("V/A")
    ax.legend(fontsize="small")
    return ax


def plot_alpha_eff(alphas, L, ax=None, one_minus=True, n_curve=200,
                   xlabel=r"$r_{\max}$ ($r_{\min}$)"):
    """Effective exponent against L for several alpha (paper Fig. tab:alpha_eff).

    Draws ``1 - alpha_eff(L)`` (or ``alpha_eff`` when ``one_minus`` is False) as solid
    lines over ``L`` (r_max = L here: pass L / R_S yourself if you want the paper's L axis
    scaled), and the asymptote ``1 - alpha`` (0 for alpha > 1) dashed.

    Parameters
    ----------
    alphas : sequence of float
    L : array_like
        Either the end points (min, max) of the range or a full grid of r_max values.
    """
    from .geometry.measures import alpha_eff

    ax = new_axes(ax)
    L = np.asarray(L, float)
    grid = np.geomspace(L.min(), L.max(), n_curve) if L.size <= 2 else np.sort(L)
    for i, a in enumerate(np.atleast_1d(alphas)):
        ae = alpha_eff(a, grid)
        yv = 1.0 - ae if one_minus else ae
        line, = ax.semilogx(grid, yv, "-", label=rf"$\alpha={a:g}$")
        asym = (1.0 - min(a, 1.0)) if one_minus else min(a, 1.0)
        ax.axhline(asym, linestyle="--", color=line.get_color(), linewidth=0.8,
                   label=("asymptote " + (r"$1-\alpha$" if one_minus else r"$\alpha$")) if i == 0 else None)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$1-\alpha_{eff}$" if one_minus else r"$\alpha_{eff}$")
    ax.legend(fontsize="x-small", ncol=2)
    return ax


def plot_epsilon(L, eps, ax=None, label=None, mfp=1.0):
    """epsilon(L) of eq. (eps) (paper Fig. epsilon_L), with the scattering length dashed."""
    ax = new_axes(ax)
    L, eps = _from_dataset(L, eps, "epsilon")
    ax.semilogx(L, eps, "s-", label=label, markersize=4)
    if mfp is not None:
        ax.axhline(mfp, linestyle="--", color="k", linewidth=0.8, label=rf"$\lambda = {mfp:g}$")
    ax.set_xlabel("L")
    ax.set_ylabel(r"$\epsilon(L)$")
    if label is not None:
        ax.legend(fontsize="small")
    return ax


# ----------------------------------------------------------------------------- transport
def plot_T_L(L, T, T_err=None, ax=None, fit=None, label=None, marker="s"):
    """Total transmission T(L) in log-log (paper Figs. T_L_scale, t_tot_vs_ff), with a fit.

    ``fit`` is a FitResult of T = prefactor * L^exponent (as from ``fit_z``); its line is
    labelled with z = 1 - exponent.
    """
    ax = new_axes(ax)
    _loglog_markers(ax, L, T, T_err, label=label, marker=marker)
    if fit is not None:
        z = getattr(fit, "z", 1.0 - fit.exponent)
        zerr = getattr(fit, "z_err", fit.exponent_err)
        _draw_fit(ax, fit, label=rf"$z={z:.3f}\pm{zerr:.3f}$")
    ax.set_xlabel("L")
    ax.set_ylabel("T(L)")
    ax.legend(fontsize="small")
    return ax


def plot_z_L(L_mid, z, z_err=None, ax=None, label=None, alpha=None, marker="o"):
    """z(L) from fits on windows of L (paper Figs. z_L_fmax, z_L_fix).

    With ``alpha`` given, the ansatz z = 2/(2 - alpha) (alpha < 1) or 2 is drawn dashed.
    """
    from .fitting.scaling import z_ansatz

    ax = new_axes(ax)
    line = ax.errorbar(L_mid, z, yerr=z_err, marker=marker, linestyle="-", label=label, capsize=2)
    ax.set_xscale("log")
    if alpha is not None:
        ax.axhline(z_ansatz(alpha), linestyle="--", color=line[0].get_color(), linewidth=0.8)
    ax.axhline(2.0, linestyle=":", color="k", linewidth=0.8)
    ax.set_xlabel("L")
    ax.set_ylabel("z(L)")
    if label is not None:
        ax.legend(fontsize="small")
    return ax


def plot_z_alpha(alpha, z, z_err=None, ax=None, alpha_eff=None, label=None, theory=True):
    """z against alpha (and against alpha_eff) beside the ansatz and the 1d result
    (paper Figs. T_L_scale inset, z_alpha_eff).

    Parameters
    ----------
    alpha : array_like
        Nominal alpha of each point (triangles).
    z, z_err : array_like
    alpha_eff : array_like, optional
        Effective exponents of the same points; when given, z(alpha_eff) is drawn too
        (circles).
    theory : bool
        Draw z = 2/(2 - alpha) (dashed) and z = 1 + alpha (solid), both capped at 2.
    """
    from .fitting.scaling import z_ansatz, z_levy_lorentz

    ax = new_axes(ax)
    ax.errorbar(alpha, z, yerr=z_err, marker="^", linestyle="none", capsize=2,
                label=label or r"$z(\alpha)$")
    if alpha_eff is not None:
        ax.errorbar(alpha_eff, z, yerr=z_err, marker="o", linestyle="none", capsize=2,
                    label=r"$z(\alpha_{eff})$")
    if theory:
        a = np.linspace(0.0, max(2.0, float(np.max(alpha))), 300)
        ax.plot(a, z_ansatz(a), "k--", linewidth=0.9, label=r"$2/(2-\alpha)$")
        ax.plot(a, z_levy_lorentz(a), "k-", linewidth=0.9, label=r"$1+\alpha$")
    ax.set_xlabel(r"$\alpha$")
    ax.set_ylabel("z")
    ax.legend(fontsize="small")
    return ax


def draw_curves(ax, xs, ys, yerrs=None, labels=None, fmt=".-", loglog=True, max_rel_err=None,
                **kw):
    """Curves with their 1-sigma errors as shaded bands, where an error is at most half its
    value (on log axes a band reaching towards zero says nothing and swamps the scale).
    ``max_rel_err``: points whose error exceeds that fraction of their value are not drawn
    (histogram bins of a few counts, whose lines would zigzag).  ``kw`` go to ``plot``."""
    yerrs = [None] * len(xs) if yerrs is None else yerrs
    labels = [None] * len(xs) if labels is None else labels
    for x, y, e, lab in zip(xs, ys, yerrs, labels):
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        m = (y > 0) & np.isfinite(y) if loglog else np.isfinite(y)
        if max_rel_err is not None and e is not None:
            ea = np.asarray(e, float)
            m &= np.isfinite(ea) & (ea <= max_rel_err * np.abs(y))
        (line,) = ax.plot(x[m], y[m], fmt, label=lab, **kw)
        if e is not None:
            e = np.asarray(e, float)[m]
            ok = np.isfinite(e) & (e <= 0.5 * y[m])
            if ok.any():
                ax.fill_between(x[m], np.where(ok, y[m] - e, np.nan), np.where(ok, y[m] + e, np.nan),
                                color=line.get_color(), alpha=0.25, linewidth=0)
    return ax


def plot_collapse(curves, ax=None, xlabel="x", ylabel="y", title=None, loglog=True):
    """Draw rescaled curves on top of each other (paper Fig. prt_T_t), each with its 1-sigma
    band when the collapse carries errors.

    Parameters
    ----------
    curves : Collapse or sequence of (x, y, label)
        A :class:`levyglass.fitting.scaling.Collapse` (its ``xs``, ``ys``, ``yerrs``,
        ``labels``, ``quality`` and ``z`` are used), or a list of triples.
    """
    ax = new_axes(ax)
    if hasattr(curves, "xs"):
        xs, ys, labels = list(curves.xs), list(curves.ys), list(curves.labels)
        yerrs = getattr(curves, "yerrs", None)
        if title is None and getattr(curves, "z", None) is not None:
            title = f"z = {curves.z:.3f}, quality = {curves.quality:.3g}"
    else:
        triples = list(curves)
        xs, ys, labels = [t[0] for t in triples], [t[1] for t in triples], [t[2] for t in triples]
        yerrs = None
    draw_curves(ax, xs, ys, yerrs, labels, fmt=".-", loglog=loglog, markersize=3, linewidth=0.8)
    if loglog:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if any(lab is not None for lab in labels):
        ax.legend(fontsize="x-small")
    return ax


# ----------------------------------------------------------------------------- internals
def _from_dataset(L, values, name):
    """Accept either (L, values) arrays or (Dataset, None): return two arrays."""
    if hasattr(L, "data_vars"):
        ds = L
        return np.asarray(ds["L"].values, float), np.asarray(ds[name].values, float)
    return np.asarray(L, float), np.asarray(values, float)


def _draw_fit(ax, fit, label=None, n=100):
    lo, hi = fit.x_range
    xs = np.geomspace(lo, hi, n)
    return ax.loglog(xs, fit.prefactor * xs ** fit.exponent, "-", color="k", linewidth=1.0,
                     label=label)[0]


# ----------------------------------------------------------------------------- transport engineer
# (``plot_trajectories`` and other transport figures are appended below this line.)


def plot_trajectories(packing, trajectories, ax=None, images=True):
    """Draw ray paths over a packing, like the paper's Fig. 3b.

    The paths (from :func:`levyglass.trajectories`) are unwrapped: a ray that crosses the
    periodic y boundary (or x in a periodic box) continues outside the original cell.  With
    ``images``, the packing is drawn again in every periodic copy the paths visit (lighter),
    and the original cell is framed in black.

    Parameters
    ----------
    packing : Packing
    trajectories : list of ndarray, each (k, 2)
        Unwrapped points of each path (units of r_min).
    ax : matplotlib Axes, optional
    images : bool
        Draw the periodic copies of the packing that the paths visit.

    Returns
    -------
    Axes
    """
    lx, ly = float(packing.lx), float(packing.ly)
    periodic_x = getattr(packing, "boundary", "slab") == "periodic"
    pts = [np.asarray(t, float) for t in trajectories if len(t)]
    allp = np.concatenate(pts) if pts else np.zeros((0, 2))
    x0, x1 = (allp[:, 0].min(), allp[:, 0].max()) if allp.size else (0.0, lx)
    y0, y1 = (allp[:, 1].min(), allp[:, 1].max()) if allp.size else (0.0, ly)
    ky = range(int(np.floor(min(y0, 0.0) / ly)), int(np.floor(max(y1, ly * (1 - 1e-12)) / ly)) + 1)
    kx = (range(int(np.floor(min(x0, 0.0) / lx)), int(np.floor(max(x1, lx * (1 - 1e-12)) / lx)) + 1)
          if periodic_x else range(0, 1))
    w = (max(x1, lx) - min(x0, 0.0))
    h = (max(y1, ly) - min(y0, 0.0))
    ax = new_axes(ax, figsize=(5.0, 5.0 * max(0.25, min(4.0, h / max(w, 1e-12)))))
    _disks(ax, packing.x, packing.y, packing.r, facecolors="tab:blue", edgecolors="none")
    if images:
        for i in kx:
            for j in ky:
                if i == 0 and j == 0:
                    continue
                _disks(ax, packing.x + i * lx, packing.y + j * ly, packing.r,
                       facecolors="tab:cyan", edgecolors="none", alpha=0.5)
    ax.add_patch(Rectangle((0.0, 0.0), lx, ly, fill=False, edgecolor="k", linewidth=1.2, zorder=3))
    for k, p in enumerate(pts):
        ax.plot(p[:, 0], p[:, 1], "-", lw=1.1, color=f"C{(k + 1) % 10}", zorder=4)
        ax.plot(p[:1, 0], p[:1, 1], "o", ms=3, color=f"C{(k + 1) % 10}", zorder=5)
    # the view: the cell and the paths with a margin, not every copy the paths touch
    pad = 0.05 * max(lx, 1.0)
    xs = (min(x0 - pad, 0.0), max(x1 + pad, lx))
    ys = (min(y0 - pad, 0.0), max(y1 + pad, ly))
    ax.set_xlim(xs[0] - 0.01 * lx, xs[1] + 0.01 * lx)
    ax.set_ylim(ys[0] - 0.01 * ly, ys[1] + 0.01 * ly)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ ($r_{\min}$)")
    ax.set_ylabel(r"$y$ ($r_{\min}$)")
    n_tr = sum(1 for p in pts if p[-1, 0] >= lx * (1 - 1e-9)) if not periodic_x else 0
    ax.set_title(f"{len(pts)} path(s), {packing.n} disks"
                 + (f"; {n_tr} transmitted, {len(pts) - n_tr} reflected or cut" if not periodic_x else ""))
    return ax
