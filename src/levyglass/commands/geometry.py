"""CLI commands for packings: ``levyglass pack`` and ``levyglass plot packing``.

Why this module exists: it is the command-line face of :func:`levyglass.pack` and of the
packing files.  It only parses options and calls the API; every check on values lives in
the API, whose ``ValueError`` the CLI shell (:mod:`levyglass.cli`) turns into one line on
stderr and exit status 2.
"""

from __future__ import annotations

import click

from . import emit_json, output_path


def _save(p, output, as_json):
    """Write packing ``p`` to ``output``; print its JSON summary (and return None) with
    ``--json``, else return the summary for a one-line report."""
    p.save(output)
    s = p.summary()
    s["file"] = str(output)
    if as_json:
        emit_json(s)
        return None
    return s


def register(cli, plot):
    """Add ``pack`` to ``cli`` and ``packing`` to the ``plot`` group."""

    @cli.command("pack")
    @click.option("--alpha", type=float, required=True, help="Lévy exponent (> 0).")
    @click.option("--r-max", "r_max", type=float, required=True, help="Largest radius (>= 1, units of r_min).")
    @click.option("--rs", type=float, default=6.0, show_default=True, help="R_S = Lx / r_max.")
    @click.option("--aspect", type=float, default=4.0, show_default=True, help="Ly / Lx.")
    @click.option("--boundary", default="slab", show_default=True, help="slab or periodic.")
    @click.option("--fill", type=float, default=None,
                  help="Fixed filling fraction in (0, 1): as many radii of eq. (1) as make that "
                       "area, all placed by the usual rule (paper §V) [default: maximal filling].")
    @click.option("--method", default="random", show_default=True, help="random, close or roll.")
    @click.option("--strategy", default="trials", show_default=True,
                  help="trials: the paper's rule (--attempts uniform trials a disk, then skip); "
                       "free: its saturated limit (a disk is skipped only when no room is left).")
    @click.option("--attempts", type=int, default=10_000, show_default=True,
                  help="Trials per disk with --strategy trials (the paper does not state its number).")
    @click.option("--n", "n", type=int, default=None, help="Number of radii (default: from --coverage).")
    @click.option("--coverage", type=float, default=1.0, show_default=True,
                  help="sum(pi r^2) / (Lx Ly) of the radii when --n is not given.")
    @click.option("--seed", type=int, default=None, help="Root seed (default: fresh, recorded).")
    @click.option("-o", "--output", "output", type=click.Path(dir_okay=False), callback=output_path, required=True,
                  help="HDF5 file to write.")
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON summary object.")
    @click.pass_context
    def pack_cmd(ctx, alpha, r_max, rs, aspect, boundary, fill, method, strategy, attempts, n,
                 coverage, seed, output, as_json):
        """Pack Lévy-distributed disks and save them to an HDF5 file."""
        from ..geometry.packing import pack

        quiet = bool((ctx.obj or {}).get("quiet"))
        p = pack(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill, method=method,
                 n=n, coverage=coverage, seed=seed, strategy=strategy, attempts=attempts,
                 progress=not quiet)
        s = _save(p, output, as_json)
        if s is not None:
            rule = (f"trials, {attempts} attempts" if strategy == "trials" else strategy)
            target = "" if fill is None else f" (target {fill:g})"
            click.echo(f"{output}: {s['placed']} disks placed, {s['skipped']} skipped ({rule}), "
                       f"filling fraction {s['filling_fraction']:.4f}{target}, {s['seconds']:.2f} s")

    @cli.command("import")
    @click.argument("file", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", "output", type=click.Path(dir_okay=False), callback=output_path,
                  required=True, help="levyglass packing file (HDF5) to write.")
    @click.option("--lx", type=float, default=None, help="Box thickness (default: from the file).")
    @click.option("--ly", type=float, default=None, help="Box width, the periodic direction "
                  "(default: from the file).")
    @click.option("--boundary", default=None, help="slab or periodic (default: from the file, else slab).")
    @click.option("--format", "fmt", default=None, help="csv, npz or hdf5 (default: from the file's bytes).")
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON summary object.")
    def import_cmd(file, output, lx, ly, boundary, fmt, as_json):
        """Bring in a packing made by another tool: x, y, r columns of CSV, NPZ or HDF5.

        The disks are checked (finite, inside the box, no overlap) before OUTPUT is written
        as a levyglass packing.  CSV: a header line x,y,r (any order; other columns are
        ignored) and optional comments '# lx = 120', '# ly = 480', '# boundary = slab'.
        """
        from ..geometry.importing import import_packing

        p = import_packing(file, lx=lx, ly=ly, boundary=boundary, fmt=fmt)
        if _save(p, output, as_json) is not None:
            click.echo(f"{output}: {p.n} disks from {file}, {p.boundary} {p.lx:g} x {p.ly:g}, "
                       f"filling fraction {p.filling_fraction:.4f}")

    @plot.command("packing")
    @click.argument("file", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", "output", type=click.Path(dir_okay=False), callback=output_path, required=True,
                  help="Image file to write (png, pdf, svg).")
    def plot_packing_cmd(file, output):
        """Draw the disks of a packing file with their periodic images and the box."""
        import matplotlib

        matplotlib.use("Agg")
        from ..geometry.packing import load_packing
        from ..plots import plot_packing

        p = load_packing(file)
        ax = plot_packing(p, ax=None)
        ax.figure.savefig(output, dpi=150, bbox_inches="tight")
        click.echo(str(output))
