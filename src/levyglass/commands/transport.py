"""CLI for transport: ``levyglass transmit``, ``spread``, ``steps`` and ``plot trajectory``.

Why this module exists: one command per observable of paper §IV on a packing file written
by ``levyglass pack`` (or :meth:`Packing.save`).  Each prints a short summary (or one JSON
object with ``--json``) and can write its mergeable result as netCDF (``-o out.nc``; read
back with ``Transmission.from_dataset(xarray.open_dataset(...))``).  Bad values raise
``ValueError``, which :func:`levyglass.cli.main` turns into one line on stderr, exit 2.
"""

from __future__ import annotations

import logging

import click
import numpy as np

from .._spacing import geomspace
from . import emit_json
from .options import Count, LazyChoice, out_option, threads_option

__all__ = ["register", "parse_times"]

log = logging.getLogger(__name__)


def parse_times(values) -> np.ndarray:
    """Times from CLI strings: comma/space separated numbers, or ``log:T0:T1:N`` for N
    log-spaced times from T0 to T1 (``lin:T0:T1:N`` for linear)."""
    out = []
    for v in values:
        for part in str(v).replace(",", " ").split():
            if part.startswith(("log:", "lin:")):
                try:
                    kind, a, b, n = part.split(":")
                    a, b, n = float(a), float(b), int(n)
                except ValueError:
                    raise ValueError(f"times: cannot parse {part!r} (expected log:T0:T1:N)") from None
                if n < 1 or (kind == "log" and (a <= 0 or b <= 0)):
                    raise ValueError(f"times: bad range {part!r} (N >= 1; log needs T0, T1 > 0)")
                out.extend(geomspace(a, b, n) if kind == "log" else np.linspace(a, b, n))
            else:
                try:
                    out.append(float(part))
                except ValueError:
                    raise ValueError(f"times: not a number: {part!r}") from None
    if not out:
        raise ValueError("times: give at least one time (--times 1,10,100 or log:1:1e4:20)")
    return np.asarray(out, dtype=np.float64)


def _load(path):
    from ..geometry.packing import load_packing

    return load_packing(path)


def _write(ds, output):
    """Write ``ds`` as netCDF atomically (temporary file, fsync, rename); a failed write
    (full disk, ...) is one line naming the file and leaves nothing behind."""
    if output:
        from .._files import atomic_path, os_reason

        try:
            with atomic_path(output) as tmp:
                ds.to_netcdf(tmp, engine="h5netcdf")
        except OSError as e:
            raise ValueError(f"{output}: cannot write the result ({os_reason(e)})") from None
        log.info("wrote %s", output)


def _common(f):
    f = click.option("--mfp", type=float, default=1.0, show_default=True,
                     help="Scattering mean free path lambda (> 0, units of r_min).")(f)
    f = click.option("--seed", type=int, default=None, help="Root seed (default: fresh, recorded).")(f)
    f = threads_option(f)
    f = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")(f)
    f = out_option(old_output=True, help="Write the result as netCDF.")(f)
    return f


def register(cli, plot):
    @cli.command("transmit")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--rays", type=Count(min=1), default=100_000, show_default=True, help="Number of rays.")
    @click.option("--injection", type=LazyChoice("levyglass.transport.observables:INJECTIONS"),
                  default="isotropic", show_default=True,
                  help="First direction: uniform in angle, cosine-weighted, or along +x.")
    @click.option("--max-steps", type=Count(min=1), default=10**9, show_default=True,
                  help="Scatterings after which a ray is counted as lost.")
    @_common
    @click.pass_context
    def transmit_cmd(ctx, packing, rays, injection, max_steps, mfp, seed, threads, as_json, out):
        """Send rays through the slab PACKING: T, R, exit times, step lengths (paper §IV.A)."""
        from ..transport.observables import transmit

        p = _load(packing)
        t = transmit(p, rays, mfp=mfp, seed=seed, workers=threads, injection=injection,
                     max_steps=max_steps, progress=not (ctx.obj or {}).get("quiet"))
        _write(t.to_dataset(), out)
        if as_json:
            emit_json(dict(t.summary(), packing=str(packing)))
        else:
            click.echo(f"{packing}: {t.n_rays} rays, mfp={t.mfp:g}, seed={t.seed}")
            click.echo(f"  T = {t.transmission:.6g} ± {t.transmission_error:.2g}  "
                       f"(transmitted {t.transmitted}, reflected {t.reflected}, lost {t.lost})")
            click.echo(f"  scatterings {t.scatterings}, disk crossings {t.crossings}, "
                       f"mean step {t.steps.mean:.4g}")

    @cli.command("spread")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--walkers", type=Count(min=1), default=10_000, show_default=True,
                  help="Number of walkers.")
    @click.option("--times", "times", multiple=True, required=True,
                  help="Sampling times: 1,10,100 or log:1:1e4:20 (repeatable).")
    @click.option("--r-bins", type=Count(min=1), default=100, show_default=True,
                  help="Radial bins of P(r,t).")
    @_common
    @click.pass_context
    def spread_cmd(ctx, packing, walkers, times, r_bins, mfp, seed, threads, as_json, out):
        """Walkers in the periodic box PACKING: MSD(t) and P(r, t) (paper §IV.B)."""
        from ..transport.observables import spread

        p = _load(packing)
        s = spread(p, walkers, parse_times(times), mfp=mfp, seed=seed, workers=threads,
                   r_bins=r_bins, progress=not (ctx.obj or {}).get("quiet"))
        _write(s.to_dataset(), out)
        if as_json:
            emit_json(dict(packing=str(packing), n_rays=s.n_walkers, lost=s.lost, seed=s.seed,
                           mfp=s.mfp, scatterings=s.scatterings, times=s.times, msd=s.msd,
                           msd_error=s.msd_error))
        else:
            click.echo(f"{packing}: {s.n_walkers} walkers, mfp={s.mfp:g}, seed={s.seed}, lost {s.lost}")
            for t, m, e in zip(s.times, s.msd, s.msd_error):
                click.echo(f"  t = {t:<12.6g} <r^2> = {m:.6g} ± {e:.2g}")

    @cli.command("steps")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--rays", type=Count(min=1), default=10_000, show_default=True,
                  help="Rays (slab) or walkers (periodic box).")
    @click.option("--duration", type=float, default=None,
                  help="Path length per walker in a periodic box (default 1000 mfp).")
    @_common
    def steps_cmd(packing, rays, duration, mfp, seed, threads, as_json, out):
        """Step lengths l = s + s̄ between scatterings in PACKING (paper Fig. ps_3lambda)."""
        from ..transport.observables import steps

        p = _load(packing)
        st = steps(p, rays, mfp=mfp, seed=seed, workers=threads, duration=duration)
        if out:
            _write(st.to_dataset(), out)
        if as_json:
            emit_json(dict(packing=str(packing), n_steps=st.n, mean=st.mean, mean_error=st.mean_error,
                           seed=st.seed, mfp=mfp, edges=st.edges, counts=st.counts))
        else:
            click.echo(f"{packing}: {st.n} steps, <l> = {st.mean:.6g} ± {st.mean_error:.2g} "
                       f"(mfp {mfp:g}, seed {st.seed})")

    @plot.command("trajectory")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @out_option(required=True, old_output=True, help="Image file (png, pdf, svg).")
    @click.option("--rays", type=Count(min=1), default=5, show_default=True, help="Number of paths.")
    @click.option("--mfp", type=float, default=1.0, show_default=True,
                  help="Scattering mean free path lambda (> 0, units of r_min).")
    @click.option("--seed", type=int, default=None, help="Root seed (default: fresh, recorded).")
    @click.option("--max-points", type=Count(min=2), default=100_000, show_default=True,
                  help="Points per path at most.")
    @click.option("--no-images", is_flag=True, help="Do not draw periodic copies.")
    def plot_trajectory_cmd(packing, out, rays, mfp, seed, max_points, no_images):
        """Draw a few ray paths over PACKING with its periodic copies (paper Fig. 3b)."""
        from ..rng import resolve_seed
        from ..transport.observables import trajectories

        p = _load(packing)
        seed = resolve_seed(seed)  # drawn here when not given, to be printed
        paths = trajectories(p, rays, mfp=mfp, seed=seed, max_points=max_points)
        from ..plots import plot_trajectories, save_figure

        ax = plot_trajectories(p, paths, images=not no_images)
        save_figure(ax, out)
        click.echo(f"wrote {out} ({len(paths)} paths, {sum(len(q) for q in paths)} points, "
                   f"seed {seed})")
