"""CLI: ``levyglass plot render PACKING -o FILE``, a rendered view of a 3D packing.

Why this module exists: the command-line face of :func:`levyglass.plots3d.render_packing`:
the largest spheres shaded in the slab's box edges, written off screen, with pyvista (the
optional extra ``levyglass[render]``) when it is installed and matplotlib otherwise.
"""

from __future__ import annotations

import click

from . import load_packing_argument
from .options import Count, out_option

__all__ = ["register"]


def register(cli, plot):
    @plot.command("render")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--spheres", "n_spheres", type=Count(min=1), default=None,
                  help="How many spheres, largest first [default: 3000 with pyvista, 250 with "
                       "matplotlib].")
    @click.option("--backend", type=click.Choice(["auto", "pyvista", "matplotlib"]), default="auto",
                  show_default=True, help="Renderer: pyvista when installed (auto), or matplotlib.")
    @out_option(required=True, help="Image file (png).")
    def plot_render_cmd(packing, n_spheres, backend, out):
        """Render a 3D PACKING: its largest spheres shaded and coloured by radius inside the
        slab's box edges (off screen)."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        p = load_packing_argument(packing)
        if p.dim != 3:
            raise ValueError(f"{packing}: plot render needs a 3D packing (spheres); this file "
                             f"holds {p.dim}D disks (draw it with `plot packing`)")
        from ..plots3d import render_packing

        path, used = render_packing(p, out, n_spheres=n_spheres, backend=backend)
        click.echo(f"wrote {path} ({used})")
