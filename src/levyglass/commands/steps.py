"""CLI: ``levyglass steps PACKING``, the step lengths l = s + s_bar (paper Fig. ps_3lambda).

Why this module exists: the command-line face of :func:`levyglass.steps`; ``-o out.nc``
writes the histogram (``StepLengths.from_dataset`` reads it back).
"""

from __future__ import annotations

import click

from . import dimension_fields, emit_json, load_packing_argument, write_result
from .options import Count, transport_options

__all__ = ["register"]


def register(cli, plot):
    @cli.command("steps")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--rays", type=Count(min=1), default=10_000, show_default=True,
                  help="Rays (slab) or walkers (periodic box).")
    @click.option("--duration", type=float, default=None,
                  help="Path length per walker in a periodic box, units of r_min (speed 1: a "
                       "path length is a time) (default 1000 mfp).")
    @transport_options
    def steps_cmd(packing, rays, duration, mfp, seed, threads, as_json, out):
        """Step lengths l = s + s̄ between scatterings in PACKING (paper Fig. ps_3lambda)."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        from ..transport.observables import steps

        p = load_packing_argument(packing)
        st = steps(p, rays, mfp=mfp, seed=seed, workers=threads, duration=duration)
        if out:
            write_result(st.to_dataset(), out)
        if as_json:
            emit_json(dict(packing=str(packing), n_rays=int(rays), n_steps=st.n, mean=st.mean,
                           mean_error=st.mean_error,
                           seed=st.seed, mfp=mfp, edges=st.edges, counts=st.counts,
                           **dimension_fields(p)))
        else:
            click.echo(f"{packing}: {st.n} steps, <l> = {st.mean:.6g} ± {st.mean_error:.2g} "
                       f"(mfp {mfp:g}, seed {st.seed})")
