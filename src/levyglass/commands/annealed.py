"""``levyglass annealed``: the annealed walk beside a glass (:mod:`levyglass.transport.annealed`)."""

from __future__ import annotations

import click

from . import emit_json, write_result
from .options import Count, LazyChoice, out_option, threads_option, seed_option


def _law(law, alpha, l_min, mean, steps_file):
    from ..transport.annealed import StepLaw

    if law == "pareto":
        if alpha is None:
            raise ValueError("--alpha is required with --law pareto (the tail exponent, > 0)")
        return StepLaw.pareto(alpha, l_min)
    if law == "exponential":
        return StepLaw.exponential(mean)
    if steps_file is None:
        raise ValueError("--steps FILE is required with --law measured (a `levyglass transmit -o` "
                         "or `levyglass steps -o` file of the glass)")
    import xarray as xr

    from ..transport.results import StepLengths, Transmission

    try:
        with xr.open_dataset(steps_file, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError) as e:
        raise ValueError(f"--steps {steps_file}: not a levyglass netCDF file ({e})") from None
    cls = Transmission if "time_hist" in ds else StepLengths
    return StepLaw.measured(cls.from_dataset(ds))


def register(cli, plot):
    @cli.command("annealed")
    @click.option("--lx", type=float, required=True, help="Slab thickness L (> 0, units of r_min).")
    @click.option("--rays", type=Count(min=1), default=100_000, show_default=True, help="Number of walkers.")
    @click.option("--law", type=click.Choice(["measured", "pareto", "exponential"]), default="measured",
                  show_default=True, help="Step law: a glass's measured steps, a Pareto tail, an exponential.")
    @click.option("--steps", "steps_file", type=click.Path(dir_okay=False),
                  help="--law measured: the glass's `transmit -o` or `steps -o` netCDF file.")
    @click.option("--alpha", type=float, default=None, help="--law pareto: tail exponent (> 0).")
    @click.option("--l-min", type=float, default=1.0, show_default=True,
                  help="--law pareto: shortest step (> 0, units of r_min).")
    @click.option("--mean", type=float, default=1.0, show_default=True,
                  help="--law exponential: mean step (> 0, units of r_min).")
    @click.option("--dim", type=click.IntRange(2, 3), default=2, show_default=True,
                  help="Directions isotropic in the plane (2) or on the sphere (3).")
    @click.option("--injection", type=LazyChoice("levyglass.transport.observables:INJECTIONS"),
                  default="isotropic", show_default=True, help="First direction, as for transmit.")
    @seed_option
    @threads_option
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
    @out_option(help="Write the result as netCDF (the layout of `levyglass transmit -o`).")
    @click.pass_context
    def annealed_cmd(ctx, lx, rays, law, steps_file, alpha, l_min, mean, dim, injection, seed, threads,
                     as_json, out):
        """Walkers with independent steps in a slab of thickness LX: T, R, exit times."""
        from .._validation import check_not_input

        check_not_input(out, [steps_file])
        from ..transport.annealed import annealed

        sl = _law(law, alpha, l_min, mean, steps_file)
        t = annealed(lx, rays, sl, dim=dim, injection=injection, seed=seed, workers=threads,
                     progress=not (ctx.obj or {}).get("quiet"))
        write_result(t.to_dataset(), out)
        if as_json:
            emit_json(dict(t.summary(), lx=lx, law=sl.kind))
        else:
            click.echo(f"annealed walk, L = {lx:g}, law {sl.kind} {sl.source}: {t.n_rays} walkers, seed={t.seed}")
            click.echo(f"  T = {t.transmission:.6g} ± {t.transmission_error:.2g}  "
                       f"(transmitted {t.transmitted}, reflected {t.reflected}, lost {t.lost})")
