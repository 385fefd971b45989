"""Sweeps of a system over parameter values on Dask, and operability maps of the sea scenario
(docs/sweep.md).

cases.py        grids, case tables, TOML sweep files
store.py        the result table (Parquet, CSV), the cases' keys for --resume
case.py         one case (run_case) and the temporary folders of cases and workers
engine.py       the cluster, the sweep
shared.py       the sweep's SSP sent to each worker once (a worker plugin)
run.py          a sweep's scheduler and run, as `dynplat sweep` starts them
operability.py  the Hs x Tp preset and each case's record moments
cells.py        the per-cell statistics against the criteria, heatmaps
statistics.py   short-term statistics from spectral moments (MPM, exceedance, band moments)
scatter.py      a scatter diagram and its workability on a map
windows.py      weather windows from a hindcast
map.py          an operability run: its options checked, the cases, the products written
"""
