"""Check "dependencies": direct feedthrough observed at one instant against ModelStructure/Outputs,
and the outputs respond to the inputs (or, without inputs, move on their own)."""
from __future__ import annotations

import numpy as np

from ..fmu.instance import Instance
from .signals import scale, start_value
from .subject import Fmu, same, trace

SLOW_RESPONSE_TIME = 1.0   # s, for estimators that need an oscillation
RESPONSE_STEPS = 50   # an input held perturbed this long must move some output
# An FMU without inputs must move some output within this time (s) before it is called dead:
# sources that update at a low rate (a vendor's 10 Hz vessel motion) hold their outputs for
# 0.1 s and more; 2 s leaves room for 1 Hz.
ALIVE_TIME = 2.0


def declared_dependencies(fmu: Fmu) -> dict[str, set[str]]:
    """Output name -> declared Real inputs it depends on directly (absent attribute: all knowns).

    Parameters
    ----------
    fmu : Fmu
        The FMU under test.
    """
    mv = fmu.md.modelVariables
    real_in = {v.name for v in fmu.real_in}
    declared = {}
    for u in fmu.xml.findall("ModelStructure/Outputs/Unknown"):
        out = mv[int(u.get("index")) - 1]
        deps = u.get("dependencies")
        if deps is None:
            names = real_in
        else:
            names = {mv[int(i) - 1].name for i in deps.split()}
        declared[out.name] = names & real_in
    return declared


def warm_up(fmu: Fmu, name: str, steps=5, h=1 / 1500, inputs=None) -> Instance:
    """A fresh initialised instance after `steps` steps of h.

    Parameters
    ----------
    fmu : Fmu
        The FMU under test.
    name : str
        The instance name.
    steps : int
        Steps taken after initialisation.
    h : float
        Their size, s.
    inputs : dict or None
        Real input name -> value set before each step (None: the start values).
    """
    inst = fmu.instance(name)
    inst.initialize()
    for _ in range(steps):
        inst.step(h, inputs)
    return inst


class Fork:
    """An instance brought to one point (initialise + warm), to be restored there again: by
    fmi2SetFMUstate when the FMU can, else by a fresh instance replaying the same calls.

    Parameters
    ----------
    fmu : Fmu
        The FMU under test.
    name : str
        The instance name.
    warm : callable
        warm(instance): the calls that bring an initialised instance to the point.
    """

    def __init__(self, fmu: Fmu, name: str, warm):
        self.fmu, self.name, self.warm = fmu, name, warm
        self.can = bool(fmu.md.coSimulation.canGetAndSetFMUstate)
        self.inst, self.state = self._fresh(), None
        self.t0 = self.inst.time
        if self.can:
            self.state = self.inst.fmu.getFMUstate()
        self.used = False

    def _fresh(self) -> Instance:
        inst = self.fmu.instance(self.name)
        inst.initialize()
        self.warm(inst)
        return inst

    def restore(self) -> Instance:
        """The instance at the fork's point: as it is the first time, then restored by fmi2SetFMUstate
        or replaced by a fresh one brought there again.
        """
        if not self.used:
            self.used = True
        elif self.can:
            self.inst.fmu.setFMUstate(self.state)
            self.inst.time = self.t0
        else:
            self.inst.free()
            self.inst = self._fresh()
        return self.inst

    def close(self):
        """Free the saved state and the instance."""
        if self.state is not None:
            self.inst.fmu.freeFMUstate(self.state)
        self.inst.free()


def dependencies(fmu: Fmu) -> tuple[list[str], str]:
    """Feedthrough and responses against ModelStructure/Outputs (see the module docstring).

    Parameters
    ----------
    fmu : Fmu
        The FMU under test.
    """
    declared = declared_dependencies(fmu)
    missing = [v.name for v in fmu.real_out_vars if v.name not in declared]
    h = 1 / 1500
    start_inputs = {v.name: start_value(v) for v in fmu.real_in}
    const = (lambda t: start_inputs) if start_inputs else None
    fork = Fork(fmu, "deps", lambda inst: [inst.step(h, const) for _ in range(5)])
    try:
        inst = fork.restore()
        base_now = inst.real_outputs()
        observed = {v.name: set() for v in fmu.real_out_vars}
        responds: dict[str, int] = {}     # input -> first step after which an output differs

        def hold(values: dict) -> list[np.ndarray]:
            inst = fork.restore()
            rows = []
            for _ in range(RESPONSE_STEPS):
                inst.set_inputs(values)
                inst.step(h)
                rows.append(inst.real_outputs())
            return rows

        baseline = hold(start_inputs)
        for v in fmu.real_in:
            delta = scale(v)
            value = start_inputs[v.name] + delta
            if v.max is not None and value > float(v.max):
                value = start_inputs[v.name] - delta
            inst = fork.restore()
            inst.set_inputs({v.name: value})
            now = inst.real_outputs()
            for out, a, b in zip(fmu.real_out_vars, now, base_now):
                if np.array([a]).tobytes() != np.array([b]).tobytes():
                    observed[out.name].add(v.name)
            rows = hold({**start_inputs, v.name: value})
            first = next((k + 1 for k, (a, b) in enumerate(zip(rows, baseline)) if not np.array_equal(a, b)), None)
            if first is not None:
                responds[v.name] = first
    finally:
        fork.close()
    wrong = [f"{o}: declared {sorted(declared.get(o, set())) or 'none'}, observed {sorted(obs) or 'none'}"
             for o, obs in observed.items() if o in declared and obs != declared[o]]
    n_feed = sum(len(s) for s in observed.values())
    detail = [f"direct feedthrough observed: {n_feed} (input, output) pairs"
              + (f" ({'; '.join(f'{o} <- {sorted(s)}' for o, s in observed.items() if s)})" if n_feed else "")]
    problems = []
    if missing:
        problems.append(f"outputs missing from ModelStructure/Outputs: {', '.join(missing)}")
        detail.append(problems[-1])
    if wrong:
        problems.append("mismatch with ModelStructure: " + "; ".join(wrong[:5]))
        detail.append(problems[-1])
    if fmu.real_in:
        dead = [v.name for v in fmu.real_in if v.name not in responds]
        if not responds:
            # Estimators gated on oscillation (zero crossings, excitation) ignore held offsets:
            # drive all inputs with the test signals for a while instead, against held starts.
            held = trace(fmu, "deps_held", SLOW_RESPONSE_TIME, h, const)
            driven = trace(fmu, "deps_driven", SLOW_RESPONSE_TIME, h, fmu.signals)
            moved = [k for k in range(len(held)) if not np.array_equal(held[k], driven[k])]
            if not moved:
                problems.append(f"no Real output responds to any Real input, held {RESPONSE_STEPS} steps or "
                                f"driven by the test sines for {SLOW_RESPONSE_TIME} s (dead FMU?)")
                detail.append(problems[-1])
            else:
                detail.append(f"no output moves within {RESPONSE_STEPS} steps of one input held perturbed; "
                              f"with all inputs driven by the test sines the outputs respond after "
                              f"{(moved[0] + 1) * h:.3f} s")
        else:
            detail.append(f"{len(responds)}/{len(fmu.real_in)} inputs move outputs within {RESPONSE_STEPS} steps "
                          f"(first after {min(responds.values())} step(s))"
                          + (f"; no effect at this operating point: {', '.join(dead)}" if dead else ""))
    else:
        # No inputs: the FMU must move on its own, at whatever rate it updates its outputs.
        alive = warm_up(fmu, "deps_alive", steps=1, h=h)
        try:
            a, moved = alive.real_outputs(), None
            for k in range(2, round(ALIVE_TIME / h) + 1):
                alive.step(h)
                if not same(a, alive.real_outputs()):
                    moved = k * h
                    break
        finally:
            alive.free()
        if moved is None:
            problems.append(f"no inputs, and no Real output changes within {ALIVE_TIME:g} s of simulated time "
                            f"(steps of {h:.6g} s): a source whose outputs never move is broken (dead FMU?)")
            detail.append(problems[-1])
        else:
            detail.append(f"no Real inputs; outputs move on their own (first change after {moved:.4g} s)")
    return problems, "; ".join(detail)
