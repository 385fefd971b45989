"""Observers: see every communication step, change nothing (libcosim's observer role).

Every observer answers to one protocol, documented here once: the master calls
start(execution) after the FMUs are initialised, step_finished(execution) after each
communication step, and finish(execution, completed) at the end, each in the order the
observers were given. `execution` is the run's master.execution.Execution (its time in s,
step_index, system and recorded variables); `completed` is True when the run reached its
stop time, False when it ended on an error or a stop request (then only the observers that
had started are finished).
"""
from __future__ import annotations

import sys
import time as _time

import numpy as np

from ..ssp.model import BOOLEAN, INTEGER, REAL, STRING
from .values import UserInputError

DTYPES = {REAL: np.float64, INTEGER: np.int64, BOOLEAN: np.bool_, STRING: object}


class Recorder:
    """Keeps the recorded variables in memory at every `decimation`-th communication step
    (the first and last always), in arrays allocated for the whole run: a recorded step
    costs one row read and one array assignment.

    Parameters
    ----------
    steps : int
        The run's number of communication steps.
    decimation : int
        Record every n-th step (a whole number >= 1).
    file : result.ResultFile or None
        Takes each row as it is recorded.
    """

    def __init__(self, steps: int, decimation: int, file=None):
        self.decimation, self.file = decimation, file
        self.capacity = steps // decimation + 1 + (steps % decimation > 0)
        self.rows = 0
        self.names: list[str] = []

    def start(self, execution):
        """Allocate the arrays for every row of the run (UserInputError when memory does not suffice),
        write the file's header and record the initial row.
        """
        self.names = list(execution.recorded)
        self.types = [execution.variable(n)[1].type for n in self.names]
        numeric = STRING not in self.types  # Integers and Booleans are exact in a double
        try:
            self._time = np.empty(self.capacity)
            self._data = np.empty((self.capacity, len(self.names)), dtype=float if numeric else object)
        except MemoryError:
            need = self.capacity * (len(self.names) + 1) * 8 / 2 ** 30
            raise UserInputError(f"recording {self.capacity} rows of {len(self.names)} variables needs "
                                 f"{need:.3g} GiB of memory, more than this machine gives: record less often "
                                 "(a longer output interval) or run a shorter span") from None
        if self.file is not None:
            self.file.header(self.names)
        self.record(execution)

    def record(self, execution):
        """Record the current row of `execution` (and pass it to the file).

        Parameters
        ----------
        execution : master.execution.Execution
            The run, at the time to record.
        """
        stored = self._data[self.rows]
        stored[:] = execution.row()
        self._time[self.rows] = execution.time
        self.rows += 1
        if self.file is not None:   # the row as stored: its doubles copy without a conversion
            self.file.row(execution.time, stored)

    def step_finished(self, execution):
        """Record every `decimation`-th step."""
        if execution.step_index % self.decimation == 0:
            self.record(execution)

    def finish(self, execution, completed: bool):
        """Record the last step of a completed run when the decimation skipped it."""
        if completed and execution.step_index % self.decimation:
            self.record(execution)

    def columns(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(time, {name: values}) of the rows recorded so far, each column of its FMI type."""
        if not self.rows:
            return np.empty(0), {}
        data = self._data[:self.rows]
        return self._time[:self.rows].copy(), {
            name: data[:, j].astype(DTYPES[type_]) for j, (name, type_) in enumerate(zip(self.names, self.types))}


class Progress:
    """A one-line progress display on stderr, for terminals only.

    Parameters
    ----------
    stream : file
        Where the line is drawn (nothing when it is not a terminal).
    every : float
        Wall-clock s between redraws.
    """

    def __init__(self, stream=sys.stderr, every: float = 0.5):
        self.stream, self.every = stream, every
        self.enabled = stream.isatty()
        self._last = 0.0

    def start(self, execution):
        """Start the wall clock of the real-time factor."""
        self._t0 = _time.perf_counter()

    def step_finished(self, execution):
        """Redraw the line (time, percentage, real-time factor) at most every `every` s."""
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
        """End the line."""
        if self.enabled:
            self.stream.write("\n")


class RealTimePacer:
    """Holds each step until the wall clock catches up with simulated time (`--real-time`).

    Parameters
    ----------
    factor : float
        Simulated s per wall-clock s.
    """

    def __init__(self, factor: float = 1.0):
        self.factor = factor

    def start(self, execution):
        """Take the wall clock and simulated time the pacing counts from."""
        self._t0_wall, self._t0_sim = _time.perf_counter(), execution.time

    def step_finished(self, execution):
        """Sleep until the wall clock reaches the simulated time, divided by `factor`."""
        target = self._t0_wall + (execution.time - self._t0_sim) / self.factor
        delay = target - _time.perf_counter()
        if delay > 0:
            _time.sleep(delay)

    def finish(self, execution, completed: bool):
        """Nothing to end: the pacer holds no resource."""
        pass
