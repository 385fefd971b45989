"""The co-simulation master on fmpy's FMI layer: `simulate()` runs an SSP archive or folder.

execution.py  instances, initialisation, the signal store, FMI calls
algorithm.py  Gauss-Seidel (default) and Jacobi steps, the stepping order
observers.py  CSV recording, progress display, real-time pacing
manipulators.py  scenario events
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import signal
import threading
from pathlib import Path

from ..ssp.reader import read_ssp
from .algorithm import GaussSeidel, Jacobi, stepping_order
from .execution import Execution, SimulationError, UserInputError
from .manipulators import EventSchedule
from .observers import CsvRecorder, Progress, RealTimePacer

ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
MAX_STEPS = 2 ** 53  # beyond it t0 + k h no longer has a distinct double for every k
__all__ = ["simulate", "whole_steps", "SimulationError", "UserInputError", "Interrupted", "ALGORITHMS"]


class Interrupted(Exception):
    """The run was stopped by SIGINT or SIGTERM; `signal` is the number, `partial` where the
    rows computed so far are (None when there were none)."""

    def __init__(self, signum: int, time: float):
        self.signal, self.time, self.partial = signum, time, None
        super().__init__(f"{signal.Signals(signum).name} at t = {time:.6g} s")


def _seconds(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise UserInputError(f"the {what} must be a finite number of seconds, not {value!r}")
    return value


def whole_steps(duration: float, step: float, what: str, start: float | None = None) -> int:
    """The number of steps of `step` s in `duration` s, which must be a whole number >= 1
    (to 1e-6 of a step, plus the rounding of the division); UserInputError otherwise.
    `what` names the duration in the messages, or with `start` the time start + duration
    (e.g. "stop time")."""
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
    lands inside an FMU's Python code; the time loop checks `received` between steps. Only
    the main thread can install handlers: elsewhere the signals keep their handlers."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.received: list[int] = []
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, lambda n, frame: self.received.append(n))
        return self

    def __exit__(self, *exc):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def simulate(ssp: str | Path, output_file: str | Path = "result.csv", *, stop_time: float | None = None,
             step_size: float | None = None, overrides: dict | None = None, algorithm: str = "gauss-seidel",
             record: list[str] | None = None, decimation: int = 1, progress: bool = True,
             real_time: float | None = None, echo_log: bool = False) -> Path:
    """Run a system and write its result CSV; returns the CSV path.

    The time grid is t_k = t_0 + k h for k = 0 ... N, and t_stop - t_0 must be N whole steps
    (UserInputError otherwise: the run neither passes the stop time nor stops short of it).
    The CSV holds `record` (default: every connected output) at every `decimation`-th step.
    It replaces `output_file` only when the run completes; a run that fails (SimulationError,
    naming the instance, variable and time), is interrupted (Interrupted) or cannot write
    (UserInputError) leaves an earlier file as it was and keeps its rows in
    <stem>.partial.csv, named by the exception's `partial` or its message.

    Parameters
    ----------
    ssp : str or Path
        The system: an SSP archive (.ssp) or an unpacked SSP folder.
    output_file : str or Path
        The result CSV (fmpy's format: a "time" column, s, then one column per signal).
    stop_time : float, optional
        Stop time, s; None takes the SSD's DefaultExperiment.
    step_size : float, optional
        Communication step h, s; None takes the SSD's (the product's 1/1500 s).
    overrides : dict, optional
        {"Instance.variable": value} set after the SSV bindings, in the variable's unit.
    algorithm : str
        "gauss-seidel" (default) or "jacobi", see master/algorithm.py.
    record : list of str, optional
        "Instance.variable" columns to write; None: every connected output.
    decimation : int
        Write every decimation-th step (1: every step).
    progress : bool
        Show a progress line on a terminal (stderr).
    real_time : float, optional
        Pace the run at this many simulated seconds per wall-clock second; None: as fast as possible.
    echo_log : bool
        Print every FMU log message (else only warnings; errors are raised).
    """
    if algorithm not in ALGORITHMS:
        raise UserInputError(f"unknown algorithm {algorithm!r}; choose {' or '.join(ALGORITHMS)}")
    if real_time is not None and not (isinstance(real_time, numbers.Real) and 0 < real_time < math.inf):
        raise UserInputError(f"the real-time factor must be a positive finite number, not {real_time!r}")
    try:
        recorder = CsvRecorder(Path(output_file), decimation)
    except ValueError as e:
        raise UserInputError(str(e)) from None
    with read_ssp(ssp) as loaded, _StopRequests() as stop_requests:
        system = loaded.system
        if stop_time is not None or step_size is not None:
            system = dataclasses.replace(system, stop_time=system.stop_time if stop_time is None else stop_time,
                                         step_size=system.step_size if step_size is None else step_size)
            loaded.system = system
        t0, h = system.start_time, system.step_size
        steps = whole_steps(_seconds(system.stop_time, "stop time") - t0, h, "stop time", t0)
        try:
            recorder.open()
        except OSError as e:
            raise UserInputError(f"cannot write the result {output_file}: {e.strerror or e}") from None
        try:
            execution = Execution(loaded, overrides, record, echo_log)
        except BaseException:
            recorder.abandon()
            raise
        try:
            _run(execution, recorder, algorithm, steps, progress, real_time, stop_requests)
        except (SimulationError, Interrupted) as e:
            e.partial = recorder.abandon()
            raise
        except OSError as e:  # the result cannot be written: a full disk, a lost mount
            partial = recorder.abandon()
            kept = f"; the rows written before are in {partial}" if partial else ""
            raise UserInputError(f"cannot write the result {output_file}: {e.strerror or e}{kept}") from None
        except BaseException:
            recorder.abandon()
            raise
        finally:
            execution.close()
    return Path(output_file)


def _run(execution: Execution, recorder: CsvRecorder, algorithm: str, steps: int, progress: bool,
         real_time: float | None, stop_requests: _StopRequests) -> None:
    system, instances = execution.system, execution.instances
    order = stepping_order(system, {n for n, i in instances.items() if i.end_sampled},
                           {n: i.feedthrough for n, i in instances.items()})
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
                raise Interrupted(received[0], execution.time)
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
