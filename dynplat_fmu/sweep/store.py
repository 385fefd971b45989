"""The sweep's result table: one row per case, rewritten (atomically) at most every
FLUSH_INTERVAL seconds while cases finish and once more at the end, also of an interrupted or
failed sweep, so that it keeps every finished row (a killed client loses at most the last
interval's, which `--resume` runs again); `--resume` reads it back and skips the cases whose key
is already in it. Rewriting on every row would cost the client a growing Parquet write per case
(the whole table each time) on the cores the workers need.

A case's key is a hash of its parameters, the experiment (stop time, step size, decimation) and
the GUIDs of the SSP's FMUs: rebuilt FMUs or another system give other keys."""
from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

from fmpy import read_model_description

from ..ssp.model import System
from ..ssp.reader import read_ssp

if TYPE_CHECKING:   # pandas is imported by a sweep only, not at the command line's start-up
    import pandas as pd

KEY = "case"
# The columns every row has, before the parameters and the metrics.
STATUS, ERROR, WARNINGS, WALL, WORKER, ATTEMPTS = "status", "error", "warnings", "wall_time [s]", "worker", "attempts"
OK, FAILED = "ok", "failed"
FLUSH_INTERVAL = 5.0   # s between rewrites of the table while a sweep runs


def identity(ssp: str | Path) -> tuple[System, dict[str, str], dict[str, set[str]]]:
    """(the system, {component: FMU GUID}, {component: its variable names}) of an SSP archive
    or folder."""
    with read_ssp(ssp) as loaded:
        descriptions = {c.name: read_model_description(str(loaded.fmu_path(c))) for c in loaded.system.components}
        system = loaded.system
    return (system, {name: md.guid for name, md in descriptions.items()},
            {name: {v.name for v in md.modelVariables} for name, md in descriptions.items()})


def _canonical(value):
    """Numbers as floats, so that 2 and 2.0 are one case."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(value)


def case_key(parameters: dict, guids: dict[str, str], experiment: dict) -> str:
    """A case's key: 16 hex digits of the SHA-256 of its parameters, experiment and FMU GUIDs."""
    text = json.dumps({"parameters": {k: _canonical(v) for k, v in sorted(parameters.items())},
                       "experiment": {k: _canonical(v) for k, v in sorted(experiment.items())},
                       "guids": dict(sorted(guids.items()))}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class ResultTable:
    """The rows of a sweep, kept in `path` (Parquet) and, with `csv`, beside it as CSV."""

    def __init__(self, path: str | Path, csv: bool = False, resume: bool = False):
        self.path = Path(path)
        self.csv = self.path.with_suffix(".csv") if csv else None
        if not self.path.resolve().parent.is_dir():
            raise FileNotFoundError(2, "no such folder", str(self.path.parent))
        self.rows: list[dict] = []
        self._written = 0              # rows in the file
        self._last_write = time.monotonic()
        if self.path.exists():
            if not resume:
                raise FileExistsError(17, "the result table exists: continue it with --resume or remove it",
                                      str(self.path))
            import pandas as pd   # heavy: see the TYPE_CHECKING import
            self.rows = pd.read_parquet(self.path).to_dict("records")
            self._written = len(self.rows)

    @property
    def keys(self) -> set[str]:
        return {row[KEY] for row in self.rows}

    def add(self, row: dict) -> None:
        """Record a finished case; the table is rewritten when FLUSH_INTERVAL s have passed since
        the last write (`flush` writes the rest)."""
        self.rows.append(row)
        if time.monotonic() - self._last_write >= FLUSH_INTERVAL:
            self.flush()

    def flush(self) -> None:
        """Rewrite the table if it lacks rows."""
        if len(self.rows) > self._written:
            self._write()
            self._written = len(self.rows)
        self._last_write = time.monotonic()

    def frame(self) -> pd.DataFrame:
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
