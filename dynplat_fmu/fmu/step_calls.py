"""An instance's per-step FMI calls with every argument prebuilt, for a loop that calls the FMU's
C functions itself (the master's, master/wiring.py): set the Real inputs, doStep, get the Real
outputs, as one call into this product's FMUs (their guard library's dynplat_guard_step,
guard/step.c) and as the same three calls into any other; and the reads of a recorded row.

Through a PyDLL view of the library the calling thread keeps the GIL and prebuilt ctypes
arguments pass unconverted (`fast_function`); a struct of the fused step's arguments is built
once so that ctypes converts one pointer per step instead of eleven arguments.
"""
from __future__ import annotations

import ctypes
import struct

from fmpy.fmi2 import FMU2Slave, fmi2True

from .host import OK, WARNING


def fast_function(slave: FMU2Slave, name: str):
    """The FMU's C function `name` (returning fmi2Status) through a PyDLL view of its library:
    the calling thread keeps the GIL (a pythonfmu FMU would take it straight back to run its
    Python, about 0.3 µs a call) and, without argtypes, prebuilt ctypes arguments pass unconverted.

    Parameters
    ----------
    slave : FMU2Slave
        The instance whose library it is.
    name : str
        The function, e.g. "fmi2DoStep".
    """
    function = getattr(ctypes.PyDLL(None, handle=slave.dll._handle), name)
    function.restype = ctypes.c_int
    return function


_GETTERS = {"Real": ("fmi2GetReal", ctypes.c_double), "Integer": ("fmi2GetInteger", ctypes.c_int),
            "Enumeration": ("fmi2GetInteger", ctypes.c_int), "Boolean": ("fmi2GetBoolean", ctypes.c_int)}


def prebuilt_get(slave: FMU2Slave, type_: str, vrs) -> tuple:
    """fmi2GetReal, fmi2GetInteger or fmi2GetBoolean of `vrs` with its arguments prebuilt:
    (function, its FMI name, *arguments); `function(*arguments)` returns the fmi2Status and
    leaves the values in the last argument, a ctypes array.

    Parameters
    ----------
    slave : FMU2Slave
        An instantiated FMU.
    type_ : str
        The variables' FMI type (not String).
    vrs : sequence of int
        Their value references.
    """
    name, c_type = _GETTERS[type_]
    return (fast_function(slave, name), name, ctypes.c_void_p(slave.component), (ctypes.c_uint * len(vrs))(*vrs),
            ctypes.c_size_t(len(vrs)), (c_type * len(vrs))())


class _GuardStepArguments(ctypes.Structure):
    """dynplat_guard_step's arguments, as guard/step.c's GuardStepArguments (t and h by address)."""
    _fields_ = [("c", ctypes.c_void_p), ("in_vr", ctypes.c_void_p), ("n_in", ctypes.c_size_t),
                ("values_in", ctypes.c_void_p), ("t", ctypes.c_void_p), ("h", ctypes.c_void_p),
                ("no_set_prior", ctypes.c_int), ("out_vr", ctypes.c_void_p), ("n_out", ctypes.c_size_t),
                ("values_out", ctypes.c_void_p), ("failed", ctypes.c_void_p)]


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
        The three calls of a step as one, `fused_step(*fused_args)`: set the inputs, doStep at
        c_time for c_step, get the outputs, stopping at the first status > warning, whose
        call `failed_call.value` names (0, 1, 2 for set, doStep, get). This product's FMUs
        make it one C call (their guard library, guard/step.c), saving two ctypes calls per
        step: fused_args is one pointer to a prebuilt struct of the eleven arguments
        (dynplat_guard_step_packed), or the eleven themselves for an FMU built before it. For
        any other FMU it is `three_calls`, the same three calls made from here.
    in_pack, out_view
        `in_pack(in_values, 0, *inputs)` fills the input buffer and `out_view.tolist()` reads
        the output buffer, one C loop each (several times faster than element by element
        through the ctypes arrays); out_view is None without outputs.
    """

    __slots__ = ("n_in", "n_out", "in_vr", "in_values", "in_pack", "out_vr", "out_values", "out_view", "component",
                 "c_n_in", "c_n_out", "set_real", "get_real", "do_step", "fused_step", "failed_call",
                 "fused_args", "_arguments", "_time", "_step")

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
        self.failed_call = ctypes.c_int()
        arguments = (self.component, self.in_vr, self.c_n_in, self.in_values, c_time, c_step,
                     ctypes.c_int(fmi2True), self.out_vr, self.c_n_out, self.out_values,
                     ctypes.byref(self.failed_call))
        self._arguments = arguments   # the packed struct below points into these: they live as long as it
        self._time, self._step = c_time, c_step
        try:  # one prebuilt struct: ctypes converts one pointer per call instead of eleven arguments
            self.fused_step = fast_function(slave, "dynplat_guard_step_packed")
            address = ctypes.addressof
            packed = _GuardStepArguments(slave.component, address(self.in_vr), n_in, address(self.in_values),
                                         address(c_time), address(c_step), fmi2True, address(self.out_vr), n_out,
                                         address(self.out_values), address(self.failed_call))
            self.fused_args = (ctypes.byref(packed),)
        except AttributeError:  # an FMU built before the packed call: the eleven arguments
            try:
                self.fused_step, self.fused_args = fast_function(slave, "dynplat_guard_step"), arguments
            except AttributeError:
                self.fused_step, self.fused_args = self.three_calls, ()

    def set_inputs(self) -> int:
        """fmi2SetReal of the input buffer; its status (OK without inputs)."""
        return self.set_real(self.component, self.in_vr, self.c_n_in, self.in_values) if self.n_in else OK

    def get_outputs(self) -> int:
        """fmi2GetReal into the output buffer; its status (OK without outputs)."""
        return self.get_real(self.component, self.out_vr, self.c_n_out, self.out_values) if self.n_out else OK

    def three_calls(self) -> int:
        """fused_step's contract (guard/step.c's dynplat_guard_step) as three calls into an FMU
        without this product's guard: set, doStep, get, stopping at the first status worse than
        warning with `failed_call` naming it, else `failed_call` -1; returns the worst status."""
        failed = self.failed_call
        failed.value = 0
        worst = self.set_inputs()
        if worst > WARNING:
            return worst
        failed.value = 1
        status = self.do_step(self.component, self._time.value, self._step.value, fmi2True)
        if status > WARNING:
            return status
        worst = max(worst, status)
        failed.value = 2
        status = self.get_outputs()
        if status > WARNING:
            return status
        failed.value = -1
        return max(worst, status)
