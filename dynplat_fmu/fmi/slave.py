"""The FMI glue shared by every dynplat FMU: a pythonfmu slave driven by a port table.

A concrete slave declares PARAMETERS, INPUTS and OUTPUTS (value references follow that
order, so inputs and outputs are contiguous slices of one value list) and implements
`create`, `initial_outputs` and `advance`; it holds no FMI logic of its own.

Errors are reported by logging with status fmi2Error and returning normally: the guard
library in front of pythonfmu's binary turns such a call into fmi2Error (pythonfmu alone
can only return fmi2OK, fmi2Discard or fmi2Fatal). A rejected value leaves the previous one
in place, so nothing already computed is lost. Warnings the core raises while it is built or
redesigned for a new step (a filter cut-off lowered below Nyquist) are logged as fmi2Warning.

The Real inputs and outputs are also kept in two C arrays shared with the guard (its "shared
Real store"), so that a host's fmi2SetReal and fmi2GetReal on them need no Python call: the
slave reads its inputs from the array when it steps or is asked in Python, and writes its
outputs there whenever they change. The Python list `_values` stays the slave's own store.

Value references arrive from pythonfmu as a signed C int, so a reference of 2^31 or more is a
negative Python int: every access checks that each reference names a variable and refuses
the others with fmi2Error, naming the reference as the host passed it (unsigned).

Serialized FMU states use the data-only format of fmu_state.py.
"""
from __future__ import annotations

import copy
import ctypes
import functools
import math
import os
import struct
import sys
import warnings
from pathlib import Path

from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real, String

from .. import __version__
from . import fmu_state
from .ports import BOOLEAN, INTEGER, REAL, STRING, Port

_VARIABLE_CLASS = {REAL: Real, INTEGER: Integer, BOOLEAN: Boolean, STRING: String}
_PYTHON_TYPE = {REAL: float, INTEGER: int, BOOLEAN: bool, STRING: str}
_INSTANTIATED, _INITIALIZATION, _STEPPING, _TERMINATED = "instantiated", "initialization", "stepping", "terminated"
_PHASES = (_INSTANTIATED, _INITIALIZATION, _STEPPING, _TERMINATED)


class DynplatSlave(Fmi2Slave):
    """Base of the product's slaves. Subclasses set the class attributes below."""

    MODEL_NAME: str = ""
    DESCRIPTION: str = ""
    PARAMETERS: tuple[Port, ...] = ()
    INPUTS: tuple[Port, ...] = ()
    OUTPUTS: tuple[Port, ...] = ()
    DEFAULT_STEP = 1.0 / 1500.0
    # "start": FMI's usual reading, inputs set before doStep(t, h) hold over [t, t + h).
    # "end": the inputs are the sample at t + h (sampled controller blocks, controllers.py).
    INPUT_SAMPLING = "start"

    author = "dynplat-fmu"
    license = "MIT"

    @classmethod
    def ports(cls) -> tuple[Port, ...]:
        return cls.PARAMETERS + cls.INPUTS + cls.OUTPUTS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu inserts the resources folder at the front of sys.path on every fmi2Instantiate,
        # only to import the entry module, which then stays in sys.modules with everything it needs.
        while self.resources and self.resources in sys.path:
            sys.path.remove(self.resources)
        cls = type(self)
        self.modelName = cls.MODEL_NAME
        self.description = cls.DESCRIPTION
        self.version = __version__
        ports = cls.ports()
        self._ports = ports
        self._values = [p.start if p.start is not None else _PYTHON_TYPE[p.type]() for p in ports]
        self._inputs = slice(len(cls.PARAMETERS), len(cls.PARAMETERS) + len(cls.INPUTS))
        self._outputs = slice(self._inputs.stop, len(ports))
        self._phase = _INSTANTIATED
        self._start_time = 0.0
        self.core = None
        self._real_inputs = frozenset(vr for vr in range(self._inputs.start, self._inputs.stop)
                                      if ports[vr].type == REAL)
        self._real_vrs = frozenset(vr for vr, p in enumerate(ports) if p.type == REAL)
        self._fast_set = (None, None, ())   # set_real's last (vrs, slice or None, range checks)
        self._fast_get = (None, None)       # get_real's last (vrs, slice or None)
        self._shared = None                 # the store shared with the guard (_share), or None
        for port in ports:
            variable = _VARIABLE_CLASS[port.type](
                port.name, causality=getattr(Fmi2Causality, port.causality),
                variability=getattr(Fmi2Variability, port.variability), description=port.description,
                getter=_unused, setter=_unused)
            self.register_variable(variable)

    # -- what a concrete slave implements ------------------------------------------------
    def create(self, parameters: dict) -> None:
        """Build self.core from parameter values by name; raise ValueError for bad ones."""
        raise NotImplementedError

    def initial_outputs(self, inputs: list) -> list:
        """Outputs at the start time, in OUTPUTS order."""
        raise NotImplementedError

    def advance(self, t: float, h: float, inputs: list):
        """Advance from t to t + h with inputs held; return the outputs at t + h (a list or
        tuple in OUTPUTS order)."""
        raise NotImplementedError

    # -- FMI life cycle ------------------------------------------------------------------
    def _error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def _warning(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.warning)

    def logging_warnings(self, action, *args):
        """action(*args), with the Python warnings it raises logged as FMI warnings. Only
        for rare calls (build, redesign): catching warnings costs microseconds."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = action(*args)
        for message in dict.fromkeys(str(warning.message) for warning in caught):  # once each, in order
            self._warning(message)
        return result

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # pythonfmu 0.7 passes the start time only; the stop time and tolerance are the guard's to check.
        if not math.isfinite(start_time):
            self._error(f"fmi2SetupExperiment: start time {start_time} is not finite; refused")
            return
        self._start_time = float(start_time)

    def enter_initialization_mode(self, *args):
        if self._phase != _INSTANTIATED:
            self._error(f"fmi2EnterInitializationMode called in state '{self._phase}'")
            return
        self._phase = _INITIALIZATION

    def _compute_initial_outputs(self) -> None:
        """Build the core from the parameters set so far and put the outputs it gives for
        the inputs set so far into the value store; raises ValueError for bad parameters."""
        parameters = {p.name: v for p, v in zip(self._ports, self._values) if p.causality == "parameter"}
        self.logging_warnings(self.create, parameters)
        self._values[self._outputs] = self.initial_outputs(self._values[self._inputs])

    def _initial_outputs_in_initialization_mode(self, vrs) -> None:
        """FMI 2.0: outputs read in Initialization Mode are the initial unknowns, calculated
        from the parameters and inputs set so far (libcosim and Ecos read and pass them on
        before fmi2ExitInitializationMode). Each read builds a fresh core, since any value may
        still change; exit builds the one that steps. A bad parameter is reported at exit."""
        ports = self._ports
        if any(0 <= vr < len(ports) and ports[vr].causality == "output" for vr in vrs):
            try:
                self._compute_initial_outputs()
            except _REFUSALS:
                pass

    def exit_initialization_mode(self):
        if self._phase != _INITIALIZATION:
            self._error(f"fmi2ExitInitializationMode called in state '{self._phase}'")
            return
        try:
            self._compute_initial_outputs()
        except _REFUSALS as e:
            self._error(f"initialisation refused: {_reason(e)}")
            return
        self._phase = _STEPPING
        self._share()

    def do_step(self, current_time, step_size):
        if self._phase != _STEPPING:
            self._error(f"fmi2DoStep called in state '{self._phase}' (initialise first)")
            return True
        if not (math.isfinite(step_size) and step_size > 0.0):
            self._error(f"communication step size {step_size} at t = {current_time} must be finite and > 0")
            return True
        shared = self._shared
        if shared and shared.n_in:
            # What the host set through the guard; not copied into `_values`: every reader of the
            # inputs there (_get, set_real, _get_fmu_state, ...) refreshes them from the store first.
            inputs = shared.read_inputs()
        else:
            inputs = self._values[self._inputs]
        try:
            outputs = self.advance(current_time, step_size, inputs)
        except _REFUSALS as e:
            self._error(f"step at t = {current_time} refused: {_reason(e)}")
            return True
        if not math.isfinite(sum(outputs)):  # some output is not finite (or the sum overflowed): find it
            for port, value in zip(self.OUTPUTS, outputs):
                if port.type == REAL and not math.isfinite(value):
                    self._error(f"output {port.name} = {value} at t = {current_time + step_size}: "
                                "the model diverged")
                    return True
        self._values[self._outputs] = outputs
        if shared:
            shared.pack_outputs(*outputs[:shared.n_out])
        return True

    def terminate(self):
        self._phase = _TERMINATED

    # -- the store shared with the guard (module docstring; fmi2_guard.c) -------------------
    def _share(self):
        """Offer the guard in front of pythonfmu the Real inputs and the leading Real outputs.
        Only the guard's own fmi2ExitInitializationMode accepts; a slave run without it (in
        Python, or in an FMU without the guard) keeps everything in Python."""
        self._shared = None
        if not self.resources:
            return
        library = Path(self.resources).parent / "binaries" / "linux64" / f"{self.MODEL_NAME}.so"
        try:  # RTLD_NOLOAD: only the library the host has already loaded
            share = ctypes.CDLL(str(library), mode=os.RTLD_NOLOAD | os.RTLD_LAZY).dynplat_guard_share
        except (OSError, AttributeError):
            return
        ports, values = self._ports, self._values
        inputs = range(self._inputs.start, self._inputs.stop)
        if any(ports[vr].type != REAL for vr in inputs):
            inputs = range(0)
        n_out = 0
        while self._outputs.start + n_out < self._outputs.stop and ports[self._outputs.start + n_out].type == REAL:
            n_out += 1
        doubles = ctypes.c_double * len(inputs)
        c_inputs = doubles(*[float(values[vr]) for vr in inputs])
        lo = doubles(*[-math.inf if ports[vr].min is None else ports[vr].min for vr in inputs])
        hi = doubles(*[math.inf if ports[vr].max is None else ports[vr].max for vr in inputs])
        c_outputs = (ctypes.c_double * n_out)(*[float(v) for v in values[self._outputs][:n_out]])
        share.restype = ctypes.c_int
        if share(c_inputs, lo, hi, ctypes.c_size_t(len(inputs)), ctypes.c_uint(self._inputs.start), c_outputs,
                 ctypes.c_size_t(n_out), ctypes.c_uint(self._outputs.start)):
            self._shared = _SharedStore(c_inputs, lo, hi, c_outputs)

    def _read_shared(self):
        """The inputs the host set through the guard, into `_values`."""
        shared = self._shared
        if shared and shared.n_in:
            self._values[self._inputs] = shared.read_inputs()

    def _write_shared(self):
        """`_values` (inputs and outputs) into the shared store."""
        shared = self._shared
        if shared:
            if shared.n_in:
                shared.write_inputs(self._values[self._inputs])
            shared.pack_outputs(*self._values[self._outputs][:shared.n_out])

    # -- variable access -----------------------------------------------------------------
    def _get(self, vrs, type_):
        if self._phase == _INITIALIZATION:
            self._initial_outputs_in_initialization_mode(vrs)
        self._read_shared()
        ports, values = self._ports, self._values
        result = []
        for vr in vrs:
            if not 0 <= vr < len(ports):
                self._unknown_reference(vr)
                result.append(_PYTHON_TYPE[type_]())
            elif ports[vr].type != type_:
                self._error(f"variable {ports[vr].name} is {ports[vr].type}, not {type_}")
                result.append(_PYTHON_TYPE[type_]())
            else:
                result.append(values[vr])
        return result

    def _set(self, vrs, values, type_):
        self._read_shared()
        self._set_values(vrs, values, type_)
        self._write_shared()

    def _set_values(self, vrs, values, type_):
        ports, store, phase = self._ports, self._values, self._phase
        for vr, value in zip(vrs, values):
            if not 0 <= vr < len(ports):
                self._unknown_reference(vr)
                continue
            port = ports[vr]
            if port.type != type_:
                self._error(f"variable {port.name} is {port.type}, not {type_}")
            elif port.causality == "output":
                self._error(f"output {port.name} cannot be set")
            elif port.causality == "parameter" and phase not in (_INSTANTIATED, _INITIALIZATION):
                self._error(f"parameter {port.name} is fixed and cannot be set after initialisation "
                            f"(value {value!r} refused)")
            elif type_ == REAL and not math.isfinite(value):
                self._error(f"{port.name} = {value} is not finite; value refused")
            elif port.min is not None and value < port.min:
                self._error(f"{port.name} = {value} is below its minimum {port.min}; value refused")
            elif port.max is not None and value > port.max:
                self._error(f"{port.name} = {value} is above its maximum {port.max}; value refused")
            else:
                store[vr] = value

    def _unknown_reference(self, vr):
        self._error(f"value reference {vr % 2 ** 32} is unknown (this model has {len(self._ports)} variables, "
                    f"references 0 to {len(self._ports) - 1}); refused")

    # pythonfmu calls get_real and set_real once per FMI call with fresh lists; a master repeats
    # the same value references every step. The last such list is remembered with how to
    # serve it (a slice when the references are consecutive), so the checks per value run once.
    @staticmethod
    def _plan(vrs):
        """slice(first, last + 1) for consecutive ascending references, else None."""
        return slice(vrs[0], vrs[-1] + 1) if vrs and vrs[-1] - vrs[0] == len(vrs) - 1 and vrs == sorted(vrs) else None

    def get_real(self, vrs):
        if self._phase == _INITIALIZATION:
            return self._get(vrs, REAL)
        known, plan = self._fast_get
        if vrs != known:
            if not self._real_vrs.issuperset(vrs):
                return self._get(vrs, REAL)
            known, plan = self._fast_get = (list(vrs), self._plan(vrs))
        self._read_shared()
        values = self._values
        return values[plan] if plan is not None else [values[vr] for vr in vrs]

    def get_integer(self, vrs):
        return self._get(vrs, INTEGER)

    def get_boolean(self, vrs):
        return self._get(vrs, BOOLEAN)

    def get_string(self, vrs):
        return self._get(vrs, STRING)

    def set_real(self, vrs, values):
        known, plan, ranges = self._fast_set
        if vrs != known:
            if not self._real_inputs.issuperset(vrs):
                return self._set(vrs, values, REAL)
            ports = self._ports
            ranges = tuple((j, -math.inf if ports[vr].min is None else ports[vr].min,
                            math.inf if ports[vr].max is None else ports[vr].max)
                           for j, vr in enumerate(vrs) if ports[vr].min is not None or ports[vr].max is not None)
            known, plan, ranges = self._fast_set = (list(vrs), self._plan(vrs), ranges)
        # A value that is not finite (or a sum that overflowed) or out of range: _set checks each
        # value, reports and refuses the bad ones.
        if not math.isfinite(sum(values)) or ranges and any(not lo <= values[j] <= hi for j, lo, hi in ranges):
            return self._set(vrs, values, REAL)
        self._read_shared()
        store = self._values
        if plan is not None:
            store[plan] = values
        else:
            for vr, value in zip(vrs, values):
                store[vr] = value
        self._write_shared()

    def set_integer(self, vrs, values):
        self._set(vrs, values, INTEGER)

    def set_boolean(self, vrs, values):
        self._set(vrs, [bool(v) for v in values], BOOLEAN)

    def set_string(self, vrs, values):
        self._set(vrs, values, STRING)

    # -- FMU state: everything that evolves, not only the registered variables ------------
    def _get_fmu_state(self):
        self._read_shared()
        return copy.deepcopy({"values": self._values, "phase": self._phase,
                              "start_time": self._start_time, "core": self.core})

    def _set_fmu_state(self, state):
        if type(state) is _RefusedState:
            self._error(f"fmi2SetFMUstate: the state given to fmi2DeSerializeFMUstate was refused: {state.reason}; "
                        "the instance keeps its current state")
            return
        state = copy.deepcopy(state)
        self._values, self._phase = state["values"], state["phase"]
        self._start_time, self.core = state["start_time"], state["core"]
        self._write_shared()

    # pythonfmu calls these two on the class (no instance to log to), and a raise there would
    # end the instance with fmi2Fatal. The guard has already refused bytes that fail its own
    # header (length, CRC-32, GUID); what this model refuses beyond that (bytes crafted to pass
    # it) decodes to a _RefusedState, which fmi2SetFMUstate reports as fmi2Error.
    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        if type(state) is _RefusedState:
            return state.data
        return fmu_state.encode(state, cls.MODEL_NAME)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        try:
            state = fmu_state.decode(data, cls.MODEL_NAME)
            cls._check_state(state)
        except fmu_state.StateError as e:
            return _RefusedState(str(e), bytes(data))
        return state

    @classmethod
    def _check_state(cls, state) -> None:
        """StateError unless state has the shape _get_fmu_state gives this model."""
        if type(state) is not dict or set(state) != {"values", "phase", "start_time", "core"}:
            raise fmu_state.StateError("not a state dictionary with values, phase, start_time and core")
        ports, values = cls.ports(), state["values"]
        if type(values) is not list or len(values) != len(ports):
            raise fmu_state.StateError(f"expected a list of {len(ports)} variable values")
        for port, value in zip(ports, values):
            if type(value) not in _STATE_TYPES[port.type]:
                raise fmu_state.StateError(f"value {value!r} of {port.name} is not {port.type}")
        if state["phase"] not in _PHASES:
            raise fmu_state.StateError(f"unknown phase {state['phase']!r}")
        if type(state["start_time"]) is not float or not math.isfinite(state["start_time"]):
            raise fmu_state.StateError(f"start time {state['start_time']!r} is not a finite float")


# The Python types a variable's value may have in a state (a Real's start may be written as an int).
_STATE_TYPES = {REAL: (float, int), INTEGER: (int,), BOOLEAN: (bool,), STRING: (str,)}


class _RefusedState:
    """What fmi2DeSerializeFMUstate gives for bytes it refuses: why, and the bytes as given."""

    __slots__ = ("reason", "data")

    def __init__(self, reason: str, data: bytes):
        self.reason, self.data = reason, data


# What a core raises for values it cannot work with: ValueError for what it checks, ArithmeticError
# (overflow, division by zero) for extremes nobody foresaw, e.g. a step from t = -1e300. Either is
# reported as fmi2Error naming the call; raised through pythonfmu it would be fmi2Fatal and end
# the instance.
_REFUSALS = (ValueError, ArithmeticError)


def _reason(error: Exception) -> str:
    return str(error) if isinstance(error, ValueError) else f"{type(error).__name__} ({error}) in the model"


class _SharedStore:
    """The C arrays a slave shares with the guard (the guard keeps pointers into them, so
    they live as long as the slave) and fast copies in and out of them."""

    __slots__ = ("arrays", "n_in", "n_out", "read_inputs", "pack_outputs", "_pack_inputs", "_inputs")

    def __init__(self, inputs, lo, hi, outputs):
        self.arrays = (inputs, lo, hi, outputs)
        self._inputs = inputs
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.read_inputs = memoryview(inputs).cast("B").cast("d").tolist if self.n_in else list
        self._pack_inputs = struct.Struct(f"{self.n_in}d").pack_into
        # pack_outputs(*values): the n_out leading Real outputs into the array (no Python frame per step).
        self.pack_outputs = functools.partial(struct.Struct(f"{self.n_out}d").pack_into, outputs, 0)

    def write_inputs(self, values):
        self._pack_inputs(self._inputs, 0, *values)


def changed_step(h: float, designed_for: float) -> bool:
    """Whether a communication step differs from the one the filters were designed for.

    Hosts with an integer clock (libcosim: nanoseconds) pass steps that differ from one
    another in the last bits; redesigning the filters for those would restart them every
    step, so a relative difference below 1e-9 counts as the same step.
    """
    return abs(h - designed_for) > 1e-9 * designed_for


def restore_namespace_reference(namespace: dict) -> None:
    """Give back the reference to an FMU entry module's namespace that pythonfmu 0.7 releases.

    Its loader DECREFs the borrowed PyModule_GetDict result once per fmi2Instantiate, so
    without this the namespace is freed after a few instances (crash or "module has no
    attribute"). The entry module calls it each time the loader executes it (build/fmu.py).
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))


def _unused(*_):
    """pythonfmu wants accessors per variable; DynplatSlave overrides the bulk accessors instead."""
    raise AssertionError("per-variable accessors are not used")
