"""The co-simulation master on fmpy's FMI layer: `run()` runs an SSP archive or folder (the
master's part of the one public `dynplat_fmu.simulate`, api.py).

execution.py  the run's instances, initialisation, the signal store, the step loop
wiring.py     an instance's slots in the signal store and its prebuilt step
algorithm.py  Gauss-Seidel (default) and Jacobi steps, the stepping order
observers.py  recording in memory, progress display, real-time pacing
result.py     the Result and its file (CSV or Parquet), replaced only by a complete run
manipulators.py  scenario events
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import signal
import threading
import time
from pathlib import Path

from ..ssp.reader import read_ssp
from .algorithm import GaussSeidel, Jacobi, stepping_order
from .execution import Execution, SimulationError
from .values import UserInputError
from .manipulators import EventSchedule
from .observers import Progress, RealTimePacer, Recorder
from .result import Result, ResultFile

ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
DEFAULT_OUTPUT_INTERVAL = 2e-3  # s: resolves the platform's dynamics (its 1/1500 s step: every 3rd)
MAX_STEPS = 2 ** 53  # beyond it t0 + k h no longer has a distinct double for every k
# The master's message thresholds: the lowest FMI status of an FMU message it prints (errors end
# the run with their message, so they are never printed besides); "debug" adds the master's own
# set-up lines (stepping order, time grid, recording).
LOG_LEVELS = {"error": 5, "warning": 1, "info": 0, "debug": 0}
__all__ = ["run", "Result", "recording_steps", "whole_steps", "DEFAULT_OUTPUT_INTERVAL", "SimulationError",
           "UserInputError", "Interrupted", "TimedOut", "ALGORITHMS", "LOG_LEVELS"]


class Interrupted(Exception):
    """The run was stopped by SIGINT or SIGTERM; `partial` is where the rows computed so far
    are (None when there were none).

    Parameters
    ----------
    signum : int
        The signal's number (kept as `signal`).
    time : float
        The simulated time the run stopped at, s.
    """

    def __init__(self, signum: int, time: float):
        self.signal, self.time, self.partial = signum, time, None
        super().__init__(f"{signal.Signals(signum).name} at t = {time:.6g} s")


class TimedOut(Exception):
    """The run took longer than its `timeout` and was stopped between two steps; `partial` as for
    Interrupted.

    Parameters
    ----------
    timeout : float
        The wall-clock limit, s.
    time : float
        The simulated time the run stopped at, s.
    """

    def __init__(self, timeout: float, time: float):
        self.timeout, self.time, self.partial = timeout, time, None
        super().__init__(f"{timeout:g} s of wall-clock time at t = {time:.6g} s")


def _seconds(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise UserInputError(f"the {what} must be a finite number of seconds, not {value!r}")
    return value


def whole_steps(duration: float, step: float, what: str, start: float | None = None) -> int:
    """The number of steps of `step` s in `duration` s, which must be a whole number >= 1
    (to 1e-6 of a step, plus the rounding of the division); UserInputError otherwise.

    Parameters
    ----------
    duration : float
        The span, s.
    step : float
        The communication step, s.
    what : str
        The duration as the messages name it, or with `start` the time start + duration
        (e.g. "stop time").
    start : float or None
        The start time, s, for messages about start + duration.
    """
    if not _seconds(step, "step size") > 0:
        raise UserInputError(f"the step size must be positive, not {step!r}")
    origin = start or 0.0
    value = origin + _seconds(duration, what)
    if not duration > 0:
        raise UserInputError(f"the {what} {value:g} s must be after the start time {origin:g} s" if start is not None
                             else f"the {what} must be positive, not {duration:g} s")
    n = duration / step
    if not n <= MAX_STEPS:
        raise UserInputError(f"the {what} {value:g} s is more steps of {step:g} s than this master can count (2^53)")
    k = round(n)
    if n < 1 - 1e-6:
        raise UserInputError(f"the {what} {value:g} s is less than one step of {step:g} s"
                             + (f" after {origin:g} s" if origin else ""))
    if abs(n - k) > 1e-6 + 1e-14 * n:
        raise UserInputError(f"the {what} {value:g} s is not a whole number of {step:g} s steps"
                             + (f" after {origin:g} s" if origin else "")
                             + f" ({n:.6g}); use {origin + max(1, math.floor(n)) * step:.12g} "
                               f"or {origin + math.ceil(n) * step:.12g} s")
    return k


class _StopRequests:
    """While active, SIGINT and SIGTERM are noted instead of raised, so that the signal never
    lands inside an FMU's Python code, and so is the end of `timeout` wall-clock seconds (a
    timer thread: no clock read per step); the time loop checks `received` between steps.
    Only the main thread can install signal handlers: elsewhere the signals keep theirs."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    TIMEOUT = 0   # in `received`: the timeout expired (no signal has the number 0)

    def __init__(self, timeout: float | None = None):
        self.received: list[int] = []
        self.timeout = timeout
        self._previous = {}
        self._timer = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, lambda n, frame: self.received.append(n))
        if self.timeout is not None:
            self._timer = threading.Timer(self.timeout, self.received.append, (self.TIMEOUT,))
            self._timer.daemon = True
            self._timer.start()
        return self

    def __exit__(self, *exc):
        if self._timer is not None:
            self._timer.cancel()
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def stop(self, time: float) -> Exception:
        """The exception that ends the run at simulated `time` s for the first request received."""
        first = self.received[0]
        return TimedOut(self.timeout, time) if first == self.TIMEOUT else Interrupted(first, time)


def recording_steps(step: float, output_interval: float | None = None, decimation: int | None = None) -> int:
    """The steps between recorded rows: `decimation`, or `output_interval` as whole steps of
    `step` (UserInputError otherwise; unlike fmpy, which moves an interval off the grid), or
    by default as many whole steps as fit in DEFAULT_OUTPUT_INTERVAL (at least one).

    Parameters
    ----------
    step : float
        The communication step, s.
    output_interval : float or None
        The recording interval, s.
    decimation : int or None
        Record every n-th step.
    """
    if output_interval is not None and decimation is not None:
        raise UserInputError("give an output interval or a decimation, not both")
    if output_interval is not None:
        return whole_steps(output_interval, step, "output interval")
    if decimation is not None:
        if isinstance(decimation, bool) or not isinstance(decimation, numbers.Integral) or decimation < 1:
            raise UserInputError(f"decimation must be a whole number >= 1, not {decimation!r}")
        return decimation
    return max(1, math.floor(DEFAULT_OUTPUT_INTERVAL / step + 1e-6))


def run(ssp: str | Path, *, stop_time: float | None = None, step_size: float | None = None,
        parameters: dict | None = None, output_interval: float | None = None, decimation: int | None = None,
        record: list[str] | None = None, output_file: str | Path | None = None,
        algorithm: str = "gauss-seidel", progress: bool = False, real_time: float | None = None,
        start_time: float | None = None, timeout: float | None = None, log_level: str = "warning",
        fmi_logging: bool = False, fmu_dir: str | Path | None = None) -> Result:
    """The master's run of `dynplat_fmu.simulate` (api.py), which documents the arguments and
    their defaults, without the run's summary and figures; returns its Result (the recorded
    signals in memory) and, given `output_file`, writes them there.

    The time grid is t_k = t_0 + k h for k = 0 ... N (t_0: `start_time`, given to the FMUs in
    fmi2SetupExperiment and as the first doStep's communication point), and t_stop - t_0 must
    be N whole steps (UserInputError otherwise: the run neither passes the stop time nor stops
    short of it). The result holds `record` (default: every connected output) every
    `output_interval` s or every `decimation`-th step (see `recording_steps`; default 2 ms);
    `parameters` {"Instance.variable": value} override the SSV bindings. The file replaces
    `output_file` only when the run completes; a run that fails (SimulationError, naming the
    instance, variable and time), is interrupted (Interrupted), runs out of its `timeout`
    (TimedOut) or cannot write (UserInputError) leaves an earlier file as it was and keeps its
    rows in <stem>.partial<suffix>, named by the exception's `partial` or its message.

    Parameters
    ----------
    ssp, stop_time, step_size, parameters, output_interval, decimation, record, output_file, algorithm, progress, real_time, start_time, timeout, log_level, fmi_logging, fmu_dir : see simulate
        As `dynplat_fmu.simulate`, where they are documented once (units, defaults).
    """
    started = time.perf_counter()
    if algorithm not in ALGORITHMS:
        raise UserInputError(f"unknown algorithm {algorithm!r}; choose {' or '.join(ALGORITHMS)}")
    if real_time is not None and not (isinstance(real_time, numbers.Real) and 0 < real_time < math.inf):
        raise UserInputError(f"the real-time factor must be a positive finite number, not {real_time!r}")
    if timeout is not None and not (isinstance(timeout, numbers.Real) and 0 < timeout < math.inf):
        raise UserInputError(f"the timeout must be a positive finite number of seconds, not {timeout!r}")
    if log_level not in LOG_LEVELS:
        raise UserInputError(f"unknown log level {log_level!r}; choose {', '.join(LOG_LEVELS)}")
    with read_ssp(ssp, fmu_dir=fmu_dir) as loaded, _StopRequests(timeout) as stop_requests:
        system = loaded.system
        given = {name: value for name, value in (("start_time", start_time), ("stop_time", stop_time),
                                                 ("step_size", step_size)) if value is not None}
        if given:
            system = dataclasses.replace(system, **given)
            loaded.system = system
        t0, h = _seconds(system.start_time, "start time"), system.step_size
        steps = whole_steps(_seconds(system.stop_time, "stop time") - t0, h, "stop time", t0)
        file = ResultFile(Path(output_file)) if output_file is not None else None
        recorder = Recorder(steps, recording_steps(h, output_interval, decimation), file)

        def result(execution) -> Result:
            times, signals = recorder.columns()
            return Result(system, times, signals, dict(execution.start_values), recorder.decimation, algorithm,
                          time.perf_counter() - started, file and file.path)

        try:
            if file is not None:
                file.open()
        except OSError as e:
            raise UserInputError(f"cannot write the result {output_file}: {e.strerror or e}") from None
        try:
            execution = Execution(loaded, parameters, record, LOG_LEVELS[log_level], fmi_logging)
        except BaseException:
            if file is not None:
                file.keep_partial(None)
            raise
        try:
            _loop(execution, recorder, algorithm, steps, progress, real_time, stop_requests, log_level == "debug")
            done = result(execution)
            if file is not None:
                file.commit(done)
        except (SimulationError, Interrupted, TimedOut) as e:
            e.partial = file and file.keep_partial(result(execution))
            raise
        except OSError as e:  # the result cannot be written: a full disk, a lost mount
            partial = file and file.keep_partial(result(execution))
            kept = f"; the rows written before are in {partial}" if partial else ""
            raise UserInputError(f"cannot write the result {output_file}: {e.strerror or e}{kept}") from None
        except BaseException:
            if file is not None:
                file.keep_partial(result(execution))
            raise
        finally:
            execution.close()
    done.wall_time = time.perf_counter() - started
    return done


def _loop(execution: Execution, recorder: Recorder, algorithm: str, steps: int, progress: bool,
         real_time: float | None, stop_requests: _StopRequests, debug: bool) -> None:
    system, instances = execution.system, execution.instances
    order = stepping_order(system, {n for n, i in instances.items() if i.end_sampled},
                           {n: i.feedthrough for n, i in instances.items()})
    if debug:
        print(f"[debug] master: t = {system.start_time!r} .. {system.stop_time!r} s, {steps} steps of "
              f"{system.step_size!r} s, recording 1 in {recorder.decimation}; {algorithm} order "
              f"{', '.join(order)}")
    stepper = ALGORITHMS[algorithm](order)
    observers = [recorder]
    if progress and Progress().enabled:  # a display only on a terminal: no per-step call otherwise
        observers.append(Progress())
    if real_time is not None:
        observers.append(RealTimePacer(real_time))
    events = EventSchedule(system.events)
    t0, h = system.start_time, system.step_size
    received = stop_requests.received
    started = []
    try:
        execution.initialize(order)
        for observer in observers:
            observer.start(execution)
            started.append(observer)
        for k in range(steps):
            if received:
                raise stop_requests.stop(execution.time)
            t = t0 + k * h
            execution.time = t
            events.before_step(execution, t)
            stepper.step(execution, t, h)
            execution.step_index, execution.time = k + 1, t0 + (k + 1) * h
            for observer in observers:
                observer.step_finished(execution)
    except BaseException:
        for observer in started:
            observer.finish(execution, False)
        raise
    for observer in observers:
        observer.finish(execution, True)
