"""How one communication step is taken: Gauss-Seidel (default) or Jacobi.

An FMU reads its inputs in one of two ways, which the product's FMUs declare in their
modelDescription (VendorAnnotations, tool "dynplat-fmu", InputSampling at="start"|"end"):
- "start" (FMI's usual reading, and what any other FMU is taken to do): the inputs set
  before doStep(t, h) hold over [t, t + h). The Platform, BaseMotion, VesselAdapter.
- "end": the inputs are the sample at t + h and the outputs the block's response to it
  (the product's sampled controller blocks).

Gauss-Seidel steps the "start" FMUs first, on the values at t (the outputs of the previous
step), then the "end" blocks in connection order on the newest values. So the measurement
at t_k+1 that the Platform makes in step k reaches every block in the same step, and the
voltage built from it drives the Platform over [t_k+1, t_k+2): the loop sees each sample
without delay, as the rig's 1.5 kHz controller does, and no FMU reads a value from the
future (the Platform gets the base motion at t_k for [t_k, t_k+1)).

Jacobi gives every FMU the values at t: each block-to-block connection then adds one step
h, so Platform -> EquilibriumPoint -> ControlSum -> Platform lags two steps (1.33 ms at
1/1500 s) and BaseEstimator -> Feedforward -> ControlSum three.
"""
from __future__ import annotations

from ..ssp.model import System
from .values import UserInputError


def stepping_order(system: System, end_sampled: set[str], feedthrough: dict[str, set[str]]) -> list[str]:
    """The Gauss-Seidel order: the "start" FMUs in system order, then the "end" blocks by
    Kahn's algorithm on the connections among them. A cycle among "end" blocks is cut at a
    block without direct feedthrough on its open inputs (fewest unplaced predecessors
    first); a cycle of feedthrough blocks only is an algebraic loop (UserInputError).

    Parameters
    ----------
    system : System
        The system whose components are ordered.
    end_sampled : set of str
        The components that sample their inputs at the end of the step.
    feedthrough : dict
        Component -> its inputs some output depends on at the same instant.
    """
    names = [c.name for c in system.components]
    order = [n for n in names if n not in end_sampled]
    blocks = [n for n in names if n in end_sampled]
    preds = {n: set() for n in blocks}
    open_inputs = {n: set() for n in blocks}
    for c in system.connections:
        if c.end_element in end_sampled and c.start_element in end_sampled and c.start_element != c.end_element:
            preds[c.end_element].add(c.start_element)
            open_inputs[c.end_element].add((c.start_element, c.end_connector))
    placed: set[str] = set()
    while len(placed) < len(blocks):
        ready = [n for n in blocks if n not in placed and preds[n] <= placed]
        if not ready:
            ready = [n for n in blocks if n not in placed and not any(
                src not in placed and connector in feedthrough.get(n, ()) for src, connector in open_inputs[n])]
            if not ready:
                loop = ", ".join(n for n in blocks if n not in placed)
                raise UserInputError(f"the system has an algebraic loop through the direct-feedthrough "
                                     f"instances {loop}: this master cannot solve it")
            ready = [min(ready, key=lambda n: len(preds[n] - placed))]
        order.append(ready[0])
        placed.add(ready[0])
    return order


class Algorithm:
    """How a communication step is taken (libcosim's algorithm): every instance in `order`
    steps over [t, t + h), reading its inputs from the values at t or, where the algorithm's
    `_reads_newest(instance)`, from the signal store as the instances before it left it.

    Parameters
    ----------
    order : list of str
        The instances in the order they are stepped (stepping_order).
    """
    name = ""

    def __init__(self, order: list[str]):
        self.order = order
        self._planned_for, self._steps = None, []

    @staticmethod
    def _reads_newest(instance) -> bool:
        """Whether `instance` (an fmu.instance.Instance) reads the values its predecessors in the
        step have just written."""
        raise NotImplementedError

    def step(self, execution, t: float, h: float):
        """Take the communication step [t, t + h) of every instance.

        Parameters
        ----------
        execution : execution.Execution
            The run's execution.
        t, h : float
            The step's start and size, s.
        """
        execution.advance_all(self._plan(execution), list(execution.values), t, h)

    def _plan(self, execution) -> list:
        """(wiring, reads newest) in stepping order, looked up once per execution."""
        if self._planned_for is not execution:
            self._planned_for = execution
            self._steps = [(execution.wiring[name], self._reads_newest(execution.instances[name]))
                           for name in self.order]
        return self._steps


class GaussSeidel(Algorithm):
    """"start" FMUs read the values at t, "end" blocks the newest (module docstring)."""
    name = "gauss-seidel"

    @staticmethod
    def _reads_newest(instance) -> bool:
        """An "end" block does."""
        return instance.end_sampled


class Jacobi(Algorithm):
    """Every instance takes its inputs from the outputs of the previous step."""
    name = "jacobi"

    @staticmethod
    def _reads_newest(instance) -> bool:
        """None does: the FMUs are independent within a step, so setting, stepping and reading one
        after the other, all from a copy of the values at t, is the same as all sets, all steps,
        then all reads."""
        return False
