"""CLI: ``levyglass transmit PACKING``, rays through a slab (paper §IV.A).

Why this module exists: the command-line face of :func:`levyglass.transmit` on a packing
file written by ``levyglass pack`` (or :meth:`Packing.save`).  It prints a short summary (or
one JSON object with ``--json``) and can write its mergeable result as netCDF (``-o out.nc``;
read back with ``Transmission.from_dataset(xarray.open_dataset(...))``).  Bad values raise
``ValueError``, which :func:`levyglass.cli.main` turns into one line on stderr, exit 2.
"""

from __future__ import annotations

import click

from . import dimension_fields, emit_json, load_packing_argument, write_result
from .options import Count, LazyChoice, transport_options

__all__ = ["register"]


def register(cli, plot):
    @cli.command("transmit")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--rays", type=Count(min=1), default=100_000, show_default=True, help="Number of rays.")
    @click.option("--injection", type=LazyChoice("levyglass.transport.observables:INJECTIONS"),
                  default="isotropic", show_default=True,
                  help="First direction: uniform in angle (3D: in solid angle over the "
                       "hemisphere), cosine-weighted, or along +x.")
    @click.option("--max-steps", type=Count(min=1), default=10**9, show_default=True,
                  help="Scatterings after which a ray is counted as lost.")
    @transport_options
    @click.pass_context
    def transmit_cmd(ctx, packing, rays, injection, max_steps, mfp, seed, threads, as_json, out):
        """Send rays through the slab PACKING: T, R, exit times, step lengths (paper §IV.A)."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        from ..transport.observables import transmit

        p = load_packing_argument(packing)
        t = transmit(p, rays, mfp=mfp, seed=seed, workers=threads, injection=injection,
                     max_steps=max_steps, progress=not (ctx.obj or {}).get("quiet"))
        write_result(t.to_dataset(), out)
        if as_json:
            emit_json(dict(t.summary(), packing=str(packing), **dimension_fields(p)))
        else:
            click.echo(f"{packing}: {t.n_rays} rays, mfp={t.mfp:g}, seed={t.seed}")
            click.echo(f"  T = {t.transmission:.6g} ± {t.transmission_error:.2g}  "
                       f"(transmitted {t.transmitted}, reflected {t.reflected}, lost {t.lost})")
            click.echo(f"  scatterings {t.scatterings}, {'disk' if p.dim == 2 else 'sphere'} "
                       f"crossings {t.crossings}, "
                       f"mean step {t.steps.mean:.4g}")
