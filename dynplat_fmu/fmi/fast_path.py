"""Speed only: what the slave (slave.py) does faster when the fast path is on. Nothing here
changes what a call returns or refuses; DYNPLAT_FMU_GUARD_FAST_PATH=0 in the environment when
an instance is created switches it off for that instance, as it switches off the guard's
(fmu/guard/store.c), and every access then takes the slave's checked path.

Three parts, which the slave calls through the methods of its `FastPath`:

- `FastPath.get_real` / `set_real`: pythonfmu calls these once per FMI call with fresh lists,
  and a master repeats the same value references every step. The last such list is remembered
  with how to serve it (a slice when the references are consecutive), so the checks per
  reference run once.
- `FastPath.stepper`: pythonfmu calls the slave's `do_step` by name for every fmi2DoStep; a
  `Stepper` in the instance's own `do_step` takes the step the model is designed for (its
  "step rule") in one call of the model's step function, with the checks and the value store
  access of the slave's do_step, and hands any other step to that do_step.
- `FastPath.share`: the guard's shared Real store. Every FMI call into pythonfmu builds Python
  lists and calls a Python method (about 2 us); in the guard, an fmi2SetReal of Real inputs and
  an fmi2GetReal of the leading Real outputs need none once the slave has handed the guard two
  C arrays for them (dynplat_guard_share, only inside the guard's fmi2ExitInitializationMode).
  `SharedValues` then replaces the slave's value store: those values live in the arrays only,
  the others in its list, so there is one copy of each value.
"""
from __future__ import annotations

import ctypes
import functools
import math
import operator
import os
import struct
from pathlib import Path

from .ports import REAL


def switched_on() -> bool:
    """False when DYNPLAT_FMU_GUARD_FAST_PATH=0 (the variable the guard reads)."""
    return os.environ.get("DYNPLAT_FMU_GUARD_FAST_PATH") != "0"


def _plan(vrs):
    """slice(first, last + 1) for consecutive ascending references, else None."""
    return slice(vrs[0], vrs[-1] + 1) if vrs and vrs[-1] - vrs[0] == len(vrs) - 1 and vrs == sorted(vrs) else None


class FastPath:
    """One slave's fast path, for its ports (value reference = index) and the slices of its
    inputs and outputs in that order.

    Parameters
    ----------
    ports : tuple of Port
        The slave's ports, in value-reference order.
    inputs, outputs : slice
        Where its inputs and outputs lie among them.
    """

    __slots__ = ("_ports", "_inputs", "_outputs", "_real_inputs", "_real_vrs", "_get", "_set")

    def __init__(self, ports, inputs: slice, outputs: slice):
        self._ports, self._inputs, self._outputs = ports, inputs, outputs
        self._real_inputs = frozenset(vr for vr in range(inputs.start, inputs.stop) if ports[vr].type == REAL)
        self._real_vrs = frozenset(vr for vr, p in enumerate(ports) if p.type == REAL)
        self._get = (None, None)      # get_real's last (vrs, slice or None)
        self._set = (None, None, ())  # set_real's last (vrs, slice or None, range checks)

    def get_real(self, vrs, store):
        """The values at vrs in store, or None unless every reference names a Real variable (the
        slave's checked path then answers).

        Parameters
        ----------
        vrs : list of int
            Value references, as the host passed them.
        store : Values or SharedValues
            The slave's value store.
        """
        known, plan = self._get
        if vrs != known:
            if not self._real_vrs.issuperset(vrs):
                return None
            known, plan = self._get = (list(vrs), _plan(vrs))
        values = store.read()
        return values[plan] if plan is not None else [values[vr] for vr in vrs]

    def set_real(self, vrs, values, store) -> bool:
        """Whether values went into store at vrs: False, with nothing stored, unless every reference
        names a Real input and every value is finite and within its range.

        Parameters
        ----------
        vrs : list of int
            Value references, as the host passed them.
        values : list of float
            Their new values, in the variables' units.
        store : Values or SharedValues
            The slave's value store.
        """
        known, plan, ranges = self._set
        if vrs != known:
            if not self._real_inputs.issuperset(vrs):
                return False
            ports = self._ports
            ranges = tuple((j, -math.inf if ports[vr].min is None else ports[vr].min,
                            math.inf if ports[vr].max is None else ports[vr].max)
                           for j, vr in enumerate(vrs) if ports[vr].min is not None or ports[vr].max is not None)
            known, plan, ranges = self._set = (list(vrs), _plan(vrs), ranges)
        # sum: not finite when a value is not (or when the sum overflows: then the checked path decides)
        if not math.isfinite(sum(values)) or ranges and any(not lo <= values[j] <= hi for j, lo, hi in ranges):
            return False
        current = store.read()
        if plan is not None:
            current[plan] = values
        else:
            for vr, value in zip(vrs, values):
                current[vr] = value
        store.write(current)
        return True

    def stepper(self, slave, rule, refusals):
        """A `Stepper` for slave's do_step, or None when the slave has no step rule.

        Parameters
        ----------
        slave : DynplatSlave
            The slave whose do_step it takes.
        rule : tuple or None
            The slave's step_rule(): (step, form, design step in s or None).
        refusals : tuple of type
            The exceptions a step may raise for values it refuses (reported as fmi2Error).
        """
        if rule is None:
            return None
        step, form, design_step = rule
        return Stepper(step, form, -1.0 if design_step is None else float(design_step), slave._values,
                       type(slave).do_step.__get__(slave), slave._install_stepper, slave._step_refused,
                       slave._diverged, refusals)

    def share(self, store, resources: str, model_name: str):
        """store as a `SharedValues` the guard reads and writes, or store itself when no guard takes it
        (a slave run in Python, an FMU without the guard, the guard's fast path switched off).
        Called in the slave's fmi2ExitInitializationMode.

        Parameters
        ----------
        store : Values
            The slave's value store.
        resources : str
            The FMU's resources folder ("" for a slave run in Python): the guard's library is
            binaries/linux64/<model_name>.so beside it.
        model_name : str
            The FMU's model name.
        """
        if not resources:
            return store
        library = Path(resources).parent / "binaries" / "linux64" / f"{model_name}.so"
        try:  # RTLD_NOLOAD: only the library the host has already loaded
            share = ctypes.CDLL(str(library), mode=os.RTLD_NOLOAD | os.RTLD_LAZY).dynplat_guard_share
        except (OSError, AttributeError):
            return store
        ports, outputs = self._ports, self._outputs
        inputs = self._inputs
        if any(ports[vr].type != REAL for vr in range(inputs.start, inputs.stop)):  # the guard shares one run of Reals
            inputs = slice(inputs.start, inputs.start)
        n_out = 0
        while outputs.start + n_out < outputs.stop and ports[outputs.start + n_out].type == REAL:
            n_out += 1
        shared = SharedValues(store.read(), self._inputs, inputs, outputs, n_out)
        bounds = [ports[vr] for vr in range(inputs.start, inputs.stop)]
        doubles = ctypes.c_double * len(bounds)
        lo = doubles(*[-math.inf if p.min is None else p.min for p in bounds])
        hi = doubles(*[math.inf if p.max is None else p.max for p in bounds])
        share.restype = ctypes.c_int
        if not share(shared.c_inputs, lo, hi, ctypes.c_size_t(len(bounds)), ctypes.c_uint(inputs.start),
                     shared.c_outputs, ctypes.c_size_t(n_out), ctypes.c_uint(outputs.start)):
            return store
        shared.bounds = (lo, hi)
        return shared


class SharedValues:
    """A slave's value store (the interface of value_store.py's `Values`) whose Real inputs and
    leading Real outputs are in C arrays shared with the guard, which keeps pointers into them
    (and into `bounds`): they live as long as this store, and the store as long as the slave.
    The list holds every other value and None in the shared places.

    Parameters
    ----------
    values : list
        Every variable's value, by value reference.
    inputs, outputs : slice
        Where the inputs and outputs lie in `values`.
    shared_inputs : slice
        `inputs`, or an empty slice when they are not all Real.
    n_out : int
        How many leading outputs are shared.
    """

    __slots__ = ("inputs", "set_outputs", "c_inputs", "c_outputs", "bounds", "_list", "_in", "_out", "_tail",
                 "_pack_inputs", "_pack_outputs", "_read_inputs", "_read_outputs")

    def __init__(self, values: list, inputs: slice, shared_inputs: slice, outputs: slice, n_out: int):
        """Fill the shared arrays from `values` (the class's Parameters)."""
        n_in = shared_inputs.stop - shared_inputs.start
        self._in, self._out = shared_inputs, slice(outputs.start, outputs.start + n_out)
        self._tail = slice(self._out.stop, outputs.stop)
        self.c_inputs, self.c_outputs = (ctypes.c_double * n_in)(), (ctypes.c_double * n_out)()
        self._pack_inputs = functools.partial(struct.Struct(f"{n_in}d").pack_into, self.c_inputs, 0)
        self._pack_outputs = functools.partial(struct.Struct(f"{n_out}d").pack_into, self.c_outputs, 0)
        self._read_inputs = memoryview(self.c_inputs).cast("B").cast("d").tolist
        self._read_outputs = memoryview(self.c_outputs).cast("B").cast("d").tolist
        self._list = [None] * len(values)
        # Both called once per step: C callables where they can be, so no Python frame.
        self.inputs = self._read_inputs if n_in else functools.partial(operator.getitem, self._list, inputs)
        self.set_outputs = self._pack_outputs if self._tail.start == self._tail.stop else self._set_outputs_and_tail
        self.write(values)

    def _set_outputs_and_tail(self, *outputs):
        n_out = self._out.stop - self._out.start
        self._pack_outputs(*outputs[:n_out])
        self._list[self._tail] = outputs[n_out:]

    def read(self) -> list:
        """Every value by value reference, the shared ones read from the C arrays (a new list)."""
        values = self._list.copy()
        values[self._in] = self._read_inputs()
        values[self._out] = self._read_outputs()
        return values

    def write(self, values: list) -> None:
        """Make the store hold `values`, the shared ones written into the C arrays.

        Parameters
        ----------
        values : list
            Every variable's value, by value reference.
        """
        self._pack_inputs(*values[self._in])
        self._pack_outputs(*values[self._out])
        self._list[:] = values
        self._list[self._in] = [None] * (self._in.stop - self._in.start)
        self._list[self._out] = [None] * (self._out.stop - self._out.start)


#: The forms of a slave's step rule (DynplatSlave.step_rule): outputs = step(t + h, *inputs),
#: step(h, inputs) or step(t, h, inputs).
AT_END, WITH_STEP, AT_START = 0, 1, 2


class Stepper:
    """A slave's do_step(t, h) for the steps its model is designed for: the outputs of `step`
    in its `form` from the store's inputs go into the store, as the slave's do_step would put
    them; a step of another size or not finite and > 0 goes to `checked`. A refusal and outputs
    that are not finite are reported by the slave's `refused` and `diverged`, as by its do_step.

    Parameters
    ----------
    step : callable
        The model's step (slave.step_rule).
    form : int
        How `step` takes time and step size (AT_END, WITH_STEP).
    design_step : float
        The step `step` is designed for, s (negative: any h > 0).
    store : Values or SharedValues
        The slave's value store.
    checked : callable
        The slave's own do_step(t, h), for every other step.
    reinstall : callable
        Called after `checked`, as the design step may have changed.
    refused : callable
        The slave's report of a refused step (t, exception) -> bool.
    diverged : callable
        The slave's report of outputs that are not finite (t, h, outputs) -> bool.
    refusals : tuple of type
        The exceptions that are a refusal rather than a failure.
    """

    # The fields, which the compiled build's extension type (fast_path.pxd) declares as C fields.
    __slots__ = ("step", "form", "design_step", "inputs", "set_outputs", "checked", "reinstall", "refused",
                 "diverged", "refusals")

    def __init__(self, step, form, design_step, store, checked, reinstall, refused, diverged, refusals):
        self.step, self.form, self.design_step = step, form, design_step
        self.inputs, self.set_outputs = store.inputs, store.set_outputs
        self.checked, self.reinstall, self.refused, self.diverged = checked, reinstall, refused, diverged
        self.refusals = refusals

    def __call__(self, current_time, step_size):
        if step_size != self.design_step and not (self.design_step < 0.0 and 0.0 < step_size < math.inf):
            result = self.checked(current_time, step_size)
            self.reinstall()
            return result
        form = self.form
        try:
            if form == AT_END:
                outputs = self.step(current_time + step_size, *self.inputs())
            elif form == WITH_STEP:
                outputs = self.step(step_size, self.inputs())
            else:
                outputs = self.step(current_time, step_size, self.inputs())
        except self.refusals as e:
            return self.refused(current_time, e)
        if not math.isfinite(sum(outputs)) and self.diverged(current_time, step_size, outputs):
            return True
        self.set_outputs(*outputs)
        return True
