"""Manipulators: change variables at given times (libcosim's manipulator role)."""
from __future__ import annotations

from ..ssp.model import Event


class EventSchedule:
    """Applies scenario events: each sets Instance.variable to a value at the first step
    whose start time is at or after the event time (to 1 ns), before that step is taken.

    Parameters
    ----------
    events : list of Event
        The system's events.
    """

    TOLERANCE = 1e-9

    def __init__(self, events: list[Event]):
        self.pending = sorted(events, key=lambda e: e.time)

    def before_step(self, execution, t: float):
        """Apply the pending events due at the start of the step (to TOLERANCE), in time order.

        Parameters
        ----------
        execution : master.execution.Execution
            The run whose variables the events set.
        t : float
            The step's start time, s.
        """
        while self.pending and self.pending[0].time <= t + self.TOLERANCE:
            event = self.pending.pop(0)
            execution.set_value(event.variable, event.value)
