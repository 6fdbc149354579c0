"""Sweeps: the variants of a scenario, run in a process pool or on a Dask cluster."""
