"""Sweeps of a system over parameter values on Dask, and operability maps of the sea scenario
(docs/sweep.md).

cases.py        grids, case tables, TOML sweep files
store.py        the result table (Parquet, CSV), the cases' keys for --resume
engine.py       one case (run_case), the cluster, the sweep
shared.py       the sweep's SSP sent to each worker once (a worker plugin)
operability.py  Hs x Tp maps, heatmaps, a scatter diagram's workability
"""
