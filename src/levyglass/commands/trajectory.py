"""CLI: ``levyglass plot trajectory PACKING -o FILE``, a few ray paths over a packing.

Why this module exists: the command-line face of :func:`levyglass.trajectories` and
:func:`levyglass.plots.plot_trajectories` (paper Fig. 3b); for a 3D packing, of
:func:`levyglass.plots3d.plot_paths3d` (the paths projected on x-y and x-z).
"""

from __future__ import annotations

import click

from . import load_packing_argument
from .options import Count, out_option, seed_option

__all__ = ["register"]


def register(cli, plot):
    @plot.command("trajectory")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @out_option(required=True, old_output=True, help="Image file (png, pdf, svg).")
    @click.option("--rays", type=Count(min=1), default=12, show_default=True, help="Number of paths.")
    @click.option("--mfp", type=float, default=1.0, show_default=True,
                  help="Scattering mean free path lambda (> 0, units of r_min).")
    @seed_option
    @click.option("--max-points", type=Count(min=2), default=100_000, show_default=True,
                  help="Points per path at most.")
    @click.option("--no-images", is_flag=True,
                  help="Do not draw periodic copies (3D: nor the sections behind the paths).")
    def plot_trajectory_cmd(packing, out, rays, mfp, seed, max_points, no_images):
        """Draw a few ray paths over PACKING with its periodic copies (paper Fig. 3b); a 3D
        PACKING's paths are projected on the x-y and x-z planes over its mid-plane sections."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        from ..rng import resolve_seed
        from ..transport.observables import trajectories

        p = load_packing_argument(packing)
        seed = resolve_seed(seed)  # drawn here when not given, to be printed
        paths = trajectories(p, rays, mfp=mfp, seed=seed, max_points=max_points)
        from ..plots import plot_trajectories, save_figure

        if p.dim == 3:  # projected on x-y and x-z, the mid-plane sections behind
            from ..plots3d import plot_paths3d

            ax = plot_paths3d(paths, p, sections=not no_images)[0]
        else:
            ax = plot_trajectories(p, paths, images=not no_images)
        save_figure(ax, out)
        click.echo(f"wrote {out} ({len(paths)} paths, {sum(len(q) for q in paths)} points, "
                   f"seed {seed})")
