"""CLI commands, one module per part of levyglass; each has ``register(cli, plot)``."""

import json as _json
import sys as _sys


def emit_json(obj) -> None:
    """Print one JSON object on stdout (numpy scalars and arrays converted)."""
    import numpy as np

    def default(o):
        if isinstance(o, np.integer):
            return int(o)
        if isinstance(o, np.floating):
            return float(o)
        if isinstance(o, np.ndarray):
            return o.tolist()
        return str(o)

    _sys.stdout.write(_json.dumps(obj, default=default, sort_keys=True) + "\n")
