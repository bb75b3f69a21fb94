"""CLI: ``levyglass collect STORE -o results.nc``, a results store in one netCDF file.

Why this module exists: a sweep's store holds one small file per task; to hand the results
to someone, or to open them in one line of xarray, they are collected into one netCDF4 file
with one group per task kind (``geometry``, ``transmit``, ``spread``, ...), each the
``xarray.Dataset`` that ``levyglass.open_store(STORE).results(kind)`` gives (tasks along
``task``, their parameters as coordinates, CF ``units``/``long_name``/``bounds``).  Read it
back with ``xarray.open_dataset("results.nc", group="transmit")`` or, every kind at once,
``xarray.open_datatree("results.nc")``.
"""

from __future__ import annotations

import click

from . import emit_json, output_path

__all__ = ["register"]


def register(cli, plot):
    @cli.command("collect")
    @click.argument("store", type=click.Path(file_okay=False))
    @click.option("-o", "--out", type=click.Path(dir_okay=False), callback=output_path, required=True,
                  help="The netCDF file to write (one group per task kind).")
    @click.option("--merge", type=click.Choice(["batch", "sample"]), default=None,
                  help="Sum the batches of each packing sample (batch) or all samples and batches "
                       "(sample) of each parameter set; default: one entry per task.")
    @click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
    def collect_cmd(store, out, merge, as_json):
        """Write every finished result of the results STORE into one netCDF file.

        STORE is a store directory (made by `levyglass sweep` or `levyglass reproduce`), or a
        directory holding exactly one (such as reproduce's OUT/store).  Each task kind is one
        group: xarray.open_dataset(OUT, group="transmit").
        """
        from ..experiments.store import open_store

        import xarray as xr

        st = open_store(store)
        path = st.collect(out, merge=merge)
        with xr.open_datatree(path, engine="h5netcdf") as tree:
            kinds = {k: int(node.sizes.get("task", 0)) for k, node in tree.children.items()}
        if as_json:
            emit_json({"store": str(st.path), "file": str(path), "merge": merge, "entries": kinds})
        else:
            what = ", ".join(f"{k} {n}" for k, n in kinds.items())
            per = "tasks" if merge is None else f"entries (merge={merge})"
            click.echo(f"wrote {path}: one group per kind, {per}: {what}")
