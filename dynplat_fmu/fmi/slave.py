"""The FMI glue shared by every dynplat FMU: a pythonfmu slave driven by a port table.

A concrete slave declares PARAMETERS, INPUTS and OUTPUTS (value references follow that
order, so inputs and outputs are contiguous slices of one value list) and implements
`create`, `initial_outputs` and `advance`; it holds no FMI logic of its own.

Errors are reported by logging with status fmi2Error and returning normally: the guard
library in front of pythonfmu's binary turns such a call into fmi2Error (pythonfmu alone
can only return fmi2OK, fmi2Discard or fmi2Fatal). A rejected value leaves the previous one
in place, so nothing already computed is lost. Warnings the core raises while it is built or
redesigned for a new step (a filter cut-off lowered below Nyquist) are logged as fmi2Warning.

Every value is kept in one store (value_store.py's `Values`: read, write, the inputs, set the
outputs), one copy of each. What only makes it faster is in fast_path.py (`_fast`, None when switched off)
and used at three places, marked "fast path": get_real and set_real of Reals remember their
references, and fmi2ExitInitializationMode may hand the store to the guard
(fast_path.SharedValues).

Value references arrive from pythonfmu as a signed C int, so a reference of 2^31 or more is a
negative Python int: every access checks that each reference names a variable and refuses
the others with fmi2Error, naming the reference as the host passed it (unsigned).

The phases and the FMU state a slave saves and restores are slave_state.py's; serialized, in
the data-only format of fmu_state.py.
"""
from __future__ import annotations

import copy
import ctypes
import itertools
import math
import sys
import warnings

from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave

from .._version import __version__
from . import fast_path, slave_state
from .ports import BOOLEAN, INTEGER, REAL, STRING, Port, pythonfmu_variable
from .slave_state import INITIALIZATION, INSTANTIATED, STEPPING, TERMINATED, RefusedState
from .value_store import Values

_PYTHON_TYPE = {REAL: float, INTEGER: int, BOOLEAN: bool, STRING: str}


class DynplatSlave(Fmi2Slave):
    """Base of the product's slaves. Subclasses set the class attributes below.

    A concrete slave implements the template hooks create, initial_outputs and advance,
    documented here. The FMI 2.0 functions pythonfmu calls, setup_experiment,
    enter_initialization_mode, exit_initialization_mode, do_step, terminate, get_real,
    get_integer, get_boolean, get_string, set_real, set_integer, set_boolean and set_string,
    take the arguments the standard documents for the function of that name (do_step's
    current_time and step_size, s; vrs, value references; values in the variables' units).

    Parameters
    ----------
    **kwargs
        pythonfmu's instantiation arguments (instance_name, resources, ...), passed on to
        Fmi2Slave.
    """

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
        """Every port, in value-reference order: PARAMETERS, INPUTS, OUTPUTS."""
        return cls.PARAMETERS + cls.INPUTS + cls.OUTPUTS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu inserts the resources folder at the front of sys.path on every fmi2Instantiate,
        # only to import the entry module, which then stays in sys.modules with everything it needs.
        while self.resources and self.resources in sys.path:
            sys.path.remove(self.resources)
        # pythonfmu's C++ fetches the log queue through this method after every FMI call: the same
        # list each time (pythonfmu only appends to it and empties it), so a C callable answers
        # without the Python frame of Fmi2Slave._get_log_queue.
        self._get_log_queue = itertools.repeat(self.log_queue).__next__
        cls = type(self)
        self.modelName = cls.MODEL_NAME
        self.description = cls.DESCRIPTION
        self.version = __version__
        ports = cls.ports()
        self._ports = ports
        self._inputs = slice(len(cls.PARAMETERS), len(cls.PARAMETERS) + len(cls.INPUTS))
        self._outputs = slice(self._inputs.stop, len(ports))
        self._values = Values([p.start if p.start is not None else _PYTHON_TYPE[p.type]() for p in ports],
                              self._inputs, self._outputs)
        self._phase = INSTANTIATED
        self._start_time = 0.0
        self.core = None
        self._fast = fast_path.FastPath(ports, self._inputs, self._outputs) if fast_path.switched_on() else None
        for port in ports:
            self.register_variable(pythonfmu_variable(port))

    # -- what a concrete slave implements ------------------------------------------------
    def create(self, parameters: dict) -> None:
        """Build self.core from the parameter values; raise ValueError for bad ones.

        Parameters
        ----------
        parameters : dict
            Parameter port name -> value, in the port's unit.
        """
        raise NotImplementedError

    def initial_outputs(self, inputs: list) -> list:
        """The outputs at the start time, in OUTPUTS order.

        Parameters
        ----------
        inputs : list
            The inputs' values at the start time, in INPUTS order.
        """
        raise NotImplementedError

    def advance(self, t: float, h: float, inputs: list):
        """Advance from t to t + h with the inputs held; return the outputs at t + h (a list or
        tuple in OUTPUTS order).

        Parameters
        ----------
        t : float
            The step's start time, s.
        h : float
            The communication step, s.
        inputs : list
            The inputs' values, in INPUTS order (the sample INPUT_SAMPLING names).
        """
        raise NotImplementedError

    def step_rule(self):
        """(step, form, design step) for the fast path's do_step (fast_path.Stepper): a step of
        the design step size (any size > 0 when it is None) gives the outputs step(...) in the
        form fast_path.AT_END, WITH_STEP or AT_START, the same as advance() for that step; or
        None (every step through advance). The default: advance itself, any step."""
        return self.advance, fast_path.AT_START, None

    # -- FMI life cycle ------------------------------------------------------------------
    def _error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def _warning(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.warning)

    def logging_warnings(self, action, *args):
        """action(*args), with the Python warnings it raises logged as FMI warnings. Only for rare
        calls (build, redesign): catching warnings costs microseconds.

        Parameters
        ----------
        action : callable
            What to call.
        *args
            Its arguments.
        """
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = action(*args)
        for message in dict.fromkeys(str(warning.message) for warning in caught):  # once each, in order
            self._warning(message)
        return result

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: keep the start time; a non-finite one is refused."""
        # pythonfmu 0.7 passes the start time only; the stop time and tolerance are the guard's to check.
        if not math.isfinite(start_time):
            self._error(f"fmi2SetupExperiment: start time {start_time} is not finite; refused")
            return
        self._start_time = float(start_time)

    def enter_initialization_mode(self, *args):
        """fmi2EnterInitializationMode, from the instantiated phase only."""
        if self._phase != INSTANTIATED:
            self._error(f"fmi2EnterInitializationMode called in state '{self._phase}'")
            return
        self._phase = INITIALIZATION

    def _compute_initial_outputs(self) -> None:
        """Build the core from the parameters set so far and put the outputs it gives for
        the inputs set so far into the value store; raises ValueError for bad parameters."""
        parameters = {p.name: v for p, v in zip(self._ports, self._values.read()) if p.causality == "parameter"}
        self.logging_warnings(self.create, parameters)
        self._values.set_outputs(*self.initial_outputs(self._values.inputs()))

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
        """fmi2ExitInitializationMode: build the core and its initial outputs, then step."""
        if self._phase != INITIALIZATION:
            self._error(f"fmi2ExitInitializationMode called in state '{self._phase}'")
            return
        try:
            self._compute_initial_outputs()
        except _REFUSALS as e:
            self._error(f"initialisation refused: {_reason(e)}")
            return
        self._phase = STEPPING
        if self._fast:  # fast path
            self._values = self._fast.share(self._values, self.resources, self.MODEL_NAME)
        self._install_stepper()

    def _install_stepper(self) -> None:
        """Fast path: pythonfmu calls do_step by name, so an instance attribute takes the call
        in the stepping phase (fast_path.Stepper); in any other phase the class's checked do_step."""
        self.__dict__.pop("do_step", None)
        if self._fast and self._phase == STEPPING:
            stepper = self._fast.stepper(self, self.step_rule(), _REFUSALS)
            if stepper is not None:
                self.do_step = stepper

    def do_step(self, current_time, step_size):
        """fmi2DoStep through advance(); refused before initialisation, for a step not > 0 or a
        diverged model."""
        if self._phase != STEPPING:
            self._error(f"fmi2DoStep called in state '{self._phase}' (initialise first)")
            return True
        if not (math.isfinite(step_size) and step_size > 0.0):
            self._error(f"communication step size {step_size} at t = {current_time} must be finite and > 0")
            return True
        values = self._values
        try:
            outputs = self.advance(current_time, step_size, values.inputs())
        except _REFUSALS as e:
            return self._step_refused(current_time, e)
        if not math.isfinite(sum(outputs)) and self._diverged(current_time, step_size, outputs):
            return True
        values.set_outputs(*outputs)
        return True

    def _step_refused(self, current_time, error: Exception) -> bool:
        self._error(f"step at t = {current_time} refused: {_reason(error)}")
        return True

    def _diverged(self, current_time, step_size, outputs) -> bool:
        """Whether a Real output is not finite (their sum is not: it may only have overflowed),
        reported as an error naming it."""
        for port, value in zip(self.OUTPUTS, outputs):
            if port.type == REAL and not math.isfinite(value):
                self._error(f"output {port.name} = {value} at t = {current_time + step_size}: the model diverged")
                return True
        return False

    def terminate(self):
        """fmi2Terminate: no step after it."""
        self._phase = TERMINATED
        self._install_stepper()

    # -- variable access -----------------------------------------------------------------
    def _get(self, vrs, type_):
        if self._phase == INITIALIZATION:
            self._initial_outputs_in_initialization_mode(vrs)
        ports, values = self._ports, self._values.read()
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
        ports, store, phase = self._ports, self._values.read(), self._phase
        for vr, value in zip(vrs, values):
            if not 0 <= vr < len(ports):
                self._unknown_reference(vr)
                continue
            port = ports[vr]
            if port.type != type_:
                self._error(f"variable {port.name} is {port.type}, not {type_}")
            elif port.causality == "output":
                self._error(f"output {port.name} cannot be set")
            elif port.causality == "parameter" and phase not in (INSTANTIATED, INITIALIZATION):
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
        self._values.write(store)

    def _unknown_reference(self, vr):
        self._error(f"value reference {vr % 2 ** 32} is unknown (this model has {len(self._ports)} variables, "
                    f"references 0 to {len(self._ports) - 1}); refused")

    def get_real(self, vrs):
        """fmi2GetReal, checked as get_integer (through the fast path when it knows the references)."""
        fast = self._fast  # fast path
        if fast and self._phase != INITIALIZATION:
            values = fast.get_real(vrs, self._values)
            if values is not None:
                return values
        return self._get(vrs, REAL)

    def get_integer(self, vrs):
        """fmi2GetInteger; like every get, refuses an unknown reference or another type's."""
        return self._get(vrs, INTEGER)

    def get_boolean(self, vrs):
        """fmi2GetBoolean, checked as get_integer."""
        return self._get(vrs, BOOLEAN)

    def get_string(self, vrs):
        """fmi2GetString, checked as get_integer."""
        return self._get(vrs, STRING)

    def set_real(self, vrs, values):
        """fmi2SetReal: each value checked (type, causality, phase, finite, range) or refused."""
        fast = self._fast  # fast path
        if not (fast and fast.set_real(vrs, values, self._values)):
            self._set(vrs, values, REAL)

    def set_integer(self, vrs, values):
        """fmi2SetInteger, each value checked as set_real's."""
        self._set(vrs, values, INTEGER)

    def set_boolean(self, vrs, values):
        """fmi2SetBoolean, each value checked as set_real's."""
        self._set(vrs, [bool(v) for v in values], BOOLEAN)

    def set_string(self, vrs, values):
        """fmi2SetString, each value checked as set_real's."""
        self._set(vrs, values, STRING)

    # -- FMU state: everything that evolves, not only the registered variables ------------
    def _get_fmu_state(self):
        return copy.deepcopy({"values": self._values.read(), "phase": self._phase,
                              "start_time": self._start_time, "core": self.core})

    def _set_fmu_state(self, state):
        if type(state) is RefusedState:
            self._error(f"fmi2SetFMUstate: the state given to fmi2DeSerializeFMUstate was refused: {state.reason}; "
                        "the instance keeps its current state")
            return
        state = copy.deepcopy(state)
        self._values.write(state["values"])
        self._phase, self._start_time, self.core = state["phase"], state["start_time"], state["core"]
        self._install_stepper()   # its step belongs to the core it replaced

    # pythonfmu calls these two on the class (slave_state.py says why they never raise).
    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        return slave_state.to_bytes(state, cls.MODEL_NAME)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        return slave_state.from_bytes(data, cls.MODEL_NAME, cls.ports())


# What a core raises for values it cannot work with: ValueError for what it checks, ArithmeticError
# (overflow, division by zero) for extremes nobody foresaw, e.g. a step from t = -1e300. Either is
# reported as fmi2Error naming the call; raised through pythonfmu it would be fmi2Fatal and end
# the instance.
_REFUSALS = (ValueError, ArithmeticError)


def _reason(error: Exception) -> str:
    return str(error) if isinstance(error, ValueError) else f"{type(error).__name__} ({error}) in the model"


def changed_step(h: float, designed_for: float) -> bool:
    """Whether a communication step differs from the one the filters were designed for.

    Hosts with an integer clock (libcosim: nanoseconds) pass steps that differ from one
    another in the last bits; redesigning the filters for those would restart them every
    step, so a relative difference below 1e-9 counts as the same step.

    Parameters
    ----------
    h : float
        The host's step, s.
    designed_for : float
        The step the model is designed for, s.
    """
    return abs(h - designed_for) > 1e-9 * designed_for


def restore_namespace_reference(namespace: dict) -> None:
    """Give back the reference to an FMU entry module's namespace that pythonfmu 0.7 releases.

    Its loader DECREFs the borrowed PyModule_GetDict result once per fmi2Instantiate, so
    without this the namespace is freed after a few instances (crash or "module has no
    attribute"). The entry module calls it each time the loader executes it (fmu/package.py).

    Parameters
    ----------
    namespace : dict
        The entry module's globals().
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))

