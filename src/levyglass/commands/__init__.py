"""CLI commands, one module per part of levyglass; each has ``register(cli, plot)``."""

import json as _json
import sys as _sys


def emit_json(obj) -> None:
    """Print one JSON object on stdout (numpy scalars and arrays converted)."""
    from .._json import json_default_str

    _sys.stdout.write(_json.dumps(obj, default=json_default_str, sort_keys=True) + "\n")


def output_path(ctx, param, value):
    """click callback of every ``-o/--output``: the path must be writable, checked when
    the options are parsed, before any work (one line naming it otherwise)."""
    from .._validation import check_output_path

    if value is not None:
        check_output_path(value, "--" + param.name.replace("_", "-"))
    return value


def output_dir(ctx, param, value):
    """click callback of ``--out DIR``: the directory must exist or be creatable, writable."""
    from .._validation import check_output_path

    if value is not None:
        check_output_path(value, "--" + param.name.replace("_", "-"), directory=True)
    return value
