"""CLI commands, one module per part of levyglass; each has ``register(cli, plot)``."""

import json as _json
import sys as _sys


def emit_json(obj) -> None:
    """Print one JSON object on stdout (numpy scalars and arrays converted)."""
    from .._json import json_default_str

    _sys.stdout.write(_json.dumps(obj, default=json_default_str, sort_keys=True) + "\n")


def _flag(param) -> str:
    """The long flag the user knows an option by (``--out``)."""
    return next((o for o in param.opts if o.startswith("--")), "--" + param.name.replace("_", "-"))


def output_path(ctx, param, value):
    """click callback of every ``-o/--out FILE``: the path must be writable, checked when
    the options are parsed, before any work (one line naming it otherwise)."""
    from .._validation import check_output_path

    if value is not None:
        check_output_path(value, _flag(param))
    return value


def output_dir(ctx, param, value):
    """click callback of ``-o/--out DIR``: the directory must exist or be creatable, writable."""
    from .._validation import check_output_path

    if value is not None:
        check_output_path(value, _flag(param), directory=True)
    return value
