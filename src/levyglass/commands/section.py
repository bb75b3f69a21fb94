"""CLI: ``levyglass plot section PACKING --depth D --axis z -o FILE``, the circles a plane cuts
from a 3D packing's spheres, drawn to scale.

Why this module exists: the command-line face of :func:`levyglass.plots3d.plot_section`; a
packing of spheres is read plane by plane.  A 2D packing or a depth outside the box is one
line on stderr and exit status 2.
"""

from __future__ import annotations

import click

from . import load_packing_argument
from .options import out_option

__all__ = ["register"]


def register(cli, plot):
    @plot.command("section")
    @click.argument("packing", type=click.Path(dir_okay=False))
    @click.option("--depth", type=float, default=None,
                  help="Position of the plane along --axis (units of r_min, in [0, L]) "
                       "[default: the middle of the box].")
    @click.option("--axis", type=click.Choice(["x", "y", "z"]), default="z", show_default=True,
                  help="The plane's normal.")
    @click.option("--no-images", is_flag=True, help="Do not draw periodic copies.")
    @out_option(required=True, help="Image file (png, pdf, svg).")
    def plot_section_cmd(packing, depth, axis, no_images, out):
        """Draw the section of a 3D PACKING by the plane AXIS = DEPTH: the circles of radius
        sqrt(r^2 - h^2) the plane cuts from the spheres, to scale, with periodic images."""
        from .._validation import check_not_input

        check_not_input(out, [packing])
        p = load_packing_argument(packing)
        if p.dim != 3:
            raise ValueError(f"{packing}: plot section needs a 3D packing (spheres); this file "
                             f"holds {p.dim}D disks (draw it with `plot packing`)")
        a = "xyz".index(axis)
        L = float(p.box.lengths[a])
        if depth is not None and not (0.0 <= depth <= L):
            raise ValueError(f"--depth must be in [0, {L:g}] (the box along {axis}), got {depth:g}")
        from ..plots3d import plot_section, save_figure

        ax = plot_section(p, depth, axis, images=not no_images)
        save_figure(ax, out)
        click.echo(f"wrote {out}")
