"""Observers: see every communication step, change nothing (libcosim's observer role)."""
from __future__ import annotations

import errno
import glob
import numbers
import os
import secrets
import sys
import time as _time
from pathlib import Path

from .execution import process_gone


class CsvRecorder:
    """Streams the recorded variables to a CSV in fmpy's format (quoted header, `time`
    first, one row per recorded step).

    The rows go to a temporary file beside `path`, which replaces `path` (os.replace) only
    when the run completes: a failed, interrupted or killed run leaves an earlier result
    untouched. A failed run's rows are kept as `partial` (<stem>.partial<suffix>); the
    temporary file of a killed run goes with the next run to the same path. A `path` that
    exists and is not a regular file (/dev/null, a pipe) is written directly.

    Args:
        path: the CSV file.
        decimation: record every n-th communication step (the first and last always).
    """

    def __init__(self, path: Path, decimation: int = 1):
        if isinstance(decimation, bool) or not isinstance(decimation, numbers.Integral) or decimation < 1:
            raise ValueError(f"decimation must be a whole number >= 1, not {decimation!r}")
        self.path, self.decimation = Path(path), decimation
        self.partial = self.path.with_name(f"{self.path.stem}.partial{self.path.suffix}")
        self._file = None
        self._temporary: Path | None = None
        self._kept: Path | None = None
        self.rows = 0

    def open(self) -> None:
        """Create the temporary file (OSError when the place cannot be written)."""
        if self.path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "is a folder", str(self.path))
        if self.path.exists() and not self.path.is_file():
            self._file = open(self.path, "w", buffering=1 << 16)
            return
        existing = next(p for p in self.path.parents if p.exists())
        if not existing.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, f"{existing} is not a folder", str(self.path))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for stale in self.path.parent.glob(f".{glob.escape(self.path.name)}.*.tmp"):  # of killed runs
            pid = stale.name[len(self.path.name) + 2:].partition(".")[0]
            if pid.isdigit() and process_gone(int(pid)):
                stale.unlink(missing_ok=True)
        self._temporary = self.path.with_name(f".{self.path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
        self._file = open(self._temporary, "x", buffering=1 << 16)

    def start(self, execution):
        self._file.write(",".join(f'"{n}"' for n in ["time", *execution.recorded]) + "\n")
        self.record(execution)

    def record(self, execution):
        self._file.write(",".join(map(repr, [execution.time, *execution.row()])) + "\n")
        self.rows += 1

    def step_finished(self, execution):
        if execution.step_index % self.decimation == 0:
            self.record(execution)

    def finish(self, execution, completed: bool):
        """Completed: the last row, then the file replaces `path` (OSError if it cannot be
        written). Not completed: see `abandon`."""
        if not completed:
            self.abandon()
            return
        if execution.step_index % self.decimation:
            self.record(execution)
        self._file.close()
        if self._temporary is not None:
            os.replace(self._temporary, self.path)
            self._temporary = None

    def abandon(self) -> Path | None:
        """Close without touching `path`; the rows written so far move to `partial`, which is
        returned (None when there are none; the same answer when called again). Never raises:
        it runs while another error is being reported."""
        if self._file is not None and not self._file.closed:
            try:
                self._file.close()
            except OSError:
                pass  # a full disk: keep what reached the file
        if self._temporary is not None:
            temporary, self._temporary = self._temporary, None
            try:
                if self.rows:
                    os.replace(temporary, self.partial)
                    self._kept = self.partial
                else:
                    temporary.unlink()
            except OSError:
                pass
        return self._kept


class Progress:
    """A one-line progress display on stderr, for terminals only."""

    def __init__(self, stream=sys.stderr, every: float = 0.5):
        self.stream, self.every = stream, every
        self.enabled = stream.isatty()
        self._last = 0.0

    def start(self, execution):
        self._t0 = _time.perf_counter()

    def step_finished(self, execution):
        if not self.enabled:
            return
        now = _time.perf_counter()
        if now - self._last >= self.every:
            self._last = now
            s = execution.system
            fraction = (execution.time - s.start_time) / (s.stop_time - s.start_time)
            self.stream.write(f"\r{execution.time:9.3f} s / {s.stop_time:g} s  {100 * fraction:5.1f} %  "
                              f"RTF {(now - self._t0) / max(execution.time - s.start_time, 1e-12):.3f}")
            self.stream.flush()

    def finish(self, execution, completed: bool):
        if self.enabled:
            self.stream.write("\n")


class RealTimePacer:
    """Holds each step until the wall clock catches up with simulated time (`--real-time`)."""

    def __init__(self, factor: float = 1.0):
        self.factor = factor

    def start(self, execution):
        self._t0_wall, self._t0_sim = _time.perf_counter(), execution.time

    def step_finished(self, execution):
        target = self._t0_wall + (execution.time - self._t0_sim) / self.factor
        delay = target - _time.perf_counter()
        if delay > 0:
            _time.sleep(delay)

    def finish(self, execution, completed: bool):
        pass
