"""CLI for sweeps: ``levyglass sweep CONFIG.json -o DIR`` and ``levyglass status DIR``.

Why this module exists: a user-defined sweep (a JSON file listing task kinds and
parameter grids) must be runnable, resumable and inspectable from the shell, on this
machine or on a Dask cluster.  :func:`scheduler_options` is the click decorator for
``--scheduler`` and ``--workers`` (Dask worker processes), shared with ``levyglass reproduce``.
"""

from __future__ import annotations

import functools
import json
import logging
from pathlib import Path

import click

from .options import MAX_PARALLEL, Count, out_option, seed_option

__all__ = ["register", "scheduler_options"]

log = logging.getLogger(__name__)


class _TaskFailure(click.ClickException):
    exit_code = 2


def scheduler_options(f):
    """Add ``--scheduler``, ``--tls-ca-file``, ``--tls-cert``, ``--tls-key`` and
    ``--workers N`` to a click command.

    The command receives ``scheduler`` (str or None), ``security`` (a
    ``distributed.security.Security`` or None, checked here) and ``workers`` (int or
    None), to be passed on as ``run_sweep(..., scheduler=scheduler, security=security,
    n_workers=workers)``.
    """

    @click.option("--scheduler", metavar="tls://HOST:PORT", default=None,
                  help="Run on the Dask cluster of this scheduler (started with `dask scheduler`; "
                       "tls:// with the --tls-* files, or tcp:// through an SSH tunnel, see the "
                       "README); default: a local cluster on this machine.")
    @click.option("--tls-ca-file", type=click.Path(dir_okay=False), default=None,
                  help="TLS: the certificate authority that signed the scheduler's certificate.")
    @click.option("--tls-cert", type=click.Path(dir_okay=False), default=None,
                  help="TLS: this client's certificate (PEM).")
    @click.option("--tls-key", type=click.Path(dir_okay=False), default=None,
                  help="TLS: this client's private key (PEM).")
    @click.option("--workers", type=Count(min=1, max=MAX_PARALLEL), default=None,
                  help="Dask worker processes of the local cluster (default: one per core).")
    @functools.wraps(f)
    def wrapper(*args, tls_ca_file, tls_cert, tls_key, **kwargs):
        from ..experiments.sweep import _check_address, make_security

        scheduler = kwargs.get("scheduler")
        try:
            if scheduler is not None:
                _check_address(scheduler)
                if kwargs.get("workers") is not None:
                    raise ValueError("--workers sizes the local cluster; a --scheduler's cluster "
                                     "has its own workers")
            security = make_security(scheduler, ca_file=tls_ca_file, cert=tls_cert, key=tls_key)
        except ValueError as e:
            raise click.UsageError(str(e)) from None
        return f(*args, security=security, **kwargs)

    return wrapper


#: A sweep configuration is a few kilobytes of JSON; anything this large is not one.
_MAX_CONFIG_BYTES = 10_000_000


def _read_config(path: Path) -> dict:
    """The sweep configuration in ``path``: a JSON object in UTF-8 text.  A file that is
    missing, not text (a packing, an image), not JSON or not an object is refused with a
    ``ValueError`` naming it."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > _MAX_CONFIG_BYTES:
            raise ValueError(f"{path}: not a sweep configuration ({size} bytes; a configuration "
                             "is a small JSON file)")
        raw = path.read_bytes()
    except OSError as e:
        raise ValueError(f"{path}: cannot read the sweep configuration ({e.strerror or e})") from None
    if b"\x00" in raw:
        raise ValueError(f"{path}: not a sweep configuration (a binary file, not JSON text)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a sweep configuration (not UTF-8 text: byte {e.start})") from None
    try:
        cfg = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    except RecursionError:
        raise ValueError(f"{path}: not a sweep configuration (JSON nested too deeply)") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: a sweep configuration is a JSON object, got {type(cfg).__name__}")
    return cfg


def _config_tasks(path: Path, cfg: dict):
    """The tasks of ``cfg``; a wrongly shaped configuration is refused naming the file."""
    from ..experiments.tasks import tasks_from_config

    try:
        return tasks_from_config(cfg)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def _status_lines(st: dict) -> list[str]:
    lines = [f"{st['path']}: {st['done']} of {st['total']} tasks done, {st['left']} left "
             f"(root seed {st['seed']}, config {st['config_hash'][:12]})"]
    for kind, k in st["kinds"].items():
        lines.append(f"  {kind:<10} {k['done']:>8} done {k['left']:>8} left {k['total']:>8} total")
    return lines


def register(cli, plot) -> None:
    """Add ``sweep`` and ``status`` to the ``levyglass`` command group."""

    @cli.command("sweep")
    @click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
    @out_option(required=True, directory=True,
                help="Store directory (created; rerunning with the same configuration resumes).")
    @scheduler_options
    @seed_option(help="Root seed (>= 0; default: the config's \"seed\", else the store's, else fresh).")
    @click.pass_context
    def sweep_cmd(ctx, config, out, scheduler, workers, seed, security):
        """Run the sweep described by CONFIG (JSON) into the store -o/--out DIR.

        CONFIG is {"seed": 1, "groups": [{"kind": "transmit", "grid": {"alpha": [0.5, 1]},
        "fixed": {"r_max": 20, "mfp": 1, "n_rays": 1000}, "samples": 4, "batches": 2}]};
        kinds: geometry, transmit, spread.  Results go to DIR/tasks/*.nc, one file per
        task; `levyglass status DIR` shows what is done.
        """
        from ..experiments.sweep import SweepError, run_sweep
        cfg = _read_config(config)
        cfg_seed = cfg.pop("seed", None)
        if cfg_seed is not None:
            from .._validation import check_int

            try:
                cfg_seed = check_int("seed", cfg_seed, lo=0)
            except ValueError as e:
                raise ValueError(f"{config}: {e}") from None
        if seed is None:
            seed = cfg_seed
        tasks = _config_tasks(config, cfg)
        quiet = bool((ctx.obj or {}).get("quiet"))
        try:
            store = run_sweep(tasks, out, cfg, seed=seed, scheduler=scheduler, security=security,
                              n_workers=workers,
                              progress=not quiet)
        except SweepError as e:
            raise _TaskFailure(str(e)) from None
        if not quiet:
            for line in _status_lines(store.status()):
                click.echo(line, err=True)

    @cli.command("status")
    @click.argument("directory", type=click.Path(file_okay=False, path_type=Path))
    @click.option("--json", "as_json", is_flag=True, help="Print the status as one JSON object.")
    def status_cmd(directory, as_json):
        """Show what is done and what is left in the sweep store DIRECTORY, per task kind."""
        from ..experiments.store import Store
        from . import emit_json

        st = Store.load(directory).status()
        if as_json:
            emit_json(st)
        else:
            for line in _status_lines(st):
                click.echo(line)
