"""A slave's states: the FMI phase it is in, and the FMU state it saves and restores.

The phases are FMI 2.0's co-simulation states as a slave sees them: instantiated,
initialization (from fmi2EnterInitializationMode to fmi2ExitInitializationMode), stepping,
terminated. An FMU state (fmi2GetFMUstate) is everything that evolves, not only the
registered variables: a dictionary of every variable's value, the phase, the start time and
the core, serialized in fmu_state.py's data-only format.

pythonfmu converts states to and from bytes on the slave class (no instance to log to), and a
raise there would end the instance with fmi2Fatal. The guard has already refused bytes that
fail its own header (length, CRC-32, GUID); what a model refuses beyond that (bytes crafted to
pass it) decodes to a `RefusedState`, which the slave's fmi2SetFMUstate reports as fmi2Error.
"""
from __future__ import annotations

import math

from . import fmu_state
from .ports import BOOLEAN, INTEGER, REAL, STRING

INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = "instantiated", "initialization", "stepping", "terminated"
PHASES = (INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED)
KEYS = {"values", "phase", "start_time", "core"}

# The Python types a variable's value may have in a state (a Real's start may be written as an int).
_STATE_TYPES = {REAL: (float, int), INTEGER: (int,), BOOLEAN: (bool,), STRING: (str,)}


class RefusedState:
    """What fmi2DeSerializeFMUstate gives for bytes it refuses: why, and the bytes as given.

    Parameters
    ----------
    reason : str
        Why the bytes were refused.
    data : bytes
        The bytes, as the host gave them.
    """

    __slots__ = ("reason", "data")

    def __init__(self, reason: str, data: bytes):
        self.reason, self.data = reason, data


def to_bytes(state, model_name: str) -> bytes:
    """The serialized bytes of a state (a refused state's bytes as they were given).

    Parameters
    ----------
    state : dict or RefusedState
        What the slave's fmi2GetFMUstate gave, or from_bytes refused.
    model_name : str
        The FMU's model name.
    """
    if type(state) is RefusedState:
        return state.data
    return fmu_state.encode(state, model_name)


def from_bytes(data: bytes, model_name: str, ports: tuple):
    """The state serialized in data, or a RefusedState saying why it is not one of this model's.

    Parameters
    ----------
    data : bytes
        What the host passed to fmi2DeSerializeFMUstate.
    model_name : str
        The FMU's model name.
    ports : tuple of Port
        The model's ports, in value-reference order.
    """
    try:
        state = fmu_state.decode(data, model_name)
        _check(state, ports)
    except fmu_state.StateError as e:
        return RefusedState(str(e), bytes(data))
    return state


def _check(state, ports: tuple) -> None:
    """StateError unless state has the shape a slave with these ports saves."""
    if type(state) is not dict or set(state) != KEYS:
        raise fmu_state.StateError("not a state dictionary with values, phase, start_time and core")
    values = state["values"]
    if type(values) is not list or len(values) != len(ports):
        raise fmu_state.StateError(f"expected a list of {len(ports)} variable values")
    for port, value in zip(ports, values):
        if type(value) not in _STATE_TYPES[port.type]:
            raise fmu_state.StateError(f"value {value!r} of {port.name} is not {port.type}")
    if state["phase"] not in PHASES:
        raise fmu_state.StateError(f"unknown phase {state['phase']!r}")
    if type(state["start_time"]) is not float or not math.isfinite(state["start_time"]):
        raise fmu_state.StateError(f"start time {state['start_time']!r} is not a finite float")
