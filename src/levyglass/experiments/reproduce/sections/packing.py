"""Sec. II of the paper: packing prescriptions (random, close, drop-and-roll), a ray's
steps, and a Lévy glass with its rays.
"""

from __future__ import annotations

from ._common import _geometry_series_of, geometry_series_dataset
from ..output import _fig, _slug, _subplots


def analyse_phi_methods(sec, res, scale, out, alpha):
    fig, (ax,) = _subplots()
    for s in _geometry_series_of(sec.preset, scale, alpha):
        ds = geometry_series_dataset(res, s, scale)
        ax.plot(ds.L, ds.phi, "o-", ms=4, label=s.method)
        sec.numbers[f"phi(L_max), {s.method}"] = float(ds.phi[-1])
        sec.data[f"phi_{s.method}"] = ds
    ax.set(xscale="log", yscale="log", xlabel="L", ylabel="phi(L) = 1 - f", title=sec.preset.title)
    ax.legend()
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what))
    m = {k.split(", ")[1]: v for k, v in sec.numbers.items()}
    if {"random", "close", "roll"} <= set(m):
        sec.notes.append(f"At the largest size phi = {m['random']:.4f} (random), {m['close']:.4f} (close), "
                         f"{m['roll']:.4f} (drop and roll): the prescriptions differ little, as in the paper.")


def analyse_single_step(sec, res, scale, out, alpha):
    from .... import trajectories
    from ....geometry.packing import pack

    p = pack(1.0, 10, rs=4, aspect=1.0, seed=scale.seed)
    paths = trajectories(p, 1, mfp=3.0, seed=scale.seed)
    fig, (ax,) = _subplots(size=(6, 3.5))
    from ....plots import plot_packing

    plot_packing(p, ax=ax, images=False)
    for path in paths:
        ax.plot(path[:, 0], path[:, 1], "-", color="k", lw=0.8)
    ax.set(xlim=(0, p.lx), ylim=(0, p.ly), aspect="equal", title=sec.preset.title)
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, "A ray (black) through a small packing, lambda = 3: it flies straight through disks."))


def analyse_glass(sec, res, scale, out, alpha):
    """Fig. sistema: a Lévy glass (alpha = 0.4) and three rays on it, with periodic copies."""
    from .... import trajectories
    from ....geometry.packing import pack
    from ....plots import plot_packing

    r_max = 250 if scale.name != "quick" else 100
    p = pack(0.4, r_max, rs=1000 / 250, aspect=1.0, seed=scale.seed)
    fig, axes = _subplots(2, 2, size=(4.5, 4.5))
    plot_packing(p, ax=axes[0])
    axes[0].set(title=f"(a) alpha=0.4, r_max={r_max:g}, N={p.n}")
    paths = trajectories(p, 3, mfp=max(1.0, r_max / 25), seed=scale.seed)
    plot_packing(p, ax=axes[1], images=True)
    for path in paths:
        axes[1].plot(path[:, 0], path[:, 1], "-", lw=0.6)
    axes[1].set(title="(b) rays, with periodic copies in y")
    fn = f"{_slug(sec.preset.id)}.png"
    _fig(fig, out / fn)
    sec.figures.append((fn, sec.preset.what + (" (quick scale: r_max = 100)" if scale.name == "quick" else "")))
    sec.numbers["filling_fraction"] = p.filling_fraction
