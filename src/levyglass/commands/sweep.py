"""CLI for sweeps: ``levyglass sweep CONFIG.json --out DIR`` and ``levyglass status DIR``.

Why this module exists: a user-defined sweep (a JSON file listing task kinds and
parameter grids) must be runnable, resumable and inspectable from the shell, on this
machine or on a Dask cluster.  :func:`scheduler_options` is the click decorator for
``--scheduler`` and ``--workers``, shared with ``levyglass reproduce``.
"""

from __future__ import annotations

import functools
import json
import logging
from pathlib import Path

import click

__all__ = ["register", "scheduler_options"]

log = logging.getLogger(__name__)


class _TaskFailure(click.ClickException):
    exit_code = 2


def scheduler_options(f):
    """Add ``--scheduler tcp://HOST:PORT`` and ``--workers N`` to a click command.

    The command receives ``scheduler`` (str or None) and ``workers`` (int or None), to be
    passed on as ``run_sweep(..., scheduler=scheduler, n_workers=workers)``.
    """

    @click.option("--scheduler", metavar="tcp://HOST:PORT", default=None,
                  help="Run on the Dask cluster of this scheduler (started with `dask scheduler`); "
                       "default: a local cluster on this machine.")
    @click.option("--workers", type=click.IntRange(min=1), default=None,
                  help="Worker processes of the local cluster (default: one per core).")
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        return f(*args, **kwargs)

    return wrapper


def _read_config(path: Path) -> dict:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ValueError(f"{path}: cannot read the sweep configuration ({e.strerror or e})") from None
    try:
        cfg = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: a sweep configuration is a JSON object")
    return cfg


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
    @click.option("--out", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
                  help="Store directory (created; rerunning with the same configuration resumes).")
    @scheduler_options
    @click.option("--seed", type=click.IntRange(min=0), default=None,
                  help="Root seed (default: the config's \"seed\", else the store's, else fresh).")
    @click.pass_context
    def sweep_cmd(ctx, config, out, scheduler, workers, seed):
        """Run the sweep described by CONFIG (JSON) into the store --out DIR.

        CONFIG is {"seed": 1, "groups": [{"kind": "transmit", "grid": {"alpha": [0.5, 1]},
        "fixed": {"r_max": 20, "mfp": 1, "n_rays": 1000}, "samples": 4, "batches": 2}]};
        kinds: geometry, transmit, spread, toy.  Results go to DIR/tasks/*.nc, one file per
        task; `levyglass status DIR` shows what is done.
        """
        from ..experiments.sweep import SweepError, run_sweep
        from ..experiments.tasks import tasks_from_config

        cfg = _read_config(config)
        cfg_seed = cfg.pop("seed", None)
        if seed is None:
            seed = cfg_seed
        tasks = tasks_from_config(cfg)
        quiet = bool((ctx.obj or {}).get("quiet"))
        try:
            store = run_sweep(tasks, out, cfg, seed=seed, scheduler=scheduler, n_workers=workers,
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
