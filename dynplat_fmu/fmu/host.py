"""Hosting FMI 2.0 co-simulation FMUs in this process through fmpy's FMU2Slave: the one place
that loads, instantiates, steps fast and frees FMU instances (the master, `dynplat validate`,
the tests' host and the benchmarks all go through it).

Logging: fmpy's C proxy printf-formats messages like a real host and calls one Python logger
for the whole process: the one of the callbacks it was last given (`addLoggerProxy`). It keeps
only that logger's address, so this module keeps the logger itself alive until it is replaced,
and a host that is done hands the proxy back to fmpy's console printer
(`restore_console_logger`): FMUs instantiated with fmpy's default callbacks (simulate_fmu,
simulate_ssp) log through the same proxy, and a freed logger would crash their next message.
Instances are told apart by their componentEnvironment (`LogRecorder.environment`).

Stepping: `StepCalls` holds one instance's per-step calls prebuilt, for a loop that calls the
C functions itself.
"""
from __future__ import annotations

import ctypes
import itertools
import struct
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2True)
from fmpy.logging import addLoggerProxy

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)   # fmi2Status
STATUS = ("OK", "warning", "discard", "error", "fatal", "pending")

_proxy_logger = None  # the Python logger fmpy's proxy calls now


def _install(callbacks: fmi2CallbackFunctions, logger) -> None:
    """Make `logger` the proxy's target and put the proxy into `callbacks`. The logger field
    must hold the Python logger when this is called (a second call on the same callbacks
    would make the proxy call itself)."""
    global _proxy_logger
    callbacks.logger = logger
    addLoggerProxy(ctypes.byref(callbacks))
    _proxy_logger = logger


def callback_functions(logger, environment: int | None = None) -> fmi2CallbackFunctions:
    """Callbacks with `logger` and fmpy's memory functions; `logger` becomes the proxy's target.

    Parameters
    ----------
    logger : fmi2CallbackLoggerTYPE
        Called as logger(environment, instance name, status, category, message), bytes.
    environment : int, optional
        componentEnvironment: what tells instances apart, since the proxy has one logger for all.

    Returns
    -------
    fmi2CallbackFunctions
        Keep it alive as long as the instance: the FMU holds a pointer to it.
    """
    callbacks = fmi2CallbackFunctions()
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    if environment is not None:
        callbacks.componentEnvironment = environment
    _install(callbacks, logger)
    return callbacks


def restore_console_logger() -> None:
    """Point fmpy's process-wide logger proxy back at fmpy's console printer."""
    _install(fmi2CallbackFunctions(), fmi2CallbackLoggerTYPE(printLogMessage))


class LogRecorder:
    """One logger that records every message, for instances told apart by componentEnvironment.

    `records` holds (environment, instance name, status, category or None, message).
    """

    _environments = itertools.count(1 << 16)   # unique in the process, whichever recorder hands them out

    def __init__(self):
        self.records: list[tuple[int | None, str, int, str | None, str]] = []
        self.callback = fmi2CallbackLoggerTYPE(self._log)

    def _log(self, env, instance, status, category, message):
        self.records.append((env, instance.decode(errors="replace") if instance else "", status,
                             category.decode(errors="replace") if category else None,
                             message.decode(errors="replace") if message else ""))

    def callbacks(self) -> tuple[int, fmi2CallbackFunctions]:
        """(a new componentEnvironment, callbacks that log into this recorder with it)."""
        env = next(LogRecorder._environments)
        return env, callback_functions(self.callback, env)

    def messages(self, env: int, min_status: int = OK) -> list[str]:
        """The messages logged by the instance with componentEnvironment `env`, of status >= min_status."""
        return [m for e, _, s, _, m in self.records if e == env and s >= min_status]


class InstantiationError(RuntimeError):
    """fmi2Instantiate returned NULL."""


def load(directory: str | Path, md, name: str, guid: str | None = None) -> FMU2Slave:
    """The FMU's library loaded for one instance, not instantiated yet.

    Parameters
    ----------
    directory : str or Path
        The extracted FMU.
    md : fmpy ModelDescription
        Its model description (a co-simulation FMU).
    name : str
        The instance name.
    guid : str, optional
        The GUID passed to fmi2Instantiate (default: the model description's).

    Raises
    ------
    Exception
        fmpy's bare Exception for a missing or broken library.
    """
    return FMU2Slave(guid=md.guid if guid is None else guid, unzipDirectory=str(directory),
                     modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)


def instantiate(slave: FMU2Slave, callbacks: fmi2CallbackFunctions | None = None, logging_on: bool = False) -> None:
    """fmi2Instantiate a loaded `slave` (callbacks None: fmpy's, which print to the console).

    Raises
    ------
    InstantiationError
        When the FMU returns NULL (what it logged went to the callbacks' logger).
    """
    try:
        slave.instantiate(callbacks=callbacks, loggingOn=logging_on)
    except Exception:  # noqa: BLE001 - fmpy raises a bare Exception for a NULL instance
        raise InstantiationError("fmi2Instantiate returned NULL") from None


def open_instance(directory: str | Path, md, name: str, callbacks: fmi2CallbackFunctions | None = None,
                  guid: str | None = None, logging_on: bool = False) -> FMU2Slave:
    """`load` and `instantiate` in one: an FMU2Slave with its instance."""
    slave = load(directory, md, name, guid)
    instantiate(slave, callbacks, logging_on)
    return slave


def free_instance(slave: FMU2Slave) -> None:
    """fmi2FreeInstance, keeping the library loaded (a pythonfmu library stays mapped anyway)."""
    slave.fmi2FreeInstance(slave.component)
    slave.component = None


def close(slave: FMU2Slave) -> None:
    """Terminate and free the instance (if any) and unload the library; safe to call twice."""
    if slave.component is not None:
        try:
            slave.terminate()
        except Exception:  # noqa: BLE001 - an FMU that failed may refuse to terminate; free it anyway
            pass
        free_instance(slave)
    if slave.dll is not None:
        slave.freeLibrary()
        slave.dll = None


def fast_function(slave: FMU2Slave, name: str):
    """The FMU's C function `name` (returning fmi2Status) through a PyDLL view of its library:
    the calling thread keeps the GIL (a pythonfmu FMU would take it straight back to run its
    Python, about 0.3 µs a call) and, without argtypes, prebuilt ctypes arguments pass unconverted."""
    function = getattr(ctypes.PyDLL(None, handle=slave.dll._handle), name)
    function.restype = ctypes.c_int
    return function


class StepCalls:
    """One instance's per-step calls with every argument prebuilt.

    Parameters
    ----------
    slave : FMU2Slave
        An instantiated FMU.
    in_vrs, out_vrs : sequence of int
        Value references of the Real inputs set and the Real outputs read each step.
    c_time, c_step : ctypes.c_double
        The step's time and size (s), which the caller sets before each `fused_step`.

    Attributes
    ----------
    set_real, get_real, do_step
        fmi2SetReal(component, in_vr, c_n_in, in_values), fmi2GetReal(component, out_vr,
        c_n_out, out_values), fmi2DoStep(component, t, h, fmi2True) (argtypes for the doubles).
    fused_step
        This product's FMUs (their guard library, fmi2_guard.c) take the three calls of a step
        as one, `fused_step(*fused_args)`, saving two ctypes calls per step; None for other
        FMUs. On a status > warning, `failed_call.value` is 0, 1, 2 for set, doStep, get.
    in_pack, out_view
        `in_pack(in_values, 0, *inputs)` fills the input buffer and `out_view.tolist()` reads
        the output buffer, one C loop each (several times faster than element by element
        through the ctypes arrays); out_view is None without outputs.
    """

    __slots__ = ("n_in", "n_out", "in_vr", "in_values", "in_pack", "out_vr", "out_values", "out_view", "component",
                 "c_n_in", "c_n_out", "set_real", "get_real", "do_step", "fused_step", "failed_call", "fused_args")

    def __init__(self, slave: FMU2Slave, in_vrs, out_vrs, c_time: ctypes.c_double, c_step: ctypes.c_double):
        n_in, n_out = len(in_vrs), len(out_vrs)
        self.n_in, self.n_out = n_in, n_out
        self.in_vr = (ctypes.c_uint * n_in)(*in_vrs)
        self.in_values = (ctypes.c_double * n_in)()
        self.in_pack = struct.Struct(f"{n_in}d").pack_into
        self.out_vr = (ctypes.c_uint * n_out)(*out_vrs)
        self.out_values = (ctypes.c_double * n_out)()
        self.out_view = memoryview(self.out_values).cast("B").cast("d") if n_out else None
        self.component = ctypes.c_void_p(slave.component)
        self.c_n_in, self.c_n_out = ctypes.c_size_t(n_in), ctypes.c_size_t(n_out)
        self.set_real, self.get_real = fast_function(slave, "fmi2SetReal"), fast_function(slave, "fmi2GetReal")
        self.do_step = fast_function(slave, "fmi2DoStep")
        self.do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        try:
            self.fused_step = fast_function(slave, "dynplat_guard_step")
        except AttributeError:
            self.fused_step = None
        self.failed_call = ctypes.c_int()
        self.fused_args = (self.component, self.in_vr, self.c_n_in, self.in_values, c_time, c_step,
                           ctypes.c_int(fmi2True), self.out_vr, self.c_n_out, self.out_values,
                           ctypes.byref(self.failed_call))
