"""Running a sweep's cases on Dask: `run_case` (case.py) is one case, a full co-simulation with
the product's master; `run_sweep` runs the cases on a `distributed` cluster and records each row
as it finishes.

pythonfmu embeds one Python interpreter per process, so a worker runs one case at a time:
processes with one thread each. The SSP reaches each worker once, as bytes in a worker plugin
(shared.py; no shared file system is assumed), and a task names only the plugin. A worker keeps
the FMU instances of its last case and runs the next case on them after fmi2Reset
(fmu/host.py's "Reuse"; the results are those of fresh instances bit for bit), so a case after
the first skips loading and instantiating. At most two cases per worker thread are submitted at
once. A worker that dies (SIGSEGV, killed) is replaced by its nanny; its case is
submitted once more and, if that worker dies too, recorded as failed. A task the cluster
cancelled is no result: submitted once more, else left without a row; a lost scheduler ends the
sweep (SweepIncomplete) with every finished row kept. On the embedded cluster
the scheduler retries nothing itself (allowed-failures 0) and hands a worker one case at a time
(worker-saturation 1.0), so a death involves only the case that was running, and the workers do
not profile themselves; an external scheduler's own settings apply on top.
"""
from __future__ import annotations

import io
import logging
import os
import sys
import time
import zipfile
from collections import deque
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..api import Result
from ..master import whole_steps
from ..master.values import checked_value
from ..ssp.model import System
from .case import SERIES, one_line, run_case
from .store import ATTEMPTS, ERROR, FAILED, KEY, OK, STATUS, ResultTable, case_key, identity

if TYPE_CHECKING:   # distributed is imported by a sweep only, not at the command line's start-up
    from distributed import Client

RETRIES = 1              # resubmissions of a case whose worker died
IN_FLIGHT_PER_THREAD = 2
# A Future's cancellation reason when the client lost its scheduler (distributed.Client._reconnect).
CONNECTION_LOST = "scheduler-connection-lost"


class SweepIncomplete(Exception):
    """The cluster, not a case, ended the sweep: the scheduler was lost or tasks were cancelled.
    The table holds every case that finished; `--resume` runs the others."""


def _run_shared(plugin: str, parameters: dict, stop_time: float | None, **options) -> dict:
    """run_case on the worker's copy of the SSP that the worker plugin `plugin` unpacked."""
    from distributed import get_worker
    return run_case(get_worker().plugins[plugin].folder, parameters, stop_time, **options)


@contextmanager
def _quiet(name: str):
    """The logger `name` silent for the block."""
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(level)


@contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None):
    """A Client of an existing scheduler (`scheduler` address) or of an embedded LocalCluster
    of `workers` processes (default: one per core) with one thread each.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core).
    scheduler : str, optional
        The address of an existing Dask scheduler; None: an embedded LocalCluster.

    Yields
    ------
    distributed.Client
        The client, closed (with its embedded cluster) on leaving.
    """
    import dask   # heavy: imported by a sweep only, not at the command line's start-up
    from distributed import Client, LocalCluster
    if scheduler is not None:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            # A lost scheduler: closing cancels the client's reconnection, which distributed logs
            # with a traceback after the sweep's own one line.
            with nullcontext() if client.status == "running" else _quiet("distributed.client"):
                client.close()
        return
    # The workers' statistical profiler samples the running case's stack every 10 ms: CPU (and
    # the GIL) the case would use, for a dashboard nobody looks at here.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.profile.enabled": False}):
        local = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                             dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with Client(local) as client:
            yield client
    finally:
        local.close()


@dataclass
class SweepReport:
    """What a sweep did: counts of cases, wall time (s), workers.

    Parameters
    ----------
    cases : int
        Cases of the sweep (a repeated case counts once).
    skipped : int
        Cases already in the table, not run.
    ok, failed : int
        Cases run that succeeded, that failed.
    retried : int
        Runs submitted again after their worker died (a case may count more than once).
    wall_time : float
        The sweep's wall time, s.
    workers : int
        Workers of the cluster.
    table : Path
        The result table written.
    """
    cases: int
    skipped: int
    ok: int
    failed: int
    retried: int
    wall_time: float
    workers: int
    table: Path
    keys: list[str]          # the keys of the sweep's cases, in their order

    def line(self) -> str:
        """The report as one line: cases, outcomes, wall time, workers, rate and the table written."""
        ran = self.ok + self.failed
        rate = f", {ran / self.wall_time * 3600:.3g} cases/h" if ran and self.wall_time > 0 else ""
        workers = f"{self.workers} worker" + ("s" if self.workers != 1 else "")
        return (f"{self.cases} cases: {self.ok} ok, {self.failed} failed, {self.retried} retried after a worker "
                f"died, {self.skipped} already in the table; {self.wall_time:.3g} s on {workers}{rate}; "
                f"wrote {self.table}")


def _progress(total: int, enabled: bool | None):
    """tqdm's bar with ETA on stderr; None: only when stderr is a terminal."""
    from tqdm import tqdm
    return tqdm(total=total, unit="case", file=sys.stderr, disable=None if enabled is None else not enabled,
                dynamic_ncols=True)


def _archive_bytes(ssp: Path) -> bytes:
    """The archive's bytes; a folder is packed as one (SystemStructure.ssd at its root)."""
    if ssp.is_file():
        return ssp.read_bytes()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for file in sorted(p for p in ssp.rglob("*") if p.is_file()):
            z.write(file, file.relative_to(ssp).as_posix())
    return buffer.getvalue()


def check_parameters(cases: list[dict], variables: dict[str, dict[str, str]]) -> None:
    """ValueError naming the first parameter the system does not have, or the first value its
    variable's type refuses (an Integer with a fraction or beyond 32 bits, a text for a Real):
    refused before any case runs, rather than rounded in each.

    Parameters
    ----------
    cases : list of dict
        The cases, {"Instance.variable": value} each.
    variables : dict of str to dict of str to str
        Per instance, its variables' FMI types by name.

    Raises
    ------
    ValueError
        Naming the parameter or the value.
    """
    for name in dict.fromkeys(n for case in cases for n in case):
        instance, _, variable = name.partition(".")
        if instance not in variables:
            raise ValueError(f"the system has no component {instance!r} (parameter {name}); "
                             f"components: {', '.join(variables)}")
        if variable not in variables[instance]:
            raise ValueError(f"{instance} has no variable {variable!r}")
    for case in cases:
        for name, value in case.items():
            instance, _, variable = name.partition(".")
            checked_value(name, variables[instance][variable], value)


def prepare(ssp: str | Path, cases: list[dict], stop_time: float | None = None,
            step_size: float | None = None) -> tuple[System, dict[str, str]]:
    """(the system, its FMUs' GUIDs) once the cases' parameters and the time grid are checked:
    ValueError for a parameter the system lacks, UserInputError for a stop time that is not a
    whole number of steps.

    Parameters
    ----------
    ssp : str or Path
        The SSP archive or folder.
    cases : list of dict
        The cases, {"Instance.variable": value} each.
    stop_time, step_size : float, optional
        s, None for the SSP's.
    """
    system, guids, variables = identity(ssp)
    check_parameters(cases, variables)
    step = system.step_size if step_size is None else step_size
    whole_steps((system.stop_time if stop_time is None else stop_time) - system.start_time, step, "stop time",
                system.start_time)
    return system, guids


def run_sweep(client: Client, ssp: str | Path, cases: list[dict], table: ResultTable, *,
              stop_time: float | None = None, step_size: float | None = None, decimation: int = 1,
              fail_on_alarm: bool = False, series_dir: str | Path | None = None, series_decimation: int = 10,
              progress: bool | None = None, retry_failed: bool = False,
              statistics: Callable[[Result], dict] | None = None) -> SweepReport:
    """Run every case not yet in `table` on the client's cluster, adding each row as it finishes.

    A task cancelled or lost with its connection is no result: it is submitted once more (the
    attempts of a case whose worker died), else left without a row.

    Parameters
    ----------
    client : distributed.Client
        The cluster's client (see `cluster`); its workers need this package installed.
    ssp : str or Path
        The SSP archive or folder every case runs.
    cases : list of dict
        [{"Instance.variable": value}].
    table : ResultTable
        Where the rows go; cases it holds a row of are skipped (ResultTable.done).
    stop_time, step_size : float, optional
        s, None for the SSP's.
    decimation : int
        See `run_case`.
    fail_on_alarm : bool
        A case whose run summary warns is recorded as failed.
    series_dir : str or Path, optional
        Save each case's time series, every `series_decimation`-th recorded row, as
        <series_dir>/<case key>.csv.
    series_decimation : int
        See `series_dir`.
    progress : bool, optional
        The terminal bar with ETA (None: when stderr is a terminal).
    retry_failed : bool
        Run the cases whose row in `table` is failed again (their new row replaces it).
    statistics : callable, optional
        More columns per case from its result (see `run_case`).

    Returns
    -------
    SweepReport
        What the sweep did.

    Raises
    ------
    ValueError
        For a parameter the system lacks.
    SweepIncomplete
        After the table is flushed, when the client lost its scheduler or a case was left so.
    """
    from concurrent.futures import CancelledError
    from distributed import KilledWorker, as_completed   # heavy: imported by a sweep only
    from distributed.comm.core import CommClosedError
    from .shared import SharedSSP   # imports distributed too

    started = time.perf_counter()
    ssp = Path(ssp)
    system, guids = prepare(ssp, cases, stop_time, step_size)
    experiment = {"stop_time": system.stop_time if stop_time is None else stop_time,
                  "step_size": system.step_size if step_size is None else step_size, "decimation": decimation}
    keyed = dict((case_key(case, guids, experiment), case) for case in cases)   # a repeated case runs once
    done_before = table.done(retry_failed)
    pending = deque((key, case) for key, case in keyed.items() if key not in done_before)
    if series_dir is not None:
        Path(series_dir).mkdir(parents=True, exist_ok=True)
    shared = SharedSSP(_archive_bytes(ssp)) if pending else None
    if shared is not None:
        client.register_plugin(shared, name=shared.name)
    attempts: dict[str, int] = {}
    unfinished: list[str] = []   # cases whose tasks were cancelled twice: no row
    lost = None                  # why the scheduler is gone
    in_flight: dict = {}
    finished = as_completed()
    limit = IN_FLIGHT_PER_THREAD * max(1, sum(client.nthreads().values()))

    def submit(key: str, case: dict) -> None:
        attempts[key] = attempts.get(key, 0) + 1
        future = client.submit(_run_shared, shared.name, case, stop_time, step_size=step_size, decimation=decimation,
                               series_decimation=series_decimation if series_dir is not None else None,
                               fail_on_alarm=fail_on_alarm, statistics=statistics,
                               key=f"dynplat-case-{key}-{attempts[key]}", pure=False)
        in_flight[future] = (key, case)
        finished.add(future)

    def top_up() -> None:
        while pending and len(in_flight) < limit:
            submit(*pending.popleft())

    skipped = len(keyed) - len(pending)
    bar = _progress(len(pending), progress)
    ok = failed = retried = 0
    try:
        top_up()
        for future in finished:
            key, case = in_flight.pop(future)
            try:
                row = future.result()
            except KilledWorker as e:
                if attempts[key] <= RETRIES:
                    retried += 1
                    submit(key, case)
                    continue
                row = {**case, STATUS: FAILED, ERROR: f"the worker died running it, {attempts[key]} times ({e})"}
            except (CancelledError, CommClosedError) as e:   # the cluster's doing, not the case's
                if getattr(e, "reason", None) == CONNECTION_LOST or client.status != "running":
                    lost = getattr(e, "reason", None) or type(e).__name__
                    break
                if attempts[key] <= RETRIES:   # not counted as retried: no worker died
                    submit(key, case)
                else:
                    unfinished.append(key)
                continue
            except Exception as e:  # noqa: BLE001 - e.g. a worker without this package: the case's row
                row = {**case, STATUS: FAILED, ERROR: one_line(e)}
            series = row.pop(SERIES, None)
            if series is not None:
                (Path(series_dir) / f"{key}.csv").write_text(series)
            table.add({KEY: key, **row, ATTEMPTS: attempts[key]})
            ok, failed = ok + (row[STATUS] == OK), failed + (row[STATUS] != OK)
            if failed:
                bar.set_postfix(failed=failed, refresh=False)
            bar.update()
            top_up()
    finally:
        bar.close()
        table.flush()
        if lost is None and client.status == "running":   # else the futures are cancelled already
            for future in in_flight:
                future.cancel()
            if shared is not None:
                client.unregister_worker_plugin(shared.name)
    if lost is not None or unfinished:
        why = (f"lost the Dask scheduler {client.scheduler.address} ({lost})" if lost is not None
               else "tasks were cancelled on the cluster")
        raise SweepIncomplete(f"{why}: {len(keyed) - skipped - ok - failed} of {len(keyed)} cases have no "
                              f"row; {table.path} keeps the {ok + failed} that finished now and {skipped} from before; "
                              f"run the sweep again with --resume for the rest")
    return SweepReport(len(keyed), skipped, ok, failed, retried,
                       time.perf_counter() - started, len(client.nthreads()), table.path, list(keyed))
