"""One case of a sweep: `run_case`, a full co-simulation with the product's master summarised as
one row of the result table, and the temporary folders of cases and workers (`own_folder`),
which a killed process leaves behind for the next to remove (`remove_stale`).

A case never raises for what goes wrong in it: its row says "failed" and why.
"""
from __future__ import annotations

import glob
import math
import os
import shutil
import socket
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path
from typing import Callable

from ..api import Result, simulate
from ..fmu import host
from ..master.extraction import process_gone
from .store import ERROR, FAILED, OK, STATUS, WALL, WARNINGS, WORKER

SERIES = "series"        # the row's decimated time series (CSV text), written to the series folder
CASE_PREFIX = "dynplat_case_"   # a case's temporary folder, <prefix><pid>_...


def one_line(error: BaseException) -> str:
    """An error as one line, "<type>: <message>" with its whitespace runs collapsed (a row's error).

    Parameters
    ----------
    error : BaseException
        The error.
    """
    return f"{type(error).__name__}: {' '.join(str(error).split())}"


_swept: set[str] = set()   # the prefixes whose leftovers this process has removed


def remove_stale(prefix: str) -> None:
    """Remove the temporary folders <prefix><pid>_... whose process is gone (a worker or client
    killed before its clean-up): they are of no use to anyone.

    Parameters
    ----------
    prefix : str
        The folders' name prefix in the temporary folder.
    """
    for stale in Path(tempfile.gettempdir()).glob(f"{glob.escape(prefix)}*_*"):
        pid = stale.name[len(prefix):].partition("_")[0]
        if pid.isdigit() and process_gone(int(pid)):
            shutil.rmtree(stale, ignore_errors=True)


def own_folder(prefix: str) -> Path:
    """A new temporary folder <prefix><pid>_<random> of this process; the first for a prefix
    removes the stale ones first (remove_stale).

    Parameters
    ----------
    prefix : str
        The folder's name prefix.

    Returns
    -------
    Path
        The new folder.
    """
    if prefix not in _swept:
        _swept.add(prefix)
        remove_stale(prefix)
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}_"))


def _ssp_file(ssp: bytes | str | Path, folder: str) -> Path:
    if isinstance(ssp, bytes):
        path = Path(folder) / "system.ssp"
        path.write_bytes(ssp)
        return path
    return Path(ssp)


def run_case(ssp: bytes | str | Path, parameters: dict, stop_time: float | None = None, *,
             step_size: float | None = None, decimation: int = 1, series_decimation: int | None = None,
             fail_on_alarm: bool = False, reuse_instances: bool = True,
             statistics: Callable[[Result], dict] | None = None) -> dict:
    """One case: the SSP run with `parameters` as overrides, summarised; never raises for the case.

    Parameters
    ----------
    ssp : bytes or str or Path
        The SSP archive's bytes, or the path of an archive or folder.
    parameters : dict
        {"Instance.variable": value}.
    stop_time, step_size : float, optional
        s, None for the SSP's.
    decimation : int
        Record every n-th step for the metrics (1: every step; `dynplat simulate` records every 2 ms).
    series_decimation : int, optional
        Also return every n-th recorded row of the result as CSV text (key "series").
    fail_on_alarm : bool
        A run whose summary warns (end stops, saturation, ...) is a failed case.
    reuse_instances : bool
        Run on the instances an earlier case in this process left (fmi2Reset) and
        leave these for the next (fmu/host.py's "Reuse"); False: fresh instances, freed after.
    statistics : callable, optional
        More columns from the result in memory (the operability preset's spectral
        moments, operability.record_moments); a module-level function, as it travels to the workers.

    Returns
    -------
    dict
        The row: the parameters, status ("ok" or "failed"), error, warnings, every generic metric of
        the run summary as "<name> [<unit>]", wall time (s) and worker (host:pid).
    """
    started = time.perf_counter()
    row = {**parameters, STATUS: OK, ERROR: "", WARNINGS: ""}
    folder = own_folder(CASE_PREFIX)
    try:
        try:
            path = _ssp_file(ssp, folder)
            # the metrics come from the result in memory; a file only for the series
            output = Path(folder) / "result.csv" if series_decimation else None
            with host.reusing_instances() if reuse_instances else nullcontext():
                result = simulate(path, output_file=output, stop_time=stop_time, step_size=step_size,
                                  parameters=dict(parameters), decimation=decimation)
            summary = result.summary
            metrics = {f"{c.name} [{c.unit}]": c.value for c in result.metrics}
            if statistics is not None:
                metrics.update(statistics(result))
            row.update(metrics)
            row[WARNINGS] = "; ".join(summary.warnings)
            diverged = [name for name, value in metrics.items() if not math.isfinite(value)]
            if diverged:
                row[STATUS], row[ERROR] = FAILED, f"diverged: {diverged[0]} is {metrics[diverged[0]]}"
            elif fail_on_alarm and summary.warnings:
                row[STATUS], row[ERROR] = FAILED, f"alarm: {summary.warnings[0]}"
            if series_decimation:
                lines = output.read_text().splitlines(keepends=True)
                row[SERIES] = "".join(lines[:1] + lines[1::series_decimation])
        except Exception as e:  # noqa: BLE001 - any failure of the case is the case's row, not the sweep's end
            row[STATUS], row[ERROR] = FAILED, one_line(e)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    row[WALL] = time.perf_counter() - started
    row[WORKER] = f"{socket.gethostname()}:{os.getpid()}"
    return row
