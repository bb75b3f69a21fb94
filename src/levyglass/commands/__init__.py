"""CLI commands, one module per part of levyglass; each has ``register(cli, plot)``."""

import json as _json
import sys as _sys


def emit_json(obj) -> None:
    """Print one JSON object on stdout (numpy scalars and arrays converted)."""
    from .._json import json_default_str

    _sys.stdout.write(_json.dumps(obj, default=json_default_str, sort_keys=True) + "\n")
