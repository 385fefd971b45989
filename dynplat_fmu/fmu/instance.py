"""One FMU instance hosted in this process: the product's one instance class, which the master,
`dynplat validate`'s checks and the tests drive (host.py underneath).

An instance is loaded first (its library, `Instance(...)`) and instantiated later
(`instantiate`), so that the master can check a system's variables and units before any FMU
runs. It logs through a logger that hands out callbacks: a host.LogRecorder gives it a
componentEnvironment of its own and keeps its messages (`messages`, `logged`, `clear`); the
master's run logger (master/messages.py) shows them and keeps each instance's last error. It
offers values by name and FMI type, steps on its own clock with the FMU's input sampling, and its
outputs; the master steps it through its per-step C calls prebuilt (step_calls.py).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from . import host
from .host import OK, WARNING, LogRecorder

# fmpy's getter and setter of each FMI type (an Enumeration is an Integer to FMI 2.0's calls)
GETTERS = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean",
           "String": "getString"}
SETTERS = {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger", "Boolean": "setBoolean",
           "String": "setString"}


def declared_unit(variable) -> str | None:
    """The name of the unit an FMU variable declares, itself or through its declared type (None:
    no unit).

    Parameters
    ----------
    variable : fmpy ModelVariable
        The variable.
    """
    return variable.unit or (variable.declaredType.unit if variable.declaredType is not None else None)


class Instance:
    """One FMU loaded for an instance; `fmu` is its fmpy FMU2Slave and `time` (s) where its next
    step starts (`step`).

    Parameters
    ----------
    directory : str or Path
        The extracted FMU.
    md : fmpy ModelDescription
        Its model description.
    name : str
        The instance name.
    guid : str, optional
        The GUID passed to fmi2Instantiate (default: the model description's).
    end_sampled : bool
        The FMU takes its inputs as the sample at the end of the step (input_sampling.END):
        `step` gives it the inputs at t + h, and the master steps it after the others.

    Attributes
    ----------
    variables : dict
        Name -> fmpy ModelVariable.
    feedthrough : set of str
        The inputs some output depends on at the same instant (an output without declared
        dependencies depends on every input).

    Raises
    ------
    Exception
        fmpy's bare Exception for a missing or broken library (host.load).
    """

    def __init__(self, directory: str | Path, md, name: str, *, guid: str | None = None, end_sampled: bool = False):
        self.directory, self.md, self.name, self.end_sampled = Path(directory), md, name, end_sampled
        self.variables = {v.name: v for v in md.modelVariables}
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        self.real_out = [v.valueReference for v in outputs if v.type == "Real"]
        self.int_out = [v.valueReference for v in outputs if v.type in ("Integer", "Enumeration")]
        self.bool_out = [v.valueReference for v in outputs if v.type == "Boolean"]
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        self.feedthrough = set().union(*[inputs if u.dependencies is None else {d.name for d in u.dependencies}
                                         for u in md.outputs])
        self.log = self.env = self.callbacks = None
        self.time, self.freed = 0.0, False
        self.fmu = host.load(directory, md, name, guid)

    @classmethod
    def opened(cls, directory: str | Path, md, name: str, recorder: LogRecorder, *, guid: str | None = None,
               logging_on: bool = False, end_sampled: bool = False) -> Instance:
        """Loaded and instantiated with its messages in `recorder`, as the checks and tests take one.

        Parameters
        ----------
        directory, md, name, guid, end_sampled : see Instance
            As for Instance.
        recorder : host.LogRecorder
            Records the messages; the instance gets a componentEnvironment of its own in it.
        logging_on : bool
            fmi2Instantiate's loggingOn.

        Raises
        ------
        host.InstantiationError
            fmi2Instantiate returned NULL; the message adds what the FMU logged.
        """
        inst = cls(directory, md, name, guid=guid, end_sampled=end_sampled)
        try:
            inst.instantiate(recorder, logging_on)
        except host.InstantiationError as e:
            logged = "; ".join(inst.logged(WARNING)) or "nothing logged"
            raise host.InstantiationError(f"{e} ({logged})") from None
        return inst

    def instantiate(self, log, logging_on: bool = False) -> None:
        """fmi2Instantiate (or take a kept instance back: host.py's "Reuse").

        Parameters
        ----------
        log : host.LogRecorder or the master's run logger
            Any logger whose `callbacks()` gives (componentEnvironment, callbacks) for this instance.
        logging_on : bool
            fmi2Instantiate's loggingOn.

        Raises
        ------
        host.InstantiationError
            fmi2Instantiate returned NULL (what the FMU logged went to `log`).
        """
        self.log = log
        self.env, self.callbacks = log.callbacks()   # the FMU keeps a pointer to them: kept alive here
        host.instantiate(self.fmu, self.callbacks, logging_on)

    @property
    def messages(self) -> list[tuple[int, str | None, str]]:
        """(status, category or None, message) of every message this instance logged (a LogRecorder's)."""
        return [(s, c, m) for env, _, s, c, m in self.log.records if env == self.env]

    def logged(self, min_status: int = OK) -> list[str]:
        """The messages this instance logged into its LogRecorder.

        Parameters
        ----------
        min_status : int
            The lowest FMI status returned (host.OK ... host.FATAL).
        """
        return self.log.messages(self.env, min_status)

    def clear(self) -> None:
        """Forget the messages logged into its LogRecorder so far."""
        self.log.records[:] = [r for r in self.log.records if r[0] != self.env]

    def status(self, method: str, *args) -> int:
        """The FMI status of a call (OK and warning cannot be told apart).

        Parameters
        ----------
        method : str
            The fmpy FMU2Slave method, e.g. "doStep".
        *args
            Its arguments.
        """
        try:
            getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            return exc.status
        return OK

    def set(self, name: str, value) -> None:
        """Set variable `name` through the setter of its FMI type.

        Parameters
        ----------
        name : str
            The variable.
        value : float, int, bool or str
            Its value, of the variable's type.

        Raises
        ------
        fmpy.fmi1.FMICallException
            The FMU refused it.
        """
        v = self.variables[name]
        getattr(self.fmu, SETTERS[v.type])([v.valueReference], [value])

    def initialize(self, parameters: dict | None = None) -> None:
        """setupExperiment at 0 s, the `parameters` by their type, initialisation.

        Parameters
        ----------
        parameters : dict, optional
            {name: value}.
        """
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in (parameters or {}).items():
            self.set(name, value)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def set_inputs(self, values: dict) -> None:
        """Set Real variables.

        Parameters
        ----------
        values : dict
            {name: value}.
        """
        if values:
            self.fmu.setReal([self.variables[n].valueReference for n in values], list(values.values()))

    def step(self, h: float, inputs=None) -> None:
        """Step [time, time + h), after setting the inputs of time (time + h for an end-sampled FMU).

        Parameters
        ----------
        h : float
            The step size, s.
        inputs : callable, optional
            inputs(t) -> {name: Real value}.
        """
        if inputs is not None:
            self.set_inputs(inputs(self.time + h if self.end_sampled else self.time))
        self.fmu.doStep(self.time, h)
        self.time += h

    def get(self, *vrs: int) -> list[float]:
        """The Real values of value references.

        Parameters
        ----------
        *vrs : int
            The value references.
        """
        return self.fmu.getReal(list(vrs))

    def getter(self, typ: str):
        """fmpy's getter of an FMI type on this instance.

        Parameters
        ----------
        typ : str
            "Real", "Integer", "Enumeration", "Boolean" or "String".
        """
        return getattr(self.fmu, GETTERS[typ])

    def outputs(self) -> np.ndarray:
        """Every output, Reals then Integers then Booleans, as floats."""
        values = self.fmu.getReal(self.real_out) if self.real_out else []
        if self.int_out:
            values += [float(v) for v in self.fmu.getInteger(self.int_out)]
        if self.bool_out:
            values += [float(v) for v in self.fmu.getBoolean(self.bool_out)]
        return np.array(values, dtype=float)

    def real_outputs(self) -> np.ndarray:
        """The Real outputs."""
        return np.array(self.fmu.getReal(self.real_out), dtype=float) if self.real_out else np.zeros(0)

    def free(self) -> None:
        """fmi2FreeInstance, once; the library stays loaded."""
        if not self.freed:
            self.freed = True
            host.free_instance(self.fmu)

    def close(self) -> None:
        """Terminate and free the instance (if instantiated) and unload the library (host.close:
        kept for reuse inside host.reusing_instances()); safe to call twice."""
        self.freed = True
        host.close(self.fmu)
