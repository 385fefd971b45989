"""The sweep's result table: one row per case, rewritten (atomically) as each case finishes so
that an interrupted sweep keeps every finished row; `--resume` reads it back and skips the cases
whose key is already in it.

A case's key is a hash of its parameters, the experiment (stop time, step size, decimation) and
the GUIDs of the SSP's FMUs: rebuilt FMUs or another system give other keys."""
from __future__ import annotations

import hashlib
import json
import os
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
        if self.path.exists():
            if not resume:
                raise FileExistsError(17, "the result table exists: continue it with --resume or remove it",
                                      str(self.path))
            import pandas as pd   # heavy: see the TYPE_CHECKING import
            self.rows = pd.read_parquet(self.path).to_dict("records")

    @property
    def keys(self) -> set[str]:
        return {row[KEY] for row in self.rows}

    def add(self, row: dict) -> None:
        """Record a finished case and rewrite the table."""
        self.rows.append(row)
        self._write()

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
