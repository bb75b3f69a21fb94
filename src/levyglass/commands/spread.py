"""CLI: ``levyglass spread PACKING``, walkers in a periodic box: MSD(t), P(r, t) (paper §IV.B).

Why this module exists: the command-line face of :func:`levyglass.spread`; ``--times``
takes numbers or ``log:T0:T1:N`` ranges (:func:`parse_times`).  ``-o out.nc`` writes the
mergeable result (``Spread.from_dataset`` reads it back).
"""

from __future__ import annotations

import click
import numpy as np

from .._spacing import geomspace
from . import dimension_fields, emit_json, load_packing_argument, write_result
from .options import Count, transport_options

__all__ = ["register", "parse_times"]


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


def register(cli, plot):
    @cli.command("spread")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--walkers", type=Count(min=1), default=10_000, show_default=True,
                  help="Number of walkers.")
    @click.option("--times", "times", multiple=True, required=True,
                  help="Sampling times (units of r_min: speed 1, so a time is a path length): "
                       "1,10,100 or log:1:1e4:20 (repeatable).")
    @click.option("--r-bins", type=Count(min=1), default=100, show_default=True,
                  help="Radial bins of P(r,t).")
    @transport_options
    @click.pass_context
    def spread_cmd(ctx, packing, walkers, times, r_bins, mfp, seed, threads, as_json, out):
        """Walkers in the periodic box PACKING: MSD(t) and P(r, t) (paper §IV.B)."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        from ..transport.observables import spread

        p = load_packing_argument(packing)
        s = spread(p, walkers, parse_times(times), mfp=mfp, seed=seed, workers=threads,
                   r_bins=r_bins, progress=not (ctx.obj or {}).get("quiet"))
        write_result(s.to_dataset(), out)
        if as_json:
            emit_json(dict(packing=str(packing), n_rays=s.n_walkers, lost=s.lost, seed=s.seed,
                           mfp=s.mfp, scatterings=s.scatterings, times=s.times, msd=s.msd,
                           msd_error=s.msd_error, **dimension_fields(p)))
        else:
            click.echo(f"{packing}: {s.n_walkers} walkers, mfp={s.mfp:g}, seed={s.seed}, lost {s.lost}")
            for t, m, e in zip(s.times, s.msd, s.msd_error):
                click.echo(f"  t = {t:<12.6g} <r^2> = {m:.6g} ± {e:.2g}")
