"""The sweep's result table: one row per case, rewritten (atomically) at most every
FLUSH_INTERVAL seconds while cases finish and once more at the end, also of an interrupted or
failed sweep, so that it keeps every finished row (a killed client loses at most the last
interval's, which `--resume` runs again); `--resume` reads it back and skips the cases that
have a row in it (ResultTable.done). Rewriting on every row would cost the client a growing
Parquet write per case (the whole table each time) on the cores the workers need.

A case's key is a hash of its parameters, the experiment (stop time, step size, decimation) and
the GUIDs of the SSP's FMUs: rebuilt FMUs or another system give other keys."""
from __future__ import annotations

import glob
import hashlib
import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

from fmpy import read_model_description

from ..master import UserInputError
from ..master.result import output_lock
from ..ssp.model import System
from ..ssp.reader import read_ssp

if TYPE_CHECKING:   # pandas is imported by a sweep only, not at the command line's start-up
    import pandas as pd

KEY = "case"
# The columns every row has, before the parameters and the metrics.
STATUS, ERROR, WARNINGS, WALL, WORKER, ATTEMPTS = "status", "error", "warnings", "wall_time [s]", "worker", "attempts"
OK, FAILED = "ok", "failed"
# How the errors of cancelled tasks and lost connections began (case.one_line), which an
# earlier release recorded as failed cases.
INFRASTRUCTURE = ("FutureCancelledError:", "CancelledError:", "CommClosedError:")
FLUSH_INTERVAL = 5.0   # s between rewrites of the table while a sweep runs


def model_description(path: Path, what: str):
    """fmpy's model description of the FMU at `path`; UserInputError naming `what` (the
    component) for a file that is not a valid FMU, OSError for one that cannot be read.

    Parameters
    ----------
    path : Path
        The FMU.
    what : str
        The component, as the message names it.
    """
    try:
        return read_model_description(str(path))
    except OSError:
        raise  # a missing or unreadable file: the caller's one line
    except Exception as e:  # noqa: BLE001 - zipfile's, lxml's and fmpy's errors for a broken FMU
        raise UserInputError(f"{what} is not a valid FMU: {' '.join(str(e).split())}") from None


def identity(ssp: str | Path) -> tuple[System, dict[str, str], dict[str, dict[str, str]]]:
    """(the system, {component: FMU GUID}, {component: {variable name: FMI type}}) of an SSP
    archive or folder.

    Parameters
    ----------
    ssp : str or Path
        The SSP archive or folder.
    """
    with read_ssp(ssp) as loaded:
        descriptions = {c.name: model_description(loaded.fmu_path(c), f"component {c.name}: {c.source}")
                        for c in loaded.system.components}
        system = loaded.system
    return (system, {name: md.guid for name, md in descriptions.items()},
            {name: {v.name: v.type for v in md.modelVariables} for name, md in descriptions.items()})


def _canonical(value):
    """Numbers as floats, so that 2 and 2.0 are one case."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(value)


def case_key(parameters: dict, guids: dict[str, str], experiment: dict) -> str:
    """A case's key: 16 hex digits of the SHA-256 of its parameters, experiment and FMU GUIDs.

    Parameters
    ----------
    parameters : dict
        The case's {"Instance.variable": value} (2 and 2.0 give one key).
    guids : dict of str to str
        The GUID of each component's FMU.
    experiment : dict
        Stop time, step size (s) and decimation.
    """
    text = json.dumps({"parameters": {k: _canonical(v) for k, v in sorted(parameters.items())},
                       "experiment": {k: _canonical(v) for k, v in sorted(experiment.items())},
                       "guids": dict(sorted(guids.items()))}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class TableError(ValueError):
    """A result table that --resume cannot continue (truncated, empty, not a sweep's)."""


def _infrastructure(row: dict) -> bool:
    """A failed row that an earlier release recorded for a lost scheduler or a cancelled task:
    not the case's result."""
    return row.get(STATUS) != OK and str(row.get(ERROR, "")).startswith(INFRASTRUCTURE)


class ResultTable:
    """The rows of a sweep, kept in `path` (Parquet) and, with `csv`, beside it as CSV.

    The table is locked (master.result.output_lock) from here until `close`: a second writer
    of the same `path` is refused with BlockingIOError. Its temporary files left by a killed
    writer are removed (none of a live one can exist while the lock is held).

    Parameters
    ----------
    path : str or Path
        The Parquet table, in an existing folder.
    csv : bool
        Also write the table as CSV, <name>.csv beside it.
    resume : bool
        Continue an existing table (its rows are read back); False: an existing table is refused
        with FileExistsError.

    Raises
    ------
    BlockingIOError
        When another writer holds the table.
    TableError
        For an existing table that cannot be continued.
    """

    def __init__(self, path: str | Path, csv: bool = False, resume: bool = False):
        self.path = Path(path)
        self.csv = self.path.with_suffix(".csv") if csv else None
        if not self.path.resolve().parent.is_dir():
            raise FileNotFoundError(2, "no such folder", str(self.path.parent))
        if self.csv is not None and self.csv.resolve() == self.path.resolve():
            raise FileExistsError(17, "--csv writes <name>.csv beside the Parquet table, here the table itself: "
                                      "name the table .parquet", str(self.path))
        self._lock = output_lock(self.path, wait=False)
        self._lock.__enter__()
        try:
            for target in filter(None, (self.path, self.csv)):
                for stale in target.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
                    stale.unlink(missing_ok=True)
            self.rows: list[dict] = []
            self._dirty = False            # rows not yet in the file
            self._last_write = time.monotonic()
            if self.path.exists():
                if not resume:
                    raise FileExistsError(17, "the result table exists: continue it with --resume or remove it",
                                          str(self.path))
                self.rows = _read(self.path)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Release the table's lock (the rows stay readable in memory)."""
        if self._lock is not None:
            lock, self._lock = self._lock, None
            lock.__exit__(None, None, None)

    def __enter__(self) -> "ResultTable":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def done(self, retry_failed: bool = False) -> set[str]:
        """The keys of the finished cases that a resumed sweep skips: every row's but those of
        cancelled tasks and lost schedulers (and, with `retry_failed`, of every failed case).

        Parameters
        ----------
        retry_failed : bool
            Whether failed cases are run again (then they are not skipped).
        """
        return {row[KEY] for row in self.rows
                if not _infrastructure(row) and (row[STATUS] == OK or not retry_failed)}

    @property
    def keys(self) -> set[str]:
        """The key of every row."""
        return {row[KEY] for row in self.rows}

    def add(self, row: dict) -> None:
        """Record a finished case, in place of an earlier row of its key; the table is rewritten when
        FLUSH_INTERVAL s have passed since the last write (`flush` writes the rest).

        Parameters
        ----------
        row : dict
            The case's row: column name -> value, its key under KEY.
        """
        if row[KEY] in self.keys:
            self.rows = [r for r in self.rows if r[KEY] != row[KEY]]
        self.rows.append(row)
        self._dirty = True
        if time.monotonic() - self._last_write >= FLUSH_INTERVAL:
            self.flush()

    def flush(self) -> None:
        """Rewrite the table if it lacks rows."""
        if self._dirty:
            self._write()
            self._dirty = False
        self._last_write = time.monotonic()

    def frame(self) -> pd.DataFrame:
        """The rows as a pandas DataFrame."""
        import pandas as pd   # heavy: see the TYPE_CHECKING import
        return pd.DataFrame(self.rows)

    def _write(self) -> None:
        frame = self.frame()
        for target, write in ((self.path, lambda p: frame.to_parquet(p, index=False)),
                              (self.csv, lambda p: frame.to_csv(p, index=False))):
            if target is not None:
                partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
                write(partial)
                os.replace(partial, target)   # a reader never sees half a table


def _read(path: Path) -> list[dict]:
    """The rows of a sweep's table; TableError for a file that is not one."""
    import pandas as pd   # heavy: see the TYPE_CHECKING import
    try:
        frame = pd.read_parquet(path)
    except OSError:
        raise
    except Exception as e:  # noqa: BLE001 - pyarrow's errors for a truncated or foreign file
        raise TableError(f"{path}: not a readable Parquet table ({' '.join(str(e).split())}); "
                         f"move it away to start a new one") from None
    missing = [c for c in (KEY, STATUS) if c not in frame.columns]
    if missing:
        raise TableError(f"{path}: not a sweep's result table (no column {missing[0]!r}); "
                         f"move it away to start a new one")
    return frame.to_dict("records")
