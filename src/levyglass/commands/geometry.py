"""CLI for the geometric analysis: ``levyglass geometry`` and ``levyglass plot geometry``.

Why this module exists: paper §III in one command.  ``levyglass geometry`` packs a size
series (``levyglass.pack`` at each r_max), prints phi(L), V/A sampled beside the analytic
eq. analyt_finite, epsilon of eq. eps, alpha_eff(L) of eq. VA_dlog and the alpha_exp fit
of phi ∝ L^(alpha_exp - 1), and can save the series as netCDF; ``levyglass plot geometry``
draws that file.  Bad values raise ``ValueError``, which :func:`levyglass.cli.main` turns
into one line on stderr and exit status 2.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path

import click
import numpy as np

from . import emit_json
from ..geometry.params import MAX_ATTEMPTS
from .options import RS_HELP, Count, LazyChoice, out_option, seed_option

_PACKING = "levyglass.geometry.params"  # where the packing parameters' choices live

__all__ = ["register", "geometry_series", "series_report"]

log = logging.getLogger(__name__)


#: Most packings one series may ask for (sizes x samples), the bound of a reproduction's
#: series (:data:`levyglass.experiments.presets.MAX_SERIES_TASKS`): more would run for weeks.
MAX_SERIES_PACKINGS = 20_000


def geometry_series(alpha, r_maxes, *, samples=1, seed=0, pack=None, **pack_kwargs):
    """Pack a size series and analyse it.

    Parameters
    ----------
    alpha : float
    r_maxes : sequence of float
        Largest radii of the series (distinct, each >= 1).
    samples : int
        Independent packings per size.
    seed : int
        Root seed.  Packing ``j`` of size ``r_max`` gets the seed a sweep gives it:
        ``rng.derive_seed(seed, tasks.packing_key({"alpha", "r_max", **pack_kwargs}, j))``,
        so a sweep's geometry task with the same root seed, parameters and sample builds
        the same packing (the keys are in the dataset's ``packing_keys`` attribute).
    pack : callable, optional
        The packing function (default :func:`levyglass.pack`).
    **pack_kwargs
        Passed on (``rs``, ``aspect``, ``fill``, ``method``, ``boundary``, ``strategy``...).
        ``dim=3`` packs spheres (passed on only when it is 3, so a 2D series keeps its
        packing keys and seeds); the packing function must take ``dim``.

    Returns
    -------
    (xarray.Dataset, list of Packing)
        The :func:`~levyglass.geometry.measures.turbid_series` dataset (with the alpha_exp
        fit in its attrs when there are >= 3 sizes) and the packings.
    """
    from .._validation import check_int, check_real
    from ..geometry.measures import turbid_series

    if pack is None:
        from ..geometry.packing import pack
    alpha = check_real("alpha", alpha, lo=0.0, lo_open=True)
    samples = check_int("samples", samples, lo=1, hi=MAX_SERIES_PACKINGS)
    seed = check_int("seed", seed, lo=0)
    r_maxes = [check_real("r_max", r, lo=1.0) for r in r_maxes]
    if not r_maxes:
        raise ValueError("give at least one --r-max")
    if samples * len(r_maxes) > MAX_SERIES_PACKINGS:
        raise ValueError(f"samples must be an integer in [1, {MAX_SERIES_PACKINGS // len(r_maxes)}] "
                         f"with {len(r_maxes)} sizes (at most {MAX_SERIES_PACKINGS} packings in a "
                         f"series), got {samples}")
    if len(set(r_maxes)) != len(r_maxes):
        raise ValueError(f"r_max values must be distinct, got {r_maxes}")
    dim = check_int("dim", pack_kwargs.pop("dim", 2) or 2, lo=2, hi=3)
    if dim != 2:
        import inspect

        if "dim" not in inspect.signature(pack).parameters:
            raise ValueError(f"dim must be 2 here: this levyglass.pack packs disks only, got {dim}")
        pack_kwargs["dim"] = dim
    from ..experiments.tasks import packing_key
    from ..rng import derive_seed

    packings, keys = [], []
    for rm in sorted(r_maxes):
        for j in range(samples):
            t0 = time.perf_counter()
            given = {k: v for k, v in pack_kwargs.items() if v is not None}
            key = packing_key({"alpha": alpha, "r_max": rm, **given}, j)
            keys.append(key)
            p = pack(alpha, rm, seed=derive_seed(seed, key), **pack_kwargs)
            log.info("packed r_max=%g sample %d: %d disks, f=%.4f in %.1fs", rm, j, p.n,
                     p.filling_fraction, time.perf_counter() - t0)
            packings.append(p)
    ds = turbid_series(packings, alpha=alpha)
    ds.attrs["seed"] = seed
    ds.attrs["packing_keys"] = json.dumps(keys)
    ds.attrs["samples"] = samples
    ds.attrs["pack_kwargs"] = json.dumps(pack_kwargs, sort_keys=True, default=str)
    _attach_fit(ds)
    return ds, packings


def geometry_of_files(paths, alpha=None):
    """Analyse packing files already made (2D or 3D, one dimension in all): the
    :func:`~levyglass.geometry.measures.turbid_series` dataset with the fit attributes.

    ``alpha`` defaults to the packings' own ``params["alpha"]``.
    """
    from ..geometry.measures import turbid_series
    from ..geometry.packing import load_packing

    paths = [str(p) for p in paths]
    if not paths:
        raise ValueError("give at least one --packing FILE")
    packings = [load_packing(p) for p in paths]
    ds = turbid_series(packings, alpha=alpha)
    ds.attrs["packings"] = json.dumps(paths)
    _attach_fit(ds)
    return ds, packings


def _attach_fit(ds):
    """Add the alpha_exp fit and the window-averaged alpha_eff to ``ds.attrs`` (>= 3 sizes)."""
    from ..geometry.measures import alpha_eff_window, fit_alpha_exp

    L = ds["L"].values
    phi = ds["phi"].values
    if L.size >= 3 and np.all(phi > 0):
        err = ds["phi_err"].values if np.all(ds["phi_err"].values > 0) else None
        fr = fit_alpha_exp(L, phi, err)
        ds.attrs["alpha_exp"] = fr.alpha_exp
        ds.attrs["alpha_exp_err"] = fr.alpha_exp_err
        ds.attrs["alpha_exp_fit"] = json.dumps(fr.to_dict())
    if L.size >= 2 and math.isfinite(ds.attrs.get("alpha", float("nan"))):
        rm = ds["r_max"].values
        ds.attrs["alpha_eff_window"] = alpha_eff_window(ds.attrs["alpha"], float(rm.min()),
                                                        float(rm.max()),
                                                        d=int(ds.attrs.get("dim", 2)))
    return ds


#: Dataset variable -> ``--json`` key where the two differ (``n_disks``, as in ``pack --json``).
_JSON_KEYS = {"n": "n_disks"}


def series_report(ds) -> dict:
    """A JSON-ready summary of a geometry series dataset."""
    out = {"alpha": ds.attrs.get("alpha"), "rs": ds.attrs.get("rs"), "dim": int(ds.attrs.get("dim", 2))}
    for k in ("L", "r_max", "n", "n_samples", "phi", "phi_err", "f", "va", "va_radii",
              "va_analytic", "epsilon", "alpha_eff"):
        if k in ds:
            v = np.asarray(ds[k].values)
            if k in ("n", "n_samples") and np.all(np.isfinite(v)) and np.all(v == np.round(v)):
                v = v.astype(np.int64)  # counts are integers (a mean over samples may not be)
            out[_JSON_KEYS.get(k, k)] = v.tolist()
    for k in ("alpha_exp", "alpha_exp_err", "alpha_eff_window", "seed", "samples"):
        if k in ds.attrs:
            out[k] = ds.attrs[k]
    if "seconds" in ds.attrs:
        out["seconds"] = ds.attrs["seconds"]
    return _no_nan(out)


def _no_nan(o):
    """Replace NaN/inf by None so that the output is strict JSON."""
    if isinstance(o, dict):
        return {k: _no_nan(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_no_nan(v) for v in o]
    if isinstance(o, (float, np.floating)) and not math.isfinite(float(o)):
        return None
    return o


def _format_table(ds) -> str:
    seed = f", seed = {ds.attrs['seed']}" if "seed" in ds.attrs else ""
    dim = int(ds.attrs.get("dim", 2))
    bodies = ", spheres (d = 3)" if dim == 3 else ""
    lines = [f"alpha = {ds.attrs['alpha']:g}, R_S = {ds.attrs['rs']:g} (Lx = R_S r_max){seed}{bodies}",
             f"{'L':>9} {'r_max':>8} {'n':>9} {'phi':>9} {'V/A':>9} {'V/A eq.':>9} "
             f"{'eps':>8} {'a_eff':>7}"]
    for i in range(ds.sizes["L"]):
        g = {k: float(ds[k].values[i]) for k in ("L", "r_max", "n", "phi", "va", "va_analytic",
                                                  "epsilon", "alpha_eff")}
        lines.append(f"{g['L']:9.4g} {g['r_max']:8.4g} {g['n']:9.0f} {g['phi']:9.5f} {g['va']:9.4f} "
                     f"{g['va_analytic']:9.4f} {g['epsilon']:8.4f} {g['alpha_eff']:7.4f}")
    if "alpha_exp" in ds.attrs:
        lines.append(f"alpha_exp = {ds.attrs['alpha_exp']:.4f} +- {ds.attrs['alpha_exp_err']:.4f}"
                     f"  (fit of phi ~ L^(alpha_exp - 1) over {ds.sizes['L']} sizes)")
    else:
        lines.append("alpha_exp: needs at least 3 sizes")
    if "alpha_eff_window" in ds.attrs:
        lines.append(f"alpha_eff over the range = {ds.attrs['alpha_eff_window']:.4f} "
                     "(eq. VA_dlog, slope of V/A over the same r_max)")
    return "\n".join(lines)


def save_series(ds, path) -> Path:
    """Write a series dataset to netCDF (h5netcdf engine), atomically, CF-described: every
    variable with ``units`` and ``long_name`` (:data:`levyglass._cf.SERIES_VARIABLES`), a
    ``Conventions`` and a ``title``."""
    from .. import __version__
    from .._cf import CONVENTIONS, SERIES_VARIABLES, describe
    from .._files import atomic_path, os_reason

    ds = describe(ds.copy(), SERIES_VARIABLES)
    ds.attrs.update({"Conventions": CONVENTIONS, "levyglass_version": __version__,
                     "title": "levyglass geometry series: turbid fraction, V/A, epsilon, "
                              f"alpha_eff of {'spheres' if int(ds.attrs.get('dim', 2)) == 3 else 'disks'}"
                              " against the slab thickness L"})
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise ValueError(f"{path}: directory {path.parent} does not exist")
    try:
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    except OSError as e:
        raise ValueError(f"{path}: cannot write the series ({os_reason(e)})") from None
    return path


def load_series(path):
    """Read a series written by :func:`save_series`; refuse a file that is not one."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        ds = xr.load_dataset(path, engine="h5netcdf")
    except Exception as e:  # noqa: BLE001
        raise ValueError(f"{path}: not a readable netCDF file ({e})") from None
    missing = [k for k in ("phi", "va", "epsilon", "alpha_eff", "r_max") if k not in ds]
    if missing or "L" not in ds.coords:
        raise ValueError(f"{path}: not a levyglass geometry series (missing {missing or ['L']})")
    return ds


def plot_series(ds, path):
    """The four panels of ``levyglass plot geometry``: phi, V/A, alpha_eff, epsilon."""
    import matplotlib.pyplot as plt

    from .. import plots
    from ..geometry.measures import AlphaExpFit

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    alpha = float(ds.attrs.get("alpha", float("nan")))
    fit = None
    if "alpha_exp_fit" in ds.attrs:
        d = json.loads(ds.attrs["alpha_exp_fit"])
        fit = AlphaExpFit(**{k: d[k] for k in AlphaExpFit.__dataclass_fields__})
        fit.x_range = tuple(fit.x_range)
    plots.plot_phi(ds["L"].values, ds["phi"].values, ax=axes[0, 0], fit=fit,
                   phi_err=ds["phi_err"].values if np.any(ds["phi_err"].values > 0) else None)
    rs = float(ds.attrs.get("rs", 1.0))
    if math.isfinite(alpha):
        plots.plot_va(ds["L"].values, alpha, ax=axes[0, 1], sampled=ds["va"].values, rs=rs,
                      d=int(ds.attrs.get("dim", 2)))
        if "va_radii" in ds and np.any(np.isfinite(ds["va_radii"].values)):
            axes[0, 1].loglog(ds["L"].values, ds["va_radii"].values, "x", color="k",
                              label="all eq. (1) radii")
            axes[0, 1].legend(fontsize="small")
        plots.plot_alpha_eff([alpha], ds["r_max"].values, ax=axes[1, 0])
        axes[1, 0].plot(ds["r_max"].values, 1 - ds["alpha_eff"].values, "o", mfc="none")
        if fit is not None:
            axes[1, 0].axhline(1 - fit.alpha_exp, color="k", linestyle=":",
                               label=r"$1-\alpha_{exp}$")
            axes[1, 0].legend(fontsize="x-small")
    plots.plot_epsilon(ds["L"].values, ds["epsilon"].values, ax=axes[1, 1])
    if any(h.get_label() and not h.get_label().startswith("_") for h in axes[1, 1].get_lines()):
        axes[1, 1].legend(fontsize="small")
    plots.polish(fig)  # units on every axis, plain log ticks
    fig.tight_layout()
    return plots.save_figure(fig, path)


def register(cli, plot):
    """Add ``geometry`` to ``cli`` and ``geometry`` to the ``plot`` group."""

    @cli.command("geometry")
    @click.option("--alpha", type=float, default=None,
                  help="Lévy exponent (> 0); required unless --packing files are given.")
    @click.option("--r-max", "r_max", type=float, multiple=True,
                  help="Largest radius of each size (>= 1, units of r_min): --r-max 10 20 50 (or repeat "
                       "the option).")
    @click.argument("more_r_max", nargs=-1, type=float, metavar="[R_MAX]...")
    @click.option("--rs", type=float, default=6.0, show_default=True, help=RS_HELP)
    @click.option("--aspect", type=float, default=4.0, show_default=True, help="Ly / Lx.")
    @click.option("--fill", type=float, default=None, help="Fixed filling fraction (default: maximal).")
    @click.option("--method", type=LazyChoice(f"{_PACKING}:METHODS"), default="random", show_default=True,
                  help="Placement (as in pack).")
    @click.option("--boundary", type=LazyChoice(f"{_PACKING}:BOUNDARIES"), default="slab",
                  show_default=True, help="Boundary of the packings (as in pack).")
    @click.option("--strategy", type=LazyChoice(f"{_PACKING}:STRATEGIES"), default=None,
                  help="Placement strategy (as in pack) [default: trials].")
    @click.option("--attempts", type=Count(min=1, max=MAX_ATTEMPTS), default=None,
                  help="Trials per disk with --strategy trials (as in pack) [default: 10000].")
    @click.option("--coverage", type=float, default=None,
                  help="sum(pi r^2) / (Lx Ly) of the radii of each size, maximal filling "
                       "(as in pack) [default: 1].")
    @click.option("--samples", type=Count(min=1), default=1, show_default=True,
                  help="Independent packings per size.")
    @click.option("--dim", type=click.Choice(["2", "3"]), default="2", show_default=True,
                  help="Dimension: 2 packs disks, 3 spheres (V/A, epsilon, alpha_eff in d).")
    @click.option("--packing", "packing_files", type=click.Path(dir_okay=False), multiple=True,
                  help="Analyse these packing files (2D or 3D) instead of packing a series; "
                       "repeat the option.")
    @seed_option
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
    @out_option(old_output=True, help="Save the series as netCDF (read by `plot geometry`).")
    def geometry_cmd(alpha, r_max, more_r_max, rs, aspect, fill, method, boundary, strategy,
                     attempts, coverage, samples, dim, packing_files, seed, as_json, out):
        """Pack a size series (or read packing files) and print phi(L), V/A, epsilon,
        alpha_eff and alpha_exp (paper §III), for disks or spheres."""
        sizes = list(r_max) + list(more_r_max)
        t0 = time.perf_counter()
        if packing_files:
            if sizes:
                raise ValueError("give either --packing files or sizes --r-max, not both")
            given = [o for o, v in (("--attempts", attempts), ("--coverage", coverage),
                                    ("--fill", fill), ("--strategy", strategy)) if v is not None]
            if given:
                raise ValueError(f"{', '.join(given)}: packing options, ignored for --packing "
                                 "files (they are made already)")
            if out is not None:
                from .._validation import check_not_input

                check_not_input(out, list(packing_files))
            ds, packings = geometry_of_files(packing_files, alpha=alpha)
            if dim == "3" and ds.attrs["dim"] != 3:
                raise ValueError(f"--dim 3: the --packing files are {ds.attrs['dim']}D")
        else:
            if alpha is None:
                raise ValueError("--alpha is required to pack a series (or give --packing files)")
            if not sizes:
                raise ValueError("give the sizes with --r-max R1 R2 ...")
            kw = dict(rs=rs, aspect=aspect, fill=fill, method=method, boundary=boundary)
            if strategy is not None:
                kw["strategy"] = strategy
            # given only when set, so that a default series keeps its packing keys and seeds
            if attempts is not None:
                kw["attempts"] = attempts
            if coverage is not None:
                kw["coverage"] = coverage
            if dim == "3":
                kw["dim"] = 3
            if seed is None:  # a fresh root seed, as in every command; recorded and printed
                from ..rng import resolve_seed

                seed = resolve_seed(None)
            ds, _ = geometry_series(alpha, sizes, samples=samples, seed=seed, **kw)
        ds.attrs["seconds"] = time.perf_counter() - t0
        if out:
            save_series(ds, out)
        if as_json:
            rep = series_report(ds)
            if out:
                rep["series"] = str(out)
            emit_json(rep)
        else:
            click.echo(_format_table(ds))
            if out:
                click.echo(f"wrote {out}")

    @plot.command("geometry")
    @click.argument("series", type=click.Path(dir_okay=False))
    @out_option(required=True, old_output=True, help="Image file (PNG, PDF, SVG).")
    def plot_geometry_cmd(series, out):
        """Draw phi(L), V/A(L), alpha_eff(L) and epsilon(L) of a series written by `geometry -o`."""
        from .._validation import check_not_input

        check_not_input(out, [series])
        ds = load_series(series)
        plot_series(ds, out)
        click.echo(f"wrote {out}")
