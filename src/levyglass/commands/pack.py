"""CLI commands for packings: ``levyglass pack``, ``import`` and ``plot packing``.

Why this module exists: it is the command-line face of :func:`levyglass.pack` and of the
packing files.  It only parses options and calls the API; every check on values lives in
the API, whose ``ValueError`` the CLI shell (:mod:`levyglass.cli`) turns into one line on
stderr and exit status 2.
"""

from __future__ import annotations

import click

from . import emit_json
from ..geometry.params import MAX_ATTEMPTS
from .options import RS_HELP, Count, LazyChoice, out_option, seed_option

_PACKING = "levyglass.geometry.params"  # where the packing parameters' choices live


#: Placement statistics that are physics, given at the top level of ``pack --json``; the
#: other entries of ``Packing.stats`` (the kernels' counters) go under its ``stats`` key.
_TOP_STATS = ("placed", "skipped", "n_radii", "seconds", "fill_reached", "skipped_area")


def _filling(p) -> float:
    """The filling fraction: the disks' area over the box's (2D), the spheres' volume over
    the box's (3D)."""
    if p.dim == 2:
        return p.filling_fraction
    import math

    import numpy as np

    return float(4.0 * math.pi / 3.0 * np.sum(p.r ** 3) / math.prod(p.box.lengths))


def packing_report(p, path) -> dict:
    """The ``--json`` object of a packing written to ``path``: the physics at the top level
    (``packing`` file, ``n_disks``, placed, skipped, filling, seconds, box, seed and the
    parameters it was built from) and the kernels' counters under ``stats``."""
    out = {
        "packing": str(path),
        "n_disks": p.n,
        "lx": p.lx,
        "ly": p.ly,
        "boundary": p.boundary,
        **({"lz": p.box.lengths[2], "dim": 3} if p.dim == 3 else {}),
        "filling_fraction": _filling(p),
        "turbid_fraction": 1.0 - _filling(p),
        "seed": p.seed,
    }
    params = dict(p.params or {})
    params.pop("n", None)  # the number of radii asked for: n_radii, drawn, is below
    for k, v in params.items():
        out.setdefault(k, v)
    stats = dict(p.stats or {})
    for k in _TOP_STATS:
        if k in stats:
            out[k] = stats.pop(k)
    out["stats"] = {k: v for k, v in stats.items() if k not in out}
    return out


def _save(p, out, as_json):
    """Write packing ``p`` to ``out``; print its JSON report (and return None) with
    ``--json``, else return the report for a one-line summary."""
    p.save(out)
    s = packing_report(p, out)
    if as_json:
        emit_json(s)
        return None
    return s


def _refuse_ignored(ctx, *, strategy, fill, n):
    """An option given on the command line that this packing would not use is refused,
    not dropped: --attempts without --strategy trials, --coverage with --fill or --n."""
    from click.core import ParameterSource

    def given(name):
        return ctx.get_parameter_source(name) not in (ParameterSource.DEFAULT, None)

    if given("attempts") and strategy != "trials":
        raise ValueError(f"--attempts: trials a disk of --strategy trials; --strategy {strategy} "
                         "makes none")
    if given("coverage") and (fill is not None or n is not None):
        other = "--fill" if fill is not None else "--n"
        raise ValueError(f"--coverage: sets the number of radii at maximal filling; {other} "
                         "sets it here")


def register(cli, plot):
    """Add ``pack`` to ``cli`` and ``packing`` to the ``plot`` group."""

    @cli.command("pack")
    @click.option("--alpha", type=float, required=True, help="Lévy exponent (> 0).")
    @click.option("--r-max", "r_max", type=float, required=True, help="Largest radius (>= 1, units of r_min).")
    @click.option("--rs", type=float, default=6.0, show_default=True, help=RS_HELP)
    @click.option("--aspect", type=float, default=4.0, show_default=True, help="Ly / Lx.")
    @click.option("--boundary", type=LazyChoice(f"{_PACKING}:BOUNDARIES"), default="slab",
                  show_default=True,
                  help="slab: open at x = 0 and x = Lx, periodic in y; periodic: periodic in x and y.")
    @click.option("--fill", type=float, default=None,
                  help="Fixed filling fraction in (0, 1): as many radii of eq. (1) as make that "
                       "area, all placed by the usual rule (paper §V) [default: maximal filling].")
    @click.option("--method", type=LazyChoice(f"{_PACKING}:METHODS"), default="random",
                  show_default=True,
                  help="Placement: plain random, close packing or drop-and-roll (paper §V).")
    @click.option("--strategy", type=LazyChoice(f"{_PACKING}:STRATEGIES"), default="trials",
                  show_default=True,
                  help="trials: the paper's rule (--attempts uniform trials a disk, then skip); "
                       "free: its saturated limit (a disk is skipped only when no room is left).")
    @click.option("--attempts", type=Count(min=1, max=MAX_ATTEMPTS), default=10_000, show_default=True,
                  help="Trials per disk with --strategy trials (the paper does not state its number).")
    @click.option("--n", "n", type=Count(min=1), default=None,
                  help="Number of radii (default: from --coverage).")
    @click.option("--coverage", type=float, default=1.0, show_default=True,
                  help="sum(pi r^2) / (Lx Ly) of the radii when --n is not given.")
    @click.option("--dim", type=int, default=2, show_default=True,
                  help="Dimension: 2 (disks) or 3 (spheres, Lz = Ly, y and z periodic; the paper's "
                       "rule, --strategy trials and --method random only).")
    @seed_option
    @out_option(required=True, old_output=True, help="Packing file (HDF5) to write.")
    @click.option("--json", "as_json", is_flag=True,
                  help="Print one JSON object: the packing's physics, its kernel counters under "
                       "\"stats\".")
    @click.pass_context
    def pack_cmd(ctx, alpha, r_max, rs, aspect, boundary, fill, method, strategy, attempts, n,
                 coverage, dim, seed, out, as_json):
        """Pack Lévy-distributed disks (or spheres, --dim 3) and save them to an HDF5 file."""
        from ..geometry.packing import pack

        quiet = bool((ctx.obj or {}).get("quiet"))
        _refuse_ignored(ctx, strategy=strategy, fill=fill, n=n)
        p = pack(alpha, r_max, rs=rs, aspect=aspect, boundary=boundary, fill=fill, method=method,
                 n=n, coverage=coverage, seed=seed, strategy=strategy, attempts=attempts,
                 progress=not quiet, dim=dim)
        s = _save(p, out, as_json)
        if s is not None:
            rule = (f"trials, {attempts} attempts" if strategy == "trials" else strategy)
            target = "" if fill is None else f" (target {fill:g})"
            what = "disks" if dim == 2 else "spheres"
            click.echo(f"{out}: {s['placed']} {what} placed, {s['skipped']} skipped ({rule}), "
                       f"filling fraction {s['filling_fraction']:.4f}{target}, {s['seconds']:.2f} s, "
                       f"seed {s['seed']}")

    @cli.command("import")
    @click.argument("file", type=click.Path(dir_okay=False))
    @out_option(required=True, old_output=True, help="levyglass packing file (HDF5) to write.")
    @click.option("--lx", type=float, default=None, help="Box thickness (default: from the file).")
    @click.option("--ly", type=float, default=None, help="Box width, the periodic direction "
                  "(default: from the file).")
    @click.option("--boundary", type=LazyChoice(f"{_PACKING}:BOUNDARIES"), default=None,
                  help="The box's boundary (default: from the file, else slab).")
    @click.option("--format", "fmt", type=LazyChoice("levyglass.geometry.importing:FORMATS"), default=None,
                  help="The file's format (default: from the file's bytes).")
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON object (as pack --json).")
    def import_cmd(file, out, lx, ly, boundary, fmt, as_json):
        """Bring in a packing made by another tool: x, y, r columns of CSV, NPZ or HDF5.

        The disks are checked (finite, inside the box, no overlap) before OUTPUT is written
        as a levyglass packing.  CSV: a header line x,y,r (any order; other columns are
        ignored) and optional comments '# lx = 120', '# ly = 480', '# boundary = slab'.
        """
        from .._validation import check_not_input

        check_not_input(out, [file])
        from ..geometry.importing import import_packing

        p = import_packing(file, lx=lx, ly=ly, boundary=boundary, fmt=fmt)
        if _save(p, out, as_json) is not None:
            click.echo(f"{out}: {p.n} disks from {file}, {p.boundary} {p.lx:g} x {p.ly:g}, "
                       f"filling fraction {p.filling_fraction:.4f}")

    @plot.command("packing")
    @click.argument("file", type=click.Path(dir_okay=False))
    @out_option(required=True, old_output=True, help="Image file to write (png, pdf, svg).")
    @click.option("--orientation", type=click.Choice(["portrait", "landscape"]), default="portrait",
                  show_default=True,
                  help="portrait: x across, y up; landscape: y across, x up (a 1:4 slab on a slide).")
    @click.option("--size", type=(float, float), default=None, metavar="W H",
                  help="Figure size in inches [default: from the box's shape].")
    def plot_packing_cmd(file, out, orientation, size):
        """Draw the disks of a packing file with their periodic images and the box."""
        from .._validation import check_not_input

        check_not_input(out, [file])
        import matplotlib

        matplotlib.use("Agg")
        from ..geometry.packing import load_packing
        from ..plots import plot_packing, save_figure

        p = load_packing(file)
        if size is not None and not all(0.5 <= v <= 100 for v in size):
            raise ValueError(f"--size: width and height in inches in [0.5, 100], got {size[0]:g} {size[1]:g}")
        out = save_figure(plot_packing(p, ax=None, orientation=orientation, size=size), out)
        click.echo(str(out))
