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

Reuse: inside `reusing_instances()` (a sweep's worker runs each case in one), `close` keeps
a terminated instance instead of freeing it, and a later `load` and `instantiate` of the same
FMU folder, GUID and instance name take it back through fmi2Reset (which gives pythonfmu a new
slave object), saving the library look-up and fmi2Instantiate. Only this product's FMUs are
kept (their guard library exports dynplat_guard_step): another FMU's fmi2Reset may keep state
that a fresh instance would not have, so its instances are freed as outside. An instance that
failed to terminate or reset is freed, and one whose logging set-up (componentEnvironment,
loggingOn) differs is instantiated anew: the FMU keeps those of its first fmi2Instantiate. The
kept instances are freed when the process exits.

Stepping: step_calls.py prebuilds an instance's per-step calls for a loop that calls the C
functions itself. instance.py's `Instance` is the one instance class over this module.
"""
from __future__ import annotations

import atexit
import ctypes
import itertools
import os
from contextlib import contextmanager
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)   # fmi2Status
STATUS = ("OK", "warning", "discard", "error", "fatal", "pending")

_proxy_logger = None  # the Python logger fmpy's proxy calls now
_reusing = [False]    # inside reusing_instances()
# (folder, GUID, instance name) -> terminated instances; each has `dynplat_logging`, the
# (componentEnvironment, loggingOn) of its fmi2Instantiate, and `dynplat_kept` True until reset.
_kept: dict[tuple, list[FMU2Slave]] = {}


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
        """The messages of one instance.

        Parameters
        ----------
        env : int
            Its componentEnvironment (`callbacks`).
        min_status : int
            The lowest FMI status returned (OK ... FATAL).
        """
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
    guid = md.guid if guid is None else guid
    if _reusing[0]:
        kept = _kept.get((str(directory), guid, name))
        if kept:
            return kept.pop()
    return FMU2Slave(guid=guid, unzipDirectory=str(directory), modelIdentifier=md.coSimulation.modelIdentifier,
                     instanceName=name)


def instantiate(slave: FMU2Slave, callbacks: fmi2CallbackFunctions | None = None, logging_on: bool = False) -> None:
    """fmi2Instantiate a loaded `slave`, or fmi2Reset a kept instance that `load` handed out (see
    the module's "Reuse").

    Parameters
    ----------
    slave : FMU2Slave
        The loaded FMU (load).
    callbacks : fmi2CallbackFunctions or None
        The logger and memory callbacks (None: fmpy's, which print to the console).
    logging_on : bool
        fmi2Instantiate's loggingOn.

    Raises
    ------
    InstantiationError
        When the FMU returns NULL (what it logged went to the callbacks' logger).
    """
    if getattr(slave, "dynplat_kept", False):
        slave.dynplat_kept = False
        if slave.dynplat_logging == (_environment(callbacks), bool(logging_on)):
            try:
                slave.reset()
                return
            except Exception:  # noqa: BLE001 - fmpy's bare Exception for a refused reset: a new instance
                pass
        free_instance(slave)
    try:
        slave.instantiate(callbacks=callbacks, loggingOn=logging_on)
    except Exception:  # noqa: BLE001 - fmpy raises a bare Exception for a NULL instance
        raise InstantiationError("fmi2Instantiate returned NULL") from None
    slave.dynplat_logging = (_environment(callbacks), bool(logging_on))
    _release_pythonfmu_state_at_exit(slave.dll)


_released_libraries: set[int] = set()   # handles of plain pythonfmu libraries released at exit


def _release_pythonfmu_state_at_exit(library: ctypes.CDLL) -> None:
    """pythonfmu 0.7 frees its interpreter state twice at process exit: a C++ static destructor,
    then an ELF destructor on the freed pointer, a heap corruption that aborts the process now and
    then ("corrupted double-linked list": a vendor's plain pythonfmu vessel FMU under `dynplat
    simulate`). The product's FMUs do not: their guard releases the state once, early, through
    pythonfmu's own finalizePythonInterpreter (guard/interpreter.c), and exports no such symbol.
    For any other library that does, this process does the same from an atexit handler, which
    runs before the C++ destructors; in a Python host the release ends no interpreter (pythonfmu
    finalizes only one it started)."""
    if not hasattr(library, "finalizePythonInterpreter") or library._handle in _released_libraries:
        return
    _released_libraries.add(library._handle)
    path = library._name

    def release() -> None:
        try:   # only a library still mapped: fmpy may have unloaded it (RTLD_NOLOAD loads nothing)
            mapped = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:
            return
        mapped.finalizePythonInterpreter.argtypes, mapped.finalizePythonInterpreter.restype = [], None
        mapped.finalizePythonInterpreter()

    atexit.register(release)


def _environment(callbacks: fmi2CallbackFunctions | None) -> int | None:
    return None if callbacks is None else callbacks.componentEnvironment


@contextmanager
def reusing_instances():
    """Within it, `close` keeps instances for later runs and `load` hands them out again (this
    process only; see the module's "Reuse")."""
    before, _reusing[0] = _reusing[0], True
    try:
        yield
    finally:
        _reusing[0] = before


def free_kept_instances() -> None:
    """Free every kept instance and unload its library."""
    for slaves in _kept.values():
        while slaves:
            slave = slaves.pop()
            free_instance(slave)
            slave.freeLibrary()
            slave.dll = None


atexit.register(free_kept_instances)


def open_instance(directory: str | Path, md, name: str, callbacks: fmi2CallbackFunctions | None = None,
                  guid: str | None = None, logging_on: bool = False) -> FMU2Slave:
    """`load` and `instantiate` in one: an FMU2Slave with its instance.

    Parameters
    ----------
    directory : str or Path
        The extracted FMU.
    md : fmpy ModelDescription
        Its model description.
    name : str
        The instance name.
    callbacks : fmi2CallbackFunctions or None
        As for instantiate.
    guid : str or None
        The GUID passed to fmi2Instantiate (None: the model description's).
    logging_on : bool
        fmi2Instantiate's loggingOn.
    """
    slave = load(directory, md, name, guid)
    instantiate(slave, callbacks, logging_on)
    return slave


def free_instance(slave: FMU2Slave) -> None:
    """fmi2FreeInstance, keeping the library loaded (a pythonfmu library stays mapped anyway).

    Parameters
    ----------
    slave : FMU2Slave
        The instance.
    """
    slave.fmi2FreeInstance(slave.component)
    slave.component = None


def close(slave: FMU2Slave) -> None:
    """Terminate and free the instance (if any) and unload the library; safe to call twice.
    Inside `reusing_instances()` an instance that terminates is kept instead.

    Parameters
    ----------
    slave : FMU2Slave
        The instance.
    """
    if getattr(slave, "dynplat_kept", False):   # handed out by `load`, never reset: keep it again
        _keep(slave)
        return
    if slave.component is not None:
        try:
            slave.terminate()
            terminated = True
        except Exception:  # noqa: BLE001 - an FMU that failed may refuse to terminate; free it anyway
            terminated = False
        ours = hasattr(slave.dll, "dynplat_guard_step")   # see the module's "Reuse"
        if terminated and _reusing[0] and ours and hasattr(slave, "dynplat_logging"):
            slave.dynplat_kept = True
            _keep(slave)
            return
        free_instance(slave)
    if slave.dll is not None:
        slave.freeLibrary()
        slave.dll = None


def _keep(slave: FMU2Slave) -> None:
    kept = _kept.setdefault((slave.unzipDirectory, slave.guid, slave.instanceName), [])
    if all(k is not slave for k in kept):
        kept.append(slave)
