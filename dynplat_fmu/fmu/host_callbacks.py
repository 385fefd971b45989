"""The fmi2CallbackFunctions a Python host built on fmpy hands to fmi2Instantiate.

fmpy's C proxy printf-formats messages like a real host and calls one Python logger for the
whole process: the one of the callbacks it was last given (`addLoggerProxy`). It keeps only
that logger's address, so this module keeps the logger itself alive until it is replaced,
and a host that is done hands the proxy back to fmpy's console printer
(`restore_console_logger`): FMUs instantiated with fmpy's default callbacks (simulate_fmu,
simulate_ssp) log through the same proxy, and a freed logger would crash their next message.
"""
from __future__ import annotations

import ctypes

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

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
    """Callbacks with `logger` (an fmi2CallbackLoggerTYPE) and fmpy's memory functions.

    `environment` (componentEnvironment) is what tells instances apart, since the proxy has
    one logger for all. Keep the returned object alive as long as the instance: the FMU holds
    a pointer to it.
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
