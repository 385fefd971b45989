"""A run's result in memory (`Result`) and its file: fmpy's CSV with a JSON side file, or Parquet.

The file format follows the file's extension: `.parquet` is Parquet (pyarrow), anything else
fmpy's CSV (quoted header, `time` first, each float the shortest text that reads back as the
same double; rows streamed as recorded, CSV_CHUNK_ROWS at a time). The run's metadata (system,
experiment, recording interval, product version and the parameters given to the FMUs) goes
into the Parquet schema's metadata under the key `dynplat_fmu`, and beside a CSV into
<stem>.parameters.json, since fmpy.util.read_csv takes a first comment line for the header.
"""
from __future__ import annotations

import csv
import dataclasses
import errno
import fcntl
import glob
import json
import os
import secrets
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .._version import __version__
from ..ssp.model import System
from .extraction import process_gone

METADATA_KEY = "dynplat_fmu"   # Parquet schema metadata key of the run's metadata (JSON)
PARQUET = ".parquet"
# Rows a CSV takes at a time, formatted by Arrow's C++ writer: repr() in Python costs about five
# times as much, a tenth of a default run (docs/performance.md).
CSV_CHUNK_ROWS = 1024


def load(path: str | Path) -> dict[str, np.ndarray]:
    """The result file at `path` as {column: float array}, "time" in s: fmpy's CSV, or Parquet by
    the extension .parquet (PARQUET); ValueError when it is not one or has no rows.

    Parameters
    ----------
    path : str or Path
        The result file.
    """
    if Path(path).suffix.lower() == PARQUET:
        import pyarrow.parquet as pq   # a heavy import, for Parquet results only
        try:
            table = pq.read_table(path)
        except Exception as e:  # pyarrow's errors for a file that is not Parquet
            raise ValueError(f"{path}: not a Parquet result ({e})") from None
        if "time" not in table.column_names or not table.num_rows:
            raise ValueError(f"{path}: not a result with a 'time' column and rows")
        return {name: table.column(name).to_numpy().astype(float) for name in table.column_names}
    with open(path, newline="") as f:
        header = next(csv.reader(f), [])
        if "time" not in header:
            raise ValueError(f"{path}: not a result CSV with a 'time' column")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)   # numpy's "no data": said below in one line
                data = np.loadtxt(f, delimiter=",", ndmin=2, dtype=float)
        except ValueError as e:
            raise ValueError(f"{path}: not a result CSV of numbers ({e})") from None
    if data.shape[0] == 0:
        raise ValueError(f"{path}: the result has no rows")
    return {name: data[:, i] for i, name in enumerate(header)}


@dataclasses.dataclass(eq=False, repr=False)
class Result(Mapping):
    """The recorded signals of one run and what it ran with; a mapping {column: array} with
    "time" first, as `load` reads a result file.

    Attributes
    ----------
    system : ssp.model.System
        The system that ran (its experiment as run: stop time and step size applied).
    time : ndarray
        Recorded instants t_0 + k h, s.
    signals : {"Instance.variable": ndarray}
        The recorded variables at `time`, in recording order: float64 for Reals, int64 for
        Integers, bool for Booleans, object for Strings.
    parameters : {"Instance.variable": value}
        The values given to the FMUs before initialisation: the SSV bindings (in the FMU
        variable's unit) updated by the caller's overrides.
    decimation : int
        Recorded every `decimation`-th step (and the last).
    algorithm : str
        "gauss-seidel" or "jacobi".
    wall_time : float
        s the run took, start-up and result file included.
    output_file : Path or None
        The result file written, or None.
    """

    system: System
    time: np.ndarray
    signals: dict[str, np.ndarray]
    parameters: dict[str, object]
    decimation: int
    algorithm: str
    wall_time: float
    output_file: Path | None = None

    @property
    def step_size(self) -> float:
        """The communication step, s."""
        return self.system.step_size

    @property
    def output_interval(self) -> float:
        """The recording interval, s (decimation steps)."""
        return self.decimation * self.system.step_size

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"{name!r} is not recorded; recorded: {', '.join(self.signals)}") from None

    def __iter__(self) -> Iterator[str]:
        yield "time"
        yield from self.signals

    def __len__(self) -> int:
        return 1 + len(self.signals)

    def __repr__(self) -> str:
        return (f"<{type(self).__name__} of {self.system.name}: {len(self.time)} rows of {len(self.signals)} signals, "
                f"every {self.output_interval:.6g} s>")

    def metadata(self) -> dict:
        """The run's metadata as written beside or into the result file (JSON types)."""
        s = self.system
        return {"product": f"dynplat-fmu {__version__}", "system": s.name, "start_time": s.start_time,
                "stop_time": s.stop_time, "step_size": s.step_size, "decimation": self.decimation,
                "output_interval": self.output_interval, "algorithm": self.algorithm,
                "parameters": self.parameters}

    def to_pandas(self):
        """The signals as a pandas DataFrame, a "time" column first."""
        import pandas as pd   # imported on use: a run without it starts faster
        return pd.DataFrame({name: self[name] for name in self})


def side_file(path: Path) -> Path:
    """Where a CSV's metadata goes: <stem>.parameters.json beside it.

    Parameters
    ----------
    path : Path
        The result CSV.
    """
    return path.with_name(f"{path.stem}.parameters.json")


@contextmanager
def output_lock(path: Path, wait: bool = True):
    """An exclusive lock on the result `path` for as long as the block runs: flock(2) on
    .<name>.lock beside it, removed when released. A lock held by another writer is
    BlockingIOError naming `path` (the holder's pid in the message) or waited for. The kernel
    drops the lock of a killed process; a lock file it leaves is taken over by the next writer.

    Parameters
    ----------
    path : Path
        The result file.
    wait : bool
        Wait for another writer's lock (False: BlockingIOError).
    """
    path = Path(path)
    name = path.with_name(f".{path.name}.lock")
    while True:
        fd = os.open(name, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip()
            os.close(fd)
            raise BlockingIOError(errno.EWOULDBLOCK, f"is being written by another run (pid {holder or '?'}); "
                                                     f"wait for it or choose another output", str(path)) from None
        try:
            held = os.stat(name).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            held = False
        if held:   # not a file that its last holder removed between our open and our flock
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        try:
            os.unlink(name)   # before the unlock: a writer waiting on this file then takes a fresh one
        except FileNotFoundError:
            pass   # its folder went first (a temporary one)
        os.close(fd)


def _arrow_array(values: np.ndarray):
    """`values` (float64, int64, bool or object) as an Arrow array. Numbers and Booleans go as
    buffers: pa.array() imports pandas on its first call (0.13 s of a run) to ask whether its
    argument is a pandas object."""
    import pyarrow as pa   # a heavy import, for runs that write a file only
    if values.dtype.kind in "fi":   # Arrow's numbers have numpy's layout
        return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values),
                                     [None, pa.py_buffer(np.ascontiguousarray(values))])
    if values.dtype == np.bool_:   # Arrow's Booleans are bits, least significant first
        return pa.Array.from_buffers(pa.bool_(), len(values),
                                     [None, pa.py_buffer(np.packbits(values, bitorder="little"))])
    return pa.array(values)


def _write_parquet(result: Result, path: Path) -> None:
    import pyarrow as pa   # a heavy import, for Parquet runs only
    import pyarrow.parquet as pq
    table = pa.table({name: _arrow_array(result[name]) for name in result})
    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(result.metadata())})
    pq.write_table(table, path)


NAME_MAX = 255      # bytes in a file name (Linux and its usual file systems)
_TEMPORARY_TAIL = 21   # ".<pid>.<8 hex digits>.tmp": a Linux pid has at most 7 digits (pid_max <= 2^22)


def _temporary_prefix(path: Path) -> str:
    """"." and `path`'s name, cut (at a whole character) so that the temporary file's name stays
    within NAME_MAX bytes: any name the user may give keeps room for the tail."""
    room = NAME_MAX - _TEMPORARY_TAIL - 1
    return "." + path.name.encode()[:room].decode(errors="ignore")


class ResultFile:
    """A result file that is replaced only when the run completes.

    `open` creates a temporary file beside `path` (so that a place that cannot be written is
    refused before the run). A CSV's rows stream into it as they are recorded (`header`,
    `row`); a Parquet file is written by `commit`. `commit` then replaces `path` with it
    (os.replace; the CSV's side file first). A failed or interrupted run leaves an earlier
    result untouched; `keep_partial` moves its rows to <stem>.partial<suffix>. The temporary
    file of a killed run goes with the next run to the same path. A `path` that exists and is
    not a regular file (/dev/null, a pipe) is written directly, without a side file.

    Parameters
    ----------
    path : Path
        The result file, .csv or .parquet.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.parquet = self.path.suffix.lower() == PARQUET
        self.partial = self.path.with_name(f"{self.path.stem}.partial{self.path.suffix}")
        self._file = None         # the CSV being written (binary)
        self._block: np.ndarray | None = None   # its rows not yet written: time, then the values
        self._rows = 0   # how many rows of _block are
        self._temporary: Path | None = None
        self._kept: Path | None = None

    def open(self) -> None:
        """Create the temporary file (OSError when the place cannot be written)."""
        if self.path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "is a folder", str(self.path))
        if self.path.exists() and not self.path.is_file():
            if not self.parquet:
                self._file = open(self.path, "wb", buffering=1 << 16)
            return
        existing = next(p for p in self.path.parents if p.exists())
        if not existing.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, f"{existing} is not a folder", str(self.path))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        prefix = _temporary_prefix(self.path)
        for stale in self.path.parent.glob(f"{glob.escape(prefix)}.*.tmp"):  # of killed runs
            pid = stale.name[len(prefix) + 1:].partition(".")[0]
            if pid.isdigit() and process_gone(int(pid)):
                stale.unlink(missing_ok=True)
        self._temporary = self._temporary_for(self.path)
        self._file = open(self._temporary, "xb", buffering=1 << 16)
        if self.parquet:
            self._file.close()
            self._file = None

    @staticmethod
    def _temporary_for(path: Path) -> Path:
        return path.with_name(f"{_temporary_prefix(path)}.{os.getpid()}.{secrets.token_hex(4)}.tmp")

    def header(self, names: list[str]) -> None:
        """Write the CSV's header line: "time", then `names`.

        Parameters
        ----------
        names : list of str
            The recorded variables' qualified names, in column order.
        """
        if self._file is not None:
            self._file.write((",".join(f'"{n}"' for n in ["time", *names]) + "\n").encode())

    def row(self, time: float, values) -> None:
        """Add one CSV row (written with the next CSV_CHUNK_ROWS - 1, or when the file closes).

        Parameters
        ----------
        time : float
            The row's time, s.
        values : sequence or numpy.ndarray
            The recorded values, in header order, in the variables' units.
        """
        if self._file is None:
            return
        if self._block is None:   # column-major: each column of a chunk goes to Arrow as it is
            numeric = not any(isinstance(value, str) for value in values)
            self._block = np.empty((CSV_CHUNK_ROWS, len(values) + 1), dtype=np.float64 if numeric else object,
                                   order="F")
        block, n = self._block, self._rows
        block[n, 0] = time
        block[n, 1:] = values   # numbers only: Integers and Booleans exact as doubles
        self._rows = n + 1
        if self._rows == CSV_CHUNK_ROWS:
            self._write_pending()

    def _write_pending(self) -> None:
        import pyarrow as pa   # a heavy import, for runs that write a file only
        import pyarrow.csv as pa_csv
        if not self._rows:
            return
        rows = self._block[:self._rows]
        self._rows = 0
        # An object block (a String column) gives Arrow each column's Python values to type; a
        # float one its doubles (Arrow writes 1.0 as "1", as an Integer 1), the block's own memory.
        columns = [_arrow_array(rows[:, j]) for j in range(rows.shape[1])]
        table = pa.table(columns, names=[str(j) for j in range(len(columns))])
        pa_csv.write_csv(table, self._file, pa_csv.WriteOptions(include_header=False))

    def _write_side(self, result: Result, target: Path) -> None:
        """A CSV's metadata beside `target` (replaced as a whole)."""
        side = side_file(target)
        temporary = self._temporary_for(side)
        try:
            temporary.write_text(json.dumps(result.metadata(), indent=1) + "\n")
            os.replace(temporary, side)
        finally:
            temporary.unlink(missing_ok=True)

    def commit(self, result: Result) -> None:
        """Complete the file and put it at `path` (OSError if it cannot be written). A CSV and its
        side file are replaced under `output_lock`, so that two runs on one path leave one run's
        pair, never one's CSV beside the other's parameters.

        Parameters
        ----------
        result : Result
            The run's result: the Parquet file's data and the side file's parameters.
        """
        if self._file is not None:
            self._write_pending()
            self._file.close()
        if self.parquet:
            _write_parquet(result, self._temporary or self.path)
        if self._temporary is not None:
            with output_lock(self.path):
                if not self.parquet:
                    self._write_side(result, self.path)
                os.replace(self._temporary, self.path)
            self._temporary = None

    def keep_partial(self, result: Result | None) -> Path | None:
        """Close without touching `path`; the rows so far (a CSV's, or those of `result` for Parquet)
        go to `partial`, which is returned (None when there are none; the same answer when called
        again). Never raises: it runs while another error is being reported.

        Parameters
        ----------
        result : Result or None
            What the run recorded before it ended; None when it recorded nothing.
        """
        if self._file is not None and not self._file.closed:
            try:
                self._write_pending()
                self._file.close()
            except (OSError, ValueError, TypeError):  # pyarrow's errors are ValueError and TypeError
                pass  # a full disk: keep what reached the file
        if self._temporary is not None:
            temporary, self._temporary = self._temporary, None
            rows = result is not None and len(result.time) > 0
            try:
                if rows and self.parquet:
                    _write_parquet(result, temporary)
                if rows:
                    with output_lock(self.partial):
                        os.replace(temporary, self.partial)
                        self._kept = self.partial
                        if not self.parquet:
                            self._write_side(result, self.partial)
            except (OSError, ValueError):
                pass  # a full disk: keep what reached it
            finally:
                temporary.unlink(missing_ok=True)
        return self._kept
