"""A slave's value store: every variable's value by value reference, in one list.

DynplatSlave (slave.py) keeps each value here, one copy of each; fast_path.SharedValues has
the same interface and replaces it when the guard shares the Real inputs and outputs.
"""
from __future__ import annotations


class Values:
    """Every variable's value by value reference, in one list: a slave's value store.

    read() gives the list, which the caller may change only to write() it back; inputs()
    and set_outputs(*outputs) are the step's access.

    Parameters
    ----------
    values : list
        Every variable's value, by value reference.
    inputs, outputs : slice
        Where the inputs and outputs lie in it.
    """

    __slots__ = ("_list", "_inputs", "_outputs")

    def __init__(self, values: list, inputs: slice, outputs: slice):
        self._list, self._inputs, self._outputs = values, inputs, outputs

    def read(self) -> list:
        """The list of every value, by value reference (the store's own: write it back)."""
        return self._list

    def write(self, values: list) -> None:
        """Make the store hold `values`.

        Parameters
        ----------
        values : list
            Every variable's value, by value reference: the list read() gave, changed, or a new one.
        """
        if values is not self._list:
            self._list[:] = values

    def inputs(self) -> list:
        """The inputs' values, in INPUTS order (a copy)."""
        return self._list[self._inputs]

    def set_outputs(self, *outputs) -> None:
        """Store the outputs a step gave.

        Parameters
        ----------
        *outputs
            Every output's value, in OUTPUTS order.
        """
        self._list[self._outputs] = outputs
