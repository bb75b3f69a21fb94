"""CLI commands, one module per command, named after it (with its `plot` subcommand and its
siblings: `sweep` and `status`, `reproduce` and `presets`); each has ``register(cli, plot)``."""

import json as _json
import logging as _logging
import sys as _sys

_log = _logging.getLogger(__name__)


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
        p = check_output_path(value, _flag(param))
        if p.is_file():
            # say so once the command has replaced it (a new file: another inode)
            import os

            flag, ino = _flag(param), os.stat(p).st_ino

            def _note():
                try:
                    if os.stat(p).st_ino != ino:
                        _sys.stderr.write(f"levyglass: {flag} {p}: replaced the file that was there\n")
                except OSError:
                    pass

            ctx.call_on_close(_note)
    return value


def output_dir(ctx, param, value):
    """click callback of ``-o/--out DIR``: the directory must exist or be creatable, writable."""
    from .._validation import check_output_path

    if value is not None:
        check_output_path(value, _flag(param), directory=True)
    return value


def load_packing_argument(path):
    """The packing file a transport command is given (``PACKING``)."""
    from ..geometry.packing import load_packing

    return load_packing(path)


def dimension_fields(packing) -> dict:
    """The ``--json`` keys every transport command gives of its packing: ``n_disks`` (an
    integer: its disks, or spheres in 3D), and ``dim`` and ``lz`` when it is 3D."""
    out = {"n_disks": int(packing.n)}
    if packing.dim == 3:
        out.update(dim=3, lz=packing.lz)
    return out


def write_result(ds, output):
    """Write ``ds`` as netCDF atomically (temporary file, fsync, rename); a failed write
    (full disk, ...) is one line naming the file and leaves nothing behind."""
    if output:
        from .._files import atomic_path, os_reason

        try:
            with atomic_path(output) as tmp:
                ds.to_netcdf(tmp, engine="h5netcdf")
        except OSError as e:
            raise ValueError(f"{output}: cannot write the result ({os_reason(e)})") from None
        _log.info("wrote %s", output)
