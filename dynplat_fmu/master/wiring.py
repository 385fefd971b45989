"""One instance's wiring in a run: the slots of the signal store its Real inputs come from (with
each connection's unit conversion and linear transformation), the slots its Real outputs go to,
and its step with every argument prebuilt (fmu/step_calls.py), as execution.py's loop
makes it."""
from __future__ import annotations

import functools
import operator
from dataclasses import dataclass, field

from ..fmu.step_calls import StepCalls
from ..fmu.instance import Instance


@dataclass
class Wiring:
    """Where one instance reads and writes the signal store.

    Parameters
    ----------
    instance : Instance
        The FMU instance.
    """
    instance: Instance
    inputs: list = field(default_factory=list)    # (vr, slot, factor, offset) of its connected Real inputs
    outputs: list = field(default_factory=list)   # names of the Real outputs this run reads
    slot: int = 0                                  # the first slot of its outputs in the signal store

    def prepare(self, c_time, c_step) -> None:
        """Prebuild the step: `calls` (StepCalls) and `step`, the tuple Execution.advance_all
        unpacks (fused step, its arguments, input fill, input gather, output read, output slice,
        failed call); `fill` is None without inputs and `read` None without outputs.

        Parameters
        ----------
        c_time, c_step : ctypes.c_double
            The execution's step time and size (s), which it sets before each step.
        """
        in_map = [(slot, factor, offset) for _, slot, factor, offset in self.inputs]
        slots = [slot for slot, _, _ in in_map]
        if all(factor == 1.0 and offset == 0.0 for _, factor, offset in in_map):
            # Every transformation the identity (the usual case): the inputs are one C gather.
            self.gather = operator.itemgetter(*slots) if len(slots) > 1 else (lambda values: (values[slots[0]],))
        else:
            self.gather = lambda values: [values[slot] * factor + offset for slot, factor, offset in in_map]
        calls = self.calls = StepCalls(self.instance.fmu, [vr for vr, _, _, _ in self.inputs],
                                            [self.instance.variables[n].valueReference for n in self.outputs],
                                            c_time, c_step)
        # Bound once: the loop runs them every step.
        self.fill = functools.partial(calls.in_pack, calls.in_values, 0) if calls.n_in else None
        self.read = calls.out_view.tolist if calls.n_out else None
        self.out_slice = slice(self.slot, self.slot + calls.n_out)
        self.step = (calls.fused_step, calls.fused_args, self.fill, self.gather, self.read, self.out_slice,
                     calls.failed_call)
