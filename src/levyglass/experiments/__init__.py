"""Experiments: presets for each figure and table, sweeps on Dask, and the results store."""
