"""The ``levyglass`` command line.

Why this module exists: it is the thin shell around the API.  It owns logging, the
``-q/-v`` flags and error reporting: a bad argument or a refused file prints one line
``levyglass: error: ...`` on stderr and exits with status 2, never a traceback, in the
CLI's words (``--rays``, not the API's ``n_rays``: :mod:`levyglass.commands.options`).
The commands themselves live in :mod:`levyglass.commands`, one module per command (named
after it), each with a ``register(cli, plot)`` function.
"""

from __future__ import annotations

import importlib
import logging
import sys

import click

from .commands.options import Group

__all__ = ["cli", "main"]

_COMMAND_MODULES = (
    "levyglass.commands.pack",
    "levyglass.commands.geometry",
    "levyglass.commands.transmit",
    "levyglass.commands.spread",
    "levyglass.commands.steps",
    "levyglass.commands.trajectory",
    "levyglass.commands.section",
    "levyglass.commands.render",
    "levyglass.commands.sweep",
    "levyglass.commands.reproduce",
    "levyglass.commands.collect",
    "levyglass.commands.annealed",
)


@click.group(cls=Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="More logging (-vv for debug).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors; no progress bars.")
@click.version_option(package_name="levyglass")
@click.pass_context
def cli(ctx, verbose, quiet):
    """levyglass: light transport in 2d Lévy glasses (packings, rays, fits, the paper's study)."""
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    ctx.ensure_object(dict)
    ctx.obj["quiet"] = quiet
    import warnings

    def _one_line(message, category, filename, lineno, file=None, line=None):
        # a warning is one line on stderr, as errors are (no source line, no path)
        sys.stderr.write(f"levyglass: warning: {message}\n")

    warnings.showwarning = _one_line
    ctx.obj["verbose"] = verbose
    from ._jitcache import announce_compiles

    announce_compiles()  # one line on stderr if a kernel must be compiled (cold cache)


@cli.group()
def plot():
    """Draw packings, trajectories and analysis curves to image files."""


for _m in _COMMAND_MODULES:
    importlib.import_module(_m).register(cli, plot)


def main(argv=None) -> int:
    """Entry point: run the CLI, turning every expected error into one line + exit 2."""
    try:
        rv = cli.main(args=argv, prog_name="levyglass", standalone_mode=False)
    except click.exceptions.Exit as e:
        return int(e.exit_code)
    except click.exceptions.Abort:
        click.echo("levyglass: aborted", err=True)
        return 130
    except click.ClickException as e:
        msg = e.format_message().replace("\n", " ")
        click.echo(f"levyglass: error: {msg}", err=True)
        return 2
    except ValueError as e:
        msg = str(e).replace("\n", " ")
        click.echo(f"levyglass: error: {msg}", err=True)
        return 2
    except OSError as e:  # a file that cannot be read or written, a full disk, ...
        what = e.filename if getattr(e, "filename", None) else None
        reason = e.strerror or str(e).splitlines()[0] if str(e) else type(e).__name__
        msg = f"{what}: {reason}" if what else str(reason)
        click.echo(f"levyglass: error: {msg}".replace("\n", " "), err=True)
        return 2
    except RuntimeError as e:  # a sweep whose tasks failed: the rest are stored
        from .experiments.sweep import SweepError

        if not isinstance(e, SweepError):
            raise
        msg = str(e).replace("\n", " ")
        click.echo(f"levyglass: error: {msg}", err=True)
        return 1
    except KeyboardInterrupt:
        click.echo("levyglass: interrupted", err=True)
        return 130
    return int(rv) if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
